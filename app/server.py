"""Start the server: one :class:`~app.session.Session` per browser tab, its views, the app's pools.

``start()`` makes the viser server, checks viser's fast path (:mod:`app.viser_internals`) and
attaches an :class:`App`.  For each new tab the App builds the session's layout, its robot, and
every view of :data:`app.views.VIEWS` (then the optional ``build(session)`` modules of
``EXTRA_VIEWS``); a view that fails shows its error in a notebook tab of its own.  A view whose
whole UI is one notebook tab (``View.lazy_tab``) is made when the page first shows that tab
(``Session.defer_view``): the widgets of a notebook tab nobody opens are never made.  Presenter mode
lives in :mod:`app.presenter`; throttled pose handlers are run by one refresher thread here.

Presenter mode (``--presenter``): guesses of the token are rate limited per tab and overall
(:class:`app.token.PresenterGate`, ``App.gate``) and logged; the take-over and the broadcaster are
:class:`app.presenter.Presenter`.  The token is made by :func:`app.token.new_token` or given with
``--token`` / ``$DH_PRESENTER_TOKEN``.

With ``--course DIR`` the App holds a :class:`lessons.course.Course` (``App.course``): its folder is
watched, and each new tab gets the newest catalogue.  ``App.class_progress`` is the live class
overview data (:class:`lessons.overview.ClassProgress`).
"""

from __future__ import annotations

import functools
import gc
import importlib
import importlib.util
import logging
import math
import socket
import threading
import time
import traceback
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import TYPE_CHECKING


import robots
from robots.workers import WorkerPool

from .presenter import Presenter
from .session import LABEL_SETTLE_S, THROTTLE_S, UNREPORTED_LABELS_S, UNREPORTED_TABS_S, Pose, Session
from .viser_internals import one_wake, self_test, server_stopped
from .views import VIEWS, load_view

if TYPE_CHECKING:  # pragma: no cover
    import viser

    from lessons.course import Course
    from lessons.overview import ClassProgress

    from .token import PresenterGate

__all__ = ["App", "PortInUse", "check_port", "start"]

log = logging.getLogger("app")

BUILD_SLOTS = 2
"""Tabs built at the same time.  viser runs every connect callback in its pool of 32 threads; with a
class connecting at once, 32 builds then share one GIL with the event loop that sends them.  Two at a
time, 60 UR5 tabs connecting together (benchmarks/bench_classroom.py): all built in 2.4 s instead of
2.7 s, 39 ms of server CPU per tab instead of 45 (one at a time: 2.3 s, 38 ms, but one slow build
would hold up the whole class)."""
LABEL_SHARE = 0.05
"""At most this share of one core goes to laying out tabs' 3D labels (``Session.layout_labels``, ~1 ms
for a UR5 tab) while a class keeps moving: with 120 tabs moving their own arms at 10 Hz it was 14 %
of the server's samples, taken from the moves.  A tab's labels then come a little later, never
its moves.  After a quiet spell LABEL_BURST_S of layouts go at once (a class that stops together)."""
LABEL_BURST_S = 0.1
WARM_UP_JOIN_S = 20.0
"""How long ``App.shutdown`` waits for the start-up warm-up to finish its current step."""

EXTRA_VIEWS: tuple[str, ...] = ()
"""Optional modules that define ``build(session)``; called once per new tab after the views."""


class PortInUse(RuntimeError):
    """The requested TCP port is taken."""


