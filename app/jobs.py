"""Background work of one browser tab: threads for local work, worker processes for sympy.

A :class:`Jobs` belongs to one :class:`~app.session.Session` (``session.jobs``; the session's
``run_in_background`` / ``run_in_worker`` / ``call_worker`` / ``guard`` delegate here).  The pools
themselves are the app's (``App.executor``, ``App.waiters``, ``App.workers``): one per server.

* ``run_in_background(fn, on_done=...)``: ``fn()`` on the app's thread pool; ``on_done(result)``
  afterwards, guarded; nothing is delivered once the tab closed; a time limit gives up waiting.
* ``run_in_worker(fn, *args, on_done=...)``: ``fn(*args)`` in a worker process
  (:mod:`robots.workers`), killed at the time limit or when the tab closes.
* ``call_worker(fn, *args, timeout_s=...)``: the blocking form, for a ``waits=True`` job.
* :class:`SharedResults`: results that every tab may ask for (a derivation), computed once per key
  even when a whole class asks at the same moment.
"""

from __future__ import annotations

import functools
import logging
import sys
import threading
import time
import traceback
from collections import OrderedDict
from concurrent.futures import Future
from typing import TYPE_CHECKING, Any, Callable

if TYPE_CHECKING:  # pragma: no cover
    from .server import App

__all__ = ["Jobs", "SharedResults", "UserError", "computed_once"]

log = logging.getLogger("app")


class UserError(ValueError):
    """A problem the person at the browser can fix (bad input): its message is shown as is."""


USER_ERRORS = ("InputError", "UserError", "ValueError")
"""Class names of exceptions raised in a worker whose message is meant for the user (re-raised as
:class:`UserError`, message kept); anything else comes back as ``robots.workers.WorkerFailed``."""


class Jobs:
    """One tab's background jobs (see the module docstring)."""

    def __init__(self, app: "App", *, status: Callable[[str], None], closed: Callable[[], bool],
                 status_now: Callable[[], str] = lambda: "") -> None:
        self.app = app
        self._status = status
        self._closed = closed
        self._status_now = status_now
        """The status line's text now: a job's progress and its closing "Ready." replace only its own
        progress text, never a newer message ("You are the presenter" while a derivation ends)."""
        self._futures: set[Future] = set()

    def _own_status(self, progress_text: str, text: str) -> None:
        """Show ``text`` if the status line still shows this job's ``progress_text`` (or its timer)."""
        if self._status_now().startswith(progress_text):
            self._status(text)

    # ------------------------------------------------------------------ guarding callbacks
    def report(self, exc: BaseException, where: str) -> None:
        """Log ``exc`` with its traceback and show "Error: ..." in the tab's status line.  A tab that
        has closed meanwhile (its widgets and scene nodes are being removed under a late callback)
        has nobody to show it to: that is logged at debug level only."""
        if self._closed():
            log.debug("error in %s after its tab closed:\n%s", where, "".join(traceback.format_exception(exc)))
            return
        log.error("error in %s:\n%s", where, "".join(traceback.format_exception(exc)))
        try:
            self._status(f"Error: {exc}")
        except Exception:  # noqa: BLE001
            pass

    def guard(self, fn: Callable) -> Callable:
        """``fn`` wrapped for viser: an exception goes to the status line and the log, never the browser."""
        def wrapper(*args, **kwargs):
            try:
                return fn(*args, **kwargs)
            except Exception as exc:  # noqa: BLE001
                self.report(exc, getattr(fn, "__name__", "callback"))
        wrapper.__name__ = getattr(fn, "__name__", "callback")
        return wrapper

    # ------------------------------------------------------------------ jobs
    def run_in_background(self, fn: Callable[[], Any], *, on_done: Callable[[Any], None],
                          timeout_s: float = 60.0, progress_text: str | None = None,
                          on_error: Callable[[BaseException], None] | None = None, waits: bool = False) -> Future:
        """``fn()`` on the app's threads; ``on_done(result)`` (guarded) unless the tab closed.  At
        ``timeout_s`` ``on_error(TimeoutError)`` (the thread itself cannot be killed; its late
        result is dropped).  ``waits``: ``fn`` mostly waits for worker processes: run it on the
        app's waiting threads.  ``progress_text`` shows in the status line meanwhile."""
        if progress_text:
            self._status(progress_text)
        state = {"finished": False}
        lock = threading.Lock()

        def finish(deliver: Callable[[], None]) -> None:
            with lock:
                if state["finished"]:
                    return
                state["finished"] = True
            if self._closed():
                return
            try:
                deliver()
            except Exception as exc:  # noqa: BLE001
                self.report(exc, "background result")

        def fail(exc: BaseException, what: str) -> None:
            if on_error is not None:
                on_error(exc)
            else:
                self._status(f"{what}: {exc}")

        def done(fut: Future) -> None:
            timer.cancel()
            self._futures.discard(fut)
            if fut.cancelled():
                return
            exc = fut.exception()
            if exc is not None:
                if self._closed() or type(exc).__name__ == "WorkerCancelled":
                    log.debug("background task of a closed tab ended: %r", exc)
                elif isinstance(exc, TimeoutError):
                    log.warning("background task stopped: %s", exc)
                    finish(lambda: fail(exc, "Timed out"))
                else:
                    log.error("background task failed:\n%s", "".join(traceback.format_exception(exc)))
                    finish(lambda: fail(exc, "Failed"))
            else:
                result = fut.result()
                finish(lambda: (on_done(result), self._own_status(progress_text, "Ready.") if progress_text else None))

        timer = threading.Timer(timeout_s, lambda: finish(
            lambda: fail(TimeoutError(f"gave up after {timeout_s:g} s"), "Timed out")))
        timer.daemon = True
        fut = (self.app.waiters if waits else self.app.executor).submit(self._if_open(fn))
        self._futures.add(fut)
        timer.start()
        fut.add_done_callback(done)
        return fut

    def call_worker(self, fn: Callable, *args: Any, timeout_s: float, progress_text: str | None = None) -> Any:
        """``fn(*args)`` in a worker process, blocking (call it from a background job, never a
        callback).  Raises TimeoutError at the limit, :class:`UserError` for the input errors of
        :data:`USER_ERRORS`, ``robots.workers.WorkerFailed`` otherwise."""
        from robots.workers import WorkerFailed, WorkerTimeout  # noqa: PLC0415

        t0 = time.monotonic()
        shown = [0]

        def cancelled() -> bool:
            if progress_text and not self._closed():
                elapsed = int(time.monotonic() - t0)
                if elapsed > shown[0]:
                    shown[0] = elapsed
                    self._own_status(progress_text, f"{progress_text} {elapsed} s (limit {timeout_s:g} s)")
            return self._closed()

        try:
            return self.app.workers.call(fn, *args, timeout_s=timeout_s, cancelled=cancelled)
        except WorkerTimeout:
            raise TimeoutError(f"stopped after the time limit of {timeout_s:g} s") from None
        except WorkerFailed as exc:
            if exc.remote_type in USER_ERRORS:
                raise UserError(str(exc)) from None
            raise

    def run_in_worker(self, fn: Callable, *args: Any, on_done: Callable[[Any], None], timeout_s: float = 60.0,
                      progress_text: str | None = None,
                      on_error: Callable[[BaseException], None] | None = None) -> Future:
        """``run_in_background`` of ``call_worker(fn, *args)``."""
        return self.run_in_background(
            lambda: self.call_worker(fn, *args, timeout_s=timeout_s, progress_text=progress_text),
            on_done=on_done, on_error=on_error, progress_text=progress_text, waits=True,
            timeout_s=timeout_s + 15.0)  # the worker's own limit comes first; this only guards the wait

    def close(self) -> None:
        """The tab went away: drop pending jobs (running worker calls stop, see ``_if_open``)."""
        for fut in list(self._futures):
            fut.cancel()

    def _if_open(self, fn: Callable[[], Any]) -> Callable[[], Any]:
        """``fn`` as a job of this tab: skipped once the tab closed, and any worker-process call made
        inside it (even deep down, e.g. the answer checker's) is stopped when the tab closes."""
        from robots.workers import cancelled_when  # noqa: PLC0415

        def run():
            if self._closed():
                return None
            with cancelled_when(self._closed):
                return fn()
        return run


