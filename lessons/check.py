"""Check a student's answer against the right one, and say which entry is wrong and why.

:func:`check_answer` takes the expected answer (a sympy expression, a sympy ``Matrix`` or a
number, usually computed from the robot models) and what the student typed: plain math
(``sin(q1)*l1``, ``[[a, b], [c, d]]``, ``^`` as power) or common LaTeX (``\\frac{a}{b}``,
``\\cos(q_1+q_2)``, ``\\begin{bmatrix} ... \\end{bmatrix}``).  Text only ever goes through the
safe parser :func:`robots.expr.parse`; it is never evaluated.

Equivalence: each entry is compared numerically at seeded random points (double precision,
then 30 digits with mpmath, so rounding never decides), and an answer that agrees is confirmed
symbolically (simplify / trigsimp / expand_trig of the difference) in a worker process with a
time and memory limit: a hanging ``simplify`` costs at most ``timeout_s`` and never rejects a
right answer.

When the answer is wrong the verdict lists the wrong entries and tries the diagnoses in
:data:`DIAGNOSES` in order (sign flip, factor 1000, transposed, [w; v] rows, missing 1/2, DH
theta/alpha swap, modified DH, hints from the exercise, a dropped term ...).  Each diagnosis is
a small function of a :class:`Case`; add one to the list to teach the checker a new mistake.

>>> import sympy as sp
>>> q1, l1 = sp.symbols("q1 l1", real=True)
>>> check_answer(l1 * sp.cos(q1), "cos(q_1)*l1").correct
True
>>> v = check_answer(sp.Matrix([[sp.cos(q1), -sp.sin(q1)], [sp.sin(q1), sp.cos(q1)]]),
...                  r"\\begin{bmatrix} \\cos q_1 & \\sin q_1 \\\\ \\sin q_1 & \\cos q_1 \\end{bmatrix}")
>>> v.correct, v.wrong_entries
(False, [(0, 1)])
>>> print(v.feedback)
1 entry is wrong: row 1, column 2 (wrong sign).
"""

from __future__ import annotations

import cmath
import math
import random
import re
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from robots.expr import FormulaError, parse
from robots.workers import WorkerCancelled, WorkerFailed, WorkerPool, WorkerTimeout

from .latex import looks_like_latex, normalise_unicode, to_plain

__all__ = ["DIAGNOSES", "ENTRY_DIAGNOSES", "Case", "Verdict", "check_answer", "parse_answer"]

MAX_TEXT = 4000
"""Longest answer accepted, in characters (LaTeX matrices are wordy)."""
_POINTS = 8
_SEED = 20240501


@dataclass(frozen=True)
class Verdict:
    """The outcome of checking one answer."""

    correct: bool
    """True when the answer is equivalent to the expected one."""
    feedback: str
    """What to tell the student (what is wrong with the input, which entries, the likely cause)."""
    wrong_entries: list[tuple[int, int]] = field(default_factory=list)
    """0-based (row, column) of the wrong entries of a matrix answer; [] otherwise."""
    cause: str | None = None
    """The diagnosed likely mistake ("wrong sign", ...), None if none was recognised."""
    method: str = ""
    """How equivalence was decided: "symbolic", "numeric", "" if the input was not read."""


# --------------------------------------------------------------------------------------------
# reading the answer
# --------------------------------------------------------------------------------------------

def _alias_keys(name: str) -> set[str]:
    """Spellings a student may use for the expected symbol ``name`` (underscores dropped)."""
    plain = name.replace("_", "").replace("{", "").replace("}", "")
    keys = {name, plain}
    m = re.fullmatch(r"(?:(dd?)([A-Za-z]+?)|([A-Za-z]+?)(ddot|dot|dd|d))(\d+)", plain)
    if m and (m.group(2) or m.group(3)):
        base = m.group(2) or m.group(3)
        dots = len(m.group(1)) if m.group(1) else (2 if m.group(4) in ("dd", "ddot") else 1)
        keys.add(f"{base}{'dot' if dots == 1 else 'ddot'}{m.group(5)}")
    m = re.fullmatch(r"([A-Za-z]+?)(\d+)(dot|ddot|d|dd)", plain)
    if m:
        keys.add(f"{m.group(1)}{'ddot' if m.group(3) in ('dd', 'ddot') else 'dot'}{m.group(2)}")
    return keys


