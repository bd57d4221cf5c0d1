"""The Lesson tab of the notebook: the one generic renderer that turns any lesson file into UI.

Instructors write ``lessons/content/*.toml`` and ``lessons/exercises/*.toml``; this view reads
them through :mod:`lessons` and drives the session per step (robot, pose or animation, overlays,
highlights, a "ghost arm" for a DH table).  Step text is Markdown with math, sent as HTML with
MathML.  Answers are checked off the event loop; the feedback appears right under "Check" and
is scrolled into view; a matrix answer is shown back as math with the wrong entries in colour.
Broken lessons are listed with their error instead of breaking the tab.

Progress (steps seen, exercises solved) is saved under the student's name, or, without a name,
under a random id private to this browser tab (``anonymous-<16 hex digits>``), in
``$DH_PROGRESS_DIR`` (default ``var/progress`` in the working directory).

Widgets (one key, one thing): ``self.w[...]``; drawings (the ghost arm, the student's arm and
their labels): ``self.scene_nodes[...]`` under ``/views/lesson/``.
"""

from __future__ import annotations

import html
import logging
import re
import secrets
import threading
import time
from functools import lru_cache
from typing import Any

import numpy as np

import robots
from lessons import Lesson, ProgressStore, load_lessons, load_library
from lessons.exercises import check_exercise, check_pose, ghost_robot, implied_robot
from lessons.model import Exercise, Step
from lessons.progress import progress_folder
from lessons.render import to_html

from .. import mathview, page_scripts
from ..jobs import computed_once
from ..scene import world_rotation
from ..session import Session
from . import View

__all__ = ["LessonView", "PANEL_PLACES", "builtin_content", "effective_robots", "look_at_html"]

log = logging.getLogger("app.lessons")

GHOST_COLOR = (255, 150, 0)
STUDENT_COLOR = (0, 170, 255)
ANIMATION_HZ = 20.0
WRONG_BG = "#ffd7d5"
WRONG_FG = "#b42318"
def content_for(session: Session):
    """(library, lessons) for a new tab: the app's course catalogue (built-in + the course folder,
    as last reloaded, see lessons.course) when the server has one, else the built-in content."""
    course = getattr(session.app, "course", None)
    if course is None:
        return builtin_content()
    from lessons.check import warm_up

    warm_up()
    cat = course.catalogue
    return cat.library, cat.lessons


@computed_once
def builtin_content():
    """Lessons and exercises, loaded once per server (validated; broken lessons included); a class
    connecting at once waits for the one load (the server starts it at start-up, see app.server)."""
    from lessons.check import warm_up

    warm_up()  # the symbolic checker's worker process starts while the first student reads
    library = load_library()
    return library, tuple(load_lessons(library=library))


@computed_once
def _store() -> ProgressStore:
    return ProgressStore(progress_folder())


def effective_robots(lesson: Lesson, first: str) -> list[str]:
    """The robot shown at each step (a step without ``robot`` keeps the previous one)."""
    out, current = [], first
    for step in lesson.steps:
        current = step.robot or current
        out.append(current)
    return out


