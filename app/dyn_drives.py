"""The three 2R drive configurations (Spong, Hutchinson & Vidyasagar, Sec. 7.4): data, geometry, 3D drawing.

Each configuration is plain data: its D(q) and V(q) as the text an instructor would type (parsed by
``robots.expr.parse`` and derived by ``robots.dynamics.euler_lagrange`` through
:func:`app.dyn_model.instructor_model`), default parameter values, what it buys, and its geometry
in the vertical plane (x right, z up, gravity -z; angles measured from the horizontal).

* direct drive: relative angles (q2 is the elbow angle), a motor at each joint, the elbow motor
  carried by link 1;
* remotely driven: absolute angles (q2 is link 2's angle from the horizontal), both motors at the
  base, the elbow driven by a belt; d12 depends on q2 - q1 and the Coriolis terms vanish;
* five-bar parallelogram: absolute angles, both motors at the base, a closed chain of four links;
  D(q) is constant and diagonal when m3 lc3 l2 = m4 lc4 l1 (the defaults satisfy it).

A pose of the planar 2R (relative angles q1, q2) is the same physical pose as the absolute angles
(q1, q1 + q2): :func:`from_relative` converts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["DRIVES", "Drive", "from_relative", "geometry", "DriveScene", "build_drive_scene"]


@dataclass(frozen=True)
class Drive:
    """One drive configuration of a 2R arm."""

    key: str
    title: str
    angles: str
    """"relative" (q2 measured from link 1) or "absolute" (q2 from the horizontal)."""
    D: str
    """D(q) as typed text ([[d11, d12], [d21, d22]])."""
    V: str
    values: str
    """Default parameter values as "name = value, ..." text (SI units)."""
    buys: str
    """What the configuration buys, in words (markdown)."""
    motors: str
    """Where the motors sit."""


_D_DIRECT = ("[[m1*lc1^2 + m2*(l1^2 + lc2^2 + 2*l1*lc2*cos(q2)) + I1 + I2, m2*(lc2^2 + l1*lc2*cos(q2)) + I2],"
             " [m2*(lc2^2 + l1*lc2*cos(q2)) + I2, m2*lc2^2 + I2]]")
_D_REMOTE = "[[m1*lc1^2 + m2*l1^2 + I1, m2*l1*lc2*cos(q2 - q1)], [m2*l1*lc2*cos(q2 - q1), m2*lc2^2 + I2]]"
_D_FIVEBAR = ("[[m1*lc1^2 + m3*lc3^2 + m4*l1^2 + I1 + I3, (m3*l2*lc3 - m4*l1*lc4)*cos(q2 - q1)],"
              " [(m3*l2*lc3 - m4*l1*lc4)*cos(q2 - q1), m2*lc2^2 + m3*l2^2 + m4*lc4^2 + I2 + I4]]")
_ARM = "l1 = 1.0, l2 = 0.8, lc1 = 0.5, lc2 = 0.4, m1 = 1.0, m2 = 0.8, I1 = 0.0833333, I2 = 0.0426667, g = 9.81"

DRIVES: tuple[Drive, ...] = (
    Drive(
        "direct", "Direct drive", "relative",
        _D_DIRECT, "g*((m1*lc1 + m2*l1)*sin(q1) + m2*lc2*sin(q1 + q2))", _ARM,
        "A motor sits at each joint and turns its link directly: no gears, belts or chains, so **low friction, "
        "no backlash and high stiffness**. The price: motor 2 rides on link 1 (its mass adds to what motor 1 "
        "must carry and hold against gravity), and D(q) is fully coupled: d12 = m2(lc2² + l1 lc2 cos q2) + I2, "
        "with Coriolis terms (c121 = c211 = −m2 l1 lc2 sin q2).",
        "motor 1 on the base at joint 1; motor 2 at the elbow, carried by link 1"),
    Drive(
        "remote", "Remotely driven", "absolute",
        _D_REMOTE, "g*((m1*lc1 + m2*l1)*sin(q1) + m2*lc2*sin(q2))", _ARM,
        "Both motors sit on the base; the elbow is driven by a belt or chain, so link 1 is light and q2 is "
        "link 2's **absolute** angle. Then d12 = m2 l1 lc2 cos(q2 − q1) and the **Coriolis terms vanish** "
        "(c121 = c211 = 0): only centrifugal terms in q̇1² and q̇2² remain — not all velocity terms, as is "
        "sometimes claimed.",
        "both motors on the base; a belt from the base pulley to the elbow pulley"),
    Drive(
        "fivebar", "Five-bar parallelogram", "absolute",
        _D_FIVEBAR,
        "g*((m1*lc1 + m3*lc3 + m4*l1)*sin(q1) + (m2*lc2 + m3*l2 - m4*lc4)*sin(q2))",
        "l1 = 0.8, l2 = 0.3, lc1 = 0.4, lc2 = 0.15, lc3 = 0.4, lc4 = 0.3, m1 = 1.0, m2 = 0.5, m3 = 1.0, m4 = 0.5, "
        "I1 = 0.0533333, I2 = 0.00375, I3 = 0.0533333, I4 = 0.03375, g = 9.81",
        "A **closed kinematic chain**: links 1-4 form a parallelogram, both motors on the base drive links 1 and 2. "
        "When **m3 lc3 l2 = m4 lc4 l1** (true for these values: 0.12 = 0.12) d12 = 0, D is constant and diagonal and "
        "C = 0: the equations **decouple**, τ1 depends on q1 only and τ2 on q2 only, so each joint can be "
        "controlled independently (still 2 DOF).",
        "both motors on the base (coaxial), driving links 1 and 2 of the parallelogram"),
)


def by_key(key: str) -> Drive:
    for d in DRIVES:
        if d.key == key:
            return d
    raise KeyError(f"no drive configuration {key!r}; choose one of {', '.join(d.key for d in DRIVES)}")


def from_relative(drive: Drive, q_rel) -> np.ndarray:
    """Planar 2R relative angles (q1, q2) -> this configuration's joint variables (same physical pose)."""
    q1, q2 = float(q_rel[0]), float(q_rel[1])
    return np.array([q1, q2]) if drive.angles == "relative" else np.array([q1, q1 + q2])


