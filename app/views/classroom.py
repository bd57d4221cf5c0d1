"""Presenter mode's classroom: the token field, "Follow the presenter", "Ask the class", the class overview.

Built only with ``--presenter``.  Every tab gets, at the top of the controls panel::

    Presenter token      [text; what is typed is masked]   hidden (and cleared) once this tab presents
    Follow the presenter [x]                               a student's switch: off = work alone

The presenter's tab (and no other) gets a notebook tab "Class"::

    Class overview       connected tabs (following / working alone); for each exercise of the
                         presenter's lesson: tried, right, the most frequent diagnosed mistakes;
                         per student name what they solved (lessons.overview, live)
    Exercise [dropdown]  Ask the class | Reveal the solution | Stop asking
    Course               Reload course, and the course folder's messages (file:line: field: ...)

A follower's tab shows an asked exercise in a floating window "Question from the presenter"
(answer, Send answer, feedback; the solution once revealed).  Answers are checked off the event
loop and recorded in the student's progress file with the checker's diagnosis; the presenter's
overview counts them (``App.progress_changed``).  What follows the presenter (lesson, step,
overlays, pose, the question) travels through the core (:meth:`app.presenter.Presenter.share`).

The notebook tab follows too (shared as ``"tab"``, the tab's title): viser cannot select a tab from
the server nor tell it which tab was clicked, so every page reports its selected tab into a hidden
text field (``session.shown_tab``, the core's), the presenter's is shared, and a follower's page
selects the tab itself, both by the scripts of
:mod:`app.page_scripts` (the one place that knows viser's page).  A tab working alone keeps its own.
"""

from __future__ import annotations

import html
import logging
import threading
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from ..page_scripts import select_tab_html
from ..session import FIRST_TAB, ORDER, Session
from ..viser_internals import gui_uuid
from . import View

__all__ = ["ClassroomView", "Question", "overview_html"]

log = logging.getLogger("app.classroom")

PRESENTER_ONLY_TABS = ("Class",)
"""Notebook tabs that only the presenter has: a follower keeps its tab when the presenter opens one."""
REFRESH_S = 1.0
"""How often the presenter's overview is recomputed (only sent when it changed)."""
MASK_CSS = ("<style>.mantine-Flex-root:has(> div > p > label[for=\"{uuid}\"]) input"
            "{{-webkit-text-security:disc;text-security:disc}}</style>")
"""viser's text input has no password type: this masks the typed characters of one field (by the
uuid its label points at) as a password field does.  The field is cleared and hidden once accepted."""


@dataclass(frozen=True)
class Question:
    """What the presenter asks the class (shared with every follower as ``"ask"``)."""

    exercise: Any
    """The :class:`lessons.model.Exercise` (the presenter's catalogue: every tab checks the same one)."""
    tables: Any
    """The presenter's DH tables (``Library.tables``: a dh_table exercise is checked against them)."""
    revealed: bool = False
    """The presenter revealed the solution."""