class LessonView(View):
    """The Lesson tab of one browser tab."""

    name = "lesson"

    def __init__(self, session: Session, content=None) -> None:
        super().__init__(session)
        self.library, self.lessons = content if content is not None else content_for(session)
        self.w: dict[str, Any] = {}
        self.lesson_index = 0
        self.step_index = 0
        self.resume_step: int | None = None
        """The furthest step of this lesson in the student's saved progress, when past the shown one."""
        self.student = ""
        self.anonymous_id = "anonymous-" + secrets.token_hex(8)
        """This tab's private progress id while no name is typed (random: never another tab's)."""
        self.animation_stop = threading.Event()
        self.ghost_table = None
        """The DHTable drawn as a ghost arm in this step, or None."""
        self.student_arm = None
        """(Robot, base robot name) the student's DH table implies, or None."""
        self.applied = False
        """False until the student first drives the 3D view from the lesson (the tab opens passive)."""
        self._syncing = False
        self._build()

    # ---------------------------------------------------------------- state
    @property
    def lesson(self):
        return self.lessons[self.lesson_index] if self.lessons else None

    @property
    def step(self) -> Step | None:
        lesson = self.lesson
        if lesson is None or lesson.broken or not lesson.steps:
            return None
        return lesson.steps[self.step_index]

    @property
    def exercise(self) -> Exercise | None:
        step = self.step
        return self.library.exercises.get(step.exercise) if step and step.exercise else None

    def student_id(self) -> str:
        name = self.student.strip()
        return name if name else self.anonymous_id

    # ---------------------------------------------------------------- building
    def _build(self) -> None:
        session, w = self.session, self.w
        gui, g = session.gui, session.guard
        lessons = self.lessons
        self.tab = session.notebook_tab("Lesson")
        with self.tab:
            if not lessons:
                w["empty"] = gui.add_markdown("No lessons found in `lessons/content/`.")
                return
            w["lesson"] = gui.add_dropdown("Lesson", _lesson_labels(lessons), initial_value=_lesson_labels(lessons)[0])
            w["steps"] = gui.add_dropdown("Step", ("-",))
            # After the Step list, not before it: a student leaves the name field with Tab (viser sends
            # the text then), and the list next in the tab order would open over the progress line.
            w["name"] = gui.add_text("Your name", "", hint="Progress is saved under this name "
                                     "(empty: this browser tab only)")
            w["start"] = gui.add_button("Show this step in 3D", hint="Set the robot, pose and overlays of this step")
            w["prev"] = gui.add_button("Previous")
            w["next"] = gui.add_button("Next")
            w["resume"] = gui.add_button("Continue where you left off", visible=False,
                                         hint="The furthest step of this lesson saved under your name")
            w["progress"] = gui.add_progress_bar(0.0)
            w["progress_text"] = gui.add_html("")
            w["objectives"] = gui.add_html("")
            w["text"] = gui.add_html("")
            w["prompt"] = gui.add_html("", visible=False)
            w["answer"] = gui.add_text("Answer", "", multiline=True, visible=False,
                                       hint="Plain math (l1*cos(q1), [[a, b], [c, d]], ^ for powers) or LaTeX")
            w["check"] = gui.add_button("Check", visible=False)
            w["feedback"] = gui.add_html("", visible=False)
            course = getattr(session.app, "course", None)
            problems = _problems_html(lessons, self.library)
            if problems or course is not None:  # with a course, problems may come with a later edit
                w["broken"] = gui.add_html(problems)
        w["lesson"].on_update(g(self._on_lesson))
        w["steps"].on_update(g(self._on_step))
        w["start"].on_click(g(lambda _e: self.show_step(self.step_index)))
        w["prev"].on_click(g(lambda _e: self.show_step(self.step_index - 1)))
        w["next"].on_click(g(lambda _e: self.show_step(self.step_index + 1)))
        w["check"].on_click(g(lambda _e: self.check()))
        w["resume"].on_click(g(lambda _e: self.resume()))
        w["name"].on_update(g(lambda _e: self.set_student(w["name"].value)))
        session.on_pose(self.redraw_ghosts)
        session.on_robot(self.redraw_ghosts)
        session.on_close(lambda _s: self.stop_animation())
        course = getattr(session.app, "course", None)
        if course is not None:  # an edited course file reaches this open tab (lessons.course reloads)
            unsubscribe = course.subscribe(session.guard(self._on_reload))
            session.on_close(lambda _s: unsubscribe())
        session.on_shared("lesson", self.follow_lesson)
        session.on_role(self.show_role)
        first = next((k for k, x in enumerate(lessons) if not x.broken), 0)
        self._syncing = True
        try:
            w["lesson"].value = _lesson_labels(lessons)[first]
        finally:
            self._syncing = False
        self.show_lesson(first, apply=False)  # the tab opens without moving the robot the student is looking at

    def _on_lesson(self, _e=None) -> None:
        labels = _lesson_labels(self.lessons)
        if not self._syncing and self.w["lesson"].value in labels:
            self.show_lesson(labels.index(self.w["lesson"].value))

    def _on_reload(self, catalogue) -> None:
        if not self.session.closed:
            self.use_catalogue(catalogue.library, catalogue.lessons)

    def use_catalogue(self, library, lessons) -> None:
        """A course reload (lessons.course): show the new lessons in this open tab.  The lesson and
        step on screen stay (found by id) and are re-shown without moving the robot."""
        lessons = tuple(lessons)
        if not lessons or "lesson" not in self.w:
            return
        current = self.lesson.id if self.lesson is not None else None
        step = self.step_index
        self.lessons, self.library = lessons, library
        w = self.w
        labels = _lesson_labels(lessons)
        ids = [x.id for x in lessons]
        index = ids.index(current) if current in ids else 0
        self._syncing = True
        try:
            w["lesson"].options = labels
            w["lesson"].value = labels[index]
        finally:
            self._syncing = False
        applied = self.applied
        self.show_lesson(index, apply=False)
        lesson = self.lesson
        if lesson is not None and not lesson.broken and lesson.id == current:
            self.show_step(min(step, len(lesson.steps) - 1), apply=False)
        self.applied = applied
        w["start"].visible = not applied
        if "broken" in w:
            w["broken"].content = _problems_html(lessons, library)

    def _on_step(self, _e=None) -> None:
        lesson = self.lesson
        if self._syncing or lesson is None or lesson.broken:
            return
        labels = _step_labels(lesson)
        if self.w["steps"].value in labels and labels.index(self.w["steps"].value) != self.step_index:
            self.show_step(labels.index(self.w["steps"].value))

    # ---------------------------------------------------------------- actions
    def show_lesson(self, index: int, *, apply: bool = True) -> None:
        """Show lesson ``index`` at its first step; ``apply=False`` fills the tab without moving the robot."""
        self.lesson_index = max(0, min(index, len(self.lessons) - 1))
        lesson, w = self.lesson, self.w
        self._syncing = True
        try:
            if lesson.broken:
                w["steps"].options = ("(broken lesson)",)
                w["steps"].value = "(broken lesson)"
            else:
                labels = _step_labels(lesson)
                w["steps"].options = labels
                w["steps"].value = labels[0]
        finally:
            self._syncing = False
        if lesson.broken:
            self.stop_animation()
            w["objectives"].content = ""
            w["text"].content = _box(f"<p><b>This lesson has an error and cannot be shown:</b></p>"
                                     f"<pre style='white-space:pre-wrap'>{html.escape(str(lesson.error))}</pre>")
            self._show_exercise(None)
            self._update_progress()
            return
        items = "".join(f"<li>{_inline(o)}</li>" for o in lesson.objectives)
        w["objectives"].content = _box(f"<b>Objectives</b><ul>{items}</ul>") if lesson.objectives else ""
        self.show_step(0, apply=apply)

    def show_step(self, index: int, *, apply: bool = True, ghost: bool | None = None) -> None:
        """Show step ``index``: text, exercise and (``apply``) robot, pose/animation, overlays, highlight;
        ``ghost`` (default: ``apply``): draw the step's ghost arm.  In presenter mode the presenter's
        step is shared with the followers (``follow_lesson``)."""
        lesson = self.lesson
        if lesson is None or lesson.broken:
            return
        self.step_index = max(0, min(index, len(lesson.steps) - 1))
        step = lesson.steps[self.step_index]
        s, w = self.session, self.w
        self._syncing = True
        try:
            w["steps"].value = _step_labels(lesson)[self.step_index]
        finally:
            self._syncing = False
        self.stop_animation()
        self.student_arm = None
        self.ghost_table = None
        if apply:
            self.applied = True
            robot = effective_robots(lesson, s.robot.name)[self.step_index]
            changed = s.robot.name != robot
            if changed:
                s.set_robot(robot)
            o = step.overlays
            s.set_overlays(frames=o.frames, labels=o.labels, meshes=o.meshes, dh_row=o.dh_row)
            s.clear_highlight()
            if step.highlight:
                s.highlight_links(step.highlight)
            if step.animation is not None:
                self.start_animation(step.animation)
            elif step.pose is not None:
                s.set_pose(step.pose)
            if (step.pose is not None or step.animation is not None) and not changed:
                s.frame_camera()  # a new pose: reframe to the arm (a robot switch already did)
        if apply if ghost is None else ghost:
            self.ghost_table = self.library.tables.get(step.ghost) if step.ghost else None
            for view in s.views.values():   # the 3D a step names (show = [...]): each view turns its part on or off
                if hasattr(view, "lesson_show"):
                    view.lesson_show(frozenset(step.show))
        self.redraw_ghosts(s)
        w["start"].visible = not self.applied
        w["text"].content = _box(f"<h3 style='margin:4px 0'>{mathview.title_html(step.title)}</h3>" + _safe_html(step.text)
                                 + look_at_html(step.panels))
        self._show_navigation(s.follower)
        self._show_exercise(self.exercise)
        if apply:  # opening the tab records nothing; a step the student navigated to counts as seen
            s.share("lesson", (lesson.id, self.step_index))  # presenter mode: the followers show it too
            sid = self.student_id()
            s.run_in_background(lambda: _store().mark_seen(sid, lesson.id, self.step_index),
                                on_done=lambda p: self._update_progress(p), timeout_s=10.0,
                                on_error=lambda exc: self._progress_problem(exc))
        else:
            self._update_progress(None)

    def follow_lesson(self, session: Session, value: tuple[str, int]) -> None:
        """A follower: show the presenter's lesson and step (text, exercise, ghost arm; the robot,
        pose, overlays and highlight come from the presenter through the core)."""
        lesson_id, step = value
        index = next((k for k, x in enumerate(self.lessons) if getattr(x, "id", None) == lesson_id), None)
        if index is None or self.lessons[index].broken:
            return
        self.applied = True  # the 3D view is the presenter's: no "Show this step in 3D"
        if index != self.lesson_index or self.w["steps"].options != _step_labels(self.lessons[index]):
            self._syncing = True
            try:
                self.w["lesson"].value = _lesson_labels(self.lessons)[index]
            finally:
                self._syncing = False
            self.show_lesson(index, apply=False)
        self.show_step(step, apply=False, ghost=True)

    def show_role(self, session: Session) -> None:
        """While following, the lesson's navigation is the presenter's; the presenter shares its step."""
        lesson = self.lesson
        if "lesson" not in self.w:
            return
        self._show_navigation(session.follower)
        if session.presenting and lesson is not None and not lesson.broken and self.applied:
            session.share("lesson", (lesson.id, self.step_index))

    def _show_navigation(self, following: bool) -> None:
        w, lesson = self.w, self.lesson
        last = len(lesson.steps) - 1 if lesson is not None and not lesson.broken else 0
        w["lesson"].disabled = w["steps"].disabled = w["start"].disabled = following
        w["prev"].disabled = following or self.step_index == 0
        w["next"].disabled = following or self.step_index >= last
        if self.resume_step is not None and self.resume_step <= self.step_index:
            self.resume_step = None   # reached it
        w["resume"].visible = self.resume_step is not None and not following

    def _show_exercise(self, ex: Exercise | None) -> None:
        w = self.w
        for key in ("prompt", "answer", "check", "feedback"):
            w[key].visible = ex is not None
        if ex is None:
            return
        w["prompt"].content = _box("<b>Exercise</b>" + _safe_html(ex.prompt))
        w["feedback"].content = ""
        pose = ex.kind == "pose"
        w["answer"].visible = not pose
        w["answer"].value = ""
        w["check"].label = "Check this pose" if pose else "Check"
        if not pose and ex.kind in ("matrix", "dh_table"):
            self._size_answer(ex)

    def _size_answer(self, ex: Exercise) -> None:
        """Prefill the answer box with an empty matrix of the expected shape (one line per row, so
        the box is as tall as the matrix); computed in the background (the expected value may be symbolic)."""
        def job():
            from lessons.exercises import expected_answer  # noqa: PLC0415

            value = expected_answer(ex, self.library.tables).value
            return getattr(value, "shape", None)

        def done(shape) -> None:
            if shape and self.exercise is ex and not self.w["answer"].value.strip():
                self.w["answer"].value = answer_template(*shape)

        self.session.run_in_background(job, on_done=done, timeout_s=30.0, on_error=lambda exc: None)

    def check(self) -> None:
        ex = self.exercise
        if ex is None:
            return
        s, w = self.session, self.w
        w["check"].disabled = True
        w["feedback"].content = _box("<i>Checking…</i>")
        w["feedback"].visible = True
        sid = self.student_id()
        if ex.kind == "pose":
            if s.robot.name != ex.robot:
                w["check"].disabled = False
                w["feedback"].content = _feedback_html(False, f"This exercise is about the {ex.robot}: press "
                                                       "“Show this step in 3D” first.")
                return
            q = s.q
            typed = None
            job = lambda: (check_pose(ex, q), None, "")  # noqa: E731
        else:
            text = typed = w["answer"].value
            tables = self.library.tables

            def job():
                verdict = check_exercise(ex, text, tables)
                arm = implied_robot(ex, text) if ex.kind == "dh_table" else None
                shown = answer_mathml(ex, text, tables, verdict) if ex.kind in ("matrix", "dh_table") else ""
                return verdict, arm, shown

        def done(result) -> None:
            verdict, arm, shown = result
            w["check"].disabled = False
            if self.exercise is not ex:  # the student moved on meanwhile
                return
            # every checked answer is recorded with the checker's diagnosis (a right one marks it
            # solved), first: nothing drawn below can lose an acknowledged answer
            s.run_in_background(lambda: _store().record_attempt(sid, ex.id, correct=verdict.correct,
                                                                cause=verdict.cause, answer=typed),
                                on_done=lambda p: self._update_progress(p), timeout_s=10.0,
                                on_error=lambda exc: self._progress_problem(exc))
            w["feedback"].content = _feedback_html(verdict.correct, verdict.feedback, shown)
            if arm is not None:
                self.student_arm = (arm, ex.robot)
                self.redraw_ghosts(s)

        def failed(exc: BaseException) -> None:
            w["check"].disabled = False
            w["feedback"].content = _feedback_html(False, f"Could not check: {exc}")

        s.run_in_background(job, on_done=done, on_error=failed, timeout_s=30.0)

    def set_student(self, name: str) -> None:
        """Keep progress under ``name`` from now on, and show what was saved under it."""
        self.student = name
        sid = self.student_id()
        self.session.run_in_background(lambda: _store().load(sid), on_done=lambda p: self._update_progress(p),
                                       timeout_s=10.0, on_error=lambda exc: self._progress_problem(exc))

    # ---------------------------------------------------------------- animation and ghosts
    def start_animation(self, anim) -> None:
        self.animation_stop = stop = threading.Event()
        s = self.session
        start, end = np.array(anim.start), np.array(anim.end)

        def run() -> None:
            t0 = time.monotonic()
            forward = True
            while not stop.is_set() and not s.closed:
                u = min((time.monotonic() - t0) / anim.seconds, 1.0)
                a, b = (start, end) if forward else (end, start)
                try:
                    s.set_pose(a + (b - a) * (0.5 - 0.5 * np.cos(np.pi * u)))
                except Exception:  # noqa: BLE001 - the robot changed under us: stop quietly
                    return
                if u >= 1.0:
                    if not anim.loop:
                        return
                    forward, t0 = not forward, time.monotonic()
                stop.wait(1.0 / ANIMATION_HZ)

        threading.Thread(target=run, name="lesson-animation", daemon=True).start()

    def stop_animation(self) -> None:
        self.animation_stop.set()

    def redraw_ghosts(self, session: Session) -> None:
        """Draw the step's DH table (and the arm the student's table implies) at the current q;
        a drawing whose robot is not shown is removed."""
        session.labels_moved()
        ghost = (ghost_robot(self.ghost_table), self.ghost_table.robot) if self.ghost_table else (None, None)
        for key, (arm, base), color, title in (
                ("ghost", ghost, GHOST_COLOR, self.ghost_table.title if self.ghost_table else ""),
                ("student_arm", self.student_arm or (None, None), STUDENT_COLOR, "your table")):
            line, label = self.scene_nodes.get(key), self.scene_nodes.get(f"{key}_label")
            if arm is None or base != session.robot.name:
                for node_key in (key, f"{key}_label"):
                    node = self.scene_nodes.pop(node_key, None)
                    if node is not None:
                        node.remove()
                continue
            # Drawn in world coordinates, like the robot's root (DH frame 0 turned so gravity is down).
            points = robots.fk(arm, session.q)[:, :3, 3] @ world_rotation(session.robot).T
            segments = np.stack([points[:-1], points[1:]], axis=1)
            if line is None or label is None:
                self.scene_nodes[key] = session.scene.add_line_segments(self.node_path(key), segments, color,
                                                                        thickness=0.025)
                self.scene_nodes[f"{key}_label"] = session.scene.add_label(self.node_path(f"{key}_label"), title,
                                                                           position=points[-1])
            else:
                line.points = segments
                label.position = points[-1]
                label.text = title

    # ---------------------------------------------------------------- progress
    def resume(self) -> None:
        """Go to the furthest step of this lesson saved under the student's name (the button a
        returning student sees beside Next)."""
        if self.resume_step is not None and not self.session.follower:
            self.show_step(self.resume_step)

    def _update_progress(self, p=None) -> None:
        note = getattr(self.session.app, "note_progress", None)
        if p is not None and note is not None:
            note(p)  # the newest record of this student, for the class overview
        lesson, w = self.lesson, self.w
        seen = p.seen.get(lesson.id, ()) if p is not None and lesson is not None and not lesson.broken else ()
        furthest = min(max(seen), len(lesson.steps) - 1) if seen else None
        self.resume_step = furthest if furthest is not None and furthest > self.step_index else None
        w["resume"].visible = self.resume_step is not None and not self.session.follower
        if self.resume_step is not None:
            w["resume"].label = f"Continue at step {self.resume_step + 1} (where you left off)"
        if p is None or lesson is None or lesson.broken:
            w["progress"].value = 0.0
            w["progress_text"].content = _box("<small>Type your name to keep your progress; "
                                              "Next or a step from the list starts the lesson.</small>")
            return
        w["progress"].value = 100.0 * p.fraction(lesson.id, len(lesson.steps))
        ex_ids = [st.exercise for st in lesson.steps if st.exercise]
        solved = sum(1 for e in ex_ids if e in p.solved)
        note = f" Note: {html.escape(p.problem)}" if p.problem else ""
        who = html.escape(self.student.strip()) if self.student.strip() else "this tab (no name)"
        w["progress_text"].content = _box(
            f"<small>{who}: step {self.step_index + 1} of {len(lesson.steps)}, "
            f"{len(p.seen.get(lesson.id, ()))} seen, {solved} of {len(ex_ids)} exercises solved.{note}</small>")

    def _progress_problem(self, exc: BaseException) -> None:
        self.w["progress_text"].content = _box(f"<small>Progress not saved: {html.escape(str(exc))}</small>")

    def remove(self) -> None:
        self.stop_animation()
        self.tab.remove()
        super().remove()


