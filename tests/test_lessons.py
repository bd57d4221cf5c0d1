"""Lesson and exercise files: everything loads, every expected answer is right (checked against
hand-derived textbook forms and independent numerics), exercises accept right and reject wrong
answers, and loader errors name file, line and field."""

from __future__ import annotations

import re

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import robots
from lessons import BrokenLesson, Lesson, load_lessons, load_library
from lessons.cli import check_lessons_main
from lessons.exercises import check_exercise, check_pose, expected_answer, ghost_robot, implied_robot
from lessons.render import to_html
from tests.support.lesson_library import library  # noqa: F401 - a pytest fixture


def S(names):
    return sp.symbols(names, real=True)


q1, q2, l1, l2, lc1, lc2, m1, m2, I1, I2, g = S("q1 q2 l1 l2 lc1 lc2 m1 m2 I1 I2 g")
qd1, qd2, qdd1, qdd2 = S("qd1 qd2 qdd1 qdd2")


def _zero(e):
    return sp.simplify(sp.expand(e)) == 0


# -- every file loads ----------------------------------------------------------------------------

def test_every_lesson_loads(library):
    found = load_lessons(library=library)
    assert len(found) >= 6
    for lesson in found:
        assert isinstance(lesson, Lesson), getattr(lesson, "error", "")
        assert lesson.steps and lesson.title
        for step in lesson.steps:
            assert step.exercise is None or step.exercise in library.exercises
            html = to_html(step.text)
            assert html and "$" not in html.replace("\\$", "")


def test_seed_topics_are_all_covered(library):
    ids = set(library.exercises)
    for needed in ("ur5_a3", "ur5_seed_shift", "three_link_T_q0", "three_link_table", "planar2r_D", "planar2r_c121",
                   "planar2r_g", "ur5_detJ", "ur5_wrist_pose", "el_rp_tau1"):
        assert needed in ids
    assert "seed_ur5" in library.tables


def test_check_lessons_cli_passes_on_the_builtin_content(capsys):
    assert check_lessons_main([]) == 0


# -- expected answers against independent references ----------------------------------------------

def test_2r_inertia_matrix_is_the_textbook_one(library):
    # Spong eq. (7.87): relative angles, centres of mass at lc1, lc2
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * sp.cos(q2)) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2
    d22 = m2 * lc2**2 + I2
    D = expected_answer(library.exercises["planar2r_D"], library.tables).value
    assert all(_zero(x) for x in D - sp.Matrix([[d11, d12], [d12, d22]]))


def test_2r_christoffel_gravity_and_tau(library):
    h = -m2 * l1 * lc2 * sp.sin(q2)  # Spong: c121 = c211 = c221 = h, c112 = -h
    ex = library.exercises
    assert _zero(expected_answer(ex["planar2r_c121"], library.tables).value - h)
    assert _zero(expected_answer(ex["planar2r_c221"], library.tables).value - h)
    assert _zero(expected_answer(ex["planar2r_c112"], library.tables).value + h)
    phi = sp.Matrix([(m1 * lc1 + m2 * l1) * g * sp.cos(q1) + m2 * lc2 * g * sp.cos(q1 + q2), m2 * lc2 * g * sp.cos(q1 + q2)])
    assert all(_zero(x) for x in expected_answer(ex["planar2r_g"], library.tables).value - phi)
    d12, d22 = m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2, m2 * lc2**2 + I2
    tau2 = d12 * qdd1 + d22 * qdd2 - h * qd1**2 + phi[1]
    assert _zero(expected_answer(ex["planar2r_tau2"], library.tables).value - tau2)


