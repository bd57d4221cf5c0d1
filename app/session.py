"""The core of one browser tab: its robot and pose, its layout, and the API every view uses.

A *view* (``app/views/*.py``) is a class that builds its widgets and scene nodes in
``__init__(session)``, updates them from handlers it subscribes, and removes them in ``remove()``;
it touches only its own handles and this public API (never another module's ``_private`` names).

Layout of a tab (three regions, built by :meth:`Session.build_layout`)::

    +-----------------------+--------------------------+-----------------+
    | notebook (left, ~40 %)|        3D view           | controls (right)|
    | Lesson | Derivation | |   (the canvas shrinks to | Robot, status,  |
    | Matrices | Drives     |    what the docks leave) | Joints, det J...|
    +-----------------------+--------------------------+-----------------+

Session API
-----------
State (read-only properties):
    ``session.robot`` (:class:`robots.Robot`), ``session.q`` ((n,) float, radians / metres, a copy),
    ``session.pose`` (:class:`Pose`: robot, q, kinematics, singularity readings, shared caches),
    ``session.follower`` (presenter mode: this tab follows and cannot move the arm),
    ``session.shown_tab`` (the title of the notebook tab the page shows, as its page script reports
    it - "Lesson" at once on load; None from a client that never reports, e.g. a raw websocket:
    then every tab counts as shown, ``session.showing(title)``),
    ``session.overlays`` (:class:`Overlays`), ``session.robot_scene`` (:class:`app.scene.RobotScene`,
    the arm's scene tree: read its node handles, do not restyle them - use the calls below).
Changing things (any thread; every call takes ``session.lock``, re-entrant):
    ``set_robot(name_or_robot)``   switch robot: the previous robot's scene tree is removed and
                                   every ``on_robot`` handler rebuilds its own robot-specific parts.
    ``set_pose(q, origin=None)``   clipped to the limits; scene, readout, every ``on_pose`` handler.
                                   ``origin``: the view whose own widgets already show ``q``.
    ``set_overlays(frames=, labels=, meshes=, dh_row=)``   arguments left out keep their state.
    ``highlight_links(indices, color)`` / ``clear_highlight()``   DH frames 0..N, RGB 0-255.
    ``frame_camera()``             point the camera at the whole arm.
    ``labels_moved()``             a view drew, showed or moved 3D labels outside a pose change or a
                                   guarded callback: they are laid out again once still
                                   (``layout_labels``: each label beside its point where it covers
                                   no other, for this tab's camera; :mod:`app.label_layout`).
    ``status(text)``               the one-line status under the robot selector.
Where views put things:
    ``notebook_tab(title)``        a tab of the notebook panel (``with tab: session.gui.add_...``);
                                   ``add_tab`` is the same call.
    ``control_folder(title, order=)``  a folder in the controls panel (order: see ``ORDER``).
    ``session.gui`` / ``session.scene`` / ``session.client``   the tab's own viser handles.
    ``session.software_rendering``  the page draws WebGL on the CPU (its shadows are then off).
Subscribing (``on_*`` means subscribe; the handler is a plain method of the view, called with the session):
    ``on_pose(fn, live=False, throttled=False)``  after every pose change.  ``live``: also on every
        presenter move in a follower (must cost microseconds: sliders, readout);  ``throttled``:
        at most every ``THROTTLE_S`` while the arm moves, and once at the final pose (matrices).
    ``on_robot(fn)``, ``on_overlays(fn)``, ``on_role(fn)`` (follower on/off, or the tab became /
        stopped being the presenter: ``session.presenting``), ``on_tab(fn)`` (another notebook tab
        is shown: ``session.shown_tab``; work for one tab can wait until it is open), ``on_close(fn)``.
Presenter mode (:mod:`app.presenter`): ``share(key, value)`` hands a value of the presenter's tab
    to every follower (no-op on any other tab); ``on_shared(key, fn)`` subscribes ``fn(session, value)``
    to what the presenter shares under ``key`` ("lesson", "ask" ...; "overlays" and "highlight" are
    applied by the core itself).
Background work (see :mod:`app.jobs`): ``run_in_background``, ``run_in_worker``, ``call_worker``,
    ``guard(fn)`` (wrap your viser callbacks: errors go to the status line, never the browser),
    ``report(exc, where)``.
Other views: ``session.views[name]`` (a view's ``name`` class attribute) for its public methods.
    A view whose whole UI is one notebook tab (``View.lazy_tab``) is made when that tab is first
    shown; ``session.views[name]`` makes it at once if it is still waiting (``.get(name)`` does not:
    :class:`Views`); ``make_tab(title)`` does the same by the tab's title.

Adding a view
-------------
1. Write ``app/views/my_view.py``::

       class MyView(View):
           name = "my_view"
           def __init__(self, session):
               super().__init__(session)
               with session.notebook_tab("Mine"):
                   self.text = session.gui.add_html("")
               session.on_pose(self.show_pose)
           def show_pose(self, session):
               self.text.content = f"q1 = {session.q[0]:.3f} rad"
           def remove(self):
               self.text.remove()

2. Add ``"app.views.my_view:MyView"`` to ``app.views.VIEWS`` (or build it yourself from a test).
Per-robot scene nodes go under ``/views/<name>/...`` and are removed in the view's ``on_robot``
handler before it draws the next robot's (``View.scene_nodes`` helps).

Presenter mode: a follower tab is driven by :meth:`Session.follow` on the app's broadcaster thread
(:mod:`app.presenter`); a :class:`Pose` computed once per presenter pose is shared by all followers
(its ``cached`` values - readout text, matrix MathML - are computed by the first tab that asks).
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

import robots
from lessons.model import Overlays
from robots.singularity import highlight as singular_highlight

from .jobs import Jobs
from .label_layout import ScreenCamera, place_labels
from .page_scripts import hidden_field_css, parse_canvas_report, report_pixel_ratio_html, report_tab_html
from .scene import (RobotScene, build_robot_scene, frame_camera, frame_keys, label_spots, local_frame_pose, quat_matrix,
                    quat_wxyz)
from .viser_internals import gui_uuid, one_wake

if TYPE_CHECKING:  # pragma: no cover
    import viser

    from .server import App
    from .views import View

__all__ = ["LABEL_SETTLE_S", "ORDER", "Overlays", "Pose", "Session", "THROTTLE_S", "UNREPORTED_TABS_S", "Views",
           "limits", "status_html"]

log = logging.getLogger("app")

HIGHLIGHT = (235, 40, 40)
THROTTLE_S = 0.12
"""``on_pose(..., throttled=True)`` handlers run at most this often while the arm moves (plus once after)."""

LABEL_SETTLE_S = 0.3
"""The 3D labels are laid out again once the arm and the camera have been still this long
(``Session.layout_labels``); during a drag they keep their places."""

ORDER = {"robot": 0, "status": 1, "joints": 10, "singularity": 20, "view": 30, "simulation": 40, "other": 50}
"""Where things sit in the controls panel (top to bottom)."""

UNREPORTED_LABELS_S = 5.0
"""A tab built before its page reported that it has loaded gets its frame labels when the report
comes, or this long after the build, whichever is first (``App`` calls ``Session.draw_waiting_labels``):
a page whose panels are closed (a phone's bottom sheet, a collapsed panel) mounts no reporter.
A page that was still starting then drops them; its first report draws them again."""

UNREPORTED_TABS_S = 30.0
"""A page's script reports the notebook tab it shows once the page has loaded; a tab whose client
has said nothing this long after it was built (a script, a page whose scripts cannot run) gets every
waiting notebook tab made (``App`` calls ``Session.make_every_tab``)."""

FIRST_TAB = "Lesson"
"""The notebook's first tab (the Lesson view's): shown when a page opens; the page scripts find the
notebook's tab strip by it."""

