"""The classroom app without a browser: CLI, HTTP, port-in-use, and the session math over raw viser clients.

The in-process server is driven by :class:`tests.support.viser_wire.WireClient` (viser's own wire
protocol), and the assertions compare what the session shows (slider values, frame poses,
readouts) with independent computations (robots.fk, scipy rotations, the det J formula).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import socket
import subprocess
import sys
import textwrap
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import robots
from app import server as app_server
from app import session as app_session
from app.session import Pose
from app.views.controls import format_readout
from robots.singularity import highlight as singular_highlight
from app.scene import quat_wxyz
from tests.support.viser_wire import WireClient
from tests.support.scene_chain import frame_path, received_world_frames, world_frames

REPO = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(predicate, timeout=40.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.02)
    raise TimeoutError("condition not met")


@contextlib.contextmanager
def _running(**kwargs):
    port = _free_port()
    app = app_server.start("127.0.0.1", port, **kwargs)
    try:
        yield app, f"http://127.0.0.1:{port}"
    finally:
        app.server.stop()


@contextlib.contextmanager
def _clients(url, count=1):
    """``count`` raw clients connected in a background event loop; yields (loop, [WireClient])."""
    loop = asyncio.new_event_loop()
    stack = contextlib.AsyncExitStack()
    import threading

    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()

    async def open_all():
        clients = [await stack.enter_async_context(WireClient.connect(url)) for _ in range(count)]
        # A tab's widgets arrive in build order (shared panels, then the robot's sliders): once a
        # client holds a joint slider it also holds the Robot dropdown and the Presenter token.
        for c in clients:
            await c.wait_until(timeout=60, condition=lambda cl: bool(cl.elements("GuiSliderMessage")))
        return clients

    clients = asyncio.run_coroutine_threadsafe(open_all(), loop).result(90)
    try:
        yield loop, clients
    finally:
        asyncio.run_coroutine_threadsafe(stack.aclose(), loop).result(30)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)


def _run(loop, coro, timeout=30):
    return asyncio.run_coroutine_threadsafe(coro, loop).result(timeout)


# ------------------------------------------------------------------------------ command line
def test_cli_help_lists_the_options():
    out = subprocess.run([sys.executable, "-m", "app", "--help"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    for flag in ("--host", "--port", "--robot", "--presenter"):
        assert flag in out.stdout


def test_port_in_use_is_one_clear_line_and_exit_code_1():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        out = subprocess.run([sys.executable, "-m", "app", "--port", str(port)], cwd=REPO, capture_output=True,
                             text=True, timeout=60)
    assert out.returncode == 1
    assert "Traceback" not in out.stderr + out.stdout
    lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "already in use" in lines[0] and str(port) in lines[0]


def test_unknown_robot_is_a_clear_error():
    out = subprocess.run([sys.executable, "-m", "app", "--robot", "r2d2", "--port", str(_free_port())], cwd=REPO,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "unknown robot 'r2d2'" in out.stderr and "Traceback" not in out.stderr


def test_subprocess_prints_url_serves_200_prints_token_and_stops_cleanly():
    port = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "app", "--port", str(port), "--presenter"], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not any(ln.startswith("presenter token:") for ln in lines):
            lines.append(proc.stdout.readline().strip())
        assert any(f"http://127.0.0.1:{port}/" in ln for ln in lines), lines
        token = next(ln for ln in lines if ln.startswith("presenter token:")).split(":", 1)[1].strip()
        assert len(token) >= 6
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            assert r.status == 200
        proc.send_signal(2)  # Ctrl-C
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0, out
        assert "Traceback" not in out
    finally:
        if proc.poll() is None:
            proc.kill()


# ------------------------------------------------------------------------------ pure helpers
def test_quaternion_matches_scipy():
    rng = np.random.default_rng(0)
    for R in Rotation.random(200, random_state=rng):
        w, x, y, z = quat_wxyz(R.as_matrix())
        ref = R.as_quat()  # x, y, z, w
        assert np.allclose(np.sign(w) * np.array([x, y, z, w]), np.sign(ref[3]) * ref, atol=1e-9)


def test_readout_names_the_singularity():
    arm = robots.load("ur5")
    q = np.array([0.0, -1.2, 1.0, -1.4, 0.01, 0.0])
    text = format_readout(Pose.compute(arm, q))
    assert "singular — wrist singularity: sin q5 = 0.01" in text
    assert "det J = " in text and "m³" in text and "manipulability" in text
    q[4] = 1.0
    text = format_readout(Pose.compute(arm, q))
    assert "singular" not in text
    # det J shown = a2 a3 s3 s5 (a2 c2 + a3 c23 + d5 s234), the published closed form
    p = arm.parameters
    det = p["a2"] * p["a3"] * math.sin(q[2]) * math.sin(q[4]) * (
        p["a2"] * math.cos(q[1]) + p["a3"] * math.cos(q[1] + q[2]) + p["d5"] * math.sin(q[1] + q[2] + q[3]))
    assert f"det J = {det:.4g} m³" in text


def test_singular_highlight_wrist_draws_axes_of_joints_4_and_6():
    arm = robots.load("ur5")
    links, axes = singular_highlight(arm, "wrist")
    assert axes == [3, 5] and links == [4, 5, 6]
    links, axes = singular_highlight(arm, "elbow")
    assert links == [2, 3] and axes == []
    links, axes = singular_highlight(robots.load("planar2r"), "elbow")
    assert links == [1, 2]


# ------------------------------------------------------------------------------ live server
def test_http_200_and_a_tab_gets_its_own_sliders_in_degrees():
    with _running(robot="ur5") as (app, url):
        with urllib.request.urlopen(url + "/", timeout=10) as r:
            assert r.status == 200
        with _clients(url) as (loop, (c,)):
            _run(loop, c.wait_until(timeout=40, condition=lambda cl: "q5 (wrist 2) [deg]" in cl.labels("GuiSliderMessage")))
            labels = c.labels("GuiSliderMessage")
            arm = robots.load("ur5")
            assert [f"{lab} [deg]" for lab in arm.joint_labels] == labels[:6]
            home_deg = [math.degrees(v) for v in arm.home]
            values = [c.value_of(c.slider_uuid(f"{lab} [deg]")) for lab in arm.joint_labels]
            assert np.allclose(values, home_deg, atol=1e-6)
            _wait(lambda: len(app.sessions) == 1 and next(iter(app.sessions.values())).ready)
            session = next(iter(app.sessions.values()))

            # Moving q5 from the browser side: the session stores radians; each DH frame is nested in
            # the previous, so only frame 5 (A_5) is re-sent, and the composed frames are fk's.
            _run(loop, asyncio.sleep(0.5))
            before = len(c.messages)
            _run(loop, c.set_value(c.slider_uuid("q5 (wrist 2) [deg]"), 1.0))
            _wait(lambda: abs(session.q[4] - math.radians(1.0)) < 1e-12)
            T = robots.fk(arm, session.q)
            held = world_frames((h.position, h.wxyz) for h in session.robot_scene.frames)
            _run(loop, c.wait_until(timeout=40, condition=lambda cl: np.allclose(
                received_world_frames(cl.messages, "/robots/ur5", 6)[6], T[6], atol=1e-9)))
            for i in range(7):
                assert np.allclose(held[i], T[i], atol=1e-9), i
            moved = {m["name"] for m in c.messages[before:]
                     if m["type"] in ("SetPositionMessage", "SetOrientationMessage") and m["name"].startswith("/robots/")}
            assert moved == {frame_path("/robots/ur5", 5)}, moved
            assert "singular — wrist singularity: sin q5 = 0.0175" in session.views["controls"].readout.content

            # set_pose (radians) moves the sliders (degrees) and clips to the joint limits.
            session.set_pose([0.1, -1.0, 4.0, 0.0, 0.5, 0.0])
            assert session.q[2] == pytest.approx(math.pi)  # elbow limit +-180 deg
            _run(loop, c.wait_until(timeout=40, condition=lambda cl: abs(cl.value_of(cl.slider_uuid("q3 (elbow) [deg]")) - 180.0) < 1e-9))
            assert c.value_of(c.slider_uuid("q1 (shoulder pan) [deg]")) == pytest.approx(math.degrees(0.1))


def test_robot_switch_buttons_overlays_and_ik_drag():
    with _running(robot="ur5") as (app, url):
        with _clients(url) as (loop, (c,)):
            _wait(lambda: len(app.sessions) == 1 and next(iter(app.sessions.values())).ready)
            s = next(iter(app.sessions.values()))
            s.set_robot("planar2r")
            assert s.robot.name == "planar2r" and s.q.shape == (2,)
            _run(loop, c.wait_until(timeout=40, condition=lambda cl: "q2 (elbow) [deg]" in cl.labels("GuiSliderMessage")))
            controls = s.views["controls"]
            controls.press("zero")
            assert np.allclose(s.q, 0.0)
            assert "singular — elbow singularity: sin q2 = 0" in controls.readout.content
            controls.press("random")
            lo = [s.robot.dh[i].limits[0] for i in s.robot.joint_rows]
            hi = [s.robot.dh[i].limits[1] for i in s.robot.joint_rows]
            assert np.all(s.q >= lo) and np.all(s.q <= hi)
            controls.press("home")
            assert np.allclose(s.q, s.robot.home)

            s.set_overlays(frames=False, labels=False, dh_row=2)
            sc = s.robot_scene
            assert not any(h.show_axes for h in sc.frames) and not any(h.visible for h in sc.labels)
            assert all(h.visible for h in sc.dh_overlays[1]) and not any(h.visible for h in sc.dh_overlays[0])
            overlays = s.views["overlays"]
            assert overlays.frames.value is False and overlays.dh_row.value == "row 2"
            s.set_overlays(dh_row=None)
            assert not any(h.visible for g in sc.dh_overlays for h in g)

            # IK drag: the target pose of another configuration -> the session reaches it.
            q_goal = np.array([0.7, 1.1])
            T_goal = robots.fk(s.robot, q_goal)[-1]

            s.views["ik"].drag_to(T_goal)
            assert np.allclose(robots.fk(s.robot, s.q)[-1][:2, 3], T_goal[:2, 3], atol=1e-5)

            s.highlight_links([1], (0, 255, 0))
            assert all(tuple(h.color) == (0, 255, 0) for h in sc.parts[1])
            s.clear_highlight()
            assert all(tuple(h.color) == sc.base_colors[id(h)] for h in sc.parts[1])


def test_callback_errors_go_to_the_status_line(caplog):
    with _running(robot="planar2r") as (app, url):
        with _clients(url) as (loop, (c,)):
            _wait(lambda: len(app.sessions) == 1 and next(iter(app.sessions.values())).ready)
            s = next(iter(app.sessions.values()))
            s.guard(lambda: s.set_robot("no_such_robot"))()
            assert "Error:" in s.status_text
            assert "Traceback" in caplog.text


def test_background_work_is_delivered_and_times_out():
    with _running(robot="planar2r") as (app, url):
        with _clients(url) as (loop, (c,)):
            _wait(lambda: len(app.sessions) == 1 and next(iter(app.sessions.values())).ready)
            s = next(iter(app.sessions.values()))
            got = []
            s.run_in_background(lambda: 6 * 7, on_done=got.append, progress_text="working…").result(10)
            _wait(lambda: got == [42])
            errors = []
            s.run_in_background(lambda: time.sleep(1.0), on_done=got.append, timeout_s=0.1, on_error=errors.append)
            _wait(lambda: errors)
            assert isinstance(errors[0], TimeoutError)
            time.sleep(1.2)
            assert got == [42]  # the late result is dropped


def test_presenter_drives_followers_and_a_wrong_token_changes_nothing():
    with _running(robot="ur5", presenter=True) as (app, url):
        assert app.token
        with _clients(url, 2) as (loop, (c1, c2)):
            _wait(lambda: len(app.sessions) == 2 and all(s.ready for s in app.sessions.values()))
            a, b = list(app.sessions.values())
            assert a.follower and b.follower and all(sl.disabled for sl in a.views["controls"].sliders)
            app.try_presenter(a, "WRONGTOKEN")
            assert a.follower and app.presenter is None and "Wrong presenter token" in a.status_text
            # the browser path: typing the token into "Presenter token"
            uuid_a = next(m["uuid"] for m in c1.elements("GuiTextMessage") if m["props"]["label"] == "Presenter token")
            _run(loop, c1.set_value(uuid_a, app.token))
            _wait(lambda: app.presenter is not None)
            a, b = (a, b) if app.presenter is a else (b, a)  # whichever session is raw client c1
            _wait(lambda: app.presenter is a)
            assert not a.follower and not any(sl.disabled for sl in a.views["controls"].sliders)
            assert b.follower and all(sl.disabled for sl in b.views["controls"].sliders)
            a.set_pose([0.3, -1.0, 1.2, -1.5, 0.8, 0.2])
            assert np.allclose(b.q, a.q)
            _run(loop, c2.wait_until(timeout=40, condition=lambda cl: abs(cl.value_of(cl.slider_uuid("q1 (shoulder pan) [deg]"))
                                                    - math.degrees(0.3)) < 1e-6))
            b.views["controls"].move_joint(0)  # a follower's own slider events are ignored
            assert np.allclose(b.q, a.q)
            a.set_robot("planar2r")
            assert b.robot.name == "planar2r" and np.allclose(b.q, a.q)


def test_a_failing_extra_view_shows_an_error_tab(tmp_path, monkeypatch):
    pkg = tmp_path / "broken_views"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "bad_view.py").write_text(textwrap.dedent("""
        def build(session):
            raise RuntimeError("boom in build")
    """))
    (pkg / "good_view.py").write_text(textwrap.dedent("""
        def build(session):
            tab = session.add_tab("Good")
            with tab:
                session.gui.add_markdown("hello from a view")
            session.on_pose(lambda s: setattr(s, "_seen_q", s.q))
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(app_server, "EXTRA_VIEWS", ("broken_views.bad_view", "broken_views.good_view"))
    with _running(robot="planar2r") as (app, url):
        with _clients(url) as (loop, (c,)):
            _run(loop, c.wait_until(timeout=40, condition=lambda cl: any("boom in build" in m["props"].get("_markdown", "")
                                                   for m in cl.elements("GuiMarkdownMessage"))))
            _run(loop, c.wait_until(timeout=40, condition=lambda cl: any("hello from a view" in m["props"].get("_markdown", "")
                                                   for m in cl.elements("GuiMarkdownMessage"))))
            s = next(iter(app.sessions.values()))
            s.set_pose([0.2, 0.3])
            assert np.allclose(s._seen_q, [0.2, 0.3])