@dataclass(eq=False)
class App:
    """The server-wide part: the sessions, the pools, the presenter state, the throttle refresher."""

    server: "viser.ViserServer"
    initial_robot: str
    token: str | None = None
    """The presenter token (None: presenter mode off)."""
    course: "Course | None" = None
    """The instructor's course folder (``--course``), reloaded while it runs; None: built-in lessons only."""
    executor: ThreadPoolExecutor = field(default_factory=lambda: ThreadPoolExecutor(max_workers=2,
                                                                                    thread_name_prefix="app-bg"))
    """Threads for background work done here (progress files, the checker's parsing, MathML)."""
    waiters: ThreadPoolExecutor = field(default_factory=lambda: ThreadPoolExecutor(max_workers=16,
                                                                                   thread_name_prefix="app-wait"))
    """Threads that only wait for worker processes: a long derivation never holds up another tab's job."""
    workers: WorkerPool = field(default_factory=lambda: WorkerPool(max_workers=2, memory_mb=2048))
    """Worker processes for symbolic derivations (``Session.run_in_worker``); started on first use."""
    sessions: dict[int, Session] = field(default_factory=dict)
    presenter_state: Presenter | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)
    _stop: threading.Event = field(default_factory=threading.Event)
    _due: dict = field(default_factory=dict)
    """Session -> None: tabs whose throttled handlers wait for the refresher (insertion ordered)."""
    _due_wake: threading.Event = field(default_factory=threading.Event)
    _labels_due: dict = field(default_factory=dict)
    """Session -> deadline (``time.monotonic()``): tabs whose 3D labels wait to be laid out (``labels_due``)."""
    _label_budget_s: float = LABEL_BURST_S
    """CPU seconds the refresher may still spend on label layouts now (refilled at LABEL_SHARE)."""
    _label_budget_at: float = 0.0
    _label_cost_s: float = 0.001
    """A layout's CPU time, a running mean (what a layout takes from the budget before it is measured)."""
    _refresher_wakes_at: float = math.inf
    """When the refresher thread's next pass is due (``time.monotonic()``; inf: it waits for work)."""
    _tabs_due: dict = field(default_factory=dict)
    """Session -> deadline: a tab whose page has not said which notebook tab it shows by then gets every
    waiting notebook tab made (``UNREPORTED_TABS_S``)."""
    _frame_labels_due: dict = field(default_factory=dict)
    """Session -> deadline: a tab whose frame labels still wait for its page then gets them
    (``UNREPORTED_LABELS_S``)."""
    _build_slots: threading.BoundedSemaphore = field(default_factory=lambda: threading.BoundedSemaphore(BUILD_SLOTS))
    """Held while a tab is built (``BUILD_SLOTS`` at a time)."""
    _trim_timer: threading.Timer | None = None
    _gate: "PresenterGate | None" = None
    warm_up: threading.Thread | None = None
    """The start-up warm-up (``_warm_up``), joined by ``shutdown``."""
    _class_progress: "ClassProgress | None" = None

    @property
    def presenter_mode(self) -> bool:
        return self.token is not None

    @property
    def class_progress(self) -> "ClassProgress":
        """The newest progress record of every student (:class:`lessons.overview.ClassProgress`):
        read from the progress folder on first use, then updated by every tab's saves; the class
        overview is ``app.class_progress.overview(exercise_ids)``."""
        live = self._class_progress
        if live is None:
            from lessons.overview import ClassProgress  # noqa: PLC0415
            from lessons.progress import progress_folder  # noqa: PLC0415

            made = ClassProgress(progress_folder())
            with self.lock:
                if self._class_progress is None:
                    self._class_progress = made
                live = self._class_progress
        return live

    def note_progress(self, progress) -> None:
        """A tab saved or read ``progress`` (a :class:`lessons.progress.Progress`): keep it for the
        class overview if that is in use (else the files have it when the overview starts)."""
        live = self._class_progress
        if live is not None:
            live.update(progress)

    @property
    def gate(self) -> "PresenterGate":
        """The rate-limited token check (:class:`app.token.PresenterGate`), made on first use."""
        gate = self._gate
        if gate is None:
            from .token import PresenterGate  # noqa: PLC0415

            with self.lock:
                if self._gate is None:
                    self._gate = PresenterGate(self.token)  # type: ignore[arg-type]
                gate = self._gate
        return gate

    @property
    def presenter(self) -> Session | None:
        """The tab that drives in presenter mode (None: nobody yet, or presenter mode off)."""
        return self.presenter_state.session if self.presenter_state is not None else None

    def attach(self) -> None:
        self.server.on_client_connect(self._on_connect)
        self.server.on_client_disconnect(self._on_disconnect)
        threading.Thread(target=self._throttle_loop, name="app-throttled", daemon=True).start()
        if self.token is not None:
            self.presenter_state = Presenter(self, self.token)
            self.presenter_state.start()

    def shutdown(self) -> None:
        """Stop the broadcaster, the pools and the viser server."""
        self._stop.set()
        self._due_wake.set()
        if self.presenter_state is not None:
            self.presenter_state.stop()
        self.executor.shutdown(wait=False, cancel_futures=True)
        self.waiters.shutdown(wait=False, cancel_futures=True)
        self.workers.close()
        if self.course is not None:
            self.course.close()
        self.server.stop()
        if self.warm_up is not None:  # it stops at its next step; exiting while it imports can abort
            self.warm_up.join(timeout=WARM_UP_JOIN_S)

    def open_sessions(self) -> list[Session]:
        with self.lock:
            return [s for s in self.sessions.values() if not s.closed]

    # ------------------------------------------------------------------ sessions
    def _on_connect(self, client: "viser.ClientHandle") -> None:
        with self._build_slots:
            self._build_tab(client)

    def _build_tab(self, client: "viser.ClientHandle") -> None:
        session = Session(self, client)
        if not self.sessions:
            self.workers.warm_up()  # the first symbolic derivation should not wait for sympy's import
        t0 = time.perf_counter()
        # Not one message group (client.atomic()): viser 1.1's page then gets the whole tab in one
        # window while it is still starting and drops the 3D labels (every frame label was missing).
        # The labels are also sent again once the page reports it has loaded (Session.tab_shown);
        # test_app_browser.py checks that they are drawn.
        try:
            with session.lock:
                with self.lock:
                    self.sessions[client.client_id] = session
                    if client.client_id not in self.server.get_clients():
                        # It left while it waited for a build slot, and its departure found nothing
                        # to take out (viser unlists a client before it calls _on_disconnect).
                        del self.sessions[client.client_id]
                        session.close()
                        return
                robot, q = self.presenter_state.snapshot() if self.presenter_state else (self.initial_robot, None)
                with one_wake([client]):
                    session.set_follower(self.presenter_mode)
                    session.build_layout()
                    session.set_robot(robot)
                    if q is not None and len(q) == session.robot.n:
                        session.set_pose(q)
        except Exception as exc:  # noqa: BLE001
            session.report(exc, "building the tab")
            return
        t1 = time.perf_counter()
        for spec in VIEWS:
            if session.closed:  # the tab left (or reloaded) while it was being built
                return
            title = _lazy_tab(spec)
            if title is not None:  # made when its tab is first shown (Session.defer_view)
                with session.lock:
                    session.defer_view(load_view(spec).name, title, functools.partial(_build_view, session, spec))
                continue
            with one_wake([client]):
                _build_view(session, spec)
        for name in EXTRA_VIEWS:
            with one_wake([client]):
                _build_extra(session, name)
        if self.presenter_mode:
            session.status("Following the presenter. Enter the presenter token to drive.")
        session.ready = True
        if self.presenter_state is not None and session.follower:
            try:
                self.presenter_state.rejoin(session)  # the presenter's lesson, step, overlays, question
            except Exception as exc:  # noqa: BLE001
                session.report(exc, "following the presenter")
        # A tab is ~10^5 long-lived objects; with a class connected, one full (generation 2) garbage
        # collection scans them all and stops every thread for ~0.5 s (measured: the presenter's
        # 95th-percentile lag).  Frozen objects are skipped by the collector; a departure unfreezes.
        # Not once the tab has left: _on_disconnect (which takes it out under the lock first) has
        # already unfrozen, and a freeze now would keep that departed tab until the next departure.
        with self.lock:
            if self.sessions.get(client.client_id) is session:
                gc.freeze()
        self._trim_soon()
        if self.presenter_state is not None:
            self.presenter_state.wake()  # the presenter may have moved while this tab was being built
        if session.views.waiting or not session.robot_scene.labels_drawn:
            with self.lock:
                now = time.monotonic()
                if session.views.waiting:
                    self._tabs_due[session] = now + UNREPORTED_TABS_S
                if not session.robot_scene.labels_drawn:
                    self._frame_labels_due[session] = now + UNREPORTED_LABELS_S
            self._due_wake.set()
        log.info("tab %d ready in %.2f s (robot %.2f s, views %.2f s)", client.client_id,
                 time.perf_counter() - t0, t1 - t0, time.perf_counter() - t1)

    def _on_disconnect(self, client: "viser.ClientHandle") -> None:
        with self.lock:
            session = self.sessions.pop(client.client_id, None)
            for due in (self._tabs_due, self._frame_labels_due, self._labels_due, self._due):  # nothing keeps a departed tab
                due.pop(session, None)
        if session is not None:
            if self.presenter_state is not None:
                self.presenter_state.left(session)
            session.close()
            gc.unfreeze()  # the departed tab's cycles become collectable again (frozen at the next connect)
            if not self.sessions:
                # viser drops the connection's buffers after this callback: trim a moment later.
                timer = threading.Timer(2.0, _release_memory)
                timer.daemon = True
                timer.start()
            else:
                self._trim_soon()

    def _trim_soon(self) -> None:
        """Hand free heap pages back to the OS 2 s after the last tab came or went (one timer for a
        burst).  Sending a tab its scene needs megabytes of transient buffers (the UR5 meshes,
        serialized and compressed); glibc would keep them as the server's resident memory."""
        with self.lock:
            if self._trim_timer is not None:
                self._trim_timer.cancel()
            self._trim_timer = threading.Timer(2.0, _trim_heap)
            self._trim_timer.daemon = True
            self._trim_timer.start()

    # ------------------------------------------------------------------ throttled handlers
    def throttled_due(self, session: Session) -> None:
        """A tab moved within THROTTLE_S of its last throttled run: run them later, once."""
        with self.lock:
            self._due[session] = None
            wake = session.last_throttled + THROTTLE_S < self._refresher_wakes_at
        if wake:
            self._due_wake.set()

    def labels_due(self, session: Session) -> None:
        """The arm or the camera of ``session`` moved: lay its 3D labels out (``Session.layout_labels``,
        ~1.5 ms for the UR5) once both have been still for LABEL_SETTLE_S; not on every update of a
        drag, nor for every follower on every move of the presenter."""
        with self.lock:
            deadline = self._labels_due[session] = time.monotonic() + LABEL_SETTLE_S
            wake = deadline < self._refresher_wakes_at
        if wake:
            self._due_wake.set()

    def _throttle_loop(self) -> None:
        """The refresher thread: runs each waiting tab's throttled handlers THROTTLE_S after their
        last run, and lays out the labels of tabs that have been still (one thread for the whole
        class instead of a timer thread per slider move)."""
        while not self._stop.is_set():
            self._due_wake.wait(1.0)
            if self._stop.is_set() or server_stopped(self.server):
                return
            self._due_wake.clear()
            while (wait := self._refresh_due()) is not None:
                if wait > 0:
                    # until the nearest deadline, or sooner when new work comes (shutdown sets it too)
                    self._due_wake.wait(wait)
                    self._due_wake.clear()
                    if self._stop.is_set():
                        return

    def _refresh_due(self) -> float | None:
        """One pass of the refresher thread over the tabs that wait: returns the seconds until the
        next deadline, None when no tab waits.  A method of its own, so that the tabs it handled are
        not held by the thread's local variables while it waits (a departed tab's whole Session was
        kept until the next deadline, up to UNREPORTED_TABS_S)."""
        now = time.monotonic()
        with self.lock:
            self._refresher_wakes_at = -math.inf  # during the pass every new request wakes it again
            waiting = list(self._due)
            ready = [s for s in waiting if s.closed or now - s.last_throttled >= THROTTLE_S]
            for s in ready:
                del self._due[s]
            settled, labels_wait = self._labels_within_budget(now)
            estimated = len(settled) * self._label_cost_s
            unreported = _take_expired(self._tabs_due, now)
            unlabelled = _take_expired(self._frame_labels_due, now)
        with one_wake([s.client for s in ready + settled if not s.closed]):  # one wake of viser's loop for all
            for s in ready:
                if not s.closed:
                    s.run_throttled()
            spent = 0.0
            for s in settled:
                if not s.closed:
                    t0 = time.thread_time()
                    s.layout_labels()
                    cost = time.thread_time() - t0
                    spent += cost
                    self._label_cost_s += 0.1 * (cost - self._label_cost_s)
        if settled:
            with self.lock:  # what the layouts took, instead of the estimate taken before them
                self._label_budget_s += estimated - spent
        for s in unlabelled:
            if not s.closed:
                s.draw_waiting_labels()
        for s in unreported:
            if not s.closed and s.shown_tab is None:
                s.make_every_tab()
        with self.lock:
            deadlines = [s.last_throttled + THROTTLE_S for s in self._due] \
                + [max(deadline, labels_wait) for deadline in self._labels_due.values()] + list(self._tabs_due.values()) \
                + list(self._frame_labels_due.values())
            # Requests due before this wake it (throttled_due, labels_due); later ones only wait in line:
            # with 120 tabs moving, a pass over every waiting tab on each of their moves was 5 % of the CPU.
            self._refresher_wakes_at = min(deadlines, default=math.inf)
        return None if not deadlines else self._refresher_wakes_at - time.monotonic()

    def _labels_within_budget(self, now: float) -> tuple[list, float]:
        """(the tabs whose labels are laid out in this pass, taken out of ``_labels_due``: those still
        for LABEL_SETTLE_S, longest waiting first, as far as the budget goes; when the others that
        are due may go).  Called with ``self.lock`` held."""
        self._label_budget_s = min(LABEL_BURST_S, self._label_budget_s + (now - self._label_budget_at) * LABEL_SHARE)
        self._label_budget_at = now
        due = sorted(((deadline, s) for s, deadline in self._labels_due.items() if s.closed or deadline <= now),
                     key=lambda item: item[0])
        taken = []
        for _deadline, s in due:
            if not s.closed:
                if self._label_budget_s <= 0.0:
                    break
                self._label_budget_s -= self._label_cost_s
                taken.append(s)
            del self._labels_due[s]
        refilled = now + max(0.0, self._label_cost_s - self._label_budget_s) / LABEL_SHARE
        return taken, refilled

    # ------------------------------------------------------------------ presenter
    def try_presenter(self, session: Session, text: str, *, submitted: bool = False):
        """Called when a tab edits "Presenter token" (``submitted``: the tab pressed an explicit
        submit button; every text then counts as a try).  Rate limited by :attr:`gate`.  Returns the
        :class:`app.token.Attempt` (None when the text was not tried: empty, or too short while typing)."""
        if self.presenter_state is None or not text:
            return None
        from .token import MIN_LENGTH  # noqa: PLC0415

        if not submitted and len(text.strip()) < MIN_LENGTH:
            # A text field sends every keystroke: a text shorter than any token cannot match and
            # is not counted as a wrong try while the person is still typing.
            return None
        attempt = self.gate.check(session.client.client_id, text)  # rate limited, constant time (app.token)
        if not attempt.accepted:
            session.status(attempt.message)
            return attempt
        self.presenter_state.take_over(session)
        return attempt

    def pose_changed(self, session: Session, pose: Pose) -> None:
        """``session`` moved to ``pose`` (its :class:`~app.session.Pose`, computed once)."""
        if self.presenter_state is not None:
            self.presenter_state.pose_changed(session, pose)

    def robot_changed(self, session: Session) -> None:
        if self.presenter_state is not None:
            self.presenter_state.robot_changed(session)