def test_rp_arm_from_given_d_and_v(library):
    lc1_, m1_, m2_, I1_, g_ = S("lc1 m1 m2 I1 g")
    tau1 = (I1_ + m2_ * q2**2) * qdd1 + 2 * m2_ * q2 * qd1 * qd2 + (m1_ * lc1_ + m2_ * q2) * g_ * sp.cos(q1)
    tau2 = m2_ * qdd2 - m2_ * q2 * qd1**2 + m2_ * g_ * sp.sin(q1)
    assert _zero(expected_answer(library.exercises["el_rp_tau1"], library.tables).value - tau1)
    assert _zero(expected_answer(library.exercises["el_rp_tau2"], library.tables).value - tau2)
    assert _zero(expected_answer(library.exercises["el_rp_c112"], library.tables).value + m2_ * q2)


def _dh(theta, d, a, alpha):
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


def test_seed_tool_shift_is_about_0_63_m(library):
    official = [(0, 0.089159, 0, math.pi / 2), (0, 0, -0.425, 0), (0, 0, -0.39225, 0),
                (0, 0.10915, 0, math.pi / 2), (0, 0.09465, 0, -math.pi / 2), (0, 0.0823, 0, 0)]
    seed = [(0, 0.089, 0, math.pi / 2), (0, 0, -0.425, 0), (0, 0, 0.2392, 0),
            (0, 0.1091, 0, math.pi / 2), (0, 0.0945, 0, -math.pi / 2), (0, 0.082, 0, 0)]
    tip = lambda rows: np.linalg.multi_dot([_dh(*r) for r in rows])[:3, 3]  # noqa: E731
    reference = float(np.linalg.norm(tip(official) - tip(seed)))
    assert abs(reference - 0.63) < 0.005  # NOTES.md: "at q = 0 the tool point moves by 0.63 m"
    value = float(expected_answer(library.exercises["ur5_seed_shift"], library.tables).value)
    assert value == pytest.approx(reference, abs=1e-9)
    ghost = ghost_robot(library.tables["seed_ur5"])
    assert ghost is ghost_robot(library.tables["seed_ur5"])
    assert np.allclose(robots.fk(ghost, [0.0] * 6)[-1][:3, 3], tip(seed))


