"""One browser tab: its robot, pose, GUI and scene handles, and the API the other views use.

Session API (for ``app/lesson_view.py`` and ``app/dynamics_view.py``, which define
``build(session)`` and are called once per tab):

``session.robot`` / ``session.q``
    The current :class:`robots.Robot` and its joint values, ``(n,)`` float, radians / metres.
``session.set_robot(name)``
    Switch robot: a name from ``robots.names()`` or a ``Robot`` (e.g. from ``robots.load_file``).
    The scene tree and widgets of each robot are built once per tab, then shown/hidden.
``session.set_pose(q)``
    Radians / metres; clipped to the joint limits; updates the sliders, the scene and the readouts.
``session.set_overlays(frames=None, labels=None, meshes=None, dh_row=False)``
    Show/hide the DH frame axes, the "{i}" labels, the meshes; ``dh_row=i`` (1..N) draws d_i and
    a_i of row i, ``dh_row=None`` hides them.  Arguments left out keep their state.  The View tab's
    checkboxes follow.
``session.highlight_links(indices, color)`` / ``session.clear_highlight()``
    Colour the bodies attached to DH frames ``indices`` (0 = base .. N); RGB 0-255.
``session.status(text)``
    The status line under the robot selector (plain text).
``session.gui`` / ``session.scene`` / ``session.client``
    The tab's own viser GUI, scene and client handle.
``session.add_tab(title, icon=None)``
    A new tab in the tab group, returned as a viser tab handle: ``with tab: session.gui.add_...``.
``session.run_in_background(fn, *, on_done, timeout_s=60.0, progress_text=None, on_error=None, waits=False)``
    Run ``fn()`` on the app's thread pool; ``on_done(result)`` is called with the result (in the
    worker thread, guarded: exceptions go to the status line and the terminal).  A tab that has
    disconnected receives nothing.  Returns a ``concurrent.futures.Future``.
``session.run_in_worker(fn, *args, on_done, timeout_s=60.0, progress_text=None, on_error=None)``
    The same for symbolic work: ``fn(*args)`` runs in one of the app's worker processes
    (:mod:`robots.workers`; ``fn`` module-level, arguments and result picklable), so sympy never
    holds this process's GIL while other tabs move their arms.  At the time limit, or when the tab
    disconnects, the worker is killed (nothing keeps running); ``on_error`` then gets a
    ``TimeoutError``.  ``progress_text`` shows in the status line with the seconds elapsed.
``session.call_worker(fn, *args, timeout_s, progress_text=None)``
    Blocking form, for a ``run_in_background(..., waits=True)`` job that mixes worker results with
    cheap local work.
    An exception raised by ``fn`` comes back as ``robots.workers.WorkerFailed`` unless its class
    name is one of ``dyn_model.InputError``/``ValueError`` (re-raised as that class, message kept).
``session.guard(fn)``
    Wrap your own viser callbacks with it: an exception goes to the status line and the terminal
    log (with its traceback), never to the browser.
``session.on_pose(fn)`` / ``session.on_robot(fn)``
    Register ``fn(session)``, called after every pose / robot change (keep it cheap: it runs in the
    slider callback; use ``run_in_background`` for heavy work).

Presenter mode: a follower tab is driven by ``Session.follow(shared)`` on the app's one broadcaster
thread (``app/server.py``).  A :class:`SharedPose` holds what is the same for every follower (the
kinematics, the frame quaternions, the slider values, the readout, the matrix HTML), computed once
per presenter pose; ``follow`` only assigns what changed for its tab.  A follower's ``on_pose``
callbacks run at most every ``MATRIX_INTERVAL_S`` (and once at the final pose), with the matrices.

Threading: viser runs callbacks on a thread pool; every state change takes ``session.lock``
(re-entrant), so the API above may be called from any thread.
"""

from __future__ import annotations

import logging
import math
import random
import threading
import time
import traceback
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

import robots
from robots.ik import solve_ik

from . import mathview
from .scene import RobotScene, build_robot_scene, frame_camera, quat_wxyz, set_node_pose