def test_symbolic_buttons_fill_the_panels_and_three_link_has_no_det():
    with _running(robot="planar2r") as (app, url):
        with _clients(url) as (loop, (c,)):
            _wait(lambda: len(app.sessions) == 1 and next(iter(app.sessions.values())).ready)
            s = next(iter(app.sessions.values()))
            p = s.views["matrices"]
            # The server-side tab is ready; wait until this client has received its buttons too.
            _run(loop, c.wait_until(timeout=60, condition=lambda cl: any(
                m["props"].get("label") == "Derive symbolic Aᵢ, T, J" for m in cl.elements("GuiButtonMessage"))))
            _run(loop, c.click(c.uuid_of("Derive symbolic Aᵢ, T, J", "GuiButtonMessage")))
            _wait(lambda: "<math" in p.symbolic_T.content and "<math" in p.symbolic_J.content)
            assert "(symbolic)" in p.symbolic_A.content
            _run(loop, c.click(c.uuid_of("Derive det J (symbolic)", "GuiButtonMessage")))
            _wait(lambda: "<math" in p.symbolic_det.content)
            assert "<math" in p.dh_table.content  # the DH table arrived from the background
            # the numeric T_0^2 shown is fk at the current pose, rounded to 3 decimals
            T = robots.fk(s.robot, s.q)[-1]
            assert f"{T[0, 3]:.3f}".replace("-", "−") in p.numeric_T.content

            s.set_robot("three_link")
            q = s.q
            text = s.views["controls"].readout.content
            assert "not square" in text
            rows = [("vx", "vy", "vz", "wx", "wy", "wz").index(r) for r in s.robot.task_rows]
            J = robots.jacobian(s.robot, q)[rows]
            assert J.shape[0] != J.shape[1]
            mu = math.sqrt(np.linalg.det(J.T @ J))  # product of the singular values of the task rows
            assert f"manipulability = {mu:.4g}" in text
            assert p.det_button.visible is False
            s.set_robot("planar2r")
            assert p.det_button.visible is True
            s.set_robot("three_link")
            assert p.det_button.visible is False


