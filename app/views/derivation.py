"""The Derivation tab of the notebook: the whole Euler-Lagrange derivation as one document.

For a robot with mass data and at most 3 joints (planar2r, three_link) the derivation in Spong's
order is derived in a worker process when the robot is shown (cached for every tab) and laid out
as ONE scrollable document: every step with its number, title and anchor (``#dh-step-<n>``), its
MathML, and a marker on the current step; "Previous" / "Next" (and the step list) move the marker
for presenting, light up the step's links in 3D and scroll it into view.  For the UR5 the numbers
D(q), C(q, q̇), g(q) at the slider pose (its symbolic derivation takes minutes: not offered).

Other sources: the three 2R drives and the instructor's D(q), V(q) (typed in the Drives tab,
``app/views/drives.py``).  "evaluate at current pose" puts the current step's numbers (lambdified
once; nothing calls ``subs`` in a callback) and Ḋ − 2C above the document; these numbers follow
the pose only while the page shows this tab (``session.showing``) and catch up when it is opened.
The whole derivation downloads as LaTeX.
"""

from __future__ import annotations

import html
import logging
import math
import threading
import time
from typing import Any

import numpy as np

from robots import drives as drive_models

from .. import dyn_model, mathview, page_scripts
from ..dyn_model import InputError
from ..jobs import SharedResults, UserError
from ..scene import reach, world_rotation
from ..session import Session
from . import View

__all__ = ["DerivationView", "INSTRUCTOR", "MODELS", "ROBOT", "SOURCES", "derived"]

log = logging.getLogger("app")

ROBOT = "This robot"
INSTRUCTOR = "Instructor input (Drives tab)"
SOURCES = (ROBOT,) + tuple(f"2R: {d.title}" for d in drive_models.drives()) + (INSTRUCTOR,)
"""The derivation sources offered in the dropdown."""
DRIVE_OF_SOURCE = {f"2R: {d.title}": d for d in drive_models.drives()}
STEP_COLOR = (255, 170, 0)
VECTOR_COLOR = (200, 40, 160)
"""The vectors a step talks about (r_ci, z_{j-1}), drawn on the arm."""
NUMBERS_INTERVAL_S = 0.1
TAB = "Derivation"
"""The notebook tab of this view; its numbers at the pose are computed only while the page shows it."""
DERIVE_TIMEOUT_S = 120.0
MAX_JOINTS = 6

DEFAULT_QD = (0.5, -0.3, 0.2, -0.4, 0.3, -0.2)
"""q̇ for the numbers when none (or the wrong number of values) is typed: non-zero, so C and Ḋ − 2C mean something."""

MODELS = SharedResults(64)
"""Derivations received from the workers, shared by every tab: (kind, *arguments) -> model or HTML."""


# Worker jobs (module level: they run in ``robots.workers`` processes).
def drive_model(name: str) -> dyn_model.DerivationModel:
    """The derivation of a 2R drive (``robots.drives``) from its D(q), V(q) as an instructor would type them."""
    d = drive_models.drive(name)
    return dyn_model.instructor_model(d.D_text, d.V_text, "q1, q2", d.values_text)


def instructor_job(D: str, V: str, q: str, values: str) -> "dyn_model.DerivationModel | InputError":
    try:
        return dyn_model.instructor_model(D, V, q, values)
    except InputError as exc:  # the instructor's typo: a message, not a traceback in the terminal
        return exc


_JOBS = {"robot": dyn_model.robot_model, "drive": drive_model, "instructor": instructor_job}


def derived(session: Session, key: tuple, *, progress_text: str | None = None, jobs: dict | None = None):
    """The result for ``key`` = ("robot", arm) | ("drive", drive key) | ("instructor", D, V, q, values)
    | (other kinds in ``jobs``): from :data:`MODELS`, else computed once in a worker (blocking:
    call it from a ``run_in_background(..., waits=True)`` job)."""
    kind, *args = key
    fn = {**_JOBS, **(jobs or {})}[kind]
    return MODELS.get(key, lambda: session.call_worker(fn, *args, timeout_s=DERIVE_TIMEOUT_S,
                                                       progress_text=progress_text))


