"""Manipulator dynamics in Spong's order: D(q), Christoffel symbols, C(q, q̇), g(q), τ.

Symbolic (sympy, imported by this module, so ``import robots`` stays light):

    L = K - V,  K = ½ q̇ᵀ D(q) q̇
    d/dt ∂L/∂q̇_k - ∂L/∂q_k = τ_k
    c_ijk = ½ (∂d_kj/∂q_i + ∂d_ki/∂q_j - ∂d_ij/∂q_k),   C_kj = Σ_i c_ijk q̇_i,   φ_k = ∂V/∂q_k
    τ_k = Σ_j d_kj q̈_j + Σ_ij c_ijk q̇_i q̇_j + φ_k

(Spong, Hutchinson & Vidyasagar, Robot Modeling and Control, Sec. 7.3-7.4.)

* :func:`euler_lagrange` takes any D(q), V(q) and returns every step with its LaTeX.
* :func:`derive` builds D and V of a DH robot from its ``[[links]]`` mass data
  (D = Σ m_i J_vcᵢᵀ J_vcᵢ + J_ωᵢᵀ R_i I_i R_iᵀ J_ωᵢ, V = -Σ m_i gᵀ r_cᵢ), then calls it.
* :func:`numeric_dynamics` gives fast numpy D(q), C(q, q̇), g(q), τ for any robot (UR5 included)
  without sympy, from the Jacobians and their analytic derivatives; :func:`rnea` is a plain
  recursive Newton-Euler to check it against.
* :func:`to_latex_document` turns a derivation into a complete LaTeX document.

Indices are 0-based in Python (``eom.christoffel[i][j][k]``) and 1-based in the printed formulas.

>>> import sympy as sp
>>> q1, q2 = sp.symbols("q1 q2", real=True)
>>> eom = euler_lagrange(sp.Matrix([[2 + sp.cos(q2), 1], [1, 1]]), 0, [q1, q2])
>>> eom.qd, eom.christoffel[0][0][1]
((qd1, qd2), sin(q2)/2)
>>> eom.tau[1]
qd1**2*sin(q2)/2 + qdd1 + qdd2
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Sequence

import numpy as np
import sympy as sp

from .model import Robot

__all__ = [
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

#: Expressions with more operations than this are left as they are (trigsimp would take minutes).
SIMPLIFY_MAX_OPS = 400


# ---------------------------------------------------------------------------------------------
# Results


@dataclass(frozen=True)
class Step:
    """One line of a derivation, ready to show: a title, the LaTeX, and the sympy objects behind it."""

    title: str
    """What this step computes, in words ("Christoffel symbol c_121 = c_211")."""
    latex: str
    """Copy-paste LaTeX (no surrounding $): the general formula, its instance and the result."""
    kind: str
    """Stage of the pipeline: "lagrangian", "momentum", "time_derivative", "partial_q",
    "christoffel", "christoffel_zeros", "coriolis", "gravity", "equation", and for :func:`derive`
    "com", "velocity", "angular_velocity", "link_inertia", "inertia", "inertia_entry", "potential"."""
    symbol: str = ""
    """LaTeX of the left-hand side alone ("c_{121}", "d_{12}", "\\tau_{1}")."""
    formula: Any = None
    """The sympy expression before simplification (None when the step is only text)."""
    result: Any = None
    """The simplified sympy result (expression or Matrix)."""
    indices: tuple[int, ...] = ()
    """0-based indices the step is about ((i, j, k) for c_ijk, (k, j) for d_kj, (k,) for τ_k)."""
    link: int | None = None
    """0-based link (DH row) the term comes from, for highlighting it in 3D; None if all links."""


@dataclass(frozen=True)
class EulerLagrange:
    """Equations of motion D q̈ + C q̇ + g = τ, with every intermediate result."""

    q: tuple[sp.Symbol, ...]
    """Joint variables, as given."""
    qd: tuple[sp.Symbol, ...]
    """Joint velocity symbols (real), named from q: q1 -> qd1, x -> xd."""
    qdd: tuple[sp.Symbol, ...]
    """Joint acceleration symbols (real): q1 -> qdd1."""
    D: sp.ImmutableMatrix
    """(n, n) inertia matrix, simplified."""
    V: sp.Expr
    """Potential energy."""
    K: sp.Expr
    """Kinetic energy ½ q̇ᵀ D q̇."""
    L: sp.Expr
    """Lagrangian K - V."""
    christoffel: tuple[tuple[tuple[sp.Expr, ...], ...], ...]
    """christoffel[i][j][k] = c_ijk (0-based), symmetric in i, j."""
    C: sp.ImmutableMatrix
    """(n, n) with C[k, j] = Σ_i c_ijk q̇_i."""
    g: sp.ImmutableMatrix
    """(n, 1) gravity vector, g_k = φ_k = ∂V/∂q_k."""
    tau: sp.ImmutableMatrix
    """(n, 1) joint torques D q̈ + C q̇ + g."""
    steps: tuple[Step, ...]
    """The derivation in Spong's order."""
    symbol_names: dict = field(default_factory=dict, compare=False, repr=False)
    """Symbol -> LaTeX used in ``steps`` (dots on velocities and accelerations)."""

    @property
    def n(self) -> int:
        return len(self.q)