def test_a_prismatic_robot_from_a_file_shows_metres():
    arm = robots.load_file(REPO / "tests" / "data" / "cylindrical_rpp.toml")
    with _running(robot="planar2r") as (app, url):
        with _clients(url) as (loop, (c,)):
            _wait(lambda: len(app.sessions) == 1 and next(iter(app.sessions.values())).ready)
            s = next(iter(app.sessions.values()))
            s.set_robot(arm)
            controls = s.views["controls"]
            assert s.robot is arm and controls.robot.value == arm.name
            labels = [sl.label for sl in controls.sliders]
            assert labels == ["q1 (base) [deg]", "q2 (lift) [m]", "q3 (reach) [m]"]
            s.set_pose([0.5, 0.25, 0.4])
            values = [sl.value for sl in controls.sliders]
            assert values == pytest.approx([math.degrees(0.5), 0.25, 0.4])
            assert (controls.sliders[1].min, controls.sliders[1].max) == (0.0, 0.6)
            T = robots.fk(arm, s.q)
            held = world_frames((h.position, h.wxyz) for h in s.robot_scene.frames)  # nested frames, composed
            for i in range(len(T)):
                assert np.allclose(held[i], T[i], atol=1e-12), i
            controls.sliders[2].value = 0.55  # runs the slider callback: metres, no degree conversion
            assert s.q[2] == pytest.approx(0.55)


