"""World poses of the app's nested DH frames from the messages a client received, composed as the
browser's scene graph does (``app.scene``: DH frame i is a child of frame i-1 and carries A_i).

Tests compare them with ``robots.fk`` (an independent reference), never with the app's own math.

>>> import numpy as np
>>> T = world_frames([((0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)), ((1.0, 0.0, 0.0), (np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4))),
...                   ((1.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0))])
>>> [round(float(x), 6) + 0.0 for x in T[2][:3, 3]]      # 1 along x, turned 90 deg, then 1 along the new x
[1.0, 1.0, 0.0]
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np


def rotation(wxyz: Sequence[float]) -> np.ndarray:
    """(3, 3) rotation of a (w, x, y, z) quaternion (normalised first)."""
    w, x, y, z = np.asarray(wxyz, dtype=float) / np.linalg.norm(wxyz)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def world_frames(local_poses: Iterable[tuple[Sequence[float], Sequence[float]]]) -> list[np.ndarray]:
    """(4, 4) pose of each frame in the robot's root: ``local_poses`` = (position, wxyz) of frame 0
    in the root, then of frame i in frame i-1."""
    out, T = [], np.eye(4)
    for position, wxyz in local_poses:
        A = np.eye(4)
        A[:3, :3] = rotation(wxyz)
        A[:3, 3] = position
        T = T @ A
        out.append(T)
    return out


def frame_path(prefix: str, i: int) -> str:
    """The app's scene path of DH frame i (written out here, not imported: the test checks the app)."""
    return prefix + "".join(f"/frame{k}" for k in range(i + 1))


def last_pose(messages: Iterable[dict], name: str) -> tuple[np.ndarray, np.ndarray]:
    """(position, wxyz) of node ``name`` after ``messages``: its last Set*Message of each, viser's
    default (the identity) where none came (viser sends no pose equal to the default)."""
    position, wxyz = np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])
    for m in messages:
        if m.get("name") != name:
            continue
        if m["type"] == "SetPositionMessage":
            position = np.array(m["position"], dtype=float)
        elif m["type"] == "SetOrientationMessage":
            wxyz = np.array(m["wxyz"], dtype=float)
    return position, wxyz


def received_world_frames(messages: Sequence[dict], prefix: str, n: int) -> list[np.ndarray]:
    """Frames 0..n of the robot at ``prefix`` (e.g. ``/robots/ur5``) in its root, as received."""
    messages = list(messages)
    return world_frames(last_pose(messages, frame_path(prefix, i)) for i in range(n + 1))


def received_labels(messages: Sequence[dict], *, first_anchors: bool = False) -> dict[str, dict]:
    """The 3D labels a client shows after ``messages``: name -> {"text", "anchor", "font_scale",
    "point"} (world point, composed over every ancestor's received pose, as the browser's scene graph
    does), for the labels that exist and are visible with all their ancestors; ``first_anchors``:
    also "first_anchor", the anchor each label was created with."""
    created: dict[str, str] = {}              # node name -> its creation message type
    labels: dict[str, dict] = {}
    visible: dict[str, bool] = {}
    messages = list(messages)
    for m in messages:
        kind, name = m["type"], m.get("name")
        if kind.endswith("Message") and "props" in m and name is not None:
            created[name] = kind
            visible[name] = True
            if kind == "LabelMessage":
                props = m["props"]
                labels[name] = {"text": props["text"], "anchor": props["anchor"], "first_anchor": props["anchor"],
                                "font_scale": float(props["font_screen_scale"]), "mode": props["font_size_mode"]}
        elif kind == "RemoveSceneNodeMessage":
            for gone in [n for n in created if n == name or n.startswith(name + "/")]:
                created.pop(gone)
                labels.pop(gone, None)
        elif kind == "SetSceneNodeVisibilityMessage":
            visible[name] = bool(m["visible"])
        elif kind == "SceneNodeUpdateMessage" and name in labels:
            updates = m["updates"]
            if "anchor" in updates:
                labels[name]["anchor"] = updates["anchor"]
            if "text" in updates:
                labels[name]["text"] = updates["text"]
    out = {}
    for name, label in labels.items():
        parts = name.split("/")
        chain = ["/".join(parts[:k]) for k in range(2, len(parts) + 1)]   # "/a", "/a/b", ..., name
        if label["mode"] != "screen" or not all(visible.get(p, True) for p in chain):
            continue
        T = np.eye(4)
        for path in chain:
            position, wxyz = last_pose(messages, path)
            A = np.eye(4)
            A[:3, :3] = rotation(wxyz)
            A[:3, 3] = position
            T = T @ A
        if not first_anchors:
            label = {k: v for k, v in label.items() if k != "first_anchor"}
        out[name] = {**label, "point": T[:3, 3]}
    return out
