"""Lessons 10-11 (trajectories and control, Newton-Euler vs Lagrange): every number an exercise
expects is recomputed here -- the polynomials by hand (Spong Sec. 5.5 boundary conditions), the
torques from Spong's closed-form 2R equations (Sec. 7.4.2), the tracking error by running the
controller on the model -- and the right answer is accepted, a listed wrong one rejected."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import robots
from lessons import load_lessons
from lessons.exercises import check_exercise, expected_answer
from tests.support.lesson_library import ex, library  # noqa: F401 - pytest fixtures


def value(ex, eid):
    return float(ex[eid].value)


def test_beyond_lessons_load_and_show_their_3d():
    by_title = {lesson.title: lesson for lesson in load_lessons()}
    assert {"Trajectories and control", "Newton-Euler vs Lagrange"} <= set(by_title)
    assert all("trajectory" in s.show for s in by_title["Trajectories and control"].steps)
    assert any("ik_ghosts" in s.show for s in by_title["Inverse kinematics"].steps)
    shown = {x for s in by_title["Velocity kinematics and statics"].steps for x in s.show}
    assert {"ellipsoids", "force"} <= shown


def test_cubic_and_quintic_numbers(ex):
    # cubic with q(0) = 0, q(2) = 1, zero end velocities: a2 = 3/T^2, a3 = -2/T^3 (hand solution)
    t = sp.Symbol("t", real=True)
    a0, a1, a2, a3 = sp.symbols("a0:4")
    q = a0 + a1 * t + a2 * t**2 + a3 * t**3
    sol = sp.solve([q.subs(t, 0), q.subs(t, 2) - 1, sp.diff(q, t).subs(t, 0), sp.diff(q, t).subs(t, 2)], [a0, a1, a2, a3])
    cubic_expr = q.subs(sol)
    assert sp.simplify(expected_answer(ex["cubic_polynomial"]).value - cubic_expr) == 0
    tr = robots.trajectory.cubic([0.0], [1.0], 2.0)
    ts = np.linspace(0, 2, 9)
    assert np.allclose(tr.q(ts)[:, 0], [float(cubic_expr.subs(t, x)) for x in ts], atol=1e-12)
    assert float(sp.diff(cubic_expr, t).subs(t, 1)) == pytest.approx(value(ex, "cubic_peak_velocity"))
    assert float(sp.diff(cubic_expr, t, 2).subs(t, 0)) == pytest.approx(value(ex, "cubic_start_acceleration"))
    s = t / 2
    quintic_expr = 10 * s**3 - 15 * s**4 + 6 * s**5
    assert float(sp.diff(quintic_expr, t).subs(t, 1)) == pytest.approx(value(ex, "quintic_peak_velocity"))
    assert robots.trajectory.quintic([0.0], [1.0], 2.0).qd(1.0)[0] == pytest.approx(value(ex, "quintic_peak_velocity"))
    assert check_exercise(ex["cubic_polynomial"], "0.75 t^2 - 0.25 t^3").correct
    assert not check_exercise(ex["cubic_polynomial"], "3/2*t^2 - t^3").correct


def test_control_numbers(ex):
    from robots.control import computed_torque, seed_model_2r

    omega = 10.0
    # critical damping: s^2 + Kd s + omega^2 has the double root -omega
    kd = value(ex, "computed_torque_kd")
    assert kd**2 - 4 * omega**2 == pytest.approx(0)
    arm = robots.load("planar2r")
    ref = robots.trajectory.quintic([0.0, 0.0], [1.2, -0.8], 1.5)
    good = computed_torque(arm, ref, omega=omega)
    eom, values = seed_model_2r()
    bad = computed_torque(arm, ref, model=eom, model_values=values, omega=omega)
    worst = np.degrees(np.abs(bad.error).max(axis=0))
    assert worst[1] == pytest.approx(value(ex, "seed_model_error"), abs=0.01)
    assert np.degrees(np.abs(good.error).max()) < 0.05 < worst[1] / 10
    assert check_exercise(ex["seed_model_error"], "1.86").correct


def _spong_2r(p, q, qd, qdd):
    """tau of the planar 2R from Spong's closed form (Sec. 7.4.2), relative angles, gravity along -y."""
    m1, m2, l1, lc1, lc2, I1, I2, g = (p[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g"))
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    d22 = m2 * lc2**2 + I2
    h = -m2 * l1 * lc2 * s2
    phi1 = (m1 * lc1 + m2 * l1) * g * math.cos(q[0]) + m2 * lc2 * g * math.cos(q[0] + q[1])
    phi2 = m2 * lc2 * g * math.cos(q[0] + q[1])
    tau1 = d11 * qdd[0] + d12 * qdd[1] + 2 * h * qd[0] * qd[1] + h * qd[1] ** 2 + phi1
    tau2 = d12 * qdd[0] + d22 * qdd[1] - h * qd[0] ** 2 + phi2
    return np.array([tau1, tau2]), np.array([[d11, d12], [d12, d22]]), np.array([phi1, phi2]), h


def test_newton_euler_numbers(ex):
    from robots.newton_euler import compare, in_base_frame

    arm = robots.load("planar2r")
    p = arm.parameters
    q, qd, qdd = [0.3, 0.8], [1.0, -0.5], [0.2, 0.4]
    tau, D, phi, h = _spong_2r(p, q, qd, qdd)
    assert tau[0] == pytest.approx(value(ex, "ne_tau1"), abs=5e-4)
    assert tau[1] == pytest.approx(value(ex, "el_tau2"), abs=5e-5)
    # the numbers printed in the el_tau2 prompt
    prompt = ex["el_tau2"].prompt
    for number in (f"{D[1, 0]:.4f}", f"{D[1, 1]:.4f}", f"{-h * qd[0]:.4f}", f"{phi[1]:.4f}"):
        assert number in prompt, number
    c = compare(arm, q, qd, qdd)
    assert np.allclose(c.tau_newton_euler, tau, atol=1e-9) and np.allclose(c.tau_lagrange, tau, atol=1e-9)
    assert in_base_frame(c.links[1], "omega")[2] == pytest.approx(qd[0] + qd[1])
    rest = compare(arm, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])
    assert in_base_frame(rest.links[1], "f")[1] == pytest.approx(value(ex, "ne_f2_rest"), abs=5e-4)
    assert p["m2"] * p["g"] == pytest.approx(value(ex, "ne_f2_rest"), abs=5e-4)
    # the lesson's pose is the exercise's state, in degrees
    steps = {s.title: s for lesson in load_lessons() for s in lesson.steps}
    assert np.allclose(steps["τ by Newton-Euler"].pose, q, atol=1e-5)
    assert check_exercise(ex["ne_omega2"], "q̇1 + q̇2").correct
    assert not check_exercise(ex["ne_omega2"], "qd2").correct
