"""The three regions as a person resizes them (issue #10), in headless Chromium.

* desk (1600x1000) and projector (1280x720): dragging the notebook's edge far into the 3D view, or
  the controls' edge, stops where the canvas still has 40 % of the window; nothing overlaps; a
  window made narrower gets its canvas share back;
* a phone (390x844, touch, device pixel ratio 2): viser's bottom sheet is closed when the page has
  loaded (only its bar peeks at the bottom), so the arm is in full view; a tap opens it, and open
  it leaves the upper 40 % of the view free.

What is measured is the drawn boxes (``getBoundingClientRect``) of the WebGL canvas and of the
docked regions, after real mouse drags on viser's own grips.  Every wait is on a DOM condition.
"""

from __future__ import annotations

import pytest

from app.page_scripts import MIN_CANVAS_SHARE
from tests.support.browser import PHONE_SHEET as SHEET
from tests.support.browser import TIMEOUT_MS, ConsoleLog, open_app

pytestmark = pytest.mark.browser

GEOMETRY = """() => {
    const r = e => { if (!e) return null; const b = e.getBoundingClientRect();
                     return {left: b.left, right: b.right, top: b.top, bottom: b.bottom, width: b.width, height: b.height}; };
    const canvas = [...document.querySelectorAll('canvas')].sort((a, b) => b.clientWidth - a.clientWidth)[0];
    return {canvas: r(canvas), notebook: r(document.querySelector('[data-dock-region=left]')),
            controls: r(document.querySelector('[data-dock-region=right]')), width: innerWidth, height: innerHeight};
}"""

CANVAS_SHARE_OK = """share => {
    const canvas = [...document.querySelectorAll('canvas')].sort((a, b) => b.clientWidth - a.clientWidth)[0];
    const l = document.querySelector('[data-dock-region=left]'), r = document.querySelector('[data-dock-region=right]');
    if (!canvas || !l || !r) return false;
    const c = canvas.getBoundingClientRect();
    return c.width >= share * innerWidth - 1 && l.getBoundingClientRect().right <= c.left + 1
        && c.right <= r.getBoundingClientRect().left + 1;
}"""


def _geometry(page) -> dict:
    return page.evaluate(GEOMETRY)


def _drag_grip(page, edge: str, dx: float) -> None:
    """A real mouse drag of the docked region's edge grip (``edge``: left = notebook, right = controls)
    by ``dx`` px, in steps, as a hand would."""
    grip = page.locator(f"[data-dock-region-resize={edge}] > div").first
    grip.wait_for(state="attached", timeout=TIMEOUT_MS)
    box = grip.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    steps = 20
    for k in range(1, steps + 1):
        page.mouse.move(x + dx * k / steps, y)
    page.mouse.up()
    page.wait_for_function("() => !document.querySelector('[data-dock-root][data-dock-resizing]')", timeout=TIMEOUT_MS)
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def _assert_layout(g: dict, what: str) -> None:
    canvas, notebook, controls = g["canvas"], g["notebook"], g["controls"]
    assert canvas["width"] >= MIN_CANVAS_SHARE * g["width"] - 1, f"{what}: the 3D view has less than 40 %: {g}"
    assert notebook["right"] <= canvas["left"] + 1, f"{what}: the notebook overlaps the canvas: {g}"
    assert canvas["right"] <= controls["left"] + 1, f"{what}: the controls overlap the canvas: {g}"
    assert notebook["width"] > 100 and controls["width"] > 100, f"{what}: a panel vanished: {g}"


@pytest.mark.parametrize("size", [(1600, 1000), (1280, 720)], ids=["1600x1000", "1280x720"])
def test_dragging_the_panel_edges_keeps_the_canvas_at_40_percent(app, new_page, size):
    width, height = size
    page = new_page(width=width, height=height)
    open_app(page, app.url, sliders=6)
    page.wait_for_function(CANVAS_SHARE_OK, arg=MIN_CANVAS_SHARE, timeout=TIMEOUT_MS)
    start = _geometry(page)
    _assert_layout(start, "at start")
    assert start["notebook"]["width"] >= 0.3 * width, f"the notebook starts narrow: {start}"

    _drag_grip(page, "left", width)               # the notebook's edge, far across the 3D view
    wide = _geometry(page)
    _assert_layout(wide, "notebook dragged wide")
    assert wide["canvas"]["width"] <= MIN_CANVAS_SHARE * width + 30, f"the drag stopped early: {wide}"

    _drag_grip(page, "left", -0.25 * width)       # and back: it follows the hand again
    back = _geometry(page)
    _assert_layout(back, "notebook dragged back")
    assert back["notebook"]["width"] < wide["notebook"]["width"] - 0.2 * width, f"the edge did not follow: {back}"

    _drag_grip(page, "right", -width)             # the controls' edge, far across the 3D view
    page.wait_for_function(CANVAS_SHARE_OK, arg=MIN_CANVAS_SHARE, timeout=TIMEOUT_MS)
    _assert_layout(_geometry(page), "controls dragged wide")