def _symbol_table(symbols) -> dict[str, Any]:
    table: dict[str, Any] = {}
    for s in sorted(symbols, key=lambda s: s.name):
        for key in _alias_keys(s.name):
            table.setdefault(key, s)
    return table


def parse_answer(text: str, symbols) -> Any:
    """The sympy value (expression or Matrix) of ``text`` over the given sympy ``symbols``.

    Raises :class:`robots.expr.FormulaError` with a message for the student.
    """
    if not isinstance(text, str):
        raise FormulaError(f"expected text, got {type(text).__name__}")
    if len(text) > MAX_TEXT:
        raise FormulaError(f"input is too long ({len(text)} characters, at most {MAX_TEXT})")
    text = normalise_unicode(text).strip()
    if "\x00" in text:
        raise FormulaError("the input contains a NUL character")
    # "T = [[...]]" or "A_1 = ...": the answer is what follows the last '='
    if "=" in text:
        head, _, tail = text.rpartition("=")
        if head.endswith(("<", ">", "!", "=")) or tail.startswith("="):
            raise FormulaError("comparisons are not allowed: write the value only")
        text = tail.strip()
    table = _symbol_table(symbols)
    known = frozenset(k for k in table)
    latex = looks_like_latex(text)
    plain = to_plain(text, known) if latex else text
    try:
        formula = parse(plain, None, allow_matrix=True)
    except FormulaError as exc:
        import keyword

        if not latex and any(keyword.iskeyword(w) for w in re.findall(r"[A-Za-z_]+", plain)):
            raise FormulaError(f"{exc} (Python code is not accepted here: write a formula)") from None
        if not latex and re.search(r"(\d|\b[A-Za-z]\w*|\))\s*(?<![*/+\-^(,\[])\s+[A-Za-z(]|\d[A-Za-z(]|\)\(", plain):
            raise FormulaError(f"{exc} (write * between factors: 2*q1, l1*cos(q1))") from None
        raise
    mapping = {}
    unknown = []
    for name in sorted(formula.names):
        key = name.replace("_", "")
        sym = table.get(name) or table.get(key)
        if sym is None:
            unknown.append(name)
        else:
            mapping[name] = sym
    if unknown:
        expected_names = ", ".join(sorted(s.name for s in symbols)) or "none (the answer is a number)"
        which = ", ".join(repr(u) for u in unknown)
        raise FormulaError(f"unknown name {which}: this answer uses only {expected_names}")
    if not formula.is_matrix:
        return formula.to_sympy(mapping)
    import sympy as sp

    rows = formula.args
    if all(r.kind == "list" for r in rows):
        if len({len(r.args) for r in rows}) != 1:
            raise FormulaError("the rows of the matrix have different lengths")
        return sp.Matrix([[e.to_sympy(mapping) for e in r.args] for r in rows])
    if any(r.kind == "list" for r in rows):
        raise FormulaError("a mix of entries and rows: write a matrix as [[a, b], [c, d]]")
    return sp.Matrix([[e.to_sympy(mapping)] for e in rows])  # [a, b, c] is a column


# --------------------------------------------------------------------------------------------
# numeric comparison
# --------------------------------------------------------------------------------------------

def _is_angle(name: str) -> bool:
    return bool(re.match(r"(q|theta|phi|psi|th)\d*$|.*dot", name))


def _points(symbols, n: int, seed: int) -> list[dict]:
    rng = random.Random(seed)
    pts = []
    for _ in range(n):
        pts.append({s: (rng.uniform(-3.0, 3.0) if _is_angle(s.name) else rng.uniform(0.4, 2.2)) for s in symbols})
    return pts


_CMATH = {
    "sin": cmath.sin, "cos": cmath.cos, "tan": cmath.tan, "asin": cmath.asin, "acos": cmath.acos,
    "atan": cmath.atan, "sinh": cmath.sinh, "cosh": cmath.cosh, "tanh": cmath.tanh, "exp": cmath.exp,
    "log": cmath.log, "sqrt": cmath.sqrt, "Abs": abs, "atan2": lambda y, x: math.atan2(y.real, x.real),
    "pi": math.pi, "E": math.e, "I": 1j, "cot": lambda x: 1 / cmath.tan(x), "sec": lambda x: 1 / cmath.cos(x),
    "csc": lambda x: 1 / cmath.sin(x), "sign": lambda x: (x > 0) - (x < 0), "re": lambda x: complex(x).real,
    "im": lambda x: complex(x).imag,
}


