"""MathML strings for the panels: numeric matrices (cheap, per update) and symbolic ones (cached).

viser's markdown renders no LaTeX, but Chromium renders MathML natively, so every matrix is sent
as ``<math display="block">`` through ``gui.add_html``.  The formatting lives in
``robots.printing`` (shared with the lessons); this module only adds the app's caching and a
fast numeric path: a slider update re-renders a matrix only when its rounded text changes.
"""

from __future__ import annotations

import html
import re
from functools import lru_cache

import numpy as np

import robots

__all__ = [
    "CSS",
    "A_title",
    "J_title",
    "T_title",
    "dh_table_html",
    "note",
    "matrix_html",
    "numeric_matrix",
    "symbolic_frames_html",
    "symbolic_det_html",
    "text_block",
    "wrap",
]

_MATH_FONTS = "'DejaVu Math TeX Gyre', 'STIX Two Math', 'Latin Modern Math', math"
_MATH_STYLE = f' style="font-family: {_MATH_FONTS}"'
CSS = ("<style>"
       ".dh-text{font-size:calc(16px * var(--dh-scale, 1));line-height:1.5;overflow-wrap:anywhere;padding:0 10px}"
       ".dh-text h3{font-size:1.15em}"
       ".dh-math{font-size:calc(18px * var(--dh-scale, 1));overflow-x:auto;overflow-y:hidden;max-width:100%;"
       "padding:2px 0 6px 0}"
       f"math{{font-family:{_MATH_FONTS};font-size:1em}}"
       ".dh-math math[display=block]{margin:4px 0}"
       ".dh-title{font-weight:600;margin:6px 0 2px 0}"
       ".dh-wrap{display:inline-block;max-width:100%;padding-left:2em;text-indent:-2em;white-space:normal}"
       ".dh-wrap math{text-indent:0}"
       ".dh-step{border-top:1px solid #e3e6ea;padding-top:4px;margin-top:8px}"
       ".dh-step.dh-current{border-left:4px solid #f59f00;padding-left:8px;background:#fff8e6}"
       "</style>")
"""The notebook's stylesheet (sent with every block: a tab's HTML may be the only one mounted).
Text 16 px, math 18 px, both times ``--dh-scale`` (the projector preset sets it); a wide formula
scrolls sideways inside its own box; an OpenType MATH font makes the brackets stretch
(Debian: fonts-dejavu-extra)."""


def wrap(title: str, body: str, *, name: str = "") -> str:
    """A titled math block for ``gui.add_html``: the title over ``body`` in a box that scrolls
    sideways when the formula is wider than the notebook (a plain-text title is escaped; a title
    that is already HTML, from :func:`A_title` and friends, is kept).  ``name``: a ``data-name``
    attribute for finding the block in the page (tests)."""
    if title and not title.startswith("<"):
        title = html.escape(title)
    head = f"<div class='dh-title'>{title}</div>" if title else ""
    attr = f" data-name='{html.escape(name)}'" if name else ""
    return f"<div class='dh-text'{attr}>{CSS}{head}<div class='dh-math'>{body}</div></div>"


_TAG = re.compile(r"<(/?)([A-Za-z]+)\b[^>]*?(/?)>")
_LINE = re.compile(r"(<math\b[^>]*display=\"inline\"[^>]*>)<mrow>(.*?)</mrow></math>", re.DOTALL)
_PLUS_MINUS = ("<mo>&#x0002B;</mo>", "<mo>&#x02212;</mo>", "<mo>+</mo>", "<mo>-</mo>", "<mo>−</mo>")


def _children(body: str) -> list[str]:
    """The top-level elements of ``body`` (the children of one ``<mrow>``), as markup."""
    out, depth, start = [], 0, 0
    for m in _TAG.finditer(body):
        closing, self_closing = m.group(1) == "/", m.group(3) == "/"
        if depth == 0 and not closing:
            start = m.start()
        if not self_closing:
            depth += -1 if closing else 1
        if depth == 0:
            out.append(body[start:m.end()])
    return out