@dataclass(frozen=True)
class Derivation:
    """Dynamics of a DH robot from its link mass data: kinematics of each centre of mass, D, V, then
    :class:`EulerLagrange`.  Lists are per link (DH row), 0-based."""

    arm: Robot
    q: tuple[sp.Symbol, ...]
    r_c: tuple[sp.ImmutableMatrix, ...]
    """(3, 1) position of each link's centre of mass in frame 0."""
    J_v: tuple[sp.ImmutableMatrix, ...]
    """(3, n) J_vcᵢ: v_cᵢ = J_vcᵢ q̇ (the seed's V_C1, V_C2)."""
    J_w: tuple[sp.ImmutableMatrix, ...]
    """(3, n) J_ωᵢ: ω_i = J_ωᵢ q̇ (the seed's w1, w2)."""
    D_links: tuple[sp.ImmutableMatrix, ...]
    """(n, n) m_i J_vcᵢᵀ J_vcᵢ + J_ωᵢᵀ R_i I_i R_iᵀ J_ωᵢ, the share of link i in D."""
    D: sp.ImmutableMatrix
    V: sp.Expr
    eom: EulerLagrange
    steps: tuple[Step, ...]
    """Kinematics and energy steps, then ``eom.steps``."""

    @property
    def tau(self) -> sp.ImmutableMatrix:
        return self.eom.tau


# ---------------------------------------------------------------------------------------------
# Printing and simplification


def _latex(expr: Any, names: dict | None = None) -> str:
    """LaTeX with the team's printer (``robots.printing``) when it exists, else sympy's with dots."""
    try:
        from .printing import latex as team_latex  # written by another engineer; optional
    except ImportError:
        team_latex = None
    if team_latex is not None:
        try:
            return team_latex(expr, symbol_names=names) if names else team_latex(expr)
        except Exception:  # noqa: BLE001 - a printer bug must not break the derivation
            pass
    return sp.latex(expr, symbol_names=names or {})


def _simplify(expr: Any) -> Any:
    """Textbook form, fast: expand, then trigsimp (sums of angles combined); big expressions untouched."""
    expr = sp.sympify(expr)
    if expr.is_number:
        return expr
    if _too_big(expr):
        return expr
    e = sp.expand(expr)
    if not _has_trig_products(e):
        return e
    # Group the terms by their non-trig monomial (m2 l1 lc2 ...) and simplify each small, purely
    # trigonometric sum once (cached): ~5 ms each instead of ~0.2 s for trigsimp on the whole entry.
    groups: dict[sp.Expr, list[sp.Expr]] = {}
    for term in sp.Add.make_args(e):
        trig, rest = [], []
        for factor in sp.Mul.make_args(term):
            (trig if factor.has(sp.sin, sp.cos) or factor.is_number else rest).append(factor)
        groups.setdefault(sp.Mul(*rest), []).append(sp.Mul(*trig))
    return sp.Add(*(monomial * _trig_sum(sp.Add(*parts)) for monomial, parts in groups.items()))


def _too_big(expr: sp.Expr, limit: int = SIMPLIFY_MAX_OPS) -> bool:
    """More than ``limit`` nodes (cheaper than count_ops, which is slow on big trees)."""
    for count, _ in enumerate(sp.preorder_traversal(expr)):
        if count > limit:
            return True
    return False


@lru_cache(maxsize=4096)
def _trig_sum(e: sp.Expr) -> sp.Expr:
    """A purely trigonometric sum (cos q1 cos(q1+q2) + sin q1 sin(q1+q2)) in its shortest form (cos q2)."""
    if not _has_trig_products(e):
        return e
    out = _products_to_sums(e)  # sin q1 sin(q1+q2) + cos q1 cos(q1+q2) -> cos q2, sin^2 + cos^2 -> 1
    candidates = [out, e]
    if any(_multiple_angle(f.args[0]) for f in out.atoms(sp.sin, sp.cos)) and not _too_big(e, 60):
        candidates.insert(0, sp.fu(e))  # cos(2 q2) is rarely the textbook's form: try sin^2 q2 too
    return min(candidates, key=sp.count_ops)


def _products_to_sums(e: sp.Expr) -> sp.Expr:
    """Rewrite a sum of products of sines and cosines as a linear combination of sin/cos of sums of
    angles (what sympy's TR8 does, ~10x cheaper: no tree rewriting, just the four identities)."""
    acc: dict[tuple[str, sp.Expr], sp.Expr] = {}
    for term in sp.Add.make_args(e):
        series = [(sp.S.One, "1", sp.S.Zero)]          # (coefficient, "cos" | "sin" | "1", argument)
        for factor in sp.Mul.make_args(term):
            base, exp = factor.as_base_exp()
            if isinstance(base, (sp.sin, sp.cos)) and exp.is_Integer and exp > 0:
                kind = "sin" if isinstance(base, sp.sin) else "cos"
                for _ in range(int(exp)):
                    series = [x for c, k, a in series for x in _times(c, k, a, kind, base.args[0])]
            else:
                series = [(c * factor, k, a) for c, k, a in series]
        for c, k, a in series:
            if k == "1" or (k == "cos" and a == 0):
                key = ("1", sp.S.Zero)
            elif k == "sin" and a == 0:
                continue
            else:
                if a.could_extract_minus_sign():
                    a, c = -a, (-c if k == "sin" else c)
                key = (k, a)
            acc[key] = acc.get(key, sp.S.Zero) + c
    out = []
    for (k, a), c in acc.items():
        c = sp.expand(c)
        if c != 0:
            out.append(c if k == "1" else c * (sp.sin(a) if k == "sin" else sp.cos(a)))
    return sp.Add(*out)


def _times(c, k, a, kind, b):
    """(c * k(a)) * kind(b) as a list of (coefficient, kind, argument)."""
    half = c / 2
    if k == "1":
        return [(c, kind, b)]
    if k == "cos" and kind == "cos":
        return [(half, "cos", a - b), (half, "cos", a + b)]
    if k == "sin" and kind == "sin":
        return [(half, "cos", a - b), (-half, "cos", a + b)]
    if k == "sin":                                     # sin a cos b
        return [(half, "sin", a + b), (half, "sin", a - b)]
    return [(half, "sin", a + b), (-half, "sin", a - b)]   # cos a sin b


def _multiple_angle(arg: sp.Expr) -> bool:
    return any(c.is_Integer and abs(c) > 1 for c in arg.as_coefficients_dict().values())


