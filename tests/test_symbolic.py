"""robots.symbolic against independent references.

References: the numeric kinematics (robots.fk / robots.jacobian / robots.kinematics, generated
code that shares no sympy); the raw, unsimplified product of the A_i (the simplified frames must
equal it exactly, checked as polynomials in cos/sin); textbook closed forms (planar 2R and 3R,
the UR5 det J of NOTES.md, Spong's Stanford arm); the robot files' own singularity factors; the
seed exam's 3-row manipulator (question 5) written out by hand.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import robots
from robots import symbolic

DATA = Path(__file__).parent / "data"
BUILT_IN = ("planar2r", "three_link", "ur5")
TEST_ROBOTS = tuple(sorted(p.name for p in DATA.glob("*.toml")))


def get(name: str) -> robots.Robot:
    return robots.load_file(DATA / name) if name.endswith(".toml") else robots.load(name)


def random_q(arm: robots.Robot, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = [arm.dh[i].limits[0] if arm.dh[i].limits else -math.pi for i in arm.joint_rows]
    hi = [arm.dh[i].limits[1] if arm.dh[i].limits else math.pi for i in arm.joint_rows]
    return rng.uniform(np.maximum(lo, -math.pi), np.minimum(hi, math.pi), (count, arm.n))


def numeric(arm: robots.Robot, expr):
    """lambdify once with the robot's default parameter values: f(q) -> array."""
    q = symbolic.joint_symbols(arm)
    return sp.lambdify([q], sp.sympify(expr).subs(symbolic.numeric_values(arm)), "numpy", cse=True)


def joint_syms(arm: robots.Robot) -> dict[str, sp.Symbol]:
    syms = dict(symbolic.parameter_symbols(arm))
    syms.update({s.name: s for s in symbolic.joint_symbols(arm)})
    return syms


def on_circle(expr: sp.Expr, arm: robots.Robot) -> sp.Expr:
    """expr as a polynomial in cos q_i, sin q_i, reduced with sin² = 1 - cos²: 0 iff expr is 0."""
    q = symbolic.joint_symbols(arm)
    c = sp.symbols(f"C1:{arm.n + 1}")
    s = sp.symbols(f"S1:{arm.n + 1}")
    rep = {}
    for qk, ck, sk in zip(q, c, s):
        rep[sp.cos(qk)], rep[sp.sin(qk)] = ck, sk
    P = sp.expand(sp.expand_trig(expr)).xreplace(rep)
    for ck, sk in zip(c, s):
        P = sp.expand(P.subs(sk**2, 1 - ck**2))  # after expand every power of sk is sk or sk**2
    for ck, sk in zip(c, s):
        P = sp.rem(sp.Poly(P, sk), sp.Poly(sk**2 + ck**2 - 1, sk)).as_expr() if P.has(sk) else P
    return sp.expand(P)


# ---------------------------------------------------------------------------------------------
# Frames and Jacobian vs the numeric kinematics


@pytest.mark.parametrize("name", BUILT_IN + TEST_ROBOTS)
def test_frames_match_numeric_fk(name):
    arm = get(name)
    T = symbolic.frames(arm)
    f = numeric(arm, sp.Matrix.vstack(*T))
    for q in random_q(arm, 20, seed=11):
        np.testing.assert_allclose(np.asarray(f(q), dtype=float).reshape(-1, 4, 4), robots.fk(arm, q), atol=1e-12)


@pytest.mark.parametrize("name", BUILT_IN + TEST_ROBOTS)
def test_jacobian_matches_numeric_jacobian(name):
    arm = get(name)
    f = numeric(arm, symbolic.jacobian(arm))
    for q in random_q(arm, 20, seed=12):
        np.testing.assert_allclose(np.asarray(f(q), dtype=float), robots.jacobian(arm, q), atol=1e-12)


