"""Run slow pure functions (symbolic derivations, answer checks) in worker processes, with a time bound.

A thread that calls :meth:`WorkerPool.call` waits (without holding the GIL) while a long-lived
``python -c`` worker process runs the function, so the server's event loop and the other tabs'
updates never wait behind sympy.  The worker can be killed, which a thread cannot: a call that
overruns ``timeout_s`` or whose ``cancelled()`` turns true (the browser tab went away) kills its
worker at once, and the next call starts a fresh one.  Workers run at a lower scheduling priority
(``nice``) and under a memory cap, so a runaway simplification slows nobody and cannot exhaust
the machine.

The function and its arguments travel by pickle: ``fn`` must be a module-level function (pickled
by name, imported in the worker) and the arguments and result plain data (numbers, strings,
tuples, sympy expressions, :class:`robots.Robot`).  Built-in robots travel by name, so the
worker's caches (``functools.lru_cache`` on a robot) hit on the next call.

>>> import math
>>> pool = WorkerPool(max_workers=1)
>>> pool.call(math.factorial, 10, timeout_s=60)
3628800
>>> pool.close()
"""

from __future__ import annotations

import contextlib
import contextvars
import os
import pickle
import select
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable

__all__ = ["PortableFunction", "WorkerCancelled", "WorkerFailed", "WorkerPool", "WorkerTimeout", "cancelled_when",
           "lambdify"]

_ROOT = str(Path(__file__).resolve().parent.parent)
_HEADER = struct.Struct("<Q")
_POLL_S = 0.1
"""How often a waiting call checks ``cancelled()``."""


_CANCELLED: contextvars.ContextVar[Callable[[], bool] | None] = contextvars.ContextVar("workers_cancelled",
                                                                                     default=None)


@contextlib.contextmanager
def cancelled_when(predicate: Callable[[], bool]):
    """Within this block (in this thread), every :meth:`WorkerPool.call` that names no
    ``cancelled`` of its own stops -- its worker killed -- as soon as ``predicate()`` is true.  The
    app wraps each tab's background jobs in it, so code deep inside a job (e.g. the answer
    checker's symbolic step) is cancelled when the tab disconnects without passing anything down.

    >>> with cancelled_when(lambda: True):
    ...     WorkerPool(preload=()).call(abs, -1, timeout_s=5)
    Traceback (most recent call last):
    ...
    robots.workers.WorkerCancelled: cancelled while waiting for a worker
    """
    token = _CANCELLED.set(predicate)
    try:
        yield
    finally:
        _CANCELLED.reset(token)


class WorkerTimeout(TimeoutError):
    """The call did not finish within its time bound (its worker was killed)."""


class WorkerCancelled(Exception):
    """``cancelled()`` turned true while the call waited or ran (its worker was killed)."""


class WorkerFailed(RuntimeError):
    """The function raised in the worker; ``remote_type`` and ``remote_traceback`` say what."""

    def __init__(self, message: str, remote_type: str = "", remote_traceback: str = ""):
        super().__init__(message)
        self.remote_type = remote_type
        self.remote_traceback = remote_traceback


