"""The arm's URDF (real geometry and meshes), tied to its DH frames.

The app moves the DH frames; each visual mesh is rigidly attached to one of them with a constant
offset, so drawing the real UR5 needs only the poses that :func:`robots.fk` already computes:

    T_0_mesh(q) = T_0_i(q) @ T_frame_mesh        (i = the part's ``frame_index``)

:func:`urdf_frames` is the URDF's own forward kinematics (joint origins and axes, walked from
the robot's ``visual.base_link``, which is DH frame 0); ``tests/test_urdf.py`` checks that its
``tool_link`` pose equals the DH frame ``T_0_n`` and that every offset is the same at any q.

yourdfpy and trimesh are imported inside the functions (``import robots`` stays light).
The URDF joint angles are taken equal to the DH joint variables (true for the UR5 files here).

>>> import robots, robots.urdf
>>> arm = robots.load("ur5")
>>> T = robots.urdf.urdf_frames(arm, arm.home)
>>> bool(abs(T["tool0"] - robots.fk(arm, arm.home)[-1]).max() < 1e-9)
True
>>> parts = robots.urdf.visual_meshes(arm)
>>> sorted({p.frame_index for p in parts})
[0, 1, 2, 3, 4, 5, 6]
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from .kinematics import fk, rigid_inverse
from .model import Robot

if TYPE_CHECKING:  # pragma: no cover
    import trimesh
    import yourdfpy

__all__ = ["MeshPart", "frame_of_link", "load_urdf", "urdf_frames", "visual_meshes"]


@dataclass(frozen=True, eq=False)
class MeshPart:
    """One visual mesh of the arm, rigidly attached to a DH frame."""

    frame_index: int
    """The DH frame i (0..len(dh)) the mesh moves with."""
    name: str
    """Unique name, "<urdf link>/<mesh node>", usable as a scene-node name."""
    mesh: "trimesh.Trimesh"
    """The mesh, in its own coordinates (scale and the file's node transform already applied),
    with the colours/material read from the file."""
    T_frame_mesh: np.ndarray
    """(4, 4) float, rigid: pose of the mesh in DH frame ``frame_index`` (constant in q)."""
    link: str = ""
    """The URDF link the mesh belongs to."""

    @property
    def color(self) -> tuple[int, int, int, int] | None:
        """RGBA 0-255 of the mesh's material or first face colour (None if the file has none)."""
        visual = self.mesh.visual
        material = getattr(visual, "material", None)
        rgba = getattr(material, "baseColorFactor", None)
        if rgba is None:
            rgba = getattr(material, "diffuse", None)
        if rgba is None and getattr(visual, "kind", None) in ("face", "vertex"):
            colors = visual.face_colors if visual.kind == "face" else visual.vertex_colors
            rgba = colors[0] if len(colors) else None
        return None if rgba is None else tuple(int(c) for c in np.asarray(rgba).ravel()[:4])  # type: ignore[return-value]


def _urdf_path(arm: Robot) -> Path:
    if arm.visual.urdf is None:
        raise ValueError(f"{arm.name}: the robot file names no URDF ([visual] urdf = ...)")
    return Path(arm.visual.urdf)


def _mesh_file(urdf_path: Path, fname: str) -> str:
    """Resolve a mesh file name of the URDF: relative names are beside the URDF."""
    if fname.startswith("file://"):
        fname = fname[len("file://"):]
    path = Path(fname)
    return str(path if path.is_absolute() else (urdf_path.parent / path).resolve())


def load_urdf(arm: Robot, *, meshes: bool = False) -> "yourdfpy.URDF":
    """The arm's URDF parsed by yourdfpy (cached per robot).

    ``meshes=True`` also loads the meshes and builds yourdfpy's scene (what
    ``viser.extras.ViserUrdf`` wants); the default parses the kinematic tree only.
    Raises ``ValueError`` if the robot has no URDF.
    """
    return _load_urdf(arm, bool(meshes))


@lru_cache(maxsize=None)
def _load_urdf(arm: Robot, meshes: bool) -> "yourdfpy.URDF":
    import yourdfpy

    path = _urdf_path(arm)

    def filename_handler(fname: str) -> str:  # yourdfpy calls it with fname=...
        return _mesh_file(path, fname)

    return yourdfpy.URDF.load(str(path), filename_handler=filename_handler, load_meshes=meshes,
                              build_scene_graph=meshes, build_collision_scene_graph=False,
                              load_collision_meshes=False)


@dataclass(frozen=True)
class _Tree:
    """The URDF's kinematic tree, flattened once: links in parent-before-child order."""

    root: str
    order: tuple[str, ...]
    parent_joint: dict[str, Any]
    """child link -> yourdfpy Joint."""
    joint_index: dict[str, int]
    """URDF joint name -> index into the DH joint vector q."""


@lru_cache(maxsize=None)
def _tree(arm: Robot) -> _Tree:
    urdf = load_urdf(arm)
    parent_joint = {j.child: j for j in urdf.robot.joints}
    links = [link.name for link in urdf.robot.links]
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        raise ValueError(f"{arm.name}: the URDF must have exactly one root link, found {roots}")
    children: dict[str, list[str]] = {}
    for j in urdf.robot.joints:
        children.setdefault(j.parent, []).append(j.child)
    order, stack = [], [roots[0]]
    while stack:
        name = stack.pop()
        order.append(name)
        stack.extend(reversed(children.get(name, [])))
    names = {j.name for j in urdf.robot.joints}
    missing = [j for j in arm.visual.joint_map if j not in names]
    if missing:
        raise ValueError(f"{arm.name}: visual.joints names {missing} not in {_urdf_path(arm).name}")
    for name in (arm.visual.base_link, arm.visual.tool_link):
        if name and name not in order:
            raise ValueError(f"{arm.name}: link {name!r} is not in {_urdf_path(arm).name}")
    return _Tree(roots[0], tuple(order), parent_joint, {j: k for k, j in enumerate(arm.visual.joint_map)})


def _joint_motion(joint: Any, value: float) -> np.ndarray:
    """(4, 4) motion of a URDF joint at ``value`` (about/along its unit axis, in the joint frame)."""
    T = np.eye(4)
    if joint.type in ("revolute", "continuous"):
        x, y, z = np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis)
        c, s = math.cos(value), math.sin(value)
        C = 1.0 - c
        T[:3, :3] = [[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]]
    elif joint.type == "prismatic":
        T[:3, 3] = np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis) * value
    return T


