"""Drag the end effector: a transform gizmo at the tool, solved by damped least squares IK.

The checkbox "Drag end effector (IK)" sits in the Joints folder; the gizmo is this view's scene
node ``/views/ik/frame0/target``, posed in DH frame 0 like the arm (rebuilt per robot: a planar
arm's gizmo has no rotation rings).  IK runs
on every drag event; while dragging, the gizmo is not moved back to the tool.
"""

from __future__ import annotations

import numpy as np

from robots.ik import solve_ik

from ..scene import quat_matrix, quat_wxyz, reach, world_rotation
from ..session import Session
from . import View

__all__ = ["IkView"]


class IkView(View):
    name = "ik"

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        self._dragging = False
        controls = session.views["controls"]
        with controls.joints:
            self.checkbox = session.gui.add_checkbox("Drag end effector (IK)", False, order=1003,
                                                     hint="Show a gizmo at the tool; dragging it solves inverse kinematics")
        self.checkbox.on_update(session.guard(lambda _e: self.toggle(self.checkbox.value)))
        session.on_robot(self.show_robot)
        session.on_pose(self.follow_tool, live=True)
        session.on_role(self.show_role)
        with session.lock:  # as on a robot switch: a throttled redraw never sees half the nodes
            self.show_robot(session)

    @property
    def target(self):
        return self.scene_nodes["target"]

    def show_robot(self, session: Session) -> None:
        self.remove_scene_nodes()
        arm = session.robot
        T = self._tool(session)
        rows = set(arm.task_rows)
        self.scene_nodes["frame0"] = session.scene.add_frame(self.node_path("frame0"), show_axes=False,
                                                             wxyz=quat_wxyz(world_rotation(arm)))
        self.scene_nodes["target"] = target = session.scene.add_transform_controls(
            self.node_path("frame0/target"), scale=0.22 * reach(arm), depth_test=False, wxyz=quat_wxyz(T),
            position=T[:3, 3], visible=bool(self.checkbox.value) and not session.follower,
            disable_rotations=not rows & {"wx", "wy", "wz"}, active_axes=("vx" in rows, "vy" in rows, "vz" in rows))
        target.on_update(session.guard(self._on_drag))

    def follow_tool(self, session: Session) -> None:
        if self._dragging or not self.checkbox.value:
            return
        T = self._tool(session)
        from ..viser_internals import set_node_pose  # noqa: PLC0415

        set_node_pose(self.target, quat_wxyz(T), (T[0, 3], T[1, 3], T[2, 3]))

    def show_role(self, session: Session) -> None:
        self.checkbox.disabled = session.follower
        self.target.visible = bool(self.checkbox.value) and not session.follower

    def toggle(self, on: bool) -> None:
        s = self.session
        with s.lock:
            self.target.visible = bool(on) and not s.follower
            if on:
                self._dragging = False
                self.follow_tool(s)
                s.status("Drag the gizmo at the tool: numeric IK (damped least squares) moves the joints.")

    def drag_to(self, T: np.ndarray) -> None:
        """Solve IK for a tool pose T_0_tool ((4, 4), DH frame 0) and move the arm there."""
        s = self.session
        if s.follower:
            return
        with s.lock:
            arm = s.robot
            res = solve_ik(arm, s.q, T, max_iterations=30)
            s.set_pose(res.q, origin=self)
            if not res.converged:
                s.status(f"IK: the target is out of reach or singular here (residual {res.error:.3g}); "
                         "showing the closest pose found.")

    def _on_drag(self, event) -> None:
        """viser drag phases "start", "update", "end"; IK on every one of them."""
        phase = getattr(event, "phase", "update")
        if phase == "start":
            self._dragging = True
        handle = event.target
        T = np.eye(4)
        T[:3, :3] = quat_matrix(handle.wxyz)
        T[:3, 3] = handle.position
        self.drag_to(T)
        if phase == "end":
            self._dragging = False
            self.follow_tool(self.session)

    def _tool(self, session: Session) -> np.ndarray:
        return np.asarray(session.pose.kin.frames[-1])

    def remove(self) -> None:
        self.checkbox.remove()
        super().remove()