def test_three_link_product_at_zero_by_hand(library):
    a1, a2, a3 = S("a1 a2 a3")
    A1 = sp.Matrix([[0, 0, -1, 0], [1, 0, 0, 0], [0, -1, 0, a1], [0, 0, 0, 1]])  # the seed's A_1 (right)
    A2 = sp.Matrix([[0, 0, -1, 0], [1, 0, 0, 0], [0, -1, 0, a2], [0, 0, 0, 1]])
    A3 = sp.Matrix([[1, 0, 0, a3], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    T = expected_answer(library.exercises["three_link_T_q0"], library.tables).value
    assert T == A1 * A2 * A3
    assert T[2, 2] == 0  # the seed's +1 is wrong


def test_ur5_det_formula_matches_numeric_jacobian(library):
    arm = robots.load("ur5")
    expr = expected_answer(library.exercises["ur5_detJ"], library.tables).value
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    f = sp.lambdify(syms, expr)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 6)
        values = {**arm.parameters, **{f"q{k + 1}": q[k] for k in range(6)}}
        det = np.linalg.det(robots.jacobian(arm, q))
        assert f(*[values[s.name] for s in syms]) == pytest.approx(det, rel=1e-9, abs=1e-12)


def test_ur5_A1_by_hand(library):
    d1 = sp.Symbol("d1", real=True)
    A1 = sp.Matrix([[sp.cos(q1), 0, sp.sin(q1), 0], [sp.sin(q1), 0, -sp.cos(q1), 0], [0, 1, 0, d1], [0, 0, 0, 1]])
    assert expected_answer(library.exercises["ur5_A1"], library.tables).value == A1


# -- exercises: right and wrong answers typed by hand --------------------------------------------

RIGHT_AND_WRONG = {
    "ur5_a3": ("-0.39225", "0.2392", "seed"),
    "ur5_a3_mm": ("-392.25", "-0.39225", "1000"),
    "ur5_d1": ("0.089159", "0.089", "rounded"),
    "ur5_seed_shift": ("0.631", "0.3", None),
    "ur5_A1": ("[[cos(q1), 0, sin(q1), 0], [sin(q1), 0, -cos(q1), 0], [0, 1, 0, d1], [0, 0, 0, 1]]",
               "[[cos(q1), 0, -sin(q1), 0], [sin(q1), 0, cos(q1), 0], [0, -1, 0, d1], [0, 0, 0, 1]]", None),
    "three_link_T_q0": ("[[0, 1, 0, -a2], [0, 0, -1, 0], [-1, 0, 0, a1 - a3], [0, 0, 0, 1]]",
                        "[[0, 1, 0, -a2], [0, 0, -1, 0], [-1, 0, 1, -a3], [0, 0, 0, 1]]", "seed's product"),
    "three_link_table": ("[[q1 + 90, a1, 0, -90], [q2 + 90, a2, 0, -90], [0, 0, a3, 0]]",
                         "[[q1 + 90, -90, 0, a1], [q2 + 90, -90, 0, a2], [0, 0, a3, 0]]", "column order"),
    "planar2r_D12": ("m2*(lc2^2 + l1*lc2*cos(q2)) + I2", "m2*l1*l2*cos(q2 - q1)", "seed"),
    "planar2r_c121": ("-m2*l1*lc2*sin(q2)", "m2*l1*lc2*sin(q2)", None),
    # -h is also c_121's value, but giving it for c_112 is a sign slip, not an index swap (issue 14)
    "planar2r_c112": (r"m_2 l_1 l_{c2} \sin q_2", "-m2*l1*lc2*sin(q2)", "wrong sign"),
    "planar2r_detJ": ("l1*l2*sin(q2)", "l1*l2*cos(q2)", None),
    "planar2r_g": ("[[(m1*lc1 + m2*l1)*g*cos(q1) + m2*lc2*g*cos(q1+q2)], [m2*lc2*g*cos(q1+q2)]]",
                   "[[(m1*l1 + m2*l1)*g*cos(q1)], [m2*l2*g*cos(q2)]]", "seed"),
    "ur5_detJ": ("a2*a3*sin(q3)*sin(q5)*(a2*cos(q2) + a3*cos(q2+q3) + d5*sin(q2+q3+q4))",
                 "-a2*a3*sin(q3)*sin(q5)*(a2*cos(q2) + a3*cos(q2+q3) + d5*sin(q2+q3+q4))", "[w; v]"),
    "el_rp_tau2": ("m2*qdd2 - m2*q2*qd1^2 + m2*g*sin(q1)", "m2*qdd2 + m2*q2*qd1^2 + m2*g*sin(q1)", "centrifugal"),
}


@pytest.mark.parametrize("eid", sorted(RIGHT_AND_WRONG))
def test_exercise_right_and_wrong(library, eid):
    right, wrong, cause = RIGHT_AND_WRONG[eid]
    ex = library.exercises[eid]
    v = check_exercise(ex, right, library.tables)
    assert v.correct, v.feedback
    v = check_exercise(ex, wrong, library.tables)
    assert not v.correct
    if cause:
        assert cause in v.feedback, v.feedback


def test_dh_table_implies_an_arm(library):
    ex = library.exercises["three_link_table"]
    arm = robots.load("three_link")
    good = implied_robot(ex, "[[q1 + 90, a1, 0, -90], [q2 + 90, a2, 0, -90], [0, 0, a3, 0]]")
    bad = implied_robot(ex, "[[q1 + 90, -90, 0, a1], [q2 + 90, -90, 0, a2], [0, 0, a3, 0]]")
    q = [0.3, -0.4]
    assert np.allclose(robots.fk(good, q), robots.fk(arm, q))
    assert not np.allclose(robots.fk(bad, q)[-1], robots.fk(arm, q)[-1])
    assert implied_robot(ex, "not a table") is None


def test_pose_exercises(library):
    for eid in ("ur5_wrist_pose", "ur5_elbow_pose", "ur5_shoulder_pose", "planar2r_elbow_pose"):
        ex = library.exercises[eid]
        arm = robots.load(ex.robot)
        at = next(s.at for s in arm.singularities if s.kind == ex.singularity)
        assert check_pose(ex, at).correct
    ex = library.exercises["ur5_wrist_pose"]
    v = check_pose(ex, robots.load("ur5").home)
    assert not v.correct and "sin q5" in v.feedback


# -- loader errors name file, line and field ------------------------------------------------------

GOOD = '''
title = "T"
[[step]]
title = "one"
robot = "planar2r"
text = "x"

[[step]]
title = "two"
text = "y"
'''


@pytest.mark.parametrize("change, field, line", [
    (('[[step]]\ntitle = "two"', '[[step]]\ntitle = "two"\npose = [1, 2, 3]'), "step[2].pose", 10),
    (('robot = "planar2r"', 'robot = "puma"'), "step[1].robot", 5),
    (('text = "y"', 'text = "y"\nexercise = "nope"'), "step[2].exercise", 11),
    (('text = "y"', 'text = "cost $x"'), "step[2].text", 10),
    (('text = "y"', 'text = "y"\ncolour = 3'), "step[2].colour", 11),
    (('text = "y"', 'text = "y"\npanels = ["dh_table", "teapot"]'), "step[2].panels", 11),
    (('text = "y"', 'text = "y"\noverlays = { frames = "yes" }'), "step[2].overlays.frames", 11),
    (('text = "y"', 'text = "y"\nhighlight = [7]'), "step[2].highlight", 11),
    (('title = "T"', 'title = 3'), "title", 2),
    (('text = "x"', 'text = "x'), "toml", 6),
])
def test_loader_errors_name_file_line_and_field(tmp_path, library, change, field, line):
    old, new = change
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace(old, new, 1))
    [lesson] = load_lessons(path, library)
    assert isinstance(lesson, BrokenLesson)
    assert lesson.error.field == field
    assert lesson.error.line == line
    assert str(lesson.error).startswith(f"{path}:{line}: {field}: ")