class _Evaluator:
    """Values of sympy objects at fixed sample points, in double and in 30-digit precision."""

    def __init__(self, symbols, n: int = _POINTS, seed: int = _SEED):
        self.symbols = tuple(sorted(symbols, key=lambda s: s.name))
        self.points = _points(self.symbols, n, seed)
        self._cache: dict[tuple[int, str], list] = {}

    def values(self, expr, precise: bool = False) -> list:
        """One complex value (or None where it cannot be evaluated) per sample point."""
        import sympy as sp

        key = (id(expr), "mp" if precise else "d")
        hit = self._cache.get(key)
        if hit is not None and hit[0] is expr:
            return hit[1]
        expr = sp.sympify(expr)
        out: list = []
        if precise:
            import mpmath

            try:
                f = sp.lambdify(self.symbols, expr, modules="mpmath")
            except Exception:  # noqa: BLE001 - an expression lambdify cannot print
                f = None
            with mpmath.workdps(30):
                for p in self.points:
                    out.append(self._call(f, p, precise=True))
        else:
            try:
                f = sp.lambdify(self.symbols, expr, modules=[_CMATH])
            except Exception:  # noqa: BLE001
                f = None
            for p in self.points:
                out.append(self._call(f, p, precise=False))
        self._cache[key] = (expr, out)
        return out

    def _call(self, f, point, precise: bool):
        if f is None:
            return None
        args = [point[s] for s in self.symbols]
        if precise:
            import mpmath

            args = [mpmath.mpf(a) for a in args]
        try:
            v = complex(f(*args))
        except Exception:  # noqa: BLE001 - domain errors, overflow, a function lambdify cannot map
            return None
        if not (math.isfinite(v.real) and math.isfinite(v.imag)) or abs(v) > 1e250:
            return None
        return v

    def same(self, a, b, rel: float | None = None, abs_: float | None = None) -> bool | None:
        """True/False when ``a`` and ``b`` agree/differ at the sample points; None if undecidable."""
        if rel is not None or abs_ is not None:
            return self._compare(a, b, rel or 0.0, abs_ or 0.0, precise=False)
        first = self._compare(a, b, 1e-7, 1e-9, precise=False)
        if first is not True:
            return first
        return self._compare(a, b, 1e-20, 1e-22, precise=True)

    def _compare(self, a, b, rel: float, abs_: float, precise: bool) -> bool | None:
        va, vb = self.values(a, precise), self.values(b, precise)
        usable = 0
        for x, y in zip(va, vb):
            if x is None and y is None:
                continue
            if x is None or y is None:
                return False if x is not None else None
            usable += 1
            if abs(x - y) > abs_ + rel * max(abs(x), abs(y), 1.0 if precise else 0.0):
                return False
        return True if usable >= max(3, len(va) // 2) else None


# --------------------------------------------------------------------------------------------
# symbolic confirmation, with a time and memory limit
# --------------------------------------------------------------------------------------------

def _is_zero(d) -> bool:
    import sympy as sp

    if d == 0:
        return True
    for step in (sp.expand, lambda e: sp.trigsimp(sp.expand_trig(sp.expand(e))), sp.simplify):
        try:
            if step(d) == 0:
                return True
        except Exception:  # noqa: BLE001 - sympy can fail on odd input; then it is not proven
            return False
    return False


def _all_zero(diffs: list) -> list[bool]:
    """Worker-side: whether each expression simplifies to 0 (runs in a ``robots.workers`` process)."""
    return [_is_zero(d) for d in diffs]


_POOL = WorkerPool(max_workers=3, memory_mb=1024)
"""Symbolic checks run here: a slow simplification never blocks another student's check."""


def warm_up() -> None:
    """Start one symbolic worker now (in the background), so the first check does not wait for it."""
    _POOL.warm_up()


def symbolic_zero(diffs: list, timeout_s: float) -> list[bool] | None:
    """Whether each expression simplifies to 0, decided in a worker process within ``timeout_s``.

    Returns None when the worker did not finish in time (it is killed) or failed.
    """
    if all(d == 0 for d in diffs):
        return [True] * len(diffs)
    try:
        return _POOL.call(_all_zero, list(diffs), timeout_s=timeout_s)
    except (WorkerTimeout, WorkerFailed, WorkerCancelled):
        return None


# --------------------------------------------------------------------------------------------
# diagnoses
# --------------------------------------------------------------------------------------------

@dataclass
class Case:
    """What a diagnosis sees: the expected and the given answer, as matrices (1x1 for scalars)."""

    expected: Any
    """sympy Matrix, the right answer."""
    answer: Any
    """sympy Matrix, what the student wrote (any shape)."""
    scalar: bool
    """True when the expected answer is a single expression."""
    hints: Mapping[str, Any]
    """Likely wrong answers named by the exercise: cause text -> that wrong answer."""
    evaluator: _Evaluator
    rel_tol: float | None = None
    abs_tol: float | None = None

    def same(self, a, b) -> bool:
        """a and b (matrices) have the same shape and agree numerically in every entry."""
        if getattr(a, "shape", None) != getattr(b, "shape", None):
            return False
        return all(self.evaluator.same(x, y, self.rel_tol, self.abs_tol) is True for x, y in zip(a, b))


Diagnosis = Callable[[Case], "str | None"]


def _transposed(c: Case) -> str | None:
    if not c.scalar and c.expected.shape != (1, 1) and c.expected != c.expected.T and c.same(c.answer, c.expected.T):
        return "you wrote the transpose of the matrix (rows and columns exchanged)"
    return None


def _row_order(c: Case) -> str | None:
    E = c.expected
    if not c.scalar and E.shape[0] == 6:
        swapped = E[3:, :].col_join(E[:3, :])
        if c.same(c.answer, swapped):
            return "the rows are stacked as [w; v]; this course writes the Jacobian as [v; w] (linear velocity first)"
    return None


def _sign_flip(c: Case) -> str | None:
    return "the whole answer has the wrong sign" if c.same(c.answer, -c.expected) else None


def _scale(c: Case) -> str | None:
    if c.same(c.answer, c.expected * 1000):
        return "off by a factor of 1000: a length in mm where metres are expected"
    if c.same(c.answer, c.expected / 1000):
        return "off by a factor of 1/1000: a length in metres where mm are expected"
    return None


def _half(c: Case) -> str | None:
    import sympy as sp

    if c.same(c.answer, c.expected * 2):
        return "twice the right value: a missing factor 1/2?"
    if c.same(c.answer, c.expected * sp.Rational(1, 2)):
        return "half the right value: an extra factor 1/2?"
    return None


def _named_dh_symbols(c: Case):
    """(theta, d, a, alpha) symbols with a common suffix, if the expected answer uses them."""
    by_name = {s.name: s for s in c.evaluator.symbols}
    for name, s in by_name.items():
        m = re.fullmatch(r"theta(_?\w*)", name)
        if m and f"alpha{m.group(1)}" in by_name:
            sfx = m.group(1)
            return s, by_name.get(f"d{sfx}"), by_name.get(f"a{sfx}"), by_name[f"alpha{sfx}"]
    return None


def _theta_alpha(c: Case) -> str | None:
    syms = _named_dh_symbols(c)
    if syms is None:
        return None
    th, _, _, al = syms
    swapped = c.expected.subs({th: al, al: th}, simultaneous=True)
    if c.same(c.answer, swapped):
        return "theta and alpha are exchanged: theta (about z) goes in the first two columns, alpha (about x) in the rotation's lower rows"
    return None


def _modified_dh(c: Case) -> str | None:
    syms = _named_dh_symbols(c)
    if syms is None or c.expected.shape != (4, 4) or None in syms:
        return None
    import sympy as sp

    th, d, a, al = syms
    ct, st, ca, sa = sp.cos(th), sp.sin(th), sp.cos(al), sp.sin(al)
    modified = sp.Matrix([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -d * sa], [st * sa, ct * sa, ca, d * ca], [0, 0, 0, 1]])
    if c.same(c.answer, modified):
        return "this is the modified (Craig) DH matrix; this course uses standard DH: Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)"
    return None


