"""Server compute of one slider update in the classroom app, against a bare viser frame update.

Measured in the same run, in-process, with one raw websocket client connected (so every handle
assignment really queues a message for a live client):

* baseline: a bare viser update, one ``client.scene`` frame pose (``wxyz`` + ``position``) inside
  ``client.atomic()``;
* ``ur5_full_update``: what a UR5 slider callback does: kinematics, the 6 moving frame poses, the
  IK target pose, singularity factors, the det J readout (re-sent when its text changes) and the
  highlight check; the numeric matrices are throttled (at most every 0.12 s) and measured apart;
* ``ur5_q5_slider_update``: the same when one joint (q5) moves, as during a slider drag;
* ``ur5_matrices``: re-rendering numeric A_i, T_0^6 and J as MathML (what the throttle runs);
* ``ur5_ik_step``: one end-effector drag event (numeric IK + the full update);
* ``presenter_follower_update``: presenter mode, what the broadcaster does for ONE follower when the
  presenter moves q1 (``Session.follow`` with the shared Pose) plus encoding the messages it queued,
  against bare viser's follower update (``tests/support/bare_viser.py``) encoded the same way.

Budget: the full update under 1 ms of server compute.  Run: ``python benchmarks/bench_app_update.py``.
"""

from __future__ import annotations

import asyncio
import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from benchmarks.timing import best_per_call  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _best_of(fn, repeats: int = 7, number: int = 200) -> float:
    """Best mean seconds per call over ``repeats`` batches (the least-disturbed batch on a shared machine)."""
    return best_per_call(fn, calls=number, repeats=repeats, warm=False)


