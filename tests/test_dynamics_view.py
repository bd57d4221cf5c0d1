"""The Dynamics tab's logic without a browser: the step model, instructor input, drives, simulation thread.

References are independent of the code under test: ``robots.dynamics.numeric_dynamics`` (Jacobians
and their analytic derivatives) and ``robots.dynamics.rnea`` (Newton-Euler) for the numbers,
``robots.drives`` (D, V built from body positions) and finite differences of the drawn geometry for
the drive configurations, hand-derived equations for the instructor example, and closed-form motion
(q = cos t) / energy conservation for the integrator.
"""

from __future__ import annotations

import contextlib
import functools
import math
import threading
import time

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import robots
from app import dyn_model, dyn_sim
from robots import printing
from app.dyn_model import InputError
from robots import dynamics

PLANAR = robots.load("planar2r")
Q = np.array([0.3, 1.1])
QD = np.array([0.7, -1.3])
QDD = np.array([0.4, 2.0])


@pytest.fixture(scope="module")
def planar_model():
    return dyn_model.robot_model(PLANAR)


def _step(model, kind, indices=None):
    steps = [(i, s) for i, s in enumerate(model.steps) if s.kind == kind]
    if indices is None:
        return steps
    eom_steps = model.eom.steps
    for i, s in steps:
        offset = len(model.steps) - len(eom_steps)
        if i >= offset and eom_steps[i - offset].indices == indices:
            return i, s
    raise AssertionError(f"no {kind} step with indices {indices}")


# ---------------------------------------------------------------------------------- the step model
def test_planar_steps_follow_spongs_order(planar_model):
    kinds = [s.kind for s in planar_model.steps]
    order = ["velocity", "angular_velocity", "inertia", "inertia_entry", "potential", "christoffel",
             "christoffel_zeros", "coriolis", "gravity", "equation"]
    firsts = [kinds.index(k) for k in order]
    assert firsts == sorted(firsts), f"stages out of Spong's order: {list(zip(order, firsts))}"
    assert [s.number for s in planar_model.steps] == list(range(1, len(planar_model.steps) + 1))
    # every Christoffel symbol of a 2-joint arm: n^2 (n+1)/2 = 6 independent ones, with c_ijk = c_jik shown
    titles = [s.title for s in planar_model.steps if s.kind == "christoffel"]
    assert len(titles) == 6 and "Christoffel symbol c_121 = c_211" in titles
    assert all(s.mathml.count("<math") >= 1 for s in planar_model.steps)
    assert "Traceback" not in "".join(s.mathml for s in planar_model.steps)


def test_step_links_name_the_bodies_the_term_comes_from(planar_model):
    # c_121 = -m2 l1 lc2 sin q2 comes from link 2 only (frame 2); d_11 has shares of both links;
    # the velocity of link 1's centre of mass is about link 1 (frame 1).
    _, c121 = _step(planar_model, "christoffel", (0, 1, 0))
    assert c121.links == (2,)
    d11 = next(s for s in planar_model.steps if s.title == "Entry d_11 of D(q)")
    assert d11.links == (1, 2)
    v1 = next(s for s in planar_model.steps if s.title == "Velocity of the centre of mass of link 1")
    assert v1.links == (1,)


def test_numbers_at_the_pose_match_numeric_dynamics_and_rnea(planar_model):
    ref = dynamics.numeric_dynamics(PLANAR)
    values = planar_model.evaluate(Q, QD, QDD)
    i_D = next(i for i, s in enumerate(planar_model.steps) if s.kind == "inertia")
    np.testing.assert_allclose(values[i_D], ref.D(Q), rtol=1e-10, atol=1e-12)
    i_C = next(i for i, s in enumerate(planar_model.steps) if s.kind == "coriolis")
    np.testing.assert_allclose(values[i_C], ref.C(Q, QD), rtol=1e-10, atol=1e-12)
    c = ref.christoffel(Q)
    for i, s in _step(planar_model, "christoffel"):
        ii, jj, kk = planar_model.eom.steps[i - (len(planar_model.steps) - len(planar_model.eom.steps))].indices
        assert values[i] == pytest.approx(c[ii, jj, kk], abs=1e-12), s.title
    tau = [values[i] for i, s in enumerate(planar_model.steps) if s.kind == "equation"]
    np.testing.assert_allclose(tau, dynamics.rnea(PLANAR, Q, QD, QDD), rtol=1e-10, atol=1e-10)


