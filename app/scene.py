"""The 3D scene of one robot in one browser tab, built once; afterwards only poses and flags change.

Scene tree (slash paths; a child's pose is relative to its parent):

    /robots/<name>                      root, at the world origin, turned so gravity points down
    /robots/<name>/frame0               DH frame 0 (the base: T_0_0, never moves)
    .../frame0/frame1/.../frame<i>      DH frame i nested in frame i-1, pose A_i (see frame_path); its
                                        own axes, x red, y green, z blue, are the DH frame overlay
        .../label                       "{i}"
        .../<part>                      real meshes (UR5, each part's pose in frame i baked into its
                                        vertices) or primitives (joint cylinder, links, tool)
        .../zaxis                       a long line along z_i (shown to explain a singularity)
        .../dh_d, dh_d_label            d_{i+1} along z_i      (the "DH parameters of row i+1" overlay)
        .../dh_a, dh_a_label            a_i along x_i          (same overlay, row i)

The z-axis lines and the DH-parameter overlays are hidden until asked for, and most tabs never ask:
they are made the first time they are shown (:meth:`RobotScene.show_z_lines`,
:meth:`RobotScene.set_overlays`), which keeps a tab quick to connect (a UR5 tab is ~30 nodes fewer).
For the same reason a frame draws its axes itself, the mesh parts hang from the frames directly with
their poses in their vertices, and a new tab's frame labels wait until its page has loaded
(``build_robot_scene(with_labels=False)``, :meth:`RobotScene.redraw_labels`): each node is three or
four messages to every tab that connects.

Frame i's own pose is A_i = (T_0^{i-1})^-1 T_0^i, which depends on joint i's variable alone: moving
joint k re-sends one pose, frame k's (the children follow in the browser), instead of frames k..N.  The tree belongs to the tab's
session (``Session.robot_scene``); a robot switch removes it whole and builds the next robot's.
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

import robots

from .label_layout import LabelSpot
from .viser_internals import add_shared_meshes, scene_nodes, set_node_pose

__all__ = ["RobotScene", "build_robot_scene", "camera_pose", "frame_camera", "frame_keys", "frame_labels", "frame_path", "is_label",
           "label_spots", "local_frame_pose", "quat_matrix", "quat_wxyz", "reach", "redrawn_label", "world_rotation"]

log = logging.getLogger(__name__)

LINK_COLOR = (150, 170, 190)
JOINT_COLOR = (70, 110, 160)
D_COLOR = (230, 140, 20)
A_COLOR = (170, 60, 200)
AXIS_LINE_COLOR = (0, 90, 255)


def quat_wxyz(R) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix (3x3, nested or array); Shepperd's method."""
    r00, r01, r02 = R[0][0], R[0][1], R[0][2]
    r10, r11, r12 = R[1][0], R[1][1], R[1][2]
    r20, r21, r22 = R[2][0], R[2][1], R[2][2]
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        return (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    if r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        return ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    if r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        return ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
    return ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)


@lru_cache(maxsize=None)
def reach(arm: robots.Robot) -> float:
    """A length scale of the arm (m): the sum of |a| and |d| plus prismatic strokes, at least 0.2."""
    total = 0.0
    for row in arm.dh:
        total += abs(row.a) + abs(row.d)
        if row.joint == "P" and row.limits:
            total += max(abs(row.limits[0]), abs(row.limits[1]))
    return max(total, 0.2)


@lru_cache(maxsize=None)
def _mesh_parts(arm: robots.Robot):
    """The arm's URDF meshes, or () when it has none (primitives are drawn instead)."""
    if arm.visual.urdf is None:
        return ()
    try:
        from robots import urdf  # noqa: PLC0415  (trimesh/yourdfpy: heavy, on demand)

        return tuple(urdf.visual_meshes(arm))
    except Exception:  # noqa: BLE001 - a broken mesh file must not stop the app: draw primitives
        log.exception("%s: could not load the URDF meshes; drawing primitives", arm.name)
        return ()


_MESH_LOCK = threading.Lock()


