"""The views beyond the exam in headless Chromium: the IK ghosts (one translucent arm per analytic
solution, their table, the picker graded), the ellipsoids and τ = J_vᵀ F with units, the modified-DH
frames, and a computed-torque run with its plots and the real-time factor.  Expected numbers come
from robots (fk, analytic IK, J_v) in the test, not from the page.  Every wait is on a DOM or scene
condition."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robots
from robots.ik import analytic, branches, closest
from tests.support.browser import (SceneWatch, TIMEOUT_MS, TRACEBACK, click_button, open_app, open_tab,
                                   page_text, set_slider, slider_row, wait_text_containing)

pytestmark = pytest.mark.browser

UR5 = robots.load("ur5")
POSE_DEG = (20, -100, 80, -60, -70, 30)
WAIT_MS = 120_000


def _until(page, predicate, what: str, timeout_ms: int = WAIT_MS) -> None:
    for _ in range(timeout_ms // 250):
        if predicate():
            return
        page.wait_for_timeout(250)
    raise AssertionError(f"not seen within {timeout_ms / 1000:g} s: {what}; the page's text ends:\n"
                         + page_text(page)[-1500:])


def _tick(page, label: str) -> None:
    """Tick the checkbox labelled ``label`` (scrolling the docked panel to it) and make sure it took.

    A click on a control panel that is still laying out (a table above it just grew, the readout
    changed height) can land beside the label on a loaded machine and is then lost: the click is
    repeated until the checkbox itself shows the tick (it does at once in the page)."""
    el = page.get_by_text(label, exact=True).first
    el.wait_for(state="attached", timeout=TIMEOUT_MS)
    box = page.locator(f"input[type=checkbox][id='{el.get_attribute('for', timeout=TIMEOUT_MS)}']")
    for _ in range(10):
        if box.is_checked(timeout=TIMEOUT_MS):
            return
        el.evaluate("e => e.scrollIntoView({block: 'center'})", timeout=TIMEOUT_MS)
        el.wait_for(state="visible", timeout=TIMEOUT_MS)
        el.click(force=True, timeout=TIMEOUT_MS)
        try:
            page.wait_for_function("b => b.checked", arg=box.element_handle(timeout=TIMEOUT_MS), timeout=5_000)
        except Exception:  # noqa: BLE001 - playwright's TimeoutError: the click was lost, click again
            continue
    assert box.is_checked(timeout=TIMEOUT_MS), f"the checkbox {label!r} did not take a click"


def _choose(page, label: str, option: str) -> None:
    """Pick ``option`` in the dropdown labelled ``label`` and make sure it took (see :func:`_tick`): a
    click on the select that does not open it is followed by the keyboard (ArrowDown opens it)."""
    field = slider_row(page, label).locator("input.mantine-Select-input").first
    for _ in range(5):
        if field.input_value(timeout=TIMEOUT_MS) == option:
            return
        field.evaluate("e => e.scrollIntoView({block: 'center'})", timeout=TIMEOUT_MS)
        field.click(force=True, timeout=TIMEOUT_MS)
        try:
            page.get_by_role("option").first.wait_for(timeout=3_000)
        except Exception:  # noqa: BLE001 - playwright's TimeoutError: open it with the keyboard
            field.press("ArrowDown", timeout=TIMEOUT_MS)
        choice = page.get_by_role("option", name=option, exact=True)
        choice.wait_for(timeout=TIMEOUT_MS)
        choice.click(force=True, timeout=TIMEOUT_MS)
        try:
            page.wait_for_function("([e, want]) => e.value === want",
                                   arg=[field.element_handle(timeout=TIMEOUT_MS), option], timeout=5_000)
        except Exception:  # noqa: BLE001 - not taken: again
            continue
    assert field.input_value(timeout=TIMEOUT_MS) == option, f"{label!r} did not take {option!r}"


def _visible_text(page, needle: str) -> bool:
    """An element showing ``needle`` lies inside the viewport after scrolling to it (not clipped away)."""
    return page.evaluate("""(needle) => {
        const els = [...document.querySelectorAll('body *')].filter(e => e.children.length === 0 && (e.innerText || '').includes(needle));
        if (!els.length) return false;
        const e = els[0]; e.scrollIntoView({block: 'center'});
        const r = e.getBoundingClientRect();
        return r.width > 0 && r.height > 0 && r.top >= 0 && r.bottom <= innerHeight && r.left >= 0 && r.right <= innerWidth;
    }""", needle)


def test_ik_ghosts_ellipsoids_and_statics_on_the_ur5(app, new_page):
    page = new_page(width=1600, height=1000)
    scene = SceneWatch.attach(page)
    open_app(page, app.url, sliders=6)
    for k, value in enumerate(POSE_DEG):
        set_slider(page, f"q{k + 1} ({UR5.dh[k].name}) [deg]", value)
    q = np.radians(POSE_DEG)
    sols = analytic(UR5, robots.fk(UR5, q)[-1])
    assert len(sols) == 8

    _tick(page, "Show IK ghosts")
    wait_text_containing(page, "8 solutions")
    _until(page, lambda: _visible_text(page, "8 solutions"), "the '8 solutions' line on screen")  # (the panel may still move)
    ghosts = lambda: [n for n, v in scene.nodes().items()  # noqa: E731
                      if n.startswith("/views/ik_ghosts/frame0/ghost") and v["type"] == "MeshMessage" and scene.shown(n)]
    _until(page, lambda: len(ghosts()) == 8, "eight ghost arms in the 3D view")
    numbers = lambda: {x for t in scene.labels() for x in t.split(" · ") if x.isdigit()}  # noqa: E731
    _until(page, lambda: numbers() == {str(k) for k in range(1, 9)}, "the ghosts' numbers 1..8 as 3D labels")
    for s in sols:   # every branch is named in the table
        wait_text_containing(page, ", ".join(branches(UR5, s)))
    own = closest(UR5, sols, q)
    _choose(page, "The robot is in", f"{own + 1}: {', '.join(branches(UR5, sols[own]))}")
    for _ in range(5):  # (a lost click, see _tick: checking twice is harmless)
        click_button(page, "Check my pick")
        try:
            page.wait_for_function("() => /Right: the robot is in|Not that one/.test(document.body.innerText)",
                                   timeout=10_000)
            break
        except Exception:  # noqa: BLE001 - playwright's TimeoutError
            continue
    wait_text_containing(page, "Right: the robot is in solution")

    _tick(page, "Velocity ellipsoid")
    _tick(page, "Force at the tool (τ = Jᵀ F)")
    Jv = robots.jacobian(UR5, q)[:3]
    tau = Jv.T @ np.array([0.0, 0.0, -10.0])          # the default force: a 10 N weight
    smin = np.linalg.svd(Jv, compute_uv=False).min()
    # The statics line of the page's visible text (body innerText, where τ<sub>1</sub> reads τ1)
    # carries every τ_i with its unit.
    expected = [f"τ{k + 1} = {(0.0 if abs(t) < 5e-4 else t):.3f} N m" for k, t in enumerate(tau)]
    lines = lambda: [" ".join(line.replace("\xa0", " ").split()) for line in page_text(page).splitlines()]  # noqa: E731
    _until(page, lambda: any("τ = Jvᵀ F:" in line and all(x in line for x in expected) for line in lines()),
           f"the statics line {expected}")
    _until(page, lambda: f"σmin = {smin:.4g}" in page_text(page), "σ with subscript min as the distance to a singularity")
    _until(page, lambda: scene.shown("/views/ellipsoids/frame0/velocity") and scene.shown("/views/ellipsoids/frame0/force_arrow"),
           "the velocity ellipsoid and the force arrow")
    assert TRACEBACK.search(page_text(page)) is None


def test_modified_frames_and_a_controlled_trajectory_on_the_2r(app, new_page):
    page = new_page(width=1600, height=1000)
    scene = SceneWatch.attach(page)
    open_app(page, app.url, sliders=6)
    _choose(page, "Robot", "planar2r")
    _until(page, lambda: any(n.startswith("/views/ik_ghosts/frame0") for n in scene.nodes()), "the 2R's views")
    _choose(page, "Frames of", "both")
    _until(page, lambda: "{1}′ Craig" in scene.labels(), "the modified frames' labels")
    open_tab(page, "Trajectory")
    click_button(page, "Run")
    text = wait_text_containing(page, "Largest |e|")
    worst = [float(x.rstrip("°")) for x in text.split("Largest |e|:")[1].replace("q1", "").replace("q2", "").split(",")]
    assert max(worst) < 0.05, text           # the arm's own model tracks to hundredths of a degree
    wait_text_containing(page, "× real time")
    assert page.evaluate("() => [...document.querySelectorAll('svg[aria-label]')].filter(s => "
                         "s.getAttribute('aria-label').startsWith('tracking error') && s.getBoundingClientRect().width > 0).length") == 1
    assert TRACEBACK.search(page_text(page)) is None