def _hinted(c: Case) -> str | None:
    for cause, wrong in c.hints.items():
        if c.same(c.answer, wrong):
            return cause
    return None


def _dropped_term(c: Case) -> str | None:
    if not c.scalar:
        return None
    return _entry_dropped(c.expected[0, 0], c.answer[0, 0], c)


def _entry_dropped(expected, answer, c: Case) -> str | None:
    import sympy as sp

    if sp.count_ops(expected) > 300:
        return None
    terms = sp.Add.make_args(expected)
    if len(terms) < 2:
        terms = sp.Add.make_args(sp.expand(expected))
    if len(terms) < 2 or len(terms) > 40:
        return None
    for t in terms:
        if c.evaluator.same(answer, expected - t, c.rel_tol, c.abs_tol) is True:
            names = ", ".join(sorted({s.name for s in t.free_symbols}))
            return f"one term is missing (a term in {names})" if names else "the constant term is missing"
    return None


def _entry_cause(expected, answer, c: Case) -> str | None:
    same = lambda a, b: c.evaluator.same(a, b, c.rel_tol, c.abs_tol) is True  # noqa: E731
    if expected != 0 and same(answer, -expected):
        return "wrong sign"
    if expected != 0 and same(answer, expected * 1000):
        return "a factor 1000 too large: mm instead of m?"
    if expected != 0 and same(answer, expected / 1000):
        return "a factor 1000 too small"
    if expected != 0 and same(answer, expected * 2):
        return "twice the right value: a missing 1/2?"
    return _entry_dropped(expected, answer, c)