def mesh_arrays(arm: robots.Robot) -> tuple[tuple, ...]:
    """Per mesh part: (frame index, node name, float32 vertices (V, 3) in DH frame i's coordinates,
    uint16 faces (F, 3) (uint32 past 65536 vertices), colour), converted once and shared by every tab
    (a UR5 is ~1.4 MB of arrays).  Locked, so that tabs
    connecting at once (and the start-up warm-up) share one copy instead of each loading its own."""
    with _MESH_LOCK:
        return _mesh_arrays_once(arm)


@lru_cache(maxsize=None)
def _mesh_arrays_once(arm: robots.Robot) -> tuple[tuple, ...]:
    out = []
    for p in _mesh_parts(arm):
        color = tuple((p.color or (180, 180, 180, 255))[:3])
        # The file's greys are very dark under viser's lights: lift them a little.
        color = tuple(int(min(255, 60 + 0.9 * c)) for c in color)
        T = np.asarray(p.T_frame_mesh, dtype=float)
        vertices = np.ascontiguousarray(np.asarray(p.mesh.vertices, dtype=float) @ T[:3, :3].T + T[:3, 3], dtype=np.float32)
        # Indices as uint16 when they fit (every UR5 part): half the bytes of the largest arrays a
        # tab receives; the page indexes its geometry with whatever integer type arrives.
        faces = np.ascontiguousarray(p.mesh.faces, dtype=np.uint16 if len(vertices) <= 65536 else np.uint32)
        if np.linalg.det(T[:3, :3]) < 0:  # a mirroring pose turns the triangles inside out: turn them back
            faces = np.ascontiguousarray(faces[:, ::-1])
        vertices.flags.writeable = False
        faces.flags.writeable = False
        out.append((p.frame_index, _safe(p.name), vertices, faces, color))
    return tuple(out)