def _values(drive: Drive) -> dict[str, float]:
    from .dyn_model import parse_values  # noqa: PLC0415

    return parse_values(drive.values)


def geometry(drive: Drive, q) -> dict[str, Any]:
    """Points in the plane (x, z) of the configuration at its joint variables q.

    Returns {"links": [(p, p'), ...] (one per bar), "motors": [p, ...], "belt": [(p, p'), ...],
    "tool": p}.  The five-bar's links close: the end of link 3 is the joint on link 4.

    >>> g = geometry(by_key("fivebar"), [math.pi / 2, 0.0])
    >>> [tuple(round(float(c), 3) for c in p) for p in g["links"][2]]    # link 3 from A to P
    [(0.3, 0.0), (0.3, 0.8)]
    """
    v = _values(drive)
    q1, q2 = float(q[0]), float(q[1])
    u1 = np.array([math.cos(q1), math.sin(q1)])
    O = np.zeros(2)
    if drive.key == "direct":
        E = v["l1"] * u1
        T = E + v["l2"] * np.array([math.cos(q1 + q2), math.sin(q1 + q2)])
        return {"links": [(O, E), (E, T)], "motors": [O, E], "belt": [], "tool": T}
    u2 = np.array([math.cos(q2), math.sin(q2)])
    if drive.key == "remote":
        E = v["l1"] * u1
        T = E + v["l2"] * u2
        n = np.array([-u1[1], u1[0]]) * 0.05
        return {"links": [(O, E), (E, T)], "motors": [O, O], "belt": [(O + n, E + n), (O - n, E - n)], "tool": T}
    B = v["l1"] * u1                      # end of link 1: joint with link 4
    A = v["l2"] * u2                      # end of link 2 (the crank): joint with link 3
    P = A + v["l1"] * u1                  # = B + l2 u2: the far corner of the parallelogram
    T = B - 2 * v["lc4"] * u2             # link 4 runs from P through B to the tool point
    return {"links": [(O, B), (O, A), (A, P), (P, T)], "motors": [O, O], "belt": [], "tool": T}


# --------------------------------------------------------------------------- 3D (viser scene API)
_COLORS = ((70, 110, 200), (230, 140, 40), (90, 170, 90), (170, 80, 170))
_MOTOR = (40, 40, 40)


@dataclass
class DriveScene:
    """Scene handles of one configuration under ``/dynamics/drives/<key>``."""

    drive: Drive
    root: Any
    links: Any
    belt: Any
    motors: list
    label: Any
    motor_y: list
    """y of each motor (stacked motors on one axis sit one behind the other)."""
    offset: np.ndarray

    def set_pose(self, q) -> None:
        g = geometry(self.drive, q)
        self.links.points = _segments(g["links"])
        if self.belt is not None and g["belt"]:
            self.belt.points = _segments(g["belt"])
        for handle, p, y in zip(self.motors, g["motors"], self.motor_y):
            handle.position = _xz(p, y=y)


def _xz(p, y: float = 0.0) -> tuple[float, float, float]:
    return (float(p[0]), float(y), float(p[1]))


def _segments(pairs) -> np.ndarray:
    return np.array([[_xz(a), _xz(b)] for a, b in pairs], dtype=np.float32)


def build_drive_scene(scene, drive: Drive, prefix: str, position: tuple[float, float, float]) -> DriveScene:
    """Draw one configuration (hidden) under ``prefix``: bars as thick lines, motors as dark cylinders."""
    root = scene.add_frame(prefix, show_axes=False, position=position, visible=False)
    q0 = np.array([math.radians(45), math.radians(105)]) if drive.angles == "absolute" else np.radians([45, 60])
    g = geometry(drive, q0)
    colors = np.array([[c, c] for c in _COLORS[: len(g["links"])]], dtype=np.uint8)
    links = scene.add_line_segments(f"{prefix}/links", _segments(g["links"]), colors, thickness=0.05)
    belt = None
    if g["belt"]:
        belt = scene.add_line_segments(f"{prefix}/belt", _segments(g["belt"]), (30, 30, 30), thickness=0.008)
    motors, motor_y = [], []
    # A motor is a cylinder whose axis is the joint axis (y here, normal to the plane of motion).
    wxyz = (math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0)
    for k, p in enumerate(g["motors"]):
        stacked = sum(1 for prev in g["motors"][:k] if np.allclose(prev, p))
        motor_y.append(-0.06 - 0.09 * stacked)
        motors.append(scene.add_cylinder(f"{prefix}/motor{k + 1}", radius=0.07, height=0.08, color=_MOTOR,
                                         wxyz=wxyz, position=_xz(p, y=motor_y[-1])))
    label = scene.add_label(f"{prefix}/title", drive.title, position=(0.0, 0.0, -0.15))
    ds = DriveScene(drive, root, links, belt, motors, label, motor_y, np.array(position))
    ds.set_pose(q0)
    return ds
