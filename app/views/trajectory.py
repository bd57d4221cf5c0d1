"""Trajectories and computed-torque control: plan a cubic or quintic joint move, follow it in the simulator.

A "Trajectory" notebook tab: profile (cubic / quintic), duration T, the controller's model (the arm
itself, or for the planar 2R the seed exam's D(q), :func:`robots.control.seed_model_2r`), ω of the
critically damped gains; "Start here" / "Goal here" take the arm's pose; "Run" simulates
:func:`robots.control.computed_torque` (the one simulator, :mod:`robots.simulate`) in the
background, plots q, q̇, q̈ of the plan and the tracking error e = q_d − q (SVG), and plays the
motion on the arm.  The simulation's real-time factor (:func:`robots.simulate.realtime_factor`,
measured on this machine once per robot) is stated under the plots.
"""

from __future__ import annotations

import html
import math
import threading
import time

import numpy as np

import robots

from .. import mathview
from ..jobs import SharedResults, computed_once
from ..session import Session, limits
from . import View

__all__ = ["MODELS", "PROFILES", "TrajectoryView", "plot_svg"]

PROFILES = ("quintic", "cubic")
MODELS = ("the arm's own model", "the seed's D(q) (wrong)")
SERIES_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf")
DEFAULT_MOVE = {"planar2r": (1.2, -0.8)}
"""Goal minus start of the default move, per robot (joint units); others: 0.6 rad / 0.05 m per joint."""
_PLAN_SVGS = SharedResults(size=64)
"""The plots of a plan, keyed by robot, profile, duration, start and goal (every tab starts with the same)."""


@computed_once
def measured_realtime_factor(arm: robots.Robot) -> float:
    """The simulator's real-time factor for ``arm`` on this machine, measured once per process (tabs
    asking at once wait for the one measurement: 60 tabs measuring together would each see a busy
    machine and slow the class down).  The server measures its first robot at start-up."""
    from robots.simulate import realtime_factor  # noqa: PLC0415

    return float(realtime_factor(arm))