def quat_matrix(wxyz) -> np.ndarray:
    """(3, 3) rotation matrix of a quaternion (w, x, y, z), normalised first; the inverse of :func:`quat_wxyz`.

    >>> quat_matrix(quat_wxyz([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])).round(6).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    w, x, y, z = (float(v) for v in wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def is_label(handle) -> bool:
    """Whether a scene handle is a 3D text label (viser ``LabelHandle``)."""
    return type(handle).__name__ == "LabelHandle"


def redrawn_label(scene, label):
    """The same label drawn again as a new node beside its parent (the old one removed), for
    :meth:`RobotScene.redraw_labels`: the page mounts it afresh (a node added again under its own
    name would only update the one the page dropped).  Returns the new handle."""
    name = label.name[:-len(_REDRAWN)] if label.name.endswith(_REDRAWN) else label.name + _REDRAWN
    new = scene.add_label(name, label.text, wxyz=tuple(label.wxyz), position=tuple(label.position),
                          visible=label.visible, font_size_mode=label.font_size_mode,
                          font_screen_scale=label.font_screen_scale, font_scene_height=label.font_scene_height,
                          depth_test=label.depth_test, anchor=label.anchor)
    label.remove()
    return new


_REDRAWN = "_redrawn"


def label_spots(scene) -> list[tuple[object, LabelSpot]]:
    """Every label of a tab's scene that is shown (it and all its ancestors visible, screen-sized),
    with its point in world coordinates, in order of precedence for :func:`app.label_layout.place_labels`:
    the frame labels {i} first, then the robot's other labels (DH parameters), then the views'.

    A label's point is composed from the poses of the nodes on its path (a missing ancestor is one
    viser made up: the identity).  Empty when this viser does not list its nodes
    (:func:`app.viser_internals.scene_nodes`)."""
    nodes = scene_nodes(scene)
    if not nodes:
        return []
    # (unit quaternion wxyz, translation) of each node in the world, in plain floats: a UR5 tab has
    # ~60 nodes and is laid out again whenever its arm comes to rest (numpy's 3x3 products per node
    # were most of the refresher thread's time with 120 tabs moving).
    poses: dict[str, tuple | None] = {"": ((1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))}

    def world(path: str):
        """(wxyz, t) of node ``path`` in the world, or None when it or an ancestor is hidden."""
        if path in poses:
            return poses[path]
        parent = world(path.rsplit("/", 1)[0])
        handle = nodes.get(path)
        if parent is None or (handle is not None and not handle.visible):
            out = None
        elif handle is None:
            out = parent
        else:
            q, t = parent
            out = (_quat_product(q, _unit(handle.wxyz)), _add(t, _rotate(q, handle.position)))
        poses[path] = out
        return out

    found = []
    for name, handle in nodes.items():
        if not is_label(handle) or not handle.visible or handle.font_size_mode != "screen":
            continue
        parent = world(name.rsplit("/", 1)[0])
        if parent is None:
            continue
        q, t = parent
        point = _add(t, _rotate(q, handle.position))
        leaf = name.rsplit("/", 1)[-1]
        rank = (0 if leaf in ("label", "label" + _REDRAWN) else 1) if name.startswith("/robots/") else 2
        found.append((rank, name, handle, LabelSpot(handle.text, point, handle.anchor, float(handle.font_screen_scale))))
    found.sort(key=lambda item: item[:2])
    return [(handle, spot) for _, _, handle, spot in found]


def _unit(wxyz) -> tuple[float, float, float, float]:
    """A node's quaternion (w, x, y, z), normalised (as :func:`quat_matrix` does)."""
    w, x, y, z = (float(v) for v in wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    return w / n, x / n, y / n, z / n


def _quat_product(a, b) -> tuple[float, float, float, float]:
    """Hamilton product a b of two quaternions (w, x, y, z): the rotation b, then a."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def _rotate(q, v) -> tuple[float, float, float]:
    """Vector ``v`` (3,) turned by the unit quaternion ``q`` (w, x, y, z): v + 2 u x (u x v + w v)."""
    w, x, y, z = q
    vx, vy, vz = (float(c) for c in v)
    cx, cy, cz = y * vz - z * vy + w * vx, z * vx - x * vz + w * vy, x * vy - y * vx + w * vz
    return vx + 2.0 * (y * cz - z * cy), vy + 2.0 * (z * cx - x * cz), vz + 2.0 * (x * cy - y * cx)


def _add(a, b) -> tuple[float, float, float]:
    return a[0] + b[0], a[1] + b[1], a[2] + b[2]


def frame_path(prefix: str, i: int) -> str:
    """The scene path of DH frame ``i`` of the robot tree at ``prefix`` (each frame nested in the previous).

    >>> frame_path("/robots/ur5", 2)
    '/robots/ur5/frame0/frame1/frame2'
    """
    return prefix + "".join(f"/frame{k}" for k in range(i + 1))


def frame_keys(arm: robots.Robot, q) -> tuple:
    """Per DH frame 1..N the variable its A_i depends on: joint k's value for the row that joint k
    moves, None for a fixed row (its A_i never changes).  Equal keys, equal A_i.

    >>> frame_keys(robots.load("planar2r"), [0.1, 0.2])
    (0.1, 0.2)
    """
    keys = [None] * len(arm.dh)
    for k, row in enumerate(arm.joint_rows):
        keys[row] = float(q[k])
    return tuple(keys)


def _under_frame(prefix: str, name: str) -> str:
    """``"frame<k>/leaf"`` (a name relative to the robot, see :func:`dh_row_labels`) -> its scene path."""
    head, _, leaf = name.partition("/")
    return f"{frame_path(prefix, int(head[len('frame'):]))}/{leaf}"


def local_frame_pose(frames, i: int) -> tuple[tuple[float, float, float, float], tuple[float, float, float]]:
    """(wxyz, position) of DH frame ``i`` in frame ``i - 1``: A_i = (T_0^{i-1})^-1 T_0^i; ``frames`` is
    robots.fk's ``(N + 1, 4, 4)`` (or its nested lists), i = 1..N.

    >>> T = robots.fk(robots.load("planar2r"), [0.0, math.pi / 2])
    >>> wxyz, p = local_frame_pose(T, 2)          # link 2 (0.8 m) turned by q2 = 90 deg
    >>> [round(x, 6) + 0.0 for x in p], [round(float(x), 6) + 0.0 for x in wxyz]
    ([0.0, 0.8, 0.0], [0.707107, 0.0, 0.0, 0.707107])
    """
    (a0, a1, a2, a3), (b0, b1, b2, b3), (c0, c1, c2, c3) = (list(r) for r in frames[i - 1][:3])
    (e0, e1, e2, e3), (f0, f1, f2, f3), (g0, g1, g2, g3) = (list(r) for r in frames[i][:3])
    # R_{i-1}^T R_i and R_{i-1}^T (p_i - p_{i-1}), written out (a slider update poses a frame in ~3 us)
    R = ((a0 * e0 + b0 * f0 + c0 * g0, a0 * e1 + b0 * f1 + c0 * g1, a0 * e2 + b0 * f2 + c0 * g2),
         (a1 * e0 + b1 * f0 + c1 * g0, a1 * e1 + b1 * f1 + c1 * g1, a1 * e2 + b1 * f2 + c1 * g2),
         (a2 * e0 + b2 * f0 + c2 * g0, a2 * e1 + b2 * f1 + c2 * g1, a2 * e2 + b2 * f2 + c2 * g2))
    dx, dy, dz = e3 - a3, f3 - b3, g3 - c3
    return quat_wxyz(R), (float(a0 * dx + b0 * dy + c0 * dz), float(a1 * dx + b1 * dy + c1 * dz),
                          float(a2 * dx + b2 * dy + c2 * dz))


def _segment_pose(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, tuple[float, ...], float]:
    """Midpoint, orientation (z -> p1 - p0) and length of a cylinder from p0 to p1."""
    v = p1 - p0
    length = float(np.linalg.norm(v))
    if length < 1e-12:
        return p0, (1.0, 0.0, 0.0, 0.0), 0.0
    z = v / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return (p0 + p1) / 2.0, quat_wxyz(np.column_stack([x, y, z])), length


@dataclass
class RobotScene:
    """Handles of one robot's scene tree in one tab (see the module docstring)."""

    arm: robots.Robot
    root: object
    frames: list
    """N + 1 frame nodes (index = DH frame); each shows its own axes while the frames overlay is on."""
    labels: list
    parts: list[list]
    """Per frame: the mesh/primitive handles attached to it."""
    base_colors: dict[int, tuple[int, int, int]]
    """id(handle) -> its own colour (restored by clear_highlight)."""
    z_lines: list
    """Per frame 0..N-1: a long line along z_i, hidden unless a singularity is explained (None until
    first shown)."""
    dh_overlays: list[list]
    """Per DH row i = 1..N (index i - 1): [d segment, a segment, its labels] (empty until first shown)."""
    uses_meshes: bool
    highlighted: set[int] = field(default_factory=set)
    frame_visible: bool = True
    label_visible: bool = True
    mesh_visible: bool = True
    scene: object = None
    """The viser scene the tree is in (client.scene): the lazily made nodes go there."""
    prefix: str = ""
    """The tree's root path."""
    labels_drawn: bool = True
    """False while the frame labels wait for the page (``build_robot_scene(with_labels=False)``)."""
    _sent: list = field(default_factory=list)
    """The key of the last pose sent per frame (its joint variable), to skip unchanged frames."""

    def __post_init__(self) -> None:
        self._sent = [None] * len(self.frames)

    def set_frames(self, T) -> None:
        """Pose all N moving frame nodes from T, (N + 1, 4, 4) from robots.fk (or nested lists): the
        static export's path; a tab's updates send only the frames that moved (:meth:`set_frame_poses`)."""
        self.set_frame_poses([object()] * (len(self.frames) - 1), lambda i: local_frame_pose(T, i))

    def set_frame_poses(self, keys, pose_of) -> None:
        """Pose frames 1..N: ``keys`` per frame (:func:`frame_keys`), ``pose_of(i)`` -> (wxyz,
        position) of A_i, asked only for a frame whose key differs from the one last sent (a
        presenter's ``Pose`` computes them once for every follower)."""
        frames, sent = self.frames, self._sent
        for i, key in enumerate(keys, start=1):
            if sent[i] != key:
                sent[i] = key
                set_node_pose(frames[i], *pose_of(i))

    def redraw_labels(self, scene) -> None:
        """Send the tree's labels ({i} and the DH parameters) again, or draw the frame labels for the
        first time if the tree was built without them.  viser 1.1's page drops the 3D labels that
        reach it while it is still starting (its label manager is not mounted yet: every frame label
        was missing after a fast connect); the session calls this once the page reports that it has
        loaded (``Session.tab_shown``)."""
        if not self.labels_drawn:
            self.labels = frame_labels(scene, self.arm, self.prefix, visible=self.label_visible)
            self.labels_drawn = True
        else:
            self.labels = [redrawn_label(scene, h) for h in self.labels]
        # the DH overlays made so far (one made later reaches a page that has loaded)
        self.dh_overlays = [[redrawn_label(scene, h) if is_label(h) else h for h in group] for group in self.dh_overlays]

    def remove(self) -> None:
        """Remove the whole tree from the tab's scene (children go with the root)."""
        self.root.remove()

    def set_overlays(self, *, frames: bool | None = None, labels: bool | None = None,
                     meshes: bool | None = None, dh_row: int | None | bool = False) -> None:
        """Toggle groups of nodes; ``dh_row`` = 1..N shows that row's d/a segments, None hides them
        (False: leave as is)."""
        if frames is not None:
            self.frame_visible = frames
            for h in self.frames:
                h.show_axes = frames
        if labels is not None:
            self.label_visible = labels
            for h in self.labels:
                h.visible = labels
        if meshes is not None:
            self.mesh_visible = meshes
            for group in self.parts:
                for h in group:
                    h.visible = meshes
        if dh_row is not False:
            if isinstance(dh_row, int) and 1 <= dh_row <= len(self.dh_overlays) and not self.dh_overlays[dh_row - 1]:
                self.dh_overlays[dh_row - 1] = _add_dh_row(self.scene, self.arm, self.prefix, dh_row)
            for i, group in enumerate(self.dh_overlays, start=1):
                for h in group:
                    h.visible = dh_row == i

    def highlight(self, links, color: tuple[int, int, int]) -> None:
        """Colour the bodies attached to the given DH frames (1..N; 0 is the base)."""
        for i in links:
            if not 0 <= i < len(self.parts):
                raise ValueError(f"{self.arm.name}: no link {i} (0..{len(self.parts) - 1})")
            for h in self.parts[i]:
                h.color = color
            self.highlighted.add(i)

    def show_z_lines(self, indices) -> None:
        """Show the long lines along z_j for the given frames j (0..N-1), hide the others."""
        wanted = set(indices)
        for j in wanted:
            if 0 <= j < len(self.z_lines) and self.z_lines[j] is None:
                self.z_lines[j] = _add_z_line(self.scene, self.arm, self.prefix, j)
        for j, h in enumerate(self.z_lines):
            if h is not None:
                h.visible = j in wanted

    def clear_highlight(self) -> None:
        for i in self.highlighted:
            for h in self.parts[i]:
                h.color = self.base_colors[id(h)]
        self.highlighted.clear()
        for h in self.z_lines:
            if h is not None:
                h.visible = False


def world_rotation(arm: robots.Robot) -> np.ndarray:
    """(3, 3) R_world_0: how DH frame 0 is turned in the 3D view so that the robot's gravity points down.

    The view's "down" is -z.  A planar arm moving in a vertical x0-y0 plane (gravity along -y0, as in
    Spong's 2R) is stood up: y0 becomes the view's z.  Identity when gravity is already along -z0 or
    the robot has none.

    >>> import robots
    >>> world_rotation(robots.load("planar2r")).round(6).tolist()
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    >>> bool(np.allclose(world_rotation(robots.load("ur5")), np.eye(3)))
    True

    Computed once per robot and shared (read-only): every view of every tab asks for it.
    """
    return _world_rotation(arm)


@lru_cache(maxsize=64)
def _world_rotation(arm: robots.Robot) -> np.ndarray:
    R = _gravity_down(arm)
    R.flags.writeable = False
    return R


def _gravity_down(arm: robots.Robot) -> np.ndarray:
    g = np.zeros(3) if arm.gravity is None else np.asarray(arm.gravity, dtype=float)
    norm = float(np.linalg.norm(g))
    if norm == 0.0:
        return np.eye(3)
    g = g / norm
    down = np.array([0.0, 0.0, -1.0])
    axis = np.cross(g, down)
    s, c = float(np.linalg.norm(axis)), float(g @ down)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = axis / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def build_robot_scene(scene, arm: robots.Robot, prefix: str, *, with_labels: bool = True) -> RobotScene:
    """Add the whole tree for ``arm`` under ``prefix`` to a viser scene (client.scene), once.
    ``with_labels=False``: without the frame labels {i}, drawn later by :meth:`RobotScene.redraw_labels`
    (a tab whose page has not loaded yet would drop them: see there)."""
    T0 = robots.fk(arm, arm.home)
    L = reach(arm)
    axes_length = 0.12 * L
    axes_radius = axes_length / 22.0
    r = arm.visual.link_radius if arm.visual.urdf is None else 0.03
    root = scene.add_frame(prefix, show_axes=False, wxyz=quat_wxyz(world_rotation(arm)))
    frames, labels, parts = [], [], []
    base_colors: dict[int, tuple[int, int, int]] = {}
    N = len(arm.dh)
    for i in range(N + 1):
        path = frame_path(prefix, i)
        wxyz, position = (quat_wxyz(T0[0]), tuple(T0[0][:3, 3])) if i == 0 else local_frame_pose(T0, i)
        frames.append(scene.add_frame(path, axes_length=axes_length, axes_radius=axes_radius,
                                      origin_radius=axes_radius * 1.6, wxyz=wxyz, position=position))
        parts.append([])
    if with_labels:
        labels = frame_labels(scene, arm, prefix)

    mesh_parts = mesh_arrays(arm)
    if mesh_parts:
        handles = add_shared_meshes(scene, [(f"{frame_path(prefix, frame_index)}/{name}", vertices, faces, {"color": color})
                                            for frame_index, name, vertices, faces, color in mesh_parts])
        for h, (frame_index, *_rest, color) in zip(handles, mesh_parts):
            parts[frame_index].append(h)
            base_colors[id(h)] = color
    else:
        _add_primitives(scene, arm, prefix, r, parts, base_colors)

    return RobotScene(arm, root, frames, labels, parts, base_colors, z_lines=[None] * N,
                      dh_overlays=[[] for _ in range(N)], uses_meshes=bool(mesh_parts), scene=scene, prefix=prefix,
                      labels_drawn=with_labels)


def frame_labels(scene, arm: robots.Robot, prefix: str, *, visible: bool = True) -> list:
    """The labels "{i}" of frames 0..N of the tree at ``prefix``, one beside each origin."""
    axes_length = 0.12 * reach(arm)
    labels = []
    for i in range(len(arm.dh) + 1):
        # Odd and even frames put their label on opposite sides of the origin: consecutive frames
        # that sit close together (the UR5's {4} and {5}) keep readable labels.
        side = 1.0 if i % 2 == 0 else -1.0
        labels.append(scene.add_label(f"{frame_path(prefix, i)}/label", "{" + str(i) + "}",
                                      position=(side * axes_length * 0.15, side * axes_length * 0.15, axes_length * 0.3),
                                      anchor="bottom-left" if side > 0 else "bottom-right", font_screen_scale=0.9,
                                      visible=visible))
    return labels


def _add_z_line(scene, arm: robots.Robot, prefix: str, j: int):
    """The long line along z_j (frame j = 0..N-1) of the tree at ``prefix``, hidden."""
    L = reach(arm)
    return scene.add_line_segments(f"{frame_path(prefix, j)}/zaxis", np.array([[[0.0, 0.0, -0.8 * L], [0.0, 0.0, 0.8 * L]]]),
                                   AXIS_LINE_COLOR, thickness=3.0, thickness_units="screen", visible=False)


def _add_dh_row(scene, arm: robots.Robot, prefix: str, i: int) -> list:
    """DH row i's overlay (1..N): d_i along z_{i-1}, a_i along x_i and their labels, hidden."""
    row = arm.dh[i - 1]
    seg_d = scene.add_line_segments(f"{frame_path(prefix, i - 1)}/dh_d", np.array([[[0, 0, 0], [0, 0, row.d]]], dtype=float),
                                    D_COLOR, thickness=5.0, thickness_units="screen", visible=False)
    seg_a = scene.add_line_segments(f"{frame_path(prefix, i)}/dh_a", np.array([[[-row.a, 0, 0], [0, 0, 0]]], dtype=float),
                                    A_COLOR, thickness=5.0, thickness_units="screen", visible=False)
    group = [seg_d, seg_a]
    for name, text, position, anchor in dh_row_labels(arm, i):
        group.append(scene.add_label(_under_frame(prefix, name), text, position=position, anchor=anchor, visible=False))
    return group


_SUBSCRIPT = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")


def dh_row_labels(arm: robots.Robot, i: int) -> list[tuple[str, str, tuple[float, float, float], str]]:
    """The 3D labels of DH row ``i`` (1..N) as ``(name, text, position, anchor)``; name is
    ``"frame<k>/<leaf>"``: the label is a child of DH frame k (its path: ``frame_path(prefix, k)``).

    d_i is labelled at the middle of its segment on z_{i-1} (in frame i-1), a_i at the middle of its
    segment on x_i (in frame i).  A parameter that is 0 has no segment to label: its value joins the
    other label ("d₁ = 0.0892 m · a₁ = 0"), so no third label crowds the frame labels {i-1} and {i}
    there.  A d label extends away from frame i-1's label (frames alternate sides, see
    :func:`build_robot_scene`).

    >>> [t for _, t, _, _ in dh_row_labels(robots.load("ur5"), 1)]
    ['d₁ = 0.08916 m · a₁ = 0']
    >>> [t for _, t, _, _ in dh_row_labels(robots.load("ur5"), 2)]
    ['a₂ = −0.425 m · d₂ = 0']
    """
    row = arm.dh[i - 1]
    sub = str(i).translate(_SUBSCRIPT)
    prismatic = row.joint == "P"
    d_text = f"d{sub} = {_signed(row.d)} m" + (f" + q{_joint_number(arm, i)}" if prismatic else "")
    a_text = f"a{sub} = {_signed(row.a)} m"
    d_zero, a_zero = abs(row.d) < 1e-9 and not prismatic, abs(row.a) < 1e-9
    away = "center-right" if (i - 1) % 2 == 0 else "center-left"   # frame i-1's label is on the other side
    d_label = (f"frame{i - 1}/dh_d_label", d_text, (0.0, 0.0, row.d / 2.0), away)
    a_label = (f"frame{i}/dh_a_label", a_text, (-row.a / 2.0, 0.0, 0.0), "top-center")
    if d_zero and a_zero:
        return [(f"frame{i - 1}/dh_d_label", f"d{sub} = 0 · a{sub} = 0", (0.0, 0.0, 0.0),
                 "top-right" if (i - 1) % 2 == 0 else "top-left")]
    if a_zero:
        return [(d_label[0], f"{d_text} · a{sub} = 0", d_label[2], d_label[3])]
    if d_zero:
        return [(a_label[0], f"{a_text} · d{sub} = 0", a_label[2], a_label[3])]
    return [d_label, a_label]


def _signed(x: float) -> str:
    """A length for a label: 4 significant digits, a real minus sign, no "-0"."""
    return f"{0.0 if abs(x) < 1e-12 else x:.4g}".replace("-", "−")


def _joint_number(arm: robots.Robot, row_index: int) -> int:
    return arm.joint_rows.index(row_index - 1) + 1


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def _add_primitives(scene, arm, prefix, r, parts, base_colors) -> None:
    """Joint cylinders along z_{i-1} (on frame i-1) and links from o_{i-1} to o_i (on frame i)."""
    for i, row in enumerate(arm.dh, start=1):
        # Joint i: a cylinder along z_{i-1} at o_{i-1}, or a rail for a prismatic joint.
        if row.joint == "R":
            h = scene.add_cylinder(f"{frame_path(prefix, i - 1)}/joint{i}", radius=1.5 * r, height=4.0 * r,
                                   color=JOINT_COLOR)
            parts[i - 1].append(h)
            base_colors[id(h)] = JOINT_COLOR
        elif row.joint == "P":
            top = row.d + (row.limits[1] if row.limits else 0.0)
            h = scene.add_cylinder(f"{frame_path(prefix, i - 1)}/rail{i}", radius=0.6 * r, height=max(abs(top), 1e-3),
                                   color=JOINT_COLOR, position=(0.0, 0.0, top / 2.0), opacity=0.6)
            parts[i - 1].append(h)
            base_colors[id(h)] = JOINT_COLOR
        # Link i, in frame-i coordinates (constant for revolute and fixed rows):
        # o_{i-1} = Rx(-alpha) (-a, 0, -d),  the foot of the common normal = (-a, 0, 0).
        ca, sa = math.cos(row.alpha), math.sin(row.alpha)
        o_prev = np.array([-row.a, -row.d * sa, -row.d * ca])
        foot = np.array([-row.a, 0.0, 0.0])
        origin = np.zeros(3)
        segments = [(foot, origin)] if row.joint == "P" else [(o_prev, foot), (foot, origin)]
        for k, (p0, p1) in enumerate(segments):
            mid, wxyz, length = _segment_pose(p0, p1)
            if length < 1e-6:
                continue
            h = scene.add_cylinder(f"{frame_path(prefix, i)}/link{i}_{k}", radius=r, height=length, color=LINK_COLOR,
                                   wxyz=wxyz, position=mid)
            parts[i].append(h)
            base_colors[id(h)] = LINK_COLOR
    # The tool: a small sphere at the last frame.
    N = len(arm.dh)
    h = scene.add_icosphere(f"{frame_path(prefix, N)}/tool", radius=1.2 * r, color=(220, 80, 60))
    parts[N].append(h)
    base_colors[id(h)] = (220, 80, 60)


def camera_pose(arm: robots.Robot, *, upper: bool = False) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(position, look_at) that shows the whole arm at home from the front-right, above.

    The arm sits in the middle of the 3D view (the notebook and the controls are docked beside the
    canvas, not over it); ``upper``: in its upper part (a phone, whose bottom sheet covers the lower
    part while it is open)."""
    P = robots.fk(arm, arm.home)[:, :3, 3] @ world_rotation(arm).T
    lo, hi = P.min(axis=0), P.max(axis=0)
    centre = (lo + hi) / 2.0
    extent = max(float(np.linalg.norm(hi - lo)) / 2.0, 0.35 * reach(arm), 0.25)
    direction = np.array([0.45, -0.8, 0.5])
    direction /= np.linalg.norm(direction)
    distance = 3.4 * extent
    look_at = centre - (np.array([0.0, 0.0, 1.1 * extent]) if upper else 0.0)
    if upper:
        distance *= 1.5  # a phone's narrow view: step back so the whole arm fits across
    position = look_at + distance * direction
    return tuple(float(x) for x in position), tuple(float(x) for x in look_at)  # type: ignore[return-value]


def frame_camera(client, arm: robots.Robot, *, upper: bool = False) -> None:
    """Point a tab's camera at the whole arm (after a robot switch); ``upper``: see :func:`camera_pose`."""
    position, look_at = camera_pose(arm, upper=upper)
    try:
        client.camera.position = position
        client.camera.look_at = look_at
    except Exception:  # noqa: BLE001 - cosmetic only
        log.debug("camera setup failed", exc_info=True)
