"""The notebook beside the 3D view (issue #10), as a person sees it in headless Chromium.

* layout at 1600x1000 and 1280x720: the notebook docked left, the canvas right of it and at least
  40 % of the window, nothing overlapping; the whole planar 2R derivation (all eight c_ijk, D(q)
  with d_11, d_12, d_22) is in the notebook at once, its formulas at least 16 px, none clipped;
* the UR5's symbolic T_0^6 and J fully readable (wider than the notebook: they scroll inside
  their own box, which is inside the notebook);
* after "Check" the feedback is in view without scrolling, right under the button; a wrong matrix
  answer comes back as MathML with the wrong entries coloured;
* the name field: a correct answer under a name is saved and restored in a new tab;
* lesson 2: a correct DH table answer draws the student's arm ("your table") and counts as solved;
* switching robot leaves nothing of the previous robot's views (drive drawings, torques).

Expected texts come from the models (``robots``, ``lessons``), not from the page.  Every wait is
on a DOM condition; nothing measures time.
"""

from __future__ import annotations

import os
import re

import pytest

import robots
from lessons import load_lessons, load_library
from tests.support import app_process
from tests.support.browser import (
    TIMEOUT_MS,
    SceneWatch,
    choose_option,
    click_button,
    open_app,
    open_tab,
    page_text,
    slider_labels,
    slider_row,
    text_containing,
    until,
    wait_slider_count,
)

pytestmark = pytest.mark.browser

PLANAR = robots.load("planar2r")
WAIT_MS = 120_000
"""Derivations and checks run in worker processes; on a loaded machine they take a while."""


@pytest.fixture(scope="module")
def planar_app(tmp_path_factory):
    """The app on the planar 2R, its progress in a temporary directory."""
    old = os.environ.get("DH_PROGRESS_DIR")
    os.environ["DH_PROGRESS_DIR"] = str(tmp_path_factory.mktemp("progress"))
    try:
        with app_process.running_app(robot="planar2r") as running:
            yield running
    except app_process.AppStartError as error:
        pytest.fail(str(error), pytrace=False)
    finally:
        if old is None:
            os.environ.pop("DH_PROGRESS_DIR", None)
        else:
            os.environ["DH_PROGRESS_DIR"] = old


def _wait_text(page, needle: str, timeout: int = WAIT_MS) -> None:
    page.wait_for_function("n => document.body.innerText.includes(n)", arg=needle, timeout=timeout)


def _regions(page) -> dict:
    """Bounding boxes of the canvas and of the visible notebook (the tab list's panel)."""
    return page.evaluate("""() => {
        const r = e => { const b = e.getBoundingClientRect(); return {x: b.left, right: b.right, y: b.top, bottom: b.bottom, w: b.width}; };
        const canvas = [...document.querySelectorAll('canvas')].sort((a, b) => b.width - a.width)[0];
        const tab = [...document.querySelectorAll('[role=tab]')].find(t => t.textContent.trim() === 'Derivation');
        let panel = tab; while (panel && panel.getBoundingClientRect().height < 0.8 * innerHeight) panel = panel.parentElement;
        return {canvas: r(canvas), notebook: r(panel), width: innerWidth, height: innerHeight};
    }""")


def _set_text(page, label: str, text: str) -> None:
    """Type into the text box (single or multi-line) labelled ``label`` and leave it (viser sends on blur)."""
    box = slider_row(page, label).locator("textarea, input").first
    box.wait_for(state="visible", timeout=TIMEOUT_MS)
    box.fill(text, timeout=TIMEOUT_MS)
    box.press("Tab", timeout=TIMEOUT_MS)