def test_skew_matrix_is_Ddot_minus_2C_by_finite_differences(planar_model):
    ref = dynamics.numeric_dynamics(PLANAR)
    h = 1e-6
    Ddot = (ref.D(Q + h * QD) - ref.D(Q - h * QD)) / (2 * h)
    N = planar_model.skew(Q, QD)
    np.testing.assert_allclose(N, Ddot - 2 * ref.C(Q, QD), atol=1e-7)
    np.testing.assert_allclose(N + N.T, 0.0, atol=1e-12)
    assert "skew-symmetric ✓" in dyn_model.skew_html(N)


def test_ur5_gets_numbers_not_a_symbolic_derivation():
    ur5 = robots.load("ur5")
    assert not dyn_model.supports_symbolic(ur5)
    with pytest.raises(InputError, match="numbers at the pose"):
        dyn_model.robot_model(ur5)
    q, qd = np.array(ur5.home, float), np.linspace(-0.5, 0.5, 6)
    t = dyn_model.numeric_terms(ur5, q, qd)
    np.testing.assert_allclose(t.D @ np.zeros(6) + t.C @ qd + t.g, dynamics.rnea(ur5, q, qd, np.zeros(6)), atol=1e-9)
    np.testing.assert_allclose(t.skew + t.skew.T, 0.0, atol=1e-9)


def test_chain_mathml_breaks_long_steps_at_top_level_equals():
    assert printing.split_equals(r"c_{1} = \frac{1}{2}\left(a = b\right) = 0") == [
        "c_{1}", r"\frac{1}{2}\left(a = b\right)", "0"]
    html = printing.chain_mathml(r"c_{121} = " + " + ".join(f"x_{{{k}}}" for k in range(30)) + " = 0")
    assert html.count("<math") == 3


# ---------------------------------------------------------------------------------- instructor input
def test_instructor_example_gives_the_hand_derived_equations():
    m = dyn_model.instructor_model("[[m1*l1^2 + I1, 0], [0, I2]]", "m1*g*l1*sin(q1)", "q1, q2")
    s = {name: sp.Symbol(name, real=True) for name in ("m1", "l1", "I1", "I2", "g", "q1", "q2", "qdd1", "qdd2")}
    expected = [(s["m1"] * s["l1"] ** 2 + s["I1"]) * s["qdd1"] + s["m1"] * s["g"] * s["l1"] * sp.cos(s["q1"]),
                s["I2"] * s["qdd2"]]
    for got, want in zip(m.eom.tau, expected):
        assert sp.simplify(got - want) == 0
    assert m.missing == ("I1", "I2", "g", "l1", "m1") and not m.numeric
    with pytest.raises(InputError, match="need a value"):
        m.evaluate([0, 0], [0, 0])
    # with values: tau1 at rest at q1 = 0 is the gravity torque m1 g l1
    m = dyn_model.instructor_model("[[m1*l1^2 + I1, 0], [0, I2]]", "m1*g*l1*sin(q1)", "q1, q2",
                                   "m1 = 2, l1 = 0.5, I1 = 0.1, I2 = 0.2, g = 9.81")
    tau = [v for v, st_ in zip(m.evaluate([0, 0], [0, 0]), m.steps) if st_.kind == "equation"]
    assert tau == pytest.approx([2 * 9.81 * 0.5, 0.0])


