"""Screenshots of the real app for the README, taken in Debian's headless Chromium at three sizes.

Starts ``python -m app`` on a free loopback port and writes into ``docs/screenshots/``:

* ``desk_1600x1000_ur5_wrist.png``: the UR5 after "Jump to wrist singularity" (the wrist links in
  red, axes 4 and 6 drawn, the readout naming sin q5 = 0) beside the notebook's Matrices tab;
* ``desk_1600x1000_2r_derivation.png``: the planar 2R's whole Euler-Lagrange derivation in the
  notebook, the current step (a Christoffel symbol) marked and its links lit in 3D;
* ``projector_1280x720_lesson.png``: a lesson exercise after "Check" on a 1280x720 projector, the
  student's matrix shown back with the wrong entry marked;
* ``phone_390x844.png``: a phone: the arm in full view, viser's bottom sheet closed to its bar;
* ``ur5_ik_ghosts.png``: the eight analytic IK solutions of a UR5 pose as ghost arms, with their table
  (:func:`take_ik_ghosts`);
* ``planar2r_ellipsoids.png``: the velocity and force ellipses and a 10 N force at the tool of the 2R
  with τ = Jᵀ F (:func:`take_ellipsoids`).

Every step waits for a DOM condition (software WebGL renders in bursts).  Needs /usr/bin/chromium.
Run: ``python scripts/screenshots.py [--out docs/screenshots]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tests.support import app_process  # noqa: E402
from tests.support.browser import (  # noqa: E402
    CHROMIUM,
    TIMEOUT_MS,
    ConsoleLog,
    choose_option,
    click_button,
    launch,
    open_app,
    open_tab,
    slider_row,
    wait_slider_count,
    wait_text_containing,
)

SHOT_TIMEOUT_MS = 180_000
"""A screenshot waits for a rendered frame; with software WebGL on a busy machine that can take long."""
WAIT_MS = 180_000


PHONE_SHEET_CLOSED = """() => { if (!window.dhCanvasGuard) return false;
    for (const p of document.querySelectorAll('.mantine-Paper-root')) {
        if (getComputedStyle(p).position === 'fixed') return p.getBoundingClientRect().height < 80; }
    return false; }"""
"""The phone's bottom sheet is closed (``app.page_scripts`` closes it once the page has loaded)."""


def _settle(page) -> None:
    """Wait for two animation frames, so the 3D view has drawn the latest state."""
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def _dismiss_notifications(page) -> None:
    """Close viser's "Software WebGL rendering detected" toast (it would cover the scene)."""
    page.wait_for_timeout(500)
    close = page.locator(".mantine-Notification-root button")
    for i in range(close.count()):
        close.nth(i).click(force=True, timeout=TIMEOUT_MS)
    page.wait_for_function(
        "() => document.querySelectorAll('.mantine-Notification-root').length === 0", timeout=TIMEOUT_MS
    )


def _shot(page, path: Path) -> Path:
    _settle(page)
    page.screenshot(path=str(path), timeout=SHOT_TIMEOUT_MS)
    print(f"wrote {path}")
    return path


def _wait_text(page, needle: str) -> None:
    page.wait_for_function("n => document.body.innerText.includes(n)", arg=needle, timeout=WAIT_MS)


def _page(browser, width: int, height: int, url: str, sliders: int, **kwargs):
    page = browser.new_page(viewport={"width": width, "height": height}, **kwargs)
    ConsoleLog().attach(page)
    open_app(page, url, sliders=sliders)
    wait_text_containing(page, "det J")
    _dismiss_notifications(page)
    return page


def take(out: Path) -> list[Path]:
    from playwright.sync_api import sync_playwright

    out.mkdir(parents=True, exist_ok=True)
    written = []
    with app_process.running_app() as app, sync_playwright() as playwright:
        browser = launch(playwright)
        try:
            # 1600x1000: the UR5 at its wrist singularity beside the Matrices tab
            page = _page(browser, 1600, 1000, app.url, 6)
            click_button(page, "Jump to wrist singularity")
            wait_text_containing(page, "det J", "singular", "wrist")
            open_tab(page, "Matrices")
            page.wait_for_function("() => [...document.querySelectorAll('.dh-math math')].length >= 3", timeout=WAIT_MS)
            written.append(_shot(page, out / "desk_1600x1000_ur5_wrist.png"))

            # 1600x1000: the planar 2R's whole derivation, a Christoffel symbol marked
            choose_option(page, "Robot", "planar2r")
            wait_slider_count(page, 2)
            open_tab(page, "Derivation")
            _wait_text(page, "steps below")
            choose_option(page, "Current step", _derivation_step("Christoffel symbol c_121 = c_211"))
            page.wait_for_function("() => { const e = document.querySelector('.dh-step.dh-current');"
                                   " return e && e.innerText.includes('c121'); }", timeout=WAIT_MS)
            written.append(_shot(page, out / "desk_1600x1000_2r_derivation.png"))
            page.close()

            # 1280x720 projector: an exercise checked, the wrong entry marked
            page = _page(browser, 1280, 720, app.url, 6)
            open_tab(page, "Lesson")
            choose_option(page, "Step", _lesson_step(0, "The general A matrix"))
            _wait_text(page, "The general A matrix")
            box = slider_row(page, "Answer").locator("textarea")
            box.wait_for(state="visible", timeout=TIMEOUT_MS)
            box.fill("[[cos(theta), -sin(theta)*cos(alpha), sin(theta)*sin(alpha), a*cos(theta)],\n"
                     " [sin(theta), cos(theta)*cos(alpha), cos(theta)*sin(alpha), a*sin(theta)],\n"
                     " [0, sin(alpha), cos(alpha), d],\n [0, 0, 0, 1]]", timeout=TIMEOUT_MS)
            box.press("Tab", timeout=TIMEOUT_MS)
            click_button(page, "Check")
            page.wait_for_function("() => { const f = document.querySelector('.dh-feedback');"
                                   " return f && f.querySelector('math'); }", timeout=WAIT_MS)
            written.append(_shot(page, out / "projector_1280x720_lesson.png"))
            page.close()

            # a phone: the bottom sheet closed once the page is up (its bar peeks), the arm in full view
            page = _page(browser, 390, 844, app.url, 0, is_mobile=True, has_touch=True, device_scale_factor=2)
            page.wait_for_function(PHONE_SHEET_CLOSED, timeout=WAIT_MS)
            written.append(_shot(page, out / "phone_390x844.png"))
            page.close()
        finally:
            browser.close()
    return written