def test_a_narrower_window_gives_the_canvas_its_share_back(app, new_page):
    page = new_page(width=1600, height=1000)
    open_app(page, app.url, sliders=6)
    page.wait_for_function(CANVAS_SHARE_OK, arg=MIN_CANVAS_SHARE, timeout=TIMEOUT_MS)
    _drag_grip(page, "left", 1600)                # the notebook as wide as it may be ...
    page.set_viewport_size({"width": 1100, "height": 800})  # ... then the window shrinks
    page.wait_for_function(CANVAS_SHARE_OK, arg=MIN_CANVAS_SHARE, timeout=TIMEOUT_MS)
    _assert_layout(_geometry(page), "after the window shrank")




def test_phone_bottom_sheet_peeks_and_leaves_the_arm_in_view(app, browser):
    context = browser.new_context(viewport={"width": 390, "height": 844}, is_mobile=True, has_touch=True,
                                  device_scale_factor=2)
    log = ConsoleLog()
    try:
        page = context.new_page()
        log.attach(page)
        open_app(page, app.url, sliders=0)
        # closed once the page is up: only the bar ("Connected") peeks at the bottom
        page.wait_for_function(f"() => {{ const s = ({SHEET})(); return s !== null && s.height <= s.bar + 12 "
                               "&& s.text.includes('Connected'); }", timeout=TIMEOUT_MS)
        sheet = page.evaluate(SHEET)
        assert sheet["bottom"] <= sheet["viewport"] + 1 and sheet["top"] >= 0.85 * sheet["viewport"], sheet
        canvas = _geometry(page)["canvas"]
        assert canvas["height"] >= 0.95 * 844 and canvas["width"] >= 0.95 * 390, f"the 3D view is not the page: {canvas}"
        # a tap on the bar opens it; open, it leaves the upper 40 % of the view to the arm
        page.get_by_text("Connected", exact=True).first.click(force=True, timeout=TIMEOUT_MS)
        page.wait_for_function(f"() => {{ const s = ({SHEET})(); return s !== null && s.height > 3 * s.bar; }}",
                               timeout=TIMEOUT_MS)
        page.wait_for_function("() => document.querySelectorAll('[role=slider]').length >= 6", timeout=TIMEOUT_MS)
        opened = page.evaluate(SHEET)
        assert opened["top"] >= 0.4 * opened["viewport"] - 1, f"the open sheet covers the upper part: {opened}"
    finally:
        context.close()
    assert log.errors == [], log.errors


WIDE_LINES = """() => { const out = [];
    for (const box of document.querySelectorAll('.dh-step .dh-math')) {
        const r = box.getBoundingClientRect();
        for (const m of box.querySelectorAll('math')) {
            const b = m.getBoundingClientRect();
            if (b.right > r.right + 1) out.push({step: box.parentElement.id, width: b.width, box: r.width,
                                                  matrix: m.querySelector('mtable') !== null,
                                                  scrolls: ['auto', 'scroll'].includes(getComputedStyle(box).overflowX)});
        }
    }
    return out; }"""


def test_long_derivation_lines_wrap_in_the_notebook(app, new_page):
    """At 1280x720 a long sum of the 2R's derivation (d/dt dL/dqd1, the equations of motion) breaks
    into several lines inside the notebook; only a matrix may be wider, in its own scroll box."""
    from tests.support.browser import choose_option, open_tab, wait_slider_count

    page = new_page(width=1280, height=720)
    open_app(page, app.url, sliders=6)
    choose_option(page, "Robot", "planar2r")
    wait_slider_count(page, 2)
    open_tab(page, "Derivation")
    page.wait_for_function("() => document.body.innerText.includes('steps below')", timeout=120_000)
    wide = page.evaluate(WIDE_LINES)
    assert all(w["matrix"] and w["scrolls"] for w in wide), f"derivation lines wider than the notebook: {wide}"
    # the long ones really wrapped: some equation is drawn on more than one line of its box
    rows = page.evaluate("""() => [...document.querySelectorAll('.dh-wrap')].map(w => {
        const tops = new Set([...w.querySelectorAll('math')].map(m => Math.round(m.getBoundingClientRect().top / 8)));
        return tops.size; })""")
    assert rows and max(rows) >= 2, f"no long sum wrapped onto a second line: {rows}"