_FENCED = re.compile(r"^<mrow><mo\b[^>]*form=\"prefix\"[^>]*>.*<mo\b[^>]*form=\"postfix\"[^>]*>[^<]*</mo></mrow>$",
                     re.DOTALL)
"""A bracketed group: an ``<mrow>`` opened by a prefix fence and closed by a postfix one."""


def _open_brackets(body: str) -> str:
    """``body`` with each top-level bracketed group ``(a + b)`` opened into its parent row, so that
    a long sum inside brackets can break too (the brackets stay, as operators of the row)."""
    return "".join(k[len("<mrow>"):-len("</mrow>")] if _FENCED.match(k) else k for k in _children(body))


def _top_level_terms(body: str) -> list[str]:
    """``body`` (the children of one ``<mrow>``) cut before every binary + / − at its top level (not
    inside fractions or scripts; brackets are opened first; a sign right after another operator is
    unary)."""
    body = _open_brackets(body)
    cuts, depth, previous_mo = [0], 0, True
    for m in _TAG.finditer(body):
        closing, self_closing = m.group(1) == "/", m.group(3) == "/"
        if depth == 0 and not closing:
            if any(body.startswith(op, m.start()) for op in _PLUS_MINUS) and not previous_mo:
                cuts.append(m.start())
            previous_mo = m.group(2) == "mo"
        if self_closing:
            continue
        depth += -1 if closing else 1
    cuts.append(len(body))
    return [body[a:b] for a, b in zip(cuts, cuts[1:]) if body[a:b]]


def breakable(mathml: str, *, min_terms: int = 3) -> str:
    """A derivation line that may wrap: Chromium's MathML has no line breaking, so every inline
    ``<math><mrow>…</mrow></math>`` line with at least ``min_terms`` top-level terms becomes one
    ``<math>`` per term (the sign leading), which the browser wraps like words at the box width,
    continuation lines indented.  Brackets stay whole; a matrix is left alone (it scrolls in its box).

    >>> one = '<math display="inline"><mrow><mi>a</mi><mo>+</mo><mi>b</mi><mo>-</mo><mi>c</mi></mrow></math>'
    >>> breakable(one).count("<math")
    3
    >>> '<mo form="infix">-</mo><mi>c</mi>' in breakable(one)
    True
    """
    def one(m: re.Match) -> str:
        head, body = m.group(1), m.group(2)
        if "<mtable" in body:
            return m.group(0)
        terms = _top_level_terms(body)
        if len(terms) < min_terms:
            return m.group(0)
        terms = terms[:1] + [re.sub(r"^<mo>", '<mo form="infix">', t) for t in terms[1:]]  # spaced as in the sum
        pieces = " ".join(f"{head}<mrow>{t}</mrow></math>" for t in terms)
        return f"<span class='dh-wrap'>{pieces}</span>"
    return _LINE.sub(one, mathml)


def text_block(body: str) -> str:
    """Prose (with inline math) at the notebook's reading size."""
    return f"<div class='dh-text'>{CSS}{body}</div>"


ERROR_COLOR = "#c62828"
NOTE_COLOR = "#37474f"


def note(text: str, *, error: bool = False, color: str | None = None, size: float = 0.9,
         block: bool = True) -> str:
    """A one-line message in a view (escaped plain text, red when ``error``): "Deriving…", "Zero
    torque, no friction…".  ``block``: at the notebook's reading size (:func:`text_block`); False:
    a bare line for the controls panel.

    >>> note("d12 and d21 differ", error=True, block=False)
    "<div style='font-size:0.9em;color:#c62828'>d12 and d21 differ</div>"
    """
    line = (f"<div style='font-size:{size:g}em;color:{color or (ERROR_COLOR if error else NOTE_COLOR)}'>"
            f"{html.escape(text)}</div>")
    return text_block(line) if block else line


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
    sub = str(n).translate(str.maketrans("0123456789", "₀₁₂₃₄₅₆₇₈₉"))
    extra = f"{note}; rows [v; ω], base frame, reference point o{sub}" if note else ""
    return _inline("<mi>J</mi>", extra)