def _lesson_step(page, lesson_index: int, step_title: str) -> None:
    """Open the Lesson tab on a lesson's step (through the dropdowns, as a student would)."""
    lessons = list(load_lessons(library=load_library()))
    lesson = lessons[lesson_index]
    open_tab(page, "Lesson")
    choose_option(page, "Lesson", f"{lesson_index + 1}. {lesson.title}")
    k = next(i for i, st in enumerate(lesson.steps) if st.title == step_title)
    choose_option(page, "Step", f"{k + 1}. {step_title}")
    _wait_text(page, step_title)


@pytest.mark.parametrize("size", [(1600, 1000), (1280, 720)], ids=["1600x1000", "1280x720"])
def test_the_whole_2r_derivation_is_in_the_notebook_beside_the_canvas(planar_app, new_page, size):
    from robots.dynamics import derive

    page = new_page(width=size[0], height=size[1])
    open_app(page, planar_app.url, sliders=PLANAR.n)
    open_tab(page, "Derivation")
    d = derive(PLANAR)
    _wait_text(page, "steps below")
    regions = _regions(page)
    canvas, notebook = regions["canvas"], regions["notebook"]
    assert notebook["x"] <= 10 and notebook["right"] <= canvas["x"] + 1, f"the notebook overlaps the canvas: {regions}"
    assert canvas["w"] >= 0.4 * regions["width"], f"the 3D view has less than 40 % of the width: {regions}"
    assert notebook["w"] >= 0.3 * regions["width"], f"the notebook is narrow: {regions}"

    document = page.evaluate("() => [...document.querySelectorAll('[id^=dh-step-]')].map(e => e.innerText)")
    text = " ".join(" ".join(document).split())
    n = PLANAR.n
    for i in range(1, n + 1):            # all eight Christoffel symbols, by their titles
        for j in range(1, n + 1):
            for k in range(1, n + 1):
                assert f"c{i}{j}{k}" in text.replace(" ", ""), f"c_{i}{j}{k} is not in the derivation"
    assert "Inertia matrix D(q)" in text
    for entry in ("d11", "d12", "d22"):        # D(q) whole: no entry hidden
        assert f"Entry {entry}" in text, f"D(q)'s {entry} is not in the derivation"
    assert len(document) >= len(d.steps)
    # no raw underscore in any visible label of the derivation
    assert "_" not in text, f"raw underscore in the derivation: {text[text.index('_') - 40:text.index('_') + 40]!r}"

    # the formulas: at least 16 px, every box inside the notebook (a wider formula scrolls in its box)
    boxes = page.evaluate("""() => [...document.querySelectorAll('.dh-step .dh-math')].map(b => {
        const r = b.getBoundingClientRect(), m = b.querySelector('math');
        return {left: r.left, right: r.right, scroll: b.scrollWidth, client: b.clientWidth,
                overflow: getComputedStyle(b).overflowX, font: m ? parseFloat(getComputedStyle(m).fontSize) : 99};
    })""")
    assert boxes, "no formula boxes in the derivation"
    for b in boxes:
        assert b["font"] >= 16, f"a formula is set at {b['font']} px"
        assert b["right"] <= notebook["right"] + 1, f"a formula box sticks out of the notebook: {b}"
        assert b["scroll"] <= b["client"] + 1 or b["overflow"] in ("auto", "scroll"), f"a formula is clipped: {b}"


def _wait_for_derivation(page, selector: str, title: str) -> None:
    """Wait until ``selector`` is on the page (a derivation's result); fail at once, with what the
    page says, if the derivation reports a failure, and name the status line at the time limit."""
    done = ("sel => document.querySelector(sel) !== null"
            " || [...document.querySelectorAll('.dh-math')].some(e => e.innerText.includes('failed:'))")
    try:
        page.wait_for_function(done, arg=selector, timeout=WAIT_MS)
    except Exception as exc:  # noqa: BLE001 - the timeout, with what a person would have seen
        selected = page.evaluate("() => [...document.querySelectorAll('[role=tab][aria-selected=true]')]"
                                 ".map(t => t.innerText)")
        raise AssertionError(f"{title}: no result within {WAIT_MS / 1000:g} s; the page shows: "
                             f"{text_containing(page, 'deriving') or text_containing(page, title)!r}; "
                             f"status line: {text_containing(page, 'Deriving') or text_containing(page, 'Ready')!r}; "
                             f"tabs selected: {selected}") from exc
    failure = text_containing(page, "failed:")
    assert page.locator(selector).count() > 0, f"{title}: the derivation failed: {failure!r}"