def _take_expired(deadlines: dict, now: float) -> list:
    """Remove and return the sessions of ``deadlines`` (session -> ``time.monotonic()`` deadline)
    that are due by ``now`` or have closed."""
    expired = [s for s, deadline in deadlines.items() if s.closed or deadline <= now]
    for s in expired:
        del deadlines[s]
    return expired


def _release_memory() -> None:
    """Collect the departed tabs (unfrozen) and hand the heap's free pages back to the OS (glibc
    keeps them otherwise).  What Python's own allocator keeps in partly used arenas stays, and is
    reused by the next class (tests/test_load.py)."""
    gc.unfreeze()
    gc.collect()
    _trim_heap()


MMAP_THRESHOLD = 128 * 1024
"""Allocations from this size on get their own pages from the OS (glibc ``M_MMAP_THRESHOLD``)."""


def _fix_mmap_threshold() -> bool:
    """Keep glibc's mmap threshold at :data:`MMAP_THRESHOLD` (its default) instead of letting it
    grow.  glibc raises the threshold each time a large mmapped block is freed (up to 32 MB); a tab's
    connection frees many (the UR5 meshes, serialized and compressed for the new tab, and viser's
    copies of them), so afterwards such buffers came from the heap and left it fragmented: ~0.5 MB
    more resident memory per connected tab (benchmarks/bench_classroom.py).  Setting it explicitly
    turns the adjustment off.  Returns False where there is no glibc (nothing changed)."""
    import ctypes  # noqa: PLC0415

    try:
        return bool(ctypes.CDLL("libc.so.6").mallopt(-3, MMAP_THRESHOLD))  # M_MMAP_THRESHOLD
    except (OSError, AttributeError):
        return False