@pytest.mark.parametrize("D, V, q, values, message", [
    ("[[1, 0], [1, 1]]", "0", "q1, q2", "", "must be symmetric: d12 and d21 differ"),
    ("[[1, 0]]", "0", "q1, q2", "", "1 x 2 but there are 2 joint variables"),
    ("[1, 2]", "0", "q1, q2", "", "written row by row"),
    ("[[1, 0], [0, 1]]", "__import__('os').system('true')", "q1, q2", "", "names starting with '_'"),
    ("[[1, 0], [0, 1", "0", "q1, q2", "", "not a formula I can read"),
    ("[[1, 0], [0, 1]]", "[1, 2]", "q1, q2", "", "V(q): a single expression"),
    ("[[1, 0], [0, 1]]", "0", "", "", "joint variable names"),
    ("[[1, 0], [0, 1]]", "0", "q1, q1", "", "must be different"),
    ("[[1, 0], [0, 1]]", "0", "q1, 2x", "", "use a letter"),
    ("[[1, 0], [0, 1]]", "0", "q1, sin", "", "reserved"),
    ("[[m]]", "0", "q1", "m = abc", "unknown name"),
    ("[[m]]", "0", "q1", "m 1", "write name = number"),
    ("[[m]]", "0", "q1", "q1 = 1", "joint variable"),
    ("[[m]]", "0", "q1", "m = 1/0", "m = 1/0"),
])
def test_bad_instructor_input_gives_a_clear_message(D, V, q, values, message):
    with pytest.raises(InputError) as info:
        dyn_model.instructor_model(D, V, q, values)
    assert message in str(info.value)


@settings(max_examples=60, deadline=None)
@given(st.text(alphabet="[]()0123456789+-*/^., qmsinco_e_x", max_size=40))
def test_any_typed_D_is_refused_cleanly_or_derived(text):
    """Whatever is typed, the result is a derivation or an InputError (what the tab shows), never a crash."""
    try:
        m = dyn_model.instructor_model(text, "0", "q1")
    except InputError as exc:
        assert str(exc)
    else:
        assert m.steps and m.steps[-1].kind == "equation"


def test_parse_vector_and_values():
    np.testing.assert_allclose(dyn_model.parse_vector("1, -0.5", 2), [1.0, -0.5])
    assert dyn_model.parse_vector("pi/2 0", 2)[0] == pytest.approx(math.pi / 2)
    with pytest.raises(InputError, match="expected 2 numbers"):
        dyn_model.parse_vector("1", 2)
    assert dyn_model.parse_values("a = 1; b = 2\nc = -3") == {"a": 1.0, "b": 2.0, "c": -3.0}


# ---------------------------------------------------------------------------------- the three drives
@pytest.mark.parametrize("name", ["direct", "remote", "five_bar"])
def test_typed_drive_D_and_V_parse_back_to_robots_drives(name):
    """The instructor route (typed text -> robots.expr.parse -> euler_lagrange) on the drive's own
    D(q), V(q) text gives the D and V robots.drives builds from the body positions."""
    from robots import drives

    ref = drives.drive(name)
    m = dyn_model.instructor_model(ref.D_text, ref.V_text, "q1, q2")
    names = {s.name: s for s in ref.D.free_symbols | ref.V.free_symbols}
    swap = {s: names[s.name] for s in m.eom.D.free_symbols | sp.sympify(m.eom.V).free_symbols if s.name in names}
    assert sp.simplify(sp.Matrix(m.eom.D).xreplace(swap) - ref.D) == sp.zeros(2, 2)
    assert sp.simplify(sp.sympify(m.eom.V).xreplace(swap) - ref.V) == 0


def test_direct_drive_is_the_planar2r_derived_from_its_dh_table(planar_model):
    from robots import drives

    d = drives.drive("direct")
    m = dyn_model.instructor_model(d.D_text, d.V_text, "q1, q2")
    names = {s.name: s for s in planar_model.eom.D.free_symbols}
    swap = {s: names[s.name] for s in m.eom.D.free_symbols if s.name in names}
    assert sp.simplify(sp.Matrix(m.eom.D).xreplace(swap) - planar_model.eom.D) == sp.zeros(2, 2)