#: Whole-answer diagnoses, tried in order; the first that recognises the mistake is reported.
DIAGNOSES: list[Diagnosis] = [
    _hinted, _transposed, _row_order, _sign_flip, _scale, _half, _theta_alpha, _modified_dh, _dropped_term,
]
#: Per-entry diagnoses for matrices: ``f(expected_entry, answer_entry, case) -> str | None``.
ENTRY_DIAGNOSES: list[Callable[[Any, Any, Case], "str | None"]] = [_entry_cause]


# --------------------------------------------------------------------------------------------
# the checker
# --------------------------------------------------------------------------------------------

def check_answer(
    expected: Any,
    text: Any,
    *,
    hints: Mapping[str, Any] | None = None,
    names: Any = (),
    rel_tol: float | None = None,
    abs_tol: float | None = None,
    timeout_s: float = 3.0,
) -> Verdict:
    """Check ``text`` (what the student typed) against ``expected``; never raises for any text.

    ``expected``: sympy expression, sympy Matrix (or nested list) or number; names in ``text``
    are matched to its free symbols by name (``q_1`` for ``q1``, ``\\theta_1`` for ``theta1``,
    ``\\dot q_1`` for ``qd1``).  ``names``: further sympy symbols the answer may use (e.g. all
    of the robot's parameters).  ``hints``: cause -> a likely wrong answer, reported when the
    answer equals it.  ``rel_tol``/``abs_tol``: accept numeric answers within this tolerance
    (e.g. measured values); by default equivalence is exact.  ``timeout_s`` bounds the symbolic
    confirmation (a numerically equal answer is accepted if it does not finish).

    >>> check_answer(0.5, "1/2").correct, check_answer(0.5, "sin(pi/6)").method
    (True, 'symbolic')
    >>> print(check_answer(1, "import os").feedback)
    I cannot read this answer: this is not a formula I can read near character 1: check brackets and operators (Python code is not accepted here: write a formula)
    """
    try:
        return _check(expected, text, dict(hints or {}), set(names), rel_tol, abs_tol, timeout_s)
    except (RecursionError, MemoryError):
        return Verdict(False, "I cannot read this answer: it is too complicated (too deeply nested or too large)")


def _as_matrix(value):
    import sympy as sp

    if isinstance(value, sp.MatrixBase):
        return sp.Matrix(value), False
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist") and getattr(value, "ndim", 0) >= 1:
        return sp.Matrix(value.tolist() if hasattr(value, "tolist") else value), False
    return sp.Matrix([[sp.sympify(value)]]), True


