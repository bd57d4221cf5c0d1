"""Fixtures for the real-browser tests: the app as a subprocess, Debian's headless Chromium, and
per-page console-error collection.

* ``app_url`` / ``presenter_app``: one app process per test module (started on a free loopback port,
  waited for until HTTP 200, always stopped afterwards, even when a test fails);
* ``browser``: one headless Chromium per test module (``/usr/bin/chromium``, never
  ``playwright install``); every browser test is skipped with a clear reason if it is missing;
* ``new_page``: a factory for fresh tabs (each its own viser client; see its docstring);
  console errors and uncaught page errors on any of them fail the test at teardown.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:  # make tests.support importable however pytest was started
    sys.path.insert(0, str(REPO))

from tests.support import app_process  # noqa: E402
from tests.support.browser import CHROMIUM, TIMEOUT_MS, TRACEBACK, ConsoleLog, launch  # noqa: E402

IGNORED_CONSOLE_ERRORS = ()
"""Substrings of console errors that are not the app's fault (none so far: keep it that way)."""


def pytest_collection_modifyitems(config, items):
    browser_items = [item for item in items if "browser" in item.keywords]
    reason = None
    if not CHROMIUM.exists():
        reason = f"{CHROMIUM} is missing (apt-get install chromium); CI installs it"
    else:
        try:
            import playwright.sync_api  # noqa: F401
        except ImportError:
            reason = "the playwright Python package is not installed (pip install -e '.[test]')"
    if reason is not None:
        for item in browser_items:
            item.add_marker(pytest.mark.skip(reason=reason))


# Module scope, not session: sync Playwright keeps an asyncio loop running in the main thread while
# it lives, and every later ``asyncio.run()`` (the raw-websocket tests in tests/) would then fail.
@pytest.fixture(scope="module")
def playwright_instance():
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium); CI installs it")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        yield playwright


@pytest.fixture(scope="module")
def browser(playwright_instance):
    browser = launch(playwright_instance)
    try:
        yield browser
    finally:
        browser.close()


@pytest.fixture(scope="module")
def app():
    """The app in default mode (each tab its own state)."""
    try:
        with app_process.running_app() as running:
            yield running
    except app_process.AppStartError as error:
        pytest.fail(str(error), pytrace=False)


@pytest.fixture(scope="module")
def planar_app():
    """The app started on the planar 2R (each tab its own state)."""
    try:
        with app_process.running_app(robot="planar2r") as running:
            yield running
    except app_process.AppStartError as error:
        pytest.fail(str(error), pytrace=False)


@pytest.fixture(scope="module")
def presenter_app():
    """The app in presenter mode; ``.token`` is the printed presenter token."""
    try:
        with app_process.running_app(presenter=True) as running:
            yield running
    except app_process.AppStartError as error:
        pytest.fail(str(error), pytrace=False)


@pytest.fixture
def new_page(browser, playwright_instance):
    """``new_page()`` -> a fresh tab (its own viser client) of 1024x720.

    The first tab of a test uses the session's browser; every further tab gets a browser of its own,
    because with software WebGL one Chromium GPU process rendering the UR5 in one tab starves the
    next tab's page setup for minutes.  Console errors and page errors on any tab fail the test when
    it ends, and so does Python traceback text on any of them."""
    contexts, own_browsers, pages = [], [], []
    logs: list[ConsoleLog] = []

    def make(*, width: int = 1024, height: int = 720):
        host = browser
        if contexts:
            host = launch(playwright_instance)
            own_browsers.append(host)
        context = host.new_context(viewport={"width": width, "height": height})
        context.set_default_timeout(TIMEOUT_MS)  # every locator call, not only those that pass a timeout
        contexts.append(context)
        page = context.new_page()
        logs.append(ConsoleLog().attach(page))
        pages.append(page)
        return page

    yield make
    errors = [
        f"tab {i + 1}: {error}"
        for i, log in enumerate(logs)
        for error in log.errors
        if not any(ignored in error for ignored in IGNORED_CONSOLE_ERRORS)
    ]
    for i, page in enumerate(pages):  # no Python traceback may reach a student's page
        try:
            text = page.evaluate("() => document.body ? document.body.innerText : ''")
        except Exception:  # the page is gone (closed by the test): nothing to check
            continue
        if (match := TRACEBACK.search(text)) is not None:
            errors.append(f"tab {i + 1}: traceback text on the page: {text[match.start():match.start() + 300]!r}")
    for context in contexts:
        context.close()
    for own in own_browsers:
        own.close()
    if errors:
        pytest.fail("browser console errors:\n" + "\n".join(errors), pytrace=False)
