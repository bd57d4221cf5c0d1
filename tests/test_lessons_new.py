"""Lessons 7-9 (inverse kinematics, velocity and statics, DH conventions): every number an exercise
expects is recomputed here from the robot models (robots.ik.analytic, robots.ellipsoids,
robots.jacobian, robots.to_modified, robots.symbolic), so the files cannot drift from the code;
the right answer is accepted and a listed wrong one is rejected with its hint."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import robots
from lessons import load_lessons
from lessons.exercises import check_exercise, expected_answer
from robots import symbolic
from robots.ik import analytic
from tests.support.lesson_library import ex, library  # noqa: F401 - pytest fixtures


def value(ex, eid):
    return float(ex[eid].value)


def test_new_lessons_load():
    titles = {lesson.title for lesson in load_lessons()}
    assert {"Inverse kinematics", "Velocity kinematics and statics", "Standard vs modified DH"} <= titles


def test_planar2r_ik_numbers(ex):
    arm = robots.load("planar2r")
    T = np.eye(4)
    T[:2, 3] = 1.2, 0.9
    sols = sorted(analytic(arm, T), key=lambda s: -s[1])
    assert len(sols) == 2
    assert math.degrees(sols[0][1]) == pytest.approx(value(ex, "planar2r_ik_q2"), abs=1e-3)
    assert math.degrees(sols[1][0]) == pytest.approx(value(ex, "planar2r_ik_q1_other"), abs=1e-3)
    assert check_exercise(ex["planar2r_ik_q2"], "67.59").correct
    v = check_exercise(ex["planar2r_ik_q2"], "-67.589")
    assert not v.correct and "other solution" in v.feedback


def test_stanford_decoupling_numbers(ex):
    arm = robots.load("stanford")
    q = np.array([math.radians(30), math.radians(50), 0.7, math.radians(20), math.radians(40), math.radians(-30)])
    T = robots.fk(arm, q)[-1]
    pc = T[:3, 3] - arm.parameters["d6"] * T[:3, 2]
    assert np.allclose(pc, robots.fk(arm, q)[4][:3, 3], atol=1e-12)       # it is the wrist centre o_4
    assert pc[2] == pytest.approx(value(ex, "stanford_wrist_centre_z"), abs=5e-5)
    assert value(ex, "stanford_d3") == pytest.approx(q[2])
    p = arm.parameters
    assert math.sqrt(pc[0] ** 2 + pc[1] ** 2 - p["d2"] ** 2 + (pc[2] - p["d1"]) ** 2) == pytest.approx(q[2], abs=1e-12)
    # the numbers printed in the prompts are the pose's, to 4 decimals
    assert "(0.5806, 0.5798, 0.8698)" in ex["stanford_wrist_centre_z"].prompt
    assert np.allclose(np.round(T[:3, 3], 4), [0.5806, 0.5798, 0.8698]) and np.allclose(np.round(T[:3, 2], 4), [0.7345, 0.6779, 0.0297])


def test_ur5_ik_numbers(ex):
    arm = robots.load("ur5")
    q = np.radians([20, -100, 80, -60, -70, 30])
    sols = analytic(arm, robots.fk(arm, q)[-1])
    assert len(sols) == value(ex, "ur5_ik_count") == 8
    assert math.degrees(q[2]) == pytest.approx(value(ex, "ur5_ik_which_q3"))
    assert any(abs(math.degrees(s[2]) + 80) < 1e-6 and abs(s[0] - q[0]) < 1e-9 and abs(s[4] - q[4]) < 1e-9 for s in sols)


def test_puma_wrist_singularity_number(ex):
    arm = robots.load("puma560")
    q = np.radians([20, 40, -170, 30, 0, 50])
    q2 = q.copy()
    q2[3], q2[5] = 0.0, math.radians(value(ex, "puma_wrist_singular_q6"))
    assert np.allclose(robots.fk(arm, q)[-1], robots.fk(arm, q2)[-1], atol=1e-12)


def test_velocity_and_statics_numbers(ex):
    arm = robots.load("planar2r")
    e = robots.ellipsoids(arm, np.radians([30, 60]))
    assert e.sigma[0] * e.sigma[1] == pytest.approx(value(ex, "planar2r_ellipse_area"), abs=5e-5)
    tau = robots.jacobian(arm, np.radians([30, 60]))[:3].T @ np.array([0.0, -10.0, 0.0])
    assert tau[0] == pytest.approx(value(ex, "planar2r_statics_tau1"), abs=5e-4)
    assert tau[1] == pytest.approx(value(ex, "planar2r_statics_tau2"), abs=1e-12)
    near = robots.ellipsoids(arm, np.radians([30, 2]))
    assert near.sigma_min == pytest.approx(value(ex, "planar2r_sigma_min"), abs=5e-6)
    Jv = expected_answer(ex["planar2r_Jv"]).value
    q1, q2 = symbolic.joint_symbols(arm)
    f = sp.lambdify((q1, q2), Jv.subs(symbolic.numeric_values(arm)))
    assert np.allclose(np.array(f(0.3, 0.9), dtype=float), robots.jacobian(arm, [0.3, 0.9])[:3], atol=1e-12)


def test_dh_convention_answers(ex):
    th, d, a, al = sp.symbols("theta d a alpha", real=True)
    general = expected_answer(ex["dh_general_modified"]).value
    assert sp.simplify(general - symbolic.dh_matrix(th, d, a, al, "modified")) == sp.zeros(4, 4)
    ur5m = robots.to_modified(robots.load("ur5"))
    assert math.degrees(ur5m.dh[1].alpha) == pytest.approx(value(ex, "ur5_modified_alpha1"))
    A2 = expected_answer(ex["ur5_modified_A2"]).value
    ours = symbolic.dh_matrices(ur5m)[1]
    q2 = symbolic.joint_symbols(ur5m)[1]
    assert sp.simplify(A2.subs(sp.Symbol("q2", real=True), q2) - ours) == sp.zeros(4, 4)
    assert len(robots.to_modified(robots.load("planar2r")).dh) == value(ex, "planar2r_modified_rows")
