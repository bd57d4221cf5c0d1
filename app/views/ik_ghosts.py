"""Every analytic inverse-kinematics solution of the tool pose, drawn as translucent ghost arms.

An "IK solutions" folder in the controls panel: "Show IK ghosts", a table of the solutions (number,
branch, q in degrees; the one the robot is in is not marked until the student has picked it), the
picker "The robot is in" with a Check button (graded against :func:`robots.ik.closest`), and a
warning when solutions merge (near a singularity two branches meet, their ghosts coincide).
The solutions are :func:`robots.ik.analytic`, their names :func:`robots.ik.branches`.

Scene nodes (under ``/views/ik_ghosts/``): ``frame0`` (DH frame 0 in the world), per solution k
``ghost<k>`` (a translucent tube mesh through the frame origins), and per elbow position a label
``label<g>`` with the numbers of the ghosts there (their branches are in the table).  Removed on a robot switch.
"""

from __future__ import annotations

import html
import math

import numpy as np

import robots
from robots.ik import analytic, branches, closest

from ..scene import quat_wxyz, reach, world_rotation
from ..session import ORDER, Session
from . import View

__all__ = ["IkGhostsView", "ghost_colors", "merged_pairs", "tube_mesh"]

PALETTE = ((80, 160, 255), (255, 150, 60), (90, 200, 120), (200, 90, 220), (240, 200, 40), (60, 200, 210),
           (230, 90, 110), (150, 150, 150))


def ghost_colors(n: int) -> list[tuple[int, int, int]]:
    return [PALETTE[k % len(PALETTE)] for k in range(n)]


def merged_pairs(labels, kind: str) -> list[tuple[int, int]]:
    """Pairs of solutions whose branch names differ only in the ``kind`` branch ("wrist", "elbow",
    "shoulder"): the pairs that merge as the arm reaches that singularity."""
    out = []
    for i in range(len(labels)):
        for j in range(i + 1, len(labels)):
            diff = [a for a, b in zip(labels[i], labels[j]) if a != b]
            if len(diff) == 1 and diff[0].startswith(kind):
                out.append((i, j))
    return out