def test_ur5_symbolic_T_and_J_are_fully_readable(planar_app, new_page):
    page = new_page(width=1280, height=720)
    open_app(page, planar_app.url, sliders=PLANAR.n)
    choose_option(page, "Robot", "ur5")
    wait_slider_count(page, 6)
    open_tab(page, "Matrices")
    # The DH table comes from the background a moment after the tab opens and pushes the button down:
    # a person clicks once the page stands still (a forced click at the old spot hit the numbers above).
    page.wait_for_function("() => [...document.querySelectorAll('.dh-title')].some(t => t.innerText.startsWith("
                           "'DH table') && t.parentElement.querySelector('.dh-math table, .dh-math math'))",
                           timeout=WAIT_MS)
    click_button(page, "Derive symbolic Aᵢ, T, J")
    _wait_for_derivation(page, "[data-name=symbolic-J] math", "Symbolic")
    boxes = page.evaluate("""() => [...document.querySelectorAll('[data-name=symbolic-T], [data-name=symbolic-J]')]
        .map(t => { const b = t.querySelector('.dh-math'), m = b.querySelector('math'), r = b.getBoundingClientRect();
            b.scrollLeft = b.scrollWidth;
            const after = b.scrollLeft;
            return {title: t.dataset.name, left: r.left, right: r.right, client: b.clientWidth,
                    scroll: b.scrollWidth, math: m.getBoundingClientRect().width, overflow: getComputedStyle(b).overflowX,
                    reached: after + b.clientWidth >= b.scrollWidth - 1, font: parseFloat(getComputedStyle(m).fontSize)}; })""")
    titles = [b["title"] for b in boxes]
    assert titles == ["symbolic-T", "symbolic-J"], titles
    notebook = _regions(page)["notebook"]
    for b in boxes:
        assert b["font"] >= 16, b
        assert b["right"] <= notebook["right"] + 1, f"{b['title']}: its box sticks out of the notebook"
        if b["math"] > b["client"] + 1:   # wider than the notebook: it must scroll, to its very end
            assert b["overflow"] in ("auto", "scroll") and b["scroll"] >= b["math"] - 1 and b["reached"], b


def test_feedback_is_in_view_after_check_and_marks_the_wrong_entries(planar_app, new_page):
    page = new_page(width=1280, height=720)
    open_app(page, planar_app.url, sliders=PLANAR.n)
    _lesson_step(page, 0, "The general A matrix")
    answer = slider_row(page, "Answer").locator("textarea")
    answer.wait_for(state="visible", timeout=TIMEOUT_MS)
    # the box is sized to the 4x4 answer: four lines, prefilled as an empty matrix
    page.wait_for_function("el => el.value.split('\\n').length === 4", arg=answer.element_handle(), timeout=WAIT_MS)
    assert answer.bounding_box()["height"] >= 4 * 14, "the answer box is not as tall as a 4x4 matrix"
    wrong = ("[[cos(theta), -sin(theta)*cos(alpha), sin(theta)*sin(alpha), a*cos(theta)],"
             " [sin(theta), cos(theta)*cos(alpha), cos(theta)*sin(alpha), a*sin(theta)],"
             " [0, sin(alpha), cos(alpha), d], [0, 0, 0, 1]]")
    _set_text(page, "Answer", wrong)
    click_button(page, "Check")
    page.wait_for_function("() => { const f = document.querySelector('.dh-feedback'); return f && "
                           "f.innerText.includes('row 2, column 3'); }", timeout=WAIT_MS)
    page.wait_for_function("""() => { const f = document.querySelector('.dh-feedback').getBoundingClientRect();
        return f.top >= 0 && f.bottom <= innerHeight && f.height > 0; }""", timeout=TIMEOUT_MS)
    # right under the Check button
    check = page.get_by_role("button", name="Check", exact=True).filter(visible=True).first.bounding_box()
    fb = page.locator(".dh-feedback").first.bounding_box()
    assert 0 <= fb["y"] - (check["y"] + check["height"]) < 40, (check, fb)
    # the student's matrix comes back as MathML, the wrong entry (row 2, column 3) coloured
    marked = page.evaluate("""() => [...document.querySelectorAll('.dh-feedback mtd')]
        .map((td, i) => [i, getComputedStyle(td).backgroundColor])""")
    assert len(marked) == 16
    coloured = [i for i, bg in marked if bg not in ("rgba(0, 0, 0, 0)", "transparent")]
    assert coloured == [1 * 4 + 2], coloured