class DerivationView(View):
    """The Derivation tab (all changes under ``session.lock``)."""

    name = "derivation"
    lazy_tab = TAB

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        self.w: dict[str, Any] = {}
        self.model: dyn_model.DerivationModel | None = None
        """The derivation shown (None: not derived yet)."""
        self.model_source = ""
        self.step = 0
        """0-based index of the current step."""
        self.pending = ""
        self._last_numbers = 0.0
        self._numbers_stale = False
        """The pose moved while the tab was not shown: its numbers are due when it is opened."""
        self._numbers_timer: threading.Timer | None = None
        self._syncing = False
        self._build()

    @property
    def arm(self):
        return self.session.robot

    # ------------------------------------------------------------------ building
    def _build(self) -> None:
        session, w = self.session, self.w
        gui = session.gui
        self.tab = session.notebook_tab(TAB)
        with self.tab:
            w["robot_line"] = gui.add_html("")
            w["message"] = gui.add_html("")
            w["source"] = gui.add_dropdown("Source", SOURCES, initial_value=ROBOT)
            w["derive"] = gui.add_button("Derive", hint="Derive in the background (cached)")
            w["step"] = gui.add_dropdown("Current step", ("—",), visible=False)
            w["prev"] = gui.add_button("◀ Previous", visible=False)
            w["next"] = gui.add_button("Next ▶", visible=False)
            w["evaluate"] = gui.add_checkbox("evaluate at current pose", False,
                                             hint="Numbers of the current step at the slider pose (lambdified once)")
            w["qd"] = gui.add_text("q̇ [rad/s]", "", visible=False,
                                   hint="for the numbers: n values, comma-separated; empty = 0.5, -0.3, 0.2, ...")
            w["qdd"] = gui.add_text("q̈ [rad/s²]", "", visible=False,
                                    hint="for the numbers: n values, comma-separated; empty = 0")
            w["step_numbers"] = gui.add_html("")
            w["skew"] = gui.add_html("")
            w["numeric_only"] = gui.add_html("", visible=False)
            w["document"] = gui.add_html("")
            w["step_latex"] = gui.add_text("LaTeX of the current step", "", multiline=True, visible=False,
                                           hint="Select and copy")
            w["export"] = gui.add_button("Download the derivation as LaTeX (.tex)", visible=False)
            w["show_doc"] = gui.add_checkbox("show the LaTeX document", False, visible=False)
            w["doc"] = gui.add_text("LaTeX document", "", multiline=True, visible=False)
        locked = self.locked
        w["derive"].on_click(locked(lambda _e: self.derive()))
        w["source"].on_update(locked(lambda _e: self._source_changed()))
        w["step"].on_update(locked(lambda _e: self._step_chosen()))
        w["prev"].on_click(locked(lambda _e: self.select_step(self.step - 1)))
        w["next"].on_click(locked(lambda _e: self.select_step(self.step + 1)))
        w["evaluate"].on_update(locked(lambda _e: self._evaluate_toggled()))
        for key in ("qd", "qdd"):
            w[key].on_update(locked(lambda _e: self.render_numbers(force=True)))
        w["export"].on_click(locked(lambda _e: self.export()))
        w["show_doc"].on_update(locked(lambda _e: self._show_doc()))
        session.on_robot(self.show_robot)
        session.on_pose(self.show_pose)
        session.on_pose(self.show_numbers, throttled=True)
        session.on_tab(self._tab_changed)
        session.on_close(lambda _s: self._cancel_timer())
        with session.lock:
            self.show_robot(session)

    def show_error(self, text: str) -> None:
        self.message(text, error=True)

    def message(self, text: str, *, error: bool = False) -> None:
        """The tab's own status line (and the app's status line for errors)."""
        self.w["message"].content = mathview.note(text, error=error)
        if error:
            self.session.status(text)

    # ------------------------------------------------------------------ deriving
    def derive(self, source: str | None = None, *, instructor: tuple[str, str, str, str] | None = None,
               report=None) -> None:
        """Start deriving ``source`` (default: the dropdown's) in the background; cached results are
        instant.  ``instructor``: the (D, V, q, values) texts for the instructor source (default:
        the Drives tab's boxes).  ``report(ok, text)``: also told the outcome (the Drives tab shows it)."""
        source = source or self.w["source"].value
        arm = self.arm
        if source == ROBOT and not dyn_model.supports_symbolic(arm):
            if arm.links is None:
                self.message(f"{arm.title} has no mass data ([[links]] in its robot file): no dynamics to derive. "
                             "The 2R drives and the instructor input still work (Source).")
                self.show_numeric_only(False)
            else:
                self.message(f"{arm.title}: {arm.n} joints — the symbolic derivation has ~10⁵ operations per entry "
                             "and takes minutes, so it is not derived here. Below: the NUMBERS D(q), C(q, q̇), g(q) "
                             "at the slider pose.")
                self.show_numeric_only(True)
            return
        if source == INSTRUCTOR:
            texts = instructor or self.session.views["drives"].instructor_input()
            key = ("instructor", *texts)
            what = "the instructor's D(q), V(q)"
        elif source in DRIVE_OF_SOURCE:
            key = ("drive", DRIVE_OF_SOURCE[source].name)
            what = DRIVE_OF_SOURCE[source].title
        else:
            key = ("robot", arm)
            what = arm.title
        progress = f"Deriving the dynamics of {what}…"
        self.pending = source
        self.w["derive"].disabled = True
        self.message(f"Deriving {what} in the background (Euler-Lagrange, Spong's order)…")
        session = self.session

        def done(model):
            with session.lock:
                self.pending = ""
                self.w["derive"].disabled = False
                if model is None:
                    return
                if isinstance(model, InputError):
                    failed(model)
                    return
                if source == ROBOT and self.arm is not arm:
                    self.message("Derived, but the robot changed meanwhile: press Derive again.")
                    return
                self.show_model(model, source)
                if report is not None:
                    report(True, f"Derived: {model.title}, {len(model.steps)} steps in the Derivation tab.")

        def failed(exc):
            with session.lock:
                self.pending = ""
                self.w["derive"].disabled = False
                name = getattr(exc, "remote_type", "") or type(exc).__name__  # remote: raised in the worker
                text = str(exc) if isinstance(exc, (InputError, UserError, TimeoutError)) else f"{name}: {exc}"
                self.message(f"Could not derive {what}: {text}", error=True)
                if report is not None:
                    report(False, f"Could not derive {what}: {text}")

        session.run_in_background(lambda: derived(session, key, progress_text=progress), on_done=done,
                                  on_error=failed, timeout_s=DERIVE_TIMEOUT_S + 15.0, progress_text=progress,
                                  waits=True)

    def show_model(self, model: dyn_model.DerivationModel, source: str) -> None:
        self.model = model
        self.model_source = source
        self.step = 0
        w = self.w
        self._syncing = True
        try:
            w["source"].value = source
            w["step"].options = [mathview.plain_title(s.label) for s in model.steps]
            w["step"].value = w["step"].options[0]
        finally:
            self._syncing = False
        for key in ("step", "prev", "next", "step_latex", "export", "show_doc"):
            w[key].visible = True
        w["numeric_only"].visible = False
        w["doc"].value = model.latex_document if w["show_doc"].value else ""
        self.render_document()
        self.render_step()
        # last: the page shows "all N steps below" once the steps are sent (messages arrive in order)
        note = "" if model.numeric else f" (numbers need values for: {', '.join(model.missing)})"
        self.message(f"{model.title}: all {len(model.steps)} steps below{note}. Previous / Next move the marker.")

    def show_numeric_only(self, numbers: bool) -> None:
        self.model = None
        self.model_source = ROBOT
        for key in ("step", "prev", "next", "step_latex", "export", "show_doc", "doc"):
            self.w[key].visible = False
        self.w["document"].content = ""
        self.w["step_numbers"].content = ""
        self.w["skew"].content = ""
        self.w["numeric_only"].visible = numbers
        if numbers:
            self.render_numbers(force=True)

    # ------------------------------------------------------------------ the document and its marker
    def render_document(self, *, scroll: bool = False) -> None:
        """Every step as one document; the current one marked (and, ``scroll``, scrolled into view)."""
        model = self.model
        if model is None:
            self.w["document"].content = ""
            return
        blocks = []
        for k, s in enumerate(model.steps):
            current = k == self.step
            cls = "dh-step dh-current" if current else "dh-step"
            marker = " <span style='color:#b36b00;font-size:0.85em'>◀ current step</span>" if current else ""
            jump = (page_scripts.scroll_into_view(f"#dh-step-{s.number}") if current and scroll else "")
            blocks.append(f"<div id='dh-step-{s.number}' class='{cls}'>"
                          f"<div class='dh-title'><a href='#dh-step-{s.number}' style='color:inherit;"
                          f"text-decoration:none'>{html.escape(str(s.number))}.</a> "
                          f"{mathview.title_html(s.title)}{marker}</div>"
                          f"<div class='dh-math'>{mathview.breakable(s.mathml)}</div>{jump}</div>")
        title = f"<h3 style='margin:4px 0'>{html.escape(model.title)}</h3>"
        self.w["document"].content = mathview.text_block(title + "".join(blocks))

    def select_step(self, index: int) -> None:
        if self.model is None:
            return
        self.step = max(0, min(index, len(self.model.steps) - 1))
        self._syncing = True
        try:
            self.w["step"].value = self.w["step"].options[self.step]
        finally:
            self._syncing = False
        self.render_document(scroll=True)
        self.render_step()

    def render_step(self) -> None:
        model = self.model
        if model is None:
            return
        s = model.steps[self.step]
        self.w["step_latex"].value = s.latex
        self.w["prev"].disabled = self.step == 0
        self.w["next"].disabled = self.step == len(model.steps) - 1
        if self.model_source == ROBOT:
            self.session.clear_highlight()
            if s.links:
                self.session.highlight_links(s.links, STEP_COLOR)
        self.draw_step(self.session)
        self.render_numbers(force=True)

    # ------------------------------------------------------------------ the current step in 3D
    def step_vectors(self, session: Session) -> dict[str, tuple[np.ndarray, np.ndarray, str]]:
        """What the current step talks about, as world segments: key -> (start, end, label).

        A centre-of-mass, velocity or inertia step of link i: r_ci, from o_0 to the centre of mass
        of link i; an angular-velocity step of link i: the joint axes z_0 .. z_{i-1} it sums.
        Nothing while the page shows another notebook tab (the Lesson's own drawing is on the arm then)."""
        model, arm = self.model, session.robot
        if model is None or self.model_source != ROBOT or arm.links is None or not session.showing(TAB):
            return {}
        s = model.steps[self.step]
        if not s.links:
            return {}
        i = max(s.links)
        T = np.asarray(session.pose.kin.frames)
        R = world_rotation(arm)
        out = {}
        if s.kind in ("com", "velocity", "link_inertia") and 1 <= i <= len(arm.links):
            com = T[i] @ np.array([*arm.links[i - 1].com, 1.0])
            out["r_c"] = (R @ T[0][:3, 3], R @ com[:3], f"to the centre of mass of link {i}")
        elif s.kind == "angular_velocity":
            L = reach(arm)
            for j in range(1, i + 1):
                if arm.dh[j - 1].joint != "R":
                    continue
                o, z = T[j - 1][:3, 3], T[j - 1][:3, 2]
                out[f"z{j - 1}"] = (R @ (o - 0.25 * L * z), R @ (o + 0.25 * L * z), f"z{_sub(str(j - 1))}")
        return out

    def draw_step(self, session: Session) -> None:
        """Draw the current step's vectors (and remove the previous step's)."""
        session.labels_moved()
        vectors = self.step_vectors(session)
        wanted = set(vectors) | {f"{k}_label" for k in vectors}
        for key in [k for k in self.scene_nodes if k not in wanted]:
            self.scene_nodes.pop(key).remove()
        for key, (a, b, text) in vectors.items():
            segment = np.array([[a, b]], dtype=np.float32)
            line = self.scene_nodes.get(key)
            if line is None:
                self.scene_nodes[key] = session.scene.add_line_segments(
                    self.node_path(key), segment, VECTOR_COLOR, thickness=4.0, thickness_units="screen")
                self.scene_nodes[f"{key}_label"] = session.scene.add_label(
                    self.node_path(f"{key}_label"), text, position=tuple(float(x) for x in b), anchor="bottom-left")
            else:
                line.points = segment
                self.scene_nodes[f"{key}_label"].position = tuple(float(x) for x in b)

    # ------------------------------------------------------------------ numbers at the pose
    def state(self, n: int, source: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
        """(q, q̇, q̈, description) for the numbers of a source with n joint variables."""
        qd = _rates(self.w["qd"].value, n, DEFAULT_QD)
        qdd = _rates(self.w["qdd"].value, n, (0.0,) * MAX_JOINTS)
        arm = self.arm
        if source in DRIVE_OF_SOURCE:
            q = self.session.views["drives"].drive_pose(DRIVE_OF_SOURCE[source].name)
            where = "the drive's pose"
        elif source == INSTRUCTOR and n != arm.n:
            return np.zeros(n), qd, qdd, f"q = 0 (the {arm.title} has {arm.n} joints, the input {n})"
        else:
            q, where = self.session.q, "the slider pose"
        degs = ", ".join(f"{math.degrees(x):.1f}°" for x in q)
        return q, qd, qdd, f"{where}: q = ({degs})"

    def render_numbers(self, *, force: bool = False) -> None:
        """Numbers of the current step (and Ḋ − 2C); throttled while a slider moves."""
        w = self.w
        if self.model is None and self.model_source == ROBOT and w["numeric_only"].visible:
            pass  # the UR5: numbers whatever the checkbox says
        elif not w["evaluate"].value:
            w["step_numbers"].content = ""
            w["skew"].content = ""
            return
        now = time.monotonic()
        if not force and now - self._last_numbers < NUMBERS_INTERVAL_S:
            if self._numbers_timer is None:
                def later():
                    with self.session.lock:
                        self._numbers_timer = None
                        if not self.session.closed:
                            self.session.guard(self.render_numbers)(force=True)
                self._numbers_timer = threading.Timer(NUMBERS_INTERVAL_S, later)
                self._numbers_timer.daemon = True
                self._numbers_timer.start()
            return
        self._last_numbers = now
        if self.model is None:
            if self.arm.links is not None and self.arm.gravity is not None and w["numeric_only"].visible:
                self._render_numeric_only()
            return
        model = self.model
        if not model.numeric:
            w["step_numbers"].content = mathview.text_block(
                f"<div style='color:#8d6e63'>Numbers need a value for: {html.escape(', '.join(model.missing))} "
                "(the Values box in the Drives tab).</div>")
            w["skew"].content = ""
            return
        q, qd, qdd, where = self.state(model.n, self.model_source)
        values = model.evaluate(q, qd, qdd)
        s = model.steps[self.step]
        value = values[self.step]
        rates = ("q̇ = (" + ", ".join(f"{x:g}" for x in qd) + ") rad/s, q̈ = ("
                 + ", ".join(f"{x:g}" for x in qdd) + ") rad/s²")
        body = "<span style='color:#666'>(this step is text only)</span>" if value is None else \
            dyn_model.numbers_html(value)
        w["step_numbers"].content = mathview.text_block(
            f"<div style='background:#f5f7fa;border-left:4px solid #f59f00;padding:2px 8px'>"
            f"<div>Numbers at {html.escape(where)}, {html.escape(rates)}:</div>"
            f"<div><i>{s.number}. {mathview.title_html(s.title)}</i> =</div><div class='dh-math'>{body}</div></div>")
        w["skew"].content = mathview.text_block(mathview.pretty_dots(dyn_model.skew_html(model.skew(q, qd))))

    def _render_numeric_only(self) -> None:
        arm = self.arm
        q, qd, _, where = self.state(arm.n, ROBOT)
        pose = self.session.pose
        if pose.arm is arm and np.array_equal(pose.q, q):  # the same for every tab at this pose: once per pose
            numeric, skew = pose.cached(("derivation.numeric_only", tuple(qd)),
                                        lambda: self._numeric_only_html(arm, q, qd, where))
        else:
            numeric, skew = self._numeric_only_html(arm, q, qd, where)
        self.w["numeric_only"].content = numeric
        self.w["skew"].content = skew

    @staticmethod
    def _numeric_only_html(arm, q, qd, where: str) -> tuple[str, str]:
        """(the numbers block, the D' - 2C block) of a robot without a symbolic derivation."""
        t = dyn_model.numeric_terms(arm, q, qd)
        parts = [
            f"<div class='dh-title'>{html.escape(arm.title)}: NUMBERS at {html.escape(where)} (not symbolic)</div>",
            "<div>D(q) [kg m²]</div><div class='dh-math'>" + mathview.numeric_matrix(t.D, 3) + "</div>",
            "<div>C(q, q̇) with q̇ = (" + html.escape(", ".join(f"{x:g}" for x in qd)) + ") rad/s</div>"
            "<div class='dh-math'>" + mathview.numeric_matrix(t.C, 3) + "</div>",
            "<div>g(q) [N m]</div><div class='dh-math'>" + mathview.numeric_matrix(t.g[:, None], 3) + "</div>",
            f"<div>K = {t.K:.4g} J, V = {t.V:.4g} J</div>",
        ]
        return (mathview.text_block("".join(parts)),
                mathview.text_block(mathview.pretty_dots(dyn_model.skew_html(t.skew))))

    # ------------------------------------------------------------------ export
    def export(self) -> None:
        if self.model is None:
            raise InputError("derive first: there is no derivation to export")
        if self.model_source == ROBOT:
            name = self.arm.name
        elif self.model_source == INSTRUCTOR:
            name = "instructor"
        else:
            name = self.model_source.replace("2R: ", "").replace(" ", "_").lower()
        filename = f"dynamics_{name}.tex"
        self.session.client.send_file_download(filename, self.model.latex_document.encode("utf-8"),
                                               save_immediately=True)
        self.message(f"Sent {filename} ({len(self.model.latex_document)} characters, {len(self.model.steps)} steps).")

    # ------------------------------------------------------------------ handlers
    def show_robot(self, session: Session) -> None:
        """A new robot: forget the old derivation; derive this one's (cached, in a worker)."""
        arm = session.robot
        self.model = None
        self.model_source = ""
        self.remove_scene_nodes()
        self.w["robot_line"].content = _robot_line(arm)
        for key in ("step", "prev", "next", "step_latex", "export", "show_doc", "doc"):
            self.w[key].visible = False
        for key in ("document", "step_numbers", "skew"):
            self.w[key].content = ""
        self.w["numeric_only"].visible = False
        self._syncing = True
        try:
            self.w["source"].value = ROBOT
        finally:
            self._syncing = False
        if arm.links is not None:
            self.derive(ROBOT)
        else:
            self.message(f"{arm.title} has no mass data: choose a 2R drive or the instructor input as Source.")

    def show_pose(self, session: Session) -> None:
        if self.scene_nodes:
            self.draw_step(session)

    def show_numbers(self, session: Session) -> None:
        """The numbers at the new pose (a throttled handler: at most every THROTTLE_S while the arm
        moves and once at the final pose, run by the app's one refresher thread, not a timer per tab)."""
        if not session.showing(TAB):  # nobody sees them: computed when the tab is opened
            self._numbers_stale = True
            return
        if self.model_source in (ROBOT, INSTRUCTOR) or self.model is None:
            self.render_numbers(force=True)

    def _tab_changed(self, session: Session) -> None:
        self.draw_step(session)  # the step's vectors are drawn while this tab is shown only
        if self._numbers_stale and session.showing(TAB):
            self._numbers_stale = False
            self.show_numbers(session)

    def _source_changed(self) -> None:
        if not self._syncing and self.model_source != self.w["source"].value:
            self.derive()

    def _step_chosen(self) -> None:
        if self._syncing or self.model is None:
            return
        options = list(self.w["step"].options)
        if self.w["step"].value in options:
            self.select_step(options.index(self.w["step"].value))

    def _evaluate_toggled(self) -> None:
        self.w["qd"].visible = self.w["qdd"].visible = bool(self.w["evaluate"].value)
        self.render_numbers(force=True)

    def _show_doc(self) -> None:
        on = bool(self.w["show_doc"].value)
        self.w["doc"].visible = on
        self.w["doc"].value = self.model.latex_document if on and self.model is not None else ""

    def _cancel_timer(self) -> None:
        if self._numbers_timer is not None:
            self._numbers_timer.cancel()

    def remove(self) -> None:
        self._cancel_timer()
        self.tab.remove()
        super().remove()


_SUB = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


def _sub(text: str) -> str:
    """Unicode subscript digits for a 3D label (labels are plain text): "1" -> "₁"."""
    return text.translate(_SUB)


def _rates(text: str, n: int, default) -> np.ndarray:
    """The typed q̇ or q̈ when it has n entries, else the default pattern (sources differ in n)."""
    if text.strip():
        try:
            return dyn_model.parse_vector(text, n)
        except InputError:
            pass
    return np.array(default[:n], dtype=float)


def _robot_line(arm) -> str:
    if arm.links is None or arm.gravity is None:
        what = "no mass data: the drive configurations and the instructor input still work"
    elif dyn_model.supports_symbolic(arm):
        what = "the whole Euler-Lagrange derivation below (derived in the background, cached)"
    else:
        what = "numbers at the pose (the symbolic derivation takes minutes)"
    return mathview.text_block(f"<div style='font-size:0.9em'><b>{html.escape(arm.title)}</b> — "
                               f"{html.escape(what)}.</div>")
