"""Velocity and force ellipsoids at the tool, and statics τ = J_vᵀ F with a force the student sets.

A "Velocity & force" folder in the controls panel: checkboxes for the velocity (manipulability)
ellipsoid, the force ellipsoid and a force at the tool; the force F in newtons (base frame {0}),
set with sliders or by dragging the gizmo at the tip of the force arrow; a readout with σ_i, σ_min
(the distance to a singularity), the condition number and τ = J_vᵀ F per joint with units.
What the numbers mean is :func:`robots.ellipsoids` (``robots/velocity.py``); this view draws them.

Scene nodes (this view's, under ``/views/ellipsoids/``): ``frame0`` (DH frame 0 in the world, as
the arm's root) with ``velocity``, ``force`` (unit spheres scaled by the semi-axes), ``force_arrow``
and ``force_tip`` (the drag gizmo).  Rebuilt on a robot switch.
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

__all__ = ["EllipsoidsView", "VELOCITY_COLOR", "FORCE_COLOR", "readout_html", "statics"]

VELOCITY_COLOR = (40, 110, 230)
FORCE_COLOR = (235, 140, 20)
FORCE_MAX_N = 50.0
"""Slider range of each force component, newtons."""
ARROW_PER_N = 0.02
"""The force arrow is drawn this fraction of the arm's reach per newton (10 N: a fifth of the reach)."""
FLAT_M = 0.002
"""A zero semi-axis (a flattened ellipsoid) is drawn this thin."""


def statics(arm: robots.Robot, q, F) -> np.ndarray:
    """(n,) τ = J_vᵀ F: the joint torques (N m; N for a prismatic joint) that a force F (3,) N at the
    tool point (base frame) produces; the motors hold the arm with -τ."""
    return robots.jacobian(arm, q)[:3].T @ np.asarray(F, float)


@lru_cache(maxsize=1)
def _unit_sphere() -> tuple[np.ndarray, np.ndarray]:
    """(642, 3) float32 vertices and (1280, 3) uint32 faces of a unit icosphere, made once, read-only."""
    import trimesh  # noqa: PLC0415 - already loaded by the robot meshes

    s = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    vertices, faces = np.array(s.vertices, np.float32), np.array(s.faces, np.uint32)
    vertices.flags.writeable = faces.flags.writeable = False
    return vertices, faces


@lru_cache(maxsize=64)
def _scales(arm: robots.Robot) -> tuple[float, float]:
    """(metres per m/s, metres per N/(N m)): at the home pose the longest velocity and the longest
    force semi-axis are each drawn 0.3 of the reach long (the readout gives the numbers); once per
    robot, for every tab."""
    e = robots.ellipsoids(arm, arm.home)
    k = sum(1 for r in arm.task_rows if r in ("vx", "vy", "vz")) or 3
    big = float(e.sigma[0]) or 1.0
    finite = [float(x) for x in e.force_axes[:k] if math.isfinite(x)]
    return 0.3 * reach(arm) / big, 0.3 * reach(arm) / (max(finite) if finite else 1.0)


def readout_html(arm: robots.Robot, e: "robots.Ellipsoids", tau: np.ndarray | None, F) -> str:
    """The numbers beside the drawing: σ_i, σ_min as the distance to a singularity, τ = J_vᵀ F."""
    k = sum(1 for r in arm.task_rows if r in ("vx", "vy", "vz")) or 3
    sig = ", ".join(f"{s:.4g}" for s in e.sigma[:k])
    lines = [f"σ of J<sub>v</sub> = ({sig}) m/s per rad/s",
             f"<b>σ<sub>min</sub> = {e.sigma_min:.4g}</b>: distance to a singularity"
             + (" — <b style='color:#c62828'>singular</b>" if e.sigma_min < 1e-3 else ""),
             f"w = σ₁σ₂{'σ₃' if k == 3 else ''} = {float(np.prod(e.sigma[:k])):.4g}, "
             f"condition σ<sub>max</sub>/σ<sub>min</sub> = "
             f"{'∞' if not math.isfinite(e.condition) else f'{e.condition:.3g}'}"]
    if tau is not None:
        units = ["N m" if t == "R" else "N" for t in arm.joint_types]
        Fs = ", ".join(f"{x:.3g}" for x in np.asarray(F)[:k])
        lines.append(f"F = ({Fs}) N in frame 0")
        tau = np.where(np.abs(tau) < 5e-4, 0.0, tau)   # no "-0.000"
        lines.append("τ = J<sub>v</sub>ᵀ F: " + ", ".join(f"τ<sub>{i + 1}</sub> = {v:.3f} {u}"
                                                       for i, (v, u) in enumerate(zip(tau, units))))
    return "<div style='font-size:0.85em;line-height:1.45'>" + "<br>".join(lines) + "</div>"