def test_ik_drag_over_the_wire_reaches_the_target_and_moves_the_sliders():
    """A browser's gizmo drag (drag start, pose update, drag end messages) solves IK for the tab."""
    with _running(robot="planar2r") as (app, url):
        with _clients(url) as (loop, (c,)):
            m = _run(loop, c.wait_for(lambda m: m["type"] == "TransformControlsMessage", timeout=60))
            _wait(lambda: len(app.sessions) == 1 and next(iter(app.sessions.values())).ready)
            s = next(iter(app.sessions.values()))
            q_goal = [0.7, 1.1]
            T = robots.fk(s.robot, q_goal)[-1]
            name, owner = m["name"], m.get("owner", "")

            async def drag():
                await c.send({"type": "TransformControlsDragStartMessage", "name": name, "owner": owner})
                await c.send({"type": "TransformControlsUpdateMessage", "name": name, "owner": owner,
                              "wxyz": list(quat_wxyz(T)), "position": [float(x) for x in T[:3, 3]]})
                await c.send({"type": "TransformControlsDragEndMessage", "name": name, "owner": owner})
            _run(loop, drag())
            _wait(lambda: np.allclose(robots.fk(s.robot, s.q)[-1][:2, 3], T[:2, 3], atol=1e-5))
            assert np.allclose(s.q, q_goal, atol=1e-4)  # from home (30, 60) deg: the same elbow branch
            _run(loop, c.wait_until(timeout=40, condition=lambda cl: abs(
                cl.value_of(cl.slider_uuid("q2 (elbow) [deg]")) - math.degrees(1.1)) < 1e-2))


