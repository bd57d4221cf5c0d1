"""The planar 2R elbow arm (Spong 7.4.2, relative angles) built with sympy.physics.mechanics:
rigid bodies, frames and points, then ``LagrangesMethod`` -- an independent route to the same
equations of motion as ``robots.dynamics``.  Used as the reference in ``tests/test_dynamics.py``
and as the baseline of ``benchmarks/bench_dynamics.py``.
"""

from __future__ import annotations


def lagranges_equations(syms: dict):
    """(the two Euler-Lagrange equations as sympy expressions in mechanics' q(t), (q1(t), q2(t))).

    ``syms``: the symbols l1, lc1, lc2, m1, m2, I1, I2, g by name (gravity along -y)."""
    from sympy.physics import mechanics as me

    l1, lc1, lc2, m1, m2, I1, I2, g = (syms[k] for k in ("l1", "lc1", "lc2", "m1", "m2", "I1", "I2", "g"))
    q1, q2 = me.dynamicsymbols("q1 q2")
    N = me.ReferenceFrame("N")
    A = N.orientnew("A", "Axis", [q1, N.z])
    B = A.orientnew("B", "Axis", [q2, A.z])
    O = me.Point("O")
    O.set_vel(N, 0)
    C1, E = O.locatenew("C1", lc1 * A.x), O.locatenew("E", l1 * A.x)
    C2 = E.locatenew("C2", lc2 * B.x)
    for P, base, frame in ((C1, O, A), (E, O, A), (C2, E, B)):
        P.v2pt_theory(base, N, frame)
    b1 = me.RigidBody("b1", C1, A, m1, (me.inertia(A, 0, 0, I1), C1))
    b2 = me.RigidBody("b2", C2, B, m2, (me.inertia(B, 0, 0, I2), C2))
    b1.potential_energy = m1 * g * C1.pos_from(O).dot(N.y)
    b2.potential_energy = m2 * g * C2.pos_from(O).dot(N.y)
    lm = me.LagrangesMethod(me.Lagrangian(N, b1, b2), [q1, q2])
    return list(lm.form_lagranges_equations()), (q1, q2)