def _common_factor(coefficients: Sequence[sp.Expr], variables: Sequence[sp.Symbol]) -> sp.Expr:
    """Σ c_i x_i, written h (x_1 + x_2) when the nonzero c_i are all ±h (Spong's C_12 = h (q̇1 + q̇2))."""
    terms = [(c, x) for c, x in zip(coefficients, variables) if c != 0]
    if len(terms) > 1:
        h = terms[0][0]
        if all(c == h or c == -h for c, _ in terms):
            return h * sp.Add(*(x if c == h else -x for c, x in terms))
    return sp.Add(*(c * x for c, x in terms))


def _has_trig_products(e: sp.Expr) -> bool:
    """True if an expanded expression multiplies or raises trig functions (linear ones need no trigsimp)."""
    for term in sp.Add.make_args(e):
        count = 0
        for factor in sp.Mul.make_args(term):
            base, exp = factor.as_base_exp()
            if isinstance(base, (sp.sin, sp.cos)):
                count += exp if exp.is_Integer and exp > 0 else 2
            elif factor.has(sp.sin, sp.cos):
                return True
        if count > 1:
            return True
    return False


def _collect(expr: sp.Expr, syms: Sequence[sp.Symbol]) -> sp.Expr:
    """Group by the masses (m1 lc1² + m2 (l1² + ...)): the textbook's layout."""
    syms = [s for s in syms if isinstance(s, sp.Symbol) and expr.has(s)]
    return sp.collect(expr, syms) if syms else expr


def _rate_names(q: Sequence[sp.Symbol], taken: set[str]) -> tuple[list[str], list[str]]:
    """Names for q̇ and q̈ from each q's name (q1 -> qd1/qdd1, x -> xd/xdd), avoiding clashes."""
    out_d, out_dd = [], []
    for s in q:
        m = re.fullmatch(r"([A-Za-z]+)(_?\{?[0-9]+\}?)", s.name)
        base, sub = (m.group(1), m.group(2)) if m else (s.name, "")
        for extra in ("", "_", "__", "___"):
            nd, ndd = f"{base}d{extra}{sub}", f"{base}dd{extra}{sub}"
            if nd not in taken and ndd not in taken:
                break
        else:  # pragma: no cover - four clashing names in a row
            raise ValueError(f"cannot name the velocity of {s.name}: qd-style names are all taken")
        taken |= {nd, ndd}
        out_d.append(nd)
        out_dd.append(ndd)
    return out_d, out_dd


def _dot_latex(sym: sp.Symbol, dots: str) -> str:
    """\\dot{q}_{1} for q1 (the LaTeX of q with its base letter dotted)."""
    text = sp.latex(sym)
    m = re.fullmatch(r"(\\?[A-Za-z]+)(_\{.*\})?", text)
    if m:
        return rf"\{dots}{{{m.group(1)}}}{m.group(2) or ''}"
    return rf"\{dots}{{{text}}}"


# ---------------------------------------------------------------------------------------------
# Euler-Lagrange from D(q), V(q)


def euler_lagrange(D: Any, V: Any, q: Sequence[sp.Symbol]) -> EulerLagrange:
    """Equations of motion from the inertia matrix D(q) and potential energy V(q), step by step.

    D: (n, n) sympy Matrix in q (symmetric); V: sympy expression; q: n sympy Symbols.
    Velocity and acceleration symbols are new real Symbols named from q (q1 -> qd1, qdd1).

    >>> import sympy as sp
    >>> x = sp.Symbol("x", real=True)
    >>> m, k = sp.symbols("m k", positive=True)
    >>> eom = euler_lagrange(sp.Matrix([[m]]), k * x**2 / 2, [x])    # mass on a spring
    >>> eom.tau[0], eom.qdd
    (k*x + m*xdd, (xdd,))
    >>> [s.kind for s in eom.steps][:4]
    ['lagrangian', 'momentum', 'time_derivative', 'partial_q']
    """
    return _euler_lagrange(D, V, q, _simplify)