def test_every_lesson_panel_name_says_where_to_look():
    from app.views.lessons import PANEL_PLACES, look_at_html
    from lessons.model import PANELS

    assert set(PANEL_PLACES) == set(PANELS)
    places = {"Joints", "Singularity", "View", "Lesson", "Derivation", "Matrices", "Drives"}
    assert {where for where, _ in PANEL_PLACES.values()} <= places
    line = look_at_html(("dh_table", "matrices", "jacobian"))
    assert "<b>Matrices</b> (the DH table, Aᵢ and T, J)" in line
    assert look_at_html(()) == ""


# ------------------------------------------------------------------------------ 3D labels kept apart
def _camera_looking_at(position, target, width, height, fov):
    """A ViewerCameraMessage of a camera at ``position`` looking at ``target`` (z up), from scipy."""
    from scipy.spatial.transform import Rotation as R_

    forward = np.subtract(target, position) / np.linalg.norm(np.subtract(target, position))
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    x, y, z, w = R_.from_matrix(np.stack([right, np.cross(forward, right), forward], axis=1)).as_quat()
    from tests.support.viser_wire import camera_message

    m = camera_message()
    m.update(wxyz=[w, x, y, z], position=list(position), look_at=list(target), image_width=width,
             image_height=height, fov=fov)
    return m


def _screen_boxes(labels, camera):
    """Each received label's box on the client's screen: an independent pinhole projection of its
    received world point, the box of its text at its received anchor (app.label_layout's sizes)."""
    from app.label_layout import anchor_box, text_size

    R = Rotation.from_quat([*camera["wxyz"][1:], camera["wxyz"][0]]).as_matrix()
    f = 0.5 * camera["image_height"] / math.tan(0.5 * camera["fov"])
    out = {}
    for name, label in labels.items():
        x, y, z = R.T @ (np.asarray(label["point"]) - camera["position"])
        if z <= 0:
            continue
        uv = (0.5 * camera["image_width"] + f * x / z, 0.5 * camera["image_height"] + f * y / z)
        out[name] = anchor_box(label["anchor"], uv, text_size(label["text"], label["font_scale"]))
    return out


def _overlaps(boxes):
    from app.label_layout import overlap

    names = sorted(boxes)
    return [(a, b) for i, a in enumerate(names) for b in names[i + 1:] if overlap(boxes[a], boxes[b]) > 0]


