"""A full classroom on one 2-core machine: 60 raw websocket clients speaking viser's protocol.

No browsers: :mod:`tests.support.wire_load` opens the connections and times what arrives.  These
tests assert *delivery* (every update reaches every tab) and *memory* (bounded, reused after the
tabs leave), never a latency: the lag percentiles are in ``benchmarks/bench_classroom.py``.

Also here: heavy work runs off the event loop -- a background job that times out says so in its
tab while the other tabs keep moving, and a tab that leaves mid-job receives nothing afterwards.
"""

from __future__ import annotations

import asyncio
import contextlib
import sys
import threading
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.support import wire_load  # noqa: E402
from tests.support.app_process import running_app  # noqa: E402
from tests.support.scene_chain import frame_path  # noqa: E402

pytest.importorskip("zstandard")

CLASS_SIZE = 60


async def _leave_and_settle(pid: int, baseline: float, *, at_least: float = 5.0, timeout: float = 20.0) -> float:
    """RSS of ``pid`` once the clients have left: after ``at_least`` seconds (the server trims its
    heap 2 s after the last tab left), then until it stops falling (or ``timeout``)."""
    await asyncio.sleep(at_least)
    deadline = time.monotonic() + timeout - at_least
    last = wire_load.rss_mb(pid)
    while time.monotonic() < deadline:
        await asyncio.sleep(1.0)
        now = wire_load.rss_mb(pid)
        if now >= last - 0.5 or now <= baseline:
            return now
        last = now
    return wire_load.rss_mb(pid)


@pytest.mark.slow
def test_presenter_classroom_every_follower_receives_every_update():
    """60 followers, the instructor moves q1 at 30 Hz: every follower's q1 slider receives the
    updates in order and ends on the instructor's last value.

    viser synchronises state: a value superseded by a newer one before the server flushed it is
    never sent (``ClassroomResult``), so how many intermediate values a follower sees depends on
    the machine's speed -- that share and the lag are measured in ``benchmarks/bench_classroom.py``,
    not asserted here."""

    async def scenario(app):
        async with contextlib.AsyncExitStack() as stack:
            clients = await wire_load.connect_many(stack, app.url, CLASS_SIZE + 1)
            return await wire_load.presenter_classroom(app.url, app.token, clients=clients,
                                                       rate_hz=30.0, updates=45, settle_s=30.0)

    with running_app(presenter=True) as app:
        result = asyncio.run(scenario(app))
        log = app.log()
    assert result.followers == CLASS_SIZE and result.pairs == CLASS_SIZE * 45
    assert not result.not_final and not result.out_of_order, result.summary()
    assert result.delivered > 0, result.summary()
    assert not wire_load.tracebacks(log), wire_load.tracebacks(log)[:3]


@pytest.mark.slow
def test_per_tab_classroom_every_tab_moves_its_own_arm_while_one_derives_and_memory_is_reused():
    """Default mode: 60 tabs each move their own q1 at 10 Hz while tab 0 starts the symbolic det J
    derivation (heavy sympy work): every tab receives its own moves in order (q1 read back from DH
    frame 1's quaternion) and ends on its own last pose; the lag is in ``bench_classroom.py``.

    Memory: a warm-up tab first (the meshes load on first use), then the class, then a second
    class of the same size after the first left.  The second class must not push the server
    much above the first class's peak, nor leave more behind than the first: what the first class
    used was released and reused, so memory stays bounded however many classes come and go.  That
    the departed tabs' objects are really freed is checked by
    ``test_tabs_that_leave_are_freed_also_when_they_leave_while_being_built``.  The memory they
    used mostly stays with the interpreter (its allocator's arenas, partly used), ready for the
    next class; it used to be handed back to the OS in good part only because each connection
    had its own zstd compressor (~0.3 MB each, freed with the connection), which it no longer has
    (``app.viser_internals.shared_compressors``).
    """

    async def scenario(app) -> dict:
        pid = app.process.pid
        baseline = await wire_load.warm_rss_mb(app, settle_s=1.0)
        async with contextlib.AsyncExitStack() as stack:
            clients = await wire_load.connect_many(stack, app.url, CLASS_SIZE)
            result = await wire_load.per_tab_classroom(app.url, clients=clients, rate_hz=10.0, updates=20,
                                                       heavy_button="Derive det J (symbolic)", settle_s=30.0)
            peak1 = wire_load.rss_mb(pid)
        after1 = await _leave_and_settle(pid, baseline)
        async with contextlib.AsyncExitStack() as stack:
            await wire_load.connect_many(stack, app.url, CLASS_SIZE)
            await asyncio.sleep(4.0)  # as long after connecting as peak1 (the server trims its heap at 2 s)
            peak2 = wire_load.rss_mb(pid)
        after2 = await _leave_and_settle(pid, baseline)
        return {"result": result, "memory": {"baseline": baseline, "peak1": peak1, "after1": after1,
                                             "peak2": peak2, "after2": after2}}

    with running_app() as app:
        out = asyncio.run(scenario(app))
        log = app.log()
    result, memory = out["result"], out["memory"]
    assert result.followers == CLASS_SIZE and len(result.sent) == CLASS_SIZE * 20
    assert not result.not_final and not result.out_of_order, result.summary()
    assert result.delivered > 0, result.summary()
    peak = max(memory["peak1"], memory["peak2"])  # RSS is read at moments the heap may not be trimmed yet
    growth = peak - memory["baseline"]
    assert growth > 0, memory
    # Bounded: the second class reuses what the first one used (no growth per class)...
    assert memory["peak2"] <= memory["peak1"] + 0.5 * growth, f"the second class grew memory further: {memory}"
    assert memory["after2"] <= memory["after1"] + 0.25 * growth, f"each class leaves memory behind: {memory}"
    assert memory["after2"] <= peak + 1.0, f"memory grew after the class left: {memory}"
    assert not wire_load.tracebacks(log), wire_load.tracebacks(log)[:3]