def _euler_lagrange(D: Any, V: Any, q: Sequence[sp.Symbol], _simplify) -> EulerLagrange:
    q = tuple(q)
    n = len(q)
    if not all(isinstance(s, sp.Symbol) for s in q):
        raise TypeError(f"q must be sympy Symbols, got {q!r}")
    if len(set(q)) != n:
        raise ValueError(f"q has repeated symbols: {q!r}")
    D = sp.Matrix(D)
    if D.shape != (n, n):
        raise ValueError(f"D must be {n} x {n} for {n} joint variables, got {D.shape[0]} x {D.shape[1]}")
    asym = [sp.expand(D[i, j] - D[j, i]) for i in range(n) for j in range(i + 1, n) if D[i, j] != D[j, i]]
    asym = [e for e in asym if e != 0]
    if asym and any(sp.simplify(e) != 0 for e in asym):
        raise ValueError("D must be symmetric")
    V = sp.sympify(V)
    taken = {s.name for s in D.free_symbols | V.free_symbols | set(q)}
    names_d, names_dd = _rate_names(q, taken)
    qd = tuple(sp.Symbol(s, real=True) for s in names_d)
    qdd = tuple(sp.Symbol(s, real=True) for s in names_dd)
    names = {}
    for s, a, b in zip(q, qd, qdd):
        names[a] = _dot_latex(s, "dot")
        names[b] = _dot_latex(s, "ddot")

    def tex(e):
        return _latex(e, names)

    idx = (lambda *ks: "".join(str(k + 1) for k in ks)) if n < 10 else (lambda *ks: ",".join(str(k + 1) for k in ks))
    qt = [tex(s) for s in q]
    D = D.applyfunc(_simplify)
    steps: list[Step] = []
    qd_vec = sp.Matrix(qd)

    # 1. Lagrangian
    K = sp.expand((qd_vec.T * D * qd_vec)[0, 0] / 2)
    L = K - V
    steps.append(Step("Lagrangian L = K - V", r"L = K - V = \frac{1}{2}\sum_{i,j} d_{ij}(q)\,\dot{q}_i \dot{q}_j - V(q) = "
                      + tex(L), "lagrangian", "L", K - V, L))

    # 2. dL/dqd_k = sum_j d_kj qd_j
    p = [sp.diff(L, qd[k]) for k in range(n)]
    for k in range(n):
        sym = rf"\frac{{\partial L}}{{\partial {names[qd[k]]}}}"
        steps.append(Step(f"Generalised momentum dL/d{qd[k].name}", sym + rf" = \sum_j d_{{{idx(k)}j}}\,\dot{{q}}_j = "
                          + tex(sum(D[k, j] * qd[j] for j in range(n))), "momentum", sym, p[k],
                          sum(D[k, j] * qd[j] for j in range(n)), (k,)))

    # 3. d/dt dL/dqd_k = sum_j d_kj qdd_j + sum_ij (dd_kj/dq_i) qd_i qd_j
    dD = [D.applyfunc(lambda e, s=s: _simplify(sp.diff(e, s))) for s in q]  # dD[i][k, j] = d d_kj / d q_i
    for k in range(n):
        raw = sum(D[k, j] * qdd[j] for j in range(n)) + sum(dD[i][k, j] * qd[i] * qd[j] for i in range(n) for j in range(n))
        res = sum(D[k, j] * qdd[j] for j in range(n)) + sum(
            _simplify(sum(dD[i][k, j] for (i, j) in {(a, b), (b, a)})) * qd[a] * qd[b] for a in range(n) for b in range(a, n))
        sym = rf"\frac{{d}}{{dt}}\frac{{\partial L}}{{\partial {names[qd[k]]}}}"
        steps.append(Step(f"Time derivative d/dt dL/d{qd[k].name}", sym + rf" = \sum_j d_{{{idx(k)}j}}\,\ddot{{q}}_j + \sum_{{i,j}}"
                          rf" \frac{{\partial d_{{{idx(k)}j}}}}{{\partial q_i}}\dot{{q}}_i \dot{{q}}_j = " + tex(res),
                          "time_derivative", sym, raw, res, (k,)))

    # 4. dL/dq_k = 1/2 sum_ij (dd_ij/dq_k) qd_i qd_j - dV/dq_k
    phi = [_simplify(sp.diff(V, s)) for s in q]
    for k in range(n):
        kin = sum(_simplify(dD[k][a, b] * (1 if a == b else 2) / 2) * qd[a] * qd[b] for a in range(n) for b in range(a, n))
        res = kin - phi[k]
        sym = rf"\frac{{\partial L}}{{\partial {qt[k]}}}"
        steps.append(Step(f"Partial derivative dL/d{q[k].name}", sym + r" = \frac{1}{2}\sum_{i,j} \frac{\partial d_{ij}}{\partial "
                          + qt[k] + r"}\dot{q}_i \dot{q}_j - \frac{\partial V}{\partial " + qt[k] + "} = " + tex(res),
                          "partial_q", sym, sp.diff(L, q[k]), res, (k,)))

    # 5. Christoffel symbols
    c = [[[sp.S.Zero] * n for _ in range(n)] for _ in range(n)]
    zeros = []
    for k in range(n):
        for i in range(n):
            for j in range(i, n):
                a, b, cc = dD[i][k, j], dD[j][k, i], dD[k][i, j]
                raw = (a + b - cc) / 2
                val = _simplify(raw)
                c[i][j][k] = c[j][i][k] = val
                sym = f"c_{{{idx(i, j, k)}}}" + (f" = c_{{{idx(j, i, k)}}}" if i != j else "")
                general = (rf"\frac{{1}}{{2}}\left(\frac{{\partial d_{{{idx(k, j)}}}}}{{\partial {qt[i]}}} + "
                           rf"\frac{{\partial d_{{{idx(k, i)}}}}}{{\partial {qt[j]}}} - \frac{{\partial d_{{{idx(i, j)}}}}}{{\partial {qt[k]}}}\right)")
                instance = rf"\frac{{1}}{{2}}\left(({tex(a)}) + ({tex(b)}) - ({tex(cc)})\right)"
                title = f"Christoffel symbol c_{idx(i, j, k)}" + (f" = c_{idx(j, i, k)}" if i != j else "")
                steps.append(Step(title, f"{sym} = {general} = {instance} = {tex(val)}", "christoffel", sym, raw, val, (i, j, k)))
                if val == 0:
                    zeros.append((i, j, k))
    if zeros:
        listed = ", ".join(f"c_{{{idx(i, j, k)}}}" + (f" = c_{{{idx(j, i, k)}}}" if i != j else "") for i, j, k in zeros)
        steps.append(Step(f"Zero Christoffel symbols ({len(zeros)} of {n * n * (n + 1) // 2} independent)",
                          listed + r" = 0 \quad (c_{ijk} = c_{jik})", "christoffel_zeros", "",
                          None, None))

    # 6. C(q, qd)
    C = sp.Matrix(n, n, lambda k, j: _common_factor([c[i][j][k] for i in range(n)], qd))
    steps.append(Step("Coriolis and centrifugal matrix C(q, q̇)", r"C_{kj} = \sum_i c_{ijk}\,\dot{q}_i, \quad C(q, \dot{q}) = " + tex(C),
                      "coriolis", "C", None, C))

    # 7. gravity terms phi_k
    for k in range(n):
        sym = rf"\phi_{{{idx(k)}}}"
        steps.append(Step(f"Gravity term phi_{idx(k)}", sym + rf" = \frac{{\partial V}}{{\partial {qt[k]}}} = " + tex(phi[k]),
                          "gravity", sym, sp.diff(V, q[k]), phi[k], (k,)))
    g = sp.Matrix(phi)

    # 8. the equations of motion
    tau = []
    for k in range(n):
        inertial = sum(D[k, j] * qdd[j] for j in range(n))
        quad = sum((c[a][a][k] if a == b else 2 * c[a][b][k]) * qd[a] * qd[b] for a in range(n) for b in range(a, n))
        tau.append(inertial + quad + phi[k])
        sym = rf"\tau_{{{idx(k)}}}"
        general = rf"\sum_j d_{{{idx(k)}j}}\,\ddot{{q}}_j + \sum_{{i,j}} c_{{ij{idx(k)}}}\,\dot{{q}}_i \dot{{q}}_j + \phi_{{{idx(k)}}}"
        steps.append(Step(f"Equation of motion for joint {k + 1}", f"{sym} = {general} = {tex(tau[-1])}", "equation", sym,
                          None, tau[-1], (k,)))
    return EulerLagrange(q=q, qd=qd, qdd=qdd, D=sp.ImmutableMatrix(D), V=V, K=K, L=L,
                         christoffel=tuple(tuple(tuple(row) for row in plane) for plane in c),
                         C=sp.ImmutableMatrix(C), g=sp.ImmutableMatrix(g), tau=sp.ImmutableMatrix(tau),
                         steps=tuple(steps), symbol_names=names)


