"""The controls of the arm: robot selector, joint sliders, Home / Zero / Random, the det J readout.

In the controls panel, top to bottom (labels are what the browser tests look for)::

    Robot [dropdown]        (presenter mode: "Presenter token", "Follow the presenter": app/views/classroom.py)
    (status line: the session's)
    Joints: "q5 (wrist 2) [deg]" sliders, Home, Zero, Random    (+ the IK checkbox, app/views/ik.py)
    Singularity: "det J = ... · manipulability = ..." and "singular — wrist singularity: sin q5 = 0"
                 or "regular pose · closest factor: ...", "Jump to <kind> singularity" buttons

What the readout says is decided in ``robots.singularity.readout``; this view lays it out.
"""

from __future__ import annotations

import math
import random

import numpy as np

import robots
from robots.singularity import readout

from .. import page_scripts
from ..session import ORDER, Pose, Session, limits
from ..viser_internals import show_gui_value
from . import View

__all__ = ["ControlsView", "format_readout", "to_display", "from_display"]


def to_display(arm: robots.Robot, k: int, value: float) -> float:
    """Stored (rad / m) -> shown (deg / m)."""
    return float(math.degrees(value)) if arm.joint_types[k] == "R" else float(value)


def from_display(arm: robots.Robot, k: int, value: float) -> float:
    return math.radians(float(value)) if arm.joint_types[k] == "R" else float(value)


def format_readout(pose: Pose) -> str:
    """HTML of the det J / manipulability readout with the singularity warning (cached per pose)."""
    return pose.cached("readout_html", lambda: _readout_html(pose))


def _readout_html(pose: Pose) -> str:
    r = readout(pose.arm, pose.kin, pose.readings)
    head = "det J: J is not square" if r.det is None else \
        f"det J = {r.det:.4g}" + (f" {r.det_unit}" if r.det_unit else "")
    head += f" &nbsp;·&nbsp; manipulability = {r.manipulability:.4g}"
    if r.warnings:
        body = "<div style='color:#c62828;font-weight:700'>" + "<br>".join(f"singular — {w}" for w in r.warnings) \
               + "</div>"
    elif r.closest:
        body = f"<div style='color:#2e7d32'>regular pose · closest factor: {r.closest}</div>"
    else:
        body = ""
    return f"<div style='font-size:0.9em;padding:2px 0'><div>{head}</div>{body}</div>"