def test_a_class_against_bare_viser_in_the_same_run_loosely():
    """Issue 12's ratios against bare viser, asserted loosely enough for a shared 2-core machine
    (``benchmarks/bench_classroom.py`` measures them and decides the goals): 60 UR5 tabs connect at
    once, then, every tab built, each moves its own arm at 10 Hz; bare viser (two frames, six sliders
    and a readout per tab) does the same in the same test.  The app may spend at most 8x bare
    viser's server CPU to connect a tab (measured: 3-4x) and show its moves with at most 4x its p95
    lag (measured: 1-1.7x); every tab ends on its own last pose."""

    async def scenario(app):
        pid = app.process.pid
        await wire_load.warm_rss_mb(app, settle_s=0.5)
        async with contextlib.AsyncExitStack() as stack:
            cpu0 = wire_load.cpu_s(pid)
            clients = await wire_load.connect_many(stack, app.url, CLASS_SIZE, batch=CLASS_SIZE)
            await wire_load.wait_built(clients, quiet_s=0.5)
            connect_cpu_s = (wire_load.cpu_s(pid) - cpu0) / CLASS_SIZE
            await wire_load.wait_quiet(pid)
            moves = await wire_load.per_tab_classroom(app.url, clients=clients, rate_hz=10.0, updates=20,
                                                      settle_s=30.0)
        return connect_cpu_s, moves

    measured = {}
    for module in ("tests.support.bare_viser", "app"):
        with running_app(module=None if module == "app" else module) as app:
            measured[module] = asyncio.run(scenario(app))
    (bare_cpu, bare), (app_cpu, app) = measured["tests.support.bare_viser"], measured["app"]
    for result in (bare, app):
        assert len(result.sent) == CLASS_SIZE * 20 and not result.not_final and not result.out_of_order, \
            result.summary()
    assert app_cpu <= 8.0 * bare_cpu, f"server CPU to connect a tab: app {app_cpu * 1e3:.0f} ms, bare {bare_cpu * 1e3:.0f} ms"
    assert app.p(95) <= 4.0 * bare.p(95) + 0.05, \
        f"p95 of the moves: app {app.p(95) * 1e3:.0f} ms, bare viser {bare.p(95) * 1e3:.0f} ms"


# ---------------------------------------------------------------------- in-process: the session API
@pytest.fixture
def live_app():
    """The app in this process on a free loopback port (so the test can reach its sessions)."""
    from app.server import start

    app = start("127.0.0.1", 0, "planar2r")
    try:
        yield app, f"http://127.0.0.1:{app.server.get_port()}"
    finally:
        app.shutdown()