@pytest.mark.parametrize("name", BUILT_IN)
def test_simplified_frames_and_jacobian_equal_the_raw_products(name):
    """The tidy-up changes the form only: T_0^N and J equal the raw product A_1...A_N and the raw
    cross products, exactly (polynomials in cos/sin reduced on the unit circle)."""
    arm = get(name)
    raw = sp.eye(4)
    for entries in symbolic.row_entries(arm):
        raw = raw * symbolic.dh_matrix(*entries)
    T = symbolic.frames(arm)
    for i, j in np.ndindex(4, 4):
        assert on_circle(T[-1][i, j] - raw[i, j], arm) == 0, (i, j)
    o_n = T[-1][:3, 3]
    J = symbolic.jacobian(arm)
    for col, i in enumerate(arm.joint_rows):
        z, o = T[i][:3, 2], T[i][:3, 3]
        for r, value in enumerate(list(z.cross(o_n - o)) + list(z)):
            assert on_circle(J[r, col] - value, arm) == 0, (r, col)


def test_ur5_frames_read_like_the_textbook():
    """Angle sums combined (joints 2, 3, 4 are parallel) and no sin² + cos² left over."""
    arm = robots.load("ur5")
    q1, q2, q3, q4, q5, q6 = symbolic.joint_symbols(arm)
    s = symbolic.parameter_symbols(arm)
    T = symbolic.frames(arm)
    assert T[3][0, 0] == sp.cos(q1) * sp.cos(q2 + q3)
    assert T[6][2, 2] == -sp.sin(q5) * sp.sin(q2 + q3 + q4)
    expected_z = s["d1"] + s["a2"] * sp.sin(q2) + s["a3"] * sp.sin(q2 + q3) - s["d5"] * sp.cos(q2 + q3 + q4) \
        - s["d6"] * sp.sin(q5) * sp.sin(q2 + q3 + q4)
    assert sp.simplify(T[6][2, 3] - expected_z) == 0
    assert sp.expand(T[6][2, 3] - expected_z) == 0  # and literally in that form
    J = symbolic.jacobian(arm)
    squares = [p for p in J.atoms(sp.Pow) if isinstance(p.base, (sp.sin, sp.cos))]
    assert squares == []
    assert sp.count_ops(J) < 600


def test_planar2r_closed_forms():
    arm = robots.load("planar2r")
    q1, q2 = symbolic.joint_symbols(arm)
    l1, l2 = (symbolic.parameter_symbols(arm)[k] for k in ("l1", "l2"))
    T = symbolic.frames(arm)[-1]
    assert sp.simplify(T[0, 3] - (l1 * sp.cos(q1) + l2 * sp.cos(q1 + q2))) == 0
    assert sp.simplify(T[1, 3] - (l1 * sp.sin(q1) + l2 * sp.sin(q1 + q2))) == 0
    assert T[0, 0] == sp.cos(q1 + q2)
    assert symbolic.task_jacobian(arm) == sp.Matrix([[-l1 * sp.sin(q1) - l2 * sp.sin(q1 + q2), -l2 * sp.sin(q1 + q2)],
                                                     [l1 * sp.cos(q1) + l2 * sp.cos(q1 + q2), l2 * sp.cos(q1 + q2)]])


# ---------------------------------------------------------------------------------------------
# det J


def test_ur5_det_is_the_published_factored_form():
    arm = robots.load("ur5")
    q1, q2, q3, q4, q5, q6 = symbolic.joint_symbols(arm)
    p = symbolic.parameter_symbols(arm)
    shoulder = p["a2"] * sp.cos(q2) + p["a3"] * sp.cos(q2 + q3) + p["d5"] * sp.sin(q2 + q3 + q4)
    expected = p["a2"] * p["a3"] * sp.sin(q3) * sp.sin(q5) * shoulder
    det = symbolic.det_jacobian(arm)
    assert det == expected  # the same factored expression, not merely equal
    assert sp.simplify(det - expected) == 0
    assert symbolic.factors(arm) == (sp.sin(q3), sp.sin(q5), shoulder)


