"""The classroom in real browsers: a course folder served with ``--course``, a presenter who leads
two follower tabs, "ask the class", the token field, the rate limit (issue 11).

One app per module: the presenter tab (1600x1000, as projected) and two student tabs (1280x720).
Every wait is on a DOM condition with a generous timeout (software WebGL on a shared machine);
the time a follower takes to show the presenter's state is measured in benchmarks/, not here.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest

from tests.support import app_process
from tests.support.browser import (TIMEOUT_MS, SceneWatch, click_button, open_app, open_folder, open_tab, page_text,
                                   set_slider, slider_labels, slider_row, slider_value, wait_slider_value, wait_text)

pytestmark = pytest.mark.browser

COURSE = Path(__file__).resolve().parents[1] / "data" / "course"
LESSON = "A SCARA: three steps"


@pytest.fixture(scope="module")
def course_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("classroom") / "course"
    shutil.copytree(COURSE, folder)
    return folder


@pytest.fixture(scope="module")
def class_app(course_dir, tmp_path_factory):
    os.environ["DH_PROGRESS_DIR"] = str(tmp_path_factory.mktemp("progress"))
    try:
        with app_process.running_app(presenter=True, robot="my_scara", extra_args=("--course", str(course_dir))) as app:
            yield app
    except app_process.AppStartError as error:
        pytest.fail(str(error), pytrace=False)
    finally:
        os.environ.pop("DH_PROGRESS_DIR", None)


def edit(path: Path, old: str, new: str) -> None:
    """Save an edit the way an editor does (a new file moved into place)."""
    text = path.read_text(encoding="utf-8")
    assert old in text
    tmp = path.with_suffix(".swp")
    tmp.write_text(text.replace(old, new), encoding="utf-8")
    os.replace(tmp, path)


def token_input(page):
    return slider_row(page, "Presenter token").locator("input")


def become_presenter(page, token: str) -> None:
    token_input(page).fill(token, timeout=TIMEOUT_MS)  # a text field reports what is typed: no Enter needed
    # accepted: the field is gone from the presenter's page (and the status line says so)
    page.wait_for_function("() => !document.body.innerText.includes('Presenter token')", timeout=TIMEOUT_MS)


def token_in_dom(page, token: str) -> bool:
    return page.evaluate("""t => document.documentElement.outerHTML.includes(t)
        || [...document.querySelectorAll('input, textarea')].some(i => (i.value || '').includes(t))""", token)


def lesson_label(page) -> str:
    return slider_row(page, "Lesson").locator("input").input_value(timeout=TIMEOUT_MS)


def wait_input_value(page, label: str, want: str) -> None:
    """Wait until the input of the row labelled ``label`` shows ``want``."""
    slider_row(page, label).locator("input").first.wait_for(state="attached", timeout=TIMEOUT_MS)
    page.wait_for_function(
        """([label, want]) => [...document.querySelectorAll('label')].some(l => l.textContent.trim() === label
             && l.closest('.mantine-Flex-root') && [...l.closest('.mantine-Flex-root').querySelectorAll('input')]
                 .some(i => i.value === want))""",
        arg=[label, want], timeout=TIMEOUT_MS)


def open_view_folder(page) -> None:
    """Expand the controls' "View" folder (collapsed by default) if the DH row dropdown is hidden."""
    open_folder(page, "View", slider_row(page, "DH parameters of row").filter(visible=True))


def work_alone(page) -> None:
    page.get_by_label("Follow the presenter").first.uncheck(force=True, timeout=TIMEOUT_MS)
    wait_text(page, "Working alone")


def joint1(page) -> str:
    return next(x for x in slider_labels(page) if x.startswith("q1"))


