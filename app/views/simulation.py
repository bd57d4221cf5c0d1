"""Simulation: torque sliders, gravity, Play / Pause / Reset and the energy plot (a controls folder).

``robots.simulate`` (RK4 at 1 kHz) played in a thread (``app.dyn_sim.SimThread``), the pose shown at ~30 Hz (the robot through ``session.set_pose``, a 2R
drive through the Drives tab's drawing), the total energy plotted.  One torque slider per joint of
the chosen model (rebuilt when the robot or the model changes).  Pause, a robot change and the tab
closing stop the thread.
"""

from __future__ import annotations

import logging
import math
import time
import traceback
from typing import Any

import numpy as np

from robots import simulate

from .. import dyn_sim, mathview
from ..jobs import UserError
from ..session import ORDER, Session
from . import View
from .derivation import DERIVE_TIMEOUT_S, DRIVE_OF_SOURCE, ROBOT

__all__ = ["SimulationView"]

log = logging.getLogger("app")

PLOT_INTERVAL_S = 0.25

def sim_model(source: str, arm) -> simulate.Model:
    """The compiled forward dynamics of a source (``robots.simulate.compile_model``: the robot's
    recursive or lambdified equations, or a 2R drive's; compiled once, cached there for robots)."""
    system = arm if source == ROBOT else DRIVE_OF_SOURCE[source]
    return simulate.compile_model(system)


