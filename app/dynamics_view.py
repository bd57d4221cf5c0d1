"""The "Dynamics" tab: Euler-Lagrange step by step beside the 3D view, the three 2R drives, simulation, export.

``build(session)`` is called once per browser tab (see ``app/session.py`` for the Session API).

* Derivation: for a robot with mass data and at most 3 joints (planar2r, three_link) the full
  derivation in Spong's order, derived on demand in a background job (cached per robot); for the UR5
  the numbers D(q), C(q, q̇), g(q) at the slider pose (its symbolic derivation takes minutes: not
  offered).  One step at a time (a list plus Previous / Next), each with its MathML and its LaTeX;
  "evaluate at the current pose" adds its numbers (lambdified once; nothing calls ``subs`` in a
  callback) and D' - 2C; a step's links light up in 3D.
* The three 2R drive configurations: their D(q), what each buys, drawn in 3D under
  ``/dynamics/drives/<key>`` (hidden unless chosen), and derivable like any other source.
* Instructor input: D(q), V(q), the joint names and optional values, parsed safely.
* Simulation: torque sliders, gravity, play / pause / reset; RK4 at 1 kHz in a thread, the pose
  at ~30 Hz, the energy plot.  Pause, a robot change and the tab closing stop the thread.
* Export: the whole derivation as a LaTeX file (a download), and each step's LaTeX.

The logic lives in ``app/dyn_model.py`` (steps, parsing, numbers), ``app/dyn_sim.py`` (integrator,
thread, plot) and ``app/dyn_drives.py`` (drive data and drawing); this module only wires widgets.
"""

from __future__ import annotations

import html
import logging
import math
import threading
import time
import traceback
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np

from . import dyn_drives, dyn_model, dyn_sim
from .dyn_model import InputError

if TYPE_CHECKING:  # pragma: no cover
    from .session import Session

__all__ = ["DynamicsView", "build", "SOURCES"]

log = logging.getLogger("app")

ROBOT = "This robot"
INSTRUCTOR = "Instructor input (below)"
SOURCES = (ROBOT,) + tuple(f"2R: {d.title}" for d in dyn_drives.DRIVES) + (INSTRUCTOR,)
"""The derivation sources offered in the dropdown."""
DRIVE_OF_SOURCE = {f"2R: {d.title}": d for d in dyn_drives.DRIVES}
SHOW_NONE = "none"
SHOW_ALL = "all three, side by side"
SHOW_OPTIONS = (SHOW_NONE,) + tuple(d.title for d in dyn_drives.DRIVES) + (SHOW_ALL,)
STEP_COLOR = (255, 170, 0)
DRIVES_Y = 1.4
"""The drive drawings stand in the vertical plane y = DRIVES_Y (behind the robot), x spaced by DRIVES_DX."""
DRIVES_DX = 2.2
PLOT_INTERVAL_S = 0.25
NUMBERS_INTERVAL_S = 0.1
MAX_TORQUE_SLIDERS = 6
DERIVE_TIMEOUT_S = 120.0

DEFAULT_QD = (0.5, -0.3, 0.2, -0.4, 0.3, -0.2)
"""q̇ for the numbers when none (or the wrong number of values) is typed: non-zero, so C and D' - 2C mean something."""
DEFAULT_D = "[[m1*l1^2 + I1, 0], [0, I2]]"
DEFAULT_V = "m1*g*l1*sin(q1)"
DEFAULT_Q = "q1, q2"
DEFAULT_VALUES = "m1 = 1, l1 = 0.5, I1 = 0.02, I2 = 0.01, g = 9.81"

_BOX = "font-size:0.88em;overflow-x:auto;max-width:100%;"


# Worker jobs (module level: they run in ``robots.workers`` processes, see Session.run_in_worker).
@lru_cache(maxsize=32)
def _drive_model(key: str) -> dyn_model.DerivationModel:
    d = dyn_drives.by_key(key)
    return dyn_model.instructor_model(d.D, d.V, "q1, q2", d.values)


def _instructor_job(D: str, V: str, q: str, values: str) -> "dyn_model.DerivationModel | InputError":
    try:
        return dyn_model.instructor_model(D, V, q, values)
    except InputError as exc:  # the instructor's typo: a message, not a traceback in the terminal
        return exc


_MODELS: "OrderedDict[tuple, Any]" = OrderedDict()
"""Results received from the workers, shared by every tab: (kind, *arguments) -> model or HTML."""
_MODELS_MAX = 64
_MODELS_LOCK = threading.Lock()
_IN_FLIGHT: dict[tuple, threading.Lock] = {}
"""One lock per key being computed: tabs asking for the same derivation at once wait for one worker
call instead of each starting its own (a class opening the Dynamics tab together)."""