NOTEBOOK_FRACTION = 0.37
"""The notebook starts at this share of the window width (the user can resize or collapse it)."""
CONTROLS_FRACTION = 0.2
CONTROLS_MIN_PX = 280
PHONE_MAX_PX = 576
"""Up to this window width viser lays panels out as a bottom sheet (Mantine's xs breakpoint, 36em;
no widths are set)."""


@dataclass(frozen=True, eq=False)
class Pose:
    """One pose of one robot, computed once (``Pose.compute``) and shared by every tab that shows it."""

    arm: robots.Robot
    q: np.ndarray
    """(n,) float, radians / metres, clipped to the limits."""
    kin: "robots.Kinematics"
    readings: tuple
    """``robots.singularities(arm, q)`` (empty when the robot declares no factors)."""
    near: tuple[str, ...]
    """Kinds of the singularities that are near (the automatic highlight)."""
    _cache: dict = field(default_factory=dict, repr=False)

    @classmethod
    def compute(cls, arm: robots.Robot, q) -> "Pose":
        q = np.clip(np.array([float(x) for x in q]), *limits(arm))
        kin = robots.kinematics(arm, q)
        readings = tuple(robots.singularities(arm, q)) if arm.singularities else ()
        return cls(arm, q, kin, readings, tuple(r.factor.kind for r in readings if r.near))

    @classmethod
    def home(cls, arm: robots.Robot) -> "Pose":
        """The arm's home pose, one object for every tab that starts there (what its views compute
        from it at connect - matrices, numbers, readouts - is then computed once for the class)."""
        return _home_pose(arm)

    def cached(self, key: Any, compute: Callable[[], Any]) -> Any:
        """``compute()`` once per pose and key (e.g. a view's HTML of this pose, shared by followers)."""
        try:
            return self._cache[key]
        except KeyError:
            value = self._cache[key] = compute()
            return value

    @property
    def frame_keys(self) -> tuple:
        """Per DH frame 1..N the joint variable its A_i depends on (``app.scene.frame_keys``)."""
        return self.cached("frame_keys", lambda: frame_keys(self.arm, self.q))

    def frame_pose(self, i: int) -> tuple:
        """(wxyz, position) of A_i, DH frame i in frame i-1 (the scene nests each frame in the
        previous), computed once per pose and frame: only the frames a move changed are asked for."""
        return self.cached(("frame", i), lambda: local_frame_pose(
            self.cached("frames_list", self.kin.frames.tolist), i))  # floats, not numpy scalars: 3 us a frame


