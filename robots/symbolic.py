"""Symbolic kinematics (sympy) from the same robot file as the numeric side.

Joint variables are real symbols ``q1 .. qn``; parameters (``l1``, ``a2``, ``d5`` ...) keep
their names, so the results read like the textbook.  Every function is cached per robot:
derive once, then evaluate with :func:`numeric` (lambdify) in callbacks, never ``subs``.

>>> import robots, sympy as sp
>>> from robots import symbolic
>>> arm = robots.load("planar2r")
>>> T = symbolic.frames(arm)[-1]
>>> T[0, 3]
l1*cos(q1) + l2*cos(q1 + q2)
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from .expr import parse
from .model import Robot

__all__ = [
    "dh_matrix",
    "dh_matrices",
    "frames",
    "jacobian",
    "joint_symbols",
    "numeric_values",
    "parameter_symbols",
    "row_entries",
]


def dh_matrix(theta, d, a, alpha) -> sp.Matrix:
    """The standard DH homogeneous transform A = Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha).

    >>> th, d, a, al = sp.symbols("theta d a alpha")
    >>> dh_matrix(th, d, a, al)[0, :]
    Matrix([[cos(theta), -sin(theta)*cos(alpha), sin(alpha)*sin(theta), a*cos(theta)]])
    """
    ct, st, ca, sa = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0, sa, ca, d],
        [0, 0, 0, 1],
    ])


@lru_cache(maxsize=None)
def joint_symbols(arm: Robot) -> tuple[sp.Symbol, ...]:
    """(q1, ..., qn), real."""
    return tuple(sp.Symbol(f"q{k + 1}", real=True) for k in range(arm.n))


@lru_cache(maxsize=None)
def parameter_symbols(arm: Robot) -> dict[str, sp.Symbol]:
    """Parameter name -> positive-agnostic real symbol, in file order."""
    return {name: sp.Symbol(name, real=True) for name in arm.parameters}


def numeric_values(arm: Robot) -> dict[sp.Symbol, float]:
    """Parameter symbol -> default value, for ``subs`` at set-up time (never in callbacks)."""
    syms = parameter_symbols(arm)
    return {syms[k]: v for k, v in arm.parameters.items()}


@lru_cache(maxsize=None)
def row_entries(arm: Robot) -> tuple[tuple[sp.Expr, sp.Expr, sp.Expr, sp.Expr], ...]:
    """(theta_i, d_i, a_i, alpha_i) per DH row with the joint variable added: theta = q_k + offset."""
    syms = parameter_symbols(arm)
    q = joint_symbols(arm)
    out, k = [], 0
    for row in arm.dh:
        entries = {key: parse(row.source[key], set(syms)).to_sympy(syms) for key in ("theta", "d", "a", "alpha")}
        if row.joint == "R":
            entries["theta"] = q[k] + entries["theta"]
        elif row.joint == "P":
            entries["d"] = q[k] + entries["d"]
        k += row.joint is not None
        out.append(tuple(sp.nsimplify(entries[key]) if entries[key].is_number else entries[key]
                         for key in ("theta", "d", "a", "alpha")))
    return tuple(out)


@lru_cache(maxsize=None)
def dh_matrices(arm: Robot) -> tuple[sp.Matrix, ...]:
    """A_1 .. A_N, each a 4x4 sympy Matrix in q and the parameters."""
    return tuple(dh_matrix(*entries).applyfunc(_tidy) for entries in row_entries(arm))


@lru_cache(maxsize=None)
def frames(arm: Robot) -> tuple[sp.Matrix, ...]:
    """T_0^i for i = 0..N (T_0^0 = identity), trig-simplified (sums of angles combined)."""
    out = [sp.eye(4)]
    for A in dh_matrices(arm):
        out.append((out[-1] * A).applyfunc(_tidy))
    return tuple(out)


@lru_cache(maxsize=None)
def jacobian(arm: Robot) -> sp.Matrix:
    """Geometric Jacobian (6 x n), rows [v; omega], at the last frame origin, base frame."""
    T = frames(arm)
    o_n = T[-1][:3, 3]
    cols = []
    for i, row in enumerate(arm.dh):
        if row.joint is None:
            continue
        z, o = T[i][:3, 2], T[i][:3, 3]
        if row.joint == "R":
            cols.append((z.cross(o_n - o)).applyfunc(_tidy).col_join(z))
        else:
            cols.append(z.col_join(sp.zeros(3, 1)))
    return sp.Matrix.hstack(*cols)


def _tidy(expr: sp.Expr) -> sp.Expr:
    """Cheap simplification that keeps textbook forms: cos(q1)cos(q2) - sin(q1)sin(q2) -> cos(q1 + q2)."""
    if expr.is_number:
        return sp.nsimplify(expr) if expr.is_Float else expr
    return sp.trigsimp(sp.expand(expr)) if expr.count_ops() < 400 else expr
