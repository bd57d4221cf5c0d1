"""The arm in both DH conventions: the frames of its modified (Craig) table beside the standard ones.

A "DH convention" folder in the controls panel (under View): a switch standard (Spong) / modified
(Craig) / both, and the table of the other convention.  The modified frames are
``robots.fk(robots.to_modified(arm), q)`` (frame i on joint axis i), drawn as smaller axes with
labels {i}′; "modified" hides the standard frames (``session.set_overlays(frames=False)``).
Frame 0 and the tool frame are the same in both (the conversion keeps them), so {0}′ and {n}′ sit on
{0} and {n}.

Scene nodes (under ``/views/dh_convention/``): ``frame0`` and, per frame i, ``frame<i>`` and
``label<i>``; made the first time the other convention is shown (most tabs never show it), removed
on a robot switch.
"""

from __future__ import annotations

import html
import math
from functools import lru_cache

import numpy as np

import robots

from ..scene import quat_wxyz, reach, world_rotation
from ..session import ORDER, Session
from . import View

__all__ = ["CHOICES", "DhConventionView", "other_convention", "table_html"]

CHOICES = ("standard (Spong)", "modified (Craig)", "both")


def table_html(arm: robots.Robot) -> str:
    """The DH table of ``arm`` in its own convention (columns named as that convention names them)."""
    modified = arm.convention == "modified"
    head = ("a<sub>i−1</sub> [m]", "α<sub>i−1</sub> [°]", "θ<sub>i</sub>", "d<sub>i</sub> [m]") if modified else \
        ("θ<sub>i</sub>", "d<sub>i</sub> [m]", "a<sub>i</sub> [m]", "α<sub>i</sub> [°]")
    rows = []
    k = 0
    for row in arm.dh:
        if row.joint == "R":
            k += 1
            th = f"q{k}" + (f" {math.degrees(row.theta):+.0f}°" if abs(row.theta) > 1e-12 else "")
            d = f"{row.d:.5g}"
        elif row.joint == "P":
            k += 1
            th = f"{math.degrees(row.theta):.0f}°"
            d = f"q{k}" + (f" {row.d:+.4g}" if abs(row.d) > 1e-12 else "")
        else:
            th, d = f"{math.degrees(row.theta):.0f}° (fixed)", f"{row.d:.5g}"
        cells = (f"{row.a:.5g}", f"{math.degrees(row.alpha):.0f}", th, d) if modified else \
            (th, d, f"{row.a:.5g}", f"{math.degrees(row.alpha):.0f}")
        rows.append("<tr>" + "".join(f"<td style='padding:0 6px'>{html.escape(c)}</td>" for c in cells) + "</tr>")
    # Written with <sub> so no raw underscore shows (Spong's / Craig's notation).
    title = ("modified (Craig): A<sub>i</sub> = Rot<sub>x,α<sub>i−1</sub></sub> Trans<sub>x,a<sub>i−1</sub></sub> "
             "Rot<sub>z,θ<sub>i</sub></sub> Trans<sub>z,d<sub>i</sub></sub>") if modified else \
        ("standard (Spong): A<sub>i</sub> = Rot<sub>z,θ<sub>i</sub></sub> Trans<sub>z,d<sub>i</sub></sub> "
         "Trans<sub>x,a<sub>i</sub></sub> Rot<sub>x,α<sub>i</sub></sub>")
    return (f"<div style='font-size:0.8em'><div>{title}</div><table style='border-collapse:collapse'>"
            "<tr>" + "".join(f"<th style='padding:0 6px'>{h}</th>" for h in head) + "</tr>" + "".join(rows)
            + "</table></div>")



@lru_cache(maxsize=32)
def other_convention(arm: robots.Robot) -> tuple[robots.Robot, str]:
    """(``arm`` in the other DH convention, the HTML of its table), made once per robot: every tab
    of a class shows the same robots (``robots.load`` returns one object per name).

    >>> other_convention(robots.load("planar2r"))[0].convention
    'modified'
    """
    other = robots.to_standard(arm) if arm.convention == "modified" else robots.to_modified(arm)
    return other, table_html(other)

class DhConventionView(View):
    name = "dh_convention"

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        gui, g = session.gui, session.guard
        self._hid = False
        """True while "modified" hides the standard frames (shown again when the switch leaves it)."""
        self.folder = session.control_folder("DH convention", order=ORDER["view"] + 3)
        with self.folder:
            self.choice = gui.add_dropdown("Frames of", CHOICES, initial_value=CHOICES[0],
                                           hint="Standard DH: frame i at the far end of link i; modified: on joint axis i")
            self.table = gui.add_html("")
        self.choice.on_update(g(lambda _e: self.apply()))
        session.on_robot(self.show_robot)
        session.on_pose(self.redraw, live=True)
        with session.lock:  # as on a robot switch: a throttled redraw never sees half the nodes
            self.show_robot(session)

    @property
    def other(self) -> robots.Robot:
        """The shown robot in the other convention."""
        return other_convention(self.session.robot)[0]

    def set_choice(self, choice: str) -> None:
        if choice not in CHOICES:
            raise ValueError(f"choice must be one of {CHOICES}")
        self.choice.value = choice
        self.apply()

    def lesson_show(self, names) -> None:
        self.set_choice(CHOICES[2] if "modified_dh" in names else CHOICES[0])

    def show_robot(self, session: Session) -> None:
        self.remove_scene_nodes()
        self._other, self.table.content = other_convention(session.robot)
        self.apply()

    def _add_frames(self) -> None:
        """The other convention's frames and labels, hidden (:meth:`apply` shows them)."""
        arm, scene, path = self.session.robot, self.session.scene, self.node_path
        self.scene_nodes["frame0"] = scene.add_frame(path("frame0"), show_axes=False, wxyz=quat_wxyz(world_rotation(arm)))
        r = reach(arm)
        mine = self._other.convention == "modified"
        for i in range(len(self._other.dh) + 1):
            self.scene_nodes[f"frame{i}"] = scene.add_frame(path(f"frame0/frame{i}"), axes_length=0.09 * r,
                                                            axes_radius=0.005 * r, visible=False)
            self.scene_nodes[f"label{i}"] = scene.add_label(path(f"frame0/frame{i}/label"),
                                                            f"{{{i}}}′ {'Craig' if mine else 'Spong'}", visible=False)

    def apply(self) -> None:
        s = self.session
        with s.lock:
            choice = self.choice.value
            show_other = choice != CHOICES[0]
            if show_other and not self.scene_nodes:
                self._add_frames()
            for key, node in self.scene_nodes.items():
                if key != "frame0":
                    node.visible = show_other
            if choice == CHOICES[1]:
                if s.overlays.frames or s.overlays.labels:
                    self._hid = True
                    s.set_overlays(frames=False, labels=False)
            elif self._hid:
                self._hid = False
                s.set_overlays(frames=True, labels=True)
            self.redraw(s)

    def redraw(self, session: Session) -> None:
        if self.choice.value == CHOICES[0] or "frame0" not in self.scene_nodes:
            return
        T = robots.fk(self._other, session.q)
        with session.client.atomic():
            for i, Ti in enumerate(T):
                node = self.scene_nodes.get(f"frame{i}")
                if node is not None:
                    node.wxyz, node.position = quat_wxyz(Ti), Ti[:3, 3]

    def remove(self) -> None:
        self.folder.remove()
        super().remove()