def _trim_heap() -> None:
    """``malloc_trim(0)``: return the free pages of every glibc arena to the OS (a few ms)."""
    import ctypes  # noqa: PLC0415

    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc (macOS, musl): nothing to do
        pass


def _lazy_tab(spec: str) -> str | None:
    """The notebook tab that holds the whole UI of view ``spec`` when it is made on first show
    (``View.lazy_tab``), else None (also when the module does not import: ``_build_view`` says why)."""
    try:
        return getattr(load_view(spec), "lazy_tab", None)
    except Exception:  # noqa: BLE001
        return None


def _build_view(session: Session, spec: str) -> None:
    """Build one view (``"module:Class"``) of a tab; a failure shows in a notebook tab of its own."""
    t0 = time.perf_counter()
    try:
        view = load_view(spec)(session)
        session.views[view.name] = view
        log.debug("view %s built in %.3f s", spec, time.perf_counter() - t0)
    except Exception as exc:  # noqa: BLE001
        log.error("%s failed:\n%s", spec, traceback.format_exc())
        _error_tab(session, spec.rsplit(":", 1)[-1].replace("View", ""), exc)


def _build_extra(session: Session, module_name: str) -> None:
    """Call ``build(session)`` of an optional view module; a failure shows in its own tab."""
    try:
        if importlib.util.find_spec(module_name) is None:
            return
    except (ImportError, ValueError):
        return
    try:
        module = importlib.import_module(module_name)
        build = getattr(module, "build", None)
        if build is None:
            return
        build(session)
    except Exception as exc:  # noqa: BLE001
        log.error("%s.build failed:\n%s", module_name, traceback.format_exc())
        _error_tab(session, module_name.rsplit(".", 1)[-1].replace("_view", "").title(), exc)