class WorkerPool:
    """Up to ``max_workers`` worker processes shared by every calling thread.

    ``memory_mb`` caps each worker's address space (``RLIMIT_AS``; a MemoryError in the worker
    becomes :class:`WorkerFailed`); ``preload`` lists modules each worker imports at start-up;
    ``nice`` lowers the workers' priority: at the default 10 a worker gets about a tenth of a core
    that a busy normal-priority process also wants (Linux weights 110 against 1024), so it gives way
    to the server's event loop and still finishes; at 19 (weight 15, ~1.5 %) a derivation of two
    seconds could take two minutes beside a busy process.  Calls beyond ``max_workers`` queue
    (their waiting counts toward their time bound).
    """

    def __init__(self, max_workers: int = 2, *, memory_mb: int = 2048, preload: tuple[str, ...] = ("sympy",),
                 nice: int = 10):
        self.max_workers = max_workers
        self.memory_mb = memory_mb
        self.preload = preload
        self.nice = nice
        self._cond = threading.Condition()
        self._idle: list[subprocess.Popen] = []
        self._running: set[subprocess.Popen] = set()
        self._busy = 0
        self._closed = False

    # ------------------------------------------------------------------ public
    def call(self, fn: Callable, *args: Any, timeout_s: float,
             cancelled: Callable[[], bool] | None = None) -> Any:
        """``fn(*args)`` computed in a worker process; blocks the calling thread.

        Raises :class:`WorkerTimeout` after ``timeout_s`` seconds (queueing included),
        :class:`WorkerCancelled` once ``cancelled()`` is true, :class:`WorkerFailed` if ``fn``
        raised (or the worker died), and ``TypeError`` at once if ``fn`` or the arguments cannot
        be pickled.
        """
        try:
            payload = pickle.dumps((fn, args), protocol=pickle.HIGHEST_PROTOCOL)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            raise TypeError(f"cannot send {getattr(fn, '__qualname__', fn)!r} to a worker: {exc}") from None
        if cancelled is None:
            cancelled = _CANCELLED.get()
        deadline = time.monotonic() + timeout_s
        proc = self._acquire(deadline, cancelled)
        ok = False
        try:
            if proc is None or proc.poll() is not None:
                proc = self._start()
            with self._cond:
                self._running.add(proc)
            proc.stdin.write(_HEADER.pack(len(payload)) + payload)
            proc.stdin.flush()
            status, value = pickle.loads(self._read_reply(proc, deadline, cancelled))
            ok = True
        except (BrokenPipeError, EOFError, pickle.UnpicklingError) as exc:
            if self._closed:
                raise WorkerCancelled("the worker pool was closed") from None
            raise WorkerFailed(f"the worker process ended unexpectedly ({type(exc).__name__})") from None
        finally:
            self._release(proc if ok else None, kill=None if ok else proc)
        if status == "ok":
            return value
        remote_type, message, remote_tb = value
        raise WorkerFailed(message, remote_type, remote_tb)

    def pids(self) -> list[int]:
        """Process ids of the live workers, idle or running a call (for tests and diagnostics)."""
        with self._cond:
            procs = list(self._idle) + list(self._running)
        return sorted(p.pid for p in procs if p.poll() is None)

    def warm_up(self) -> None:
        """Start one worker now, in the background, so the first call does not wait for its imports."""
        threading.Thread(target=lambda: self._try(abs, 0), name="workers-warm-up", daemon=True).start()

    def close(self) -> None:
        """Kill every worker, idle or running (a running call raises :class:`WorkerCancelled`)."""
        with self._cond:
            self._closed = True
            idle, self._idle = self._idle, []
            running = list(self._running)
            self._cond.notify_all()
        for proc in idle:
            _kill(proc)
        for proc in running:
            if proc.poll() is None:
                proc.kill()  # its call sees the pipe close and reaps it

    # ------------------------------------------------------------------ internals
    def _try(self, fn, *args) -> None:
        try:
            self.call(fn, *args, timeout_s=120.0)
        except Exception:  # noqa: BLE001 - warming up is best effort
            pass

    def _acquire(self, deadline: float, cancelled) -> subprocess.Popen | None:
        """An idle worker, or None (the caller starts one); waits while all workers are busy."""
        while True:
            if cancelled is not None and cancelled():  # the caller's code: never under the pool's lock
                raise WorkerCancelled("cancelled while waiting for a worker")
            with self._cond:
                if self._closed:
                    raise WorkerCancelled("the worker pool is closed")
                if self._idle:
                    self._busy += 1
                    return self._idle.pop()
                if self._busy < self.max_workers:
                    self._busy += 1
                    return None
                left = deadline - time.monotonic()
                if left <= 0:
                    raise WorkerTimeout("every worker stayed busy until the time limit")
                self._cond.wait(min(left, _POLL_S))

    def _release(self, proc: subprocess.Popen | None, *, kill: subprocess.Popen | None) -> None:
        if kill is not None:
            _kill(kill)
        with self._cond:
            self._running.discard(proc if proc is not None else kill)
            self._busy -= 1
            if proc is not None and not self._closed:
                self._idle.append(proc)
                proc = None
            self._cond.notify()
        if proc is not None:
            _kill(proc)

    def _start(self) -> subprocess.Popen:
        env = dict(os.environ)
        env["PYTHONPATH"] = _ROOT + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        code = (f"import robots.workers as w; w._serve({self.memory_mb!r}, {self.preload!r}, {self.nice!r})")
        return subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, env=env, cwd=_ROOT)

    def _read_reply(self, proc: subprocess.Popen, deadline: float, cancelled) -> bytes:
        fd = proc.stdout.fileno()
        buf = b""
        need = _HEADER.size
        while len(buf) < need:
            left = deadline - time.monotonic()
            if left <= 0:
                raise WorkerTimeout("the computation did not finish in time (stopped)")
            if cancelled is not None and cancelled():
                raise WorkerCancelled("cancelled (stopped)")
            if not select.select([fd], [], [], min(left, _POLL_S))[0]:
                continue
            chunk = os.read(fd, 1 << 20)
            if not chunk:
                raise EOFError
            buf += chunk
            if need == _HEADER.size and len(buf) >= _HEADER.size:
                need += _HEADER.unpack(buf[:_HEADER.size])[0]
        return buf[_HEADER.size:need]


