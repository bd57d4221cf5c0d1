"""The Drives tab of the notebook: the three 2R drive configurations and the instructor's own D(q), V(q).

* The three configurations of :mod:`robots.drives` (direct drive, remotely driven, five-bar
  parallelogram): their D(q) as MathML and what each buys (prepared once in a worker, shared by
  every tab), and "Show in 3D": drawings of ``Drive.geometry`` under ``/views/drives/<name>`` that follow the planar 2R's pose (or a simulation of
  the drive).  A robot switch removes the drawings.
* Instructor input: D(q), V(q), the joint names and optional values; "Derive from this input"
  shows the derivation in the Derivation tab (parsed safely, never eval).
"""

from __future__ import annotations

import html
import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from robots import drives as drive_models

from .. import mathview
from ..session import Session
from . import View
from .derivation import INSTRUCTOR, derived, drive_model

__all__ = ["DriveDrawing", "DrivesView", "SHOW_ALL", "SHOW_NONE", "SHOW_OPTIONS", "drives_html"]

log = logging.getLogger("app")

DRIVES = drive_models.drives()
"""The three configurations (``robots.drives``: the one model of the 2R drives)."""
SHOW_NONE = "none"
SHOW_ALL = "all three, side by side"
SHOW_OPTIONS = (SHOW_NONE,) + tuple(d.title for d in DRIVES) + (SHOW_ALL,)
DRIVES_Y = 1.4
"""The drawings stand in the vertical plane y = DRIVES_Y (behind the robot), x spaced by DRIVES_DX."""
DRIVES_DX = 2.4
HOME_REL = (math.radians(45), math.radians(60))
"""The planar 2R pose (relative angles) a drawing shows before it follows the arm."""

DEFAULT_D = "[[m1*l1^2 + I1, 0], [0, I2]]"
DEFAULT_V = "m1*g*l1*sin(q1)"
DEFAULT_Q = "q1, q2"
DEFAULT_VALUES = "m1 = 1, l1 = 0.5, I1 = 0.02, I2 = 0.01, g = 9.81"

_COLORS = ((70, 110, 200), (230, 140, 40), (90, 170, 90), (170, 80, 170))
_MOTOR = (40, 40, 40)


def drives_html() -> str:
    """The three configurations: D(q) as MathML and what each buys (a worker job: sympy)."""
    from robots import printing  # noqa: PLC0415

    blocks = []
    for d in DRIVES:
        mathml = printing.latex_to_mathml("D(q) = " + printing.latex(d.D), display=True)
        parts = mathview.prose_html(d.summary).split("**")
        buys = "".join(f"<b>{p}</b>" if i % 2 else p for i, p in enumerate(parts))
        blocks.append(
            f"<div style='border:1px solid #ddd;border-radius:6px;padding:4px 8px;margin:6px 0'>"
            f"<div class='dh-title'>{html.escape(d.title)}</div>"
            f"<div style='font-size:0.9em;color:#555'>{mathview.prose_html(d.coordinates)} {mathview.prose_html(d.motors_text)}</div>"
            f"<div class='dh-math'>{mathml}</div><div>{buys}</div></div>")
    return "".join(blocks)


def _world(p, y: float = 0.0) -> tuple[float, float, float]:
    """A point (x, y, 0) of the drive's plane (gravity along -y0) in the 3D view's vertical plane."""
    return (float(p[0]), float(y), float(p[1]))


def _segments(pairs) -> np.ndarray:
    return np.array([[_world(a), _world(b)] for a, b in pairs], dtype=np.float32)


@dataclass
class DriveDrawing:
    """Scene handles of one configuration's drawing (children of ``root``)."""

    drive: Any
    root: Any
    links: Any
    belts: Any
    motors: list
    label: Any

    def set_pose(self, q) -> None:
        g = self.drive.geometry(q)
        self.links.points = _segments(list(g.links.values()))
        if self.belts is not None and g.belts:
            self.belts.points = _segments(list(g.belts.values()))
        for k, (handle, p) in enumerate(zip(self.motors, g.motors.values())):
            handle.position = _world(p, y=-0.06 - 0.09 * k)


def build_drawing(scene, drive, prefix: str, position) -> DriveDrawing:
    """Draw one configuration (hidden) under ``prefix``: bars as thick lines, motors as dark cylinders."""
    root = scene.add_frame(prefix, show_axes=False, position=position, visible=False)
    g = drive.geometry(drive.from_relative(HOME_REL))
    colors = np.array([[c, c] for c in _COLORS[: len(g.links)]], dtype=np.uint8)
    links = scene.add_line_segments(f"{prefix}/links", _segments(list(g.links.values())), colors, thickness=0.05)
    belts = scene.add_line_segments(f"{prefix}/belts", _segments(list(g.belts.values())), (30, 30, 30),
                                    thickness=0.008) if g.belts else None
    # A motor is a cylinder whose axis is the joint axis (normal to the plane of motion); motors on
    # one axis sit one behind the other.
    wxyz = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)
    motors = [scene.add_cylinder(f"{prefix}/motor{k + 1}", radius=0.07, height=0.08, color=_MOTOR, wxyz=wxyz,
                                 position=_world(p, y=-0.06 - 0.09 * k)) for k, p in enumerate(g.motors.values())]
    label = scene.add_label(f"{prefix}/title", drive.title, position=(0.0, 0.0, -0.2))
    drawing = DriveDrawing(drive, root, links, belts, motors, label)
    drawing.set_pose(drive.from_relative(HOME_REL))
    return drawing