def test_remote_drive_has_no_coriolis_terms_and_five_bar_decouples():
    from robots import drives

    r = drives.drive("remote")
    remote = dyn_model.instructor_model(r.D_text, r.V_text, "q1, q2")
    c = remote.eom.christoffel
    assert c[0][1][0] == 0 and c[0][1][1] == 0          # c_121 = c_122 = 0: no q̇1 q̇2 terms
    assert c[1][1][0] != 0 and c[0][0][1] != 0          # centrifugal terms remain
    five = drives.drive("five_bar")
    m = dyn_model.instructor_model(five.D_text, five.V_text, "q1, q2", five.values_text)
    for q in ([0.2, 1.0], [-1.0, 2.5]):       # m3 lc3 l2 = m4 lc4 l1 at the defaults: C = 0, tau_k in q_k only
        values = m.evaluate(q, [1.0, -2.0], [0.5, 0.7])
        C = next(v for v, s in zip(values, m.steps) if s.kind == "coriolis")
        np.testing.assert_allclose(C, 0.0, atol=1e-12)
        tau = [v for v, s in zip(values, m.steps) if s.kind == "equation"]
        other = m.evaluate([q[0], q[1] + 0.9], [1.0, -2.0], [0.5, 0.7])
        assert [v for v, s in zip(other, m.steps) if s.kind == "equation"][0] == pytest.approx(tau[0])


# ---------------------------------------------------------------------------------- simulation thread
@pytest.fixture(scope="module")
def planar_sim_model():
    from robots import simulate

    return simulate.compile_model(PLANAR)


def test_thread_advance_conserves_energy_and_plots_it(planar_sim_model):
    sim = dyn_sim.SimThread(planar_sim_model, [0.3, 0.5])
    frame = sim.advance(2.0)
    assert frame.t == pytest.approx(2.0)
    assert abs(frame.E - sim.e0) / abs(sim.e0) < 1e-7, "RK4 at 1 kHz drifts"
    assert np.linalg.norm(frame.q - [0.3, 0.5]) > 0.1, "the arm should fall under gravity"
    # the torque sliders' scale: g(q) by differences of V matches Newton-Euler's gravity torques
    g = dyn_sim.gravity_torque(planar_sim_model, [0.3, 0.5])
    np.testing.assert_allclose(g, robots.dynamics.numeric_dynamics(PLANAR).g([0.3, 0.5]), rtol=1e-5, atol=1e-6)
    hold = dyn_sim.SimThread(planar_sim_model, [0.3, 0.5])
    hold.tau = g
    np.testing.assert_allclose(hold.advance(0.5).q, [0.3, 0.5], atol=1e-5)
    svg = dyn_sim.energy_svg(sim.history, e0=sim.e0)
    assert "<svg" in svg and "E drift since the start" in svg


def test_thread_plays_pauses_and_stops(planar_sim_model):
    frames: list[dyn_sim.Frame] = []
    got = threading.Event()

    def on_frame(frame):
        frames.append(frame)
        if len(frames) >= 3:
            got.set()

    sim = dyn_sim.SimThread(planar_sim_model, [0.3, 0.5], on_frame=on_frame)
    sim.play()
    assert got.wait(20), "no frames from the simulation thread"
    sim.pause()
    time.sleep(0.3)                     # a frame in flight may still land
    n, t = len(frames), sim.t
    time.sleep(0.3)
    assert len(frames) == n and sim.t == t, "a paused simulation kept integrating"
    assert all(b.t > a.t for a, b in zip(frames, frames[1:]))
    sim.stop()
    assert not sim.alive


def test_thread_ends_when_the_tab_closes(planar_sim_model):
    closed = threading.Event()
    sim = dyn_sim.SimThread(planar_sim_model, [0.3, 0.5], alive_check=lambda: not closed.is_set())
    sim.play()
    sim.pause()                          # even paused, the thread notices
    closed.set()
    deadline = time.monotonic() + 5
    while sim.alive and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not sim.alive


def test_divergence_is_reported_not_raised():
    from robots import simulate

    bad = simulate.Model("bad", 1, lambda q, qd, tau, gravity=True, friction=0.0: [float("nan")],
                         lambda q, qd, gravity=True: (0.0, 0.0))
    errors = []
    done = threading.Event()
    sim = dyn_sim.SimThread(bad, [0.0], on_error=lambda exc: (errors.append(exc), done.set()))
    sim.play()
    assert done.wait(10)
    assert isinstance(errors[0], FloatingPointError) and "reset" in str(errors[0]).lower()
    sim.stop()
    assert not sim.alive


