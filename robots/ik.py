"""Numeric inverse kinematics: damped least squares on the geometric Jacobian.

One step (Spong, Hutchinson & Vidyasagar, Sec. 4.12; Wampler / Nakamura's damped inverse):

    e      = [p_target - p(q);  r]            r = the rotation vector of R_target R(q)^T (base frame)
    dq     = J^T (J J^T + lambda^2 I)^-1 e    J = rows of the geometric Jacobian [v; omega]

Near a singularity ``J J^T`` loses rank; the damping ``lambda`` keeps ``dq`` finite, which is
exactly what students should see: the joints that the singular direction needs move a lot
while the tool barely follows.  Pure function of its arguments; no hidden state.

>>> import numpy as np, robots
>>> from robots.ik import solve_ik
>>> arm = robots.load("ur5")
>>> q_goal = np.array([0.3, -1.2, 1.4, -1.6, -1.4, 0.5])
>>> T_goal = robots.fk(arm, q_goal)[-1]
>>> res = solve_ik(arm, arm.home, T_goal)
>>> res.converged, bool(np.allclose(robots.fk(arm, res.q)[-1], T_goal, atol=1e-6))
(True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Sequence

import numpy as np

from .kinematics import TASK_ROWS, fk, kinematics
from .model import Robot

__all__ = ["IKResult", "analytic", "branches", "closest", "pose_error", "solve_ik"]


@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`solve_ik`."""

    q: np.ndarray
    """(n,) float: the last iterate (radians / metres), inside the joint limits."""
    converged: bool
    """True when the error fell below the tolerances."""
    iterations: int
    """Number of damped least-squares steps taken."""
    error: float
    """Final error norm: position error (m) + orientation error (rad) on the task rows used."""


def pose_error(T: np.ndarray, T_target: np.ndarray) -> np.ndarray:
    """(6,) float: [p_target - p; rotation vector of R_target R^T], both in the base frame.

    >>> pose_error(np.eye(4), np.eye(4)).tolist()
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """
    T = np.asarray(T, dtype=float)
    T_target = np.asarray(T_target, dtype=float)
    e = np.empty(6)
    e[:3] = T_target[:3, 3] - T[:3, 3]
    e[3:] = _rotation_vector(T_target[:3, :3] @ T[:3, :3].T)
    return e