# ---------------------------------------------------------------------------------------------
# D and V of a DH robot


def _frames(arm: Robot, simp) -> list[sp.Matrix]:
    """T_0^i, i = 0..N, as :func:`robots.symbolic.frames` but with this module's cheaper simplifier
    (the dynamics derivation must stay well under a second; tests check both agree)."""
    from . import symbolic

    out = [sp.eye(4)]
    for entries in symbolic.row_entries(arm):
        out.append((out[-1] * symbolic.dh_matrix(*entries)).applyfunc(simp))
    return out


def _require_dynamics_data(arm: Robot) -> None:
    if arm.links is None:
        raise ValueError(f"{arm.name}: no [[links]] mass data in {arm.path or 'the robot file'}; dynamics needs one "
                         "[[links]] table (mass, com, inertia) per DH row")
    if arm.gravity is None:
        raise ValueError(f"{arm.name}: no gravity vector in {arm.path or 'the robot file'}; write e.g. gravity = [0, 0, \"-g\"] "
                         "(or [0, 0, 0] for none)")


@lru_cache(maxsize=None)
def derive(arm: Robot, *, simplify: bool = True) -> Derivation:
    """Symbolic dynamics of a DH robot from its ``[[links]]`` data (Spong 7.4), every step kept.

    simplify=False skips the trigonometric simplification (faster for mid-size arms, results not in
    textbook form).  For the UR5 the symbolic route takes minutes either way (the Christoffel symbols
    of its 113k-operation D): use :func:`numeric_dynamics` for numbers.

    >>> import robots
    >>> d = derive(robots.load("planar2r"))
    >>> d.D[1, 1]
    I2 + lc2**2*m2
    >>> d.eom.christoffel[0][1][0]      # c_121 = -m2 l1 lc2 sin q2  (Spong's h)
    -l1*lc2*m2*sin(q2)
    """
    from . import symbolic
    from .expr import parse

    _require_dynamics_data(arm)
    simp = _simplify if simplify else (lambda e: e)
    syms = symbolic.parameter_symbols(arm)
    names = set(syms)
    q = symbolic.joint_symbols(arm)
    T = _frames(arm, simp)
    n = arm.n

    def sym(text):
        return parse(str(text), names).to_sympy(syms)

    gvec = sp.Matrix([sym(t) for t in arm.gravity_source])
    rows = arm.joint_rows
    steps: list[Step] = []
    r_c, J_v, J_w, D_links, masses, P = [], [], [], [], [], []
    qd_names = {s: _dot_latex(s, "dot") for s in q}
    qd_vec_tex = r"\begin{bmatrix}" + r" \\ ".join(qd_names[s] for s in q) + r"\end{bmatrix}"
    for b, link in enumerate(arm.links):
        label = b + 1
        m = sym(link.source["mass"])
        masses.extend(m.free_symbols)
        com = sp.Matrix([sym(t) for t in link.source["com"]] + [1])
        I_local = sp.Matrix(3, 3, lambda r, c: sym(link.source["inertia"][r][c]))
        r = (T[b + 1] * com)[:3, 0].applyfunc(simp)
        Jv = sp.Matrix(3, n, lambda i, k: simp(sp.diff(r[i], q[k])))
        Jw = sp.zeros(3, n)
        for k, row in enumerate(rows):
            if row <= b and arm.dh[row].joint == "R":
                Jw[:, k] = T[row][:3, 2]
        R = T[b + 1][:3, :3]
        I0 = (R * I_local * R.T).applyfunc(simp) if I_local != sp.zeros(3, 3) else sp.zeros(3, 3)
        Db = (m * Jv.T * Jv + Jw.T * I0 * Jw).applyfunc(simp)
        Pb = -m * (gvec.T * r)[0, 0]
        r_c.append(sp.ImmutableMatrix(r))
        J_v.append(sp.ImmutableMatrix(Jv))
        J_w.append(sp.ImmutableMatrix(Jw))
        D_links.append(sp.ImmutableMatrix(Db))
        P.append(Pb)
        steps.append(Step(f"Centre of mass of link {label}", rf"r_{{c{label}}} = T_0^{{{label}}}\,\bar r_{{c{label}}} = " + _latex(r),
                          "com", f"r_{{c{label}}}", T[b + 1] * com, r, (b,), b))
        steps.append(Step(f"Velocity of the centre of mass of link {label}",
                          rf"v_{{c{label}}} = J_{{v_{{c{label}}}}}\dot{{q}} = " + _latex(Jv) + qd_vec_tex,
                          "velocity", f"v_{{c{label}}}", None, Jv, (b,), b))
        steps.append(Step(f"Angular velocity of link {label}",
                          rf"\omega_{{{label}}} = J_{{\omega_{{{label}}}}}\dot{{q}} = " + _latex(Jw) + qd_vec_tex,
                          "angular_velocity", rf"\omega_{{{label}}}", None, Jw, (b,), b))
        steps.append(Step(f"Share of link {label} in D(q)",
                          rf"m_{{{label}}} J_{{v_{{c{label}}}}}^T J_{{v_{{c{label}}}}} + J_{{\omega_{{{label}}}}}^T R_{{{label}}} I_{{{label}}}"
                          rf" R_{{{label}}}^T J_{{\omega_{{{label}}}}} = " + _latex(Db),
                          "link_inertia", f"D_{{{label}}}", None, Db, (b,), b))
    D = sp.zeros(n, n)
    for Db in D_links:
        D += Db
    D_raw = D
    D = D.applyfunc(lambda e: _collect(simp(e), masses))
    steps.append(Step("Inertia matrix D(q)", r"K = \frac{1}{2}\dot{q}^T D(q)\,\dot{q}, \quad D(q) = \sum_i m_i J_{v_{ci}}^T J_{v_{ci}}"
                      r" + J_{\omega_i}^T R_i I_i R_i^T J_{\omega_i} = " + _latex(D), "inertia", "D", D_raw, D))
    for k in range(n):
        for j in range(k, n):
            lhs = f"d_{{{k + 1}{j + 1}}}" + (f" = d_{{{j + 1}{k + 1}}}" if j != k else "")
            steps.append(Step(f"Entry d_{k + 1}{j + 1} of D(q)", f"{lhs} = {_latex(D[k, j])}", "inertia_entry",
                              f"d_{{{k + 1}{j + 1}}}", D_raw[k, j], D[k, j], (k, j)))
    V = sp.factor_terms(_collect(simp(sum(P)), masses))
    steps.append(Step("Potential energy V(q)", r"V = -\sum_i m_i\, g^T r_{ci}, \quad g = " + _latex(gvec.T) + r"^T, \quad V = "
                      + _latex(V), "potential", "V", sum(P), V))
    eom = _euler_lagrange(D, V, q, simp)
    return Derivation(arm=arm, q=q, r_c=tuple(r_c), J_v=tuple(J_v), J_w=tuple(J_w), D_links=tuple(D_links),
                      D=sp.ImmutableMatrix(D), V=V, eom=eom, steps=tuple(steps) + eom.steps)