async def _wait_session(app, count: int, timeout: float = 20.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with app.lock:
            ready = [s for s in app.sessions.values() if s.ready]
        if len(ready) >= count:
            return ready
        await asyncio.sleep(0.05)
    raise TimeoutError(f"{count} sessions not built within {timeout} s")


def test_background_job_that_times_out_says_so_and_other_tabs_keep_flowing(live_app):
    app, url = live_app
    release = threading.Event()
    delivered = []

    async def scenario():
        async with _two_tabs(app, url) as (slow_tab, slow, other):
            # Fill both worker threads with work that outlives its 0.2 s time bound.
            for _ in range(2):
                slow.run_in_background(lambda: release.wait(10.0), on_done=delivered.append, timeout_s=0.2,
                                       progress_text="Deriving det J…")
            status_uuid = slow.status_widget._impl.uuid
            await slow_tab.wait_until(lambda c: "Timed out" in str(c.gui[status_uuid]["props"].get("content", "")),
                                      timeout=10.0)
            text = str(slow_tab.gui[status_uuid]["props"]["content"])
            # Meanwhile the other tab moves its arm: every move comes back as a new frame-1 pose.
            result = await wire_load.per_tab_classroom(url, clients=[other], rate_hz=20.0, updates=10,
                                                       node="/robots/planar2r/frame0/frame1", settle_s=10.0)
            release.set()
            return text, result

    text, result = asyncio.run(scenario())
    assert "Timed out" in text and "gave up after 0.2 s" in text, text
    assert not result.not_final and not result.out_of_order, result.summary()
    assert result.delivered > 0, result.summary()
    time.sleep(0.3)
    assert delivered == [], "a timed-out job must not deliver its late result"


def test_tabs_that_leave_are_freed_also_when_they_leave_while_being_built():
    """What "memory released when tabs leave" means in the server: once a tab has left, nothing
    holds its Session, its views, its robot's scene handles or viser's ClientHandle any more (they
    are garbage, collected), so the next class reuses that memory (RSS in the test above).  Two of
    the three UR5 tabs (presenter mode) leave as soon as their joint sliders arrive, while the
    server is still building their views (a student reloading the page); one leaves once built.
    Seen before: a tab that left mid-build was frozen out of the garbage collector by its own build's
    end (``gc.freeze``), and the refresher thread's local variables held a tab for up to 30 s."""
    import gc  # noqa: PLC0415
    import weakref  # noqa: PLC0415

    from app.server import start  # noqa: PLC0415

    app = start("127.0.0.1", 0, "ur5", presenter=True)
    url = f"http://127.0.0.1:{app.server.get_port()}"

    def listed(sessions: list) -> list:
        with app.lock:
            return sessions + [s for s in app.sessions.values() if s not in sessions]

    async def scenario() -> list:
        async with contextlib.AsyncExitStack() as stack:
            built = await wire_load.connect_many(stack, url, 1)
            await wire_load.wait_built(built)
            sessions = listed([])
            for _ in range(2):
                async with wire_load.TimedClient.connect(url) as early:
                    await wire_load.wait_sliders(early, 6, timeout=60.0)
                    sessions = listed(sessions)
        return sessions

    try:
        sessions = asyncio.run(scenario())
        assert len(sessions) == 3, sessions
        refs = []
        for s in sessions:
            refs += [weakref.ref(s), weakref.ref(s.client)] + [weakref.ref(v) for v in s.views.values()]
            if s.robot_scene is not None:
                refs += [weakref.ref(s.robot_scene), weakref.ref(s.robot_scene.frames[1])]
        del sessions, s
        deadline = time.monotonic() + 20.0  # the last builds may still be finishing
        while time.monotonic() < deadline:
            with app.lock:
                still_listed = len(app.sessions)
            gc.collect()
            if not still_listed and all(r() is None for r in refs):
                break
            time.sleep(0.5)
        with app.lock:
            assert not app.sessions, "the app still lists tabs that left"
        alive = sorted({type(r()).__name__ for r in refs if r() is not None})
        assert not alive, f"still held 20 s after the tabs left: {alive} (frozen objects: {gc.get_freeze_count()})"
    finally:
        app.shutdown()


def test_a_tab_that_leaves_while_it_waits_for_a_build_slot_is_never_listed():
    """Tabs are built ``BUILD_SLOTS`` at a time; a tab that leaves while it waits for its turn has
    already had its departure (viser unlists it first), so its build must not list it after."""
    from app.server import BUILD_SLOTS, start  # noqa: PLC0415

    app = start("127.0.0.1", 0, "planar2r")
    url = f"http://127.0.0.1:{app.server.get_port()}"

    async def until(predicate, what: str) -> None:
        deadline = time.monotonic() + 10.0
        while not predicate():
            assert time.monotonic() < deadline, what
            await asyncio.sleep(0.05)

    async def scenario() -> None:
        async with wire_load.TimedClient.connect(url):
            await until(lambda: len(app.server.get_clients()) == 1, "viser never listed the tab")
        await until(lambda: not app.server.get_clients(), "viser never unlisted the tab")

    try:
        for _ in range(BUILD_SLOTS):  # every slot taken, as by a class being built
            app._build_slots.acquire()
        try:
            asyncio.run(scenario())
        finally:
            for _ in range(BUILD_SLOTS):
                app._build_slots.release()
        time.sleep(1.0)  # its build now has its slot
        with app.lock:
            assert not app.sessions, "a tab that left before its build is listed"
    finally:
        app.shutdown()


@contextlib.asynccontextmanager
async def _two_tabs(app, url: str):
    """Two connected planar-2R tabs: (the first one's wire client, its Session, the other wire client)."""
    async with wire_load.TimedClient.connect(url) as first, wire_load.TimedClient.connect(url) as other:
        await wire_load.wait_sliders(first, 2)
        await wire_load.wait_sliders(other, 2)
        sessions = await _wait_session(app, 2)
        yield first, next(s for s in sessions if s.client.client_id != _client_id_of(app, other, sessions)), other


def _client_id_of(app, wire_client, sessions) -> int:
    """Which session belongs to ``wire_client``: the one whose slider uuids this client received."""
    for s in sessions:
        uuids = {h._impl.uuid for h in s.views["controls"].sliders}
        if uuids & set(wire_client.gui):
            return s.client.client_id
    raise LookupError("no session owns this client's sliders")


def test_tab_that_leaves_mid_job_receives_nothing_afterwards(live_app):
    app, url = live_app
    started, release = threading.Event(), threading.Event()
    calls = []

    def job():
        started.set()
        release.wait(10.0)
        return 42

    async def scenario():
        async with wire_load.TimedClient.connect(url) as tab:
            await wire_load.wait_sliders(tab, 2)
            (session,) = await _wait_session(app, 1)
            fut = session.run_in_background(job, on_done=calls.append, timeout_s=30.0, progress_text="Deriving…")
            assert started.wait(5.0)
        deadline = time.monotonic() + 10.0
        while app.sessions and time.monotonic() < deadline:
            await asyncio.sleep(0.05)
        return session, fut

    session, fut = asyncio.run(scenario())
    assert not app.sessions and session.closed
    release.set()
    assert fut.result(timeout=5.0) == 42  # the thread finishes its work...
    time.sleep(0.2)
    assert calls == []  # ...but the closed tab is handed nothing
    # A queued job of a closed tab does not even start.
    ran = []
    session.run_in_background(lambda: ran.append(1), on_done=calls.append, timeout_s=5.0).result(timeout=5.0)
    assert ran == [] and calls == []


# ---------------------------------------------------------------------- symbolic work in worker processes
def _gone(pid: int, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().split(")")[-1].split()[0] == "Z":
                    return True
        except (FileNotFoundError, ProcessLookupError):  # gone, or reaped while its stat was read
            return True
        time.sleep(0.05)
    return False


async def _workers_idle(app, timeout: float = 60.0) -> None:
    """Wait until the tab's own start-up work in the workers (the drive panel's MathML) is done."""
    deadline = time.monotonic() + timeout
    while app.workers._running and time.monotonic() < deadline:
        await asyncio.sleep(0.05)
    assert not app.workers._running, "start-up work still running in the workers"


def test_tab_that_leaves_mid_derivation_stops_its_worker_process(live_app):
    """A derivation runs in a worker process; when its tab disconnects the process is killed, so
    nothing keeps burning a core for a student who left."""
    from tests.support import worker_jobs

    app, url = live_app
    calls, errors = [], []

    async def scenario():
        async with wire_load.TimedClient.connect(url) as tab:
            await wire_load.wait_sliders(tab, 2)
            (session,) = await _wait_session(app, 1)
            await _workers_idle(app)
            session.run_in_worker(worker_jobs.spin_forever, on_done=calls.append, on_error=errors.append,
                                  timeout_s=120.0, progress_text="Deriving…")
            deadline = time.monotonic() + 30.0
            while not app.workers._running and time.monotonic() < deadline:
                await asyncio.sleep(0.05)
            (worker,) = [p.pid for p in app.workers._running]
            await asyncio.sleep(0.5)
        return session, worker

    session, worker = asyncio.run(scenario())
    deadline = time.monotonic() + 10.0  # viser runs the disconnect callback on its thread pool
    while not session.closed and time.monotonic() < deadline:
        time.sleep(0.05)
    assert session.closed
    assert _gone(worker), "the worker of a departed tab is still running"
    time.sleep(0.3)
    assert calls == [] and errors == []  # the closed tab is handed nothing, not even the error


def test_derivation_over_its_time_limit_is_stopped_says_so_and_other_tabs_keep_flowing(live_app):
    from tests.support import worker_jobs

    app, url = live_app
    errors = []

    async def scenario():
        async with _two_tabs(app, url) as (slow_tab, slow, other):
            await _workers_idle(app)
            slow.run_in_worker(worker_jobs.spin_forever, on_done=lambda _r: None,
                               on_error=lambda exc: (errors.append(exc), slow.status(f"Timed out: {exc}")),
                               timeout_s=2.0, progress_text="Deriving det J…")
            deadline = time.monotonic() + 30.0
            while not app.workers._running and time.monotonic() < deadline:
                await asyncio.sleep(0.05)
            worker = next(iter(app.workers._running)).pid
            # While the worker spins, the other tab moves its arm: every move comes back.
            result = await wire_load.per_tab_classroom(url, clients=[other], rate_hz=20.0, updates=10,
                                                       node="/robots/planar2r/frame0/frame1", settle_s=10.0)
            status_uuid = slow.status_widget._impl.uuid
            await slow_tab.wait_until(lambda c: "Timed out" in str(c.gui[status_uuid]["props"].get("content", "")),
                                      timeout=30.0)
            return worker, result, str(slow_tab.gui[status_uuid]["props"]["content"])

    worker, result, text = asyncio.run(scenario())
    assert not result.not_final and not result.out_of_order, result.summary()
    assert result.delivered > 0, result.summary()
    assert len(errors) == 1 and isinstance(errors[0], TimeoutError), errors
    assert "time limit of 2 s" in text, text
    assert _gone(worker), "a timed-out derivation's worker must be stopped"


def test_a_ur5_tab_keeps_no_private_copy_of_the_meshes():
    """Every tab's mesh handles point at the arrays cached once per process (viser would keep a
    private copy per tab: ~1.4 MB for the UR5)."""
    from app.scene import mesh_arrays
    from app.server import start

    app = start("127.0.0.1", 0, "ur5")
    try:
        url = f"http://127.0.0.1:{app.server.get_port()}"

        async def scenario():
            async with wire_load.TimedClient.connect(url) as a, wire_load.TimedClient.connect(url) as b:
                await wire_load.wait_sliders(a, 6, timeout=60.0)
                await wire_load.wait_sliders(b, 6, timeout=60.0)
                sessions = await _wait_session(app, 2)
                cached = {f"{frame_path('/robots/ur5', i)}/{name}": (v, f)
                          for i, name, v, f, *_ in mesh_arrays(sessions[0].robot)}
                for s in sessions:
                    handles = [h for group in s.robot_scene.parts for h in group
                               if type(h).__name__ == "MeshHandle"]
                    assert len(handles) == len(cached) == 24
                    for h in handles:
                        v, f = cached[h._impl.name]
                        assert h._impl.props.vertices is v and h._impl.props.faces is f, (s.client.client_id, h._impl.name, sessions.index(s))
                # ...and what the browser receives is still the mesh
                # (other views, e.g. the ellipsoids, add meshes of their own under /views/)
            assert sum(1 for m in a.messages if m.get("type") == "MeshMessage"
                       and str(m.get("name", "")).startswith("/robots/ur5/")) == 24

        asyncio.run(scenario())
    finally:
        app.shutdown()


def test_long_derivations_do_not_hold_up_another_tabs_background_work(live_app):
    """Three tabs' worth of endless derivations (more than there are worker processes) queue on the
    app's waiting threads; another tab's ordinary background job still runs at once."""
    from tests.support import worker_jobs

    app, url = live_app
    done = threading.Event()

    async def scenario():
        async with _two_tabs(app, url) as (_busy_tab, busy, other):
            await _workers_idle(app)
            for _ in range(3):
                busy.run_in_worker(worker_jobs.spin_forever, on_done=lambda _r: None, on_error=lambda _e: None,
                                   timeout_s=60.0)
            deadline = time.monotonic() + 30.0
            while len(app.workers._running) < 2 and time.monotonic() < deadline:
                await asyncio.sleep(0.05)
            sessions = await _wait_session(app, 2)
            mine = next(s for s in sessions if s is not busy)
            t0 = time.monotonic()
            mine.run_in_background(lambda: 7, on_done=lambda _r: done.set(), timeout_s=10.0)
            while not done.is_set() and time.monotonic() - t0 < 10.0:
                await asyncio.sleep(0.02)
            return time.monotonic() - t0, len(app.workers._running)

    waited, running = asyncio.run(scenario())
    assert running == 2  # both workers busy with the endless derivations (the third one queued)
    assert done.is_set() and waited < 2.0, f"the other tab's job waited {waited:.1f} s"