if TYPE_CHECKING:  # pragma: no cover
    import viser

    from .panels import RobotPanels, SharedPanels
    from .server import App

__all__ = ["Session", "SharedPose", "singular_highlight", "format_readout"]

log = logging.getLogger("app")

HIGHLIGHT = (235, 40, 40)
MATRIX_INTERVAL_S = 0.12
"""The numeric matrices are re-rendered at most this often while a slider moves (plus once after)."""


@dataclass(frozen=True, eq=False)
class SharedPose:
    """One presenter pose, prepared once for every follower (``SharedPose.compute``)."""

    arm: robots.Robot
    q: np.ndarray
    """(n,) float, radians / metres (already clipped to the limits)."""
    kin: "robots.Kinematics"
    frames: tuple
    """Per DH frame i = 1..N: (12 floats of T_0^i's top rows, wxyz, position)."""
    sliders: tuple[float, ...]
    """The joint values as the sliders show them (degrees / metres)."""
    readout: str
    near: tuple[str, ...]
    """Kinds of the singularity factors that are near (the highlight)."""
    _matrices: dict = field(default_factory=dict)
    """Selected DH row -> {"A"|"T"|"J": HTML}, filled on first use."""

    @classmethod
    def compute(cls, arm: robots.Robot, q) -> "SharedPose":
        q = np.clip(np.array([float(x) for x in q]), *_limits(arm))
        kin = robots.kinematics(arm, q)
        T = kin.frames.tolist()
        frames = []
        for Ti in T[1:]:
            key = (Ti[0][0], Ti[0][1], Ti[0][2], Ti[0][3], Ti[1][0], Ti[1][1], Ti[1][2], Ti[1][3],
                   Ti[2][0], Ti[2][1], Ti[2][2], Ti[2][3])
            frames.append((key, quat_wxyz(Ti), (key[3], key[7], key[11])))
        readings = robots.singularities(arm, q) if arm.singularities else []
        return cls(arm, q, kin, tuple(frames), tuple(_to_display(arm, k, q[k]) for k in range(arm.n)),
                   format_readout(arm, kin, readings), tuple(r.factor.kind for r in readings if r.near))

    def matrix_texts(self, row: int) -> dict[str, str]:
        texts = self._matrices.get(row)
        if texts is None:
            texts = self._matrices[row] = _matrix_texts(self.arm, self.kin, row)
        return texts


@dataclass
class RobotView:
    """Everything one robot has in one tab: its scene tree and its GUI widgets."""

    arm: robots.Robot
    scene: RobotScene
    panels: "RobotPanels"
    q: np.ndarray


