"""The Matrices tab of the notebook: the DH table, A_i, T_0^N and J, numeric at the pose and symbolic.

Top to bottom: the DH table (MathML, prepared in the background), the dropdown "Matrix Aᵢ"
(A₁..A_N), numeric A_i, T_0^N and J at the current pose (re-rendered at most every
``THROTTLE_S`` while the arm moves, shared by the followers of a presenter), "Jump to" lives in
the controls; "Derive symbolic A_i, T, J" and "Derive det J (symbolic)" run in a worker process.
"""

from __future__ import annotations

import html
from typing import Any, Callable

import robots

from .. import mathview
from ..session import Pose, Session
from . import View

__all__ = ["MatricesView", "a_index", "a_name", "numeric_texts"]

SYMBOLIC_TIMEOUT_S = 300.0
TAB = "Matrices"
"""This view's notebook tab: its numbers at the pose follow the arm only while the page shows it."""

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


def numeric_texts(pose: Pose, row: int) -> dict[str, str]:
    """HTML of the numeric A_row, T_0^N and J at ``pose`` (keys "A", "T", "J"), cached per pose."""
    def compute():
        T = pose.kin.frames
        A = robots.rigid_inverse(T[row - 1]) @ T[row]
        N = len(pose.arm.dh)
        return {"A": mathview.matrix_html(mathview.A_title(row, "numeric, current pose"), A),
                "T": mathview.matrix_html(mathview.T_title(N, "numeric, current pose"), T[-1]),
                "J": mathview.matrix_html(mathview.J_title(N, "numeric"), pose.kin.jacobian)}
    return pose.cached(("matrices", row), compute)


class MatricesView(View):
    name = "matrices"
    lazy_tab = TAB

    def __init__(self, session: Session) -> None:
        super().__init__(session)
        gui, g = session.gui, session.guard
        self.symbolic: tuple | None = None
        """(A_i blocks, T, J) of the current robot once derived."""
        self._sent: dict[str, str] = {}
        self._stale = False
        self._arm = None
        self.tab = session.notebook_tab(TAB)
        with self.tab:
            self.dh_table = gui.add_html("")
            self.row = gui.add_dropdown("Matrix Aᵢ", (a_name(1),), initial_value=a_name(1))
            self.numeric_A = gui.add_html("")
            self.numeric_T = gui.add_html("")
            self.numeric_J = gui.add_html("")
            self.sym_button = gui.add_button("Derive symbolic Aᵢ, T, J")
            self.symbolic_A = gui.add_html("")
            self.symbolic_T = gui.add_html("")
            self.symbolic_J = gui.add_html("")
            self.det_button = gui.add_button("Derive det J (symbolic)")
            self.symbolic_det = gui.add_html("")
        self.row.on_update(g(self.choose_row))
        self.sym_button.on_click(g(self._derivation(self.sym_button, self.symbolic_A, "Symbolic", "Aᵢ, T, J",
                                                    mathview.symbolic_frames_html, self.show_symbolic)))
        self.det_button.on_click(g(self._derivation(self.det_button, self.symbolic_det, "det J", "det J",
                                                    mathview.symbolic_det_html, self.show_det)))
        session.on_robot(self.show_robot)
        session.on_pose(self.show_numeric, throttled=True)
        session.on_tab(self._tab_changed)
        self.show_robot(session)
        self.show_numeric(session)

    def selected_row(self) -> int:
        return a_index(self.row.value)

    # ------------------------------------------------------------------ handlers
    def show_robot(self, session: Session) -> None:
        arm = self._arm = session.robot
        N = len(arm.dh)
        self.symbolic = None
        self.row.options = tuple(a_name(i) for i in range(1, N + 1))
        self.row.value = a_name(N)
        for h in (self.symbolic_A, self.symbolic_T, self.symbolic_J):
            h.content = ""
        square = len(arm.task_rows) == arm.n
        self.det_button.visible = square
        self.det_button.disabled = self.sym_button.disabled = False
        self.symbolic_det.content = "" if square else mathview.wrap(
            "", f"The task Jacobian is {len(arm.task_rows)} × {arm.n}: not square, so no det J. The readout "
                "shows the manipulability √det(JᵀJ) (the product of the singular values) instead.")
        self.dh_table.content = mathview.wrap("DH table (standard DH)", "<i>loading…</i>")

        def table_done(body: str) -> None:
            if self._arm is arm:
                self.dh_table.content = mathview.wrap("DH table (standard DH)", body)
        session.run_in_background(lambda: mathview.dh_table_html(arm), on_done=table_done, timeout_s=60.0)

    def show_numeric(self, session: Session) -> None:
        """Numeric A_i, T, J at the session's pose (throttled while the arm moves); while the page
        shows another notebook tab they wait, and are brought up to date when this one is opened."""
        if not session.showing(TAB):
            self._stale = True
            return
        self._stale = False
        self.render(session.pose)

    def _tab_changed(self, session: Session) -> None:
        if self._stale and session.showing(TAB):
            self.show_numeric(session)

    def render(self, pose: Pose) -> None:
        """Numeric A_i, T, J at ``pose``; a widget is re-sent only when its text changed."""
        texts = numeric_texts(pose, self.selected_row())
        for key, handle in (("A", self.numeric_A), ("T", self.numeric_T), ("J", self.numeric_J)):
            if self._sent.get(key) != texts[key]:
                self._sent[key] = texts[key]
                handle.content = texts[key]

    def choose_row(self, _event=None) -> None:
        with self.session.lock:
            self.show_numeric(self.session)
            self._show_symbolic_row()

    def show_symbolic(self, result) -> None:
        self.symbolic = result
        self._show_symbolic_row()

    def show_det(self, body: str) -> None:
        self.symbolic_det.content = mathview.wrap("det J (factored)", body)

    def _show_symbolic_row(self) -> None:
        if self.symbolic is None:
            return
        A, T, J = self.symbolic
        row = self.selected_row()
        N = len(self.session.robot.dh)
        self.symbolic_A.content = mathview.wrap(mathview.A_title(row, "symbolic"), A[row - 1], name="symbolic-A")
        self.symbolic_T.content = mathview.wrap(mathview.T_title(N, "symbolic"), T, name="symbolic-T")
        self.symbolic_J.content = mathview.wrap(mathview.J_title(N, "symbolic"), J, name="symbolic-J")

    def _derivation(self, button, slot, title: str, what: str, fn: Callable[[robots.Robot], Any],
                    show: Callable[[Any], None]) -> Callable[[Any], None]:
        """The click handler of a "Derive ..." button: ``fn(arm)`` in a worker process (the button
        disabled and ``slot`` saying "deriving…" meanwhile), then ``show(result)``."""
        session = self.session

        def start(_event) -> None:
            arm = session.robot
            button.disabled = True
            slot.content = mathview.wrap(title, "<i>deriving… (in the background; the UR5 takes a few seconds)</i>")

            def done(result) -> None:
                button.disabled = False
                if session.robot is arm:
                    show(result)

            def failed(exc: BaseException) -> None:
                button.disabled = False
                slot.content = mathview.wrap(title, f"<i>failed: {html.escape(str(exc))}</i>")
                session.status(f"Symbolic {what} failed: {exc}")

            session.run_in_worker(fn, arm, on_done=done, on_error=failed, timeout_s=SYMBOLIC_TIMEOUT_S,
                                  progress_text=f"Deriving {what} of {arm.name}…")
        return start

    def remove(self) -> None:
        self.tab.remove()
        super().remove()
