"""Numeric IK (robots/ik.py): round trips through fk, a closed-form 2R reference, singular behaviour."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import robots
from robots.ik import pose_error, solve_ik


def _random_q(arm, rng, span=math.pi):
    return np.array([rng.uniform(max(arm.dh[i].limits[0], -span), min(arm.dh[i].limits[1], span))
                     for i in arm.joint_rows])


def test_ur5_round_trip_from_nearby_starts():
    """fk(q*) -> target; IK from q* + noise reaches the same tool pose (position and orientation)."""
    arm = robots.load("ur5")
    rng = np.random.default_rng(1)
    for _ in range(25):
        q_star = _random_q(arm, rng)
        if min(abs(r.value) for r in robots.singularities(arm, q_star)) < 0.1:
            continue
        T = robots.fk(arm, q_star)[-1]
        res = solve_ik(arm, q_star + rng.normal(0, 0.2, arm.n), T)
        assert res.converged, res
        T_got = robots.fk(arm, res.q)[-1]
        assert np.allclose(T_got[:3, 3], T[:3, 3], atol=1e-6)
        assert np.allclose(T_got[:3, :3], T[:3, :3], atol=1e-6)


def test_pose_error_rotation_matches_scipy_rotvec():
    rng = np.random.default_rng(2)
    for _ in range(50):
        R1 = Rotation.random(random_state=rng)
        R2 = Rotation.random(random_state=rng)
        T1, T2 = np.eye(4), np.eye(4)
        T1[:3, :3], T2[:3, :3] = R1.as_matrix(), R2.as_matrix()
        expected = (R2 * R1.inv()).as_rotvec()
        assert np.allclose(pose_error(T1, T2)[3:], expected, atol=1e-8)


def test_pose_error_near_half_turn():
    for axis in ([1, 0, 0], [0, 1, 1], [1, -2, 0.5]):
        rv = np.array(axis, float) / np.linalg.norm(axis) * (math.pi - 1e-6)
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(rv).as_matrix()
        assert np.allclose(pose_error(np.eye(4), T)[3:], rv, atol=1e-5)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-1.6, 1.6), y=st.floats(-1.6, 1.6))
def test_planar2r_matches_law_of_cosines(x, y):
    """Position-only IK of the 2R arm against the closed form q2 = +-acos((r^2 - l1^2 - l2^2) / (2 l1 l2))."""
    arm = robots.load("planar2r")
    l1, l2 = arm.parameters["l1"], arm.parameters["l2"]
    r2 = x * x + y * y
    c2 = (r2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if not (-0.98 < c2 < 0.98):  # keep away from the boundary of the workspace (singular)
        return
    T = np.eye(4)
    T[:3, 3] = [x, y, 0.0]
    res = solve_ik(arm, arm.home, T)
    assert res.converged
    q1, q2 = res.q
    assert math.isclose(math.cos(q2), c2, abs_tol=1e-5)
    assert math.isclose(l1 * math.cos(q1) + l2 * math.cos(q1 + q2), x, abs_tol=1e-6)
    assert math.isclose(l1 * math.sin(q1) + l2 * math.sin(q1 + q2), y, abs_tol=1e-6)


def test_planar2r_unreachable_ends_at_the_closest_point():
    """Out of reach: no convergence, the arm stretches towards the target (distance l1 + l2)."""
    arm = robots.load("planar2r")
    l1, l2 = arm.parameters["l1"], arm.parameters["l2"]
    T = np.eye(4)
    T[:3, 3] = [3.0, 1.0, 0.0]
    res = solve_ik(arm, arm.home, T, max_iterations=300)
    assert not res.converged
    p = robots.fk(arm, res.q)[-1][:3, 3]
    # Pointing at the target, almost fully stretched (the last millimetres are the stretched-arm
    # singularity: damped steps shrink there).
    assert math.isclose(math.atan2(p[1], p[0]), math.atan2(1.0, 3.0), abs_tol=1e-3)
    assert 0.99 * (l1 + l2) < math.hypot(p[0], p[1]) <= l1 + l2 + 1e-12
    assert math.isclose(res.error, math.hypot(3.0, 1.0) - math.hypot(p[0], p[1]), abs_tol=1e-6)


def test_near_the_wrist_singularity_joints_blow_up_but_stay_finite():
    """At sin q5 = 0.01 a tool twist along the lost direction needs a large joint motion; one damped
    step moves |dq| = s / (s^2 + lambda^2) |twist| (s the smallest singular value, from the SVD),
    far more than the same twist needs at a regular pose, and never more than |twist| / (2 lambda)."""
    arm = robots.load("ur5")
    lam = 0.02
    q0 = np.array([0.0, -1.2, 1.0, -1.4, 0.01, 0.0])
    T = robots.fk(arm, q0)[-1]
    U, s, _ = np.linalg.svd(robots.jacobian(arm, q0))
    assert s[-1] < 0.01 * s[0]
    twist = 1e-4 * U[:, -1]

    def one_step(q, T):
        target = T.copy()
        target[:3, 3] += twist[:3]
        target[:3, :3] = Rotation.from_rotvec(twist[3:]).as_matrix() @ T[:3, :3]
        res = solve_ik(arm, q, target, max_iterations=1, max_step=10.0, damping=lam)
        assert np.all(np.isfinite(res.q))
        return np.linalg.norm(res.q - q) / np.linalg.norm(twist)

    gain_singular = one_step(q0, T)
    assert math.isclose(gain_singular, s[-1] / (s[-1] ** 2 + lam**2), rel_tol=1e-2)
    assert gain_singular <= 1 / (2 * lam) + 1e-9
    q1 = np.array([0.0, -1.2, 1.0, -1.4, 1.2, 0.0])
    gain_regular = one_step(q1, robots.fk(arm, q1)[-1])
    assert gain_singular > 2.5 * gain_regular


def test_wrapping_joint_passes_through_180_degrees():
    """A full-turn revolute joint does not stick at +180 deg (the folded 2R singularity)."""
    arm = robots.load("planar2r")
    T = np.eye(4)
    T[:3, 3] = [0.0, -0.5, 0.0]
    res = solve_ik(arm, arm.home, T)
    assert res.converged
    assert np.allclose(robots.fk(arm, res.q)[-1][:2, 3], [0.0, -0.5], atol=1e-6)


def test_solution_respects_joint_limits():
    arm = robots.load("ur5")
    q0 = np.array(arm.home)
    T = robots.fk(arm, [0.2, -1.0, 3.0, -1.0, 1.0, 0.0])[-1]   # q3 = 3.0 rad is within +-pi
    res = solve_ik(arm, q0, T)
    lo = [arm.dh[i].limits[0] for i in arm.joint_rows]
    hi = [arm.dh[i].limits[1] for i in arm.joint_rows]
    assert np.all(res.q >= lo) and np.all(res.q <= hi)


def test_bad_arguments_are_rejected():
    arm = robots.load("ur5")
    with pytest.raises(ValueError, match="6 joint values"):
        solve_ik(arm, [0.0, 0.0], np.eye(4))
    with pytest.raises(ValueError, match=r"\(4, 4\)"):
        solve_ik(arm, arm.home, np.eye(3))