class PortableFunction:
    """A ``sympy.lambdify`` function that pickles as its generated source and the globals that
    source uses (numpy / math functions, pickled by name), so a worker can derive and lambdify and
    the server calls the result without sympy.  Call it like the lambdified function."""

    def __init__(self, fn: Callable):
        import inspect  # noqa: PLC0415

        self._fn = fn
        self.source = inspect.getsource(fn)
        names = set(fn.__code__.co_names)
        self.globals = {k: v for k, v in fn.__globals__.items() if k in names}

    def __call__(self, *args):
        return self._fn(*args)

    def __getstate__(self) -> dict:
        return {"source": self.source, "globals": self.globals}

    def __setstate__(self, state: dict) -> None:
        self.source, self.globals = state["source"], state["globals"]
        namespace = dict(self.globals)
        code = compile(self.source, "<lambdified>", "exec")
        exec(code, namespace)  # noqa: S102 - our own worker's lambdify output, never user text
        name = self.source.split("(", 1)[0].removeprefix("def ").strip()
        self._fn = namespace[name]


def lambdify(args, expr, **kwargs) -> PortableFunction:
    """``sympy.lambdify(args, expr, **kwargs)`` as a :class:`PortableFunction`.

    >>> import pickle, sympy
    >>> x = sympy.Symbol("x")
    >>> f = pickle.loads(pickle.dumps(lambdify([x], sympy.sin(x) + 1, modules="numpy")))
    >>> float(f(0.0))
    1.0
    """
    import sympy  # noqa: PLC0415

    return PortableFunction(sympy.lambdify(args, expr, **kwargs))


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.kill()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:  # pragma: no cover - a process that ignores SIGKILL
        pass
    for stream in (proc.stdin, proc.stdout):
        try:
            stream.close()
        except OSError:  # pragma: no cover
            pass


def _serve(memory_mb: int, preload: tuple[str, ...], nice: int) -> None:  # pragma: no cover - in the worker
    """Worker loop: read pickled ``(fn, args)`` on stdin, write ``("ok", result)`` or
    ``("error", (type name, message, traceback))`` on stdout (length-prefixed, from our parent only)."""
    import importlib
    import signal
    import traceback

    # Ctrl-C in the terminal reaches the whole process group: the parent decides when a worker
    # stops (it kills it, or closes stdin).  And a worker whose parent died stops by itself, even
    # mid-computation (it would otherwise finish a runaway simplification for nobody).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid()

    def watchdog() -> None:
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watchdog, name="parent-watchdog", daemon=True).start()
    try:
        import resource

        limit = memory_mb << 20
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    except (ImportError, ValueError, OSError):
        pass
    try:
        os.nice(nice)
    except (AttributeError, OSError):
        pass
    for name in preload:
        try:
            importlib.import_module(name)
        except ImportError:
            pass
    # The replies get a private copy of stdout; fd 1 and sys.stdout then point at stderr, so a stray
    # print() in a computation cannot corrupt the framing.
    inp, out = sys.stdin.buffer, os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    while True:
        head = inp.read(_HEADER.size)
        if len(head) < _HEADER.size:
            return
        try:
            fn, args = pickle.loads(inp.read(_HEADER.unpack(head)[0]))
            reply = ("ok", fn(*args))
            data = pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)
        except BaseException as exc:  # noqa: BLE001 - MemoryError, RecursionError, ...: reported, not fatal
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                return
            data = pickle.dumps(("error", (type(exc).__name__, str(exc) or type(exc).__name__,
                                           traceback.format_exc())))
        out.write(_HEADER.pack(len(data)) + data)
        out.flush()