class DrivesView(View):
    name = "drives"
    lazy_tab = "Drives"

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        gui = session.gui
        self.w: dict[str, Any] = {}
        self.drives: dict[str, DriveDrawing] = {}
        """The drawings by drive key (while shown)."""
        self.drive_q: dict[str, np.ndarray] = {}
        """Joint variables each drawing shows (follows the planar 2R, or a simulation of the drive)."""
        self.simulated: str | None = None
        """The key of the drive a simulation moves (its drawing does not follow the 2R meanwhile)."""
        w = self.w
        self.tab = session.notebook_tab("Drives")
        with self.tab:
            w["show"] = gui.add_dropdown("Show in 3D", SHOW_OPTIONS, initial_value=SHOW_NONE)
            w["html"] = gui.add_html(mathview.text_block("<i>Preparing D(q) of the three configurations…</i>"))
            w["instructor"] = gui.add_folder("Your own D(q), V(q) (instructor input)")
            with w["instructor"]:
                w["in_D"] = gui.add_text("D(q)", DEFAULT_D, multiline=True,
                                         hint="[[d11, d12], [d21, d22]], ^ or ** for powers")
                w["in_V"] = gui.add_text("V(q)", DEFAULT_V)
                w["in_q"] = gui.add_text("Joint variables", DEFAULT_Q)
                w["in_values"] = gui.add_text("Values (optional)", DEFAULT_VALUES, multiline=True,
                                              hint="name = number, ... (for the numbers)")
                w["in_derive"] = gui.add_button("Derive from this input",
                                                hint="The derivation appears in the Derivation tab")
                w["in_message"] = gui.add_html("")
        g = session.guard
        w["show"].on_update(g(lambda _e: self.show(w["show"].value)))
        w["in_derive"].on_click(g(lambda _e: self.derive_input()))
        session.on_robot(self.show_robot)
        session.on_pose(self.follow_pose)
        session.run_in_background(lambda: derived(session, ("drives_html",), jobs={"drives_html": drives_html}),
                                  on_done=lambda text: setattr(w["html"], "content", mathview.text_block(text)),
                                  on_error=lambda exc: log.error("drive panel: %s", exc), waits=True)

    def instructor_input(self) -> tuple[str, str, str, str]:
        """(D, V, joint names, values) as typed."""
        w = self.w
        return w["in_D"].value, w["in_V"].value, w["in_q"].value, w["in_values"].value

    def derive_input(self) -> None:
        self.show_message(True, "Deriving… (the result appears in the Derivation tab)")
        self.session.views["derivation"].derive(INSTRUCTOR, instructor=self.instructor_input(),
                                                report=self.show_message)

    def show_message(self, ok: bool, text: str) -> None:
        self.w["in_message"].content = mathview.note(text, error=not ok)

    def drive_pose(self, key: str) -> np.ndarray:
        q = self.drive_q.get(key)
        return drive_models.drive(key).from_relative(HOME_REL) if q is None else q

    def set_drive_pose(self, key: str, q) -> None:
        """A simulation moves drive ``key``."""
        self.drive_q[key] = np.asarray(q, dtype=float)
        if key in self.drives:
            self.drives[key].set_pose(q)

    # ------------------------------------------------------------------ drawings
    def show(self, choice: str) -> None:
        s = self.session
        with s.lock:
            if choice == SHOW_NONE:
                self.remove_scene_nodes()
                self.drives.clear()
                return
            if not self.drives:
                with s.client.atomic():
                    for k, d in enumerate(DRIVES):
                        drawing = build_drawing(s.scene, d, self.node_path(d.name),
                                                position=(DRIVES_DX * (k - 1), DRIVES_Y, 0.0))
                        self.drives[d.name] = drawing
                        self.scene_nodes[d.name] = drawing.root
                self.follow_pose(s)
            # face the drawing(s): position first, then look_at (viser keeps the view direction otherwise)
            far = 7.5 if choice == SHOW_ALL else 3.6
            s.client.camera.position = (0.0, DRIVES_Y - far, 0.6 + 0.25 * far)
            s.client.camera.look_at = (0.0, DRIVES_Y, 0.6)
            with s.client.atomic():
                for k, d in enumerate(DRIVES):
                    scene = self.drives[d.name]
                    scene.root.visible = choice in (SHOW_ALL, d.title)
                    scene.root.position = (DRIVES_DX * (k - 1), DRIVES_Y, 0.0) if choice == SHOW_ALL else \
                        (0.0, DRIVES_Y, 0.0)

    def show_robot(self, session: Session) -> None:
        """Another robot: the drawings go (they belong to the planar 2R's lesson)."""
        self.remove_scene_nodes()
        self.drives.clear()
        self.w["show"].value = SHOW_NONE

    def follow_pose(self, session: Session) -> None:
        """The drawings follow the planar 2R's pose (when the robot has 2 joints and no drive simulates)."""
        if session.robot.n != 2:
            return
        q = session.q
        for d in DRIVES:
            if d.name == self.simulated:
                continue
            self.drive_q[d.name] = d.from_relative(q)
            if d.name in self.drives:
                self.drives[d.name].set_pose(self.drive_q[d.name])

    def remove(self) -> None:
        self.tab.remove()
        super().remove()