def test_planar2r_det():
    arm = robots.load("planar2r")
    q1, q2 = symbolic.joint_symbols(arm)
    l1, l2 = (symbolic.parameter_symbols(arm)[k] for k in ("l1", "l2"))
    assert sp.simplify(symbolic.det_jacobian(arm) - l1 * l2 * sp.sin(q2)) == 0
    assert symbolic.factors(arm) == (sp.sin(q2),)


def test_stanford_det_is_spong():
    """Spong Sec. 4.10: det J = det J11 det J22 for the spherical wrist; here +-d3² sin q2 sin q5."""
    arm = get("stanford.toml")
    q = symbolic.joint_symbols(arm)
    det = symbolic.det_jacobian(arm)
    assert sp.simplify(det**2 - (q[2] ** 2 * sp.sin(q[1]) * sp.sin(q[4])) ** 2) == 0


def test_planar3r_from_a_new_file_is_derived_not_looked_up(tmp_path):
    """A robot the code has never seen: planar 3R with task rows (vx, vy, wz): det J = l1 l2 sin q2."""
    rows = "".join(f'[[dh]]\njoint = "R"\ntheta = 0\nd = 0\na = "l{k}"\nalpha = 0\n\n' for k in (1, 2, 3))
    path = tmp_path / "planar3r.toml"
    path.write_text('name = "planar3r"\nangle_unit = "deg"\ntask_rows = ["vx", "vy", "wz"]\n\n'
                    f"[parameters]\nl1 = 1.0\nl2 = 0.7\nl3 = 0.3\n\n{rows}")
    arm = robots.load_file(path)
    q1, q2, q3 = symbolic.joint_symbols(arm)
    l1, l2 = (symbolic.parameter_symbols(arm)[k] for k in ("l1", "l2"))
    assert sp.simplify(symbolic.det_jacobian(arm) - l1 * l2 * sp.sin(q2)) == 0


@pytest.mark.parametrize("name", ("planar2r", "ur5", "stanford.toml", "cylindrical_rpp.toml"))
def test_det_matches_numpy_det_of_the_task_jacobian(name):
    arm = get(name)
    f = numeric(arm, symbolic.det_jacobian(arm))
    for q in random_q(arm, 30, seed=13):
        assert float(f(q)) == pytest.approx(np.linalg.det(robots.kinematics(arm, q).task_jacobian), abs=1e-12)


@pytest.mark.parametrize("name", BUILT_IN + TEST_ROBOTS)
def test_manipulability_squared_matches_numeric(name):
    arm = get(name)
    f = numeric(arm, symbolic.manipulability_squared(arm))
    for q in random_q(arm, 20, seed=14):
        assert float(f(q)) == pytest.approx(robots.kinematics(arm, q).manipulability ** 2, rel=1e-9, abs=1e-12)


def test_non_square_task_jacobian_has_no_det():
    with pytest.raises(ValueError, match="not square"):
        symbolic.det_jacobian(robots.load("three_link"))


@pytest.mark.parametrize("name", [n for n in BUILT_IN if robots.load(n).singularities])
def test_declared_singularity_factors_multiply_to_det(name):
    """The robot file's factors (what the app warns about) times a constant are det J, symbolically
    and numerically."""
    arm = robots.load(name)
    syms = joint_syms(arm)
    product = sp.Mul(*(robots.parse(f.factor, set(syms)).to_sympy(syms) for f in arm.singularities))
    det = symbolic.det_jacobian(arm)
    ratio = sp.simplify(det / product)
    assert not ratio.free_symbols & set(symbolic.joint_symbols(arm)), ratio
    assert ratio != 0
    assert sp.simplify(det - ratio * product) == 0
    f_det, f_prod = numeric(arm, det), numeric(arm, ratio * product)
    for q in random_q(arm, 30, seed=15):
        expected = np.linalg.det(robots.kinematics(arm, q).task_jacobian)
        assert float(f_det(q)) == pytest.approx(expected, abs=1e-12)
        assert float(f_prod(q)) == pytest.approx(expected, abs=1e-12)
    # every factor of det J is declared: same count of joint-dependent factors
    assert len(symbolic.factors(arm)) == len(arm.singularities)


