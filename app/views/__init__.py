"""The views of a tab: one module per panel, each a class over the public session API.

=====================  ==========================================================  ===========
view (``name``)        what it shows                                               where
=====================  ==========================================================  ===========
``controls``           robot selector, joint sliders, Home/Zero/Random, det J      controls
                       readout, "Jump to ... singularity" (``controls.py``)
``ik``                 "Drag end effector (IK)" and its gizmo (``ik.py``)          controls, 3D
``overlays``           Frames / Labels / Meshes, DH parameters of a row            controls
                       (``overlays.py``)
``lesson``             lessons, exercises, answers, feedback (``lessons.py``)      notebook
``derivation``         the whole Euler-Lagrange derivation (``derivation.py``)     notebook
``matrices``           DH table, A_i, T_0^N, J numeric and symbolic, det J         notebook
                       (``matrices.py``)
``drives``             the three 2R drives and the instructor's D(q), V(q)         notebook, 3D
                       (``drives.py``)
``simulation``         torques, Play / Pause / Reset, energy plot                  controls
                       (``simulation.py``)
``classroom``          presenter mode: token, "Follow the presenter", the           controls,
                       presenter's Class tab (overview, ask the class, course),     notebook,
                       a follower's question window (``classroom.py``)              floating
``ik_ghosts``          every analytic IK solution as a ghost arm, their branches,  controls, 3D
                       "The robot is in" picker (``ik_ghosts.py``)
``ellipsoids``         velocity / force ellipsoids at the tool, F and τ = J_vᵀ F    controls, 3D
                       (``ellipsoids.py``)
``dh_convention``      the frames of the modified (Craig) table, the other table   controls, 3D
                       (``dh_convention.py``)
``trajectory``         cubic / quintic plans, computed-torque runs, error plots    notebook
                       (``trajectory.py``)
=====================  ==========================================================  ===========

The app builds :data:`VIEWS` in this order for every tab (``app.server``); a view that fails to
build shows its error in a notebook tab of its own and the rest of the tab works.  The Derivation,
Matrices, Drives and Trajectory views set ``View.lazy_tab``: their tab is in the notebook from the
start, and the view is made when the page first shows it.  How to write
one: see ``app/session.py`` ("Adding a view").
"""

from __future__ import annotations

import importlib
from functools import lru_cache
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:  # pragma: no cover
    from ..session import Session

__all__ = ["VIEWS", "View", "load_view"]

VIEWS = (
    "app.views.classroom:ClassroomView",  # first: a tab holding joint sliders holds the token field
    "app.views.controls:ControlsView",
    "app.views.ik:IkView",
    "app.views.overlays:OverlaysView",
    "app.views.lessons:LessonView",
    "app.views.derivation:DerivationView",
    "app.views.matrices:MatricesView",
    "app.views.drives:DrivesView",
    "app.views.simulation:SimulationView",
    "app.views.ik_ghosts:IkGhostsView",
    "app.views.ellipsoids:EllipsoidsView",
    "app.views.dh_convention:DhConventionView",
    "app.views.trajectory:TrajectoryView",
)
"""``module:Class`` of every view, in build order (notebook tabs appear in this order)."""


class View:
    """Base of every view: the session it belongs to and a registry of its own scene nodes.

    Subclasses set ``name``, build in ``__init__`` and subscribe their handlers there
    (``session.on_pose(self.show_pose)``); ``remove()`` removes what they built.
    """

    name = "view"
    lazy_tab: str | None = None
    """The title of the notebook tab that holds this view's whole UI, if it does: the app then makes
    the view when the page first shows that tab, or when ``session.views[name]`` asks for it
    (``app.session.Views``).  Its ``__init__`` runs then, at the robot and pose of that moment."""

    def __init__(self, session: "Session") -> None:
        self.session = session
        self.scene_nodes: dict[str, object] = {}
        """This view's scene nodes by their own key (one thing per key), under ``/views/<name>/``."""

    def node_path(self, key: str) -> str:
        return f"/views/{self.name}/{key}"

    def locked(self, fn: Callable) -> Callable:
        """``fn`` as a viser callback run under the session lock: an input error (a formula that does
        not parse, a job's :class:`app.jobs.UserError`) goes to :meth:`show_error`, any other error
        to the status line (``session.report``), never to the browser."""
        from ..dyn_model import InputError  # noqa: PLC0415  (views import after the core)
        from ..jobs import UserError  # noqa: PLC0415

        lock = self.session.lock

        def run(*args, **kwargs):
            try:
                with lock:
                    return fn(*args, **kwargs)
            except (InputError, UserError) as exc:
                self.show_error(str(exc))
            except Exception as exc:  # noqa: BLE001
                self.session.report(exc, f"{self.name} view")
        return run

    def show_error(self, text: str) -> None:
        """Say what was wrong with the user's input (default: the status line); views with a message
        line of their own override it."""
        self.session.status(text)

    def remove_scene_nodes(self) -> None:
        """Remove every scene node this view drew (a robot switch, or the view going away)."""
        for handle in reversed(list(self.scene_nodes.values())):
            try:
                handle.remove()
            except Exception:  # noqa: BLE001 - already gone with the tab
                pass
        self.scene_nodes.clear()

    def redraw_labels(self) -> None:
        """Send this view's 3D labels again (see ``app.scene.RobotScene.redraw_labels``: a page that
        was still starting dropped them); called once per tab, when its page reports it has loaded."""
        from ..scene import is_label, redrawn_label  # noqa: PLC0415

        for key, handle in list(self.scene_nodes.items()):
            if is_label(handle):
                self.scene_nodes[key] = redrawn_label(self.session.scene, handle)

    def remove(self) -> None:
        self.remove_scene_nodes()


@lru_cache(maxsize=None)
def load_view(spec: str):
    """The class named by ``"module:Class"`` (imported once)."""
    module_name, _, cls_name = spec.partition(":")
    return getattr(importlib.import_module(module_name), cls_name)
