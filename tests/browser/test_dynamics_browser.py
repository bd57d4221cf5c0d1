"""The Dynamics tab in headless Chromium: derive the planar 2R, reach a Christoffel symbol, see MathML.

Expected text comes from the derivation itself (``app.dyn_model.robot_model``), not from the page.
Clicks are real forced clicks (``click_button``; software WebGL keeps the page re-rendering, so Playwright's
"stable element" wait can stall); every wait is on a DOM condition, nothing measures time.
"""

from __future__ import annotations

import pytest

import robots
from app import dyn_model
from tests.support.browser import (TIMEOUT_MS, TRACEBACK, click_button, open_app, open_phone_sheet, open_tab,
                                   page_text)

pytestmark = pytest.mark.browser

PLANAR = robots.load("planar2r")


def _click(page, name: str) -> None:
    click_button(page, name)


def _wait_text(page, needle: str, timeout: int = 90_000) -> None:
    page.wait_for_function("n => document.body.innerText.includes(n)", arg=needle, timeout=timeout)


def test_the_whole_planar2r_derivation_is_one_document_with_a_current_step(planar_app, new_page):
    model = dyn_model.robot_model(PLANAR)
    target = next(s for s in model.steps if s.kind == "christoffel" and s.links)   # c_121 = c_211
    page = new_page()
    open_app(page, planar_app.url, sliders=PLANAR.n)
    open_tab(page, "Derivation")
    _wait_text(page, f"all {len(model.steps)} steps below")          # derived in the background, on its own
    # every step is in the document at once, with its anchor (the document may paint a frame after the line)
    page.wait_for_function("n => document.querySelectorAll('[id^=dh-step-]').length >= n", arg=len(model.steps),
                           timeout=TIMEOUT_MS)
    ids = page.evaluate("() => [...document.querySelectorAll('[id^=dh-step-]')].map(e => e.id)")
    assert ids == [f"dh-step-{s.number}" for s in model.steps]
    for step in model.steps[1:target.number]:   # presenting: Next moves the marker one step
        _click(page, "Next ▶")
        page.wait_for_function("id => { const e = document.getElementById(id); return e && "
                               "e.classList.contains('dh-current'); }", arg=f"dh-step-{step.number}", timeout=90_000)
    current = page.evaluate("() => document.querySelector('.dh-step.dh-current').innerText")
    assert "current step" in current and "Christoffel symbol c121 = c211" in " ".join(current.split())
    maths = page.evaluate("() => [...document.querySelectorAll('math')].map(m => m.textContent)")
    assert any("c121" in "".join(m.split()) for m in maths), "no MathML of c_121 on the page"
    # the step's LaTeX is there to copy (its box is a message after the marker's: waited for alike)
    page.wait_for_function("want => [...document.querySelectorAll('textarea')].some(e => e.value.includes(want))",
                           arg=target.latex[:20], timeout=90_000)
    # numbers at the pose: Ḋ - 2C is skew-symmetric
    page.get_by_text("evaluate at current pose", exact=True).click(force=True, timeout=TIMEOUT_MS)
    _wait_text(page, "skew-symmetric ✓")
    match = TRACEBACK.search(page_text(page))
    assert match is None, "a traceback reached the page"


def test_bad_instructor_input_shows_a_message_not_a_traceback(planar_app, new_page):
    page = new_page()
    open_app(page, planar_app.url, sliders=PLANAR.n)
    open_tab(page, "Drives")
    area = page.locator("xpath=//label[normalize-space(.)='D(q)']"
                        "/ancestor::div[contains(concat(' ', @class, ' '), ' mantine-Flex-root ')][1]//textarea")
    area.wait_for(state="visible", timeout=TIMEOUT_MS)
    area.fill("[[1, 0], [1, 1]]", timeout=TIMEOUT_MS)
    area.press("Tab", timeout=TIMEOUT_MS)          # leaving the box sends its value
    # viser sends a typed value debounced: if a click overtakes it, the old (valid) input is derived,
    # so click again until the message for the typed text shows (bounded; no timing is asserted)
    for attempt in range(3):
        _click(page, "Derive from this input")
        try:
            _wait_text(page, "must be symmetric: d12 and d21 differ", timeout=20_000)
            break
        except Exception:  # noqa: BLE001
            if attempt == 2:
                page.screenshot(path="/tmp/dynshots/instr_fail.png", timeout=180_000)
                raise
    assert TRACEBACK.search(page_text(page)) is None


def _ur5_numbers_follow(page, q5_deg: float) -> None:
    """The Derivation tab is open: its UR5 numbers show the pose, then follow a move of q5; g(q)
    (RNEA at rest, computed here) is among them."""
    import numpy as np  # noqa: PLC0415

    from robots import dynamics  # noqa: PLC0415
    from tests.support.browser import set_slider  # noqa: PLC0415

    ur5 = robots.load("ur5")
    _wait_text(page, "NUMBERS at the slider pose")
    set_slider(page, f"q5 ({ur5.dh[4].name}) [deg]", q5_deg)
    q = np.array(ur5.home, float)
    q[4] = np.radians(q5_deg)
    degrees = ", ".join(f"{np.degrees(x):.1f}°" for x in q)
    _wait_text(page, f"q = ({degrees})")
    g = dynamics.rnea(ur5, q, np.zeros(6), np.zeros(6))
    _wait_text(page, f"{g[1]:.3f}".replace("-", "−"))


def test_the_ur5_derivation_numbers_appear_when_the_tab_is_opened_and_follow_the_pose(app, new_page):
    """The numbers are computed only while the page shows the Derivation tab (the page reports its
    tab, ``session.shown_tab``): opened after a move, the tab shows that pose, and follows the next."""
    page = new_page(width=1600, height=1000)
    open_app(page, app.url, sliders=6)
    open_tab(page, "Derivation")
    _ur5_numbers_follow(page, 25.0)
    open_tab(page, "Lesson")
    open_tab(page, "Derivation")
    _ur5_numbers_follow(page, -40.0)
    assert TRACEBACK.search(page_text(page)) is None


def test_the_ur5_derivation_numbers_on_a_phone(app, browser):
    """On a phone both panels are one bottom sheet: the tab reporter runs there too."""
    context = browser.new_context(viewport={"width": 390, "height": 844}, is_mobile=True, has_touch=True,
                                  device_scale_factor=2)
    try:
        page = context.new_page()
        open_app(page, app.url, sliders=0)
        open_phone_sheet(page)
        # the notebook is a collapsed section of the sheet, below the controls: its header lists the tabs
        head = page.locator("p", has_text="Lesson · Derivation").first
        head.evaluate("e => e.scrollIntoView({block: 'center'})", timeout=TIMEOUT_MS)
        head.wait_for(state="visible", timeout=TIMEOUT_MS)
        strip = page.get_by_role("tab", name="Derivation", exact=True).filter(visible=True)
        for _ in range(10):   # a tap that lands while the sheet still moves is lost: tap again
            if strip.count():
                break
            if head.is_visible():
                head.click(force=True, timeout=TIMEOUT_MS)
            page.wait_for_timeout(1000)
        open_tab(page, "Derivation")
        _wait_text(page, "NUMBERS at the slider pose")
    finally:
        context.close()
