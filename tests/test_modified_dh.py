"""Modified (Craig) DH: robot files in that convention, and the conversion of a whole table.

References: Craig's A_i = Rot_x(alpha_{i-1}) Trans_x(a_{i-1}) Rot_z(theta_i) Trans_z(d_i) written
out here with plain numpy (independent of the generated code); the tool pose and Jacobian of the
standard table (the conversion must keep them); finite differences for the modified Jacobian;
Craig's PUMA 560 modified table (Craig, Introduction to Robotics, Fig. 3.18 / Corke mdl_puma560akb
structure), whose standard counterpart is the toolbox's standard table.
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest
import sympy as sp

import robots
from robots import symbolic


NUMERIC = (math.cos, math.sin, lambda rows: np.array(rows, dtype=float))
SYMBOLIC = (sp.cos, sp.sin, sp.Matrix)
"""(cos, sin, matrix) of the elementary transforms below: plain floats, or sympy for the by-hand A_i."""


def rx(a, kind=NUMERIC):
    cos, sin, matrix = kind
    return matrix([[1, 0, 0, 0], [0, cos(a), -sin(a), 0], [0, sin(a), cos(a), 0], [0, 0, 0, 1]])


def rz(a, kind=NUMERIC):
    cos, sin, matrix = kind
    return matrix([[cos(a), -sin(a), 0, 0], [sin(a), cos(a), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def tx(a, kind=NUMERIC):
    return kind[2]([[1, 0, 0, a], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def tz(d, kind=NUMERIC):
    return kind[2]([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, d], [0, 0, 0, 1]])


PUMA_CRAIG = textwrap.dedent('''
    name = "puma_craig"
    angle_unit = "deg"
    convention = "modified"
    [parameters]
    a2 = 0.4318
    a3 = 0.0203
    d3 = 0.15005
    d4 = 0.4318
    [[dh]]
    joint = "R"
    a = 0
    alpha = 0
    theta = 0
    d = 0
    [[dh]]
    joint = "R"
    a = 0
    alpha = 90
    theta = 0
    d = 0
    [[dh]]
    joint = "R"
    a = "a2"
    alpha = 0
    theta = 0
    d = "d3"
    [[dh]]
    joint = "R"
    a = "a3"
    alpha = -90
    theta = 0
    d = "d4"
    [[dh]]
    joint = "R"
    a = 0
    alpha = 90
    theta = 0
    d = 0
    [[dh]]
    joint = "R"
    a = 0
    alpha = -90
    theta = 0
    d = 0
''')


@pytest.fixture()
def craig(tmp_path):
    path = tmp_path / "puma_craig.toml"
    path.write_text(PUMA_CRAIG)
    return robots.load_file(path)


def test_modified_file_fk_is_craigs_product(craig):
    assert craig.convention == "modified"
    rng = np.random.default_rng(1)
    for q in rng.uniform(-3, 3, (20, 6)):
        T = np.eye(4)
        frames = [T]
        for row, qi in zip(craig.dh, q):
            T = T @ rx(row.alpha) @ tx(row.a) @ rz(qi + row.theta) @ tz(row.d)
            frames.append(T)
        assert np.allclose(robots.fk(craig, q), np.array(frames), atol=1e-12)


def test_modified_jacobian_matches_finite_differences(craig):
    rng = np.random.default_rng(2)
    h = 1e-6
    for q in rng.uniform(-3, 3, (10, 6)):
        J = robots.jacobian(craig, q)
        T0 = robots.fk(craig, q)[-1]
        for k in range(6):
            e = np.zeros(6)
            e[k] = h
            Tp, Tm = robots.fk(craig, q + e)[-1], robots.fk(craig, q - e)[-1]
            assert np.allclose(J[:3, k], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-8)
            W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T
            assert np.allclose(J[3:, k], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)


def test_craigs_puma_is_the_standard_puma_rotated_at_the_tool(craig):
    """Craig's modified PUMA and the toolbox's standard one share frame 0 and the wrist centre;
    converting Craig's table to standard gives the toolbox's a, d, alpha."""
    std = robots.to_standard(craig)
    puma = robots.load("puma560")
    assert std.convention == "standard"
    assert [round(r.a, 6) for r in std.dh] == [round(r.a, 6) for r in puma.dh]
    assert [round(r.d, 6) for r in std.dh] == [round(r.d, 6) for r in puma.dh]
    assert [round(r.alpha, 6) for r in std.dh] == [round(r.alpha, 6) for r in puma.dh]
    rng = np.random.default_rng(3)
    for q in rng.uniform(-3, 3, (20, 6)):
        assert np.allclose(robots.fk(std, q)[-1], robots.fk(craig, q)[-1], atol=1e-12)
        assert np.allclose(robots.fk(std, q)[-1], robots.fk(puma, q)[-1], atol=1e-12)


@pytest.mark.parametrize("name", sorted(set(robots.names())))
def test_conversion_keeps_the_tool_pose_and_jacobian(name):
    arm = robots.load(name)
    mod = robots.to_modified(arm)
    back = robots.to_standard(mod)
    assert mod.convention == "modified" and back.convention == "standard"
    assert robots.to_modified(mod) is mod and robots.to_standard(arm) is arm
    assert len(back.dh) == len(arm.dh)
    for r0, r1 in zip(arm.dh, back.dh):
        assert (r0.theta, r0.d, r0.a, r0.alpha, r0.joint) == pytest.approx((r1.theta, r1.d, r1.a, r1.alpha, r1.joint))
    rng = np.random.default_rng(4)
    for q in rng.uniform(-3, 3, (30, arm.n)):
        T = robots.fk(arm, q)[-1]
        assert np.max(np.abs(robots.fk(mod, q)[-1] - T)) <= 1e-12
        assert np.max(np.abs(robots.fk(back, q)[-1] - T)) <= 1e-12
        assert np.allclose(robots.jacobian(mod, q), robots.jacobian(arm, q), atol=1e-12)


def test_standard_frames_are_modified_frames_moved_by_tx_rx():
    """T_0^i (standard) = T_0^i (modified) Trans_x(a_i) Rot_x(alpha_i): both frames ride on link i."""
    arm = robots.load("ur5")
    mod = robots.to_modified(arm)
    q = [0.3, -1.1, 0.9, 0.2, -0.6, 1.4]
    Fs, Fm = robots.fk(arm, q), robots.fk(mod, q)
    for i, row in enumerate(arm.dh, start=1):
        assert np.allclose(Fs[i], Fm[i] @ tx(row.a) @ rx(row.alpha), atol=1e-12)


def test_link_mass_data_moves_with_the_frames():
    """The centre of mass in the base frame, and D(q), are the same in both tables; the texts of the
    converted com still evaluate to the numbers."""
    from robots.dynamics import numeric_dynamics

    arm = robots.load("ur5")
    mod = robots.to_modified(arm)
    q = [0.3, -1.1, 0.9, 0.2, -0.6, 1.4]
    Fs, Fm = robots.fk(arm, q), robots.fk(mod, q)
    for i in range(arm.n):
        cs = Fs[i + 1] @ np.append(arm.links[i].com, 1.0)
        cm = Fm[i + 1] @ np.append(mod.links[i].com, 1.0)
        assert np.allclose(cs, cm, atol=1e-12)
        Rs, Rm = Fs[i + 1][:3, :3], Fm[i + 1][:3, :3]
        assert np.allclose(Rs @ np.array(arm.links[i].inertia) @ Rs.T, Rm @ np.array(mod.links[i].inertia) @ Rm.T, atol=1e-12)
        for text, value in zip(mod.links[i].source["com"], mod.links[i].com):
            assert robots.parse(text, set(arm.parameters)).evaluate(arm.parameters) == pytest.approx(value, abs=1e-12)
    back = robots.to_standard(mod)
    assert np.allclose(numeric_dynamics(back).D(q), numeric_dynamics(arm).D(q), atol=1e-12)


def test_symbolic_a_matrices_follow_the_convention(craig):
    A = symbolic.dh_matrices(craig)
    th, d, a, al = sp.symbols("theta d a alpha")
    general = symbolic.dh_matrix(th, d, a, al, "modified")
    by_hand = rx(al, SYMBOLIC) * tx(a, SYMBOLIC) * rz(th, SYMBOLIC) * tz(d, SYMBOLIC)
    assert sp.simplify(general - by_hand) == sp.zeros(4, 4)
    q = symbolic.joint_symbols(craig)
    values = dict(zip(q, [0.3, -0.2, 0.5, 1.1, -0.7, 0.4]))
    T = sp.eye(4)
    for M in A:
        T = T * M
    T_num = np.array(T.subs(values).subs(symbolic.numeric_values(craig)).evalf(), dtype=float)
    assert np.allclose(T_num, robots.fk(craig, list(values.values()))[-1], atol=1e-12)
    det = symbolic.det_jacobian(craig)
    puma = robots.load("puma560")
    assert sp.simplify(det**2 - symbolic.det_jacobian(puma).subs(
        {a_: b_ for a_, b_ in zip(symbolic.joint_symbols(puma), q)}).subs(
        {symbolic.parameter_symbols(puma)[k]: symbolic.parameter_symbols(craig)[k] for k in ("a2", "a3", "d3", "d4")}) ** 2) == 0


def test_bad_convention_is_refused(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(PUMA_CRAIG.replace('convention = "modified"', 'convention = "craig"'))
    with pytest.raises(robots.RobotFileError, match="convention"):
        robots.load_file(path)