def urdf_frames(arm: Robot, q: Sequence[float]) -> dict[str, np.ndarray]:
    """Pose of every URDF link relative to ``arm.visual.base_link`` (DH frame 0): name -> (4, 4) float.

    ``q`` is the DH joint vector (radians/metres); joint k drives URDF joint ``visual.joints[k]``,
    every other movable URDF joint stays at 0.
    """
    q = [float(x) for x in q]
    if len(q) != arm.n:
        raise ValueError(f"{arm.name}: expected {arm.n} joint values, got {len(q)}")
    tree = _tree(arm)
    world: dict[str, np.ndarray] = {tree.root: np.eye(4)}
    for name in tree.order[1:]:
        joint = tree.parent_joint[name]
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
        k = tree.joint_index.get(joint.name)
        T = world[joint.parent] @ origin
        if k is not None:
            T = T @ _joint_motion(joint, q[k])
        world[name] = T
    base = arm.visual.base_link or tree.root
    T_base_world = rigid_inverse(world[base])
    return {name: T_base_world @ T for name, T in world.items()}


def frame_of_link(arm: Robot, link: str) -> int:
    """Index i of the DH frame that URDF ``link`` moves with: the frame of the last DH joint
    between the root and the link (0 if none moves it)."""
    tree = _tree(arm)
    index = 0
    name = link
    while name in tree.parent_joint:
        joint = tree.parent_joint[name]
        k = tree.joint_index.get(joint.name)
        if k is not None:
            index = arm.joint_rows[k] + 1
            break
        name = joint.parent
    return index


def visual_meshes(arm: Robot) -> tuple[MeshPart, ...]:
    """Every visual mesh of the URDF as a :class:`MeshPart` on its DH frame (loaded once, cached).

    The offsets are computed at the home configuration; they are the same at every q.  The parts
    are shared by every caller: treat the meshes as read-only.
    """
    with _LOCK:  # two browser tabs connecting at once still load the files once
        return _visual_meshes(arm)


_LOCK = threading.Lock()


@lru_cache(maxsize=None)
def _visual_meshes(arm: Robot) -> tuple[MeshPart, ...]:
    import trimesh

    urdf = load_urdf(arm)
    path = _urdf_path(arm)
    links = urdf_frames(arm, arm.home)
    frames = fk(arm, arm.home)
    parts: list[MeshPart] = []
    for link in urdf.robot.links:
        i = frame_of_link(arm, link.name)
        T_frame_link = rigid_inverse(frames[i]) @ links[link.name]
        for v, visual in enumerate(link.visuals):
            geometry = visual.geometry
            if geometry is None or geometry.mesh is None:
                continue  # boxes/cylinders/spheres: the UR5 has none; the app draws DH primitives instead
            origin = np.eye(4) if visual.origin is None else np.asarray(visual.origin, dtype=float)
            scene = trimesh.load(_mesh_file(path, geometry.mesh.filename), force="scene")
            scale = geometry.mesh.scale
            for node in scene.graph.nodes_geometry:
                T_file_node, geom_name = scene.graph[node]
                mesh = scene.geometry[geom_name].copy()
                mesh.apply_transform(T_file_node)
                if scale is not None:
                    mesh.apply_scale(np.broadcast_to(np.asarray(scale, dtype=float), (3,)))
                tag = f"{link.name}/{node}" if len(link.visuals) == 1 else f"{link.name}/{v}/{node}"
                T = T_frame_link @ origin
                T.setflags(write=False)
                parts.append(MeshPart(i, tag, mesh, T, link.name))
    return tuple(parts)