_HOME_LOCK = threading.Lock()


def _home_pose(arm: robots.Robot) -> Pose:
    """One home Pose per robot, also when a class connects at once (``lru_cache`` alone may compute
    it in two threads and hand out both)."""
    with _HOME_LOCK:
        return _home_pose_once(arm)


@lru_cache(maxsize=32)
def _home_pose_once(arm: robots.Robot) -> Pose:
    return Pose.compute(arm, arm.home)


class Views(dict):
    """``session.views``: view name -> :class:`~app.views.View`, the views made so far.

    A view that waits for its notebook tab to be shown (``Session.defer_view``) is made by
    ``views[name]``: code that needs it (a button of another view, a test) gets it, made at the
    current robot and pose.  ``views.get(name)``, ``in``, ``len`` and iteration see only the views
    made: ``get`` is for code that only tells a view something if it exists (a view not made yet
    has nothing to update; it starts from the session's state when it is made).

    >>> views = Views(None)
    >>> views.wait("mine", "Mine", lambda: views.__setitem__("mine", "a view"))
    >>> views.get("mine"), "mine" in views, views["mine"], views.get("mine")
    (None, False, 'a view', 'a view')
    """

    def __init__(self, session: "Session | None") -> None:
        super().__init__()
        self._session = session
        self._waiting: dict[str, tuple[str, Callable[[], None]]] = {}
        """name -> (its notebook tab's title, the call that makes it)."""

    def wait(self, name: str, title: str, make: Callable[[], None]) -> None:
        """View ``name`` (in notebook tab ``title``) is made by ``make()`` when first needed."""
        self._waiting[name] = (title, make)

    @property
    def waiting(self) -> dict[str, str]:
        """name -> notebook tab title of each view not made yet."""
        return {name: title for name, (title, _make) in self._waiting.items()}

    def make_waiting(self, which: Callable[[str, str], bool]) -> None:
        """Make each waiting view for which ``which(name, tab title)`` is true (under the session's
        lock, its messages sent in one group)."""
        session = self._session
        with session.lock if session is not None else contextlib.nullcontext():
            for name in [n for n, (title, _make) in self._waiting.items() if which(n, title)]:
                entry = self._waiting.pop(name, None)
                if entry is None or (session is not None and session.closed):
                    continue
                if session is None:
                    entry[1]()
                    continue
                status = session.status_plain
                with one_wake([session.client]):
                    entry[1]()
                # A view made at connect could not touch the status line for long: the app set it
                # after the views ("Following the presenter ...").  One made later must not either
                # (e.g. the Derivation's "Deriving…" then "Ready."): its progress shows in its tab.
                if session.status_plain != status:
                    session.status(status)

    def __missing__(self, name: str):
        self.make_waiting(lambda n, _title: n == name)
        return dict.__getitem__(self, name)  # KeyError: no such view (or making it failed)