def test_wrap_angles():
    np.testing.assert_allclose(dyn_sim.wrap_angles(np.array([3 * math.pi, 0.5]), ("R", "P")), [-math.pi, 0.5])


# ---------------------------------------------------------------------------------- the view on a live session
@contextlib.contextmanager
def _live_tab(robot: str):
    """An in-process app on ``robot`` with one raw websocket client (no browser): yields
    ``(session, close_tab)``; ``close_tab()`` disconnects the client, as a closed browser tab does."""
    import asyncio  # noqa: PLC0415
    import socket  # noqa: PLC0415

    from app import server as app_server  # noqa: PLC0415
    from tests.support.viser_wire import WireClient  # noqa: PLC0415
    from tests.test_app_unit import _wait  # noqa: PLC0415

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    app = app_server.start("127.0.0.1", port, robot=robot)
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    stack = contextlib.AsyncExitStack()
    closed: list[bool] = []

    def close_tab() -> None:
        if not closed:
            closed.append(True)
            asyncio.run_coroutine_threadsafe(stack.aclose(), loop).result(30)

    try:
        asyncio.run_coroutine_threadsafe(stack.enter_async_context(WireClient.connect(f"http://127.0.0.1:{port}")),
                                         loop).result(30)
        _wait(lambda: len(app.sessions) == 1 and getattr(next(iter(app.sessions.values())), "ready", True),
              timeout=60.0)
        yield next(iter(app.sessions.values())), close_tab
    finally:
        close_tab()
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)
        app.server.stop()


def test_view_on_a_live_session_derives_simulates_and_stops_when_the_tab_closes():
    """In-process app + a raw websocket client (no browser): derive, numbers, drives, simulate, disconnect."""
    from app.views import derivation as derivation_view
    from app.views import drives as drives_view
    from tests.test_app_unit import _wait

    wait = functools.partial(_wait, timeout=60.0)
    with _live_tab("planar2r") as (session, close_tab):
        view = session.views["derivation"]
        drives = session.views["drives"]
        sim_view = session.views["simulation"]

        wait(lambda: view.model is not None)   # the planar 2R's derivation comes on its own
        assert view.model.title.startswith(PLANAR.title)
        # (the model is set, then the document and the message are laid out: wait for both)
        wait(lambda: all(f"id='dh-step-{s.number}'" in view.w["document"].content for s in view.model.steps))
        wait(lambda: "steps" in view.w["message"].content)    # every step, at once
        c121 = next(i for i, s in enumerate(view.model.steps) if s.title == "Christoffel symbol c_121 = c_211")
        with session.lock:
            view.select_step(c121)
            view.w["evaluate"].value = True
            view.render_numbers(force=True)
        assert f"id='dh-step-{c121 + 1}' class='dh-step dh-current'" in view.w["document"].content
        assert view.w["document"].content.count("dh-step dh-current") == 1
        ref = dynamics.numeric_dynamics(PLANAR).christoffel(session.q)[0, 1, 0]
        assert f"{ref:.4g}".replace("-", "&#x2212;") in view.w["step_numbers"].content
        assert "skew-symmetric ✓" in view.w["skew"].content

        with session.lock:
            drives.show(drives_view.SHOW_ALL)
        assert all(d.root.visible for d in drives.drives.values())
        with session.lock:
            drives.show(drives_view.DRIVES[2].title)
        assert [d.root.visible for d in drives.drives.values()] == [False, False, True]

        with session.lock:
            view.derive(derivation_view.INSTRUCTOR, instructor=("[[1, 0], [1, 1]]", "0", "q1, q2", ""))
        wait(lambda: "must be symmetric" in view.w["message"].content)

        q0 = session.q
        with session.lock:
            sim_view.reset(then_play=True)
        wait(lambda: sim_view.sim is not None and sim_view.sim.alive and sim_view.sim.t > 0.2)
        assert np.linalg.norm(session.q - q0) > 1e-3, "the simulation does not move the arm"
        with session.lock:
            sim_view.pause()
        t = sim_view.sim.t
        time.sleep(0.5)
        assert sim_view.sim.t == pytest.approx(t, abs=0.2), "a paused simulation kept integrating"
        with session.lock:
            sim_view.play()
        wait(lambda: sim_view.sim.t > t + 0.1)

        # another robot: the drive drawings go, the torque sliders are the new robot's
        sim = sim_view.sim
        session.set_robot("ur5")
        wait(lambda: not sim.alive, timeout=10)
        assert drives.scene_nodes == {} and drives.drives == {}
        assert [s.label for s in sim_view.w["tau"]] == [f"τ{k} [N m]" for k in range(1, 7)]
        session.set_robot("planar2r")
        with session.lock:
            sim_view.reset(then_play=True)
        wait(lambda: sim_view.sim is not None and sim_view.sim.alive and sim_view.sim.t > 0.1)
        sim = sim_view.sim
        close_tab()                                                           # the tab closes
        wait(lambda: session.closed)
        wait(lambda: not sim.alive, timeout=10)


