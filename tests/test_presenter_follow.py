"""Presenter mode's follower fast path (``Session.follow`` on the app's broadcaster thread).

A burst of presenter poses is coalesced (intermediate poses may be dropped), so the assertions are on
where every follower ends: its frame poses on the wire against ``robots.fk`` (quaternions via scipy,
not the app's own ``quat_wxyz``), its sliders against the pose in degrees, and its readout, numeric
matrices and highlight against what the presenter's own full update path (``Session.set_pose``) shows.
"""

from __future__ import annotations

import asyncio
import math

import numpy as np
from scipy.spatial.transform import Rotation

import robots
from tests.support.scene_chain import received_world_frames
from tests.test_app_unit import _clients, _run, _running, _wait


def test_followers_end_on_the_presenters_last_pose_with_the_full_paths_texts():
    arm = robots.load("ur5")
    rng = np.random.default_rng(7)
    poses = [rng.uniform(-2.5, 2.5, arm.n) for _ in range(40)]
    poses[-1][4] = 0.0  # end at the wrist singularity: readout warning and highlight
    with _running(robot="ur5", presenter=True) as (app, url):
        with _clients(url, 3) as (loop, clients):
            _wait(lambda: len(app.sessions) == 3 and all(s.ready for s in app.sessions.values()))
            # The server-side tabs are ready; wait until each client has received its widgets too.
            for c in clients:
                _run(loop, c.wait_until(timeout=60, condition=lambda cl: any(
                    m["props"].get("label") == "Presenter token" for m in cl.elements("GuiTextMessage"))))
            by_uuid = {s.views["classroom"].token._impl.uuid: s for s in app.sessions.values()}
            sessions = [by_uuid[c.uuid_of("Presenter token")] for c in clients]
            presenter, followers = sessions[0], sessions[1:]
            seen = []
            followers[0].on_pose(lambda s: seen.append(s.q))
            app.try_presenter(presenter, app.token)
            assert app.presenter is presenter
            for q in poses:  # one burst, faster than any broadcast round
                presenter.set_pose(q)
            final = presenter.q
            assert np.allclose(final, poses[-1])  # within the UR5's limits: nothing clipped

            labels = arm.joint_labels
            for c in clients[1:]:
                _run(loop, c.wait_until(timeout=40, condition=lambda cl: all(
                    abs(cl.value_of(cl.slider_uuid(f"{labels[k]} [deg]")) - math.degrees(final[k])) < 1e-6
                    for k in range(arm.n))))
            _wait(lambda: all(f.views["matrices"].numeric_T.content == presenter.views["matrices"].numeric_T.content
                              and f.views["matrices"].numeric_J.content == presenter.views["matrices"].numeric_J.content
                              for f in followers))
            T = robots.fk(arm, final)
            for c in clients[1:]:
                _run(loop, asyncio.sleep(0.3))  # the last messages of the round
                shown = received_world_frames(c.messages, "/robots/ur5", len(arm.dh))  # composed as the browser does
                for i in range(1, len(arm.dh) + 1):
                    assert np.allclose(shown[i][:3, 3], T[i][:3, 3], atol=1e-9), i
                    x, y, z, w = Rotation.from_matrix(T[i][:3, :3]).as_quat()
                    got = Rotation.from_matrix(shown[i][:3, :3]).as_quat()
                    assert abs(abs(got @ np.array([x, y, z, w])) - 1.0) < 1e-9, (i, got)
            for f in followers:
                assert f.pose is presenter.pose  # one Pose for the class: the presenter's, not one computed per follower
                assert np.allclose(f.q, final)
                assert f.views["controls"].readout.content == presenter.views["controls"].readout.content
                assert "wrist" in f.views["controls"].readout.content and "singular" in f.views["controls"].readout.content
                assert f.robot_scene.highlighted == presenter.robot_scene.highlighted == {4, 5, 6}  # the wrist links
                assert all(sl.disabled for sl in f.views["controls"].sliders)
            _wait(lambda: seen and np.allclose(seen[-1], final))  # its on_pose callbacks ran at the last pose