PROGRESS_SEEN = """(name) => {
    // the innermost element whose text begins "<name>: step" is in the viewport and on top at its centre
    const starts = e => e.textContent.trim().startsWith(name + ': step');
    const els = [...document.querySelectorAll('body *')].filter(e => starts(e) && ![...e.children].some(starts));
    return els.some(e => { const r = e.getBoundingClientRect();
        if (r.width <= 0 || r.height <= 0 || r.top < 0 || r.left < 0 || r.bottom > innerHeight || r.right > innerWidth) return false;
        const hit = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
        return hit !== null && (hit === e || e.contains(hit)); });
}"""
"""JavaScript: whether a person sees the progress line of the student ``name``."""


def test_progress_is_saved_under_the_name_and_restored_in_a_new_tab(planar_app, new_page):
    name = "Ada Lovelace"
    page = new_page(width=1600, height=1000)
    open_app(page, planar_app.url, sliders=PLANAR.n)
    open_tab(page, "Lesson")
    box = slider_row(page, "Your name").locator("input")
    box.wait_for(state="visible", timeout=TIMEOUT_MS)
    assert box.bounding_box()["width"] > 100, "the name field is not shown"
    _set_text(page, "Your name", name)
    _lesson_step(page, 0, "The general A matrix")
    right = ("[[cos(theta), -sin(theta)*cos(alpha), sin(theta)*sin(alpha), a*cos(theta)],"
             " [sin(theta), cos(theta)*cos(alpha), -cos(theta)*sin(alpha), a*sin(theta)],"
             " [0, sin(alpha), cos(alpha), d], [0, 0, 0, 1]]")
    _set_text(page, "Answer", right)
    click_button(page, "Check")
    _wait_text(page, "Correct")
    _wait_text(page, f"{name}: step")
    page.wait_for_function("n => /1 of \\d+ exercises solved/.test(document.body.innerText)", arg=name, timeout=WAIT_MS)

    later = new_page(width=1600, height=1000)            # a new tab (a new browser): nothing yet ...
    open_app(later, planar_app.url, sliders=PLANAR.n)
    open_tab(later, "Lesson")
    assert "exercises solved" not in page_text(later)
    _set_text(later, "Your name", name)                 # ... until the student types the name
    later.wait_for_function("n => document.body.innerText.includes(n + ': step') && "
                            "/1 of \\d+ exercises solved/.test(document.body.innerText)", arg=name, timeout=WAIT_MS)
    # the new tab opened at step 1; the student had reached "The general A matrix": one click goes back there
    lesson = list(load_lessons(library=load_library()))[0]
    k = next(i for i, st in enumerate(lesson.steps) if st.title == "The general A matrix")
    # The Tab that left the name box opens nothing: the Step list comes before it in the tab order (it
    # used to open over the progress line and this button); the progress line is what a person sees.
    assert later.locator("[role=listbox]:visible").count() == 0, "a dropdown list opened when the name box was left"
    assert later.evaluate(PROGRESS_SEEN, name), "the progress line is covered or out of view"
    click_button(later, f"Continue at step {k + 1} (where you left off)")
    _wait_text(later, "The general A matrix")           # the step's heading
    later.get_by_role("button", name=f"Continue at step {k + 1} (where you left off)").wait_for(state="hidden",
                                                                                              timeout=TIMEOUT_MS)