# ---------------------------------------------------------------------------------------------
# Numeric dynamics (numpy, no sympy)


@dataclass(frozen=True)
class DynamicsTerms:
    """D, C and g at one state, computed together."""

    D: np.ndarray
    """(n, n) inertia matrix."""
    C: np.ndarray
    """(n, n) Coriolis/centrifugal matrix (Christoffel form)."""
    g: np.ndarray
    """(n,) gravity torques."""
    dD: np.ndarray
    """(n, n, n) dD[i, k, j] = ∂d_kj/∂q_i."""


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis with broadcasting (np.cross is ~10x slower on small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for two 3-vectors (np.cross costs ~16 us on 3-vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])



@dataclass(frozen=True, eq=False)
class NumericDynamics:
    """Fast numeric D(q), C(q, q̇), g(q), τ of a DH robot; build with :func:`numeric_dynamics`.

    D = Σ_b m_b J_vbᵀ J_vb + J_ωbᵀ I0_b J_ωb from the geometric Jacobians of each centre of mass;
    ∂D/∂q_l from the analytic derivatives of the Jacobian columns
    (∂J_k/∂q_l = z_l × J_k for l < k, z_k × J_l for l ≥ k, revolute); C from the Christoffel symbols.
    """

    arm: Robot
    masses: np.ndarray
    """(N,) kg per DH row."""
    coms: np.ndarray
    """(N, 3) centre of mass in frame b+1."""
    inertias: np.ndarray
    """(N, 3, 3) about the centre of mass, frame b+1 axes."""
    gravity: np.ndarray
    """(3,) gravity vector in frame 0."""
    _rows: np.ndarray = field(repr=False)
    _revolute: np.ndarray = field(repr=False)
    _moves: np.ndarray = field(repr=False)
    _lower: np.ndarray = field(repr=False)
    _upper: np.ndarray = field(repr=False)

    def _kin(self, q):
        from .kinematics import fk

        T = fk(self.arm, q)
        R = T[1:, :3, :3]
        p = np.einsum("bij,bj->bi", R, self.coms) + T[1:, :3, 3]
        z = T[self._rows, :3, 2]
        o = T[self._rows, :3, 3]
        mv = self._moves[..., None]
        rev = self._revolute[None, :, None]
        Jv = np.where(rev, _cross(z[None], p[:, None] - o[None]), z[None]) * mv   # (N, n, 3), column k
        Jw = np.where(rev, z[None], 0.0) * mv
        I0 = R @ self.inertias @ R.transpose(0, 2, 1)
        return z, Jv, Jw, I0

    def D(self, q: Sequence[float]) -> np.ndarray:
        """(n, n) inertia matrix at q."""
        _, Jv, Jw, I0 = self._kin(q)
        return self._D(Jv, Jw, I0)

    def _D(self, Jv, Jw, I0):
        mJv = Jv * self.masses[:, None, None]
        return np.einsum("bki,bji->kj", mJv, Jv) + np.einsum("bki,bil,bjl->kj", Jw, I0, Jw)

    def g(self, q: Sequence[float]) -> np.ndarray:
        """(n,) gravity torques g_k = ∂V/∂q_k = -Σ_b m_b J_vbᵀ g_vec."""
        _, Jv, _, _ = self._kin(q)
        return self._g(Jv)

    def _g(self, Jv):
        return -np.einsum("b,bki,i->k", self.masses, Jv, self.gravity)

    def dD(self, q: Sequence[float]) -> np.ndarray:
        """(n, n, n) with dD[i, k, j] = ∂d_kj/∂q_i."""
        return self._dD(*self._kin(q))

    def _dD(self, z, Jv, Jw, I0):
        N, n = Jv.shape[0], Jv.shape[1]
        # dJv[b, l, k] = d(column k of J_vb)/dq_l ; dJw likewise (batched matmuls: a few us each)
        dJv = self._lower * _cross(z[None, :, None], Jv[:, None, :]) + self._upper * _cross(z[None, None, :], Jv[:, :, None])
        dJw = self._lower * _cross(z[None, :, None], Jw[:, None, :])
        W = Jw @ I0                                      # W[b, j] = I0_b J_wb column j (I0 symmetric)
        X = (dJv * self.masses[:, None, None, None]).reshape(N, n * n, 3) @ Jv.transpose(0, 2, 1)
        Y = dJw.reshape(N, n * n, 3) @ W.transpose(0, 2, 1)
        # d(R I R^T)/dq_l = S(w_l) I0 - I0 S(w_l):  J_k^T (.) J_j = w_l . (W_j x J_k + W_k x J_j)
        P = _cross(W[:, :, None], Jw[:, None, :])
        Z = Jw @ (P + P.transpose(0, 2, 1, 3)).reshape(N, n * n, 3).transpose(0, 2, 1)
        XY = (X + Y).sum(0).reshape(n, n, n)
        return XY + XY.transpose(0, 2, 1) + Z.sum(0).reshape(n, n, n)

    def terms(self, q: Sequence[float], qd: Sequence[float]) -> DynamicsTerms:
        """D, C, g (and ∂D/∂q) at one state, sharing the kinematics."""
        z, Jv, Jw, I0 = self._kin(q)
        dD = self._dD(z, Jv, Jw, I0)
        return DynamicsTerms(self._D(Jv, Jw, I0), _christoffel_C(dD, np.asarray(qd, float)), self._g(Jv), dD)

    def C(self, q: Sequence[float], qd: Sequence[float]) -> np.ndarray:
        """(n, n) C(q, q̇) with C_kj = Σ_i c_ijk q̇_i."""
        return _christoffel_C(self.dD(q), np.asarray(qd, float))

    def christoffel(self, q: Sequence[float]) -> np.ndarray:
        """(n, n, n) c[i, j, k] = c_ijk."""
        dD = self.dD(q)
        return 0.5 * (dD.transpose(0, 2, 1) + dD.transpose(2, 0, 1) - dD.transpose(1, 2, 0))

    def tau(self, q: Sequence[float], qd: Sequence[float], qdd: Sequence[float]) -> np.ndarray:
        """(n,) D q̈ + C q̇ + g."""
        t = self.terms(q, qd)
        return t.D @ np.asarray(qdd, float) + t.C @ np.asarray(qd, float) + t.g

    def bias(self, q: Sequence[float], qd: Sequence[float], *, gravity: bool = True) -> np.ndarray:
        """(n,) C q̇ + g (g left out when gravity=False)."""
        t = self.terms(q, qd)
        return t.C @ np.asarray(qd, float) + (t.g if gravity else 0.0)

    def forward(self, q: Sequence[float], qd: Sequence[float], tau: Sequence[float], *, gravity: bool = True) -> np.ndarray:
        """(n,) q̈ = D⁻¹ (τ - C q̇ - g)."""
        return np.linalg.solve(self.D(q), np.asarray(tau, float) - self.bias(q, qd, gravity=gravity))

    def energy(self, q: Sequence[float], qd: Sequence[float], *, gravity: bool = True) -> tuple[float, float]:
        """(K, V) with K = ½ q̇ᵀ D q̇, V = -Σ m_b g_vecᵀ r_cb."""
        from .kinematics import fk

        qd = np.asarray(qd, float)
        K = 0.5 * qd @ self.D(q) @ qd
        if not gravity:
            return float(K), 0.0
        T = fk(self.arm, q)
        p = np.einsum("bij,bj->bi", T[1:, :3, :3], self.coms) + T[1:, :3, 3]
        return float(K), float(-self.masses @ (p @ self.gravity))