def run() -> list[dict]:
    import robots
    from app import server as app_server
    from app.scene import quat_wxyz
    from app.session import Pose
    from tests.support.viser_wire import WireClient

    port = _free_port()
    app = app_server.start("127.0.0.1", port, "ur5")
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    stack_holder = {}

    async def connect():
        cm = WireClient.connect(f"http://127.0.0.1:{port}")
        stack_holder["cm"] = cm
        return await cm.__aenter__()

    try:
        asyncio.run_coroutine_threadsafe(connect(), loop).result(30)
        deadline = time.monotonic() + 30
        while not (app.sessions and next(iter(app.sessions.values())).ready):
            if time.monotonic() > deadline:
                raise RuntimeError("no session")
            time.sleep(0.05)
        session = next(iter(app.sessions.values()))
        client = session.client
        arm = session.robot
        rng = np.random.default_rng(0)
        Q = [np.array(arm.home) + rng.normal(0, 0.3, arm.n) for _ in range(64)]
        frame = client.scene.add_frame("/bench_frame", show_axes=True)
        T_list = [robots.fk(arm, q)[-1] for q in Q]
        counter = {"i": 0}

        def bare():
            i = counter["i"] = (counter["i"] + 1) % len(Q)
            T = T_list[i]
            with client.atomic():
                frame.wxyz = quat_wxyz(T)
                frame.position = (T[0, 3], T[1, 3], T[2, 3])

        controls = session.views["controls"]
        matrices_view = session.views["matrices"]
        ik_view = session.views["ik"]

        def full():
            # the slider path (origin = the controls: its own sliders already show q); the throttled
            # matrices run at most every THROTTLE_S, so a batch contains at most one of them
            i = counter["i"] = (counter["i"] + 1) % len(Q)
            with session.lock:
                session.set_pose(Q[i], origin=controls)

        def one_joint():
            i = counter["i"] = (counter["i"] + 1) % len(Q)
            q = np.array(arm.home)
            q[4] = Q[i][4]
            with session.lock:
                session.set_pose(q, origin=controls)

        def matrices():
            i = counter["i"] = (counter["i"] + 1) % len(Q)
            with session.lock:
                matrices_view.render(Pose(arm, Q[i], robots.kinematics(arm, Q[i]), (), ()))

        targets = []
        for i in range(len(Q)):
            T = robots.fk(arm, Q[(i + 1) % len(Q)] * 0.0 + Q[i] + 0.02)[-1]
            targets.append(T)

        def ik_step():
            i = counter["i"] = (counter["i"] + 1) % len(Q)
            with session.lock:
                session.adopt_pose(Q[i])
                ik_view.drag_to(targets[i])

        # Presenter mode, per follower: what the broadcaster does for one follower when the presenter
        # moves q1 (Session.follow with the presenter's shared Pose), plus encoding the messages it
        # queued as viser's producer does; baseline: bare viser's follower update in
        # tests/support/bare_viser.py (6 slider values, of which q1 changed, two frame poses and the
        # readout), encoded the same way.
        import math as _m  # noqa: PLC0415

        import msgspec  # noqa: PLC0415
        import zstandard  # noqa: PLC0415

        from tests.support.bare_viser import _readout  # noqa: PLC0415

        conn = client._websock_connection
        recorded: list = []
        queue_message = conn.queue_message

        def recording(message):
            recorded.append(message)
            queue_message(message)

        conn.queue_message = recording
        zstd = zstandard.ZstdCompressor(level=1)

        def encode() -> None:  # viser's _message_producer, for the messages queued since the last call
            buffers: list = []
            inner = msgspec.msgpack.encode({"messages": tuple(m.as_serializable_dict(buffers) for m in recorded),
                                            "timestampSec": time.perf_counter(),
                                            "binaryBufferLengths": tuple(b.nbytes for b in buffers)})
            zstd.compress(inner)
            recorded.clear()

        shared = [Pose.compute(arm, np.array(arm.home) + np.eye(arm.n)[0] * (0.01 * k)) for k in range(64)]
        bare_sliders = [client.gui.add_slider(f"bench q{k + 1}", min=-180.0, max=180.0, step=0.1,
                                              initial_value=0.0) for k in range(arm.n)]
        bare_frame1 = client.scene.add_frame("/bench_frame1", show_axes=True)
        bare_readout = client.gui.add_html("")

        def follow_one():
            i = counter["i"] = (counter["i"] + 1) % len(shared)
            session.follow(shared[i])
            encode()

        def bare_follow_one():
            i = counter["i"] = (counter["i"] + 1) % len(shared)
            q_deg = [_m.degrees(x) for x in shared[i].q]
            with client.atomic():
                for sl, v in zip(bare_sliders, q_deg):
                    sl.value = v
                frame.position = (0.1 * shared[i].q[0], 0.1 * shared[i].q[1], 0.1 * shared[i].q[2])
                frame.wxyz = (_m.cos(shared[i].q[4] / 2), 0.0, _m.sin(shared[i].q[4] / 2), 0.0)
                bare_frame1.wxyz = (_m.cos(shared[i].q[0] / 2), 0.0, 0.0, _m.sin(shared[i].q[0] / 2))
                bare_readout.content = _readout(q_deg)
            encode()

        def own_one():
            # own-arm mode at 10 Hz: the tab's slider move, its throttled pass (which runs on about
            # every update at 10 Hz: THROTTLE_S = 0.12 s), and the encoding of what it queued
            i = counter["i"] = (counter["i"] + 1) % len(Q)
            q = np.array(Q[i])
            with session.lock:
                session.set_pose(q, origin=controls)
                session.run_throttled()
            encode()

        def bare_own_one():
            i = counter["i"] = (counter["i"] + 1) % len(Q)
            q = Q[i]
            q_deg = [_m.degrees(x) for x in q]
            with client.atomic():
                frame.position = (0.1 * q[0], 0.1 * q[1], 0.1 * q[2])
                frame.wxyz = (_m.cos(q[4] / 2), 0.0, _m.sin(q[4] / 2), 0.0)
                bare_frame1.wxyz = (_m.cos(q[0] / 2), 0.0, 0.0, _m.sin(q[0] / 2))
                bare_readout.content = _readout(q_deg)
            encode()

        for fn in (bare, full, one_joint, matrices, ik_step, follow_one, bare_follow_one, own_one,
                   bare_own_one):  # warm up caches
            for _ in range(50):
                fn()
        recorded.clear()
        t_bare = _best_of(bare)
        t_full = _best_of(full)
        t_one = _best_of(one_joint)
        t_mat = _best_of(matrices, number=50)
        t_ik = _best_of(ik_step, number=50)
        t_follow, t_bare_follow = [], []
        for _ in range(3):  # interleaved, so that both see the same machine
            t_follow.append(_best_of(follow_one))
            t_bare_follow.append(_best_of(bare_follow_one))
        t_follow, t_bare_follow = min(t_follow), min(t_bare_follow)
        t_own, t_bare_own = [], []
        session.tab_shown("Lesson")   # what the page reports once loaded (raw and in-process tabs never do)
        for _ in range(3):
            t_own.append(_best_of(own_one, number=50))
            t_bare_own.append(_best_of(bare_own_one, number=50))
        t_own, t_bare_own = min(t_own), min(t_bare_own)
        conn.queue_message = queue_message
    finally:
        if "cm" in stack_holder:
            asyncio.run_coroutine_threadsafe(stack_holder["cm"].__aexit__(None, None, None), loop).result(30)
        loop.call_soon_threadsafe(loop.stop)
        app.server.stop()

    def row(name, t, note):
        return {"name": name, "value": t * 1e6, "unit": "us", "baseline": t_bare * 1e6,
                "ratio": t / t_bare, "note": note}

    return [
        row("bare_viser_one_frame_pose", t_bare, "baseline: one frame pose (wxyz + position) in client.atomic()"),
        row("ur5_full_update", t_full, "every joint moved: kinematics + 6 frame poses + IK target + singularities + det J readout "
                                        f"(budget 1000 us: {'OK' if t_full < 1e-3 else 'OVER'})"),
        row("ur5_q5_slider_update", t_one, "the same when only q5 moves (frame 5 re-sent, frame 6 nested in it: the usual slider drag)"),
        row("ur5_matrices", t_mat, "numeric A_i, T_0^6, J as MathML (throttled to every 0.12 s)"),
        row("ur5_ik_drag_event", t_ik, "one drag event: damped least squares IK + full update"),
        {"name": "presenter_follower_update", "value": t_follow * 1e6, "unit": "us", "baseline": t_bare_follow * 1e6,
         "ratio": t_follow / t_bare_follow,
         "note": "per follower, the presenter moving q1: Session.follow with the shared Pose (frame 1's pose, the others nested in it; the q1 "
                 "slider, the readout) + encoding its messages as viser does; baseline: bare viser's follower update "
                 "(tests/support/bare_viser.py: 6 slider values, 2 frame poses, the readout) encoded the same way"},
        {"name": "own_arm_update_with_throttled_pass", "value": t_own * 1e6, "unit": "us",
         "baseline": t_bare_own * 1e6, "ratio": t_own / t_bare_own,
         "note": "own-arm mode, one tab moving every joint at 10 Hz: set_pose + its throttled pass (matrices, the "
                 "Matrices and Derivation numbers only while their tab is shown: here the Lesson tab, as a page reports at load) + encoding; baseline: "
                 "bare viser's per-tab update (2 frame poses and the readout) encoded the same way, interleaved"},
    ]


def main() -> None:
    for r in run():
        print(f"{r['name']:28s} {r['value']:9.1f} {r['unit']}  x{r['ratio']:6.2f} of {r['baseline']:.1f} us  {r['note']}")


if __name__ == "__main__":
    main()