def tube_mesh(points: np.ndarray, radius: float, sides: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (m, 3) float32, faces (k, 3) uint32) of open tubes along a polyline (m points)."""
    verts, faces = [], []
    ang = np.linspace(0, 2 * math.pi, sides, endpoint=False)
    for p0, p1 in zip(points[:-1], points[1:]):
        axis = p1 - p0
        L = float(np.linalg.norm(axis))
        if L < 1e-9:
            continue
        u = axis / L
        a = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(u, a)
        ring = radius * (np.outer(np.cos(ang), a) + np.outer(np.sin(ang), b))
        base = len(verts) * 0 + sum(len(v) for v in verts)
        verts.append(np.vstack([p0 + ring, p1 + ring]))
        for k in range(sides):
            k1 = (k + 1) % sides
            faces += [(base + k, base + k1, base + sides + k), (base + k1, base + sides + k1, base + sides + k)]
    if not verts:
        return np.zeros((3, 3), np.float32), np.array([[0, 1, 2]], np.uint32)
    return np.vstack(verts).astype(np.float32), np.array(faces, np.uint32)


class IkGhostsView(View):
    name = "ik_ghosts"

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        gui, g = session.gui, session.guard
        self.solutions: list[np.ndarray] = []
        self.labels: list[tuple[str, ...]] = []
        self.folder = session.control_folder("IK solutions", order=ORDER["view"] + 1)
        with self.folder:
            self.checkbox = gui.add_checkbox("Show IK ghosts", False,
                                             hint="Every analytic solution of the tool pose as a ghost arm")
            self.table = gui.add_html("")
            self.pick = gui.add_dropdown("The robot is in", ("—",), initial_value="—")
            self.check_button = gui.add_button("Check my pick")
            self.feedback = gui.add_html("")
        self.checkbox.on_update(g(lambda _e: self.redraw(self.session)))
        self.check_button.on_click(g(lambda _e: self.check_pick()))
        session.on_robot(self.show_robot)
        session.on_pose(self.redraw, throttled=True)
        with session.lock:  # as on a robot switch: a throttled redraw never sees half the nodes
            self.show_robot(session)

    # ------------------------------------------------------------------ public
    def show(self, on: bool) -> None:
        self.checkbox.value = bool(on)
        self.redraw(self.session)

    def lesson_show(self, names) -> None:
        self.show("ik_ghosts" in names)

    def check_pick(self) -> bool | None:
        """Grade the picker against the solution nearest to the robot's q; None when nothing is picked."""
        s = self.session
        with s.lock:
            if not self.solutions or self.pick.value not in self._options():
                self.feedback.content = "<div style='font-size:0.85em'>Pick one of the solutions first.</div>"
                return None
            k = self._options().index(self.pick.value)
            right = closest(s.robot, self.solutions, s.q)
            ok = k == right
            if ok:
                msg = f"Right: the robot is in solution {k + 1} ({', '.join(self.labels[k])})."
            else:
                diff = [x for x in self.labels[k] if x not in self.labels[right]] if right is not None else []
                msg = (f"Not that one: solution {k + 1} has the same tool pose, but "
                       + (", ".join(diff) if diff else "other joint values")
                       + ". Compare its q with the sliders.")
            color = "#2e7d32" if ok else "#c62828"
            self.feedback.content = f"<div style='font-size:0.85em;color:{color}'>{html.escape(msg)}</div>"
            return ok

    # ------------------------------------------------------------------ handlers
    def show_robot(self, session: Session) -> None:
        self.remove_scene_nodes()
        self.solutions, self.labels = [], []
        arm = session.robot
        self.feedback.content = ""
        self.scene_nodes["frame0"] = session.scene.add_frame(self.node_path("frame0"), show_axes=False,
                                                             wxyz=quat_wxyz(world_rotation(arm)))
        self.radius = 0.025 * reach(arm)
        self.redraw(session)

    def _options(self) -> list[str]:
        return [f"{k + 1}: {', '.join(lab)}" for k, lab in enumerate(self.labels)]

    def redraw(self, session: Session) -> None:
        session.labels_moved()
        with session.lock:
            if "frame0" not in self.scene_nodes:
                return
            arm, q = session.robot, session.q
            on = bool(self.checkbox.value)
            try:
                sols = analytic(arm, robots.fk(arm, q)[-1]) if on else []
                supported = True
            except ValueError:
                sols, supported = [], False
            labels = [branches(arm, s) for s in sols]
            changed_set = labels != self.labels
            self.solutions, self.labels = sols, labels
            with session.client.atomic():
                groups: dict[tuple, list[int]] = {}
                for k, (sol, color) in enumerate(zip(sols, ghost_colors(len(sols)))):
                    pts = robots.fk(arm, sol)[:, :3, 3]
                    V, F = tube_mesh(pts, self.radius)
                    key = f"ghost{k}"
                    old = self.scene_nodes.pop(key, None)
                    if old is not None:
                        old.remove()
                    self.scene_nodes[key] = session.scene.add_mesh_simple(
                        self.node_path(f"frame0/{key}"), V, F, color=color, opacity=0.3, cast_shadow=False,
                        receive_shadow=False)
                    elbow = pts[2] if arm.n >= 3 else pts[1]       # the elbow: where the branches differ most
                    groups.setdefault(tuple(np.round(elbow, 3)), []).append(k)
                # one label per place: ghosts that share their elbow (a wrist flip) share a label "5 · 6"
                for g, (where, members) in enumerate(groups.items()):
                    lkey, text = f"label{g}", " · ".join(str(k + 1) for k in members)
                    if lkey in self.scene_nodes:
                        self.scene_nodes[lkey].position, self.scene_nodes[lkey].text = np.array(where), text
                    else:
                        self.scene_nodes[lkey] = session.scene.add_label(self.node_path(f"frame0/{lkey}"), text,
                                                                         position=np.array(where))
                for prefix, count in (("ghost", len(sols)), ("label", len(groups))):
                    k = count
                    while f"{prefix}{k}" in self.scene_nodes:
                        self.scene_nodes.pop(f"{prefix}{k}").remove()
                        k += 1
            opts = self._options()
            if changed_set:
                self.pick.options = tuple(opts) or ("—",)
                self.pick.value = (opts or ["—"])[0]
                self.feedback.content = ""
            self.pick.disabled = self.check_button.disabled = not sols
            self.table.content = self._table_html(arm, on, supported, sols, labels)

    def _table_html(self, arm, on, supported, sols, labels) -> str:  # noqa: PLR0913
        if not supported:
            return "<div style='font-size:0.85em;color:#666'>No closed-form IK for this arm (only numeric).</div>"
        if not on:
            return "<div style='font-size:0.85em;color:#666'>Tick the box: every solution of this tool pose as a ghost.</div>"
        rows = []
        for k, (s, lab) in enumerate(zip(sols, labels)):
            vals = ", ".join(f"{math.degrees(v):.0f}°" if t == "R" else f"{v:.3f} m" for v, t in zip(s, arm.joint_types))
            color = "rgb(%d,%d,%d)" % ghost_colors(len(sols))[k]
            rows.append(f"<tr><td style='color:{color};font-weight:700'>{k + 1}</td><td>{html.escape(', '.join(lab))}</td>"
                        f"<td>({vals})</td></tr>")
        head = f"<b>{len(sols)} solution{'s' if len(sols) != 1 else ''}</b> reproduce this tool pose T₀ⁿ."
        warn = ""
        for kind in self.session.pose.near:   # the singularities the readout calls near
            pairs = merged_pairs(labels, kind)
            text = (f"Near the {kind} singularity the {kind} branches merge: "
                    + (", ".join(f"{i + 1} and {j + 1}" for i, j in pairs) if pairs else "fewer distinct solutions")
                    + " differ only there and join as it is reached (at the singularity itself: one family of "
                    "solutions).")
            warn += f"<div style='color:#c62828'>{html.escape(text)}</div>"
        return (f"<div style='font-size:0.8em;line-height:1.35'>{head}{warn}<table style='border-collapse:collapse'>"
                + "".join(rows) + "</table></div>")

    def remove(self) -> None:
        self.folder.remove()
        super().remove()