class EllipsoidsView(View):
    name = "ellipsoids"

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        gui, g = session.gui, session.guard
        self._syncing = False
        self.folder = session.control_folder("Velocity & force", order=ORDER["view"] + 2)
        with self.folder:
            self.velocity_box = gui.add_checkbox("Velocity ellipsoid", False,
                                                 hint="{Jᵥ q̇ : |q̇| ≤ 1}: semi-axes σᵢ along the columns of U")
            self.force_box = gui.add_checkbox("Force ellipsoid", False,
                                              hint="{F : |Jᵥᵀ F| ≤ 1}: the same axes, semi-axes 1/σᵢ")
            self.statics_box = gui.add_checkbox("Force at the tool (τ = Jᵀ F)", False,
                                                hint="Set F with the sliders or drag the gizmo at the arrow's tip")
            self.sliders = [gui.add_slider(f"F{c} [N]", -FORCE_MAX_N, FORCE_MAX_N, 0.5, 0.0) for c in "xyz"]
            self.text = gui.add_html("")
        for box in (self.velocity_box, self.force_box, self.statics_box):
            box.on_update(g(lambda _e: self.redraw(self.session)))
        for s in self.sliders:
            s.on_update(g(self._on_slider))
        session.on_robot(self.show_robot)
        session.on_pose(self.redraw, throttled=True)
        with session.lock:  # as on a robot switch: a throttled redraw never sees half the nodes
            self.show_robot(session)

    # ------------------------------------------------------------------ public
    @property
    def force(self) -> np.ndarray:
        """(3,) the force at the tool, N, base frame."""
        return np.array([s.value for s in self.sliders], float)

    def set_force(self, F) -> None:
        F = np.clip(np.asarray(F, float).reshape(3), -FORCE_MAX_N, FORCE_MAX_N)
        self._syncing = True
        try:
            for s, v in zip(self.sliders, F):
                s.value = float(v)
        finally:
            self._syncing = False
        self.redraw(self.session)

    def show(self, *, velocity: bool | None = None, force: bool | None = None, statics: bool | None = None) -> None:
        """Turn the drawings on or off (a lesson step's ``show``); arguments left out stay as they are."""
        for box, on in ((self.velocity_box, velocity), (self.force_box, force), (self.statics_box, statics)):
            if on is not None:
                box.value = bool(on)
        self.redraw(self.session)

    def lesson_show(self, names) -> None:
        self.show(velocity="ellipsoids" in names, force="ellipsoids" in names, statics="force" in names)

    # ------------------------------------------------------------------ handlers
    def show_robot(self, session: Session) -> None:
        self.remove_scene_nodes()
        arm = session.robot
        planar = "vz" not in arm.task_rows
        self.kv, self.kf = _scales(arm)
        self.m_per_n = ARROW_PER_N * reach(arm)
        self.task_dims = sum(1 for r in arm.task_rows if r in ("vx", "vy", "vz")) or 3
        self._syncing = True
        try:
            self.sliders[2].visible = not planar
            F = np.zeros(3)
            F[1 if planar else 2] = -10.0          # a 10 N weight (the planar arm's gravity is -y)
            for s, v in zip(self.sliders, F):
                s.value = float(v)
        finally:
            self._syncing = False
        self.redraw(session)

    def _add_nodes(self) -> None:
        """The ellipsoids, the force arrow, its gizmo and label, hidden: made the first time a box is
        ticked (most tabs never tick one), removed on a robot switch."""
        session = self.session
        arm, planar = session.robot, "vz" not in session.robot.task_rows
        V, Fc = _unit_sphere()
        scene, path = session.scene, self.node_path
        self.scene_nodes["frame0"] = scene.add_frame(path("frame0"), show_axes=False, wxyz=quat_wxyz(world_rotation(arm)))
        self.scene_nodes["velocity"] = scene.add_mesh_simple(path("frame0/velocity"), V, Fc, color=VELOCITY_COLOR,
                                                             opacity=0.35, visible=False, cast_shadow=False,
                                                             receive_shadow=False)
        self.scene_nodes["force"] = scene.add_mesh_simple(path("frame0/force"), V, Fc, color=FORCE_COLOR, opacity=0.3,
                                                          visible=False, cast_shadow=False, receive_shadow=False)
        self.scene_nodes["force_arrow"] = scene.add_line_segments(path("frame0/force_arrow"), np.zeros((3, 2, 3)),
                                                                  (200, 30, 30), thickness=0.008, visible=False)
        tip = scene.add_transform_controls(path("frame0/force_tip"), scale=0.12 * reach(arm), disable_rotations=True,
                                           active_axes=(True, True, not planar), depth_test=False, visible=False)
        tip.on_update(session.guard(self._on_drag))
        self.scene_nodes["force_tip"] = tip
        self.scene_nodes["force_label"] = scene.add_label(path("frame0/force_label"), "F", visible=False)

    def redraw(self, session: Session) -> None:
        with session.lock:
            if not hasattr(self, "kv"):  # show_robot has not run yet
                return
            on_v, on_f, on_s = self.velocity_box.value, self.force_box.value, self.statics_box.value
            n = self.scene_nodes
            if not (on_v or on_f or on_s):  # nothing drawn: nothing to compute (the usual case, every tab)
                with session.client.atomic():
                    for handle in n.values():
                        if handle is not n.get("frame0"):
                            handle.visible = False
                    self.text.content = "<div style='font-size:0.85em;color:#666'>Tick a box to draw it at the tool.</div>"
                return
            if "velocity" not in n:
                self._add_nodes()
            pose = session.pose
            arm, q = pose.arm, pose.q.copy()
            e = pose.cached("ellipsoids", lambda: robots.ellipsoids(arm, q))  # once per pose for all followers
            c = e.centre
            wxyz = quat_wxyz(e.directions)
            lim = 1.5 * reach(arm)
            with session.client.atomic():
                if on_v:
                    n["velocity"].wxyz, n["velocity"].position = wxyz, c
                    n["velocity"].scale = tuple(float(max(FLAT_M, self.kv * s)) if k < self.task_dims else FLAT_M
                                                for k, s in enumerate(e.velocity_axes))
                if on_f:
                    n["force"].wxyz, n["force"].position = wxyz, c
                    # a direction outside the task (the normal of a planar arm's plane) is drawn flat
                    n["force"].scale = tuple(FLAT_M if k >= self.task_dims else
                                             float(min(lim, max(FLAT_M, self.kf * s))) if math.isfinite(s) else lim
                                             for k, s in enumerate(e.force_axes))
                n["velocity"].visible, n["force"].visible = bool(on_v), bool(on_f)
                F = self.force
                tau = statics(arm, q, F) if on_s else None
                if on_s:
                    tip = c + self.m_per_n * F
                    shaft = tip - c
                    L = float(np.linalg.norm(shaft))
                    segs = [[c, tip]]
                    if L > 1e-9:
                        u = shaft / L
                        side = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
                        side /= np.linalg.norm(side)
                        head = 0.25 * L
                        segs += [[tip, tip - head * u + 0.5 * head * side], [tip, tip - head * u - 0.5 * head * side]]
                    else:
                        segs += [[c, c], [c, c]]
                    n["force_arrow"].points = np.array(segs, np.float32)
                    if not getattr(self, "_dragging", False):
                        n["force_tip"].position = tip
                    n["force_label"].position = tip
                    n["force_label"].text = f"F = {np.linalg.norm(F):.1f} N"
                for key in ("force_arrow", "force_tip", "force_label"):
                    n[key].visible = bool(on_s) and not (key == "force_tip" and session.follower)
                self.text.content = readout_html(arm, e, tau, F) if (on_v or on_f or on_s) else \
                    "<div style='font-size:0.85em;color:#666'>Tick a box to draw it at the tool.</div>"

    def _on_slider(self, _event=None) -> None:
        if not self._syncing:
            self.redraw(self.session)

    def _on_drag(self, event) -> None:
        s = self.session
        phase = getattr(event, "phase", "update")
        self._dragging = phase != "end"
        with s.lock:
            c = robots.fk(s.robot, s.q)[-1][:3, 3]
            F = (np.asarray(event.target.position, float) - c) / self.m_per_n
            if "vz" not in s.robot.task_rows:
                F[2] = 0.0
            self.set_force(F)

    def remove(self) -> None:
        self.folder.remove()
        super().remove()