@dataclass(eq=False)
class Session:
    """Per-tab state: handles and the current robot/pose (see the module docstring for the API)."""

    app: "App"
    client: "viser.ClientHandle"
    lock: threading.RLock = field(default_factory=threading.RLock)
    views: dict[str, RobotView] = field(default_factory=dict)
    view: RobotView | None = None
    shared: "SharedPanels | None" = None
    closed: bool = False
    ready: bool = False
    """True once the tab is fully built (robot, panels and the optional views)."""
    follower: bool = False
    """In presenter mode: this tab follows the presenter (its controls are disabled)."""
    _syncing: bool = False
    _dragging: bool = False
    _manual_highlight: dict[int, tuple[int, int, int]] = field(default_factory=dict)
    _auto_highlight: tuple = ()
    _last_readout: str = ""
    _matrix_cache: dict[str, str] = field(default_factory=dict)
    _last_matrix_time: float = 0.0
    _pose_callbacks: list[Callable] = field(default_factory=list)
    _robot_callbacks: list[Callable] = field(default_factory=list)
    _futures: set[Future] = field(default_factory=set)
    _followed: SharedPose | None = None
    """The shared pose this follower's scene, sliders and readout show (None: re-apply)."""
    _followed_slow: SharedPose | None = None
    """The shared pose its matrices and on_pose callbacks were last run for."""

    # ------------------------------------------------------------------ handles
    @property
    def gui(self):
        return self.client.gui

    @property
    def scene(self):
        return self.client.scene

    @property
    def robot(self) -> robots.Robot:
        assert self.view is not None, "session not built yet"
        return self.view.arm

    @property
    def q(self) -> np.ndarray:
        assert self.view is not None, "session not built yet"
        return self.view.q.copy()

    # ------------------------------------------------------------------ public API
    def set_robot(self, name: "str | robots.Robot") -> None:
        """Show robot ``name`` (one of robots.names(), or a Robot from ``robots.load_file``); its
        scene tree and widgets are built on first use, then shown/hidden."""
        from . import panels  # noqa: PLC0415  (circular at import time)

        arm = name if isinstance(name, robots.Robot) else robots.load(name)
        name = arm.name
        with self.lock:
            if self.view is not None and self.view.arm is arm:
                return
            if name in self.views and self.views[name].arm is not arm:  # a reloaded file: rebuild
                self._drop_view(name)
            if name not in self.views:
                prefix = "/robots/" + "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)
                with self.client.atomic():
                    rscene = build_robot_scene(self.scene, arm, prefix)
                    view = RobotView(arm, rscene, None, np.array(arm.home, dtype=float))  # type: ignore[arg-type]
                    view.panels = panels.build_robot_panels(self, view)
                self.views[name] = view
                rscene.target.on_update(self._guard(self._on_target_event))
            new = self.views[name]
            old = self.view
            with self.client.atomic():
                if old is not None:
                    old.scene.root.visible = False
                    old.scene.target.visible = False
                    panels.show_robot_panels(old.panels, False)
                self.view = new
                new.scene.root.visible = True
                panels.show_robot_panels(new.panels, True)
                if self.shared is not None:
                    self._syncing = True
                    try:
                        if name not in self.shared.robot.options:
                            self.shared.robot.options = (*self.shared.robot.options, name)
                        self.shared.robot.value = name
                    finally:
                        self._syncing = False
                    self._apply_overlay_widgets()
                self._matrix_cache.clear()
                self._followed = self._followed_slow = None
                self._last_readout = ""
                self._auto_highlight = ()
                self._manual_highlight.clear()
                new.scene.clear_highlight()
                self._update(new.q, matrices=True)
            self._set_follower_controls()
            if self.shared is not None:
                new.scene.target.visible = bool(self.shared.ik.value) and not self.follower
            if old is not None:
                frame_camera(self.client, arm)
                if not self.follower:  # a status about the previous robot would now be wrong
                    self.status(f"Showing {arm.title} ({arm.n} joints).")
        self._notify(self._robot_callbacks)
        self.app.robot_changed(self, name)

    def set_pose(self, q: Sequence[float], *, move_target: bool = True) -> None:
        """Set the joints (radians / metres, clipped to limits); sliders, scene, readouts follow."""
        with self.lock:
            view = self._need_view()
            q = np.clip(np.array([float(x) for x in q]), *_limits(view.arm))
            if q.shape != (view.arm.n,):
                raise ValueError(f"{view.arm.name}: expected {view.arm.n} joint values, got {q.shape}")
            self._set_sliders(q)
            self._update(q, move_target=move_target)

    def follow(self, shared: SharedPose, *, slow: bool = False) -> None:
        """Presenter mode: show the presenter's pose (computed once for all followers, see
        :class:`SharedPose`); only what changed is sent, in one atomic message group.  ``slow``: also
        the numeric matrices and the ``on_pose`` callbacks (the broadcaster throttles these)."""
        with self.lock:
            view = self.view
            if self.closed or view is None or view.arm is not shared.arm:
                return
            moved = self._followed is not shared
            slow = slow and self._followed_slow is not shared
            if not moved and not slow:
                return
            with self.client.atomic():
                if moved:
                    self._followed = shared
                    view.q = shared.q
                    sc = view.scene
                    sent = sc._sent
                    for i, (key, wxyz, position) in enumerate(shared.frames, start=1):
                        if sent[i] != key:
                            sent[i] = key
                            set_node_pose(sc.frames[i], wxyz, position)
                    self._syncing = True
                    try:
                        for s, value in zip(view.panels.sliders, shared.sliders):
                            s.value = value
                    finally:
                        self._syncing = False
                    if shared.readout != self._last_readout:
                        self._last_readout = shared.readout
                        view.panels.readout.content = shared.readout
                    if shared.near != self._auto_highlight:
                        self._auto_highlight = shared.near
                        self._repaint_highlight()
                if slow:
                    self._followed_slow = shared
                    self._last_matrix_time = time.monotonic()
                    self._set_matrix_texts(shared.matrix_texts(view.panels.selected_row()))
            if slow:
                self._notify(self._pose_callbacks)

    def set_overlays(self, *, frames: bool | None = None, labels: bool | None = None,
                     meshes: bool | None = None, dh_row: int | None | bool = False) -> None:
        with self.lock:
            view = self._need_view()
            if dh_row not in (False, None) and not 1 <= int(dh_row) <= len(view.arm.dh):
                raise ValueError(f"{view.arm.name}: dh_row must be 1..{len(view.arm.dh)} or None")
            view.scene.set_overlays(frames=frames, labels=labels, meshes=meshes, dh_row=dh_row)
            self._apply_overlay_widgets()

    def highlight_links(self, indices: Sequence[int], color: tuple[int, int, int] = HIGHLIGHT) -> None:
        with self.lock:
            view = self._need_view()
            for i in indices:
                if not 0 <= int(i) <= len(view.arm.dh):
                    raise ValueError(f"{view.arm.name}: no link {i} (0..{len(view.arm.dh)})")
                self._manual_highlight[int(i)] = tuple(int(c) for c in color)  # type: ignore[assignment]
            self._repaint_highlight()

    def clear_highlight(self) -> None:
        with self.lock:
            self._manual_highlight.clear()
            self._repaint_highlight()

    def status(self, text: str) -> None:
        from .panels import status_html  # noqa: PLC0415  (panels imports this module)

        if self.shared is not None and not self.closed:
            self.shared.status.content = status_html(text)

    def add_tab(self, title: str, icon: Any = None):
        assert self.shared is not None
        return self.shared.tabs.add_tab(title, icon)

    def guard(self, fn: Callable) -> Callable:
        """Wrap a callback for viser: exceptions go to the status line and the terminal log."""
        return self._guard(fn)

    def on_pose(self, fn: Callable[["Session"], None]) -> None:
        self._pose_callbacks.append(fn)

    def on_robot(self, fn: Callable[["Session"], None]) -> None:
        self._robot_callbacks.append(fn)

    def run_in_background(self, fn: Callable[[], Any], *, on_done: Callable[[Any], None],
                          timeout_s: float = 60.0, progress_text: str | None = None,
                          on_error: Callable[[BaseException], None] | None = None, waits: bool = False) -> Future:
        """See the module docstring.  A timeout stops waiting (the thread itself cannot be killed).
        ``waits``: ``fn`` mostly waits for worker processes (``call_worker``): run it on the app's
        waiting threads, so it does not hold one of the few threads for local work."""
        if progress_text:
            self.status(progress_text)
        state = {"finished": False}
        lock = threading.Lock()

        def finish(deliver: Callable[[], None]) -> None:
            with lock:
                if state["finished"]:
                    return
                state["finished"] = True
            if self.closed:
                return
            try:
                deliver()
            except Exception as exc:  # noqa: BLE001
                self._report(exc, "background result")

        def fail(exc: BaseException, what: str) -> None:
            if on_error is not None:
                on_error(exc)
            else:
                self.status(f"{what}: {exc}")

        def done(fut: Future) -> None:
            timer.cancel()
            self._futures.discard(fut)
            if fut.cancelled():
                return
            exc = fut.exception()
            if exc is not None:
                if self.closed or type(exc).__name__ == "WorkerCancelled":
                    # the tab left, or the server is stopping (its worker was stopped): nothing wrong
                    log.debug("background task of a closed tab ended: %r", exc)
                elif isinstance(exc, TimeoutError):
                    log.warning("background task stopped: %s", exc)
                    finish(lambda: fail(exc, "Timed out"))
                else:
                    log.error("background task failed:\n%s", "".join(traceback.format_exception(exc)))
                    finish(lambda: fail(exc, "Failed"))
            else:
                result = fut.result()
                finish(lambda: (on_done(result), self.status("Ready.") if progress_text else None))

        timer = threading.Timer(timeout_s, lambda: finish(
            lambda: fail(TimeoutError(f"gave up after {timeout_s:g} s"), "Timed out")))
        timer.daemon = True
        fut = (self.app.waiters if waits else self.app.executor).submit(self._if_open(fn))
        self._futures.add(fut)
        timer.start()
        fut.add_done_callback(done)
        return fut

    def call_worker(self, fn: Callable, *args: Any, timeout_s: float, progress_text: str | None = None) -> Any:
        """See the module docstring (blocking; call it from a background job, never a callback)."""
        from robots.workers import WorkerFailed, WorkerTimeout  # noqa: PLC0415

        from .dyn_model import InputError  # noqa: PLC0415  (raised in the worker, its message is for the user)

        t0 = time.monotonic()
        shown = [0]

        def cancelled() -> bool:
            if progress_text and not self.closed:
                elapsed = int(time.monotonic() - t0)
                if elapsed > shown[0]:
                    shown[0] = elapsed
                    self.status(f"{progress_text} {elapsed} s (limit {timeout_s:g} s)")
            return self.closed

        try:
            return self.app.workers.call(fn, *args, timeout_s=timeout_s, cancelled=cancelled)
        except WorkerTimeout:
            raise TimeoutError(f"stopped after the time limit of {timeout_s:g} s") from None
        except WorkerFailed as exc:
            for cls in (InputError, ValueError):
                if exc.remote_type == cls.__name__:
                    raise cls(str(exc)) from None
            raise

    def run_in_worker(self, fn: Callable, *args: Any, on_done: Callable[[Any], None], timeout_s: float = 60.0,
                      progress_text: str | None = None,
                      on_error: Callable[[BaseException], None] | None = None) -> Future:
        """See the module docstring."""
        return self.run_in_background(
            lambda: self.call_worker(fn, *args, timeout_s=timeout_s, progress_text=progress_text),
            on_done=on_done, on_error=on_error, progress_text=progress_text, waits=True,
            timeout_s=timeout_s + 15.0)  # the worker's own limit comes first; this only guards the wait

    # ------------------------------------------------------------------ internals
    def _drop_view(self, name: str) -> None:
        view = self.views.pop(name)
        if view is self.view:
            self.view = None
        view.scene.root.remove()
        view.scene.target.remove()
        for h in view.panels.all:
            h.remove()

    def close(self) -> None:
        """The tab went away: drop pending work and stop timers."""
        self.closed = True
        for fut in list(self._futures):
            fut.cancel()

    def _if_open(self, fn: Callable[[], Any]) -> Callable[[], Any]:
        """``fn`` as a job of this tab: skipped once the tab closed, and any worker-process call made
        inside it (even deep down, e.g. the answer checker's) is stopped when the tab closes."""
        from robots.workers import cancelled_when  # noqa: PLC0415

        def run():
            if self.closed:
                return None
            with cancelled_when(lambda: self.closed):
                return fn()
        return run

    def _need_view(self) -> RobotView:
        if self.view is None:
            raise RuntimeError("session not built yet")
        return self.view

    def _guard(self, fn: Callable) -> Callable:
        """Wrap a viser callback: an exception goes to the status line and the terminal, never the browser."""
        def wrapper(*args, **kwargs):
            try:
                return fn(*args, **kwargs)
            except Exception as exc:  # noqa: BLE001
                self._report(exc, getattr(fn, "__name__", "callback"))
        wrapper.__name__ = getattr(fn, "__name__", "callback")
        return wrapper

    def _report(self, exc: BaseException, where: str) -> None:
        log.error("error in %s:\n%s", where, "".join(traceback.format_exception(exc)))
        try:
            self.status(f"Error: {exc}")
        except Exception:  # noqa: BLE001
            pass

    def _notify(self, callbacks: list[Callable]) -> None:
        for fn in callbacks:
            try:
                fn(self)
            except Exception as exc:  # noqa: BLE001
                self._report(exc, getattr(fn, "__name__", "view callback"))

    def _set_sliders(self, q: np.ndarray) -> None:
        view = self._need_view()
        self._syncing = True
        try:
            for k, s in enumerate(view.panels.sliders):
                s.value = _to_display(view.arm, k, q[k])
        finally:
            self._syncing = False

    def _update(self, q: np.ndarray, *, move_target: bool = True, matrices: bool = False) -> None:
        """The per-update path: kinematics, N frame poses, target, readout; matrices throttled."""
        view = self._need_view()
        view.q = q
        self._followed = self._followed_slow = None
        arm = view.arm
        kin = robots.kinematics(arm, q)
        frames = kin.frames.tolist()
        with self.client.atomic():
            view.scene.set_frames(frames)
            if move_target and not self._dragging:
                view.scene.set_target(frames[-1])
            readings = robots.singularities(arm, q) if arm.singularities else []
            text = format_readout(arm, kin, readings)
            if text != self._last_readout:
                self._last_readout = text
                view.panels.readout.content = text
            near = tuple(r.factor.kind for r in readings if r.near)
            if near != self._auto_highlight:
                self._auto_highlight = near
                self._repaint_highlight()
            if matrices:
                self._update_matrices(kin)
            else:
                self._schedule_matrices()
        self._notify(self._pose_callbacks)
        self.app.pose_changed(self, q)

    def _schedule_matrices(self) -> None:
        """Render the numeric matrices now if the last render is MATRIX_INTERVAL_S old, else ask the
        app's one refresher thread to render them when it is (no thread or timer per update)."""
        if time.monotonic() - self._last_matrix_time >= MATRIX_INTERVAL_S:
            self._update_matrices(None)
        else:
            self.app.matrices_due(self)

    def refresh_matrices(self) -> None:
        """The refresher's call: render the matrices at the current pose (guarded; no-op once closed)."""
        with self.lock:
            if not self.closed and self.view is not None:
                self._guard(self._update_matrices)(None)

    def _update_matrices(self, kin) -> None:
        """Numeric A_i, T_0^N and J at the current pose; a handle is re-sent only if its text changed."""
        view = self._need_view()
        self._last_matrix_time = time.monotonic()
        if kin is None:
            kin = robots.kinematics(view.arm, view.q)
        self._set_matrix_texts(_matrix_texts(view.arm, kin, view.panels.selected_row()))

    def _set_matrix_texts(self, texts: dict[str, str]) -> None:
        """Assign the numeric matrix HTML; a handle is re-sent only if its text changed."""
        p = self._need_view().panels
        for key, handle in (("A", p.numeric_A), ("T", p.numeric_T), ("J", p.numeric_J)):
            text = texts[key]
            if self._matrix_cache.get(key) != text:
                self._matrix_cache[key] = text
                handle.content = text

    def _repaint_highlight(self) -> None:
        view = self._need_view()
        sc = view.scene
        sc.clear_highlight()
        by_color: dict[tuple, list[int]] = {}
        for i, c in self._manual_highlight.items():
            by_color.setdefault(c, []).append(i)
        lines: set[int] = set()
        for kind in self._auto_highlight:
            links, axes = singular_highlight(view.arm, kind)
            by_color.setdefault(HIGHLIGHT, []).extend(links)
            lines.update(axes)
        for c, links in by_color.items():
            sc.highlight(links, c)
        sc.show_z_lines(lines)

    def _apply_overlay_widgets(self) -> None:
        """Make the View tab's checkboxes show the scene's state."""
        if self.shared is None or self.view is None:
            return
        sc = self.view.scene
        self._syncing = True
        try:
            self.shared.show_frames.value = sc.frame_visible
            self.shared.show_labels.value = sc.label_visible
            self.shared.show_meshes.value = sc.mesh_visible
            row = next((i for i, g in enumerate(sc.dh_overlays, start=1) if g[0].visible), None)
            self.view.panels.dh_row.value = "none" if row is None else f"row {row}"
        finally:
            self._syncing = False

    def _set_follower_controls(self) -> None:
        """In presenter mode, a follower's joint controls are disabled (it shows the shared pose)."""
        if self.view is None or self.shared is None:
            return
        off = self.follower
        for s in self.view.panels.sliders:
            s.disabled = off
        for b in (self.shared.home, self.shared.zero, self.shared.random, self.shared.robot, self.shared.ik):
            b.disabled = off
        for b in self.view.panels.jump_buttons:
            b.disabled = off
        if off:
            self.view.scene.target.visible = False

    # ------------------------------------------------------------------ callbacks (wired in panels.py)
    def on_slider(self, k: int, value: float) -> None:
        if self._syncing or self.follower:
            return
        with self.lock:
            view = self._need_view()
            # viser runs each update callback on a thread pool, so an older move can reach this
            # lock after a newer one: apply the slider's latest value, never the stale argument.
            value = view.panels.sliders[k].value
            q = view.q.copy()
            q[k] = _from_display(view.arm, k, value)
            self._update(q)

    def on_button(self, which: str) -> None:
        if self.follower:
            return
        arm = self.robot
        if which == "home":
            self.set_pose(arm.home)
        elif which == "zero":
            self.set_pose(np.zeros(arm.n))
        elif which == "random":
            lo, hi = _limits(arm)
            rng = random.Random()
            self.set_pose([rng.uniform(max(a, -math.pi), min(b, math.pi)) for a, b in zip(lo, hi)])
        self.status("Ready.")

    def on_jump(self, factor: robots.SingularityFactor) -> None:
        if self.follower:
            return
        self.set_pose(factor.at)
        self.status(f"Jumped to a {factor.kind} singularity: {factor.description}")

    def on_overlay_widget(self) -> None:
        if self._syncing or self.shared is None or self.view is None:
            return
        choice = self.view.panels.dh_row.value
        row = None if choice == "none" else int(choice.split()[-1])
        with self.lock:
            self.view.scene.set_overlays(frames=self.shared.show_frames.value, labels=self.shared.show_labels.value,
                                         meshes=self.shared.show_meshes.value, dh_row=row)

    def on_ik_toggle(self, on: bool) -> None:
        if self._syncing:
            return
        with self.lock:
            view = self._need_view()
            view.scene.target.visible = bool(on) and not self.follower
            if on:
                view.scene.set_target(robots.fk(view.arm, view.q)[-1])
                self.status("Drag the gizmo at the tool: numeric IK (damped least squares) moves the joints.")

    def _on_target_event(self, event) -> None:
        """viser drag phases: "start", "update", "end"; IK runs on every one of them."""
        phase = getattr(event, "phase", "update")
        if phase == "start":
            self._dragging = True
        self._on_target_update(event)
        if phase == "end":
            with self.lock:
                self._dragging = False
                view = self._need_view()
                view.scene.set_target(robots.fk(view.arm, view.q)[-1])

    def _on_target_update(self, event) -> None:
        if self._syncing or self.follower:
            return
        with self.lock:
            view = self._need_view()
            handle = event.target
            T = np.eye(4)
            T[:3, :3] = _quat_to_matrix(handle.wxyz)
            T[:3, 3] = handle.position
            res = solve_ik(view.arm, view.q, T, max_iterations=30)
            self.set_pose(res.q, move_target=False)
            if not res.converged:
                self.status(f"IK: the target is out of reach or singular here (residual {res.error:.3g}); "
                            "showing the closest pose found.")