def _check(expected, text, hints, names, rel_tol, abs_tol, timeout_s) -> Verdict:
    import sympy as sp

    E, scalar = _as_matrix(expected)
    symbols = E.free_symbols | {s for s in names if getattr(s, "is_Symbol", False)}
    try:
        given = parse_answer(text, symbols)
    except FormulaError as exc:
        return Verdict(False, f"I cannot read this answer: {exc}")
    except (TypeError, ValueError, ArithmeticError, sp.SympifyError) as exc:
        return Verdict(False, f"I cannot read this answer: {type(exc).__name__}: {exc}")
    is_matrix = isinstance(given, sp.MatrixBase)
    if scalar and is_matrix:
        if given.shape == (1, 1):
            given = given[0, 0]
        else:
            return Verdict(False, f"a single expression is expected, not a {_shape(given)} matrix", cause="wrong shape", method="")
    A = given if is_matrix and not scalar else sp.Matrix([[given]]) if not is_matrix else given
    if not scalar and not is_matrix:
        return Verdict(False, f"a {_shape(E)} matrix is expected, not a single expression: write [[a, b], [c, d]]", cause="wrong shape")
    hints = {cause: _as_matrix(wrong)[0] for cause, wrong in hints.items()}
    used = A.free_symbols | E.free_symbols | {s for h in hints.values() for s in h.free_symbols}
    evaluator = _Evaluator(used)
    case = Case(E, A, scalar, hints, evaluator, rel_tol, abs_tol)

    if A.shape != E.shape:
        if A.shape == E.T.shape and case.same(A, E.T):
            return Verdict(False, f"Wrong shape: a {_shape(E)} matrix is expected; you wrote its transpose ({_shape(A)}).",
                           cause="transposed", method="numeric")
        if A.shape == (E.shape[0] * E.shape[1], 1) or A.shape == (1, E.shape[0] * E.shape[1]):
            hint = " (write it as rows: [[a, b], [c, d]])"
        else:
            hint = ""
        return Verdict(False, f"Wrong shape: a {_shape(E)} matrix is expected, you wrote {_shape(A)}{hint}.", cause="wrong shape")

    tolerant = rel_tol is not None or abs_tol is not None
    wrong: list[tuple[int, int]] = []
    undecided: list[tuple[int, int]] = []
    for r in range(E.rows):
        for c in range(E.cols):
            s = evaluator.same(A[r, c], E[r, c], rel_tol, abs_tol) if tolerant else evaluator.same(A[r, c], E[r, c])
            if s is False:
                wrong.append((r, c))
            elif s is None:
                undecided.append((r, c))

    method = "numeric"
    if not wrong and not tolerant:
        cells = undecided or [(r, c) for r in range(E.rows) for c in range(E.cols)]
        diffs = [sp.expand(A[r, c] - E[r, c]) if sp.count_ops(A[r, c] - E[r, c]) < 50 else A[r, c] - E[r, c] for r, c in cells]
        proven = symbolic_zero(diffs, timeout_s)
        if proven is not None and all(proven):
            method, undecided = "symbolic", []
        elif undecided:
            if proven is None:
                return Verdict(False, "I could not decide this answer: it cannot be evaluated at the test points "
                                      "(a division by zero?) and simplifying it took too long.", method="numeric")
            wrong = [cell for cell, ok in zip(cells, proven) if not ok]
    elif undecided:
        wrong.extend(undecided)

    if not wrong:
        return Verdict(True, "Correct.", [], None, method)

    cause = next((msg for diagnose in DIAGNOSES if (msg := _safely(diagnose, case))), None)
    stray = sorted(s.name for s in A.free_symbols - E.free_symbols)
    if stray and cause is None:
        cause = f"the right answer does not depend on {', '.join(stray)}"
    if scalar:
        feedback = "Not correct" + (f": {cause}." if cause else ".")
        return Verdict(False, feedback, [], cause, method)
    wrong.sort()
    parts = []
    for r, c in wrong:
        why = None if cause else next((m for d in ENTRY_DIAGNOSES if (m := _safely(d, E[r, c], A[r, c], case))), None)
        parts.append(f"row {r + 1}, column {c + 1}" + (f" ({why})" if why else ""))
    n = len(wrong)
    feedback = f"{n} entr{'y is' if n == 1 else 'ies are'} wrong: " + "; ".join(parts) + "."
    if cause:
        feedback += f" Likely cause: {cause}."
    return Verdict(False, feedback, wrong, cause, method)


def _safely(fn, *args):
    try:
        return fn(*args)
    except Exception:  # noqa: BLE001 - a diagnosis that fails just does not apply
        return None


def _shape(M) -> str:
    return f"{M.rows} x {M.cols}"