def _derivation_step(title: str) -> str:
    """The "Current step" option of the planar 2R's derivation step titled ``title``."""
    import robots  # noqa: PLC0415
    from app import dyn_model, mathview  # noqa: PLC0415

    step = next(s for s in dyn_model.robot_model(robots.load("planar2r")).steps if s.title == title)
    return mathview.plain_title(step.label)


def _lesson_step(lesson: int, title: str) -> str:
    """The "Step" option of the lesson step titled ``title``."""
    from lessons import load_lessons  # noqa: PLC0415

    steps = list(load_lessons())[lesson].steps
    return next(f"{k + 1}. {s.title}" for k, s in enumerate(steps) if s.title == title)


def _scroll_click(page, text: str) -> None:
    """Click the element whose text is ``text`` (a folder title, a checkbox label) after scrolling its
    panel to it (a docked panel scrolls by itself; Playwright's own scrolling does not reach it)."""
    el = page.get_by_text(text, exact=True).first
    el.wait_for(state="attached", timeout=TIMEOUT_MS)
    el.evaluate("e => e.scrollIntoView({block: 'center'})")
    el.wait_for(state="visible", timeout=TIMEOUT_MS)
    el.click(force=True, timeout=TIMEOUT_MS)


def _set_joints(page, arm_name: str, degrees) -> None:
    import robots  # noqa: PLC0415

    from tests.support.browser import set_slider  # noqa: PLC0415

    arm = robots.load(arm_name)
    for k, value in enumerate(degrees):
        name = arm.dh[arm.joint_rows[k]].name
        set_slider(page, f"q{k + 1} ({name}) [deg]" if name else f"q{k + 1} [deg]", value)


def take_ik_ghosts(out: Path) -> Path:
    """``ur5_ik_ghosts.png``: the UR5 at (20, -100, 80, -60, -70, 30) deg with its 8 IK ghosts."""
    from playwright.sync_api import sync_playwright

    out.mkdir(parents=True, exist_ok=True)
    path = out / "ur5_ik_ghosts.png"
    with app_process.running_app() as app, sync_playwright() as playwright:
        browser = launch(playwright)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            open_app(page, app.url, sliders=6)
            _dismiss_notifications(page)
            _set_joints(page, "ur5", (20, -100, 80, -60, -70, 30))
            _scroll_click(page, "Show IK ghosts")
            wait_text_containing(page, "8 solutions", "shoulder")
            page.get_by_text("8 solutions", exact=True).first.evaluate("e => e.scrollIntoView({block: 'start'})")
            _shot(page, path)
        finally:
            browser.close()
    return path


def take_ellipsoids(out: Path) -> Path:
    """``planar2r_ellipsoids.png``: the 2R at (30, 60) deg, velocity and force ellipses, F = (0, -10) N."""
    from playwright.sync_api import sync_playwright

    out.mkdir(parents=True, exist_ok=True)
    path = out / "planar2r_ellipsoids.png"
    with app_process.running_app(robot="planar2r") as app, sync_playwright() as playwright:
        browser = launch(playwright)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            open_app(page, app.url, sliders=2)
            _dismiss_notifications(page)
            _set_joints(page, "planar2r", (30, 60))
            for label in ("Velocity ellipsoid", "Force ellipsoid", "Force at the tool (τ = Jᵀ F)"):
                _scroll_click(page, label)
            wait_text_containing(page, "σmin", "τ1 = -8.660 N m")   # (σ<sub>min</sub>, τ<sub>1</sub> read as text)
            page.get_by_text("Force at the tool (τ = Jᵀ F)", exact=True).first.evaluate(
                "e => e.scrollIntoView({block: 'start'})")
            _shot(page, path)
        finally:
            browser.close()
    return path


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "screenshots")
    args = parser.parse_args()
    if not CHROMIUM.exists():
        print(f"{CHROMIUM} is missing (apt-get install chromium)", file=sys.stderr)
        return 2
    take(args.out)
    take_ik_ghosts(args.out)
    take_ellipsoids(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