def test_the_labels_a_tab_receives_never_overlap_on_its_screen():
    """UR5 with the DH parameters of row 1 shown, seen from six sides: from most of them the labels
    as first built cover each other ({3}/{4}/{5} at the wrist, {0}, {1} and "d₁ = ..." at the base);
    the server re-anchors them for the tab's own camera once it is still, so that none covers another."""
    from tests.support.scene_chain import received_labels

    with _running(robot="ur5") as (app, url):
        with _clients(url) as (loop, (c,)):
            _wait(lambda: len(app.sessions) == 1 and next(iter(app.sessions.values())).ready)
            session = next(iter(app.sessions.values()))
            session.tab_shown("Lesson")  # as the page reports once it has loaded: the frame labels come then
            session.set_overlays(dh_row=1)
            _run(loop, c.wait_until(timeout=20, condition=lambda cl: len(received_labels(cl.messages)) == 8))
            first = {name: {**label, "anchor": label["first_anchor"]}
                     for name, label in received_labels(c.messages, first_anchors=True).items()}
            assert len(first) == 8, sorted(first)            # {0}..{6} and d₁ (a₁ = 0 joins it)
            covered_as_built = 0
            for azimuth in range(0, 360, 60):
                a = math.radians(azimuth)
                camera = _camera_looking_at([1.6 * math.cos(a), 1.6 * math.sin(a), 0.5], [0.0, 0.0, 0.35], 900, 1000, 0.9)
                covered_as_built += bool(_overlaps(_screen_boxes(first, camera)))
                _run(loop, c.send(camera))

                def apart(cl):
                    labels = received_labels(cl.messages)
                    return len(labels) == 8 and not _overlaps(_screen_boxes(labels, camera))

                _run(loop, c.wait_until(timeout=20, condition=apart))
            assert covered_as_built >= 4, "these cameras were meant to show labels that cover each other as built"


def test_hidden_overlays_are_made_when_first_shown_and_each_tab_has_its_own():
    """A new tab receives no node of the overlays it has not shown (the DH-parameter rows, the z-axis
    lines of a singularity, the other DH convention's frames, the ellipsoids): they are made the first
    time they are shown, in that tab only, and the browser receives them shown.  Two tabs that start
    at home share one Pose (what their views compute from it is computed once)."""
    from tests.support.scene_chain import received_labels

    def nodes(cl, *parts):
        return {m["name"] for m in cl.messages if "props" in m and m.get("name")
                and any(p in m["name"] for p in parts)}

    lazy = ("/dh_d", "/dh_a", "/zaxis", "/views/dh_convention/", "/views/ellipsoids/")
    arm = robots.load("ur5")
    with _running(robot="ur5") as (app, url):
        with _clients(url, count=2) as (loop, (c1, c2)):
            _wait(lambda: len(app.sessions) == 2 and all(s.ready for s in app.sessions.values()))
            s1, s2 = (app.sessions[k] for k in sorted(app.sessions))  # client ids in connection order
            first, other = c1, c2
            assert s1.pose is s2.pose and np.allclose(s1.q, arm.home)
            _run(loop, asyncio.sleep(0.5))
            assert not nodes(first, *lazy) and not nodes(other, *lazy)

            s1.set_overlays(dh_row=2)  # row 2 of the UR5: a₂ = −0.425 m along x₂, d₂ = 0
            _run(loop, first.wait_until(timeout=20, condition=lambda cl: any(
                label["text"] == "a₂ = −0.425 m · d₂ = 0" for label in received_labels(cl.messages).values())))
            s1.set_pose([0.3, -1.0, 1.2, 0.4, 0.0, 0.2])  # q5 = 0: the wrist singularity, z₃ and z₅ drawn
            _, axes = singular_highlight(arm, "wrist")
            wanted = {frame_path("/robots/ur5", j) + "/zaxis" for j in axes}
            _run(loop, first.wait_until(timeout=20, condition=lambda cl: wanted <= nodes(cl, "/zaxis")))
            s1.views["dh_convention"].set_choice("both")
            s1.views["ellipsoids"].show(velocity=True)
            made_later = ("/views/dh_convention/frame0/frame6", "/views/ellipsoids/frame0/velocity")

            def visible(cl) -> dict:  # a node's visibility may come a window after the node itself
                return {m["name"]: m["visible"] for m in cl.messages if m["type"] == "SetSceneNodeVisibilityMessage"}

            _run(loop, first.wait_until(timeout=20, condition=lambda cl: all(visible(cl).get(n) for n in made_later)))
            assert all(nodes(first, n) for n in made_later)
            assert all(visible(first).get(n) for n in wanted), wanted
            _run(loop, asyncio.sleep(0.5))
            assert not nodes(other, *lazy)  # the other tab showed none of them