def _derived(session: "Session", key: tuple, *, progress_text: str | None = None):
    """The result for ``key`` = ("robot", arm) | ("drive", drive key) | ("instructor", D, V, q, values)
    | ("drives_html",): from the shared cache, else computed once in a worker (blocking: call it
    from a ``run_in_background(..., waits=True)`` job)."""
    with _MODELS_LOCK:
        if key in _MODELS:
            _MODELS.move_to_end(key)
            return _MODELS[key]
        computing = _IN_FLIGHT.setdefault(key, threading.Lock())
    with computing:
        with _MODELS_LOCK:
            if key in _MODELS:  # another tab computed it while this one waited
                return _MODELS[key]
        kind, *args = key
        fn = {"robot": dyn_model.robot_model, "drive": _drive_model, "instructor": _instructor_job,
              "drives_html": _drives_html}[kind]
        try:
            result = session.call_worker(fn, *args, timeout_s=DERIVE_TIMEOUT_S, progress_text=progress_text)
        except BaseException:
            with _MODELS_LOCK:
                _IN_FLIGHT.pop(key, None)
            raise
        with _MODELS_LOCK:  # stored and released together: a later tab finds one or the other
            _MODELS[key] = result
            _IN_FLIGHT.pop(key, None)
            while len(_MODELS) > _MODELS_MAX:
                _MODELS.popitem(last=False)
        return result


_SIM_MODELS: dict[tuple, dyn_sim.SimModel] = {}


def _sim_model(session: "Session", source: str, arm) -> dyn_sim.SimModel:
    """The simulation model for a source: lambdified (here, once) from its derivation, or numeric (UR5)."""
    key = (source, arm)
    if key not in _SIM_MODELS:
        if source == ROBOT and not dyn_model.supports_symbolic(arm):
            model = dyn_sim.model_from_robot(arm)
        else:
            drive = DRIVE_OF_SOURCE.get(source)
            m = _derived(session, ("robot", arm) if source == ROBOT else ("drive", drive.key))
            if isinstance(m, Exception):
                raise m
            model = dyn_sim.model_from_derivation(m.eom, m.values, arm.title if source == ROBOT else drive.title)
        if len(_SIM_MODELS) >= 8:
            _SIM_MODELS.pop(next(iter(_SIM_MODELS)))
        _SIM_MODELS[key] = model
    return _SIM_MODELS[key]