def test_the_presenter_leads_two_followers_who_can_step_away_and_come_back(class_app, new_page):
    presenter = new_page(width=1600, height=1000)
    open_app(presenter, class_app.url, sliders=4)
    # the token field is a password-type field: what is typed is not readable on the projector
    assert token_input(presenter).evaluate("el => getComputedStyle(el).webkitTextSecurity",
                                           timeout=TIMEOUT_MS) == "disc"
    become_presenter(presenter, class_app.token)
    assert not token_in_dom(presenter, class_app.token)

    followers = [new_page(width=1280, height=720), new_page(width=1280, height=720)]
    scenes = [SceneWatch.attach(f) for f in followers]  # their 3D labels (drawn in WebGL, not DOM text)
    for f in followers:
        open_app(f, class_app.url, sliders=4)
        wait_text(f, "Following the presenter")

    # the presenter opens the course lesson at step 2 and shows DH row 2
    choose(presenter, "Lesson", next(o for o in _options(presenter, "Lesson") if LESSON in o))
    choose(presenter, "Step", "2. The Jacobian")
    open_view_folder(presenter)
    choose(presenter, "DH parameters of row", "row 2")
    set_slider(presenter, joint1(presenter), 35.0)
    for f in followers:
        wait_input_value(f, "Lesson", next(o for o in _options(presenter, "Lesson") if LESSON in o))
        wait_input_value(f, "Step", "2. The Jacobian")
        wait_text(f, "The task Jacobian has rows")
        wait_input_value(f, "DH parameters of row", "row 2")
        wait_slider_value(f, joint1(f), 35.0)
    for f, scene in zip(followers, scenes):   # the overlay itself is in their 3D view: d₂ and a₂, no other row
        # (d₂ = 0: its value shares the a₂ label, "a₂ = 0.3 m · d₂ = 0")
        row_labels = lambda: sorted(re.findall(r"(?<!\w)([da][₀-₉]+) =", " · ".join(scene.labels())))  # noqa: E731, B023
        for _ in range(TIMEOUT_MS // 250):
            if row_labels() == ["a₂", "d₂"]:
                break
            f.wait_for_timeout(250)
        assert row_labels() == ["a₂", "d₂"], scene.labels()
    for f in followers:
        # while following, the student's own Next and sliders are off, and the status says so
        assert f.get_by_role("button", name="Next", exact=True).first.is_disabled(timeout=TIMEOUT_MS)
        assert "Following the presenter" in page_text(f)

    # follower 1 steps away, moves its own arm; follower 2 and the presenter are unaffected
    alone, other = followers
    work_alone(alone)
    set_slider(alone, joint1(alone), -20.0)
    choose(alone, "Step", "3. Dynamics")
    assert slider_value(presenter, joint1(presenter)) == pytest.approx(35.0)
    assert slider_value(other, joint1(other)) == pytest.approx(35.0)
    # one click brings it back to the presenter's lesson step, overlay and pose
    alone.get_by_label("Follow the presenter").first.check(force=True, timeout=TIMEOUT_MS)
    wait_slider_value(alone, joint1(alone), 35.0)
    wait_input_value(alone, "Step", "2. The Jacobian")
    wait_input_value(alone, "DH parameters of row", "row 2")
    wait_text(alone, "Following the presenter")

    # ask the class: the exercise of the presenter's step appears on both followers
    open_tab(presenter, "Class")
    wait_text(presenter, "Class overview", "Connected tabs: 3")
    click_button(presenter, "Ask the class")
    for f, answer in zip(followers, ("a1*a2*sin(q2)", "-a1*a2*sin(q2)")):
        wait_text(f, "Question from the presenter")
        box = slider_row(f, "Your answer").locator("textarea, input").first
        box.fill(answer, timeout=TIMEOUT_MS)
        click_button(f, "Send answer")
    wait_text(followers[0], "Correct")
    wait_text(followers[1], "wrong sign")
    # the presenter's overview counts them; the students never see it
    presenter.wait_for_function("""() => { const r = document.querySelector('tr[data-exercise="scara_detj"]');
        return r && r.innerText.replace(/\\s+/g, ' ').includes('2 1') && r.innerText.includes('wrong sign: 1'); }""",
                                timeout=TIMEOUT_MS)
    click_button(presenter, "Reveal the solution")
    for f in followers:
        wait_text(f, "Solution")
        assert "Class overview" not in f.evaluate("() => document.documentElement.outerHTML")
        assert "Connected tabs" not in page_text(f)
    _screenshots([presenter, *followers], "lead")


SHOWN = """(text) => {
    // the element whose own text is exactly ``text`` (a button, a label) lies in the viewport, has a
    // size, and is what a person sees at its centre (not covered, not on a hidden tab's pane)
    const els = [...document.querySelectorAll('button, label, b, p, span')].filter(e => e.innerText && e.innerText.trim() === text);
    return els.some(e => { const r = e.getBoundingClientRect();
        if (r.width <= 0 || r.height <= 0 || r.top < 0 || r.left < 0 || r.bottom > innerHeight || r.right > innerWidth) return false;
        const hit = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2);
        return hit !== null && (hit === e || e.contains(hit) || hit.contains(e)); });
}"""
"""JavaScript: whether a person sees the element whose text is ``text``."""

TAB_CONTENT = {"Lesson": "Show this step in 3D", "Derivation": "Derive", "Matrices": "Matrix Aᵢ"}
"""A notebook tab -> something near the top of its content."""


def shows(page, tab: str) -> bool:
    return page.evaluate(SHOWN, TAB_CONTENT[tab])


def wait_shows(page, tab: str) -> float:
    """Wait until the page shows ``tab``'s content (and the tab is the selected one); returns the
    seconds it took (printed for a person, never asserted: speed lives in benchmarks)."""
    import time  # noqa: PLC0415

    start = time.monotonic()
    page.wait_for_function(f"([t, text]) => ({SHOWN})(text) && [...document.querySelectorAll('[role=tab]')]"
                           ".some(e => e.title === t && e.getAttribute('aria-selected') === 'true')",
                           arg=[tab, TAB_CONTENT[tab]], timeout=TIMEOUT_MS)
    return time.monotonic() - start


def test_followers_show_the_presenters_notebook_tab_and_one_working_alone_keeps_its_own(class_app, new_page):
    presenter = new_page(width=1600, height=1000)
    open_app(presenter, class_app.url, sliders=4)
    become_presenter(presenter, class_app.token)
    followers = [new_page(width=1280, height=720), new_page(width=1280, height=720)]
    for f in followers:
        open_app(f, class_app.url, sliders=4)
        wait_text(f, "Following the presenter")
        wait_shows(f, "Lesson")
    open_tab(presenter, "Derivation")
    took = [wait_shows(f, "Derivation") for f in followers]   # both show the Derivation tab's content
    assert not shows(followers[0], "Lesson")
    # one student works alone: the presenter's next tab does not reach it
    alone, other = followers[1], followers[0]
    work_alone(alone)
    open_tab(presenter, "Matrices")
    took.append(wait_shows(other, "Matrices"))
    alone.wait_for_timeout(1500)  # (what reached the other follower has had time to reach this one)
    assert shows(alone, "Derivation") and not shows(alone, "Matrices")
    # following again brings the presenter's tab back with the rest of its state
    alone.get_by_label("Follow the presenter").first.check(force=True, timeout=TIMEOUT_MS)
    took.append(wait_shows(alone, "Matrices"))
    print(f"followers showed the presenter's tab after {', '.join(f'{t:.1f}' for t in took)} s (waits, not asserted)")
    _screenshots([presenter, *followers], "tab")


def test_an_edited_course_lesson_appears_without_restart_and_a_broken_edit_keeps_it(class_app, course_dir,
                                                                                       new_page):
    presenter = new_page(width=1600, height=1000)
    open_app(presenter, class_app.url, sliders=4)
    become_presenter(presenter, class_app.token)
    open_tab(presenter, "Class")
    wait_text(presenter, "Class overview")
    lesson = course_dir / "lessons" / "content" / "scara_intro.toml"
    edit(lesson, 'title = "A SCARA: three steps"', 'title = "The SCARA, edited"')
    click_button(presenter, "Reload course")  # (the watcher may be first: either way a new version)
    presenter.wait_for_function("""() => { const m = document.body.innerText.match(/Course folder \\(version (\\d+)\\)/);
        return m !== null && Number(m[1]) >= 2; }""", timeout=TIMEOUT_MS)
    student = new_page(width=1280, height=720)
    open_app(student, class_app.url, sliders=4)
    work_alone(student)  # a follower's lesson list is the presenter's to choose from
    assert any("The SCARA, edited" in o for o in _options(student, "Lesson"))
    # a broken edit: file:line: field in the presenter's page, the edited version stays in use
    edit(lesson, 'robot = "my_scara"', "robot = 7")
    line = next(i for i, ln in enumerate(lesson.read_text().splitlines(), 1) if ln.startswith("robot = 7"))
    click_button(presenter, "Reload course")
    wait_text(presenter, f"scara_intro.toml:{line}: step[1].robot")
    later = new_page(width=1280, height=720)
    open_app(later, class_app.url, sliders=4)
    work_alone(later)
    assert any("The SCARA, edited" in o and "broken" not in o for o in _options(later, "Lesson"))
    edit(lesson, "robot = 7", 'robot = "my_scara"')


GUESS_IN_PAGE = """async ([label, texts, gapMs]) => {
    const row = [...document.querySelectorAll('label')].find(l => l.textContent.trim() === label)
        .closest('.mantine-Flex-root');
    const input = row.querySelector('input');
    const setValue = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set;
    const start = performance.now();
    for (const text of texts) {   // what typing does: React sees an input event with the new text
        setValue.call(input, text);
        input.dispatchEvent(new Event('input', {bubbles: true}));
        await new Promise(resolve => setTimeout(resolve, gapMs));
    }
    return performance.now() - start;
}"""
"""Type ``texts`` into the field labelled ``label``, one every ``gapMs`` (viser's client sends a field's
changes at most every 50 ms: each text leaves the page as its own try).  In the page, because
Playwright's own fill + press take a round trip each, seconds on a loaded machine."""


def test_twenty_wrong_guesses_in_a_second_do_not_get_the_21st_checked(new_page):
    with app_process.running_app(presenter=True, robot="planar2r") as app:
        page = new_page()
        open_app(page, app.url, sliders=2)
        wrong = [f"WRONG{i:03d}XY" for i in range(20)]
        page.evaluate(GUESS_IN_PAGE, ["Presenter token", [*wrong, app.token], 50])
        wait_text(page, "Too many wrong tokens")
        assert "You are the presenter" not in page_text(page)
        assert token_input(page).is_visible()  # not accepted: the field is still there, masked
        assert token_input(page).input_value(timeout=TIMEOUT_MS) == app.token  # (the right token was what it sent last)
        log = app.log()
        assert "someone is guessing" in log and "5 wrong tries from tab" in log, log


def _open_dropdown(page, label: str):
    """Open the dropdown labelled ``label``; returns its input.  A click on a select in the docked
    controls panel does not always take (the panel is mid-layout): the keyboard opens it then."""
    field = slider_row(page, label).locator("input.mantine-Select-input").first
    field.click(force=True, timeout=TIMEOUT_MS)
    try:
        page.get_by_role("option").first.wait_for(timeout=3_000)
    except Exception:  # noqa: BLE001 - playwright's TimeoutError: open it with the keyboard
        field.press("ArrowDown", timeout=TIMEOUT_MS)
        page.get_by_role("option").first.wait_for(timeout=TIMEOUT_MS)
    return field


def choose(page, label: str, option: str) -> None:
    choice = page.get_by_role("option", name=option, exact=True)
    for _ in range(3):   # (another dropdown's list may still be open: close it and open this one again)
        _open_dropdown(page, label)
        try:
            choice.wait_for(timeout=10_000)
            break
        except Exception:  # noqa: BLE001 - playwright's TimeoutError
            page.keyboard.press("Escape")
    choice.wait_for(timeout=TIMEOUT_MS)
    choice.click(force=True, timeout=TIMEOUT_MS)
    wait_input_value(page, label, option)


def _options(page, label: str) -> list[str]:
    """The options of a dropdown (opened and closed again)."""
    field = _open_dropdown(page, label)
    options = page.get_by_role("option").all_inner_texts()
    field.press("Escape")
    return options


def _screenshots(pages, name: str) -> None:
    """Screenshots for a person to look at (DH_SCREENSHOT_DIR); nothing is asserted on them."""
    folder = os.environ.get("DH_SCREENSHOT_DIR")
    if folder:
        for i, p in enumerate(pages):
            p.screenshot(path=str(Path(folder) / f"classroom_{name}_{i}.png"))