# ---------------------------------------------------------------------- pure helpers (unit-tested)
def format_readout(arm: robots.Robot, kin, readings) -> str:
    """HTML of the det J / manipulability readout with the singularity warning."""
    unit = mathview.det_unit(arm)
    if kin.det is not None:
        det = 0.0 if abs(kin.det) < 1e-12 else kin.det  # no "-0" at an exact singularity
        head = f"det J = {det:.4g}" + (f" {unit}" if unit else "")
    else:
        head = "det J: J is not square"
    mu = 0.0 if abs(kin.manipulability) < 1e-12 else kin.manipulability
    head += f" &nbsp;·&nbsp; manipulability = {mu:.4g}"
    near = [r for r in readings if r.near]
    if near:
        warn = "<br>".join(f"singular — {_message(r)}" for r in near)
        body = f"<div style='color:#c62828;font-weight:700'>{warn}</div>"
    elif readings:
        closest = min(readings, key=lambda r: r.distance / max(r.factor.threshold, 1e-12))
        body = f"<div style='color:#2e7d32'>regular pose · closest factor: {closest.label} = {closest.value:.3g}" \
               + (f" {closest.unit}" if closest.unit else "") + "</div>"
    else:
        body = ""
    return f"<div style='font-size:0.9em;padding:2px 0'><div>{head}</div>{body}</div>"