# ---------------------------------------------------------------------- pure helpers
def answer_template(rows: int, cols: int) -> str:
    """An empty matrix of the expected shape, one line per row.

    >>> print(answer_template(2, 3))
    [[ ,  ,  ],
     [ ,  ,  ]]
    """
    lines = ["[" + ", ".join(" " for _ in range(cols)) + "]" for _ in range(rows)]
    return "[" + ",\n ".join(lines) + "]"


def answer_mathml(ex: Exercise, text: str, tables, verdict) -> str:
    """The student's matrix as MathML with the entries of ``verdict.wrong_entries`` (0-based) marked
    in colour; "" when the text is not a matrix of the expected shape."""
    try:
        import sympy as sp  # noqa: PLC0415

        from lessons.check import parse_answer  # noqa: PLC0415
        from lessons.exercises import expected_answer  # noqa: PLC0415
        from robots import printing  # noqa: PLC0415

        exp = expected_answer(ex, tables)
        symbols = set(getattr(exp.value, "free_symbols", set())) | set(exp.names)
        M = parse_answer(text, symbols)
        if not isinstance(M, sp.MatrixBase) or M.shape != getattr(exp.value, "shape", None):
            return ""
        wrong = {tuple(e) for e in verdict.wrong_entries}
        rows = []
        for r in range(M.rows):
            cells = []
            for c in range(M.cols):
                inner = _inner_mathml(printing.mathml(M[r, c], display=False))
                style = f" style='background:{WRONG_BG};color:{WRONG_FG};padding:2px 4px'" if (r, c) in wrong else \
                    " style='padding:2px 4px'"
                cells.append(f"<mtd{style}>{inner}</mtd>")
            rows.append("<mtr>" + "".join(cells) + "</mtr>")
        return (f"<math display='block'><mrow><mo>[</mo><mtable>{''.join(rows)}</mtable><mo>]</mo></mrow></math>")
    except Exception:  # noqa: BLE001 - showing the answer back is a courtesy: never fail the check
        log.debug("could not render the answer", exc_info=True)
        return ""