def plot_svg(t: np.ndarray, ys: np.ndarray, *, title: str, unit: str, labels, width: int = 460,
             height: int = 130, dashed: np.ndarray | None = None) -> str:
    """An SVG line plot of ``ys`` ((m, n): n series) over ``t`` ((m,) s), axes labelled with units.
    ``dashed``: the same shape, drawn dashed (e.g. the plan under the motion)."""
    t = np.asarray(t, float)
    ys = np.asarray(ys, float).reshape(len(t), -1)
    allv = ys if dashed is None else np.vstack([ys, np.asarray(dashed, float).reshape(len(t), -1)])
    lo, hi = float(np.min(allv)), float(np.max(allv))
    if hi - lo < 1e-12:
        lo, hi = lo - 1.0, hi + 1.0
    pad = 0.08 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    L, R, T, B = 52, 8, 18, 22
    W, H = width - L - R, height - T - B
    t0, t1 = float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0

    def px(tt, v):
        return L + (tt - t0) / (t1 - t0) * W, T + (hi - v) / (hi - lo) * H

    def path(col, dash=""):
        step = max(1, len(t) // 300)
        pts = " ".join("%.1f,%.1f" % px(tt, v) for tt, v in zip(t[::step], col[::step]))
        return f"<polyline fill='none' stroke-width='1.6' {dash} points='{pts}'"

    parts = [f"<rect x='{L}' y='{T}' width='{W}' height='{H}' fill='#fafafa' stroke='#bbb'/>"]
    if lo < 0 < hi:
        y0 = px(t0, 0.0)[1]
        parts.append(f"<line x1='{L}' x2='{L + W}' y1='{y0:.1f}' y2='{y0:.1f}' stroke='#ccc'/>")
    for v in (lo + pad, hi - pad):
        y = px(t0, v)[1]
        parts.append(f"<text x='{L - 4}' y='{y + 4:.1f}' font-size='10' text-anchor='end'>{v:.3g}</text>")
    for tt in (t0, (t0 + t1) / 2, t1):
        x = px(tt, lo)[0]
        parts.append(f"<text x='{x:.1f}' y='{T + H + 13}' font-size='10' text-anchor='middle'>{tt:.2g}</text>")
    parts.append(f"<text x='{L + W}' y='{height - 1}' font-size='10' text-anchor='end'>t [s]</text>")
    parts.append(f"<text x='{L}' y='12' font-size='11' font-weight='700'>{html.escape(title)} [{html.escape(unit)}]</text>")
    for k in range(ys.shape[1]):
        c = SERIES_COLORS[k % len(SERIES_COLORS)]
        if dashed is not None:
            parts.append(path(np.asarray(dashed, float).reshape(len(t), -1)[:, k], "stroke-dasharray='4 3'")
                         + f" stroke='{c}' opacity='0.6'/>")
        parts.append(path(ys[:, k]) + f" stroke='{c}'/>")
    legend = " ".join(f"<span style='color:{SERIES_COLORS[k % len(SERIES_COLORS)]}'>■ {html.escape(lab)}</span>"
                      for k, lab in enumerate(labels))
    return (f"<div style='font-size:0.8em'><svg width='{width}' height='{height}' viewBox='0 0 {width} {height}' "
            f"xmlns='http://www.w3.org/2000/svg' role='img' aria-label='{html.escape(title)}'>{''.join(parts)}</svg>"
            f"<div>{legend}</div></div>")


class TrajectoryView(View):
    name = "trajectory"
    lazy_tab = "Trajectory"

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        gui, g = session.gui, session.guard
        self.start: np.ndarray | None = None
        self.goal: np.ndarray | None = None
        self.run = None
        """The last :class:`robots.control.Tracking`, or None."""
        self._play_stop = threading.Event()
        self._player: threading.Thread | None = None
        self.tab = session.notebook_tab("Trajectory")
        with self.tab:
            self.intro = gui.add_html("<div style='font-size:0.9em'>Plan a joint move, then follow it with "
                                      "computed-torque control in the simulator.</div>")
            self.profile = gui.add_dropdown("Profile", PROFILES, initial_value=PROFILES[0])
            self.duration = gui.add_slider("Duration T [s]", 0.5, 5.0, 0.1, 1.5)
            self.model = gui.add_dropdown("Controller's model", MODELS[:1], initial_value=MODELS[0])
            self.omega = gui.add_slider("ω [rad/s] (gains Kp = ω², Kd = 2ω)", 1.0, 30.0, 0.5, 10.0)
            self.start_button = gui.add_button("Start here")
            self.goal_button = gui.add_button("Goal here")
            self.run_button = gui.add_button("Run")
            self.summary = gui.add_html("")
            self.plots = gui.add_html("")
            self.rtf = gui.add_html("")
        self.start_button.on_click(g(lambda _e: self.set_start()))
        self.goal_button.on_click(g(lambda _e: self.set_goal()))
        self.run_button.on_click(g(lambda _e: self.start_run()))
        for w in (self.profile, self.duration):
            w.on_update(g(lambda _e: self.show_plan()))
        session.on_robot(self.show_robot)
        session.on_role(self.show_role)
        session.on_close(lambda _s: self.stop_playback())
        self.show_robot(session)

    # ------------------------------------------------------------------ public
    def set_start(self, q=None) -> None:
        s = self.session
        self.start = np.asarray(s.q if q is None else q, float)
        self.show_plan()

    def set_goal(self, q=None) -> None:
        s = self.session
        self.goal = np.clip(np.asarray(s.q if q is None else q, float), *limits(s.robot))
        self.show_plan()

    def lesson_show(self, names) -> None:
        if "trajectory" in names:
            self.start = self.goal = None    # plan from the step's pose
            self.show_plan()

    def plan(self) -> "robots.trajectory.Trajectory":
        s = self.session
        arm = s.robot
        start = self.start if self.start is not None and self.start.shape == (arm.n,) else s.q
        goal = self.goal if self.goal is not None and self.goal.shape == (arm.n,) else self._default_goal(arm, start)
        make = robots.trajectory.quintic if self.profile.value == "quintic" else robots.trajectory.cubic
        return make(start, goal, float(self.duration.value))

    def start_run(self) -> None:
        """Simulate computed-torque control along the plan (background), then plot and play it."""
        s = self.session
        with s.lock:
            arm, ref = s.robot, self.plan()
            seed = self.model.value == MODELS[1]
            omega = float(self.omega.value)
        self.stop_playback()
        self.run_button.disabled = True

        def job():
            from robots.control import computed_torque, seed_model_2r  # noqa: PLC0415

            if seed:
                eom, values = seed_model_2r()
                return computed_torque(arm, ref, model=eom, model_values=values, omega=omega, record_every=10)
            return computed_torque(arm, ref, omega=omega, record_every=10)

        def done(run) -> None:
            self.run_button.disabled = s.follower
            if s.robot is not arm:
                return
            self.show_run(ref, run, seed)
            self.run = run  # after its plots: whoever sees the run also sees them
            self.play(run)

        def failed(exc: BaseException) -> None:
            self.run_button.disabled = s.follower
            s.status(f"Error: the simulation failed: {exc}")

        s.run_in_background(job, on_done=done, on_error=failed, timeout_s=120.0,
                            progress_text="Simulating computed-torque control…")

    # ------------------------------------------------------------------ drawing
    def show_robot(self, session: Session) -> None:
        self.stop_playback()
        self.start = self.goal = self.run = None
        arm = session.robot
        self.model.options = MODELS if arm.name == "planar2r" else MODELS[:1]
        self.model.value = MODELS[0]
        self.show_plan()
        self._measure_rtf(arm)

    def show_role(self, session: Session) -> None:
        for b in (self.start_button, self.goal_button, self.run_button):
            b.disabled = session.follower

    def show_plan(self) -> None:
        s = self.session
        with s.lock:
            arm = s.robot
            ref = self.plan()
        t = np.linspace(0.0, ref.duration if hasattr(ref, "duration") else float(self.duration.value), 301)
        q0, q1 = ref.q(0.0), ref.q(t[-1])
        key = (arm, self.profile.value, float(t[-1]), tuple(q0.tolist()), tuple(q1.tolist()))
        self.plots.content = _PLAN_SVGS.get(key, lambda: self._plan_svgs(arm, ref, t))  # the class's default plan: once
        self.summary.content = mathview.note(
            f"{self.profile.value} from ({_fmt(arm, q0)}) to ({_fmt(arm, q1)}) in {t[-1]:.2f} s. Press Run.",
            color="inherit", size=0.85, block=False)

    def _plan_svgs(self, arm, ref, t) -> str:
        labels = [f"q{k + 1}" for k in range(arm.n)]
        conv = np.array([180 / math.pi if j == "R" else 1.0 for j in arm.joint_types])
        unit = "deg" if all(j == "R" for j in arm.joint_types) else "deg | m"
        return (plot_svg(t, ref.q(t) * conv, title="q(t)", unit=unit, labels=labels)
                + plot_svg(t, ref.qd(t) * conv, title="q̇(t)", unit=unit + "/s", labels=labels)
                + plot_svg(t, ref.qdd(t) * conv, title="q̈(t)", unit=unit + "/s²", labels=labels))

    def show_run(self, ref, run, seed: bool) -> None:
        arm = self.session.robot
        conv = np.array([180 / math.pi if j == "R" else 1.0 for j in arm.joint_types])
        labels = [f"q{k + 1}" for k in range(arm.n)]
        t = np.asarray(run.t)
        err = np.asarray(run.error) * conv
        worst = np.abs(err).max(axis=0)
        unit = "deg" if all(j == "R" for j in arm.joint_types) else "deg | m"
        self.plots.content = (plot_svg(t, np.asarray(run.q) * conv, title="q(t): motion (solid) and plan (dashed)",
                                       unit=unit, labels=labels, dashed=np.asarray(run.q_d) * conv)
                              + plot_svg(t, err, title="tracking error e: planned minus actual q", unit=unit, labels=labels)
                              + plot_svg(t, np.asarray(run.tau), title="τ commanded",
                                         unit="N m" if all(j == "R" for j in arm.joint_types) else "N m | N",
                                         labels=labels))
        which = "the seed's D(q): the inertia does not cancel" if seed else "the arm's own model"
        self.summary.content = mathview.note(
            f"Computed torque with {which}. Largest |e|: " + ", ".join(
                f"q{k + 1} {w:.3g}{'°' if j == 'R' else ' m'}" for k, (w, j) in enumerate(zip(worst, arm.joint_types))),
            color="inherit", size=0.85, block=False)

    def _measure_rtf(self, arm) -> None:
        s = self.session
        known = measured_realtime_factor.peek(arm)
        if known is not None:
            self._show_rtf(arm, known)
            return
        self.rtf.content = mathview.note("Measuring the simulator's speed…", color="#666", size=0.8, block=False)

        def done(x) -> None:
            if s.robot is arm:
                self._show_rtf(arm, float(x))

        s.run_in_background(lambda: measured_realtime_factor(arm), on_done=done, on_error=lambda exc: None,
                            timeout_s=60.0)

    def _show_rtf(self, arm, x: float) -> None:
        self.rtf.content = mathview.note(f"Simulator: RK4 at 1 kHz, {x:.1f}× real time for the {arm.title} on this "
                                         "machine (simulated seconds per wall-clock second).", color="#555", size=0.8,
                                         block=False)

    # ------------------------------------------------------------------ playback
    def play(self, run) -> None:
        """Move the arm along the simulated motion in real time (a thread; stopped by a new run or a switch)."""
        s = self.session
        self.stop_playback()
        stop = self._play_stop = threading.Event()
        arm = s.robot
        t, q = np.asarray(run.t), np.asarray(run.q)

        def loop() -> None:
            t0 = time.monotonic()
            while not stop.is_set() and not s.closed:
                k = int(np.searchsorted(t, time.monotonic() - t0))
                if k >= len(t) or s.robot is not arm:
                    break
                try:
                    s.set_pose(q[k], origin=self)
                except Exception:  # noqa: BLE001 - the tab went away
                    break
                stop.wait(1 / 30)
            if not stop.is_set() and s.robot is arm and not s.closed:
                try:
                    s.set_pose(q[-1], origin=self)
                except Exception:  # noqa: BLE001
                    pass

        if not s.follower:
            self._player = threading.Thread(target=loop, daemon=True, name="trajectory-playback")
            self._player.start()

    def stop_playback(self) -> None:
        self._play_stop.set()

    @staticmethod
    def _default_goal(arm, start) -> np.ndarray:
        move = DEFAULT_MOVE.get(arm.name)
        if move is None:
            move = [0.6 if j == "R" else 0.05 for j in arm.joint_types]
        lo, hi = limits(arm)
        return np.clip(np.asarray(start, float) + np.asarray(move, float), lo, hi)

    def remove(self) -> None:
        self.stop_playback()
        self.tab.remove()
        super().remove()


def _fmt(arm, q) -> str:
    return ", ".join(f"{math.degrees(v):.0f}°" if j == "R" else f"{v:.3f} m" for v, j in zip(q, arm.joint_types))
