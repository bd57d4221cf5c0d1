"""Presenter mode (``--presenter``): one tab drives, every other tab follows live.

The terminal prints ``presenter token: XXXX``.  The tab that types it into "Presenter token"
(checked, rate limited, by ``App.try_presenter`` and :mod:`app.token`) drives; every other tab follows the presenter's robot and pose, with its joint controls disabled
(``Session.set_follower``), and whatever else the presenter's tab *shares*
(:meth:`Presenter.share`, called through ``Session.share(key, value)``): the core shares
``"overlays"`` (:class:`~app.session.Overlays`) and ``"highlight"`` (link -> RGB), the lesson
view ``"lesson"`` ((lesson id, step index)), the classroom view ``"ask"`` (the asked exercise).
A follower receives each in ``Session.receive``, which runs its ``on_shared(key, fn)`` handlers.
A student may step away (:meth:`Presenter.step_away`: its controls are its own again) and come
back (:meth:`Presenter.rejoin`: the presenter's robot, pose and every shared value at once); a
new tab rejoins the same way when it is built.  A wrong token changes nothing; a later tab that types the right token
takes over (the instructor may reload the page).

The presenter's pose handler only stores the presenter's newest :class:`~app.session.Pose` (computed
once, by the presenter's own tab) and wakes ONE broadcaster thread (:meth:`Presenter._broadcast_loop`),
which applies that same object to every follower (``Session.follow``), waking viser's event loop once
per round (:func:`app.viser_internals.one_wake`): when it falls behind, intermediate poses are
dropped, never the last one.  A follower whose connection has not yet taken what the last round
queued for it (:func:`app.viser_internals.behind`: viser's event loop has not come to it) is left
out of the round and drawn again ``RETRY_S`` later with whatever pose is newest then: a pose queued
behind another one would only replace it, and making it took the event loop's time (with 200
followers the broadcaster held the interpreter as long as viser's sending did).

At most every ``THROTTLE_S`` (longer for a class so large that the pass would take more than a
third of that: :meth:`Presenter.slow_interval`), and once after the last move, a slower pass runs
the followers' other pose handlers (matrices, lessons, dynamics numbers).  A robot switch is
applied to the followers at once, in the presenter's callback (rare; it builds scene trees).
"""

from __future__ import annotations

import logging
import threading
import time
from typing import TYPE_CHECKING

import numpy as np

import robots

from .session import THROTTLE_S, Pose
from .viser_internals import behind, one_wake, server_stopped

if TYPE_CHECKING:  # pragma: no cover
    from .server import App
    from .session import Session

__all__ = ["Presenter"]

log = logging.getLogger("app")

SLOW_SHARE = 3.0
"""A slow pass over the class may take at most 1 / SLOW_SHARE of the time between two passes."""
SLOW_GROUP = 20
"""The slow pass (matrices, numbers) is sent to this many followers at a time (one event-loop wake each)."""
RETRY_S = 0.01
"""Seconds before the broadcaster comes back to the followers it left out of a round (still sending)."""


