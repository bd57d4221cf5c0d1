"""robots.printing: textbook LaTeX and MathML that Chromium renders.

References: Spong's notation written out by hand (c_1, s_{23}, c_{234}, \\dot q_1); XML
well-formedness with xml.etree; the MathML structure (mtable/mtr/mtd, mfrac, msub, mover) that
the LaTeX means; numbers read back from the markup and compared with the array.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import sympy as sp

import robots
from robots import printing, symbolic

NS = "{http://www.w3.org/1998/Math/MathML}"
q1, q2, q3, q4 = sp.symbols("q1 q2 q3 q4", real=True)
qd1, qdd1, qd2 = sp.symbols("qd1 qdd1 qd2", real=True)


def parse(markup: str) -> ET.Element:
    root = ET.fromstring(markup)
    assert root.tag in ("math", NS + "math")
    return root


def tags(root: ET.Element, name: str) -> list[ET.Element]:
    return [e for e in root.iter() if e.tag in (name, NS + name)]


@pytest.mark.parametrize("expr, expected", [
    (sp.cos(q1), "c_{1}"),
    (sp.sin(q1), "s_{1}"),
    (sp.cos(q2 + q3), "c_{23}"),
    (sp.sin(q2 + q3), "s_{23}"),
    (sp.cos(q2 + q3 + q4), "c_{234}"),
    (sp.cos(q1) ** 2, "c_{1}^{2}"),
    (qd1, r"\dot{q}_{1}"),
    (qdd1, r"\ddot{q}_{1}"),
    (qd2**2, r"\dot{q}_{2}^{2}"),
    (sp.Symbol("theta"), r"\theta"),
    (sp.cos(sp.Symbol("theta1") + sp.Symbol("theta2")), "c_{12}"),  # Spong's theta_i names too
    (sp.Symbol("thetad1"), r"\dot{\theta}_{1}"),
    (sp.Symbol("alpha"), r"\alpha"),
    (sp.Symbol("d1"), "d_{1}"),  # a parameter named d1 is not a rate
    (sp.cos(q1 - q2), r"\cos{\left(q_{1} - q_{2} \right)}"),  # only sums of joint angles are shortened
    (sp.sin(2 * q1), r"\sin{\left(2 q_{1} \right)}"),
    (sp.cos(q1 + sp.pi / 2 + q2), r"- s_{12}"),
])
def test_latex_textbook_notation(expr, expected):
    assert printing.latex(expr) == expected


def test_latex_long_form_and_matrices():
    assert printing.latex(sp.cos(q2 + q3), short=False) == r"\cos{\left(q_{2} + q_{3} \right)}"
    M = printing.latex(sp.Matrix([[sp.cos(q1), -sp.sin(q1)], [sp.sin(q1), sp.cos(q1)]]))
    assert M == r"\begin{bmatrix}c_{1} & - s_{1}\\s_{1} & c_{1}\end{bmatrix}"
    assert printing.latex(qd1, symbol_names={qd1: "v"}) == "v"


def test_latex_of_the_ur5_det():
    det = symbolic.det_jacobian(robots.load("ur5"))
    assert printing.latex(det) == r"a_{2} a_{3} \left(a_{2} c_{2} + a_{3} c_{23} + d_{5} s_{234}\right) s_{3} s_{5}"


def test_mathml_is_well_formed_with_a_table_for_matrices():
    M = sp.Matrix([[sp.cos(q2 + q3), q1 / 2, 0], [qd1**2, qdd1, sp.Symbol("theta")]])
    markup = printing.mathml(M)
    assert markup.startswith("<math") and markup.endswith("</math>")
    root = parse(markup)
    assert root.get("display") == "block"
    (table,) = tags(root, "mtable")
    rows = tags(table, "mtr")
    assert len(rows) == 2 and all(len(tags(r, "mtd")) == 3 for r in rows)
    assert len(tags(root, "mfrac")) == 1
    # c_{23}: an msub with base c and subscript 23
    sub = tags(rows[0], "msub")[0]
    assert "".join(sub[0].itertext()) == "c" and "".join(sub[1].itertext()) == "23"
    # the dots of q̇, q̈ are accents over q
    overs = tags(root, "mover")
    assert {"".join(o[1].itertext()) for o in overs} == {"\u02d9", "\u00a8"}
    assert all(o.get("accent") == "true" for o in overs)
    # brackets around the table
    assert [("".join(m.itertext())) for m in tags(root, "mo") if "".join(m.itertext()) in "[]"] == ["[", "]"]


def test_mathml_inline_and_from_latex():
    root = parse(printing.mathml(r"\frac{a_{2}}{2} + \dot{q}_{1}", display=False))
    assert root.get("display") == "inline"
    assert tags(root, "mfrac") and tags(root, "mover")
    assert printing.latex_to_mathml(r"x^{2}", display=True) == printing.mathml(r"x^{2}")


def test_mathml_of_every_symbolic_result_parses():
    for name in ("planar2r", "three_link", "ur5"):
        arm = robots.load(name)
        for M in (*symbolic.dh_matrices(arm), symbolic.frames(arm)[-1], symbolic.jacobian(arm)):
            root = parse(printing.mathml(M))
            assert len(tags(root, "mtr")) == M.rows
        parse(printing.mathml(symbolic.manipulability_squared(arm)))


def _numbers(root: ET.Element) -> list[float]:
    return [float("".join(m.itertext()).replace("\u2212", "-")) for m in tags(root, "mn")]


def test_numeric_matrix_mathml_round_trips():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6))
    A[0, 0] = -1e-9  # prints as 0.000, not -0.000
    root = parse(printing.numeric_matrix_mathml(A, digits=3))
    assert len(tags(root, "mtr")) == 6 and len(tags(root, "mtd")) == 36
    np.testing.assert_allclose(np.reshape(_numbers(root), (6, 6)), A, atol=0.5e-3 + 1e-12)
    assert "-0.000" not in printing.numeric_matrix_mathml(A) and "−0.000" not in printing.numeric_matrix_mathml(A)
    col = parse(printing.numeric_matrix_mathml([1.0, 2.5], digits=1))
    assert len(tags(col, "mtr")) == 2 and _numbers(col) == [1.0, 2.5]
    T = robots.fk(robots.load("ur5"), robots.load("ur5").home)[-1]
    np.testing.assert_allclose(np.reshape(_numbers(parse(printing.numeric_matrix_mathml(T, 4))), (4, 4)), T, atol=0.5e-4 + 1e-12)
    with pytest.raises(ValueError):
        printing.numeric_matrix_mathml(np.zeros((2, 2, 2)))


def test_dh_table_symbolic_and_numeric():
    ur5 = robots.load("ur5")
    root = parse(printing.dh_table_mathml(ur5, symbolic=True))
    rows = tags(root, "mtr")
    assert len(rows) == 7 and all(len(tags(r, "mtd")) == 5 for r in rows)
    head = ["".join(c.itertext()) for c in tags(rows[0], "mtd")]
    assert head == ["i", "θi", "di", "ai", "αi"]
    assert "".join(tags(rows[1], "mtd")[4].itertext()) == "π2"  # alpha_1 = pi/2 as a fraction
    assert printing.dh_table_mathml(ur5) is printing.dh_table_mathml(ur5)  # cached

    root = parse(printing.dh_table_mathml(ur5, symbolic=False))
    rows = tags(root, "mtr")
    cells = ["".join(c.itertext()) for c in tags(rows[1], "mtd")]
    assert cells == ["1", "q1", "0.089159", "0", "90°"]
    assert ["".join(c.itertext()) for c in tags(rows[5], "mtd")] == ["5", "q5", "0.09465", "0", "−90°"]

    arm = robots.load("three_link")
    cells = ["".join(c.itertext()) for c in tags(tags(parse(printing.dh_table_mathml(arm, symbolic=False)), "mtr")[1], "mtd")]
    assert cells == ["1", "q1+90°", "0.4", "0", "−90°"]
    q = (math.radians(20), math.radians(-30))
    rows = tags(parse(printing.dh_table_mathml(arm, symbolic=False, q=q)), "mtr")
    assert ["".join(c.itertext()) for c in tags(rows[1], "mtd")][1] == "110°"
    assert ["".join(c.itertext()) for c in tags(rows[2], "mtd")][1] == "60°"
    root = parse(printing.dh_table_mathml(arm, symbolic=True))
    assert "".join(tags(tags(root, "mtr")[1], "mtd")[1].itertext()) == "q1+π2"