def _matrix_texts(arm: robots.Robot, kin, row: int) -> dict[str, str]:
    """HTML of the numeric A_row, T_0^N and J of ``kin`` (keys "A", "T", "J")."""
    T = kin.frames
    A = robots.rigid_inverse(T[row - 1]) @ T[row]
    N = len(arm.dh)
    return {"A": mathview.matrix_html(mathview.A_title(row, "numeric, current pose"), A),
            "T": mathview.matrix_html(mathview.T_title(N, "numeric, current pose"), T[-1]),
            "J": mathview.matrix_html(mathview.J_title(N, "numeric"), kin.jacobian)}


def _message(r) -> str:
    """``SingularityReading.message`` with rounding noise shown as 0 ("sin q5 = 0", not 1.2e-16)."""
    value = 0.0 if abs(r.value) < 1e-12 else r.value
    unit = f" {r.unit}" if r.unit else ""
    return f"{r.kind} singularity: {r.label} = {value:.3g}{unit}"


def singular_highlight(arm: robots.Robot, kind: str) -> tuple[list[int], list[int]]:
    """(links to colour, frames whose z axis to draw) for a singularity family of ``arm``.

    wrist (factor in q_k): axes of joints k-1 and k+1 (z_{k-2}, z_k) are parallel, links k-1..k+1;
    elbow (q_k): links k-1 and k are aligned; shoulder: joint 1's axis z_0 and the factor's links.
    """
    factor = next((f for f in arm.singularities if f.kind == kind), None)
    if factor is None:
        return [], []
    names = {f"q{k + 1}" for k in range(arm.n)}
    joints = sorted(int(nm[1:]) for nm in robots.parse(factor.factor, names | set(arm.parameters)).names if nm in names)
    N = len(arm.dh)
    if not joints:
        return list(range(1, N + 1)), []
    if kind == "wrist" and len(joints) == 1:
        k = joints[0]
        links = [j for j in (k - 1, k, k + 1) if 1 <= j <= N]
        axes = [j for j in (k - 2, k) if 0 <= j < N]
        return links, axes
    if kind == "elbow" and len(joints) == 1:
        k = joints[0]
        return [j for j in (k - 1, k) if 1 <= j <= N], []
    if kind == "shoulder":
        return joints, [0]
    return joints, [j - 1 for j in joints]


def _limits(arm: robots.Robot) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = [], []
    for i in arm.joint_rows:
        lim = arm.dh[i].limits
        lo.append(-math.inf if lim is None else lim[0])
        hi.append(math.inf if lim is None else lim[1])
    return np.array(lo), np.array(hi)


def _to_display(arm: robots.Robot, k: int, value: float) -> float:
    """Stored (rad / m) -> shown (deg / m)."""
    return float(math.degrees(value)) if arm.joint_types[k] == "R" else float(value)


def _from_display(arm: robots.Robot, k: int, value: float) -> float:
    return math.radians(float(value)) if arm.joint_types[k] == "R" else float(value)



def _quat_to_matrix(wxyz) -> np.ndarray:
    w, x, y, z = (float(v) for v in wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