# ---------------------------------------------------------------------------------------------
# The seed exam's 3-row manipulator (question 5)


def seed_matrices(a1, a2, a3):
    """A_1, A_2, A_3 and their product exactly as the student wrote them."""
    A1 = sp.Matrix([[0, 0, -1, 0], [1, 0, 0, 0], [0, -1, 0, a1], [0, 0, 0, 1]])
    A2 = sp.Matrix([[0, 0, -1, 0], [1, 0, 0, 0], [0, -1, 0, a2], [0, 0, 0, 1]])
    A3 = sp.Matrix([[1, 0, 0, a3], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    product = sp.Matrix([[0, 1, 0, -a2], [0, 0, -1, 0], [-1, 0, 1, -a3], [0, 0, 0, 1]])
    return A1, A2, A3, product


def test_seed_three_link_A_matrices_are_right_but_the_product_is_not():
    arm = robots.load("three_link")
    p = symbolic.parameter_symbols(arm)
    zero = dict.fromkeys(symbolic.joint_symbols(arm), 0)
    A1, A2, A3, student = seed_matrices(p["a1"], p["a2"], p["a3"])
    ours = [A.subs(zero) for A in symbolic.dh_matrices(arm)]
    for mine, theirs in zip(ours, (A1, A2, A3)):
        assert sp.simplify(mine - theirs) == sp.zeros(4, 4)
    T03 = symbolic.frames(arm)[3].subs(zero)
    assert sp.simplify(T03 - A1 * A2 * A3) == sp.zeros(4, 4)
    # The student's product differs in exactly two entries (row, column from 1):
    #   (3, 3): "+1" where the rotation needs 0 (z3 . z0 = 0: the last column of R is (0, -1, 0));
    #   (3, 4): "-a3" where z of the tool point is a1 - a3 (a1 above the base, a3 back down along x3 = -z0).
    diff = T03 - student
    wrong = {(i + 1, j + 1): (student[i, j], T03[i, j]) for i, j in np.ndindex(4, 4) if sp.simplify(diff[i, j]) != 0}
    assert wrong == {(3, 3): (1, 0), (3, 4): (-p["a3"], p["a1"] - p["a3"])}
    # and the student's product is not even a rigid motion: its rotation part is not orthogonal
    R = student[:3, :3]
    assert R.T * R != sp.eye(3)


def test_seed_general_A_has_alpha_where_theta_belongs():
    """The student's general A: cos/sin of alpha in the theta slots, and the a of the last column dropped."""
    th, d, a, al = sp.symbols("theta d a alpha", real=True)
    ca, sa = sp.cos(al), sp.sin(al)
    student = sp.Matrix([[ca, -sa * ca, sa * sa, ca], [sa, ca * ca, -ca * sa, sa], [0, sa, ca, d], [0, 0, 0, 1]])
    right = symbolic.dh_matrix(th, d, a, al)
    assert sp.simplify(student - right) != sp.zeros(4, 4)
    assert sp.simplify(student - symbolic.dh_matrix(al, d, 1, al)) == sp.zeros(4, 4)
    # the only rows that agree are the last two (z_{i-1} components and the homogeneous row)
    assert [i for i in range(4) if sp.simplify(student[i, :] - right[i, :]) == sp.zeros(1, 4)] == [2, 3]
    # at theta = alpha and a = 1 the two coincide: the mistake is exactly a swap of symbols
    assert sp.simplify(student - right.subs({th: al, a: 1})) == sp.zeros(4, 4)


def test_everything_is_cached_per_robot():
    arm = robots.load("ur5")
    assert symbolic.frames(arm) is symbolic.frames(arm)
    assert symbolic.jacobian(arm) is symbolic.jacobian(arm)
    assert symbolic.det_jacobian(arm) is symbolic.det_jacobian(arm)