class SharedResults:
    """Results shared by every tab, keyed by a hashable key, computed once (LRU, ``size`` kept).

    ``get(key, compute)`` returns the cached value or runs ``compute()``; tabs asking for the same
    key at once wait for one computation instead of each starting its own (a class opening the
    Derivation tab together).  A failed computation is not cached.
    """

    def __init__(self, size: int = 64) -> None:
        self.size = size
        self._values: OrderedDict[Any, Any] = OrderedDict()
        self._lock = threading.Lock()
        self._in_flight: dict[Any, threading.Lock] = {}

    def get(self, key: Any, compute: Callable[[], Any]) -> Any:
        with self._lock:
            if key in self._values:
                self._values.move_to_end(key)
                return self._values[key]
            computing = self._in_flight.setdefault(key, threading.Lock())
        with computing:
            with self._lock:
                if key in self._values:  # another tab computed it while this one waited
                    return self._values[key]
            try:
                result = compute()
            except BaseException:
                with self._lock:
                    self._in_flight.pop(key, None)
                raise
            with self._lock:  # stored and released together: a later tab finds one or the other
                self._values[key] = result
                self._in_flight.pop(key, None)
                while len(self._values) > self.size:
                    self._values.popitem(last=False)
            return result

    def peek(self, key: Any, default: Any = None) -> Any:
        """The kept value for ``key``, or ``default`` at once (never computes, never waits)."""
        with self._lock:
            return self._values.get(key, default)

    def clear(self) -> None:
        """Forget every kept value (computations in flight still finish and are kept)."""
        with self._lock:
            self._values.clear()

    def in_flight(self) -> int:
        """How many keys are being computed right now."""
        with self._lock:
            return len(self._in_flight)


def computed_once(fn: Callable) -> Callable:
    """``fn(*args)`` computed once per process and hashable ``args``, for every tab: tabs that ask at
    once wait for one computation (``functools.lru_cache`` would let each of 60 tabs connecting
    together load its own copy).  A failed computation is not kept.

    >>> calls = []
    >>> @computed_once
    ... def square(x):
    ...     calls.append(x)
    ...     return x * x
    >>> square.peek(3), square(3), square(3), calls, square.peek(3)
    (None, 9, 9, [3], 9)
    """
    results = SharedResults(size=sys.maxsize)

    @functools.wraps(fn)
    def once(*args):
        return results.get(args, lambda: fn(*args))

    once.peek = lambda *args: results.peek(args)  # the value if already computed, else None
    once.cache_clear = results.clear  # as functools.lru_cache's (tests start again from nothing)
    return once