def solve_ik(
    arm: Robot,
    q0: Sequence[float],
    T_target: np.ndarray,
    *,
    rows: Sequence[str] | None = None,
    damping: float = 0.02,
    max_iterations: int = 100,
    tol_position: float = 1e-6,
    tol_rotation: float = 1e-6,
    max_step: float = 0.3,
) -> IKResult:
    """Move ``q0`` towards the tool pose ``T_target`` ((4, 4), base frame) by damped least squares.

    ``rows`` picks the task rows of [v; omega] to match (default: the robot's ``task_rows``, so a
    planar 2R matches only the tool position in its plane).  ``damping`` is lambda (m); each step
    is scaled so no joint moves more than ``max_step`` (rad or m); joints are clipped to their
    limits.  Returns the last iterate even when it did not converge (an unreachable target ends
    at the closest pose the iteration found), so a drag in the app always has an answer.

    >>> import numpy as np, robots
    >>> arm = robots.load("planar2r")
    >>> T = np.eye(4); T[:3, 3] = [1.2, 0.9, 0.0]
    >>> res = solve_ik(arm, arm.home, T)
    >>> res.converged, np.round(robots.fk(arm, res.q)[-1][:2, 3], 6).tolist()
    (True, [1.2, 0.9])
    """
    q = np.array([float(x) for x in q0])
    if q.shape != (arm.n,):
        raise ValueError(f"{arm.name}: expected {arm.n} joint values, got {q.shape}")
    T_target = np.asarray(T_target, dtype=float)
    if T_target.shape != (4, 4):
        raise ValueError(f"T_target must be (4, 4), got {T_target.shape}")
    names = tuple(rows) if rows is not None else tuple(arm.task_rows)
    idx = [TASK_ROWS.index(r) for r in names]
    pos_idx = [k for k, i in enumerate(idx) if i < 3]
    rot_idx = [k for k, i in enumerate(idx) if i >= 3]
    lo, hi, wrap = _limits(arm)
    lam2 = damping * damping
    eye = np.eye(len(idx))

    def descend(q: np.ndarray) -> IKResult:
        q = _into_limits(q, lo, hi, wrap)
        err = math.inf
        for it in range(max_iterations + 1):
            k = kinematics(arm, q)
            e = pose_error(k.frames[-1], T_target)[idx]
            ep = float(np.linalg.norm(e[pos_idx])) if pos_idx else 0.0
            er = float(np.linalg.norm(e[rot_idx])) if rot_idx else 0.0
            err = ep + er
            if ep <= tol_position and er <= tol_rotation:
                return IKResult(q, True, it, err)
            if it == max_iterations:
                break
            J = k.jacobian[idx, :]
            dq = J.T @ np.linalg.solve(J @ J.T + lam2 * eye, e)
            biggest = float(np.max(np.abs(dq)))
            if biggest > max_step:
                dq *= max_step / biggest
            q = _into_limits(q + dq, lo, hi, wrap)
        return IKResult(q, False, max_iterations, err)

    # A descent can stall beside a singularity (the planar 2R folded back on itself, with the
    # target on the far side): then it starts again from the mirrored pose and from zero, and takes
    # a try that converges.  Otherwise the first descent's end is returned (an unreachable target:
    # the closest pose found from q0, so a drag stays continuous).
    first = descend(q)
    if first.converged:
        return first
    for seed in (-q, np.zeros(arm.n)):
        res = descend(seed)
        if res.converged:
            return res
    return first