def test_broken_lesson_is_listed_not_raised(tmp_path, library):
    (tmp_path / "a_good.toml").write_text(GOOD)
    (tmp_path / "b_bad.toml").write_text("title = [")
    found = load_lessons(tmp_path, library)
    assert [type(x).__name__ for x in found] == ["Lesson", "BrokenLesson"]


def test_exercise_errors_and_cli(tmp_path, capsys):
    (tmp_path / "content").mkdir()
    (tmp_path / "exercises").mkdir()
    (tmp_path / "content" / "l.toml").write_text(GOOD)
    (tmp_path / "exercises" / "e.toml").write_text(textwrap.dedent('''
        [[exercise]]
        id = "x1"
        kind = "matrix"
        robot = "planar2r"
        answer = "A9"
        prompt = "p"

        [[exercise]]
        id = "x2"
        kind = "number"
        prompt = "p"
        value = "three"
    '''))
    assert check_lessons_main([str(tmp_path)]) == 1
    out = capsys.readouterr().out
    e = tmp_path / "exercises" / "e.toml"
    assert f"{e}:6: exercise[0].answer: A9: planar2r has A1..A2" in out
    assert f"{e}:13: exercise[1].value: expected a finite number" in out


def test_render_escapes_html():
    html = to_html("<script>alert(1)</script> and $x^2$")
    assert "<script>" not in html and "<math" in html


# -- the Lessons tab, driven over viser's wire protocol -------------------------------------------