class Session:
    """One browser tab (see the module docstring for the API)."""

    def __init__(self, app: "App", client: "viser.ClientHandle") -> None:
        self.app = app
        self.client = client
        self.lock = threading.RLock()
        self.jobs = Jobs(app, status=self.status, closed=lambda: self.closed, status_now=lambda: self._status_plain)
        self.views = Views(self)
        self.closed = False
        self.ready = False
        """True once the tab is fully built (layout, robot and every view)."""
        self.notebook = None
        """The notebook panel (viser ``PanelHandle``), docked left."""
        self._status = None
        self.phone = False
        """The tab is phone-sized: viser shows the panels as a bottom sheet; the arm is framed above it."""
        self._status_plain = "Ready."
        self._text_scale = 1.0
        self._robot_scene: RobotScene | None = None
        self._pose: Pose | None = None
        self._q_memory: dict[str, np.ndarray] = {}
        self._follower = False
        self._overlays = Overlays()
        self._manual_highlight: dict[int, tuple[int, int, int]] = {}
        self._auto_highlight: tuple = ()
        self._subscribers: dict[str, list[Callable]] = {k: [] for k in
                                                        ("live", "pose", "throttled", "robot", "overlays", "role", "tab",
                                                         "close")}
        self._last_throttled = 0.0
        self._followed: Pose | None = None
        self._followed_slow: Pose | None = None
        self._shared_handlers: dict[str, list[Callable]] = {}
        self._shown_tab: str | None = None
        self._pixel_ratio = 1.0
        self.software_rendering = False
        """True once the page reported that its WebGL draws in software (its shadows are then off)."""
        self._waiting_tabs: dict[str, Any] = {}
        """title -> the notebook tab made for a view that waits to be made (``defer_view``)."""

    # ------------------------------------------------------------------ state
    @property
    def gui(self):
        return self.client.gui

    @property
    def scene(self):
        return self.client.scene

    @property
    def robot(self) -> robots.Robot:
        return self._need_pose().arm

    @property
    def q(self) -> np.ndarray:
        return self._need_pose().q.copy()

    @property
    def pose(self) -> Pose:
        return self._need_pose()

    @property
    def robot_scene(self) -> RobotScene:
        if self._robot_scene is None:
            raise RuntimeError("session not built yet")
        return self._robot_scene

    @property
    def overlays(self) -> Overlays:
        return self._overlays

    @property
    def follower(self) -> bool:
        return self._follower

    @property
    def presenting(self) -> bool:
        """Presenter mode: this tab is the presenter (it leads; never a follower)."""
        return getattr(self.app, "presenter", None) is self

    @property
    def manual_highlight(self) -> dict[int, tuple[int, int, int]]:
        """The links coloured by ``highlight_links`` (DH frame index -> RGB), a copy."""
        return dict(self._manual_highlight)

    @property
    def last_throttled(self) -> float:
        """``time.monotonic()`` of the last run of the throttled handlers."""
        return self._last_throttled

    # ------------------------------------------------------------------ layout
    def build_layout(self) -> None:
        """The three regions: controls (the main panel, right), the notebook (left), the canvas between."""
        gui = self.gui
        width = int(getattr(self.client.camera, "image_width", 0) or 0)
        height = int(getattr(self.client.camera, "image_height", 0) or 0)
        self.notebook = gui.add_panel()
        self.notebook.dock_left()
        gui.main_panel.dock_right()
        self.phone = is_phone(width, height)
        if self.phone:  # the bottom sheet opens on a tap; until then nothing covers the arm
            gui.main_panel.minimize()
            self.notebook.minimize()
        elif width > 0:
            notebook, controls = dock_widths(width)
            self.notebook.set_width(notebook)
            gui.main_panel.set_width(controls)
        self._status = gui.add_html(status_html("Ready."), order=ORDER["status"])
        self._watch_notebook_tab()
        self._watch_pixel_ratio()
        self.client.camera.on_update(lambda _camera: self.labels_moved())

    def _watch_notebook_tab(self) -> None:
        """The page reports the notebook tab it shows into a hidden text field (viser does not tell
        the server which tab was clicked; :func:`app.page_scripts.report_tab_html`)."""
        gui = self.gui
        box = gui.add_text("Notebook tab shown", "", order=ORDER["other"] + 90)
        uuid = gui_uuid(box)
        if uuid is None:  # viser changed: never reported, every tab counts as shown
            log.warning("viser changed: the notebook tab shown is not reported (followers keep their own tab)")
            box.remove()
            return
        gui.add_html(hidden_field_css(uuid) + report_tab_html(uuid, FIRST_TAB), order=ORDER["other"] + 90.1)
        box.on_update(self.guard(lambda _e: self.tab_shown(box.value)))

    def _watch_pixel_ratio(self) -> None:
        """The page reports its canvas' pixel ratio (viser's camera reports the canvas in buffer
        pixels; the labels are sized in CSS pixels): :func:`app.page_scripts.report_pixel_ratio_html`.
        (Not a sign that the page has loaded: it comes as soon as the canvas is there, and labels
        sent again that early were dropped as well.)

        A page whose WebGL draws on the CPU (no usable GPU: a blocklisted driver, a virtual machine)
        says so in the same report, and this tab's lights then cast no shadows: the arm is not drawn
        again into a shadow map every frame (measured in headless Chromium at 1600x1000: 3.1-3.6 frames
        per second while orbiting instead of 2.1, and a third less CPU at rest)."""
        gui = self.gui
        box = gui.add_text("Page pixel ratio", "", order=ORDER["other"] + 91)
        uuid = gui_uuid(box)
        if uuid is None:
            box.remove()
            return
        gui.add_html(hidden_field_css(uuid) + report_pixel_ratio_html(uuid), order=ORDER["other"] + 91.1)

        def reported(_event) -> None:
            report = parse_canvas_report(box.value)
            if report is None:
                return
            ratio, software = report
            if software and not self.software_rendering:
                self.software_rendering = True
                self.scene.configure_default_lights(cast_shadow=False)  # this tab only: see the docstring
            if ratio != self._pixel_ratio:
                self._pixel_ratio = ratio
                self.labels_moved()

        box.on_update(self.guard(reported))

    def labels_moved(self) -> None:
        """Something moved the 3D labels on this tab's screen (the arm, the camera, a label added or
        shown): they are laid out again shortly (:meth:`layout_labels`, once things are still)."""
        due = getattr(self.app, "labels_due", None)
        if due is not None and not self.closed:
            due(self)

    def layout_labels(self) -> int:
        """Give every shown 3D label the anchor that keeps it clear of the others on this tab's screen
        (:func:`app.label_layout.place_labels`, for the tab's own camera); returns how many labels
        changed anchor.  0 before the page has reported its camera."""
        with self.lock:
            if self.closed:
                return 0
            camera = self.client.camera
            try:
                width, height = float(camera.image_width), float(camera.image_height)
                view = ScreenCamera(quat_matrix(camera.wxyz), tuple(camera.position), float(camera.fov),
                                    width / self._pixel_ratio, height / self._pixel_ratio)
            except (AssertionError, AttributeError, TypeError, ValueError):  # no camera message yet
                return 0
            if width <= 0 or height <= 0 or not 0.0 < view.fov < math.pi:
                return 0
            pairs = label_spots(self.scene)
            anchors = place_labels([spot for _, spot in pairs], view)
            changed = 0
            with self.client.atomic():
                for (handle, spot), anchor in zip(pairs, anchors):
                    if anchor != spot.anchor:
                        handle.anchor = anchor
                        changed += 1
            return changed

    def tab_shown(self, title: str) -> None:
        """The page shows notebook tab ``title`` now (its report arrives in the hidden field; a test may
        call this as the page would)."""
        with self.lock:
            if not title or title == self._shown_tab or self.closed:
                return
            first = self._shown_tab is None
            self._shown_tab = title
            self.make_tab(title)
            if first:
                self._redraw_labels()
            self._notify("tab")

    @property
    def shown_tab(self) -> str | None:
        """The title of the notebook tab the page shows (None: not reported, treat every tab as shown)."""
        return self._shown_tab

    def showing(self, title: str) -> bool:
        """Whether the page shows notebook tab ``title`` (True when that cannot be known)."""
        return self._shown_tab is None or self._shown_tab == title

    def notebook_tab(self, title: str, icon: Any = None):
        """A new tab of the notebook (``with tab: session.gui.add_...``); the tab already in the
        notebook when a view waited for its tab to be shown (``defer_view``)."""
        if self.notebook is None:
            raise RuntimeError("session layout not built yet")
        waiting = self._waiting_tabs.pop(title, None)
        return waiting if waiting is not None else self.notebook.add_tab(title, icon)

    def defer_view(self, name: str, title: str, make: Callable[[], None]) -> None:
        """Put notebook tab ``title`` in the notebook now, empty, and call ``make()`` (which makes
        view ``name`` and puts it in ``views``; its ``notebook_tab(title)`` gets this tab) the first
        time the page shows the tab, or when something looks the view up (:class:`Views`)."""
        if self.notebook is None:
            raise RuntimeError("session layout not built yet")
        self._waiting_tabs[title] = self.notebook.add_tab(title)
        self.views.wait(name, title, make)
        if self._shown_tab == title:  # the page already shows it (it reported while the tab was being built)
            self.make_tab(title)

    def make_tab(self, title: str) -> None:
        """Make the views waiting for notebook tab ``title`` now (no-op when none waits)."""
        self.views.make_waiting(lambda _name, tab: tab == title)

    def make_every_tab(self) -> None:
        """Make every view still waiting for its notebook tab (a client that never says which tab
        it shows: see ``UNREPORTED_TABS_S``)."""
        self.views.make_waiting(lambda _name, _tab: True)

    def draw_waiting_labels(self) -> None:
        """Draw the frame labels if they still wait for the page's first report (see
        ``UNREPORTED_LABELS_S``); nothing otherwise."""
        with self.lock:
            if self._robot_scene is not None and not self._robot_scene.labels_drawn and not self.closed:
                with self.client.atomic():
                    self._robot_scene.redraw_labels(self.scene)

    add_tab = notebook_tab

    def control_folder(self, title: str, *, order: float = ORDER["other"], expand: bool = True):
        """A folder in the controls panel."""
        return self.gui.add_folder(title, order=order, expand_by_default=expand)

    # ------------------------------------------------------------------ subscribing
    def on_pose(self, fn: Callable[["Session"], None], *, live: bool = False, throttled: bool = False) -> None:
        self._subscribers["live" if live else "throttled" if throttled else "pose"].append(fn)

    def on_robot(self, fn: Callable[["Session"], None]) -> None:
        self._subscribers["robot"].append(fn)

    def on_overlays(self, fn: Callable[["Session"], None]) -> None:
        self._subscribers["overlays"].append(fn)

    def on_role(self, fn: Callable[["Session"], None]) -> None:
        self._subscribers["role"].append(fn)

    def on_tab(self, fn: Callable[["Session"], None]) -> None:
        self._subscribers["tab"].append(fn)

    def on_close(self, fn: Callable[["Session"], None]) -> None:
        self._subscribers["close"].append(fn)

    def on_shared(self, key: str, fn: Callable[["Session", Any], None]) -> None:
        """Presenter mode: ``fn(session, value)`` whenever the presenter shares ``value`` under ``key``."""
        self._shared_handlers.setdefault(key, []).append(fn)

    def _notify(self, kind: str) -> None:
        if kind in _MOVES_LABELS:
            self.labels_moved()
        for fn in self._subscribers[kind]:
            try:
                fn(self)
            except Exception as exc:  # noqa: BLE001
                self.report(exc, getattr(fn, "__qualname__", "view handler"))

    # ------------------------------------------------------------------ changing things
    def set_robot(self, name: "str | robots.Robot") -> None:
        """Show robot ``name`` (one of ``robots.names()``, or a Robot from ``robots.load_file``)."""
        arm = name if isinstance(name, robots.Robot) else robots.load(name)
        with self.lock:
            old = self._pose.arm if self._pose is not None else None
            if old is arm:
                return
            if old is not None:
                self._q_memory[old.name] = self._pose.q
            remembered = self._q_memory.get(arm.name)
            q = remembered if remembered is not None and remembered.shape == (arm.n,) else np.array(arm.home, float)
            prefix = "/robots/" + "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in arm.name)
            with self.client.atomic():
                if self._robot_scene is not None:
                    self._robot_scene.remove()
                # A page that has not loaded yet would drop the frame labels: they wait for its report
                # (UNREPORTED_LABELS_S).  A phone's page, its sheet closed, reports nothing: it has them now.
                self._robot_scene = build_robot_scene(self.scene, arm, prefix,
                                                      with_labels=self._shown_tab is not None or self.phone)
                o = self._overlays
                self._robot_scene.set_overlays(frames=o.frames, labels=o.labels, meshes=o.meshes, dh_row=None)
                self._overlays = Overlays(o.frames, o.labels, o.meshes, None)
                self._pose = Pose.compute(arm, q) if q is remembered else Pose.home(arm)
                self._followed = self._followed_slow = None
                self._auto_highlight = ()
                self._manual_highlight.clear()
                self._notify("robot")
                self._notify("overlays")
                self._update(self._pose, throttled_now=True)
            if old is not None or self.phone:
                self.frame_camera()
            if old is not None:
                if not self._follower:
                    self.status(f"Showing {arm.title} ({arm.n} joints).")
        self.app.robot_changed(self)

    def set_pose(self, q: Sequence[float], *, origin: Any = None) -> None:
        """Set the joints (radians / metres, clipped to the limits); scene and every view follow."""
        with self.lock:
            arm = self.robot
            values = [float(x) for x in q]
            if len(values) != arm.n:
                raise ValueError(f"{arm.name}: expected {arm.n} joint values, got {len(values)}")
            self._origin = origin
            try:
                self._update(Pose.compute(arm, values))
            finally:
                self._origin = None

    @property
    def origin(self) -> Any:
        """During ``on_pose`` handlers: the ``origin`` given to ``set_pose`` (None otherwise)."""
        return getattr(self, "_origin", None)

    def adopt_pose(self, q: "Sequence[float] | Pose") -> None:
        """A follower: take the presenter's pose at once (``session.q`` reads it); drawn by ``follow``.
        ``q``: joint values, or the presenter's :class:`Pose` itself (same robot: shared as it is,
        nothing computed, and without taking ``session.lock`` - one attribute assignment - so that
        the presenter's callback never waits for a follower the broadcaster is drawing)."""
        if isinstance(q, Pose):
            current = self._pose
            if current is not None and q.arm is current.arm:
                self._pose = q
            return
        with self.lock:
            if self._pose is not None and len(q) == self._pose.arm.n:
                self._pose = Pose.compute(self._pose.arm, q)

    def set_overlays(self, *, frames: bool | None = None, labels: bool | None = None,
                     meshes: bool | None = None, dh_row: int | None | bool = False) -> None:
        """Show/hide the DH frames, their labels, the meshes; ``dh_row`` 1..N draws d_i and a_i of
        that row, None hides them (False, the default: leave as is)."""
        with self.lock:
            arm = self.robot
            if dh_row not in (False, None) and not 1 <= int(dh_row) <= len(arm.dh):
                raise ValueError(f"{arm.name}: dh_row must be 1..{len(arm.dh)} or None")
            o = self._overlays
            new = Overlays(o.frames if frames is None else bool(frames), o.labels if labels is None else bool(labels),
                           o.meshes if meshes is None else bool(meshes),
                           o.dh_row if dh_row is False else (None if dh_row is None else int(dh_row)))
            if new == o:
                return
            self._overlays = new
            self.robot_scene.set_overlays(frames=frames, labels=labels, meshes=meshes, dh_row=dh_row)
            self._notify("overlays")
        self.share("overlays", new)

    def highlight_links(self, indices: Sequence[int], color: tuple[int, int, int] = HIGHLIGHT) -> None:
        with self.lock:
            arm = self.robot
            for i in indices:
                if not 0 <= int(i) <= len(arm.dh):
                    raise ValueError(f"{arm.name}: no link {i} (0..{len(arm.dh)})")
                self._manual_highlight[int(i)] = tuple(int(c) for c in color)  # type: ignore[assignment]
            self._repaint_highlight()
        self.share("highlight", self.manual_highlight)

    def clear_highlight(self) -> None:
        with self.lock:
            self._manual_highlight.clear()
            self._repaint_highlight()
        self.share("highlight", {})

    def frame_camera(self) -> None:
        """Point the camera at the whole arm (on a phone: in the upper part of the view)."""
        frame_camera(self.client, self.robot, upper=self.phone)

    def status(self, text: str) -> None:
        self._status_plain = text
        if self._status is not None and not self.closed:
            self._status.content = status_html(text, self._text_scale)

    def set_text_scale(self, scale: float) -> None:
        """Reading size of the notebook: 1.0 = 16 px text / 18 px math; the projector preset is larger."""
        self._text_scale = float(scale)
        self.status(self._status_plain)

    @property
    def text_scale(self) -> float:
        return self._text_scale

    @property
    def status_plain(self) -> str:
        """The status line's text (as given to :meth:`status`)."""
        return self._status_plain

    @property
    def status_text(self) -> str:
        """The status line's HTML (for tests)."""
        return self._status.content if self._status is not None else ""

    @property
    def status_widget(self):
        """The status line's viser handle (for tests that watch its messages on the wire)."""
        return self._status

    def set_follower(self, on: bool, *, notify: bool = False) -> None:
        """Presenter mode: make this tab follow (its controls disabled) or drive / work alone.
        ``notify``: run the ``on_role`` handlers even if ``follower`` is unchanged (the tab became
        or stopped being the presenter)."""
        with self.lock:
            if self._follower == bool(on) and not notify:
                return
            self._follower = bool(on)
            self._notify("role")

    # ------------------------------------------------------------------ presenter mode (app/presenter.py)
    def share(self, key: str, value: Any) -> None:
        """Hand ``value`` to every follower under ``key`` if this tab is the presenter (else nothing)."""
        if getattr(self.app, "presenter", None) is self:
            self.app.presenter_state.share(self, key, value)

    def receive(self, key: str, value: Any) -> None:
        """A follower: the presenter shared ``value`` under ``key`` (the core applies "overlays" and
        "highlight"; then every ``on_shared(key)`` handler runs)."""
        with self.lock:
            if self.closed or self._pose is None:
                return
            if key == "overlays":
                o = value
                dh_row = o.dh_row if o.dh_row is None or o.dh_row <= len(self.robot.dh) else None
                self.set_overlays(frames=o.frames, labels=o.labels, meshes=o.meshes, dh_row=dh_row)
            elif key == "highlight":
                self._manual_highlight = {int(i): tuple(c) for i, c in dict(value).items()}
                self._repaint_highlight()
            for fn in self._shared_handlers.get(key, ()):
                try:
                    fn(self, value)
                except Exception as exc:  # noqa: BLE001
                    self.report(exc, getattr(fn, "__qualname__", "view handler"))

    # ------------------------------------------------------------------ background work (app/jobs.py)
    def run_in_background(self, fn, *, on_done, timeout_s: float = 60.0, progress_text=None, on_error=None,
                          waits: bool = False):
        return self.jobs.run_in_background(fn, on_done=on_done, timeout_s=timeout_s, progress_text=progress_text,
                                           on_error=on_error, waits=waits)

    def run_in_worker(self, fn, *args, on_done, timeout_s: float = 60.0, progress_text=None, on_error=None):
        return self.jobs.run_in_worker(fn, *args, on_done=on_done, timeout_s=timeout_s, progress_text=progress_text,
                                       on_error=on_error)

    def call_worker(self, fn, *args, timeout_s: float, progress_text=None):
        return self.jobs.call_worker(fn, *args, timeout_s=timeout_s, progress_text=progress_text)

    def guard(self, fn: Callable) -> Callable:
        """``fn`` as a viser callback: an error goes to the status line (:meth:`app.jobs.Jobs.guard`),
        and afterwards the 3D labels are laid out again soon (a button, box or list may have drawn,
        shown or moved some)."""
        guarded = self.jobs.guard(fn)

        def callback(*args, **kwargs):
            try:
                return guarded(*args, **kwargs)
            finally:
                self.labels_moved()
        return callback

    def report(self, exc: BaseException, where: str) -> None:
        self.jobs.report(exc, where)

    def close(self) -> None:
        """The tab went away: drop pending work, stop the views' timers and threads."""
        self.closed = True
        self.jobs.close()
        self._notify("close")

    # ------------------------------------------------------------------ presenter (app/presenter.py)
    def follow(self, shared: Pose, *, slow: bool = False) -> None:
        """Show the presenter's pose (computed once for all followers): the frames that changed and
        the ``live`` handlers, in one message group; ``slow``: then the other pose handlers."""
        with self.lock:
            if self.closed or self._pose is None or self._pose.arm is not shared.arm:
                return
            moved = self._followed is not shared
            slow = slow and self._followed_slow is not shared
            if not moved and not slow:
                return
            self._pose = shared
            with self.client.atomic():
                if moved:
                    self._followed = shared
                    self.robot_scene.set_frame_poses(shared.frame_keys, shared.frame_pose)
                    if shared.near != self._auto_highlight:
                        self._auto_highlight = shared.near
                        self._repaint_highlight()
                    self._notify("live")
                if slow:
                    self._followed_slow = shared
                    self._last_throttled = time.monotonic()
                    self._notify("throttled")
                    self._notify("pose")

    def run_throttled(self) -> None:
        """The app's refresher thread: run the throttled handlers at the current pose (no-op once closed)."""
        with self.lock:
            if not self.closed and self._pose is not None:
                self._last_throttled = time.monotonic()
                with self.client.atomic():  # one message group, one wake of viser's event loop
                    self._notify("throttled")

    # ------------------------------------------------------------------ internals
    def _redraw_labels(self) -> None:
        """The page has loaded (its first notebook-tab report): send every 3D label built before
        again, since viser 1.1's page drops labels that arrive while it is still starting."""
        with self.client.atomic():
            if self._robot_scene is not None:
                self._robot_scene.redraw_labels(self.scene)
            for view in self.views.values():
                try:
                    view.redraw_labels()
                except Exception as exc:  # noqa: BLE001 - one view's labels must not stop the others'
                    log.debug("%s: labels not redrawn: %r", view.name, exc)

    def _need_pose(self) -> Pose:
        if self._pose is None:
            raise RuntimeError("session not built yet")
        return self._pose

    def _update(self, pose: Pose, *, throttled_now: bool = False) -> None:
        """The per-update path: N frame poses, the automatic highlight, the handlers."""
        self._pose = pose
        self._followed = self._followed_slow = None
        with self.client.atomic():
            self.robot_scene.set_frame_poses(pose.frame_keys, pose.frame_pose)
            if pose.near != self._auto_highlight:
                self._auto_highlight = pose.near
                self._repaint_highlight()
            self._notify("live")
            if throttled_now or time.monotonic() - self._last_throttled >= THROTTLE_S:
                self._last_throttled = time.monotonic()
                self._notify("throttled")
            else:
                self.app.throttled_due(self)
            self._notify("pose")  # in the same message group (one wake of viser's event loop per update)
        self.app.pose_changed(self, pose)

    def _repaint_highlight(self) -> None:
        sc = self.robot_scene
        sc.clear_highlight()
        by_color: dict[tuple, list[int]] = {}
        for i, c in self._manual_highlight.items():
            by_color.setdefault(c, []).append(i)
        lines: set[int] = set()
        for kind in self._auto_highlight:
            links, axes = singular_highlight(sc.arm, kind)
            by_color.setdefault(HIGHLIGHT, []).extend(links)
            lines.update(axes)
        for c, links in by_color.items():
            sc.highlight(links, c)
        sc.show_z_lines(lines)


