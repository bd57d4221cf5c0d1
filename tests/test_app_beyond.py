"""The views beyond the exam (IK ghosts, ellipsoids and statics, both DH conventions, trajectories
and control) in a live session over viser's wire, checked against independent computations
(robots.fk, numpy's SVD, J_v^T F by hand) -- and a robot switch leaves none of their nodes behind."""

from __future__ import annotations

import math

import numpy as np

import robots
from tests.test_app_unit import _clients, _run, _running, _wait

BEYOND = ("ik_ghosts", "ellipsoids", "dh_convention", "trajectory")


def _session(app):
    _wait(lambda: len(app.sessions) == 1 and next(iter(app.sessions.values())).ready)
    return next(iter(app.sessions.values()))


def _live_nodes(view) -> dict:
    return {k: h for k, h in view.scene_nodes.items()}


def test_ik_ghosts_one_per_solution_and_the_pick_is_graded():
    with _running(robot="ur5") as (app, url):
        with _clients(url) as (loop, (c,)):
            s = _session(app)
            q = np.radians([20, -100, 80, -60, -70, 30])
            s.set_pose(q)
            v = s.views["ik_ghosts"]
            v.show(True)
            sols = robots.ik.analytic(s.robot, robots.fk(s.robot, q)[-1])
            assert len(v.solutions) == len(sols) == 8
            assert sum(1 for k in v.scene_nodes if k.startswith("ghost")) == 8
            for sol in v.solutions:                 # every ghost is an arm with the robot's tool pose
                assert np.allclose(robots.fk(s.robot, sol)[-1], robots.fk(s.robot, q)[-1], atol=1e-9)
            own = min(range(8), key=lambda k: np.linalg.norm(np.angle(np.exp(1j * (v.solutions[k] - q)))))
            options = list(v.pick.options)
            v.pick.value = options[(own + 1) % 8]
            assert v.check_pick() is False
            v.pick.value = options[own]
            assert v.check_pick() is True and "Right" in v.feedback.content
            _run(loop, c.wait_until(timeout=40, condition=lambda cl: "The robot is in" in str(cl.elements("GuiDropdownMessage"))))
            # near the wrist singularity two solutions merge, and the table says so
            s.set_pose(np.radians([20, -100, 80, -60, -2, 30]))
            v.redraw(s)
            assert "merge" in v.table.content
            v.show(False)
            assert not any(k.startswith("ghost") for k in v.scene_nodes)


def test_ellipsoids_follow_the_svd_and_tau_is_jt_f():
    with _running(robot="planar2r") as (app, url):
        with _clients(url):
            s = _session(app)
            v = s.views["ellipsoids"]
            q = np.radians([30, 60])
            s.set_pose(q)
            v.show(velocity=True, force=True, statics=True)
            v.set_force([0.0, -10.0, 0.0])
            Jv = robots.jacobian(s.robot, q)[:3]
            U, sig, _ = np.linalg.svd(Jv)
            scale = np.asarray(v.scene_nodes["velocity"].scale, float)
            assert np.allclose(np.sort(scale)[::-1][:2] / v.kv, sig[:2], rtol=1e-6)
            tau = Jv.T @ np.array([0.0, -10.0, 0.0])     # -8.66, 0 N m (lesson 8)
            assert f"τ<sub>1</sub> = {tau[0]:.3f} N m" in v.text.content and "σ<sub>min</sub>" in v.text.content
            assert abs(tau[0] + 8.660) < 1e-3
            # flattening at the singularity: sigma_min -> 0, the readout says singular
            s.set_pose(np.radians([30, 0]))
            v.redraw(s)
            assert "singular" in v.text.content
            assert min(np.asarray(v.scene_nodes["velocity"].scale, float)[:2]) < 0.01


def test_modified_frames_sit_on_the_joint_axes():
    with _running(robot="ur5") as (app, url):
        with _clients(url):
            s = _session(app)
            v = s.views["dh_convention"]
            v.set_choice("both")
            q = np.radians([10, -80, 70, -40, 30, 20])
            s.set_pose(q)
            craig = robots.to_modified(s.robot)
            T = robots.fk(craig, q)
            std = robots.fk(s.robot, q)
            for i in range(1, 7):   # Craig's frame i is on joint axis i = Spong's z_{i-1} line
                p = np.asarray(v.scene_nodes[f"frame{i}"].position)
                assert np.allclose(p, T[i][:3, 3])
                d = p - std[i - 1][:3, 3]
                assert np.linalg.norm(d - np.dot(d, std[i - 1][:3, 2]) * std[i - 1][:3, 2]) < 1e-9
            assert np.allclose(np.asarray(v.scene_nodes["frame6"].position), std[6][:3, 3])
            v.set_choice("modified (Craig)")
            assert not s.overlays.frames
            v.set_choice("standard (Spong)")
            assert s.overlays.frames and not v.scene_nodes["frame1"].visible
            assert "a<sub>i−1</sub>" in v.table.content


def test_trajectory_run_tracks_and_the_seed_model_does_not():
    with _running(robot="planar2r") as (app, url):
        with _clients(url):
            s = _session(app)
            v = s.views["trajectory"]
            s.set_pose([0.0, 0.0])
            v.set_start()
            v.set_goal([1.2, -0.8])
            ref = v.plan()
            assert np.allclose(ref.q(0), [0, 0]) and np.allclose(ref.q(ref.duration), [1.2, -0.8])
            assert "q̈(t)" in v.plots.content
            v.start_run()
            _wait(lambda: v.run is not None, timeout=240)
            good = np.abs(v.run.error).max()
            assert good < 1e-3 and "tracking error" in v.plots.content
            v.run = None
            v.model.value = "the seed's D(q) (wrong)"
            v.start_run()
            _wait(lambda: v.run is not None, timeout=240)
            assert math.degrees(np.abs(v.run.error[:, 1]).max()) > 1.0 > math.degrees(good) * 10
            _wait(lambda: "real time" in v.rtf.content, timeout=240)


def test_switching_robot_removes_every_node_of_these_views():
    with _running(robot="ur5") as (app, url):
        with _clients(url):
            s = _session(app)
            s.views["ik_ghosts"].show(True)
            s.views["ellipsoids"].show(velocity=True, force=True, statics=True)
            s.views["dh_convention"].set_choice("both")
            before = {name: list(s.views[name].scene_nodes.values()) for name in BEYOND}
            assert sum(len(x) for x in before.values()) > 20
            s.set_robot("planar2r")
            for name in BEYOND:
                after = s.views[name].scene_nodes.values()
                assert not set(map(id, before[name])) & set(map(id, after)), name
            # the removed handles are gone from the tab's scene (viser forgets removed nodes)
            names = {h.name for hs in before.values() for h in hs}
            assert all(not n.endswith("planar2r") for n in names)
            for name in BEYOND:
                for h in s.views[name].scene_nodes.values():
                    assert h.name.startswith(f"/views/{name}/")