class ControlsView(View):
    """Robot selector, joint sliders, buttons and the readout (the per-robot widgets are rebuilt on a switch)."""

    name = "controls"

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        gui = session.gui
        g = session.guard
        self._syncing = False
        self._shown: list[float] = []
        self._loaded: dict[str, robots.Robot] = {}
        """Robots from files (not in ``robots.names()``) shown in this tab, by name."""
        self.robot = gui.add_dropdown("Robot", tuple(robots.names()), initial_value=session.robot.name,
                                      order=ORDER["robot"])
        self.page_guard = gui.add_html(page_scripts.CANVAS_GUARD + page_scripts.SEND_GUARD, order=ORDER["status"] + 0.5)
        """Invisible: keeps the 3D view at least 40 % of the window and every edit on its way to the
        server (:data:`app.page_scripts.CANVAS_GUARD`, :data:`app.page_scripts.SEND_GUARD`)."""
        self.joints = session.control_folder("Joints", order=ORDER["joints"])
        with self.joints:
            self.home = gui.add_button("Home", order=1000)
            self.zero = gui.add_button("Zero", order=1001)
            self.random = gui.add_button("Random", order=1002)
        self.singularity = session.control_folder("Singularity", order=ORDER["singularity"])
        with self.singularity:
            self.readout = gui.add_html("", order=0)
        self.sliders: list = []
        self.jump_buttons: list = []
        self.robot.on_update(g(self.choose_robot))
        self.home.on_click(g(lambda _e: self.press("home")))
        self.zero.on_click(g(lambda _e: self.press("zero")))
        self.random.on_click(g(lambda _e: self.press("random")))
        session.on_robot(self.show_robot)
        session.on_pose(self.show_pose, live=True)
        session.on_role(self.show_role)
        self.show_robot(session)
        self.show_pose(session)

    # ------------------------------------------------------------------ handlers
    def show_robot(self, session: Session) -> None:
        """Rebuild the sliders and jump buttons for the session's robot."""
        arm = session.robot
        for h in self.sliders + self.jump_buttons:
            h.remove()
        gui, g = session.gui, session.guard
        self._syncing = True
        try:
            if arm.name not in robots.names():
                self._loaded[arm.name] = arm
            if arm.name not in self.robot.options:
                self.robot.options = (*self.robot.options, arm.name)
            self.robot.value = arm.name
        finally:
            self._syncing = False
        q = session.q
        self.sliders = []
        with self.joints:
            for k, i in enumerate(arm.joint_rows):
                row = arm.dh[i]
                lo, hi = row.limits if row.limits else ((-math.pi, math.pi) if row.joint == "R" else (-1.0, 1.0))
                if row.joint == "R":
                    label, lo_d, hi_d, step = f"{arm.joint_labels[k]} [deg]", math.degrees(lo), math.degrees(hi), 0.1
                else:
                    label, lo_d, hi_d, step = f"{arm.joint_labels[k]} [m]", lo, hi, 0.001
                s = gui.add_slider(label, min=round(lo_d, 6), max=round(hi_d, 6), step=step,
                                   initial_value=round(to_display(arm, k, q[k]), 4), order=k,
                                   disabled=session.follower)
                s.on_update(g(lambda _e, k=k: self.move_joint(k)))
                self.sliders.append(s)
        self._shown = [s.value for s in self.sliders]
        self.jump_buttons = []
        with self.singularity:
            for n, f in enumerate(arm.singularities, start=1):
                b = gui.add_button(f"Jump to {f.kind} singularity", hint=f.description, order=n,
                                   disabled=session.follower)
                b.on_click(g(lambda _e, f=f: self.jump(f)))
                self.jump_buttons.append(b)

    def show_pose(self, session: Session) -> None:
        """Sliders and readout at the session's pose (live: also on every presenter move)."""
        pose = session.pose
        arm = pose.arm
        if session.origin is not self:
            values = pose.cached("slider_values", lambda: [to_display(arm, k, pose.q[k]) for k in range(arm.n)])
            self._syncing = True  # viser's setter, when the fast path is off, runs our slider callback
            try:
                for k, (s, v) in enumerate(zip(self.sliders, values)):
                    if self._shown[k] != v:
                        self._shown[k] = v
                        show_gui_value(s, v)
            finally:
                self._syncing = False
        text = format_readout(pose)
        if self.readout.content != text:
            self.readout.content = text

    def show_role(self, session: Session) -> None:
        off = session.follower
        for h in (*self.sliders, *self.jump_buttons, self.home, self.zero, self.random, self.robot):
            h.disabled = off

    # ------------------------------------------------------------------ user actions
    def move_joint(self, k: int) -> None:
        s = self.session
        if self._syncing or s.follower:
            return
        with s.lock:
            arm = s.robot
            if k >= len(self.sliders):
                return
            # viser runs update callbacks on a thread pool: an older move can reach this lock after a
            # newer one, so apply the slider's latest value, never the event's.
            value = self.sliders[k].value
            self._shown[k] = value
            q = s.q
            q[k] = from_display(arm, k, value)
            s.set_pose(q, origin=self)

    def press(self, which: str) -> None:
        s = self.session
        if s.follower:
            return
        arm = s.robot
        if which == "home":
            s.set_pose(arm.home)
        elif which == "zero":
            s.set_pose(np.zeros(arm.n))
        elif which == "random":
            lo, hi = limits(arm)
            rng = random.Random()
            s.set_pose([rng.uniform(max(a, -math.pi), min(b, math.pi)) for a, b in zip(lo, hi)])
        s.status("Ready.")

    def jump(self, factor: robots.SingularityFactor) -> None:
        s = self.session
        if s.follower:
            return
        s.set_pose(factor.at)
        s.status(f"Jumped to a {factor.kind} singularity: {factor.description}")

    def choose_robot(self, _event=None) -> None:
        s = self.session
        if self._syncing or s.follower:
            return
        chosen = self.robot.value
        current = s.robot
        s.set_robot(current if current.name == chosen else self._loaded.get(chosen, chosen))

    def remove(self) -> None:
        for h in (*self.sliders, *self.jump_buttons, self.home, self.zero, self.random, self.readout,
                  self.joints, self.singularity, self.robot, self.page_guard):
            h.remove()
        super().remove()