def numeric_matrix(M: np.ndarray, digits: int = 3) -> str:
    """MathML of a numeric matrix (``robots.printing.numeric_matrix_mathml``: ~25 us for a 6x6)."""
    from robots import printing  # noqa: PLC0415  (sympy: imported on first use, then cached)

    return printing.numeric_matrix_mathml(M, digits)


def matrix_html(title: str, M: np.ndarray, digits: int = 3) -> str:
    return wrap(title, numeric_matrix(M, digits))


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


# --------------------------------------------------------------------------- titles in Spong's notation
_GREEK = {"phi": "φ", "tau": "τ", "theta": "θ", "alpha": "α", "omega": "ω"}
_SUB = str.maketrans("0123456789aehijklmnoprstuvx", "₀₁₂₃₄₅₆₇₈₉ₐₑₕᵢⱼₖₗₘₙₒₚᵣₛₜᵤᵥₓ")
_SUP = str.maketrans("0123456789n", "⁰¹²³⁴⁵⁶⁷⁸⁹ⁿ")
_SCRIPT = re.compile(r"([A-Za-zφτθαωΔ]\u0307?)_\{?([0-9a-z]+)\}?(?:\^\{?([0-9a-zA-Z]+)\}?)?")


def _words(title: str) -> str:
    """The textual rewrites shared by both forms: dL/dqd1 -> ∂L/∂q̇_1, phi_1 -> φ_1, D' -> Ḋ."""
    t = re.sub(r"\bd/dt\b", "d/dt", title)
    t = re.sub(r"\bdL/dqd(\d+)", r"∂L/∂q̇_\1", t)
    t = re.sub(r"\bdL/dq(\d+)", r"∂L/∂q_\1", t)
    t = re.sub(r"\b(phi|tau|theta|alpha|omega)(?=_|\b)", lambda m: _GREEK[m.group(1)], t)
    t = t.replace("D'", "Ḋ").replace(" - ", " − ")
    return t


def title_html(title: str) -> str:
    """A step title as HTML with real subscripts: "Entry d_12 of D(q)" -> d<sub>12</sub>, "phi_1" -> φ₁,
    "dL/dqd1" -> ∂L/∂q̇<sub>1</sub>, "T_0^3" -> T<sub>0</sub><sup>3</sup>; no raw underscores remain.

    >>> title_html("Entry d_12 of D(q)")
    'Entry d<sub>12</sub> of D(q)'
    >>> title_html("Generalised momentum dL/dqd1")
    'Generalised momentum ∂L/∂q̇<sub>1</sub>'
    """
    t = html.escape(_words(title), quote=False)

    def sub(m: re.Match) -> str:
        out = f"{m.group(1)}<sub>{m.group(2)}</sub>"
        return out + (f"<sup>{m.group(3)}</sup>" if m.group(3) else "")
    return _SCRIPT.sub(sub, t)


_PROSE = re.compile(
    r"\bdd_\{?(\d+)\}?/dq_\{?(\d+)\}?"        # dd_12/dq_2: a partial derivative of d_12
    r"|\blc(\d+|[ijk])\b"                      # lc2: Spong's l_{c2}
    r"|\bq(d{1,2})(\d*)\b"                     # qd1, qdd1, qd: q with dots
    r"|\b([A-Za-z])(\d{1,3})\b(?!\s*mm|\.\d)")  # q2, m1, d12, A1: an index written on the line
_POWER = re.compile(r"([A-Za-z\u0370-\u03ff)\]>])\^\{?(-?[0-9a-zA-Z]+)\}?")  # x^2, lc2^2, (...)^T