def _inner_mathml(markup: str) -> str:
    m = re.match(r"\s*<math[^>]*>(.*)</math>\s*$", markup, re.DOTALL)
    return m.group(1) if m else markup


def _feedback_html(correct: bool, text: str, shown: str = "") -> str:
    color = "#1a7f37" if correct else WRONG_FG
    mark = "&#10004; " if correct else "&#10008; "
    back = (f"<div style='margin-top:6px'>Your answer{' (wrong entries marked)' if not correct else ''}:</div>"
            f"<div class='dh-math'>{shown}</div>") if shown else ""
    return (f"{mathview.CSS}<div class='dh-text dh-feedback' style='border-left:4px solid {color};padding:4px 8px;margin:2px 0'>"
            f"<div style='color:{color};font-weight:600'>{mark}{mathview.prose_html(text)}</div>{back}"
            f"{page_scripts.scroll_into_view()}</div>")


def _problems_html(lessons, library) -> str:
    """The box listing lesson files with problems ("" when there is none)."""
    items = [f"<li><code>{html.escape(str(x.error))}</code></li>" for x in lessons if x.broken]
    items += [f"<li><code>{html.escape(str(e))}</code></li>" for e in library.errors]
    return _box("<b>Lesson files with problems</b><ul>" + "".join(items) + "</ul>") if items else ""