@dataclass(eq=False)
class DynamicsView:
    """Handles and state of one tab's Dynamics panel (all changes under ``session.lock``)."""

    session: "Session"
    w: dict[str, Any] = field(default_factory=dict)
    """Widget handles by name."""
    model: dyn_model.DerivationModel | None = None
    """The derivation shown (None: not derived yet)."""
    model_source: str = ""
    step: int = 0
    """0-based index of the step shown."""
    drives: dict[str, dyn_drives.DriveScene] = field(default_factory=dict)
    sim: dyn_sim.Simulator | None = None
    sim_source: str = ""
    drive_q: dict[str, np.ndarray] = field(default_factory=dict)
    """Joint variables each drive drawing shows (follows the planar 2R pose, or the simulation)."""
    pending: str = ""
    """Source being derived in the background ("" when idle)."""
    _last_plot: float = 0.0
    _last_numbers: float = 0.0
    _numbers_timer: threading.Timer | None = None
    _syncing: bool = False

    # ------------------------------------------------------------------ helpers
    @property
    def arm(self):
        return self.session.robot

    def message(self, text: str, *, error: bool = False) -> None:
        """The tab's own status line (and the app's status line for errors)."""
        color = "#c62828" if error else "#37474f"
        self.w["message"].content = (f"<div style='font-size:0.85em;color:{color};white-space:normal'>"
                                     f"{html.escape(text)}</div>")
        if error:
            self.session.status(text)

    def guard(self, fn):
        """Wrap a callback: any exception becomes a message in the tab, never a traceback in the browser."""
        def wrapper(*args, **kwargs):
            try:
                return fn(*args, **kwargs)
            except InputError as exc:
                self.message(str(exc), error=True)
            except Exception as exc:  # noqa: BLE001
                log.error("dynamics view: %s", "".join(traceback.format_exception(exc)))
                self.message(f"Error: {exc}", error=True)
        wrapper.__name__ = getattr(fn, "__name__", "callback")
        return wrapper

    # ------------------------------------------------------------------ derivation
    def derive(self, source: str | None = None) -> None:
        """Start deriving ``source`` (default: the dropdown's) in the background; cached results are instant."""
        source = source or self.w["source"].value
        arm = self.arm
        if source == ROBOT and not dyn_model.supports_symbolic(arm):
            if arm.links is None:
                self.message(f"{arm.title} has no mass data ([[links]] in its robot file): no dynamics to derive.",
                             error=True)
            else:
                self.message(f"{arm.title}: {arm.n} joints — the symbolic derivation has ~10⁵ operations per entry "
                             "and takes minutes, so it is not derived here. Below: the NUMBERS D(q), C(q, q̇), g(q) at "
                             "the slider pose (tick 'evaluate at current pose').")
                self.show_numeric_only()
            return
        if source == INSTRUCTOR:
            key = ("instructor", self.w["in_D"].value, self.w["in_V"].value, self.w["in_q"].value,
                   self.w["in_values"].value)
            what = "the instructor's D(q), V(q)"
        elif source in DRIVE_OF_SOURCE:
            key = ("drive", DRIVE_OF_SOURCE[source].key)
            what = DRIVE_OF_SOURCE[source].title
        else:
            key = ("robot", arm)
            what = arm.title
        progress = f"Deriving the dynamics of {what}…"
        job = lambda: _derived(self.session, key, progress_text=progress)  # noqa: E731
        self.pending = source
        self.w["derive"].disabled = True
        self.message(f"Deriving {what} in the background (Euler-Lagrange, Spong's order)…")

        def done(model):
            with self.session.lock:
                self.pending = ""
                self.w["derive"].disabled = False
                if model is None:
                    return
                if isinstance(model, InputError):
                    failed(model)
                    return
                if self.w["source"].value != source or (source == ROBOT and self.arm is not arm):
                    self.message("Derived, but the source changed meanwhile: press Derive again.")
                    return
                self.show_model(model, source)

        def failed(exc):
            with self.session.lock:
                self.pending = ""
                self.w["derive"].disabled = False
                name = getattr(exc, "remote_type", "") or type(exc).__name__  # remote: raised in the worker
                text = str(exc) if isinstance(exc, (InputError, TimeoutError)) else f"{name}: {exc}"
                self.message(f"Could not derive {what}: {text}", error=True)

        self.session.run_in_background(job, on_done=done, on_error=failed, timeout_s=DERIVE_TIMEOUT_S + 15.0,
                                       progress_text=progress, waits=True)

    def show_model(self, model: dyn_model.DerivationModel, source: str) -> None:
        self.model = model
        self.model_source = source
        self.step = 0
        w = self.w
        self._syncing = True
        try:
            w["step"].options = [s.label for s in model.steps]
            w["step"].value = model.steps[0].label
        finally:
            self._syncing = False
        for key in ("step", "prev", "next", "step_latex", "export", "show_doc"):
            w[key].visible = True
        w["numeric_only"].visible = False
        note = "" if model.numeric else f" (numbers need values for: {', '.join(model.missing)})"
        self.message(f"{model.title}: {len(model.steps)} steps{note}. Use the list or Previous / Next.")
        w["doc"].value = model.latex_document if w["show_doc"].value else ""
        self.render_step()

    def show_numeric_only(self) -> None:
        self.model = None
        self.model_source = ROBOT
        for key in ("step", "prev", "next", "step_latex", "export", "show_doc", "doc"):
            self.w[key].visible = False
        self.w["step_html"].content = ""
        self.w["step_numbers"].content = ""
        self.w["numeric_only"].visible = True
        self.render_numbers(force=True)

    def select_step(self, index: int) -> None:
        if self.model is None:
            return
        index = max(0, min(index, len(self.model.steps) - 1))
        self.step = index
        self._syncing = True
        try:
            self.w["step"].value = self.model.steps[index].label
        finally:
            self._syncing = False
        self.render_step()

    def render_step(self) -> None:
        model = self.model
        if model is None:
            return
        s = model.steps[self.step]
        self.w["step_html"].content = (
            f"<div style='{_BOX}'><div style='font-weight:600;margin:2px 0'>{html.escape(s.label)}</div>"
            f"{s.mathml}</div>")
        self.w["step_latex"].value = s.latex
        if self.model_source == ROBOT and s.links:
            self.session.clear_highlight()
            self.session.highlight_links(s.links, STEP_COLOR)
        elif self.model_source == ROBOT:
            self.session.clear_highlight()
        self.render_numbers(force=True)

    # ------------------------------------------------------------------ numbers at the pose
    def state(self, n: int, source: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
        """(q, q̇, q̈, description) for the numbers of a source with n joint variables."""
        qd = _rates(self.w["qd"].value, n, DEFAULT_QD)
        qdd = _rates(self.w["qdd"].value, n, (0.0,) * MAX_TORQUE_SLIDERS)
        arm = self.arm
        if source in DRIVE_OF_SOURCE:
            q = self.drive_q.get(DRIVE_OF_SOURCE[source].key)
            q = dyn_drives.from_relative(DRIVE_OF_SOURCE[source], np.radians([45, 60])) if q is None else q
            where = "the drive's pose"
        elif source == INSTRUCTOR and n != arm.n:
            q, where = np.zeros(n), f"q = 0 (the {arm.title} has {arm.n} joints, the input {n})"
            return q, qd, qdd, where
        else:
            q, where = self.session.q, "the slider pose"
        degs = ", ".join(f"{math.degrees(x):.1f}°" for x in q)
        return q, qd, qdd, f"{where}: q = ({degs})"

    def render_numbers(self, *, force: bool = False) -> None:
        """Numbers beside the current step (and D' - 2C); throttled while a slider moves."""
        if not self.w["evaluate"].value:
            self.w["step_numbers"].content = ""
            self.w["skew"].content = ""
            if self.model is None and self.model_source == ROBOT:
                self.w["numeric_only"].content = _numeric_placeholder(self.arm)
            elif self.model is None:
                self.w["numeric_only"].visible = False
            return
        now = time.monotonic()
        if not force and now - self._last_numbers < NUMBERS_INTERVAL_S:
            if self._numbers_timer is None:
                def later():
                    with self.session.lock:
                        self._numbers_timer = None
                        if not self.session.closed:
                            self.guard(self.render_numbers)(force=True)
                self._numbers_timer = threading.Timer(NUMBERS_INTERVAL_S, later)
                self._numbers_timer.daemon = True
                self._numbers_timer.start()
            return
        self._last_numbers = now
        if self.model is None:   # not derived (or the UR5): the numbers D, C, g at the pose, from numpy
            if self.arm.links is not None and self.arm.gravity is not None:
                self.w["numeric_only"].visible = True
                self._render_numeric_only()
            return
        model = self.model
        if not model.numeric:
            self.w["step_numbers"].content = (f"<div style='font-size:0.85em;color:#8d6e63'>Numbers need a value for: "
                                              f"{html.escape(', '.join(model.missing))} (the Values box).</div>")
            self.w["skew"].content = ""
            return
        q, qd, qdd, where = self.state(model.n, self.model_source)
        values = model.evaluate(q, qd, qdd)
        s = model.steps[self.step]
        value = values[self.step]
        rates = ("q̇ = (" + ", ".join(f"{x:g}" for x in qd) + ") rad/s, q̈ = ("
                 + ", ".join(f"{x:g}" for x in qdd) + ") rad/s²")
        if value is None:
            body = "<span style='color:#666'>(this step is text only)</span>"
        else:
            body = dyn_model.numbers_html(value)
        self.w["step_numbers"].content = (
            f"<div style='{_BOX}background:#f5f7fa;border-left:3px solid #ffa000;padding:2px 6px'>"
            f"<div>Numbers at {html.escape(where)}, {html.escape(rates)}:</div>"
            f"<div><i>{html.escape(s.title)}</i> =</div>{body}</div>")
        self.w["skew"].content = dyn_model.skew_html(model.skew(q, qd))

    def _render_numeric_only(self) -> None:
        from . import mathview  # noqa: PLC0415

        arm = self.arm
        q, qd, _, where = self.state(arm.n, ROBOT)
        t = dyn_model.numeric_terms(arm, q, qd)
        parts = [
            f"<div style='font-weight:600'>{html.escape(arm.title)}: NUMBERS at {html.escape(where)} "
            f"(not symbolic)</div>",
            "<div>D(q) [kg m²]</div>" + mathview.numeric_matrix(t.D, 3),
            "<div>C(q, q̇) with q̇ = (" + html.escape(", ".join(f"{x:g}" for x in qd)) + ") rad/s</div>"
            + mathview.numeric_matrix(t.C, 3),
            "<div>g(q) [N m]</div>" + mathview.numeric_matrix(t.g[:, None], 3),
            f"<div>K = {t.K:.4g} J, V = {t.V:.4g} J</div>",
        ]
        self.w["numeric_only"].content = f"<div style='{_BOX}'>" + "".join(parts) + "</div>"
        self.w["skew"].content = dyn_model.skew_html(t.skew)

    # ------------------------------------------------------------------ drives in 3D
    def show_drives(self, choice: str) -> None:
        if not self.drives:
            with self.session.client.atomic():
                for k, d in enumerate(dyn_drives.DRIVES):
                    self.drives[d.key] = dyn_drives.build_drive_scene(
                        self.session.scene, d, f"/dynamics/drives/{d.key}", position=(DRIVES_DX * (k - 1), DRIVES_Y, 0.0))
            self.follow_pose()
        if choice != SHOW_NONE:  # face the drawing(s): position first, then look_at (viser keeps the view direction otherwise)
            far = 5.2 if choice == SHOW_ALL else 3.2
            camera = self.session.client.camera
            x = 0.25 * far   # the GUI panel covers the right of the view: look a little right of centre
            camera.position = (x, DRIVES_Y - far, 0.5 + 0.3 * far)
            camera.look_at = (x, DRIVES_Y, 0.5)
        with self.session.client.atomic():
            for d in dyn_drives.DRIVES:
                on = choice == SHOW_ALL or choice == d.title
                scene = self.drives[d.key]
                scene.root.visible = on
                if choice != SHOW_ALL:
                    scene.root.position = (0.0, DRIVES_Y, 0.0)
                else:
                    k = [x.key for x in dyn_drives.DRIVES].index(d.key)
                    scene.root.position = (DRIVES_DX * (k - 1), DRIVES_Y, 0.0)

    def follow_pose(self) -> None:
        """The drive drawings follow the planar 2R's pose (when the robot is a 2-joint arm and no drive simulates)."""
        if self.arm.n != 2:
            return
        q = self.session.q
        for d in dyn_drives.DRIVES:
            if self.sim is not None and self.sim_source in DRIVE_OF_SOURCE and DRIVE_OF_SOURCE[self.sim_source] is d \
                    and self.sim.t > 0:
                continue
            self.drive_q[d.key] = dyn_drives.from_relative(d, q)
            if d.key in self.drives:
                self.drives[d.key].set_pose(self.drive_q[d.key])

    # ------------------------------------------------------------------ simulation
    def sim_reset(self, *, then_play: bool = False) -> None:
        """A fresh simulator for the chosen model, at the current pose, at rest (the old thread is stopped).

        The model is lambdified once per source (cached); the first time runs in the background."""
        self.sim_stop()
        self.sim = None
        source = self.w["sim_model"].value
        arm = self.arm
        if source == ROBOT and (arm.links is None or arm.gravity is None):
            raise InputError(f"{arm.title} has no mass data: nothing to simulate (choose a 2R drive model)")
        self.w["sim_status"].content = _small("Preparing the model (lambdified once)…")

        def done(model):
            if model is None:
                return
            with self.session.lock:
                if self.w["sim_model"].value != source or self.arm is not arm:
                    return
                self._start_sim(model, source)
                if then_play:
                    self.sim_play()

        def failed(exc):
            with self.session.lock:
                self.w["sim_status"].content = _small(f"Could not prepare the simulation: {exc}", error=True)

        self.session.run_in_background(lambda: _sim_model(self.session, source, arm), on_done=done,
                                       on_error=failed, timeout_s=DERIVE_TIMEOUT_S + 15.0, waits=True)

    def _start_sim(self, model: dyn_sim.SimModel, source: str) -> None:
        if source == ROBOT:
            q0 = self.session.q
        else:
            d = DRIVE_OF_SOURCE[source]
            q0 = self.drive_q.get(d.key, dyn_drives.from_relative(d, np.radians([45, 60])))
        sim = dyn_sim.Simulator(model, q0, alive_check=lambda: not self.session.closed)
        sim.on_frame = lambda frame, sim=sim: self._on_frame(sim, frame)
        sim.on_error = lambda exc, sim=sim: self._on_sim_error(sim, exc)
        self.sim = sim
        self.sim_source = source
        self._configure_torques(model, source)
        self.apply_sim_inputs()
        self.w["plot"].content = dyn_sim.energy_svg(sim.history, e0=sim.e0)
        self.w["sim_status"].content = _small(f"Ready: {model.label or source}, at rest. Press Play.")

    def _configure_torques(self, model: dyn_sim.SimModel, source: str) -> None:
        try:
            g0 = np.abs(model.gravity(np.array(self.sim.q)))
        except Exception:  # noqa: BLE001
            g0 = np.zeros(model.n)
        for k, slider in enumerate(self.w["tau"]):
            if k < model.n:
                top = float(max(5.0, math.ceil(1.5 * g0[k] / 5.0) * 5.0)) if k < len(g0) else 10.0
                slider.max = top
                slider.min = -top
                slider.step = top / 100
                slider.value = 0.0
                slider.visible = True
            else:
                slider.visible = False

    def apply_sim_inputs(self) -> None:
        if self.sim is None:
            return
        n = self.sim.model.n
        self.sim.tau = np.array([float(s.value) for s in self.w["tau"][:n]])
        self.sim.gravity = bool(self.w["gravity"].value)

    def sim_play(self) -> None:
        if self.sim is None or self.w["sim_model"].value != self.sim_source:
            self.sim_reset(then_play=True)
            return
        self.apply_sim_inputs()
        self.sim.play()
        self.w["sim_status"].content = _small("Playing: RK4 at 1 kHz.")

    def sim_pause(self) -> None:
        if self.sim is not None:
            self.sim.pause()
            self.w["sim_status"].content = _small(f"Paused at t = {self.sim.t:.2f} s.")

    def sim_stop(self) -> None:
        """Stop the thread (without waiting under the lock: its last frame is then ignored)."""
        if self.sim is not None:
            self.sim.stop(timeout=0.0)

    def _on_frame(self, sim: dyn_sim.Simulator, frame: dyn_sim.Frame) -> None:
        if self.session.closed:
            sim.stop(timeout=0.0)
            return
        with self.session.lock:
            if sim is not self.sim:
                return
            if self.sim_source == ROBOT:
                self.session.set_pose(dyn_sim.wrap_angles(frame.q, self.arm.joint_types))
            else:
                d = DRIVE_OF_SOURCE[self.sim_source]
                self.drive_q[d.key] = frame.q
                if d.key in self.drives:
                    self.drives[d.key].set_pose(frame.q)
                if self.model_source == self.sim_source:
                    self.render_numbers()
            now = time.monotonic()
            if now - self._last_plot >= PLOT_INTERVAL_S:
                self._last_plot = now
                self.w["plot"].content = dyn_sim.energy_svg(sim.history, e0=sim.e0)
                rt = f"{frame.realtime:.2f}× real time" + (" (slow motion: the machine is busy or the model heavy)"
                                                            if frame.realtime < 0.9 else "")
                self.w["sim_status"].content = _small(
                    f"t = {frame.t:.2f} s · E = {frame.E:.5g} J · {rt}")

    def _on_sim_error(self, sim: dyn_sim.Simulator, exc: BaseException) -> None:
        log.error("simulation stopped:\n%s", "".join(traceback.format_exception(exc)))
        with self.session.lock:
            if sim is self.sim:
                self.w["sim_status"].content = _small(f"Stopped: {exc}", error=True)
                self.session.status(f"Simulation stopped: {exc}")

    # ------------------------------------------------------------------ export
    def export(self) -> None:
        if self.model is None:
            raise InputError("derive first: there is no derivation to export")
        name = self.model_source.replace("2R: ", "").replace(" ", "_").lower()
        if self.model_source == ROBOT:
            name = self.arm.name
        elif self.model_source == INSTRUCTOR:
            name = "instructor"
        filename = f"dynamics_{name}.tex"
        self.session.client.send_file_download(filename, self.model.latex_document.encode("utf-8"),
                                               save_immediately=True)
        self.message(f"Sent {filename} ({len(self.model.latex_document)} characters, {len(self.model.steps)} steps).")

    # ------------------------------------------------------------------ robot / pose changes
    def on_robot(self) -> None:
        self.sim_stop()
        self.sim = None
        self.model = None
        self.w["plot"].content = dyn_sim.energy_svg([])
        self.w["sim_status"].content = _small("")
        self.w["robot_line"].content = _robot_line(self.arm)
        for key in ("step", "prev", "next", "step_latex", "export", "show_doc", "doc"):
            self.w[key].visible = False
        self.w["step_html"].content = ""
        self.w["step_numbers"].content = ""
        self.w["skew"].content = ""
        self.w["numeric_only"].visible = False
        if self.w["source"].value == ROBOT and not dyn_model.supports_symbolic(self.arm):
            self.derive(ROBOT)
        else:
            self.message("Choose a source and press Derive.")

    def on_pose(self) -> None:
        self.follow_pose()
        if self.model_source in (ROBOT, INSTRUCTOR) or self.model is None:
            self.render_numbers()


def _rates(text: str, n: int, default) -> np.ndarray:
    """The typed q̇ or q̈ when it has n entries, else the default pattern (sources differ in n)."""
    if text.strip():
        try:
            return dyn_model.parse_vector(text, n)
        except InputError:
            pass
    return np.array(default[:n], dtype=float)


def _small(text: str, *, error: bool = False) -> str:
    color = "#c62828" if error else "#37474f"
    return f"<div style='font-size:0.85em;color:{color}'>{html.escape(text)}</div>"


def _numeric_placeholder(arm) -> str:
    return _small(f"{arm.title}: tick 'evaluate at current pose' for the numbers D(q), C(q, q̇), g(q) at the slider pose.")


def _robot_line(arm) -> str:
    if arm.links is None or arm.gravity is None:
        what = "no mass data: the drive configurations and the instructor input still work"
    elif dyn_model.supports_symbolic(arm):
        what = "symbolic derivation on demand (background job, cached)"
    else:
        what = "numbers at the pose (the symbolic derivation takes minutes)"
    return f"<div style='font-size:0.85em'><b>{html.escape(arm.title)}</b> — {html.escape(what)}.</div>"


def _drives_html() -> str:
    """The three configurations: D(q) as MathML and what each buys."""
    import sympy as sp  # noqa: PLC0415

    blocks = []
    for d in dyn_drives.DRIVES:
        model = _drive_model(d.key)
        D_tex = sp.latex(sp.Matrix(model.eom.D))
        mathml = dyn_model.latex_to_mathml("D(q) = " + D_tex)
        buys = html.escape(d.buys)
        # **bold** -> <b>
        parts = buys.split("**")
        buys = "".join(f"<b>{p}</b>" if i % 2 else p for i, p in enumerate(parts))
        angles = "relative angles (q2 from link 1)" if d.angles == "relative" else "absolute angles (q2 from the horizontal)"
        blocks.append(
            f"<div style='border:1px solid #ddd;border-radius:6px;padding:4px 6px;margin:4px 0'>"
            f"<div style='font-weight:700'>{html.escape(d.title)}</div>"
            f"<div style='font-size:0.85em;color:#555'>{html.escape(angles)}; motors: {html.escape(d.motors)}</div>"
            f"<div style='{_BOX}'>{mathml}</div><div style='font-size:0.85em'>{buys}</div></div>")
    return "".join(blocks)


# ---------------------------------------------------------------------- building the tab
def build(session: "Session") -> DynamicsView:
    """Add the "Dynamics" tab to a session (called once per browser tab)."""
    view = DynamicsView(session)
    gui = session.gui
    w = view.w
    tab = session.add_tab("Dynamics")
    with tab:
        w["robot_line"] = gui.add_html(_robot_line(session.robot))
        w["message"] = gui.add_html("")
        with gui.add_folder("Derivation (Euler-Lagrange, Spong's order)"):
            w["source"] = gui.add_dropdown("Source", SOURCES, initial_value=ROBOT)
            w["derive"] = gui.add_button("Derive", hint="Derive in the background (cached)")
            w["step"] = gui.add_dropdown("Step", ("—",), visible=False)
            w["prev"] = gui.add_button("◀ Previous", visible=False)
            w["next"] = gui.add_button("Next ▶", visible=False)
            w["step_html"] = gui.add_html("")
            w["evaluate"] = gui.add_checkbox("evaluate at current pose", False,
                                             hint="Numbers beside the symbols at the slider pose (lambdified once)")
            w["qd"] = gui.add_text("q̇ [rad/s]", "", hint="for the numbers: n values, comma-separated; empty = "
                                   "0.5, -0.3, 0.2, ...", visible=False)
            w["qdd"] = gui.add_text("q̈ [rad/s²]", "", hint="for the numbers: n values, comma-separated; empty = 0", visible=False)
            w["step_numbers"] = gui.add_html("")
            w["numeric_only"] = gui.add_html("", visible=False)
            w["skew"] = gui.add_html("")
            w["step_latex"] = gui.add_text("LaTeX of this step", "", multiline=True, visible=False,
                                           hint="Select and copy")
            w["export"] = gui.add_button("Download the derivation as LaTeX (.tex)", visible=False)
            w["show_doc"] = gui.add_checkbox("show the LaTeX document", False, visible=False)
            w["doc"] = gui.add_text("LaTeX document", "", multiline=True, visible=False)
        with gui.add_folder("2R drive configurations", expand_by_default=False):
            w["drives_show"] = gui.add_dropdown("Show in 3D", SHOW_OPTIONS, initial_value=SHOW_NONE)
            w["drives_html"] = gui.add_html("<div style='font-size:0.85em;color:#666'>Open this folder's list or pick "
                                            "a configuration to see D(q).</div>")
        with gui.add_folder("Instructor input: D(q), V(q)", expand_by_default=False):
            w["in_D"] = gui.add_text("D(q)", DEFAULT_D, multiline=True, hint="[[d11, d12], [d21, d22]], ^ or ** for powers")
            w["in_V"] = gui.add_text("V(q)", DEFAULT_V)
            w["in_q"] = gui.add_text("Joint variables", DEFAULT_Q)
            w["in_values"] = gui.add_text("Values (optional)", DEFAULT_VALUES, multiline=True,
                                          hint="name = number, ... (for the numbers)")
            w["in_derive"] = gui.add_button("Derive from this input")
        with gui.add_folder("Simulation", expand_by_default=False):
            w["sim_model"] = gui.add_dropdown("Model", (ROBOT,) + tuple(DRIVE_OF_SOURCE), initial_value=ROBOT)
            w["tau"] = [gui.add_slider(f"τ{k + 1} [N m]", -10.0, 10.0, 0.1, 0.0, visible=k < session.robot.n)
                        for k in range(MAX_TORQUE_SLIDERS)]
            w["gravity"] = gui.add_checkbox("gravity", True)
            w["play"] = gui.add_button("Play")
            w["pause"] = gui.add_button("Pause")
            w["reset"] = gui.add_button("Reset (current pose, at rest)")
            w["sim_status"] = gui.add_html(_small("Zero torque, no friction: the total energy stays constant."))
            w["plot"] = gui.add_html(dyn_sim.energy_svg([]))

    g = view.guard
    lock = session.lock

    def locked(fn):
        def run(*args, **kwargs):
            with lock:
                return fn(*args, **kwargs)
        run.__name__ = getattr(fn, "__name__", "callback")
        return g(run)

    @w["derive"].on_click
    @locked
    def _(_e) -> None:
        view.derive()

    @w["source"].on_update
    @locked
    def _(_e) -> None:
        if view.model_source != w["source"].value:
            view.message("Press Derive for this source.")

    @w["step"].on_update
    @locked
    def _(_e) -> None:
        if view._syncing or view.model is None:
            return
        labels = [s.label for s in view.model.steps]
        if w["step"].value in labels:
            view.step = labels.index(w["step"].value)
            view.render_step()

    @w["prev"].on_click
    @locked
    def _(_e) -> None:
        view.select_step(view.step - 1)

    @w["next"].on_click
    @locked
    def _(_e) -> None:
        view.select_step(view.step + 1)

    @w["evaluate"].on_update
    @locked
    def _(_e) -> None:
        w["qd"].visible = w["qdd"].visible = bool(w["evaluate"].value)
        view.render_numbers(force=True)

    for key in ("qd", "qdd"):
        w[key].on_update(locked(lambda _e: view.render_numbers(force=True)))

    @w["export"].on_click
    @locked
    def _(_e) -> None:
        view.export()

    @w["show_doc"].on_update
    @locked
    def _(_e) -> None:
        on = bool(w["show_doc"].value)
        w["doc"].visible = on
        w["doc"].value = view.model.latex_document if on and view.model is not None else ""

    @w["drives_show"].on_update
    @locked
    def _(_e) -> None:
        view.show_drives(w["drives_show"].value)
        if w["drives_html"].content.find("<math") < 0:
            w["drives_html"].content = _drives_html()

    @w["in_derive"].on_click
    @locked
    def _(_e) -> None:
        w["source"].value = INSTRUCTOR
        view.derive(INSTRUCTOR)

    @w["sim_model"].on_update
    @locked
    def _(_e) -> None:
        view.sim_reset()

    for slider in w["tau"]:
        slider.on_update(locked(lambda _e: view.apply_sim_inputs()))
    w["gravity"].on_update(locked(lambda _e: view.apply_sim_inputs()))

    @w["play"].on_click
    @locked
    def _(_e) -> None:
        view.sim_play()

    @w["pause"].on_click
    @locked
    def _(_e) -> None:
        view.sim_pause()

    @w["reset"].on_click
    @locked
    def _(_e) -> None:
        view.sim_reset()

    session.on_robot(lambda _s: g(view.on_robot)())
    session.on_pose(lambda _s: g(view.on_pose)())

    with lock:
        view.on_robot()
    # The drive panel's MathML is prepared in the background (sympy), so the tab opens at once.
    session.run_in_background(lambda: _derived(session, ("drives_html",)),
                              on_done=lambda text: setattr(w["drives_html"], "content", text),
                              on_error=lambda exc: log.error("drive panel: %s", exc), waits=True)
    return view