def _limits(arm: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Lower and upper limits, and which joints wrap: a revolute joint whose range is a full turn
    (or more) has no wall, so +180 deg continues at -180 deg instead of sticking there."""
    lo, hi, wrap = [], [], []
    for i in arm.joint_rows:
        lim = arm.dh[i].limits
        lo.append(-math.inf if lim is None else lim[0])
        hi.append(math.inf if lim is None else lim[1])
        wrap.append(arm.dh[i].joint == "R" and lim is not None and lim[1] - lim[0] >= 2 * math.pi - 1e-9)
    return np.array(lo), np.array(hi), np.array(wrap)


def _into_limits(q: np.ndarray, lo: np.ndarray, hi: np.ndarray, wrap: np.ndarray) -> np.ndarray:
    out = np.clip(q, lo, hi)
    outside = wrap & ((q < lo) | (q > hi))
    if outside.any():
        turn = 2 * math.pi
        out[outside] = q[outside] - turn * np.floor((q[outside] - lo[outside]) / turn)
    return out


def _rotation_vector(R: np.ndarray) -> np.ndarray:
    """Axis * angle of a rotation matrix (3, 3), stable near 0 and near pi."""
    cos = max(-1.0, min(1.0, (R[0, 0] + R[1, 1] + R[2, 2] - 1.0) / 2.0))
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    angle = math.acos(cos)
    if angle < 1e-9:
        return 0.5 * w
    if math.pi - angle < 1e-4:
        # R = 2 a a^T - I near pi: the axis from the largest diagonal entry.
        i = int(np.argmax(np.diag(R)))
        a = np.array(R[:, i] + np.eye(3)[i], dtype=float)
        a /= np.linalg.norm(a)
        if np.dot(a, w) < 0:
            a = -a
        return a * angle
    return w * (angle / (2.0 * math.sin(angle)))


# ---------------------------------------------------------------------------------------------
# Analytic inverse kinematics: every solution, for the arm families that have a closed form

_ANALYTIC_TOL = 1e-10   # |fk(q)[-1] - T| per entry that a returned solution must meet (the contract is 1e-9)
_SAME = 1e-7            # two solutions closer than this (rad or m, angles modulo 2 pi) are one
_EDGE = 1e-12           # |cos| up to 1 + this still counts as reachable (rounding), clamped to 1


def analytic(arm: Robot, T_target: np.ndarray) -> list[np.ndarray]:
    """Every inverse-kinematics solution of ``arm`` for the tool pose ``T_target`` ((4, 4), base frame).

    Returns a list of ``(n,)`` float joint vectors (radians / metres), one per distinct solution
    within the joint limits: revolute angles count modulo 2 pi, and each is given once, in
    (-pi, pi] when the limits allow it (else shifted by a whole turn into them).  Every returned
    ``q`` reproduces the pose: ``robots.fk(arm, q)[-1]`` equals ``T_target`` to 1e-9 per entry
    (each closed-form candidate is checked against the forward kinematics, and polished by a
    Newton step when rounding near a singularity leaves it short).  An unreachable pose gives
    ``[]``, never an exception.  A modified (Craig) table, or fixed rows at the base or the tool,
    are solved through the same closed forms (they do not change which joint values solve a
    pose).  The order is the order of the branches (shoulder, elbow,
    wrist); it carries no meaning.

    Families (recognised from the DH table, whatever the numbers):

    * planar 2R (``planar2r``): up to 2 (elbow up / down).  Its task rows are (vx, vy), so only
      the tool position in the plane is matched, as :func:`solve_ik` does; the orientation of a
      2R arm follows from q1 + q2 and is not a free choice.
    * UR-type 6R with three parallel axes 2, 3, 4 (``ur5``): up to 8, the standard UR closed form
      (shoulder left / right, wrist up / down, elbow up / down; Hawkins 2013).
    * SCARA R R P R (``scara``): up to 2 (the 2R pair in the plane; d3 from the height, q4 from
      the yaw; the tool axis must point straight down).
    * spherical-wrist 6R elbow arms (``puma560``, ``irb140``) and RRP arms with a spherical wrist
      (``stanford``): kinematic decoupling (Spong Sec. 5.3): the wrist centre p - d6 R k fixes
      joints 1-3 (up to 4 ways), then R_3^6 = (R_0^3)^T R fixes the wrist (2 ways): up to 8.

    Singular poses have infinitely many solutions; one representative of each family is returned:
    at a wrist singularity (q5 = 0 on the UR5, axes 4 and 6 in line on a spherical wrist) only the
    sum of the two aligned joints is determined, and the representative has q6 = 0 (UR5) or
    q4 = 0 (spherical wrist); with the wrist centre on axis 1, q1 = 0.  Any other arm raises
    ``ValueError`` (use :func:`solve_ik`, the numeric damped least squares).

    >>> import numpy as np, robots
    >>> arm = robots.load("ur5")
    >>> q = np.array([0.3, -1.2, 1.4, -1.6, -1.4, 0.5])
    >>> sols = analytic(arm, robots.fk(arm, q)[-1])
    >>> len(sols), any(np.allclose(s, q) for s in sols)
    (8, True)
    >>> all(np.allclose(robots.fk(arm, s)[-1], robots.fk(arm, q)[-1], atol=1e-9) for s in sols)
    True
    >>> far = np.eye(4); far[:3, 3] = [5.0, 0.0, 0.0]
    >>> analytic(arm, far)
    []
    >>> [np.round(np.degrees(s), 3).tolist() for s in analytic(robots.load("planar2r"), robots.fk(robots.load("planar2r"), np.radians([30, 60]))[-1])]
    [[30.0, 60.0], [82.659, -60.0]]
    """
    T = np.asarray(T_target, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"T_target must be (4, 4), got {T.shape}")
    core, T_base, T_tool = _core(arm)
    solver = _analytic_solver(core) if core is not None else None
    if solver is None:
        raise ValueError(f"{arm.name}: no closed-form inverse kinematics for this DH structure (analytic IK knows the "
                         "planar 2R, SCARA, UR-type arms and spherical-wrist arms); use robots.ik.solve_ik")
    if not np.all(np.isfinite(T)):
        return []
    with np.errstate(all="ignore"):
        candidates = solver(core, _rigid_inverse(T_base) @ T @ _rigid_inverse(T_tool))
    return _finish(arm, T, candidates)


@lru_cache(maxsize=None)
def _core(arm: Robot) -> tuple[Robot | None, np.ndarray, np.ndarray]:
    """The arm as a standard table without fixed rows at its ends, and the constant transforms of
    those rows (base, tool): a modified table (Craig) or a fixed tool row does not change the
    joint values that solve a pose.  Cached per robot."""
    from dataclasses import replace

    from .dh_convert import to_standard

    std = to_standard(arm)
    rows = list(std.dh)
    T_base, T_tool = np.eye(4), np.eye(4)
    while rows and rows[0].joint is None:
        T_base = T_base @ _A(rows.pop(0), 0.0)
    tail = []
    while rows and rows[-1].joint is None:
        tail.insert(0, rows.pop())
    for row in tail:
        T_tool = T_tool @ _A(row, 0.0)
    if not rows or any(r.joint is None for r in rows):
        return None, T_base, T_tool
    if len(rows) == len(arm.dh) and std is arm:
        return arm, T_base, T_tool
    return replace(std, dh=tuple(rows), links=None, singularities=()), T_base, T_tool


def closest(arm: Robot, solutions: Sequence[Sequence[float]], q: Sequence[float]) -> int | None:
    """Index of the solution nearest to the configuration ``q`` (the one the robot is in, or the one
    a controller would move to): Euclidean distance with revolute differences taken modulo 2 pi.
    None for an empty list.

    >>> import numpy as np, robots
    >>> arm = robots.load("ur5")
    >>> q = np.array([0.3, -1.2, 1.4, -1.6, -1.4, 0.5])
    >>> sols = analytic(arm, robots.fk(arm, q)[-1])
    >>> bool(np.allclose(sols[closest(arm, sols, q + 0.01)], q))
    True
    """
    if len(solutions) == 0:
        return None
    revolute = np.array([t == "R" for t in arm.joint_types])
    d = np.asarray(solutions, dtype=float) - np.asarray(q, dtype=float)
    d[:, revolute] = np.remainder(d[:, revolute] + math.pi, 2 * math.pi) - math.pi
    return int(np.argmin(np.sum(d * d, axis=1)))


def branches(arm: Robot, q: Sequence[float]) -> tuple[str, ...]:
    """The branch names of configuration ``q`` among the analytic solutions (labels for the ghost arms),
    from the geometry, not from joint signs alone:

    * **shoulder** left / right (6-joint arms): which side of the vertical plane through the base axis
      and the wrist point the arm's plane lies on (the two roots for q1);
    * **elbow** up / down: whether the elbow lies above or below the line from the shoulder to the
      wrist point, "up" being against gravity (for an arm moving in a horizontal plane, a SCARA:
      elbow left / right, the turn from the upper arm to the forearm about +z);
    * **wrist** (6-joint arms): the sign of q5 (the wrist flip: q5 and -q5 with q4, q6 turned by pi).

    The points are DH frame origins: shoulder o_1, elbow o_2 and wrist o_3 (UR-type) or o_4 (the
    wrist centre of a spherical wrist); for the planar 2R o_0, o_1, o_2.  A prismatic-boom arm
    (Stanford) has no elbow.  Arms without a closed-form IK give ``()``.

    >>> import numpy as np, robots
    >>> branches(robots.load("planar2r"), np.radians([30, 60]))
    ('elbow down',)
    >>> branches(robots.load("planar2r"), np.radians([82.659, -60]))
    ('elbow up',)
    >>> branches(robots.load("ur5"), np.radians([20, -100, 80, -60, -70, 30]))
    ('shoulder left', 'elbow up', 'wrist q5 < 0')
    """
    core, _, _ = _core(arm)
    solver = _analytic_solver(core) if core is not None else None
    if solver is None:
        return ()
    from .kinematics import fk

    q = np.asarray(q, dtype=float)
    o = fk(core, q)[:, :3, 3]
    g = np.asarray(arm.gravity if arm.gravity is not None else (0.0, 0.0, -9.81), float)
    up = -g / (np.linalg.norm(g) or 1.0)

    def elbow(shoulder, el, wrist):
        line = wrist - shoulder
        off = (el - shoulder) - line * (np.dot(el - shoulder, line) / (np.dot(line, line) or 1.0))
        if abs(np.dot(np.cross(line, off), up)) > abs(np.dot(off, up)):   # the arm moves in a horizontal plane
            return "elbow left" if np.dot(np.cross(el - shoulder, wrist - el), up) > 0 else "elbow right"
        return "elbow up" if np.dot(off, up) > 0 else "elbow down"

    if solver is _ik_planar2r:
        return (elbow(o[0], o[1], o[2]),)
    if solver is _ik_scara:   # in the horizontal plane of the arm
        flat = o - np.outer(o @ up, up)
        return (elbow(flat[0], flat[1], flat[2]),)
    wrist_point = o[3] if solver is _ik_ur else o[4]
    z0, z1 = np.array([0.0, 0.0, 1.0]), fk(core, q)[1][:3, 2]
    side = float(np.dot(np.cross(z0, wrist_point), z1))
    labels = ["shoulder left" if side > 0 else "shoulder right"]
    if core.joint_types[2] == "R":
        labels.append(elbow(o[1], o[2], wrist_point))
    labels.append("wrist q5 > 0" if math.sin(q[4]) > 0 else "wrist q5 < 0" if math.sin(q[4]) < 0 else "wrist q5 = 0")
    return tuple(labels)


def _analytic_solver(arm: Robot):
    rows = arm.dh
    if arm.convention != "standard" or any(r.joint is None for r in rows):
        return None
    kinds = "".join(r.joint for r in rows)
    half = math.pi / 2

    def near(x, v):
        return abs(x - v) < 1e-12

    def perp(x):  # alpha = +-90 deg
        return near(abs(x), half)

    if kinds == "RR" and all(near(r.alpha, 0) and near(r.d, 0) for r in rows) and tuple(arm.task_rows[:2]) == ("vx", "vy"):
        return _ik_planar2r
    if (kinds == "RRPR" and near(rows[0].alpha, 0) and near(abs(rows[1].alpha), math.pi) and near(rows[2].alpha, 0)
            and near(rows[3].alpha, 0) and near(rows[2].a, 0) and near(rows[3].a, 0)):
        return _ik_scara
    if len(rows) != 6:
        return None
    r1, r2, r3, r4, r5, r6 = rows
    wrist = (kinds[3:] == "RRR" and perp(r4.alpha) and perp(r5.alpha) and near(r4.a, 0) and near(r5.a, 0)
             and near(r5.d, 0) and near(r6.a, 0))
    if (kinds == "RRRRRR" and near(r1.alpha, half) and near(r1.a, 0) and all(near(r.alpha, 0) for r in (r2, r3))
            and near(r4.alpha, half) and near(r5.alpha, -half) and near(r6.alpha, 0) and all(near(r.a, 0) for r in (r4, r5, r6))
            and not near(r6.d, 0)):
        return _ik_ur
    if wrist and kinds[:3] == "RRR" and perp(r1.alpha) and near(r2.alpha, 0) and perp(r3.alpha):
        return _ik_spherical
    if wrist and kinds[:3] == "RRP" and perp(r1.alpha) and perp(r2.alpha) and near(r2.a, 0) and near(r3.alpha, 0) and near(r3.a, 0):
        return _ik_spherical
    return None


def _A(row, value: float) -> np.ndarray:
    """Standard A_i of ``row`` with joint value ``value`` (theta for R, d for P, ignored when fixed)."""
    theta = value if row.joint == "R" else row.theta
    d = value if row.joint == "P" else row.d
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(row.alpha), math.sin(row.alpha)
    return np.array([[ct, -st * ca, st * sa, row.a * ct], [st, ct * ca, -ct * sa, row.a * st],
                     [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])


def _acos_pm(c: float) -> list[float]:
    """[acos c, -acos c] (one when they coincide); [] when |c| > 1 beyond rounding."""
    if not math.isfinite(c) or abs(c) > 1.0 + _EDGE:
        return []
    a = math.acos(max(-1.0, min(1.0, c)))
    return [a] if a < 1e-9 or math.pi - a < 1e-9 else [a, -a]


def _to_q(arm: Robot, dh_values: Sequence[float]) -> np.ndarray:
    """Joint values from DH values: q = theta - offset (R) or d - offset (P)."""
    out = []
    for v, i in zip(dh_values, arm.joint_rows):
        row = arm.dh[i]
        out.append(v - (row.theta if row.joint == "R" else row.d))
    return np.array(out)


def _ik_planar2r(arm: Robot, T: np.ndarray) -> list[np.ndarray]:
    r1, r2 = arm.dh
    a1, a2 = r1.a, r2.a
    x, y = T[0, 3], T[1, 3]
    out = []
    if a1 == 0 or a2 == 0:
        return out
    for t2 in _acos_pm((x * x + y * y - a1 * a1 - a2 * a2) / (2 * a1 * a2)):
        k1, k2 = a1 + a2 * math.cos(t2), a2 * math.sin(t2)
        t1 = math.atan2(y, x) - math.atan2(k2, k1) if (abs(k1) + abs(k2)) > 1e-12 else r1.theta   # x = y = 0, a1 = a2: any q1
        if math.hypot(x, y) < 1e-12:
            t1 = r1.theta
        out.append(_to_q(arm, [t1, t2]))
    return out


def _ik_scara(arm: Robot, T: np.ndarray) -> list[np.ndarray]:
    """SCARA (Spong Example 3.5 / Sec. 5.3): the planar 2R for (x, y), d3 from z, q4 from the yaw."""
    r1, r2, r3, r4 = arm.dh
    a1, a2 = r1.a, r2.a
    x, y, z = T[0, 3], T[1, 3], T[2, 3]
    out = []
    if a1 == 0 or a2 == 0:
        return out
    d3 = r1.d + r2.d - r4.d - z                     # alpha2 = 180 deg: z2 points down
    yaw = math.atan2(T[1, 0], T[0, 0])
    for t2 in _acos_pm((x * x + y * y - a1 * a1 - a2 * a2) / (2 * a1 * a2)):
        t1 = math.atan2(y, x) - math.atan2(a2 * math.sin(t2), a1 + a2 * math.cos(t2))
        t4 = t1 + t2 - r3.theta - yaw                # R = Rz(t1 + t2 - theta3 - t4) Rx(180 deg)
        out.append(_to_q(arm, [t1, t2, d3, t4]))
    return out


def _ik_ur(arm: Robot, T: np.ndarray) -> list[np.ndarray]:
    """UR closed form (Hawkins 2013, in Spong's notation); angles are the DH thetas."""
    r = arm.dh
    d1, d6 = r[0].d, r[5].d
    h = r[1].d + r[2].d + r[3].d          # offset of the wrist plane along the parallel axes z1 = z2 = z3
    a2, a3 = r[1].a, r[2].a
    p, R = T[:3, 3], T[:3, :3]
    p05 = p - d6 * R[:, 2]
    rho = math.hypot(p05[0], p05[1])
    if rho < abs(h) - 1e-12:
        return []
    phi = math.atan2(p05[1], p05[0])
    s = max(-1.0, min(1.0, h / rho)) if rho > 0 else 0.0
    theta1s = [phi + math.asin(s), phi + math.pi - math.asin(s)] if rho > 1e-12 else [r[0].theta]
    out = []
    for t1 in theta1s:
        s1, c1 = math.sin(t1), math.cos(t1)
        z1 = np.array([s1, -c1, 0.0])
        c5 = float(R[:, 2] @ z1)
        for t5 in _acos_pm(c5):
            s5 = math.sin(t5)
            if abs(s5) < 1e-10:
                t6 = r[5].theta                      # wrist singular: q6 = 0 represents the family
            else:
                t6 = math.atan2(-(R[:, 1] @ z1) / s5, (R[:, 0] @ z1) / s5)
            T14 = _rigid_inverse(_A(r[0], t1)) @ T @ _rigid_inverse(_A(r[4], t5) @ _A(r[5], t6))
            x, y = T14[0, 3], T14[1, 3]
            t234 = math.atan2(T14[1, 0], T14[0, 0])
            for t3 in _acos_pm((x * x + y * y - a2 * a2 - a3 * a3) / (2 * a2 * a3)):
                t2 = math.atan2(y, x) - math.atan2(a3 * math.sin(t3), a2 + a3 * math.cos(t3))
                out.append(_to_q(arm, [t1, t2, t3, t234 - t2 - t3, t5, t6]))
    return out


def _ik_spherical(arm: Robot, T: np.ndarray) -> list[np.ndarray]:
    """Kinematic decoupling: wrist centre -> joints 1-3, then R_3^6 -> joints 4-6."""
    r = arm.dh
    p, R = T[:3, 3], T[:3, :3]
    pw = p - r[5].d * R @ np.array([0.0, math.sin(r[5].alpha), math.cos(r[5].alpha)])
    arms = _wrist_centre_ik(arm, pw)
    out = []
    for t1, t2, v3 in arms:
        T03 = _A(r[0], t1) @ _A(r[1], t2) @ _A(r[2], v3)
        M = T03[:3, :3].T @ R @ _rot_x(r[5].alpha).T     # = Rz(t4) Rx(al4) Rz(t5) Rx(al5) Rz(t6)
        if math.hypot(M[0, 2], M[1, 2]) < 1e-10:
            theta4s = [r[3].theta]                        # axes 4 and 6 in line: q4 = 0 represents the family
        else:
            base = math.atan2(M[1, 2], M[0, 2])
            theta4s = [base, base + math.pi]
        s5a = math.sin(r[4].alpha)
        for t4 in theta4s:
            K = (_rot_z(t4) @ _rot_x(r[3].alpha)).T @ M
            t5 = math.atan2(s5a * K[0, 2], -s5a * K[1, 2])
            N = (_rot_z(t5) @ _rot_x(r[4].alpha)).T @ K
            t6 = math.atan2(N[1, 0], N[0, 0])
            out.append(_to_q(arm, [t1, t2, v3, t4, t5, t6]))
    return out


def _wrist_centre_ik(arm: Robot, pw: np.ndarray) -> list[tuple[float, float, float]]:
    """(theta1, theta2, theta3 or d3) placing the wrist centre o_4 (= o_5) at ``pw``."""
    r1, r2, r3, r4 = arm.dh[:4]
    sa1 = math.sin(r1.alpha)
    prismatic = r3.joint == "P"
    if prismatic:
        h = r2.d
    else:
        h = r2.d + r3.d + math.cos(r3.alpha) * r4.d
    k = -sa1 * h
    rho = math.hypot(pw[0], pw[1])
    if rho < abs(k) - 1e-12:
        return []
    phi = math.atan2(pw[1], pw[0])
    if rho < 1e-12:
        theta1s = [r1.theta]                               # wrist centre on axis 1: q1 = 0 represents the family
    else:
        s = math.asin(max(-1.0, min(1.0, k / rho)))
        theta1s = [phi - s, phi - math.pi + s]
    out = []
    for t1 in theta1s:
        x1 = math.cos(t1) * pw[0] + math.sin(t1) * pw[1] - r1.a
        y1 = (pw[2] - r1.d) / sa1
        if prismatic:
            sa2 = math.sin(r2.alpha)
            length = math.hypot(x1, y1)
            for s_ in ([length, -length] if length > 1e-12 else [0.0]):
                t2 = math.atan2(x1 / (sa2 * s_), -y1 / (sa2 * s_)) if s_ != 0.0 else r2.theta
                out.append((t1, t2, s_ - r4.d))
            continue
        a2, a3, b = r2.a, r3.a, -math.sin(r3.alpha) * r4.d
        L, beta = math.hypot(a3, b), math.atan2(b, a3)
        if a2 == 0 or L == 0:
            continue
        for psi in _acos_pm((x1 * x1 + y1 * y1 - a2 * a2 - L * L) / (2 * a2 * L)):
            t2 = math.atan2(y1, x1) - math.atan2(L * math.sin(psi), a2 + L * math.cos(psi))
            out.append((t1, t2, psi - beta))
    return out


def _rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rigid_inverse(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def _finish(arm: Robot, T: np.ndarray, candidates: list[np.ndarray]) -> list[np.ndarray]:
    """Representatives within the limits, checked (and polished) against fk, without duplicates."""
    full = "vz" in arm.task_rows            # a spatial arm matches the whole pose; a planar one its task rows
    idx = list(range(6)) if full else [TASK_ROWS.index(r) for r in arm.task_rows]
    types = arm.joint_types
    limits = [arm.dh[i].limits for i in arm.joint_rows]
    out: list[np.ndarray] = []
    for q in candidates:
        if not np.all(np.isfinite(q)):
            continue
        q = np.array(q, dtype=float)
        if not _reproduces(arm, q, T, idx, full, tol=1e-12):      # rounding near a singularity: polish
            q = _polish(arm, q, T, idx)
        q = _representative(q, types, limits)
        if q is None or any(_same(q, other, types) for other in out):
            continue
        if _reproduces(arm, q, T, idx, full):
            out.append(q)
    return out


def _pose_residual(arm: Robot, q: np.ndarray, T: np.ndarray, idx: list[int]) -> tuple[np.ndarray, np.ndarray]:
    k = kinematics(arm, q)
    return pose_error(k.frames[-1], T)[idx], k.jacobian[idx, :]


def _polish(arm: Robot, q: np.ndarray, T: np.ndarray, idx: list[int]) -> np.ndarray:
    """A few Gauss-Newton steps when rounding left the closed form short of 1e-12 (near singular poses)."""
    e, J = _pose_residual(arm, q, T, idx)
    best, best_err = q, float(np.max(np.abs(e)))
    for _ in range(4):
        if best_err < 1e-13 or best_err > 1e-3:
            break
        q = best + np.linalg.lstsq(J, e, rcond=1e-12)[0]
        e, J = _pose_residual(arm, q, T, idx)
        err = float(np.max(np.abs(e)))
        if not err < best_err:
            break
        best, best_err = q, err
    return best


def _representative(q: np.ndarray, types, limits) -> np.ndarray | None:
    out = q.copy()
    turn = 2 * math.pi
    for k, (t, lim) in enumerate(zip(types, limits)):
        lo, hi = (lim if lim is not None else (-math.inf, math.inf))
        if t == "P":
            if not (lo - 1e-12 <= out[k] <= hi + 1e-12):
                return None
            out[k] = min(max(out[k], lo), hi)
            continue
        v = math.pi - math.fmod(math.pi - out[k], turn)     # into (-pi, pi]
        if v > math.pi:
            v -= turn
        elif v <= -math.pi:
            v += turn
        options = sorted((v + j * turn for j in (0, 1, -1, 2, -2)), key=abs)
        inside = [x for x in options if lo - 1e-12 <= x <= hi + 1e-12]
        if not inside:
            return None
        out[k] = min(max(inside[0], lo), hi)
    return out


def _reproduces(arm: Robot, q: np.ndarray, T: np.ndarray, idx: list[int], full: bool, tol: float = _ANALYTIC_TOL) -> bool:
    F = fk(arm, q)[-1]
    if full:
        return bool(np.max(np.abs(F - T)) <= tol)
    e = pose_error(F, T)[idx]
    return bool(np.max(np.abs(e)) <= tol)


def _same(a: np.ndarray, b: np.ndarray, types) -> bool:
    for x, y, t in zip(a, b, types):
        d = x - y
        if t == "R":
            d = math.remainder(d, 2 * math.pi)
        if abs(d) > _SAME:
            return False
    return True