def test_notebook_tabs_are_made_when_first_shown_in_that_tab_only(monkeypatch):
    """A new tab has the Matrices, Derivation, Drives and Trajectory tabs in its notebook, empty:
    their widgets arrive when the page reports that tab shown, in that browser tab only; code that
    asks for a view makes it at once; a client that never says which tab it shows gets them all
    after ``UNREPORTED_TABS_S``."""
    from tests.support.wire_load import TAB_FIELD

    monkeypatch.setattr(app_server, "UNREPORTED_TABS_S", 2.0)
    lazy = {"Matrices": "Derive det J (symbolic)", "Derivation": "Derive", "Drives": "Derive from this input",
            "Trajectory": "Run"}

    def buttons(cl):
        return set(cl.labels("GuiButtonMessage", hidden=True))

    def tab_titles(cl):  # the notebook is a docked panel with tabs
        return {t for m in cl.elements("GuiPanelMessage", hidden=True) for t in m["props"].get("_tab_labels", ())}

    with _running(robot="ur5") as (app, url):
        with _clients(url, count=3) as (loop, (reporting, other, silent)):
            _wait(lambda: len(app.sessions) == 3 and all(s.ready for s in app.sessions.values()))
            s_reporting, s_other, s_silent = (app.sessions[k] for k in sorted(app.sessions))
            for c in (reporting, other):
                _run(loop, c.set_value(c.uuid_of(TAB_FIELD), "Lesson"))  # as each page does once loaded
            _run(loop, asyncio.sleep(0.5))
            for c in (reporting, other, silent):
                assert set(lazy) <= tab_titles(c), tab_titles(c)  # the tabs are there, in the strip
                assert not set(lazy.values()) & buttons(c), buttons(c)  # ...and empty
            assert set(s_reporting.views.waiting) == {"matrices", "derivation", "drives", "trajectory"}

            _run(loop, reporting.set_value(reporting.uuid_of(TAB_FIELD), "Matrices"))
            _run(loop, reporting.wait_until(timeout=20, condition=lambda cl: lazy["Matrices"] in buttons(cl)))
            assert "matrices" in s_reporting.views and "matrices" not in s_other.views
            # the DH table and the numbers at the pose are filled in, not placeholders
            matrices = s_reporting.views["matrices"]
            _wait(lambda: "<math" in matrices.dh_table.content and "<math" in matrices.numeric_T.content)

            # another view asks for one: it is made then (at the current robot and pose)
            assert "derivation" not in s_other.views
            s_other.set_robot("planar2r")
            s_other.status("Following the presenter.")  # a line the app set, as in presenter mode
            derivation = s_other.views["derivation"]  # it starts deriving the 2R ("Deriving…" in its tab)
            assert derivation is s_other.views["derivation"] and s_other.views.get("trajectory") is None
            _run(loop, other.wait_until(timeout=20, condition=lambda cl: lazy["Derivation"] in buttons(cl)))
            _wait(lambda: "steps below" in derivation.w["message"].content)  # derived
            assert s_other.status_plain == "Following the presenter."  # a view made later leaves the line alone
            assert not {lazy["Matrices"], lazy["Trajectory"]} & buttons(other)

            # the client that never reported gets every tab after the deadline; the others do not
            _run(loop, silent.wait_until(timeout=30, condition=lambda cl: set(lazy.values()) <= buttons(cl)))
            assert not s_silent.views.waiting
            _run(loop, asyncio.sleep(0.5))
            assert lazy["Trajectory"] not in buttons(reporting) and lazy["Trajectory"] not in buttons(other)


def test_frame_labels_wait_for_the_page_to_load(monkeypatch):
    """viser's page drops 3D labels that arrive before it has loaded, so a new tab's frame labels
    {0}..{6} are sent once its page reports a notebook tab; a client that never reports gets them
    ``UNREPORTED_LABELS_S`` after its build, and a phone's page (its sheet closed, it reports
    nothing) with the build."""
    from app.session import UNREPORTED_LABELS_S
    from tests.support import viser_wire
    from tests.support.scene_chain import received_labels

    def frame_labels(cl):
        return sorted(label["text"] for name, label in received_labels(cl.messages).items()
                      if name.startswith("/robots/ur5/") and name.endswith("/label"))

    expected = sorted("{" + str(i) + "}" for i in range(7))
    with _running(robot="ur5") as (app, url):
        with _clients(url, 2) as (loop, (a, b)):
            _wait(lambda: len(app.sessions) == 2 and all(s.ready for s in app.sessions.values()))
            reporting, silent = sorted(app.sessions.values(), key=lambda s: s.client.client_id)
            built = time.monotonic()
            time.sleep(0.3)
            assert frame_labels(a) == frame_labels(b) == []
            assert not reporting.robot_scene.labels_drawn and not silent.robot_scene.labels_drawn
            reporting.tab_shown("Lesson")
            _run(loop, a.wait_until(timeout=20, condition=lambda cl: frame_labels(cl) == expected))
            assert frame_labels(b) == [] and time.monotonic() - built < UNREPORTED_LABELS_S
            _run(loop, b.wait_until(timeout=20 + UNREPORTED_LABELS_S, condition=lambda cl: frame_labels(cl) == expected))
            assert time.monotonic() - built >= UNREPORTED_LABELS_S - 0.5
            reporting.tab_shown("Matrices")  # a later report draws nothing again
            silent.tab_shown("Lesson")       # a first report after the labels came: drawn again, for a page that has loaded
            _run(loop, b.wait_until(timeout=20, condition=lambda cl: sum(
                m.get("type") == "LabelMessage" and str(m.get("name", "")).startswith("/robots/ur5/") for m in cl.messages) == 14))
        phone_camera = viser_wire.camera_message()
        phone_camera.update(image_width=780, image_height=1688)  # 390 x 844 CSS px at a pixel ratio of 2
        monkeypatch.setattr(viser_wire, "camera_message", lambda: dict(phone_camera))
        with _clients(url, 1) as (loop, (phone,)):
            _wait(lambda: len(app.sessions) == 1 and all(s.ready for s in app.sessions.values()))
            (session,) = app.sessions.values()
            assert session.phone and session.robot_scene.labels_drawn
            _run(loop, phone.wait_until(timeout=20, condition=lambda cl: frame_labels(cl) == expected))