class ClassroomView(View):
    """The classroom widgets of one tab (presenter mode only)."""

    name = "classroom"

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        self.token = None
        self.follow = None
        self.class_tab = None
        self.w: dict[str, Any] = {}
        self.question_panel = None
        self.q: dict[str, Any] = {}
        self.question: Question | None = None
        self._stop = threading.Event()
        self._shown_html = ""
        self.tab_select = None
        self._tab_requests = 0
        if not session.app.presenter_mode:
            return
        gui, g = session.gui, session.guard
        self.token = gui.add_text("Presenter token", "", order=ORDER["robot"] + 0.5,
                                  hint="Type the token printed in the terminal to lead the class")
        uuid = gui_uuid(self.token)
        self.mask = gui.add_html(MASK_CSS.format(uuid=uuid), order=ORDER["robot"] + 0.51) if uuid else None
        if uuid is None:
            log.warning("viser changed: the presenter token field is not masked (it is still cleared once accepted)")
        self.token_note = gui.add_html("", order=ORDER["robot"] + 0.52)
        """What the last try got ("Wrong presenter token", "wait 4 s"): beside the field, where the
        status line's background messages cannot overwrite it."""
        self.follow = gui.add_checkbox("Follow the presenter", True, order=ORDER["robot"] + 0.6,
                                       hint="Untick to work alone; tick to come back to the presenter's lesson and arm")
        self.tab_select = gui.add_html("", order=ORDER["robot"] + 0.61)
        """A follower's page script that selects the presenter's notebook tab (app.page_scripts)."""
        self.token.on_update(self._typed_in_order)
        self.follow.on_update(g(lambda _e: self._follow_switched()))
        session.on_role(self.show_role)
        session.on_shared("ask", self.show_question)
        session.on_shared("tab", self.show_tab)
        session.on_tab(self._share_tab)
        session.on_close(lambda _s: self._stop.set())

    # ------------------------------------------------------------------ token and follow switch
    async def _typed_in_order(self, _event) -> None:
        """The token field changed.  A coroutine, so viser runs it on its event loop right after it
        stored this message's value, in message order: here ``self.token.value`` is the text this very
        message carried.  A plain callback runs later on viser's thread pool and reads whatever the
        field holds by then: twenty quick tries were checked as a few repeated texts, and when the
        server was busy, as the last one (the right token counted against none of the wrong ones).
        The check itself runs on one ordered thread (:func:`_token_thread`), off the event loop."""
        text = self.token.value
        if text:
            _token_thread().submit(self.session.guard(self._typed), text)

    def _typed(self, text: str) -> None:
        attempt = self.session.app.try_presenter(self.session, text)
        if attempt is not None and not attempt.accepted:
            self.token_note.content = ("<div style='font-size:0.8em;color:#b42318;padding:0 9px'>"
                                       f"{html.escape(attempt.message)}</div>")

    def _follow_switched(self) -> None:
        s = self.session
        if s.app.presenter is s:
            return
        presenter = s.app.presenter_state
        if self.follow.value:
            presenter.rejoin(s)
            s.status("Following the presenter: their lesson, step and arm. Untick “Follow the presenter” to work alone.")
        else:
            presenter.step_away(s)
            s.status("Working alone: your own lesson and arm. Tick “Follow the presenter” to come back.")

    def show_role(self, session: Session) -> None:
        presenting = session.app.presenter is session
        if presenting:
            self.token.value = ""  # the token never stays on the (projected) presenter's page
        self.token.visible = not presenting
        self.token_note.visible = not presenting
        if self.mask is not None:
            self.mask.visible = not presenting
        if presenting:
            self.token_note.content = ""
        self.follow.visible = not presenting
        if presenting:
            self._share_tab(session)  # (a tab presenting again: its page shows the tab it last reported)
        if presenting and self.class_tab is None:
            self._build_class_tab()
            self.close_question()
        elif not presenting and self.class_tab is not None:
            self._remove_class_tab()
        if not presenting and session.follower and not self.follow.value:
            self.follow.value = True  # another tab took over: this one follows again

    # ------------------------------------------------------------------ the notebook tab follows
    def _share_tab(self, session: Session) -> None:
        """The presenter's page shows another notebook tab (``session.shown_tab``, reported by every
        page): share it with the followers (no-op unless this tab presents)."""
        if session.shown_tab:
            session.share("tab", session.shown_tab)

    def show_tab(self, session: Session, title: str) -> None:
        """A follower: show the presenter's notebook tab ``title`` (a page script selects it)."""
        if session.presenting or not session.follower or not title or title in PRESENTER_ONLY_TABS:
            return
        self._tab_requests += 1
        self.tab_select.content = select_tab_html(title, self._tab_requests, FIRST_TAB)

    # ------------------------------------------------------------------ the presenter's Class tab
    def _build_class_tab(self) -> None:
        s, w = self.session, self.w
        gui, g = s.gui, s.guard
        self.class_tab = s.notebook_tab("Class")
        with self.class_tab:
            w["overview"] = gui.add_html(_box("<b>Class overview</b>"))
            w["exercise"] = gui.add_dropdown("Exercise", ("-",), hint="An exercise of your lesson to ask every follower")
            w["ask"] = gui.add_button("Ask the class", hint="Open the exercise on every follower's screen")
            w["reveal"] = gui.add_button("Reveal the solution", disabled=True)
            w["stop"] = gui.add_button("Stop asking", disabled=True)
            w["reload"] = gui.add_button("Reload course", disabled=s.app.course is None,
                                         hint="Read the course folder again (it is also watched)")
            w["course"] = gui.add_html("")
        w["ask"].on_click(g(lambda _e: self.ask()))
        w["reveal"].on_click(g(lambda _e: self.reveal()))
        w["stop"].on_click(g(lambda _e: self.stop_asking()))
        w["reload"].on_click(g(lambda _e: self.reload_course()))
        self._stop = threading.Event()
        self.refresh()
        threading.Thread(target=self._refresh_loop, args=(self._stop,), name="app-class-overview", daemon=True).start()

    def _remove_class_tab(self) -> None:
        self._stop.set()
        self.class_tab.remove()
        self.class_tab = None
        self.w.clear()
        self._shown_html = ""

    def _refresh_loop(self, stop: threading.Event) -> None:
        while not stop.wait(REFRESH_S):
            if self.session.closed:
                return
            try:
                self.refresh()
            except Exception:  # noqa: BLE001 - the overview must never stop refreshing
                log.exception("class overview refresh failed")

    def _lesson(self):
        view = self.session.views.get("lesson")
        return getattr(view, "lesson", None), getattr(view, "library", None), getattr(view, "exercise", None)

    def refresh(self) -> None:
        """Recompute the overview (and the exercise list) from the app's live class progress."""
        from lessons.overview import lesson_exercises  # noqa: PLC0415

        s, w = self.session, self.w
        if not w:
            return
        lesson, _library, current = self._lesson()
        ids = lesson_exercises(lesson) if lesson is not None and not getattr(lesson, "broken", False) else []
        if self.question is not None and self.question.exercise.id not in ids:
            ids.append(self.question.exercise.id)
        options = tuple(ids) or ("-",)
        if tuple(w["exercise"].options) != options:
            w["exercise"].options = options
            w["exercise"].value = current.id if current is not None and current.id in options else options[0]
        tabs = [t for t in s.app.open_sessions() if t is not s]
        following = sum(1 for t in tabs if t.follower)
        text = overview_html(s.app.class_progress.overview(ids), len(tabs) + 1, following, len(tabs) - following,
                             title=getattr(lesson, "title", ""))
        if text != self._shown_html:
            self._shown_html = text
            w["overview"].content = text
        course = s.app.course
        if course is not None:
            messages = course.messages()[-8:]
            items = "".join(f"<li class='{m.level}'><code>{html.escape(m.text)}</code></li>" for m in messages)
            problems = "".join(f"<li><code>{html.escape(p)}</code></li>" for p in course.catalogue.problems)
            body = (f"<b>Course folder</b> (version {course.catalogue.version})"
                    + (f"<p style='color:#b42318'>Problems (the last good version stays in use):</p><ul>{problems}</ul>"
                       if problems else "<p>No problems.</p>")
                    + (f"<details><summary>Log</summary><ul>{items}</ul></details>" if items else ""))
            content = _box(body)
            if w["course"].content != content:
                w["course"].content = content

    # ------------------------------------------------------------------ ask the class
    def _chosen(self):
        lesson, library, _current = self._lesson()
        if library is None:
            return None, None
        return library.exercises.get(self.w["exercise"].value), library.tables

    def ask(self) -> None:
        ex, tables = self._chosen()
        if ex is None:
            self.session.status("Choose an exercise of your lesson to ask.")
            return
        self.question = Question(ex, tables)
        self.session.share("ask", self.question)
        self.w["reveal"].disabled = self.w["stop"].disabled = False
        self.session.status(f"Asked the class: {ex.id}. Answers are counted in the Class tab.")
        self.refresh()

    def reveal(self) -> None:
        if self.question is not None:
            self.question = Question(self.question.exercise, self.question.tables, revealed=True)
            self.session.share("ask", self.question)
            self.session.status("Solution revealed to the class.")

    def stop_asking(self) -> None:
        self.question = None
        self.session.share("ask", None)
        self.w["reveal"].disabled = self.w["stop"].disabled = True
        self.session.status("Question closed on every follower.")

    def reload_course(self) -> None:
        course = self.session.app.course
        if course is None:
            return
        s = self.session

        def done(cat) -> None:
            s.status(f"Course reloaded (version {cat.version})" + (f": {len(cat.problems)} problem(s), the last good "
                     "version stays in use." if cat.problems else ". New tabs show it."))
            self.refresh()
        s.run_in_background(course.reload, on_done=done, timeout_s=60.0, progress_text="Reloading the course…")

    # ------------------------------------------------------------------ a follower's question window
    def show_question(self, session: Session, question: "Question | None") -> None:
        """The presenter asked (or revealed, or closed) a question."""
        if session.app.presenter is session:
            return
        if question is None:
            self.close_question()
            return
        same = self.question is not None and self.question.exercise is question.exercise
        self.question = question
        if not same:
            self._open_question(question)
        if question.revealed:
            self._show_solution(question)

    def _open_question(self, question: Question) -> None:
        from lessons.render import to_html  # noqa: PLC0415

        self.close_question(keep=True)
        s, q = self.session, self.q
        gui, g = s.gui, s.guard
        ex = question.exercise
        width = int(getattr(s.client.camera, "image_width", 0) or 1280)
        self.question_panel = panel = gui.add_panel()
        panel.float(x=max(0, width // 2 - 230), y=60, width=460, height=360)
        with panel.add_tab("Question from the presenter"):
            q["prompt"] = gui.add_html(_box("<b>Question from the presenter</b>" + to_html(ex.prompt)))
            q["answer"] = gui.add_text("Your answer", "", multiline=True,
                                       hint="Plain math (a1*sin(q2), [[a, b], [c, d]]) or LaTeX")
            q["send"] = gui.add_button("Send answer")
            q["feedback"] = gui.add_html("")
            q["solution"] = gui.add_html("", visible=False)
        if ex.kind == "pose":
            q["answer"].visible = False
            q["send"].label = "Send this pose"
        q["send"].on_click(g(lambda _e: self.send_answer()))

    def send_answer(self) -> None:
        question = self.question
        if question is None or not self.q:
            return
        from lessons.exercises import check_exercise, check_pose  # noqa: PLC0415

        s, q = self.session, self.q
        ex = question.exercise
        lesson_view = s.views.get("lesson")
        student = lesson_view.student_id() if lesson_view is not None else f"tab-{s.client.client_id}"
        text = q["answer"].value
        pose = s.q if ex.kind == "pose" else None
        q["send"].disabled = True
        q["feedback"].content = _box("<i>Checking…</i>")

        def job():
            verdict = check_pose(ex, pose) if pose is not None else check_exercise(ex, text, question.tables)
            progress = _store().record_attempt(student, ex.id, correct=verdict.correct, cause=verdict.cause,
                                               answer=text or None)
            return verdict, progress

        def done(result) -> None:
            verdict, progress = result
            s.app.note_progress(progress)  # the presenter's overview counts it
            if self.q is q:
                q["send"].disabled = False
                colour = "#067d3f" if verdict.correct else "#b42318"
                q["feedback"].content = _box(f"<b style='color:{colour}'>{html.escape(verdict.feedback)}</b>")

        def failed(exc: BaseException) -> None:
            if self.q is q:
                q["send"].disabled = False
                q["feedback"].content = _box(f"Could not check: {html.escape(str(exc))}")

        s.run_in_background(job, on_done=done, on_error=failed, timeout_s=30.0)

    def _show_solution(self, question: Question) -> None:
        from lessons.exercises import expected_answer  # noqa: PLC0415
        from lessons.render import math_to_mathml, to_html  # noqa: PLC0415

        s, q = self.session, self.q
        ex = question.exercise

        def job():
            import sympy  # noqa: PLC0415

            try:
                value = expected_answer(ex, question.tables).value
                shown = math_to_mathml(sympy.latex(value), display=True)
            except Exception:  # noqa: BLE001 - a pose exercise has no formula
                shown = ""
            return shown + (to_html(ex.solution) if ex.solution else "")

        def done(body: str) -> None:
            if self.q is q and "solution" in q:
                q["solution"].content = _box("<b>Solution</b>" + (body or "<p>(see the presenter)</p>"))
                q["solution"].visible = True

        s.run_in_background(job, on_done=done, timeout_s=60.0, on_error=lambda exc: None)

    def close_question(self, *, keep: bool = False) -> None:
        if self.question_panel is not None:
            try:
                self.question_panel.remove()
            except Exception:  # noqa: BLE001 - gone with the tab
                pass
        self.question_panel = None
        self.q = {}
        if not keep:
            self.question = None

    def remove(self) -> None:
        self._stop.set()
        self.close_question()
        if self.class_tab is not None:
            self._remove_class_tab()
        for h in (self.token, getattr(self, "mask", None), getattr(self, "token_note", None), self.follow,
                  self.tab_select):
            if h is not None:
                h.remove()
        super().remove()


# ---------------------------------------------------------------------- pure helpers
def overview_html(o, tabs: int, following: int, alone: int, *, title: str = "") -> str:
    """The presenter's overview of :class:`lessons.overview.Overview` ``o`` as HTML.

    >>> from lessons.overview import overview
    >>> "Connected tabs: 3" in overview_html(overview([], ["e1"]), 3, 1, 1)
    True
    """
    rows = "".join(
        f"<tr data-exercise=\"{html.escape(e.exercise)}\"><td><code>{html.escape(e.exercise)}</code></td>"
        f"<td style='text-align:right'>{e.tried}</td><td style='text-align:right'>{e.right}</td>"
        f"<td>{html.escape(e.mistakes_text()) or '–'}</td></tr>" for e in o.exercises)
    named = [st for st in o.students if not st.student.startswith("anonymous-")]
    unnamed = len(o.students) - len(named)
    students = "".join(f"<tr><td>{html.escape(st.student)}</td><td>{html.escape(', '.join(st.solved)) or '–'}</td></tr>"
                       for st in named)
    if unnamed:
        students += f"<tr><td colspan='2'><small>and {unnamed} tab(s) without a name</small></td></tr>"
    lesson = f" — {html.escape(title)}" if title else ""
    return _box(
        f"<b>Class overview</b>{lesson} <small>(only on your page)</small>"
        f"<p>Connected tabs: {tabs} <small>(you, {following} following, {alone} working alone)</small></p>"
        "<table style='border-collapse:collapse;width:100%'><tr><th align='left'>Exercise</th><th>tried</th>"
        f"<th>right</th><th align='left'>most frequent mistakes</th></tr>{rows}</table>"
        + (f"<p style='margin:8px 0 2px'><b>Per student</b> (solved)</p><table>{students}</table>" if students
           else "<p><small>No answers yet.</small></p>"))


@lru_cache(maxsize=1)
def _token_thread():
    """One thread for every tab's token tries: they are checked (and rate limited) in the order
    they arrived (``concurrent.futures``: idle when nobody types)."""
    from concurrent.futures import ThreadPoolExecutor  # noqa: PLC0415

    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="app-token")


@lru_cache(maxsize=1)
def _store():
    """The students' progress files (``$DH_PROGRESS_DIR``, see :func:`lessons.progress.progress_folder`)."""
    from lessons import ProgressStore  # noqa: PLC0415
    from lessons.progress import progress_folder  # noqa: PLC0415

    return ProgressStore(progress_folder())


def _box(body: str) -> str:
    return f"<div style='padding:2px 9px;font-size:0.9em'>{body}</div>"
