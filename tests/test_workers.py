"""robots.workers: results, errors, time bounds and cancellation kill the worker, queueing, memory cap."""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest

import robots
from robots.workers import WorkerCancelled, WorkerFailed, WorkerPool, WorkerTimeout
from tests.support import worker_jobs as jobs


@pytest.fixture
def pool():
    p = WorkerPool(max_workers=2, memory_mb=512, preload=())
    yield p
    p.close()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a killed child that was reaped is gone; a zombie would still answer, so check its state
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_result_comes_back_and_the_worker_is_reused(pool):
    assert pool.call(jobs.add, 2, 3, timeout_s=60) == 5
    first = pool.call(jobs.pid, timeout_s=60)
    assert first != os.getpid()
    assert pool.call(jobs.pid, timeout_s=60) == first


def test_an_exception_in_the_function_is_reported_with_its_type_and_the_worker_survives(pool):
    worker = pool.call(jobs.pid, timeout_s=60)
    with pytest.raises(WorkerFailed, match="bad input") as info:
        pool.call(jobs.fail, "bad input", timeout_s=60)
    assert info.value.remote_type == "ValueError"
    assert "raise ValueError" in info.value.remote_traceback
    assert pool.call(jobs.pid, timeout_s=60) == worker


def test_timeout_kills_the_worker_and_the_next_call_gets_a_fresh_one(pool):
    worker = pool.call(jobs.pid, timeout_s=60)
    t0 = time.monotonic()
    with pytest.raises(WorkerTimeout):
        pool.call(jobs.spin_forever, timeout_s=1.0)
    assert time.monotonic() - t0 < 10
    # the spinning worker is the one that was idle: it is gone, not left burning a core
    deadline = time.monotonic() + 5
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(worker)
    assert pool.call(jobs.add, 1, 1, timeout_s=60) == 2


def test_cancel_kills_a_running_call(pool):
    worker = pool.call(jobs.pid, timeout_s=60)
    stop = threading.Event()
    threading.Timer(0.5, stop.set).start()
    t0 = time.monotonic()
    with pytest.raises(WorkerCancelled):
        pool.call(jobs.spin_forever, timeout_s=60, cancelled=stop.is_set)
    assert time.monotonic() - t0 < 10
    time.sleep(0.2)
    assert not _alive(worker)


def test_calls_beyond_max_workers_queue_and_all_finish():
    pool = WorkerPool(max_workers=2, preload=())
    try:
        results: list[int] = []
        lock = threading.Lock()

        def one():
            pid = pool.call(jobs.sleep_then_pid, 0.3, timeout_s=60)
            with lock:
                results.append(pid)

        threads = [threading.Thread(target=one) for _ in range(5)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(60)
        assert len(results) == 5
        assert len(set(results)) <= 2  # never more than two worker processes
    finally:
        pool.close()


def test_a_queued_call_times_out_while_every_worker_is_busy():
    pool = WorkerPool(max_workers=1, preload=())
    try:
        busy = threading.Thread(target=lambda: pool.call(jobs.sleep_then_pid, 3.0, timeout_s=60))
        busy.start()
        time.sleep(0.5)
        with pytest.raises(WorkerTimeout):
            pool.call(jobs.add, 1, 2, timeout_s=0.5)
        busy.join(60)
    finally:
        pool.close()


def test_memory_cap_turns_a_huge_allocation_into_an_error(pool):
    with pytest.raises(WorkerFailed) as info:
        pool.call(jobs.allocate, 4096, timeout_s=60)
    assert info.value.remote_type == "MemoryError"
    assert pool.call(jobs.allocate, 8, timeout_s=60) == 8 << 20


def test_what_cannot_be_pickled_is_refused_at_once(pool):
    with pytest.raises(TypeError, match="cannot send"):
        pool.call(lambda: 1, timeout_s=60)
    with pytest.raises(WorkerFailed):
        pool.call(jobs.unpicklable_result, timeout_s=60)


def test_a_builtin_robot_travels_by_name_and_a_file_robot_by_value(pool):
    name, arm_id, cached_id = pool.call(jobs.robot_identity, robots.load("ur5"), timeout_s=60)
    assert name == "ur5" and arm_id == cached_id  # the worker's own robots.load("ur5")
    custom = robots.load_file(Path(robots.__file__).parent / "data" / "planar2r.toml")
    name, arm_id, cached_id = pool.call(jobs.robot_identity, custom, timeout_s=60)
    assert name == "planar2r" and arm_id != cached_id


def test_printing_in_the_worker_does_not_corrupt_the_reply(pool):
    assert pool.call(jobs.chatty, 21, timeout_s=60) == 42
    assert pool.call(jobs.add, 1, 2, timeout_s=60) == 3


def test_closing_the_pool_stops_a_running_call():
    pool = WorkerPool(max_workers=1, preload=())
    errors = []
    t = threading.Thread(target=lambda: errors.append(_raises(lambda: pool.call(jobs.spin_forever, timeout_s=60))))
    t.start()
    deadline = time.monotonic() + 30
    while not pool._running and time.monotonic() < deadline:
        time.sleep(0.05)
    (worker,) = [p.pid for p in pool._running]
    pool.close()
    t.join(15)
    assert not t.is_alive() and isinstance(errors[0], WorkerCancelled), errors
    time.sleep(0.2)
    assert not _alive(worker)


def _raises(fn):
    try:
        fn()
    except Exception as exc:  # noqa: BLE001
        return exc
    return None


def test_a_closed_pool_refuses_calls():
    pool = WorkerPool(max_workers=1, preload=())
    pool.close()
    with pytest.raises(WorkerCancelled):
        pool.call(jobs.add, 1, 2, timeout_s=5)


def test_a_worker_ignores_ctrl_c_and_stops_when_its_parent_dies(tmp_path):
    """SIGINT (Ctrl-C reaches the whole process group) does not kill a worker mid-call; a worker
    whose parent died exits by itself, even mid-computation."""
    import signal
    import subprocess
    import sys

    pool = WorkerPool(max_workers=1, preload=())
    try:
        worker = pool.call(jobs.pid, timeout_s=60)
        os.kill(worker, signal.SIGINT)
        time.sleep(0.3)
        assert pool.call(jobs.pid, timeout_s=60) == worker
    finally:
        pool.close()
    # A parent process that starts a spinning call and is then killed with SIGKILL:
    code = ("import sys, threading, time; sys.path.insert(0, sys.argv[1]);"
            "from robots.workers import WorkerPool; from tests.support import worker_jobs as j;"
            "p = WorkerPool(max_workers=1, preload=());"
            "threading.Thread(target=lambda: p.call(j.spin_forever, timeout_s=600), daemon=True).start();"
            "time.sleep(3); print(p.pids()[0], flush=True); time.sleep(600)")
    parent = subprocess.Popen([sys.executable, "-c", code, str(Path(__file__).resolve().parents[1])],
                              stdout=subprocess.PIPE, text=True)
    try:
        orphan = int(parent.stdout.readline())
        assert _alive(orphan)
    finally:
        parent.kill()
        parent.wait()
    deadline = time.monotonic() + 10
    while _alive(orphan) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(orphan), "the worker outlived its parent"