def _christoffel_C(dD: np.ndarray, qd: np.ndarray) -> np.ndarray:
    # C[k, j] = 1/2 sum_i (dD[i,k,j] + dD[j,k,i] - dD[k,i,j]) qd_i
    Ddot = np.tensordot(qd, dD, axes=(0, 0))            # sum_i dD[i,k,j] qd_i
    M2 = (dD @ qd).T                                     # [k, j] = sum_i dD[j,k,i] qd_i
    M3 = np.einsum("kij,i->kj", dD, qd)
    return 0.5 * (Ddot + M2 - M3)


@lru_cache(maxsize=None)
def numeric_dynamics(arm: Robot) -> NumericDynamics:
    """Numeric dynamics of a robot with ``[[links]]`` data, built once per robot (cached).

    >>> import robots, numpy as np
    >>> dyn = numeric_dynamics(robots.load("planar2r"))
    >>> D = dyn.D([0.0, 0.0])         # d22 = m2 lc2^2 + I2 = 0.8 * 0.16 + 0.0426667
    >>> round(float(D[1, 1]), 6), dyn.g([0.0, 0.0]).shape
    (0.170667, (2,))
    """
    _require_dynamics_data(arm)
    rows = np.array(arm.joint_rows)
    n, N = arm.n, len(arm.dh)
    revolute = np.array([arm.dh[r].joint == "R" for r in rows])
    moves = rows[None, :] <= np.arange(N)[:, None]
    l_idx, k_idx = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    # (1, n, n, 1) float masks over (l, k): z_l x J_k when joint l comes before k (it turns column k),
    # z_k x J_l when l >= k (the lever arm of revolute column k changes)
    lower = ((l_idx < k_idx) & revolute[:, None]).astype(float)[None, :, :, None]
    upper = ((l_idx >= k_idx) & revolute[None, :]).astype(float)[None, :, :, None]
    return NumericDynamics(
        arm=arm,
        masses=np.array([link.mass for link in arm.links], float),
        coms=np.array([link.com for link in arm.links], float),
        inertias=np.array([link.inertia for link in arm.links], float),
        gravity=np.array(arm.gravity, float),
        _rows=rows, _revolute=revolute, _moves=moves, _lower=lower, _upper=upper)


