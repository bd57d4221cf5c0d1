"""The GUI of a tab: built once per tab (shared panels) and once per robot (sliders, matrices).

Layout, top to bottom (labels are what the browser tests look for):

    Robot [dropdown: robots.names()]          Presenter token [text]   (only with --presenter)
    status line
    Joints (folder): one slider per joint "q5 (wrist 2) [deg]", buttons Home / Zero / Random,
                     checkbox "Drag end effector (IK)"
    Singularity (folder): "det J = ... · manipulability = ..." and either
                     "singular — wrist singularity: sin q5 = 0.01" or "regular pose · closest factor: ..."
    tabs: Jacobian | Matrices | View | (lesson / dynamics tabs)
      Jacobian: numeric J, "Jump to <kind> singularity" buttons, "Derive det J (symbolic)"
      Matrices: DH table, dropdown "Matrix Aᵢ" (A₁..A_N), numeric A_i and T_0^N,
                button "Derive symbolic A_i, T, J"
      View:     checkboxes "Frames", "Labels", "Meshes", dropdown "DH parameters of row"
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

import robots

from . import mathview

if TYPE_CHECKING:  # pragma: no cover
    from .session import RobotView, Session

__all__ = ["RobotPanels", "SharedPanels", "build_robot_panels", "build_shared_panels", "show_robot_panels"]

SYMBOLIC_TIMEOUT_S = 300.0


@dataclass
class SharedPanels:
    """Widgets that exist once per tab."""

    robot: Any
    token: Any | None
    status: Any
    joints: Any
    home: Any
    zero: Any
    random: Any
    ik: Any
    readout_slot: Any
    tabs: Any
    jac_tab: Any
    mat_tab: Any
    view_tab: Any
    show_frames: Any
    show_labels: Any
    show_meshes: Any


@dataclass
class RobotPanels:
    """Widgets of one robot in one tab (hidden while another robot is shown)."""

    sliders: list
    readout: Any
    numeric_J: Any
    jump_buttons: list
    det_button: Any
    symbolic_det: Any
    dh_table: Any
    row: Any
    numeric_A: Any
    numeric_T: Any
    sym_button: Any
    symbolic_A: Any
    symbolic_T: Any
    symbolic_J: Any
    dh_row: Any
    all: list = field(default_factory=list)
    always_hidden: set = field(default_factory=set)
    """ids of widgets this robot never shows (e.g. "Derive det J" for a non-square J)."""
    symbolic: tuple | None = None
    """(A_i blocks, T, J) once derived."""

    def selected_row(self) -> int:
        return a_index(self.row.value)


_TO_SUBSCRIPT = str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉")
_FROM_SUBSCRIPT = str.maketrans("₀₁₂₃₄₅₆₇₈₉", "0123456789")


def a_name(i: int) -> str:
    """ "A₆": the dropdown's name of A_i, with a Unicode subscript (dropdowns cannot show MathML).

    >>> a_name(12), a_index(a_name(12))
    ('A₁₂', 12)
    """
    return "A" + str(i).translate(_TO_SUBSCRIPT)


def a_index(name: str) -> int:
    """The row i of a dropdown name made by :func:`a_name`."""
    return int(name[1:].translate(_FROM_SUBSCRIPT))


def build_shared_panels(session: "Session", *, presenter_mode: bool) -> SharedPanels:
    gui = session.gui
    g = session._guard
    robot = gui.add_dropdown("Robot", tuple(robots.names()), initial_value=robots.names()[0])
    token = gui.add_text("Presenter token", "", hint="Type the token printed in the terminal to drive every tab") \
        if presenter_mode else None
    status = gui.add_html(status_html("Ready."))
    joints = gui.add_folder("Joints")
    with joints:
        home = gui.add_button("Home", order=1000)
        zero = gui.add_button("Zero", order=1001)
        rnd = gui.add_button("Random", order=1002)
        ik = gui.add_checkbox("Drag end effector (IK)", False, order=1003,
                              hint="Show a gizmo at the tool; dragging it solves inverse kinematics")
    readout_slot = gui.add_folder("Singularity", expand_by_default=True)
    tabs = gui.add_tab_group()
    jac_tab = tabs.add_tab("Jacobian")
    mat_tab = tabs.add_tab("Matrices")
    view_tab = tabs.add_tab("View")
    with view_tab:
        show_frames = gui.add_checkbox("Frames", True, hint="DH frames {0}..{N}: x red, y green, z blue")
        show_labels = gui.add_checkbox("Labels", True)
        show_meshes = gui.add_checkbox("Meshes", True)
    p = SharedPanels(robot, token, status, joints, home, zero, rnd, ik, readout_slot, tabs, jac_tab, mat_tab,
                     view_tab, show_frames, show_labels, show_meshes)

    @robot.on_update
    @g
    def _(_event) -> None:
        if not session._syncing and not session.follower:
            chosen = robot.value
            view = session.views.get(chosen)
            session.set_robot(view.arm if view is not None else chosen)

    home.on_click(g(lambda _e: session.on_button("home")))
    zero.on_click(g(lambda _e: session.on_button("zero")))
    rnd.on_click(g(lambda _e: session.on_button("random")))
    ik.on_update(g(lambda _e: session.on_ik_toggle(ik.value)))
    for box in (show_frames, show_labels, show_meshes):
        box.on_update(g(lambda _e: session.on_overlay_widget()))
    if token is not None:
        token.on_update(g(lambda _e: session.app.try_presenter(session, token.value)))
    return p


def build_robot_panels(session: "Session", view: "RobotView") -> RobotPanels:
    """Sliders, readout and matrix widgets for one robot, inside the shared containers."""
    gui = session.gui
    g = session._guard
    arm = view.arm
    sp = session.shared
    assert sp is not None
    sliders = []
    with sp.joints:
        for k, i in enumerate(arm.joint_rows):
            row = arm.dh[i]
            lo, hi = row.limits if row.limits else ((-3.14159, 3.14159) if row.joint == "R" else (-1.0, 1.0))
            if row.joint == "R":
                label, lo_d, hi_d, step, value = f"{arm.joint_labels[k]} [deg]", _deg(lo), _deg(hi), 0.1, _deg(view.q[k])
            else:
                label, lo_d, hi_d, step, value = f"{arm.joint_labels[k]} [m]", lo, hi, 0.001, float(view.q[k])
            s = gui.add_slider(label, min=round(lo_d, 6), max=round(hi_d, 6), step=step, initial_value=round(value, 4),
                               order=k)
            s.on_update(g(lambda _e, k=k, s=s: session.on_slider(k, s.value)))
            sliders.append(s)
    with sp.readout_slot:
        readout = gui.add_html("")
    with sp.jac_tab:
        numeric_J = gui.add_html("")
        jump_buttons = []
        for f in arm.singularities:
            b = gui.add_button(f"Jump to {f.kind} singularity", hint=f.description)
            b.on_click(g(lambda _e, f=f: session.on_jump(f)))
            jump_buttons.append(b)
        square = len(arm.task_rows) == arm.n
        det_button = gui.add_button("Derive det J (symbolic)", visible=square)
        symbolic_det = gui.add_html("" if square else mathview.wrap(
            "", f"The task Jacobian is {len(arm.task_rows)} × {arm.n}: not square, so no det J. The readout "
                "shows the manipulability √det(JᵀJ) (the product of the singular values) instead."))
    with sp.mat_tab:
        dh_table = gui.add_html(mathview.wrap("DH table (standard DH)", "<i>loading…</i>"))
        row = gui.add_dropdown("Matrix Aᵢ", tuple(a_name(i) for i in range(1, len(arm.dh) + 1)),
                               initial_value=a_name(len(arm.dh)))
        numeric_A = gui.add_html("")
        numeric_T = gui.add_html("")
        sym_button = gui.add_button("Derive symbolic A_i, T, J")
        symbolic_A = gui.add_html("")
        symbolic_T = gui.add_html("")
        symbolic_J = gui.add_html("")
    with sp.view_tab:
        dh_row = gui.add_dropdown("DH parameters of row", ("none",) + tuple(f"row {i}" for i in range(1, len(arm.dh) + 1)),
                                  initial_value="none", hint="Draw d_i along z_(i-1) and a_i along x_i")
    p = RobotPanels(sliders, readout, numeric_J, jump_buttons, det_button, symbolic_det, dh_table, row, numeric_A,
                    numeric_T, sym_button, symbolic_A, symbolic_T, symbolic_J, dh_row)
    if not square:
        p.always_hidden.add(id(det_button))
    p.all = [*sliders, readout, numeric_J, *jump_buttons, det_button, symbolic_det, dh_table, row, numeric_A,
             numeric_T, sym_button, symbolic_A, symbolic_T, symbolic_J, dh_row]

    def on_row(_e) -> None:
        with session.lock:
            session._update_matrices(None)
            _show_symbolic(p, arm)
    row.on_update(g(on_row))
    dh_row.on_update(g(lambda _e: session.on_overlay_widget()))

    def show_frames(result) -> None:
        p.symbolic = result
        _show_symbolic(p, arm)

    sym_button.on_click(g(_derivation(session, arm, sym_button, symbolic_A, "Symbolic", "A_i, T, J",
                                      mathview.symbolic_frames_html, show_frames)))
    det_button.on_click(g(_derivation(session, arm, det_button, symbolic_det, "det J", "det J",
                                      mathview.symbolic_det_html,
                                      lambda body: setattr(symbolic_det, "content",
                                                           mathview.wrap("det J (factored)", body)))))

    def table_done(body: str) -> None:
        dh_table.content = mathview.wrap("DH table (standard DH)", body)
    session.run_in_background(lambda: mathview.dh_table_html(arm), on_done=table_done, timeout_s=60.0)
    return p


def _derivation(session: "Session", arm: robots.Robot, button, slot, title: str, what: str,
                fn: Callable[[robots.Robot], Any], show: Callable[[Any], None]) -> Callable[[Any], None]:
    """The click handler of a "Derive ..." button: ``fn(arm)`` in a worker process (the button is
    disabled and ``slot`` says "deriving…" meanwhile), then ``show(result)``; a failure or the time
    limit shows in ``slot`` and the status line."""
    def start(_event) -> None:
        button.disabled = True
        slot.content = mathview.wrap(title, "<i>deriving… (in the background; the UR5 takes a few seconds)</i>")

        def done(result) -> None:
            show(result)
            button.disabled = False

        def failed(exc: BaseException) -> None:
            button.disabled = False
            slot.content = mathview.wrap(title, f"<i>failed: {html.escape(str(exc))}</i>")
            session.status(f"Symbolic {what} failed: {exc}")

        session.run_in_worker(fn, arm, on_done=done, on_error=failed, timeout_s=SYMBOLIC_TIMEOUT_S,
                              progress_text=f"Deriving {what} of {arm.name}…")
    return start


def _show_symbolic(p: RobotPanels, arm: robots.Robot) -> None:
    if p.symbolic is None:
        return
    A, T, J = p.symbolic
    row = p.selected_row()
    N = len(arm.dh)
    p.symbolic_A.content = mathview.wrap(mathview.A_title(row, "symbolic"), A[row - 1])
    p.symbolic_T.content = mathview.wrap(mathview.T_title(N, "symbolic"), T)
    p.symbolic_J.content = mathview.wrap(mathview.J_title(N, "symbolic"), J)


def show_robot_panels(p: RobotPanels, visible: bool) -> None:
    for h in p.all:
        h.visible = visible and id(h) not in p.always_hidden


def _deg(x: float) -> float:
    return float(x) * 180.0 / 3.141592653589793


def status_html(text: str) -> str:
    """The status line's HTML: one line of plain text, indented like the widgets above and below."""
    return f"<div style='font-size:0.85em;padding:2px 9px'>{html.escape(text.replace(chr(10), ' '))}</div>"
