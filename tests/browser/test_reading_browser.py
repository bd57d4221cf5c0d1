"""The 3D view follows the reading, and the projector preset (issue #10), in headless Chromium.

* a Derivation step that talks about a vector draws it on the arm (step 1, the centre of mass of
  link 1: the arrow r_c1 with its label; step 3, the angular velocity of link 1: the joint axis
  z_0) and the previous step's drawing goes;
* a Lesson step that changes the robot or the pose reframes the camera on the arm: new camera
  messages arrive, looking at a point of the new arm;
* the notebook's "projector" text size sets the math larger than the desk size (by the preset's
  factor) and no formula box is clipped.

The 3D scene and the camera commands are read from the page's own websocket frames (``SceneWatch``): 3D labels are drawn in WebGL, not in the DOM.  Every wait is on a condition.
"""

from __future__ import annotations

import numpy as np
import pytest

import robots
from app import dyn_model, mathview
from app.views.overlays import TEXT_SIZES
from lessons import load_lessons, load_library
from tests.support.browser import (
    TIMEOUT_MS,
    SceneWatch,
    choose_option,
    open_app,
    open_folder,
    open_tab,
    slider_row,
    until,
    wait_slider_count,
)

pytestmark = pytest.mark.browser

PLANAR = robots.load("planar2r")
WAIT_MS = 120_000


def _derivation_option(number: int) -> str:
    step = next(s for s in dyn_model.robot_model(PLANAR).steps if s.number == number)
    return mathview.plain_title(step.label)


def test_a_derivation_step_draws_what_it_talks_about(planar_app, new_page):
    page = new_page(width=1600, height=1000)
    scene = SceneWatch.attach(page)
    open_app(page, planar_app.url, sliders=PLANAR.n)
    open_tab(page, "Derivation")
    page.wait_for_function("() => document.body.innerText.includes('steps below')", timeout=WAIT_MS)
    com = "to the centre of mass of link 1"
    choose_option(page, "Current step", _derivation_option(1))
    until(page, lambda: com in scene.labels(), "the arrow to the centre of mass of link 1")
    drawn = [n for n, v in scene.nodes().items() if n.startswith("/views/derivation/") and scene.shown(n)]
    assert drawn, "no drawing of the step in the 3D view"
    choose_option(page, "Current step", _derivation_option(3))   # angular velocity of link 1: the axis z_0
    until(page, lambda: "z₀" in scene.labels() and com not in scene.labels(), "z0 drawn, r_c1 gone")
    open_tab(page, "Lesson")        # the Lesson's own drawing is on the arm then: the step's vectors go
    until(page, lambda: "z₀" not in scene.labels(), "the derivation's z0 gone while the Lesson tab is shown")
    open_tab(page, "Derivation")
    until(page, lambda: "z₀" in scene.labels(), "z0 drawn again with the Derivation tab")


def test_a_lesson_step_that_changes_robot_or_pose_reframes_the_camera(planar_app, new_page):
    lessons = list(load_lessons(library=load_library()))
    k = next(i for i, x in enumerate(lessons) if x.title == "Jacobian and singularities")
    lesson = lessons[k]
    ur5_step = next(j for j, st in enumerate(lesson.steps) if st.title == "The UR5: three families")
    wrist_step = next(j for j, st in enumerate(lesson.steps) if st.title == "Wrist singularity")
    assert lesson.steps[wrist_step].pose is not None
    page = new_page(width=1600, height=1000)
    camera = SceneWatch.attach(page)
    open_app(page, planar_app.url, sliders=PLANAR.n)
    open_tab(page, "Lesson")
    choose_option(page, "Lesson", f"{k + 1}. {lesson.title}")
    before = len(camera.look_at)
    choose_option(page, "Step", f"{ur5_step + 1}. {lesson.steps[ur5_step].title}")   # a new robot: the UR5
    wait_slider_count(page, 6)
    until(page, lambda: len(camera.look_at) > before, "a camera move after the robot switch")
    ur5 = robots.load("ur5")
    size = float(np.linalg.norm(robots.fk(ur5, ur5.home)[:, :3, 3], axis=1).max())   # the arm's own reach
    assert np.linalg.norm(camera.look_at[-1]) <= 1.5 * size, f"the camera looks away from the UR5: {camera.look_at[-1]}"
    # the student turns the view away (a drag on the canvas orbits the camera) ...
    box = page.locator("canvas").first.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 11):
        page.mouse.move(x + 25 * k, y + 5 * k)
    page.mouse.up()
    page.wait_for_timeout(1500)   # the client reports its camera (throttled); not a timing assertion
    before = len(camera.camera_position)
    # ... and the next step (same robot, a new pose) brings the arm back into view
    choose_option(page, "Step", f"{wrist_step + 1}. {lesson.steps[wrist_step].title}")
    until(page, lambda: len(camera.camera_position) > before, "a camera move after the step's new pose")


def test_projector_text_size_sets_larger_math_that_is_not_clipped(planar_app, new_page):
    page = new_page(width=1280, height=720)
    open_app(page, planar_app.url, sliders=PLANAR.n)
    open_tab(page, "Derivation")
    page.wait_for_function("() => document.body.innerText.includes('steps below')"
                           " && document.querySelector('.dh-step .dh-math math')", timeout=WAIT_MS)
    sizes = """() => [...document.querySelectorAll('.dh-step .dh-math')].map(b => {
        const r = b.getBoundingClientRect(), m = b.querySelector('math');
        const nb = document.querySelector('[data-dock-region=left]').getBoundingClientRect();
        return {font: m ? parseFloat(getComputedStyle(m).fontSize) : 0, right: r.right, notebook: nb.right,
                scroll: b.scrollWidth, client: b.clientWidth, overflow: getComputedStyle(b).overflowX}; })"""
    desk = page.evaluate(sizes)
    row = slider_row(page, "Text size")                         # in the View folder, which starts closed
    open_folder(page, "View", row)
    projector = next(name for name in TEXT_SIZES if name.startswith("projector"))
    # a plain (not forced) click: Playwright waits until the dropdown can take it
    row.locator("input.mantine-Select-input").click(timeout=TIMEOUT_MS)
    page.get_by_role("option", name=projector, exact=True).click(timeout=TIMEOUT_MS)
    factor = TEXT_SIZES[projector]
    page.wait_for_function("([f, desk]) => { const m = document.querySelector('.dh-step .dh-math math');"
                           " return m && parseFloat(getComputedStyle(m).fontSize) >= f * desk - 0.5; }",
                           arg=[factor, desk[0]["font"]], timeout=WAIT_MS)
    big = page.evaluate(sizes)
    assert len(big) == len(desk)
    for d, b in zip(desk, big):
        assert b["font"] >= factor * d["font"] - 0.5 and b["font"] >= 22, (d, b)
        assert b["right"] <= b["notebook"] + 1, f"a formula box sticks out of the notebook: {b}"
        assert b["scroll"] <= b["client"] + 1 or b["overflow"] in ("auto", "scroll"), f"a formula is clipped: {b}"