def test_the_ur5_numbers_follow_the_pose_only_while_their_notebook_tab_is_shown():
    """A UR5 tab computes D(q), C, g at the pose for its Derivation tab only while its page shows
    that tab (``session.shown_tab``, reported by the page); opened later, the tab catches up with the
    pose it missed.  The numbers are compared with RNEA; the Matrices tab does the same with T."""
    from tests.test_app_unit import _wait

    wait = functools.partial(_wait, timeout=60.0)
    ur5 = robots.load("ur5")
    with _live_tab("ur5") as (session, _close_tab):
        view = session.views["derivation"]
        numbers = lambda: view.w["numeric_only"].content  # noqa: E731
        assert session.shown_tab is None      # a raw client never reports: every tab counts as shown
        session.tab_shown("Lesson")           # what a page reports once it has loaded
        before = numbers()
        q = np.radians([30.0, -60.0, 45.0, -90.0, 20.0, 10.0])
        session.set_pose(q)
        time.sleep(0.5)                       # (past the throttle: the refresher has run)
        assert numbers() == before, "numbers computed for a Derivation tab nobody sees"
        session.tab_shown("Derivation")       # the page reports the tab the student opened
        wait(lambda: "30.0°, -60.0°, 45.0°" in numbers())
        g = dynamics.rnea(ur5, q, np.zeros(6), np.zeros(6))       # g(q): RNEA at rest
        assert f"<mn>{g[1]:.3f}</mn>".replace("-", "−") in numbers()          # g(q) [N m], 3 decimals
        session.set_pose(np.radians([0.0, -60.0, 45.0, -90.0, 20.0, 10.0]))   # shown: follows the pose
        wait(lambda: "(0.0°, -60.0°" in numbers())
        matrices = session.views["matrices"]
        T_then = matrices.numeric_T.content
        session.tab_shown("Matrices")
        shown = numbers()
        session.set_pose(q)
        T = robots.fk(ur5, q)[-1]
        wait(lambda: f"{T[0, 3]:.3f}".replace("-", "−") in matrices.numeric_T.content)   # shown: follows
        assert numbers() == shown
        session.tab_shown("Derivation")
        wait(lambda: "(30.0°, -60.0°" in numbers())
        session.set_pose(np.radians([0.0, -60.0, 45.0, -90.0, 20.0, 10.0]))
        time.sleep(0.5)
        assert T_then != matrices.numeric_T.content and f"{T[0, 3]:.3f}".replace("-", "−") in matrices.numeric_T.content


def test_tabs_asking_for_the_same_derivation_at_once_share_one_worker_call():
    """A class opening the Derivation tab together: one worker call per derivation, not one per tab."""
    from app.jobs import SharedResults
    from app.views import derivation

    shared = SharedResults(8)
    calls = []

    def compute():
        calls.append(1)
        time.sleep(0.3)
        return "result"

    results = []
    threads = [threading.Thread(target=lambda: results.append(shared.get(("drives_html",), compute)))
               for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    assert results == ["result"] * 8
    assert calls == [1]
    assert shared.in_flight() == 0
    assert isinstance(derivation.MODELS, SharedResults)  # the one cache the views use