def _error_tab(session: Session, title: str, exc: BaseException) -> None:
    try:
        with session.notebook_tab(title):
            session.gui.add_markdown(f"**This panel failed to load:** `{type(exc).__name__}: {exc}`  \n"
                                     "The rest of the app works; the details are in the terminal.")
    except Exception:  # noqa: BLE001
        log.exception("could not show the error tab")


# ---------------------------------------------------------------------- start-up
def check_port(host: str, port: int) -> None:
    """Raise PortInUse when ``host:port`` cannot be bound (viser itself would silently take the next port)."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise PortInUse(f"cannot resolve host {host!r}: {exc.strerror}") from None
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(addr)
        except OSError:
            raise PortInUse(f"port {port} on {host} is already in use (is the app already running? "
                            f"try --port {port + 1})") from None


def start(host: str = "127.0.0.1", port: int = 8080, robot: str = "ur5", *, presenter: bool = False,
          verbose: bool = False, course: "Course | None" = None, token: str | None = None) -> App:
    """Start the viser server and wire the sessions; returns the running App (``app.server.stop()``).

    ``robot``: a name ``robots.load`` knows (built-in, or registered: a course robot).  ``course``:
    a loaded :class:`lessons.course.Course` (its folder is watched from now on; its robots are
    known).  ``token``: the presenter token (default: a new random one, see :mod:`app.token`)."""
    import viser  # noqa: PLC0415

    from .scene import camera_pose  # noqa: PLC0415

    if robot not in robots.names():
        raise ValueError(f"unknown robot {robot!r}; choose one of: {', '.join(robots.names())}")
    robots.load(robot)
    check_port(host, port)
    _fix_mmap_threshold()
    server = viser.ViserServer(host=host, port=port, verbose=verbose)
    if port != 0 and server.get_port() != port:
        server.stop()
        raise PortInUse(f"port {port} on {host} is already in use (try --port {port + 1})")
    server.gui.configure_theme(dark_mode=False, show_logo=False)
    server.scene.set_up_direction("+z")
    server.scene.add_grid("/grid", width=4.0, height=4.0, cell_size=0.1, section_size=0.5, position=(0.0, 0.0, 0.0))
    position, look_at = camera_pose(robots.load(robot))
    server.initial_camera.position = position
    server.initial_camera.look_at = look_at
    server.initial_camera.up = (0.0, 0.0, 1.0)
    self_test(server)
    if presenter:
        from .token import new_token, validate_token  # noqa: PLC0415

        token = validate_token(token) if token is not None else new_token()
    else:
        token = None
    app = App(server, robot, token, course=course)
    app.attach()
    if course is not None:
        course.watch()
    app.warm_up = threading.Thread(target=_warm_up, args=(robots.load(robot), course is not None, app._stop),
                                   name="app-warm-up", daemon=True)
    app.warm_up.start()
    return app


def _warm_up(arm: robots.Robot, with_course: bool, stop: threading.Event) -> None:
    """Load the first robot's meshes, the view modules, the sympy printing and (without a course folder,
    which loads its own) the built-in lessons, and measure the simulator's speed, in the background after start-up,
    so the first tabs do not wait for them (seconds on a busy machine) nor compute them each.

    It checks ``stop`` between steps, and ``App.shutdown`` waits for it: a thread still importing an
    extension module while the interpreter exits can abort the process (seen: a nanobind module's
    "Critical nanobind error" and exit code -6 on a Ctrl-C right after start-up)."""
    from .scene import mesh_arrays  # noqa: PLC0415

    def lessons():
        from .views.lessons import builtin_content  # noqa: PLC0415

        builtin_content()  # the lessons and exercises, parsed and checked once for every tab

    def math_printing():
        from . import mathview  # noqa: PLC0415

        mathview.dh_table_html(arm)

    def simulator_speed():
        from .views.trajectory import measured_realtime_factor  # noqa: PLC0415

        measured_realtime_factor(arm)  # while the machine is quiet, before the class connects

    def view_modules():
        for spec in VIEWS:  # the Derivation view's module derives the three 2R drives (~1 s of CPU)
            if stop.is_set():
                return
            try:
                load_view(spec)
            except Exception:  # noqa: BLE001 - the tab shows the failure in a tab of its own
                log.debug("view %s does not import", spec, exc_info=True)

    steps = [lambda: mesh_arrays(arm), view_modules, math_printing] + ([] if with_course else [lessons]) \
        + [simulator_speed]
    try:
        for step in steps:
            if stop.is_set():
                return
            step()
    except Exception:  # noqa: BLE001 - the tab will report it when it needs them
        log.debug("warm-up failed", exc_info=True)
