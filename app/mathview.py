"""MathML strings for the panels: numeric matrices (cheap, per update) and symbolic ones (cached).

viser's markdown renders no LaTeX, but Chromium renders MathML natively, so every matrix is sent
as ``<math display="block">`` through ``gui.add_html``.  The formatting lives in
``robots.printing`` (shared with the lessons); this module only adds the app's caching and a
fast numeric path: a slider update re-renders a matrix only when its rounded text changes.
"""

from __future__ import annotations

import html
from functools import lru_cache

import numpy as np

import robots

__all__ = [
    "A_title",
    "J_title",
    "T_title",
    "det_unit",
    "dh_table_html",
    "matrix_html",
    "numeric_matrix",
    "symbolic_frames_html",
    "symbolic_det_html",
    "wrap",
]

_STYLE = "font-size: 0.82em; overflow-x: auto; max-width: 100%;"
_MATH_FONTS = "'DejaVu Math TeX Gyre', 'STIX Two Math', 'Latin Modern Math', math"
_MATH_STYLE = f' style="font-family: {_MATH_FONTS}"'
_MATH_CSS = f"<style>math {{ font-family: {_MATH_FONTS}; }}</style>"
"""An OpenType MATH font makes the brackets stretch (Debian: fonts-dejavu-extra)."""


def wrap(title: str, body: str) -> str:
    """A small titled block for ``gui.add_html`` (a plain-text title is escaped; a title that is
    already HTML, from :func:`A_title` and friends, is kept)."""
    if title and not title.startswith("<"):
        title = html.escape(title)
    head = f"<div style='font-weight:600;margin:4px 0 2px 0'>{title}</div>" if title else ""
    return f"<div style='{_STYLE}'>{_MATH_CSS}{head}{body}</div>"


def _inline(mathml: str, note: str) -> str:
    return (f"<span><math{_MATH_STYLE}>{mathml}</math>"
            + (f" <span style='font-weight:400'>({html.escape(note)})</span>" if note else "") + "</span>")


def A_title(i: int, note: str = "") -> str:
    """Title "A_i (note)" with a MathML subscript."""
    return _inline(f"<msub><mi>A</mi><mn>{i}</mn></msub>", note)


def T_title(n: int, note: str = "") -> str:
    """Title "T_0^n (note)"."""
    return _inline(f"<msubsup><mi>T</mi><mn>0</mn><mn>{n}</mn></msubsup>", note)


def J_title(n: int, note: str = "") -> str:
    """Title "J (note; rows [v; omega], base frame, at o_n)"."""
    extra = f"{note}; rows [v; ω], base frame, reference point o{n}" if note else ""
    return _inline("<mi>J</mi>", extra)


def numeric_matrix(M: np.ndarray, digits: int = 3) -> str:
    """MathML of a numeric matrix (``robots.printing.numeric_matrix_mathml``: ~25 us for a 6x6)."""
    from robots import printing  # noqa: PLC0415  (sympy: imported on first use, then cached)

    return printing.numeric_matrix_mathml(M, digits)


def matrix_html(title: str, M: np.ndarray, digits: int = 3) -> str:
    return wrap(title, numeric_matrix(M, digits))


def det_unit(arm: robots.Robot) -> str:
    """Unit of det J on the task rows: m^k for k linear-velocity rows (all joints revolute)."""
    if any(t != "R" for t in arm.joint_types):
        return ""
    k = sum(1 for r in arm.task_rows if r.startswith("v"))
    return {0: "", 1: "m", 2: "m²", 3: "m³"}.get(k, f"m^{k}")


# --------------------------------------------------------------------------- symbolic (cached)
def _printing():
    from robots import printing  # noqa: PLC0415  (sympy: imported on demand)

    return printing


@lru_cache(maxsize=None)
def dh_table_html(arm: robots.Robot, symbolic: bool = True) -> str:
    """The DH table as MathML (symbolic: parameter names; numeric: default values)."""
    return _printing().dh_table_mathml(arm, symbolic=symbolic)


def _sym_mathml(expr) -> str:
    return _printing().mathml(expr)


@lru_cache(maxsize=None)
def symbolic_frames_html(arm: robots.Robot) -> tuple[tuple[str, ...], str, str]:
    """(A_1..A_N, T_0^N, J) as MathML blocks; slow for the UR5 (seconds): run in the background."""
    from robots import symbolic  # noqa: PLC0415

    A = tuple(_sym_mathml(M) for M in symbolic.dh_matrices(arm))
    T = _sym_mathml(symbolic.frames(arm)[-1])
    J = _sym_mathml(symbolic.jacobian(arm))
    return A, T, J


@lru_cache(maxsize=None)
def symbolic_det_html(arm: robots.Robot) -> str:
    """det J on the task rows, factored (``robots.symbolic.det_jacobian``), as MathML; seconds for the UR5."""
    from robots import symbolic  # noqa: PLC0415

    return _sym_mathml(symbolic.det_jacobian(arm))
