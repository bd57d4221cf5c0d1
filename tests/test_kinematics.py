"""Numeric kinematics (robots.fk, robots.jacobian, robots.kinematics) against independent references.

References used: the official UR5 (CB3) DH numbers typed here from Universal Robots (NOTES.md) with
poses reasoned out by hand; finite differences of fk (for J); textbook closed forms (planar 2R,
cylindrical RPP, the NOTES det J formula of the UR5, det J = det J11 det J22 for a spherical wrist);
the seed exam's A_1, A_2, A_3 written out by hand.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robots

DATA = Path(__file__).parent / "data"

# Official UR5 (CB3) standard DH, metres (Universal Robots; NOTES.md "Facts").
D1, A2, A3, D4, D5, D6 = 0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823


def Rx(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def Ry(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def Rz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def all_robots():
    """Every built-in robot and the test robots (one with prismatic joints and a fixed row)."""
    return [robots.load(name) for name in robots.names()] + [robots.load_file(p) for p in sorted(DATA.glob("*.toml"))]


ROBOTS = all_robots()
IDS = [arm.name for arm in ROBOTS]


def random_configurations(arm, count: int, seed: int = 7) -> np.ndarray:
    """Uniform in the joint limits (or +-pi / [0, 1] m without limits)."""
    rng = np.random.default_rng(seed)
    lo, hi = [], []
    for i in arm.joint_rows:
        row = arm.dh[i]
        default = (-np.pi, np.pi) if row.joint == "R" else (0.0, 1.0)
        l, h = row.limits or default
        lo.append(l)
        hi.append(h)
    return rng.uniform(lo, hi, (count, arm.n))


# -- UR5: published geometry ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def ur5():
    return robots.load("ur5")


def test_ur5_table_is_the_official_one(ur5):
    assert [(r.d, r.a) for r in ur5.dh] == [(D1, 0), (0, A2), (0, A3), (D4, 0), (D5, 0), (D6, 0)]
    np.testing.assert_allclose([r.alpha for r in ur5.dh], [np.pi / 2, 0, 0, np.pi / 2, -np.pi / 2, 0], atol=1e-15)


def test_ur5_at_zero_is_stretched_along_minus_x(ur5):
    """q = 0: links 2, 3 along x0 (a2, a3 < 0), d4 and d6 along -y0, d5 along -z0; R_0^6 = Rot_x(90 deg)."""
    T = robots.fk(ur5, np.zeros(6))[6]
    np.testing.assert_allclose(T[:3, 3], [A2 + A3, -(D4 + D6), D1 - D5], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], Rx(np.pi / 2), atol=1e-12)
    # the intermediate origins: shoulder, elbow, wrist 1 on the stretched arm
    F = robots.fk(ur5, np.zeros(6))
    np.testing.assert_allclose(F[2][:3, 3], [A2, 0, D1], atol=1e-12)
    np.testing.assert_allclose(F[3][:3, 3], [A2 + A3, 0, D1], atol=1e-12)
    np.testing.assert_allclose(F[4][:3, 3], [A2 + A3, -D4, D1], atol=1e-12)


def test_ur5_upright_pose(ur5):
    """q = (0, -90, 0, -90, 0, 0) deg: the arm points straight up; the tool is at the height
    d1 + |a2| + |a3| + d5, d4 + d6 behind the base, and R_0^6 = Rot_y(180) Rot_x(90)."""
    T = robots.fk(ur5, np.radians([0, -90, 0, -90, 0, 0]))[6]
    np.testing.assert_allclose(T[:3, 3], [0, -(D4 + D6), D1 - A2 - A3 + D5], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], Ry(np.pi) @ Rx(np.pi / 2), atol=1e-12)


def test_ur5_joint_1_turns_everything_and_joint_6_spins_the_tool_in_place(ur5):
    p0 = robots.fk(ur5, np.zeros(6))[6]
    rng = np.random.default_rng(11)
    for t1, t6 in rng.uniform(-np.pi, np.pi, (20, 2)):
        T = robots.fk(ur5, [t1, 0, 0, 0, 0, t6])[6]
        np.testing.assert_allclose(T[:3, 3], Rz(t1) @ p0[:3, 3], atol=1e-12)
        np.testing.assert_allclose(T[:3, :3], Rz(t1) @ Rx(np.pi / 2) @ Rz(t6), atol=1e-12)


def test_ur5_det_j_is_the_notes_formula(ur5):
    """det J = a2 a3 s3 s5 (a2 c2 + a3 c23 + d5 s234), [v; w] rows, base frame, at o_6 (NOTES.md)."""
    for q in random_configurations(ur5, 200, seed=3):
        _, q2, q3, q4, q5, _ = q
        expected = A2 * A3 * np.sin(q3) * np.sin(q5) * (A2 * np.cos(q2) + A3 * np.cos(q2 + q3) + D5 * np.sin(q2 + q3 + q4))
        k = robots.kinematics(ur5, q)
        assert k.det == pytest.approx(expected, abs=1e-12)
        assert np.linalg.det(k.jacobian) == pytest.approx(expected, abs=1e-12)


def test_ur5_declared_singular_poses_have_zero_det(ur5):
    for s in ur5.singularities:
        k = robots.kinematics(ur5, s.at)
        assert abs(k.det) < 1e-12, s.kind
        assert np.linalg.matrix_rank(k.jacobian, tol=1e-9) == 5, s.kind


# -- finite differences, every robot -------------------------------------------------------------
def numeric_jacobian(arm, q, h: float = 1e-6) -> np.ndarray:
    """[v; w] by central differences of fk: v from the last origin, w from R(q+h) R(q-h)^T."""
    J = np.zeros((6, arm.n))
    for j in range(arm.n):
        dq = np.zeros(arm.n)
        dq[j] = h
        Tp, Tm = robots.fk(arm, q + dq)[-1], robots.fk(arm, q - dq)[-1]
        J[:3, j] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        dR = Tp[:3, :3] @ Tm[:3, :3].T  # = exp(S(w) 2h) to first order
        J[3:, j] = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (4 * h)
    return J


@pytest.mark.parametrize("arm", ROBOTS, ids=IDS)
def test_jacobian_matches_finite_differences(arm):
    for q in random_configurations(arm, 60):
        np.testing.assert_allclose(robots.jacobian(arm, q), numeric_jacobian(arm, q), atol=2e-8)


def test_the_prismatic_test_robots_are_in_the_sweep():
    assert any("P" in arm.joint_types for arm in ROBOTS)
    assert any(row.joint is None for arm in ROBOTS for row in arm.dh)


# -- closed forms --------------------------------------------------------------------------------
def test_planar_2r_closed_form():
    arm = robots.load("planar2r")
    l1, l2 = arm.parameters["l1"], arm.parameters["l2"]
    for q1, q2 in random_configurations(arm, 100):
        c1, s1, c12, s12 = np.cos(q1), np.sin(q1), np.cos(q1 + q2), np.sin(q1 + q2)
        k = robots.kinematics(arm, [q1, q2])
        np.testing.assert_allclose(k.frames[2][:3, 3], [l1 * c1 + l2 * c12, l1 * s1 + l2 * s12, 0], atol=1e-12)
        np.testing.assert_allclose(k.frames[2][:3, :3], Rz(q1 + q2), atol=1e-12)
        np.testing.assert_allclose(k.task_jacobian, [[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]], atol=1e-12)
        np.testing.assert_allclose(k.jacobian[3:], [[0, 0], [0, 0], [1, 1]], atol=1e-15)
        assert k.det == pytest.approx(l1 * l2 * np.sin(q2), abs=1e-12)
        assert k.manipulability == pytest.approx(abs(l1 * l2 * np.sin(q2)), abs=1e-12)


def test_cylindrical_rpp_closed_form():
    """Spong Example 3.4 with a theta offset of 15 deg and prismatic offsets: o_3 = (d3 c, d3 s, d1 + d2)
    with c = cos(q1 + 15 deg), d2 = q2 + 0.05, d3 = q3 + d1/3; |det J_v| = d3."""
    arm = robots.load_file(DATA / "cylindrical_rpp.toml")
    d1 = arm.parameters["d1"]
    for q1, q2, q3 in random_configurations(arm, 50):
        t, d2, d3 = q1 + np.radians(15), q2 + 0.05, q3 + d1 / 3
        k = robots.kinematics(arm, [q1, q2, q3])
        np.testing.assert_allclose(k.frames[3][:3, 3], [-d3 * np.sin(t), d3 * np.cos(t), d1 + d2], atol=1e-12)
        assert abs(k.det) == pytest.approx(d3, abs=1e-12)


def test_spherical_wrist_decouples_det_j():
    """Stanford arm: det J = det J11 det J22, with J11 the wrist-centre velocity of joints 1-3 and J22
    the angular part of joints 4-6 (moving the reference point is a unit block-triangular change)."""
    arm = robots.load_file(DATA / "stanford.toml")
    for q in random_configurations(arm, 50):
        k = robots.kinematics(arm, q)
        frames, J = k.frames, k.jacobian
        o_c, o_n = frames[5][:3, 3], frames[-1][:3, 3]  # the wrist centre: origin of frame 4 = frame 5
        np.testing.assert_allclose(frames[4][:3, 3], o_c, atol=1e-12)
        Jv_c = J[:3] + np.cross(J[3:].T, o_c - o_n).T  # v_c = v_n + w x (o_c - o_n)
        np.testing.assert_allclose(Jv_c[:, 3:], 0, atol=1e-12)  # the wrist does not move its centre
        assert k.det == pytest.approx(np.linalg.det(Jv_c[:, :3]) * np.linalg.det(J[3:, 3:]), abs=1e-12)


def test_three_link_at_zero_is_the_seed_product():
    """Seed exam question 5: A_1, A_2, A_3 as the student wrote them (these three are right) and their
    product done here; the student's own product has a "+1" where R needs 0 and misses a1."""
    arm = robots.load("three_link")
    a1, a2, a3 = (arm.parameters[k] for k in ("a1", "a2", "a3"))
    A1 = np.array([[0, 0, -1, 0], [1, 0, 0, 0], [0, -1, 0, a1], [0, 0, 0, 1]])
    A2_ = np.array([[0, 0, -1, 0], [1, 0, 0, 0], [0, -1, 0, a2], [0, 0, 0, 1]])
    A3_ = np.array([[1, 0, 0, a3], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    F = robots.fk(arm, [0.0, 0.0])
    np.testing.assert_allclose(F[1], A1, atol=1e-12)
    np.testing.assert_allclose(F[2], A1 @ A2_, atol=1e-12)
    np.testing.assert_allclose(F[3], A1 @ A2_ @ A3_, atol=1e-12)
    np.testing.assert_allclose(F[3], [[0, 1, 0, -a2], [0, 0, -1, 0], [-1, 0, 0, a1 - a3], [0, 0, 0, 1]], atol=1e-12)
    student = np.array([[0, 1, 0, -a2], [0, 0, -1, 0], [-1, 0, 1, -a3], [0, 0, 0, 1]])
    assert not np.allclose(F[3], student)


# -- structure -----------------------------------------------------------------------------------
@pytest.mark.parametrize("arm", ROBOTS, ids=IDS)
def test_frames_are_rigid_transforms(arm):
    for q in random_configurations(arm, 50, seed=5):
        F = robots.fk(arm, q)
        assert F.shape == (len(arm.dh) + 1, 4, 4)
        np.testing.assert_array_equal(F[0], np.eye(4))
        R = F[:, :3, :3]
        np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
        np.testing.assert_array_equal(F[:, 3], np.broadcast_to([0, 0, 0, 1], (len(F), 4)))


@pytest.mark.parametrize("arm", ROBOTS, ids=IDS)
def test_batch_equals_per_call(arm):
    Q = random_configurations(arm, 100, seed=9)
    F, J = robots.kinematics_batch(arm, Q)
    assert F.shape == (100, len(arm.dh) + 1, 4, 4) and J.shape == (100, 6, arm.n)
    for m in range(0, 100, 7):
        k = robots.kinematics(arm, Q[m])
        np.testing.assert_allclose(F[m], k.frames, atol=1e-13)
        np.testing.assert_allclose(J[m], k.jacobian, atol=1e-13)


@pytest.mark.parametrize("arm", ROBOTS, ids=IDS)
def test_kinematics_bundle_is_consistent(arm):
    for q in random_configurations(arm, 20, seed=13):
        k = robots.kinematics(arm, q)
        np.testing.assert_array_equal(k.frames, robots.fk(arm, q))
        np.testing.assert_array_equal(k.jacobian, robots.jacobian(arm, q))
        rows = [("vx", "vy", "vz", "wx", "wy", "wz").index(r) for r in arm.task_rows]
        np.testing.assert_array_equal(k.task_jacobian, k.jacobian[rows])
        sv = np.linalg.svd(k.task_jacobian, compute_uv=False)
        assert k.manipulability == pytest.approx(float(np.prod(sv)), rel=1e-9, abs=1e-15)
        if k.task_jacobian.shape[0] == k.task_jacobian.shape[1]:
            assert abs(k.det) == pytest.approx(float(np.prod(sv)), rel=1e-9, abs=1e-15)
        else:
            assert k.det is None


def test_wrong_q_is_refused(ur5):
    with pytest.raises(ValueError, match="expected 6 joint values"):
        robots.fk(ur5, [0.0] * 5)
    with pytest.raises(TypeError):
        robots.jacobian(ur5, ["a"] * 6)
    with pytest.raises(ValueError):
        robots.kinematics_batch(ur5, np.zeros((3, 5)))


def test_importing_robots_loads_no_heavy_or_ui_module():
    import subprocess
    import sys

    code = ("import sys, robots; print(sorted(m for m in ('sympy', 'trimesh', 'yourdfpy', 'scipy', 'viser', 'lessons', 'app')"
            " if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert out.stdout.strip() == "[]"