_MOVES_LABELS = frozenset({"pose", "robot", "overlays", "tab"})
"""Events after which the 3D labels may stand elsewhere on screen (or others are shown)."""


# ---------------------------------------------------------------------- helpers for the views
def is_phone(width: int, height: int) -> bool:
    """Whether a canvas of ``width`` x ``height`` device pixels (the first camera message, before any
    panel is docked) is a phone's: viser then shows the panels as a bottom sheet.  The canvas counts
    device pixels (CSS px times up to the device pixel ratio, 2-3 on phones), so a tall portrait
    canvas up to three sheet-widths wide counts too.

    >>> is_phone(390, 844), is_phone(780, 1688), is_phone(1600, 1000), is_phone(1280, 720)
    (True, True, False, False)
    """
    if width <= 0:
        return False
    return width <= PHONE_MAX_PX or (width <= 3 * PHONE_MAX_PX and height >= 1.3 * width)


def dock_widths(width: int) -> tuple[int, int]:
    """(notebook, controls) widths in px for a window ``width`` px wide: the notebook ~37 %, the
    controls 20 % (at least CONTROLS_MIN_PX), and never less than 40 % left for the 3D view.

    >>> dock_widths(1600), dock_widths(1280), dock_widths(900)
    ((592, 320), (474, 280), (260, 280))
    """
    controls = max(CONTROLS_MIN_PX, round(CONTROLS_FRACTION * width))
    notebook = min(round(NOTEBOOK_FRACTION * width), round(0.6 * width) - controls)
    return max(notebook, 220), controls


def limits(arm: robots.Robot) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) joint limits, (n,) each, radians / metres (+-inf where none)."""
    lo, hi = [], []
    for i in arm.joint_rows:
        lim = arm.dh[i].limits
        lo.append(-math.inf if lim is None else lim[0])
        hi.append(math.inf if lim is None else lim[1])
    return np.array(lo), np.array(hi)


def status_html(text: str, scale: float = 1.0) -> str:
    """The status line's HTML: one line of plain text, indented like the widgets above and below.
    It also carries the notebook's reading scale (``--dh-scale``, see ``app.mathview.CSS``): the
    status line is always on the page, so the scale applies to every tab of the notebook."""
    import html  # noqa: PLC0415

    style = f"<style>:root{{--dh-scale:{scale:g}}}</style>" if scale != 1.0 else ""
    return f"{style}<div style='font-size:0.85em;padding:2px 9px'>{html.escape(text.replace(chr(10), ' '))}</div>"