class SimulationView(View):
    name = "simulation"

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        gui = session.gui
        self.w: dict[str, Any] = {}
        self.sim: dyn_sim.SimThread | None = None
        self.sim_source = ""
        self._last_plot = 0.0
        w = self.w
        self.folder = session.control_folder("Simulation", order=ORDER["simulation"], expand=False)
        with self.folder:
            w["model"] = gui.add_dropdown("Model", (ROBOT,) + tuple(DRIVE_OF_SOURCE), initial_value=ROBOT)
            w["gravity"] = gui.add_checkbox("gravity", True, order=100)
            w["play"] = gui.add_button("Play", order=101)
            w["pause"] = gui.add_button("Pause", order=102)
            w["reset"] = gui.add_button("Reset (current pose, at rest)", order=103)
            w["status"] = gui.add_html(_small("Zero torque, no friction: the total energy stays constant."), order=104)
            w["plot"] = gui.add_html(dyn_sim.energy_svg([]), order=105)
        w["tau"] = []
        locked = self.locked
        w["model"].on_update(locked(lambda _e: self.reset()))
        w["gravity"].on_update(locked(lambda _e: self.apply_inputs()))
        w["play"].on_click(locked(lambda _e: self.play()))
        w["pause"].on_click(locked(lambda _e: self.pause()))
        w["reset"].on_click(locked(lambda _e: self.reset()))
        session.on_robot(self.show_robot)
        session.on_close(lambda _s: self.stop())
        self.show_robot(session)

    def show_error(self, text: str) -> None:
        self.w["status"].content = _small(text, error=True)

    # ------------------------------------------------------------------ torque sliders
    def set_torque_sliders(self, n: int, tops=None) -> None:
        """One slider τ1..τn [N m] (the previous ones removed)."""
        for s in self.w["tau"]:
            s.remove()
        gui = self.session.gui
        self.w["tau"] = []
        with self.folder:
            for k in range(n):
                top = float(tops[k]) if tops is not None else 10.0
                s = gui.add_slider(f"τ{k + 1} [N m]", -top, top, top / 100, 0.0, order=10 + k)
                s.on_update(self.locked(lambda _e: self.apply_inputs()))
                self.w["tau"].append(s)

    # ------------------------------------------------------------------ handlers
    def show_robot(self, session: Session) -> None:
        self.stop()
        self.sim = None
        self.sim_source = ""
        self.w["plot"].content = dyn_sim.energy_svg([])
        self.w["status"].content = _small("Zero torque, no friction: the total energy stays constant.")
        if self.w["model"].value != ROBOT:
            self.w["model"].value = ROBOT
        self.set_torque_sliders(session.robot.n)

    # ------------------------------------------------------------------ actions
    def reset(self, *, then_play: bool = False) -> None:
        """A fresh simulator for the chosen model, at the current pose, at rest (the old thread is
        stopped).  The model is lambdified once per source (cached); the first time runs in the background."""
        self.stop()
        self.sim = None
        source = self.w["model"].value
        session = self.session
        arm = session.robot
        if source == ROBOT and (arm.links is None or arm.gravity is None):
            raise UserError(f"{arm.title} has no mass data: nothing to simulate (choose a 2R drive model)")
        n = arm.n if source == ROBOT else 2
        if len(self.w["tau"]) != n:
            self.set_torque_sliders(n)
        self.w["status"].content = _small("Preparing the model (lambdified once)…")

        def done(model):
            if model is None:
                return
            with session.lock:
                if self.w["model"].value != source or session.robot is not arm:
                    return
                self._start(model, source)
                if then_play:
                    self.play()

        def failed(exc):
            with session.lock:
                self.w["status"].content = _small(f"Could not prepare the simulation: {exc}", error=True)

        session.run_in_background(lambda: sim_model(source, arm), on_done=done, on_error=failed,
                                  timeout_s=DERIVE_TIMEOUT_S + 15.0, waits=True)

    def _start(self, model: simulate.Model, source: str) -> None:
        drives = self.session.views["drives"] if source in DRIVE_OF_SOURCE else self.session.views.get("drives")
        if source == ROBOT:
            q0 = self.session.q
        else:
            q0 = drives.drive_pose(DRIVE_OF_SOURCE[source].name)
        sim = dyn_sim.SimThread(model, q0, alive_check=lambda: not self.session.closed)
        sim.on_frame = lambda frame, sim=sim: self._on_frame(sim, frame)
        sim.on_error = lambda exc, sim=sim: self._on_error(sim, exc)
        self.sim = sim
        self.sim_source = source
        try:
            g0 = np.abs(dyn_sim.gravity_torque(model, sim.q))
        except Exception:  # noqa: BLE001
            g0 = np.zeros(model.n)
        tops = [float(max(5.0, math.ceil(1.5 * g0[k] / 5.0) * 5.0)) if k < len(g0) else 10.0 for k in range(model.n)]
        self.set_torque_sliders(model.n, tops)
        if drives is not None and source in DRIVE_OF_SOURCE:
            drives.simulated = DRIVE_OF_SOURCE[source].name
        self.apply_inputs()
        self.w["plot"].content = dyn_sim.energy_svg(sim.history, e0=sim.e0)
        self.w["status"].content = _small(f"Ready: {source if source != ROBOT else self.session.robot.title}, "
                                          "at rest. Press Play.")

    def apply_inputs(self) -> None:
        if self.sim is None:
            return
        n = self.sim.model.n
        self.sim.tau = np.array([float(s.value) for s in self.w["tau"][:n]])
        self.sim.gravity = bool(self.w["gravity"].value)

    def play(self) -> None:
        if self.sim is None or self.w["model"].value != self.sim_source:
            self.reset(then_play=True)
            return
        self.apply_inputs()
        self.sim.play()
        self.w["status"].content = _small("Playing: RK4 at 1 kHz.")

    def pause(self) -> None:
        if self.sim is not None:
            self.sim.pause()
            self.w["status"].content = _small(f"Paused at t = {self.sim.t:.2f} s.")

    def stop(self) -> None:
        """Stop the thread (without waiting under the lock: its last frame is then ignored)."""
        if self.sim is not None:
            self.sim.stop(timeout=0.0)
        drives = self.session.views.get("drives")
        if drives is not None:
            drives.simulated = None

    def _on_frame(self, sim: dyn_sim.SimThread, frame: dyn_sim.Frame) -> None:
        s = self.session
        if s.closed:
            sim.stop(timeout=0.0)
            return
        with s.lock:
            if sim is not self.sim:
                return
            if self.sim_source == ROBOT:
                s.set_pose(dyn_sim.wrap_angles(frame.q, s.robot.joint_types))
            else:
                drives = s.views.get("drives")
                if drives is not None:
                    drives.set_drive_pose(DRIVE_OF_SOURCE[self.sim_source].name, frame.q)
            now = time.monotonic()
            if now - self._last_plot >= PLOT_INTERVAL_S:
                self._last_plot = now
                self.w["plot"].content = dyn_sim.energy_svg(sim.history, e0=sim.e0)
                rt = f"{frame.realtime:.2f}× real time" + (" (slow motion: the machine is busy or the model heavy)"
                                                            if frame.realtime < 0.9 else "")
                self.w["status"].content = _small(f"t = {frame.t:.2f} s · E = {frame.E:.5g} J · {rt}")

    def _on_error(self, sim: dyn_sim.SimThread, exc: BaseException) -> None:
        log.error("simulation stopped:\n%s", "".join(traceback.format_exception(exc)))
        with self.session.lock:
            if sim is self.sim:
                self.w["status"].content = _small(f"Stopped: {exc}", error=True)
                self.session.status(f"Simulation stopped: {exc}")

    def remove(self) -> None:
        self.stop()
        self.folder.remove()
        super().remove()


def _small(text: str, *, error: bool = False) -> str:
    return mathview.note(text, error=error, size=0.85, block=False)