def rnea(arm: Robot, q: Sequence[float], qd: Sequence[float], qdd: Sequence[float], *, gravity: bool = True) -> np.ndarray:
    """Joint forces τ (n,) by the recursive Newton-Euler algorithm, all vectors in frame 0.

    Plain and independent of the Lagrangian route: forward pass for the angular velocity and
    acceleration and the linear acceleration of every body (base accelerated by -g to include
    gravity), backward pass for forces and moments; τ is the moment (revolute) or force
    (prismatic) along the joint axis.

    >>> import robots
    >>> arm = robots.load("planar2r")
    >>> [round(float(t), 4) for t in rnea(arm, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])]   # g (m1 lc1 + m2 (l1 + lc2)), g m2 lc2
    [15.8922, 3.1392]
    """
    from .kinematics import fk

    _require_dynamics_data(arm)
    T = fk(arm, q)
    qd, qdd = list(map(float, qd)), list(map(float, qdd))
    gvec = np.array(arm.gravity, float) if gravity else np.zeros(3)
    N = len(arm.dh)
    w, dw = np.zeros(3), np.zeros(3)
    a = -gvec                                           # acceleration of o_0
    k = 0
    bodies = []
    for b, row in enumerate(arm.dh):
        z, o, o_next = T[b][:3, 2], T[b][:3, 3], T[b + 1][:3, 3]
        r = o_next - o
        w_prev = w
        if row.joint == "R":
            w = w_prev + qd[k] * z
            dw = dw + qdd[k] * z + _cross3(w_prev, qd[k] * z)
            a = a + _cross3(dw, r) + _cross3(w, _cross3(w, r))
        elif row.joint == "P":
            a = a + _cross3(dw, r) + _cross3(w, _cross3(w, r)) + 2 * _cross3(w, qd[k] * z) + qdd[k] * z
        else:
            a = a + _cross3(dw, r) + _cross3(w, _cross3(w, r))
        k += row.joint is not None
        link = arm.links[b]
        R = T[b + 1][:3, :3]
        p = R @ np.array(link.com) + o_next
        ac = a + _cross3(dw, p - o_next) + _cross3(w, _cross3(w, p - o_next))
        I0 = R @ np.array(link.inertia) @ R.T
        bodies.append((link.mass, p, ac, w.copy(), dw.copy(), I0))
    tau = np.zeros(arm.n)
    f_next, n_next = np.zeros(3), np.zeros(3)
    k = arm.n
    for b in range(N - 1, -1, -1):
        m, p, ac, wb, dwb, I0 = bodies[b]
        o, o_next = T[b][:3, 3], T[b + 1][:3, 3]
        f = f_next + m * ac
        n_ = n_next + _cross3(p - o, f) + _cross3(o_next - p, f_next) + I0 @ dwb + _cross3(wb, I0 @ wb)
        row = arm.dh[b]
        if row.joint is not None:
            k -= 1
            tau[k] = n_ @ T[b][:3, 2] if row.joint == "R" else f @ T[b][:3, 2]
        f_next, n_next = f, n_
    return tau


# ---------------------------------------------------------------------------------------------
# LaTeX document

_TEX_SPECIAL = {"&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{", "}": r"\}",
                "~": r"\textasciitilde{}", "^": r"\textasciicircum{}", "\\": r"\textbackslash{}"}


def _tex_text(text: str) -> str:
    out = "".join(_TEX_SPECIAL.get(ch, ch) for ch in text)
    return out.replace("q̇", r"$\dot{q}$").replace("q̈", r"$\ddot{q}$")


def to_latex_document(derivation: Derivation | EulerLagrange, title: str = "Euler-Lagrange equations") -> str:
    r"""A complete LaTeX document (article, amsmath) with every step of the derivation.

    >>> import sympy as sp
    >>> x = sp.Symbol("x", real=True)
    >>> doc = to_latex_document(euler_lagrange(sp.Matrix([[1]]), x**2, [x]), "Spring")
    >>> doc.startswith(r"\documentclass{article}"), r"\end{document}" in doc
    (True, True)
    """
    steps = derivation.steps
    lines = [
        r"\documentclass{article}",
        r"\usepackage{amsmath}",
        r"\usepackage[margin=2cm]{geometry}",
        r"\allowdisplaybreaks",
        rf"\title{{{_tex_text(title)}}}",
        r"\date{}",
        r"\begin{document}",
        r"\maketitle",
        r"\noindent Spong, Hutchinson \& Vidyasagar, \emph{Robot Modeling and Control}, Sec.~7.3--7.4. "
        r"Christoffel symbols $c_{ijk} = \frac{1}{2}\left(\frac{\partial d_{kj}}{\partial q_i} + \frac{\partial d_{ki}}"
        r"{\partial q_j} - \frac{\partial d_{ij}}{\partial q_k}\right)$, $c_{ijk} = c_{jik}$.",
        "",
    ]
    for number, step in enumerate(steps, 1):
        lines.append(rf"\paragraph{{{number}. {_tex_text(step.title)}}}")
        lines += [r"\begin{equation*}", step.latex, r"\end{equation*}", ""]
    lines.append(r"\end{document}")
    return "\n".join(lines) + "\n"