def _step_labels(lesson: Lesson) -> tuple[str, ...]:
    return tuple(f"{k + 1}. {st.title}" for k, st in enumerate(lesson.steps))


def _lesson_labels(lessons) -> tuple[str, ...]:
    return tuple(f"{k + 1}. {x.title}" + (" (broken)" if x.broken else "") for k, x in enumerate(lessons))


def _inline(text: str) -> str:
    """Markdown + math for one line (no surrounding paragraph)."""
    out = _safe_html(text).strip()
    return out[3:-4] if out.startswith("<p>") and out.endswith("</p>") else out


PANEL_PLACES = {
    "sliders": ("Joints", "the joint sliders"),
    "dh_table": ("Matrices", "the DH table"),
    "matrices": ("Matrices", "Aᵢ and T"),
    "frames": ("View", "the frame overlays"),
    "jacobian": ("Matrices", "J"),
    "det": ("Singularity", "det J"),
    "singularities": ("Singularity", "the vanishing factors"),
    "dynamics": ("Derivation", "D(q), C, g"),
    "derivation": ("Derivation", "the derivation steps"),
    "exercise": ("Lesson", "the exercise below"),
}
"""A lesson step's ``panels`` name -> (the notebook tab or control folder where it is, what to look
at there).  viser cannot switch a tab from the server, so the step says where to look."""


def look_at_html(panels) -> str:
    """One line naming where a step's panels are, e.g. "Look at: Matrices (the DH table, A_i and T)"."""
    places: dict[str, list[str]] = {}
    for name in panels:
        where, what = PANEL_PLACES[name]
        places.setdefault(where, []).append(what)
    if not places:
        return ""
    parts = [f"<b>{html.escape(where)}</b> ({html.escape(', '.join(whats))})" for where, whats in places.items()]
    return f"<div style='font-size:0.85em;color:#555;margin-top:6px'>Look at: {' · '.join(parts)}</div>"


def _box(body: str) -> str:
    return mathview.text_block(body)


@lru_cache(maxsize=1024)
def _safe_html(text: str) -> str:
    try:
        return to_html(text)
    except ValueError as exc:  # content errors are caught at load; this is a last resort
        return f"<pre>{html.escape(text)}</pre><p><i>{html.escape(str(exc))}</i></p>"