def test_lessons_tab_end_to_end(tmp_path, monkeypatch):
    import asyncio
    import contextlib
    import socket
    import threading
    import time

    from app import server as app_server
    from app.views import lessons as lesson_view
    from tests.support.viser_wire import WireClient

    monkeypatch.setenv("DH_PROGRESS_DIR", str(tmp_path / "progress"))
    lesson_view._store.cache_clear()
    # one broken lesson file next to the real ones: listed with its error, the rest works
    bad = tmp_path / "zz_broken.toml"
    bad.write_text('title = "Broken"\n[[step]]\ntitle = "s"\nrobot = "puma"\ntext = "x"\n')
    library = load_library()
    content = tuple(load_lessons(library=library)) + tuple(load_lessons(bad, library))
    monkeypatch.setattr(lesson_view, "builtin_content", lambda: (library, content))
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]

    def wait(predicate, timeout=60.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.05)
        raise TimeoutError("condition not met")

    app = app_server.start("127.0.0.1", port, robot="planar2r")
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    stack = contextlib.AsyncExitStack()
    run = lambda coro, t=60: asyncio.run_coroutine_threadsafe(coro, loop).result(t)  # noqa: E731
    try:
        c = run(stack.enter_async_context(WireClient.connect(f"http://127.0.0.1:{port}")))
        wait(lambda: app.sessions and next(iter(app.sessions.values())).ready)
        s = next(iter(app.sessions.values()))
        run(c.wait_until(lambda cl: "Next" in cl.labels("GuiButtonMessage"), timeout=60))
        assert s.robot.name == "planar2r"  # opening the tab does not move the robot
        htmls = lambda: " ".join(m["props"].get("content", "") for m in c.elements("GuiHtmlMessage"))  # noqa: E731
        assert "Four numbers per link" in htmls() and "<math" in htmls()
        assert "Lesson files with problems" in htmls() and "zz_broken.toml:4: step[1].robot: unknown robot" in htmls()
        # step 2 of lesson 1: the UR5, the general A matrix exercise
        run(c.click(c.uuid_of("Next", "GuiButtonMessage")))
        wait(lambda: s.robot.name == "ur5")
        run(c.wait_until(lambda cl: "The general A matrix" in htmls()))

        def shown(cl, label, kind) -> bool:  # the step text can arrive before its exercise widgets
            try:
                cl.uuid_of(label, kind)
                return True
            except KeyError:
                return False
        run(c.wait_until(lambda cl: shown(cl, "Answer", "GuiTextMessage") and shown(cl, "Check", "GuiButtonMessage")))
        answer = c.uuid_of("Answer", "GuiTextMessage")
        run(c.set_value(answer, "[[cos(theta), -sin(theta)*cos(alpha), sin(theta)*sin(alpha), a*cos(theta)],"
                                " [sin(theta), cos(theta)*cos(alpha), -cos(theta)*sin(alpha), a*sin(theta)],"
                                " [0, sin(alpha), cos(alpha), d], [0, 0, 0, 1]]"))
        run(c.click(c.uuid_of("Check", "GuiButtonMessage")))
        run(c.wait_until(lambda cl: "Correct." in htmls(), timeout=60))
        # a wrong answer names the wrong entry
        run(c.set_value(answer, "[[cos(theta), -sin(theta)*cos(alpha), sin(theta)*sin(alpha), a*cos(theta)],"
                                " [sin(theta), cos(theta)*cos(alpha), cos(theta)*sin(alpha), a*sin(theta)],"
                                " [0, sin(alpha), cos(alpha), d], [0, 0, 0, 1]]"))
        run(c.click(c.uuid_of("Check", "GuiButtonMessage")))
        run(c.wait_until(lambda cl: "row 2, column 3 (wrong sign)" in htmls(), timeout=60))
        # progress was saved for this browser tab, under its own random id (never a client number)
        from lessons import ProgressStore

        tab_id = s.views["lesson"].anonymous_id
        assert re.fullmatch(r"anonymous-[0-9a-f]{16}", tab_id), tab_id
        wait(lambda: "dh_general_matrix" in ProgressStore(tmp_path / "progress").load(tab_id).solved)
        assert 1 in ProgressStore(tmp_path / "progress").load(tab_id).seen["01_dh_ur5"]
        assert not list((tmp_path / "progress").glob("browser-*"))
    finally:
        run(stack.aclose())
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)
        app.server.stop()