def test_label_points_are_the_frames_of_forward_kinematics():
    """The label layout's world points (``app.scene.label_spots``, composed from the scene's nested
    node poses in plain floats) against ``robots.fk``: label {i} sits at its offset in DH frame i."""
    import robots
    from app.scene import label_spots

    arm = robots.load("ur5")
    q = np.radians([30.0, -70.0, 100.0, -120.0, 45.0, 60.0])
    with _running(robot="ur5") as (app, url):
        with _clients(url) as (_loop, _tabs):
            _wait(lambda: len(app.sessions) == 1 and next(iter(app.sessions.values())).ready)
            session = next(iter(app.sessions.values()))
            session.tab_shown("Lesson")  # as the page reports once it has loaded: the frame labels come then
            session.set_pose(q)
            spots = {spot.text: (handle, spot.point) for handle, spot in label_spots(session.scene)}
            T = robots.fk(arm, q)
            for i in range(arm.n + 1):
                handle, point = spots["{" + str(i) + "}"]
                expected = T[i] @ np.append(np.asarray(handle.position, dtype=float), 1.0)
                np.testing.assert_allclose(point, expected[:3], atol=1e-9, err_msg=f"label {{{i}}}")
            session.set_overlays(labels=False)
            assert all(not s.text.startswith("{") for _, s in label_spots(session.scene)), "a hidden frame label is laid out"


def test_label_layouts_take_at_most_their_share_of_a_core_and_every_tab_gets_its_turn(monkeypatch):
    """``App`` lays out the labels of tabs that came to rest within a CPU budget (``LABEL_SHARE`` of
    one core, after a burst of ``LABEL_BURST_S``), longest waiting first, so that a class that keeps
    moving is not slowed by it; every tab still gets its layout.  Stand-in tabs whose layout burns
    2 ms of CPU; the share is raised to keep the test short."""
    import contextlib as _contextlib
    import threading as _threading

    from app import server as app_server_module

    share, burst, cost, count = 0.2, 0.02, 0.002, 100
    monkeypatch.setattr(app_server_module, "LABEL_SHARE", share)
    monkeypatch.setattr(app_server_module, "LABEL_BURST_S", burst)
    done: list[tuple[float, float, int]] = []  # (monotonic end, CPU seconds, tab number)
    lock = _threading.Lock()

    class StandInClient:
        def atomic(self):
            return _contextlib.nullcontext()

    class StandInTab:
        closed = False
        client = StandInClient()

        def __init__(self, number: int) -> None:
            self.number = number

        def layout_labels(self) -> int:
            t0 = time.thread_time()
            while time.thread_time() - t0 < cost:
                pass
            with lock:
                done.append((time.monotonic(), time.thread_time() - t0, self.number))
            return 0

    with _running(robot="planar2r") as (app, _url):
        tabs = [StandInTab(i) for i in range(count)]
        start = time.monotonic()
        for tab in tabs:
            app.labels_due(tab)
        _wait(lambda: len(done) == count, timeout=30.0)
    assert sorted(n for _, _, n in done) == list(range(count)), "a tab never got its layout"
    assert [n for _, _, n in done] == list(range(count)), "not in the order the tabs came to rest"
    spent = sum(c for _, c, _ in done)
    took = done[-1][0] - start
    # At most the burst plus the share of the time since the tabs came to rest (LABEL_SETTLE_S), with
    # one layout of slack: the budget is taken before a layout is measured.
    from app.session import LABEL_SETTLE_S

    assert spent <= burst + share * (took - LABEL_SETTLE_S) + 2 * cost, (spent, took)
    assert took <= LABEL_SETTLE_S + 3.0 * (spent - burst) / share + 1.0, f"the layouts took {took:.1f} s for {spent:.2f} s of CPU"