class Presenter:
    """The presenter state of one app (``App.presenter_state``)."""

    def __init__(self, app: "App", token: str) -> None:
        self.app = app
        self.token = token
        self.session: "Session | None" = None
        """The tab that drives (None until someone enters the token)."""
        self.robot: "str | robots.Robot" = app.initial_robot
        """What the presenter shows (a name, or the Robot itself for a robot loaded from a file)."""
        self.q: np.ndarray | None = None
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._pose: Pose | None = None
        """The presenter's newest Pose (shared with the followers as it is)."""
        self._last_slow = 0.0
        self._slow_cost = 0.0
        """Server CPU seconds of one follower's slow pass (a running average)."""
        self._slow_cursor = 0
        self._state: dict[str, object] = {}
        """What the presenter's tab shares besides robot and pose, by key (see the module docstring)."""
        self._thread = threading.Thread(target=self._broadcast_loop, name="app-presenter", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()

    def wake(self) -> None:
        """A new follower may need the current pose."""
        self._wake.set()

    def snapshot(self) -> tuple["str | robots.Robot", np.ndarray | None]:
        with self._lock:
            return self.robot, self.q

    # ------------------------------------------------------------------ events
    def take_over(self, session: "Session") -> None:
        """``session`` entered the right token (checked by ``App.try_presenter``): it drives now."""
        session.set_follower(False)  # its controls are on before anyone sees it as the presenter
        with self._lock:
            old = self.session
            self.session = session
            self.robot = session.robot
            self.q = session.q
            self._pose = session.pose
            self._state = {}  # the new presenter's views share their own state (on_role)
        session.set_follower(False, notify=True)
        session.status("You are the presenter: every other tab follows your lesson, step, overlays and pose.")
        session.share("overlays", session.overlays)
        session.share("highlight", session.manual_highlight)
        if old is not None and old is not session:
            old.set_follower(True, notify=True)
            old.status("Another tab took over as presenter: following it.")
        self._switch_followers()
        self._wake.set()

    def share(self, session: "Session", key: str, value: object) -> None:
        """The presenter's tab changed ``key``: keep ``value`` and hand it to every follower
        (``Session.receive``).  Any other tab's call is ignored."""
        if session is not self.session:
            return
        with self._lock:
            self._state[key] = value
        for s in self._followers():
            try:
                s.receive(key, value)
            except Exception as exc:  # noqa: BLE001
                s.report(exc, "following the presenter")

    def shared(self) -> dict[str, object]:
        """A copy of everything the presenter shares now (key -> value)."""
        with self._lock:
            return dict(self._state)

    def rejoin(self, session: "Session") -> None:
        """``session`` follows (again): it takes the presenter's robot, pose and every shared value
        at once (a new tab, or a student coming back from working alone)."""
        if session is self.session:
            return
        session.set_follower(True, notify=True)  # every view shows the follower state (a new tab's buttons too)
        robot, q = self.snapshot()
        if self.session is None:
            return
        session.set_robot(robot)
        self._adopt(session, q)
        for key, value in self.shared().items():
            session.receive(key, value)
        self._wake.set()  # the broadcaster draws the pose (the tab's own moves reset what it had drawn)

    def step_away(self, session: "Session") -> None:
        """``session`` works alone: its controls are its own; nothing of the presenter reaches it."""
        if session is not self.session:
            session.set_follower(False)

    def left(self, session: "Session") -> None:
        with self._lock:
            if self.session is session:
                self.session = None

    def pose_changed(self, session: "Session", pose: Pose) -> None:
        """Cheap (runs in the presenter's slider callback, under the presenter tab's lock): store the
        presenter's ``pose`` (its own :class:`Pose`, computed once), hand that same object to every
        follower (``Session.adopt_pose``: an assignment, no lock) and wake the broadcaster, which
        draws it (``Session.follow``).  Computing a Pose per follower (~40 us each) and taking each
        follower's lock (held by the broadcaster while it draws that follower) made the presenter's
        own moves queue up behind the broadcast."""
        if session is not self.session:
            return
        with self._lock:
            self.robot = arm = pose.arm
            self.q = pose.q.copy()
            self._pose = pose
        for s in self._followers():  # their q reads the new pose at once (lock-free); the broadcaster draws it
            if s.robot is arm:
                s.adopt_pose(pose)
        self._wake.set()

    def robot_changed(self, session: "Session") -> None:
        if session is not self.session:
            return
        with self._lock:
            self.robot = session.robot
            self.q = session.q
            self._pose = session.pose
        self._switch_followers()
        self._wake.set()

    # ------------------------------------------------------------------ followers
    def _followers(self) -> list["Session"]:
        """The tabs that follow (built, open, not the presenter)."""
        return [s for s in self.app.open_sessions() if s is not self.session and s.follower and s.ready]

    def _adopt(self, s: "Session", q: np.ndarray | None) -> None:
        """``s`` takes the presenter's pose at once: its Pose object when it shows the same robot."""
        pose = self._pose
        if pose is not None and pose.arm is s.robot and q is not None and np.array_equal(pose.q, q):
            s.adopt_pose(pose)
        elif q is not None and len(q) == s.robot.n:
            s.adopt_pose(q)

    def _switch_followers(self) -> None:
        robot, q = self.snapshot()
        for s in self._followers():
            try:
                s.set_robot(robot)  # no-op when it already shows it
                self._adopt(s, q)
            except Exception as exc:  # noqa: BLE001
                s.report(exc, "following the presenter")

    def _broadcast_loop(self) -> None:
        slow_due = retry = False
        while not self._stop.is_set():
            timeout = max(0.0, self._last_slow + self.slow_interval() - time.monotonic()) if slow_due else 1.0
            if retry:
                timeout = min(timeout, RETRY_S)
            if not self._wake.wait(timeout) and not slow_due and not retry:
                if server_stopped(self.app.server):
                    return
                continue
            if self._stop.is_set():
                return
            self._wake.clear()
            try:
                slow_done, retry = self._broadcast(slow=time.monotonic() - self._last_slow >= self.slow_interval())
                slow_due = not slow_done
            except Exception:  # noqa: BLE001 - the thread must survive anything
                log.exception("presenter broadcast failed")
                slow_due = retry = False

    def _broadcast(self, *, slow: bool) -> tuple[bool, bool]:
        """One round: the newest pose to every follower that has sent what it was given before, then
        with ``slow`` their other handlers.  Returns (whether the slow pass is done, whether a
        follower was left out of this round's pose)."""
        followers = self._followers()
        robot, q = self.snapshot()
        if q is None or not followers:
            return True, False
        arm = robot if isinstance(robot, robots.Robot) else robots.load(robot)
        if len(q) != arm.n:
            return True, False
        with self._lock:
            shared = self._pose
            if shared is None or shared.arm is not arm or not np.array_equal(shared.q, q):
                shared = self._pose = Pose.compute(arm, q)  # a take-over or robot switch: q without a Pose
        ready = [s for s in followers if not behind(s.client)]
        with one_wake([s.client for s in ready]):  # viser's event loop is woken once, not per follower
            for s in ready:
                try:
                    if s.robot is not arm:
                        s.set_robot(arm)  # a tab that joined during a robot switch
                    s.follow(shared)
                except Exception as exc:  # noqa: BLE001
                    s.report(exc, "following the presenter")
        left_out = len(ready) < len(followers)
        if not slow:
            return False, left_out
        # Start where the last interrupted pass stopped, so that while the presenter keeps moving
        # every follower's matrices still refresh in turn.
        k = self._slow_cursor % len(followers)
        order = followers[k:] + followers[:k]
        for start in range(0, len(order), SLOW_GROUP):
            group = order[start:start + SLOW_GROUP]
            with one_wake([s.client for s in group]):
                for i, s in enumerate(group, start=start):
                    if self._wake.is_set():  # a newer pose: poses first, the rest of this pass later
                        self._slow_cursor = k + i
                        return False, left_out
                    t0 = time.thread_time()
                    try:
                        s.follow(shared, slow=True)
                    except Exception as exc:  # noqa: BLE001
                        s.report(exc, "following the presenter")
                    self._slow_cost += 0.1 * (time.thread_time() - t0 - self._slow_cost)
        self._last_slow = time.monotonic()
        return True, left_out

    def slow_interval(self) -> float:
        """Seconds between two slow passes while the presenter moves: ``THROTTLE_S``, or longer when
        a pass over every follower would take more than a third of that time (a large class: the
        poses keep at least two thirds of the broadcaster; the final pose always gets its pass)."""
        return max(THROTTLE_S, SLOW_SHARE * self._slow_cost * len(self._followers()))