def prose_html(text: str) -> str:
    """Plain text with formulas written on the line (a checker hint, a solution) as HTML in
    Spong's notation: "lc2" -> l<sub>c2</sub>, "c_121" -> c<sub>121</sub>, "dd_12/dq_2" ->
    ∂d<sub>12</sub>/∂q<sub>2</sub>, "qd1" -> q̇<sub>1</sub>, "lc2^2" -> l<sub>c2</sub><sup>2</sup>,
    "phi2" -> φ<sub>2</sub>; no raw underscores remain.  The text is escaped first.

    >>> prose_html("d12 = m2 (lc2^2 + l1 lc2 cos q2) + I2")
    'd<sub>12</sub> = m<sub>2</sub> (l<sub>c2</sub><sup>2</sup> + l<sub>1</sub> l<sub>c2</sub> cos q<sub>2</sub>) + I<sub>2</sub>'
    >>> prose_html("the seed wrote c_121 = 1/2 dd_12/dq_2 = 0")
    'the seed wrote c<sub>121</sub> = 1/2 ∂d<sub>12</sub>/∂q<sub>2</sub> = 0'
    >>> prose_html("D qdd + C qd")
    'D q̈ + C q̇'
    >>> prose_html("phi2 = m2 lc2 g cos(q1 + q2); qd1 and tau_1, row 2 of UR5, 3.5 mm")
    'φ<sub>2</sub> = m<sub>2</sub> l<sub>c2</sub> g cos(q<sub>1</sub> + q<sub>2</sub>); q̇<sub>1</sub> and τ<sub>1</sub>, row 2 of UR5, 3.5 mm'
    """
    t = re.sub(r"\b(phi|tau|theta|alpha|omega)(?=\d|_|\b)", lambda m: _GREEK[m.group(1)], text)
    t = html.escape(t.replace("D'", "Ḋ"), quote=False)

    def one(m: re.Match) -> str:
        if m.group(1):
            return f"∂d<sub>{m.group(1)}</sub>/∂q<sub>{m.group(2)}</sub>"
        if m.group(3):
            return f"l<sub>c{m.group(3)}</sub>"
        if m.group(4):
            dots = "q\u0307" if m.group(4) == "d" else "q\u0308"
            return dots + (f"<sub>{m.group(5)}</sub>" if m.group(5) else "")
        return f"{m.group(6)}<sub>{m.group(7)}</sub>"
    t = _POWER.sub(r"\1<sup>\2</sup>", _PROSE.sub(one, t))
    t = re.sub(r"([φτθαω])(\d+)", r"\1<sub>\2</sub>", t)

    def sub(m: re.Match) -> str:
        out = f"{m.group(1)}<sub>{m.group(2)}</sub>"
        return out + (f"<sup>{m.group(3)}</sup>" if m.group(3) else "")
    return _SCRIPT.sub(sub, t).replace("_", " ")


def plain_title(title: str) -> str:
    """The same for plain-text places (dropdowns): Unicode subscripts, "c_121" -> "c₁₂₁".

    >>> plain_title("9. Christoffel symbol c_121 = c_211")
    '9. Christoffel symbol c₁₂₁ = c₂₁₁'
    >>> plain_title("Gravity term phi_2")
    'Gravity term φ₂'
    """
    def sub(m: re.Match) -> str:
        out = m.group(1) + m.group(2).translate(_SUB)
        return out + (m.group(3).translate(_SUP) if m.group(3) else "")
    return _SCRIPT.sub(sub, _words(title)).replace("_", " ")


def pretty_dots(markup: str) -> str:
    """HTML with Spong's dots: "D'(q)" -> "Ḋ(q)" (text outside the MathML)."""
    return markup.replace("D'(q)", "Ḋ(q)").replace("<b>D'", "<b>Ḋ")
