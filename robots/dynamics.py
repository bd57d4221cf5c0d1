"""Manipulator dynamics in Spong's order: D(q), Christoffel symbols, C(q, q̇), g(q), τ — the façade.

    L = K - V,  K = ½ q̇ᵀ D(q) q̇
    d/dt ∂L/∂q̇_k - ∂L/∂q_k = τ_k
    c_ijk = ½ (∂d_kj/∂q_i + ∂d_ki/∂q_j - ∂d_ij/∂q_k),   C_kj = Σ_i c_ijk q̇_i,   φ_k = ∂V/∂q_k
    τ_k = Σ_j d_kj q̈_j + Σ_ij c_ijk q̇_i q̇_j + φ_k

(Spong, Hutchinson & Vidyasagar, Robot Modeling and Control, Sec. 7.3-7.5.)  One module per concept,
re-exported here under the names the lessons and the app use:

=========================================  ==================================================
:func:`euler_lagrange` (any D(q), V(q))    :mod:`robots.lagrange` (sympy)
:func:`derive` (a DH robot, every step)    :mod:`robots.derivation` (sympy)
:func:`numeric_dynamics`, :func:`rnea`     :mod:`robots.rigid_body` (numpy / plain floats,
and the recursive algorithms               no sympy: ``robots.rigid_body.model(arm)``)
:func:`to_latex_document`                  :func:`robots.printing.latex_document`
Newton-Euler next to Euler-Lagrange        :mod:`robots.newton_euler`
=========================================  ==================================================

Importing this module imports sympy (the symbolic half); numeric code should import
:mod:`robots.rigid_body` directly.  Indices are 0-based in Python (``eom.christoffel[i][j][k]``)
and 1-based in the printed formulas.

The façade's own example goes through both halves, from a robot file to the numbers at a pose
(the :func:`euler_lagrange` example is in :mod:`robots.lagrange`):

>>> import robots
>>> arm = robots.load("planar2r")
>>> d = derive(arm)                        # symbolic, every step
>>> d.D[1, 1]
I2 + lc2**2*m2
>>> at = {x: arm.parameters[x.name] for x in d.D[1, 1].free_symbols}
>>> round(float(d.D[1, 1].subs(at)), 7), round(float(numeric_dynamics(arm).D([0, 0])[1, 1]), 7)
(0.1706667, 0.1706667)
"""

from __future__ import annotations

from .derivation import Derivation, derive
from .lagrange import SIMPLIFY_MAX_OPS, EulerLagrange, Step, euler_lagrange
from .printing import latex_document as to_latex_document
from .rigid_body import DynamicsTerms, NumericDynamics, numeric_dynamics, rnea

__all__ = [
    "SIMPLIFY_MAX_OPS",
    "Derivation",
    "DynamicsTerms",
    "EulerLagrange",
    "NumericDynamics",
    "Step",
    "derive",
    "euler_lagrange",
    "numeric_dynamics",
    "rnea",
    "to_latex_document",
]