def test_a_new_tab_without_a_name_starts_with_nothing_solved(planar_app, new_page):
    page = new_page(width=1600, height=1000)
    open_app(page, planar_app.url, sliders=PLANAR.n)
    _lesson_step(page, 0, "The general A matrix")
    _wait_text(page, "this tab (no name)")
    text = page_text(page)
    assert re.search(r"0 of \d+ exercises solved", text), text[-500:]


def test_lesson_2_correct_table_draws_the_students_arm_and_counts(planar_app, new_page):
    library = load_library()
    ex = library.exercises["three_link_table"]
    lessons = list(load_lessons(library=library))
    k = next(i for i, x in enumerate(lessons) if any(st.exercise == ex.id for st in x.steps))
    step = next(st for st in lessons[k].steps if st.exercise == ex.id)
    page = new_page(width=1600, height=1000)
    scene = SceneWatch.attach(page)
    open_app(page, planar_app.url, sliders=PLANAR.n)
    _lesson_step(page, k, step.title)
    wait_slider_count(page, robots.load("three_link").n)
    assert "your table" not in scene.labels()
    _set_text(page, "Answer", "[[q1 + 90, a1, 0, -90], [q2 + 90, a2, 0, -90], [0, 0, a3, 0]]")
    click_button(page, "Check")
    page.wait_for_function("() => { const f = document.querySelector('.dh-feedback'); "
                           "return f && f.innerText.includes('Correct'); }", timeout=WAIT_MS)
    until(page, lambda: "your table" in scene.labels(), "the student's arm and its label in the 3D view")
    arm = [n for n, v in scene.nodes().items() if v["type"] == "LineSegmentsMessage" and scene.shown(n)
           and n.startswith("/views/lesson/")]
    assert arm, "no line drawing of the student's arm"
    text = page_text(page)
    assert "Error" not in text and "NoneType" not in text
    page.wait_for_function("() => /[1-9]\\d* of \\d+ exercises solved/.test(document.body.innerText)", timeout=WAIT_MS)


def test_switching_robot_leaves_nothing_of_the_previous_robots_views(planar_app, new_page):
    page = new_page(width=1600, height=1000)
    scene = SceneWatch.attach(page)
    open_app(page, planar_app.url, sliders=PLANAR.n)
    open_tab(page, "Drives")
    choose_option(page, "Show in 3D", "all three, side by side")
    from robots.drives import drives as drive_models

    drives = {d.title for d in drive_models()}       # each drawing carries its title as a 3D label
    until(page, lambda: drives <= set(scene.labels()), "the three drive drawings")
    before = {n for n in scene.nodes() if scene.shown(n)}
    planar_nodes = {n for n in before if n.startswith("/robots/planar2r")}
    assert planar_nodes
    choose_option(page, "Robot", "ur5")
    wait_slider_count(page, 6)
    until(page, lambda: any(n.startswith("/robots/ur5/") for n in scene.nodes()), "the UR5's scene")
    until(page, lambda: not drives & set(scene.labels()), "the drive drawings removed")
    left = [n for n in scene.nodes() if n.startswith(("/robots/planar2r", "/views/drives/"))]
    assert left == [], f"nodes of the previous robot's views are still in the scene: {left[:10]}"
    torques = [x for x in slider_labels(page, joints_only=False) if x.startswith("τ")]
    assert torques == [f"τ{k} [N m]" for k in range(1, 7)], torques
