"""The Dynamics tab in headless Chromium: derive the planar 2R, reach a Christoffel symbol, see MathML.

Expected text comes from the derivation itself (``app.dyn_model.robot_model``), not from the page.
Clicks are real forced clicks (``click_button``; software WebGL keeps the page re-rendering, so Playwright's
"stable element" wait can stall); every wait is on a DOM condition, nothing measures time.
"""

from __future__ import annotations

import pytest

import robots
from app import dyn_model
from tests.support.browser import TIMEOUT_MS, TRACEBACK, click_button, open_app, open_tab, page_text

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
    # every step is in the document at once, with its anchor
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
    # the step's LaTeX is there to copy
    assert page.locator("textarea").evaluate_all(
        "(els, want) => els.some(e => e.value.includes(want))", target.latex[:20])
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
