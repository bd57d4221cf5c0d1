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
from typing import Sequence

import numpy as np

from .kinematics import TASK_ROWS, kinematics
from .model import Robot

__all__ = ["IKResult", "solve_ik", "pose_error"]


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
    q = _into_limits(q, lo, hi, wrap)
    lam2 = damping * damping
    eye = np.eye(len(idx))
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
