"""Check a student's answer against the right one, and say which entry is wrong and why.

:func:`check_answer` takes the expected answer (a sympy expression, a sympy ``Matrix`` or a
number, usually computed from the robot models) and what the student typed.  It reads the
notations of the course: plain math (``sin(q1)*l1``, ``[[a, b], [c, d]]``, ``^`` as power), text
as on paper (``l1 l2 sin q2``, ``2 m2 l1``, ``(a+b)(c+d)``, ``sin^2 q1``), Unicode (``θ₁``, ``q̇1``,
``cos²q1``, ``−``, ``·``, ``90°``), Spong's shorthand (``c1``, ``s23``, ``s_{234}``, ``c_\\theta``) and
common LaTeX (``\\frac{a}{b}``, ``\\dot\\theta_1``, ``\\left( \\right)``, ``\\begin{bmatrix} ...``).
θ_i is read as q_i when the exercise is in q (the feedback says so).  Text only ever goes
through the safe parser :func:`robots.expr.parse`; it is never evaluated.

Equivalence: each entry is compared at seeded exact sample points where both sides are defined,
first in double precision, then decisively with 50 digits (exact for rational numbers), so
rounding never decides and long integers or huge powers are compared without expanding them.
Symbols are sampled where they may range: lengths and masses (``signs=``, or a symbol's own
sympy assumptions) on their side of 0, every other real symbol on both sides.  An answer that
agrees is confirmed symbolically in a worker process with a time and memory limit; a slow
``simplify`` never rejects a right answer.

When the answer is wrong the verdict lists the wrong entries and tries the diagnoses in
:data:`DIAGNOSES` in order (a hint of the exercise, transposed rotation, transposed, inverse,
[w; v] rows, non-Christoffel C, prismatic column, sign, numbers for symbols, mm vs m, degrees in
trig, rounding, factor 2 or 1/2, DH theta/alpha, modified DH, one term with the wrong sign or
coefficient ...), then per entry :data:`ENTRY_DIAGNOSES`.  ``Verdict.cause`` is a short stable
label from :data:`CAUSES` (for counting in a class overview); the feedback says it in a sentence
and names the entry or the term.  Each diagnosis is a small function of a :class:`Case` returning
``(label, sentence)``; add one to the list to teach the checker a new mistake.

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
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

from robots.expr import FormulaError, Limits, parse
from robots.workers import WorkerCancelled, WorkerFailed, WorkerPool, WorkerTimeout

from .latex import looks_like_latex, normalise_unicode, to_plain

__all__ = ["ANSWER_LIMITS", "CAUSES", "DIAGNOSES", "ENTRY_DIAGNOSES", "Case", "Verdict", "check_answer", "parse_answer"]

MAX_TEXT = 4000
"""Longest answer accepted, in characters (LaTeX matrices are wordy)."""
_POINTS = 8
SYMBOLIC_BUDGET_S = 1.0
"""Longest symbolic confirmation of an answer the 50-digit comparison already found equal (seconds)."""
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

#: Limits for answers: symbolic exponents, long integers and large integer exponents are fine (the
#: comparison never expands them), but the total size of all powers stays bounded.
ANSWER_LIMITS = Limits(max_length=MAX_TEXT, max_exponent=10000, max_number=1e40, symbolic_exponents=True,
                       max_power_digits=20000)

_JOINT = re.compile(r"(?P<pre>dd|d)?(?P<base>q|theta|th)(?P<mid>ddot|dot|dd|d)?(?P<idx>\d+)(?P<post>ddot|dot|dd|d)?")
_DOTS = {None: 0, "d": 1, "dot": 1, "dd": 2, "ddot": 2}
_SHORT_GREEK = ("theta", "alpha", "beta", "gamma", "phi", "psi")


def _joint_form(name: str) -> tuple[str, int, int] | None:
    """("q" or "theta", number of dots, index) for names like q1, qd1, qdot1, thetaddot2, dq1."""
    m = _JOINT.fullmatch(name.replace("_", ""))
    if not m or sum(1 for g in ("pre", "mid", "post") if m.group(g)) > 1:
        return None
    dots = _DOTS[m.group("pre") or m.group("mid") or m.group("post")]
    return ("theta" if m.group("base") in ("theta", "th") else "q"), dots, int(m.group("idx"))


def _shown(base: str, dots: int, idx: int) -> str:
    """θ̇1, q̈2 ... as a person writes them."""
    letter = "θ" if base == "theta" else "q"
    return letter + ("\u0307" if dots == 1 else "\u0308" if dots == 2 else "") + str(idx)


class _Names:
    """How the names a student writes map to the exercise's symbols (and Spong's c1, s23 shorthand)."""

    def __init__(self, symbols, preferred=frozenset()):
        # the expected answer's own symbols win over same-named ones from ``names``
        self.symbols = sorted(symbols, key=lambda s: (s not in preferred, s.name))
        self.preferred = frozenset(preferred)
        self.table: dict[str, Any] = {}
        self.joints: dict[tuple[int, int], Any] = {}
        for s in self.symbols:
            self.table.setdefault(s.name, s)
            self.table.setdefault(s.name.replace("_", "").replace("{", "").replace("}", ""), s)
            form = _joint_form(s.name)
            if form:
                base, dots, idx = form
                if (dots, idx) not in self.joints or base == "q":
                    self.joints[(dots, idx)] = s
        self.notes: list[str] = []

    def known(self) -> frozenset[str]:
        """Names the LaTeX reader should not split into letters."""
        out = set(self.table)
        for dots, idx in self.joints:
            out |= {f"q{idx}", f"theta{idx}", f"qd{idx}", f"qdd{idx}", f"qdot{idx}", f"qddot{idx}",
                    f"thetadot{idx}", f"thetaddot{idx}", f"c{idx}", f"s{idx}"}
        return frozenset(out)

    def resolve(self, name: str):
        """The sympy value of ``name``, or None."""
        key = name.replace("_", "")
        if name in self.table:
            return self.table[name]
        if key in self.table:
            return self.table[key]
        form = _joint_form(key)
        if form and (form[1], form[2]) in self.joints:
            sym = self.joints[(form[1], form[2])]
            own = _joint_form(sym.name)
            if own and own[0] != form[0]:
                note = f"read {_shown(*form)} as {_shown(*own)}"
                if note not in self.notes:
                    self.notes.append(note)
            return sym
        import sympy as sp

        m = re.fullmatch(r"([cs])(\d+)", key)
        if m and all((0, int(ch)) in self.joints for ch in m.group(2)):
            arg = sp.Add(*[self.joints[(0, int(ch))] for ch in m.group(2)])
            return (sp.cos if m.group(1) == "c" else sp.sin)(arg)
        m = re.fullmatch(r"([cs])(" + "|".join(_SHORT_GREEK) + r")(\d*)", key)
        if m:
            inner = self.resolve(m.group(2) + m.group(3))
            if inner is not None:
                return (sp.cos if m.group(1) == "c" else sp.sin)(inner)
        return None

    def suggestion(self, name: str) -> str:
        """What to write instead of the unknown ``name`` (one targeted hint, not a list of every name)."""
        import difflib

        key = name.replace("_", "")
        form = _joint_form(key)
        joint_names = sorted({s.name for s in self.joints.values() if _joint_form(s.name)[1] == 0},
                             key=lambda n: _joint_form(n)[2])
        if form and joint_names:
            return f"unknown name {name!r}: the joint variables here are {', '.join(joint_names)}"
        if form:
            plain = [s.name for s in self.symbols if s.name in ("theta", "q")]
            if plain:
                return f"unknown name {name!r}: write {plain[0]} for {_shown(*form)} (this answer has no joint index)"
        m = re.fullmatch(r"([cs])(\d+)", key)
        if m and joint_names:
            return (f"unknown name {name!r}: {m.group(1)}{m.group(2)} would be "
                    f"{'cos' if m.group(1) == 'c' else 'sin'}(q{' + q'.join(m.group(2))}), but the joint variables here "
                    f"are {', '.join(joint_names)}")
        candidates = sorted({s.name for s in self.symbols})
        lower = [c for c in candidates if c.lower() == key.lower() or c.replace("_", "").lower() == key.lower()]
        close = lower or difflib.get_close_matches(key, candidates, n=1, cutoff=0.6)
        if close:
            return f"unknown name {name!r}: did you mean {close[0]}?"
        for fn in ("sin", "cos", "tan", "sqrt", "exp", "log"):
            if key.startswith(fn) and len(key) > len(fn) and self.resolve(key[len(fn):]) is not None:
                return f"unknown name {name!r}: did you mean {fn}({key[len(fn):]})?"
        own = sorted(s.name for s in self.preferred)
        if 0 < len(own) <= 6:
            return f"unknown name {name!r}: the answer is written in {', '.join(own)}"
        return f"unknown name {name!r}: it is not a symbol of this exercise"


def parse_answer(text: str, symbols) -> Any:
    """The sympy value (expression or Matrix) of ``text`` over the given sympy ``symbols``.

    Raises :class:`robots.expr.FormulaError` with a message for the student.

    >>> import sympy as sp
    >>> q1, q2, l1 = sp.symbols("q1 q2 l1", real=True)
    >>> parse_answer("l1 c12", {q1, q2, l1})
    l1*cos(q1 + q2)
    """
    return _read(text, symbols)[0]


_PAPER_ERRORS = ("this is not a formula I can read", "only plain function calls", "'")
"""Messages of the strict parser that may just mean "written as on paper" (sin q1, 2(a+b), cos^2 x)."""


def _read(text: str, symbols, preferred=frozenset()) -> tuple[Any, list[str]]:
    """(value, notes such as "read θ1 as q1")."""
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
    names = _Names(symbols, preferred)
    known = names.known()
    if looks_like_latex(text):
        formula = parse(to_plain(text, known), None, allow_matrix=True, limits=ANSWER_LIMITS)
    else:
        import keyword

        try:
            formula = parse(text, None, allow_matrix=True, limits=ANSWER_LIMITS)
        except FormulaError as exc:
            if any(keyword.iskeyword(w) for w in re.findall(r"[A-Za-z_]+", text)):
                raise FormulaError(f"{exc} (Python code is not accepted here: write a formula)") from None
            if not str(exc).startswith(_PAPER_ERRORS):
                raise
            try:  # written as on paper: l1 l2 sin q2, 2 m2 l1, (a+b)(c+d), sin^2 q1
                formula = parse(to_plain(text, known, plain=True), None, allow_matrix=True, limits=ANSWER_LIMITS)
            except FormulaError:
                raise exc from None
        else:
            if any(names.resolve(n) is None for n in formula.names):  # m2l1 typed for m2*l1
                try:
                    other = parse(to_plain(text, known, plain=True), None, allow_matrix=True, limits=ANSWER_LIMITS)
                except FormulaError:
                    other = None
                if other is not None and all(names.resolve(n) is not None for n in other.names):
                    formula = other
    mapping = {}
    for name in sorted(formula.names):
        value = names.resolve(name)
        if value is None:
            raise FormulaError(names.suggestion(name))
        mapping[name] = value
    if not formula.is_matrix:
        return formula.to_sympy(mapping), names.notes
    import sympy as sp

    rows = formula.args
    if all(r.kind == "list" for r in rows):
        if len({len(r.args) for r in rows}) != 1:
            raise FormulaError("the rows of the matrix have different lengths")
        return sp.Matrix([[e.to_sympy(mapping) for e in r.args] for r in rows]), names.notes
    if any(r.kind == "list" for r in rows):
        raise FormulaError("a mix of entries and rows: write a matrix as [[a, b], [c, d]]")
    return sp.Matrix([[e.to_sympy(mapping)] for e in rows]), names.notes  # [a, b, c] is a column


# --------------------------------------------------------------------------------------------
# numeric comparison
# --------------------------------------------------------------------------------------------

def _is_angle(name: str) -> bool:
    return _joint_form(name) is not None or bool(re.match(r"(q|theta|phi|psi|th|alpha|beta|gamma)\d*$", name))


def _sign(sym, signs: Mapping[Any, int]) -> int:
    """+1 / -1 when the symbol's values have one sign (its assumptions or the exercise's), else 0."""
    if sym in signs:
        return signs[sym]
    if sym.is_positive or sym.is_nonnegative:
        return 1
    if sym.is_negative or sym.is_nonpositive:
        return -1
    return 0


def _points(symbols, signs, n: int, seed: int, scale: float) -> list[dict]:
    """Exact rational sample points: angles over (-3, 3), signed symbols on their side of 0, others
    (lengths of unknown sign, plain x) on both sides, with magnitudes ``scale`` * (0.4 .. 2.2)."""
    import sympy as sp

    rng = random.Random(seed)
    pts = []
    for _ in range(n):
        p = {}
        for s in symbols:
            if s.is_integer:
                sign = _sign(s, signs)
                v = rng.randint(1, 7) * (sign or rng.choice((-1, 1)))
            elif _is_angle(s.name):
                v = rng.uniform(-3.0, 3.0) * min(1.0, scale * 1.5)
            else:
                sign = _sign(s, signs) or rng.choice((-1, 1))
                v = sign * rng.uniform(0.4, 2.2) * scale
            p[s] = sp.Rational(round(v * 10**6), 10**6)
        pts.append(p)
    return pts


_CMATH = {
    "sin": cmath.sin, "cos": cmath.cos, "tan": cmath.tan, "asin": cmath.asin, "acos": cmath.acos,
    "atan": cmath.atan, "sinh": cmath.sinh, "cosh": cmath.cosh, "tanh": cmath.tanh, "exp": cmath.exp,
    "log": cmath.log, "sqrt": cmath.sqrt, "Abs": abs, "atan2": lambda y, x: math.atan2(y.real, x.real),
    "pi": math.pi, "E": math.e, "I": 1j, "cot": lambda x: 1 / cmath.tan(x), "sec": lambda x: 1 / cmath.cos(x),
    "csc": lambda x: 1 / cmath.sin(x), "sign": lambda x: (x.real > 0) - (x.real < 0), "re": lambda x: complex(x).real,
    "im": lambda x: complex(x).imag,
}
_DPS = 50
"""Digits of the decisive comparison: rounding never decides, and long integers stay exact enough."""


_MAX_BITS = 10**6
"""Largest magnitude (in bits of the exponent) a 50-digit evaluation may reach: exp(exp(exp(exp(x))))
is undefined at a point rather than a computation that never ends."""


def _guard_powers(e):
    """``e`` with powers whose exponent is not an integer written as ``safepow(b, k)``."""
    import sympy as sp

    safepow = sp.Function("safepow")
    return e.replace(lambda p: p.is_Pow and not p.exp.is_Integer and not p.exp.is_Rational,
                     lambda p: safepow(p.base, p.exp))


_THREAD = threading.local()


def _mp():
    """This thread's own mpmath context at :data:`_DPS` digits.

    mpmath's default context (``mpmath.mp``, what ``mpmath.sin`` and ``mpmath.mpf`` use) is one
    process-wide precision that ``mpmath.workdps`` and sympy's ``nsimplify`` set and restore: a
    comparison reading it while another tab's check (another thread) was inside such a block ran at
    15 digits.  Each thread gets a context of its own, which nothing else touches.
    """
    ctx = getattr(_THREAD, "mp", None)
    if ctx is None:
        import mpmath

        ctx = mpmath.MPContext()
        ctx.dps = _DPS
        _THREAD.namespace = _mp_namespace(ctx)
        _THREAD.mp = ctx
    return ctx


def _mp_names() -> dict:
    """:func:`_mp_namespace` of this thread's context (built once per thread)."""
    _mp()
    return _THREAD.namespace


def _mp_namespace(ctx) -> dict:
    """Names for ``lambdify(..., modules=[this, "mpmath"])``: every mpmath name lambdify's code may
    use (mpf, sin, pi, and sympy's translations: Abs -> fabs ...) bound to ``ctx``, the guarded
    functions of :func:`_guarded_mpmath` in front."""
    import mpmath
    from sympy.utilities.lambdify import MPMATH_TRANSLATIONS

    out = {name: getattr(ctx, name) for name in dir(mpmath) if not name.startswith("_") and hasattr(ctx, name)}
    out.update({sym: getattr(ctx, name) for sym, name in MPMATH_TRANSLATIONS.items() if hasattr(ctx, name)})
    out.update(_guarded_mpmath(ctx))
    return out


def _guarded_mpmath(ctx) -> dict:
    """mpmath functions (of context ``ctx``) that refuse (raise) arguments whose result would be
    astronomically large."""

    def big(v, limit=_MAX_BITS) -> bool:
        return abs(ctx.mpc(v)) > limit

    def exp(v):
        if big(ctx.mpc(v).real):
            raise OverflowError("exp argument too large")
        return ctx.exp(v)

    def trig(fn):
        def guarded(v):
            if big(v, 10**8):
                raise OverflowError("trigonometric argument too large")
            return fn(v)
        return guarded

    def hyper(fn):
        def guarded(v):
            if big(v):
                raise OverflowError("argument too large")
            return fn(v)
        return guarded

    def safepow(b, k):
        b, k = ctx.mpc(b), ctx.mpc(k)
        if b != 0 and big(k * ctx.log(abs(b) + 2)):
            raise OverflowError("power too large")
        return ctx.power(b, k) if b.imag or k.imag or b.real < 0 else ctx.power(b.real, k.real)

    return {"exp": exp, "sin": trig(ctx.sin), "cos": trig(ctx.cos), "tan": trig(ctx.tan),
            "sinh": hyper(ctx.sinh), "cosh": hyper(ctx.cosh), "tanh": hyper(ctx.tanh), "safepow": safepow}


class _Evaluator:
    """Values of sympy objects at seeded exact sample points, in double and in 50-digit precision.

    Points where an expression is not defined (a pole, a logarithm or root of a negative number)
    give None; two expressions are compared where both are defined.
    """

    def __init__(self, symbols, signs: Mapping[Any, int] | None = None, n: int = _POINTS, seed: int = _SEED):
        self.symbols = tuple(sorted(symbols, key=lambda s: s.name))
        signs = dict(signs or {})
        # wide points first, then points closer to 0 for expressions defined only near it (log((1+x)/(1-x)))
        self.points = _points(self.symbols, signs, n, seed, 1.0) + _points(self.symbols, signs, n, seed + 1, 0.35)
        self._cache: dict[tuple[int, str], tuple] = {}

    def values(self, expr, precise: bool = False) -> list:
        """One value (complex, or an mpmath number if ``precise``; None where undefined) per point."""
        import sympy as sp

        key = (id(expr), "mp" if precise else "d")
        hit = self._cache.get(key)
        if hit is not None and hit[0] is expr:
            return hit[1]
        e = sp.sympify(expr)
        out: list = []
        if e.is_Rational:
            if precise:
                out = [_mp().mpf(e.p) / e.q] * len(self.points)
            else:
                out = [float(e)] * len(self.points)
        else:
            try:
                if precise:
                    f = sp.lambdify(self.symbols, _guard_powers(e), modules=[_mp_names(), "mpmath"])
                else:
                    f = sp.lambdify(self.symbols, e, modules=[_CMATH])
            except Exception:  # noqa: BLE001 - an expression lambdify cannot print
                f = None
            if precise:
                out = [self._call(f, p, True) for p in self.points]
            else:
                out = [self._call(f, p, False) for p in self.points]
        self._cache[key] = (expr, out)
        return out

    def _call(self, f, point, precise: bool):
        if f is None:
            return None
        try:
            if precise:
                mp = _mp()
                v = mp.mpc(f(*[mp.mpf(point[s].p) / point[s].q for s in self.symbols]))
                if not (mp.isfinite(v.real) and mp.isfinite(v.imag)):
                    return None
                if abs(v.imag) > mp.mpf(10) ** (-30) * max(abs(v.real), 1):
                    return None  # not real where every symbol is real: outside the domain
                return v.real
            v = complex(f(*[float(point[s]) for s in self.symbols]))
        except Exception:  # noqa: BLE001 - domain errors, overflow, a function lambdify cannot map
            return None
        if not (math.isfinite(v.real) and math.isfinite(v.imag)):
            return None
        if abs(v.imag) > 1e-9 * max(abs(v.real), 1.0):
            return None
        return v.real

    def same(self, a, b, rel: float | None = None, abs_: float | None = None, decisive: bool = False) -> bool | None:
        """True/False when ``a`` and ``b`` agree/differ where both are defined; None if undecidable.

        With ``rel``/``abs_`` the comparison is in double precision with that tolerance; otherwise it
        is exact for rational numbers and at 50 digits for everything else (a double-precision pass
        first filters; ``decisive`` re-checks a double-precision "differ" at 50 digits, because a
        long expanded polynomial can lose every digit in doubles).
        """
        import sympy as sp

        if rel is not None or abs_ is not None:
            return self._compare(a, b, rel or 0.0, abs_ or 0.0, precise=False)
        ea, eb = sp.sympify(a), sp.sympify(b)
        if ea.is_Rational and eb.is_Rational:
            return bool(ea == eb)
        first = self._compare(a, b, 1e-7, 1e-9, precise=False)
        if first is False and not decisive:
            return False
        return self._compare(a, b, 1e-30, 1e-40, precise=True)

    def _compare(self, a, b, rel: float, abs_: float, precise: bool) -> bool | None:
        va, vb = self.values(a, precise), self.values(b, precise)
        usable = answer_missing = expected_defined = 0
        for x, y in zip(va, vb):
            if y is not None:
                expected_defined += 1
                if x is None:
                    answer_missing += 1
            if x is None or y is None:
                continue
            usable += 1
            if abs(x - y) > abs_ + rel * max(abs(x), abs(y)):
                return False
        if expected_defined >= 4 and answer_missing * 4 > expected_defined:
            return False  # the answer is undefined where the right one is defined
        return True if usable >= 4 else None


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


def _confirm(diffs: list, timeout_s: float) -> list[bool] | None:
    """:func:`symbolic_zero` when a worker is already running; otherwise None at once, and a worker is
    started in the background for the next check (starting one costs seconds on a loaded machine, and
    the 50-digit comparison has already decided the answer)."""
    if all(d == 0 for d in diffs):
        return [True] * len(diffs)
    if not _POOL.pids():
        _POOL.warm_up()
        return None
    return symbolic_zero(diffs, timeout_s)


def _worth_simplifying(d) -> bool:
    """False for differences that sympy would have to expand enormously ((x-a)^6000, symbolic powers of sums):
    those are decided by the 50-digit comparison alone."""
    import sympy as sp

    try:
        if sp.count_ops(d) > 400:
            return False
        for p in d.atoms(sp.Pow):
            k = p.exp
            if (k.is_Integer and abs(int(k)) > 40) or (not k.is_number and p.base.is_Add):
                return False
    except Exception:  # noqa: BLE001
        return False
    return True


# --------------------------------------------------------------------------------------------
# diagnoses
# --------------------------------------------------------------------------------------------

#: The short, stable labels ``Verdict.cause`` takes (a class overview counts them).  The feedback
#: text says the same in a sentence and names the entry or term.
CAUSES: dict[str, str] = {
    "wrong sign": "the whole answer, one entry or one term has the opposite sign",
    "missing factor 2": "the answer or one term is half what it should be (the Coriolis term's 2)",
    "wrong coefficient": "one term has another numeric factor",
    "missing term": "one term of the right answer is missing",
    "extra term": "one term too many",
    "mm vs m": "a length in mm where metres are expected (or the other way round)",
    "degrees in trig": "an angle in degrees inside sin/cos/tan, where radians are meant",
    "rounding": "a number close to the right one: digits or rounding",
    "numbers for symbols": "the right value, but numbers written where the exercise wants its symbols",
    "transposed": "the whole matrix transposed",
    "transposed rotation": "only the rotation block of a homogeneous transform transposed",
    "inverse": "the inverse matrix written instead of the matrix",
    "row order": "a Jacobian stacked as [w; v] instead of [v; w]",
    "prismatic column": "a Jacobian column [z; 0] (prismatic form) for a revolute joint",
    "row vs column": "a row vector where a column is expected (or the other way round)",
    "index swap": "a Christoffel symbol with its indices swapped (another c_ijk of the same arm)",
    "not Christoffel form": "a C(q, q̇) with the same C q̇ that is not the Christoffel form",
    "twice the value": "twice the right value (a missing 1/2)",
    "theta/alpha swap": "theta and alpha exchanged in a DH matrix",
    "modified DH": "the modified (Craig) DH matrix instead of the standard one",
    "wrong formula": "the formula of another quantity (the seed's c_121 = 1/2 dd_12/dq_2 = 0)",
    "wrong coordinates": "absolute angles where the arm uses relative ones (or the other way round)",
    "l for lc": "a link length l_i where the distance l_ci to the centre of mass belongs",
    "digit swap": "the right digits in another order (the seed's 239.2 for 392.2)",
    "known mistake": "a wrong answer the exercise names (its feedback says which)",
    "extra symbol": "the answer depends on a symbol the right one does not",
    "wrong shape": "a matrix of another shape, or a matrix where one expression is expected",
}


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
    values: Mapping[Any, Any] = field(default_factory=dict)
    """Numeric values of the exercise's parameters (d1 -> 0.089159), for "numbers for symbols"."""
    hint_labels: Mapping[str, str] = field(default_factory=dict)
    """Hint text -> its cause label (default "known mistake")."""

    def same(self, a, b) -> bool:
        """a and b (matrices or expressions) have the same shape and agree numerically in every entry."""
        import sympy as sp

        if not isinstance(a, sp.MatrixBase) and not isinstance(b, sp.MatrixBase):
            return self.evaluator.same(a, b, self.rel_tol, self.abs_tol) is True
        if getattr(a, "shape", None) != getattr(b, "shape", None):
            return False
        return all(self.evaluator.same(x, y, self.rel_tol, self.abs_tol) is True for x, y in zip(a, b))

    def numeric(self, M):
        """``M`` with the exercise's parameters replaced by their values."""
        return M.subs(self.values) if self.values else M


Found = "tuple[str, str] | None"
"""A diagnosis result: (label from :data:`CAUSES`, sentence for the student), or None."""
Diagnosis = Callable[[Case], Found]


def _homogeneous(M) -> bool:
    return M.shape == (4, 4) and list(M[3, :]) == [0, 0, 0, 1]


def _transposed(c: Case) -> Found:
    if not c.scalar and c.expected.shape != (1, 1) and c.expected != c.expected.T and c.same(c.answer, c.expected.T):
        return "transposed", "you wrote the transpose of the matrix (rows and columns exchanged)"
    return None


def _transposed_rotation(c: Case) -> Found:
    E = c.expected
    if c.scalar or not _homogeneous(E) or E[:3, :3] == E[:3, :3].T:
        return None
    M = E.copy()
    M[:3, :3] = E[:3, :3].T
    if c.same(c.answer, M):
        return "transposed rotation", "only the rotation block is transposed: its columns are the axes of the new frame in the old one"
    return None


def _inverse(c: Case) -> Found:
    import sympy as sp

    E = c.expected
    if c.scalar or E.rows != E.cols:
        return None
    if _homogeneous(E):
        R, p = E[:3, :3], E[:3, 3]
        inv = (R.T).row_join(-R.T * p).col_join(sp.Matrix([[0, 0, 0, 1]]))
    elif E.rows <= 3:
        inv = E.inv()
    else:
        return None
    if inv != E and c.same(c.answer, inv):
        return "inverse", "this is the inverse of the matrix (the transform from the new frame back to the old one)"
    return None


def _row_order(c: Case) -> Found:
    E = c.expected
    if not c.scalar and E.shape[0] == 6:
        swapped = E[3:, :].col_join(E[:3, :])
        if c.same(c.answer, swapped):
            return "row order", "the rows are stacked as [w; v]; this course writes the Jacobian as [v; w] (linear velocity first)"
    return None


def _prismatic_columns(c: Case) -> Found:
    """Jacobian columns [z_{i-1}; 0] (the prismatic form) where the joint is revolute ([z x (o_n - o_{i-1}); z])."""
    import sympy as sp

    E, A = c.expected, c.answer
    if c.scalar or E.rows != 6 or A.shape != E.shape:
        return None
    cols = []
    for j in range(E.cols):
        z = E[3:, j]
        if all(x == 0 for x in z) or c.same(A[:, j], E[:, j]):
            continue
        if c.same(A[:, j], z.col_join(sp.zeros(3, 1))):
            cols.append(j)
        else:
            return None
    if cols:
        names = ", ".join(str(j + 1) for j in cols)
        return "prismatic column", (f"column{'s' if len(cols) > 1 else ''} {names} "
                                    f"{'are' if len(cols) > 1 else 'is'} [z_(i-1); 0], the column of a prismatic joint; "
                                    f"a revolute joint's column is [z_(i-1) x (o_n - o_(i-1)); z_(i-1)]")
    return None


def _rates(symbols) -> list:
    """The joint velocity symbols (qd1, qd2, ...) in index order."""
    found = {}
    for s in symbols:
        form = _joint_form(s.name)
        if form and form[1] == 1:
            found.setdefault(form[2], s)
    return [found[k] for k in sorted(found)]


def _not_christoffel(c: Case) -> Found:
    import sympy as sp

    E, A = c.expected, c.answer
    if c.scalar or E.rows != E.cols or A.shape != E.shape:
        return None
    qd = _rates(E.free_symbols)
    if len(qd) != E.rows or any(qd[k] not in E.free_symbols for k in range(len(qd))):
        return None
    v = sp.Matrix(qd)
    if c.same(A * v, E * v):
        return "not Christoffel form", ("your C gives the same C q̇ (the same equations of motion), but it is not the "
                                        "Christoffel form C_kj = Σ_i c_ijk q̇_i; only that one makes Ḋ - 2C skew-symmetric")
    return None


def _sign_flip(c: Case) -> Found:
    return ("wrong sign", "the whole answer has the wrong sign") if c.same(c.answer, -c.expected) else None


def _scale(c: Case) -> Found:
    for E in (c.expected, c.numeric(c.expected)) if c.values else (c.expected,):
        if c.same(c.answer, E * 1000):
            return "mm vs m", "off by a factor of 1000: a length in mm where metres are expected"
        if c.same(c.answer, E / 1000):
            return "mm vs m", "off by a factor of 1/1000: a length in metres where mm are expected"
    return None


def _half(c: Case) -> Found:
    import sympy as sp

    if c.same(c.answer, c.expected * 2):
        return "twice the value", "twice the right value: a missing factor 1/2?"
    if c.same(c.answer, c.expected * sp.Rational(1, 2)):
        return "missing factor 2", "half the right value: a factor 2 is missing"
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


def _theta_alpha(c: Case) -> Found:
    syms = _named_dh_symbols(c)
    if syms is None:
        return None
    th, _, _, al = syms
    swapped = c.expected.subs({th: al, al: th}, simultaneous=True)
    if c.same(c.answer, swapped):
        return "theta/alpha swap", ("theta and alpha are exchanged: theta (about z) goes in the first two columns, "
                                    "alpha (about x) in the rotation's lower rows")
    return None


def _modified_dh(c: Case) -> Found:
    syms = _named_dh_symbols(c)
    if syms is None or c.expected.shape != (4, 4) or None in syms:
        return None
    import sympy as sp

    th, d, a, al = syms
    ct, st, ca, sa = sp.cos(th), sp.sin(th), sp.cos(al), sp.sin(al)
    modified = sp.Matrix([[ct, -st, 0, a], [st * ca, ct * ca, -sa, -d * sa], [st * sa, ct * sa, ca, d * ca], [0, 0, 0, 1]])
    if c.same(c.answer, modified):
        return "modified DH", "this is the modified (Craig) DH matrix; this course uses standard DH: Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha)"
    return None


def _hinted(c: Case) -> Found:
    for cause, wrong in c.hints.items():
        if c.same(c.answer, wrong):
            label = c.hint_labels.get(cause, "known mistake")
            text = cause[len(label) + 1:].strip() if cause.startswith(label + ":") else cause
            return label, text
    return None


def _whole_numbers_for_symbols(c: Case) -> Found:
    return _numbers_for_symbols(c.expected, c.answer, c) if c.scalar else None


def _whole_degrees(c: Case) -> Found:
    return _degrees(c.expected[0, 0], c.answer[0, 0], c) if c.scalar else None


def _whole_rounding(c: Case) -> Found:
    return _rounding(c.expected[0, 0], c.answer[0, 0], c) if c.scalar else None


def _one_term_whole(c: Case) -> Found:
    return _one_term(c.expected[0, 0], c.answer[0, 0], c) if c.scalar else None


# -- per entry (and for scalars) -----------------------------------------------------------------

def _numbers_for_symbols(expected, answer, c: Case) -> Found:
    import sympy as sp

    if not c.values:
        return None
    E = sp.Matrix(expected) if isinstance(expected, sp.MatrixBase) else expected
    used = [s for s in E.free_symbols if s in c.values]
    A = answer
    left = [s for s in used if s not in A.free_symbols]
    if not left:
        return None
    partial = E.subs({s: c.values[s] for s in left})
    if c.same(A, partial):
        names = ", ".join(sorted(s.name for s in left))
        return "numbers for symbols", f"right value, but write it with {names} (the exercise wants the symbol{'s' if len(left) > 1 else ''}, not the number{'s' if len(left) > 1 else ''})"
    for k in (1000, sp.Rational(1, 1000)):
        if c.same(A, partial * k) and partial != 0:
            return "mm vs m", f"a factor {k} off: a length in {'mm' if k == 1000 else 'm'} where {'m' if k == 1000 else 'mm'} are expected"
    return None


def _to_radians(expr):
    """``expr`` with the numbers inside sin/cos/tan read as degrees."""
    import sympy as sp

    def conv(arg):
        if arg.is_Number:
            return arg * sp.pi / 180
        if arg.is_Add:
            return sp.Add(*[conv(t) if t.is_Number else t for t in arg.args])
        return arg

    return expr.replace(lambda e: isinstance(e, (sp.sin, sp.cos, sp.tan)), lambda e: e.func(conv(e.args[0])))


def _degrees(expected, answer, c: Case) -> Found:
    import sympy as sp

    trig = [t for t in answer.atoms(sp.sin, sp.cos, sp.tan)
            if any(a.is_Number and abs(a) >= 5 for a in sp.Add.make_args(t.args[0]))]
    if not trig:
        return None
    if c.same(_to_radians(answer), expected):
        shown = ", ".join(sorted(str(t) for t in trig)[:2])
        return "degrees in trig", f"an angle in degrees inside a trigonometric function ({shown}): write 90° as pi/2 (or type 90°)"
    return None


def _rounding(expected, answer, c: Case) -> Found:
    import sympy as sp

    if expected.free_symbols or answer.free_symbols or not expected.is_number or not answer.is_number:
        return None
    try:
        e, a = float(expected), float(answer)
    except (TypeError, ValueError):
        return None
    if e == 0 or a == e or not math.isfinite(a):
        return None
    rel = abs(a - e) / abs(e)
    if rel < 0.01:
        return "rounding", f"close, but not the right number ({a:.12g}): check the digits / rounding"
    return None


def _shorthand(e) -> str:
    """Spong's c1, s23 for cos(q1), sin(q2 + q3); other factors as written."""
    import sympy as sp

    if isinstance(e, (sp.sin, sp.cos)):
        parts = sp.Add.make_args(e.args[0])
        idx = [_joint_form(p.name) for p in parts if p.is_Symbol]
        if len(idx) == len(parts) and all(f and f[1] == 0 for f in idx):
            return ("s" if isinstance(e, sp.sin) else "c") + "".join(str(f[2]) for f in idx)
    if e.is_Symbol:
        form = _joint_form(e.name)
        return _shown("q", form[1], form[2]) if form and form[1] else e.name
    if e.is_Pow and e.exp == 2:
        return _shorthand(e.base) + "²"
    if e.is_Pow and e.exp.is_Integer:
        return f"{_shorthand(e.base)}^{e.exp}"
    return str(e)


def _term_name(t, others) -> str:
    """How to name a term for the student: its velocity/acceleration factors ("the q̇1 q̇2 term") when
    they single it out, else all its factors ("the d5 s234 term")."""
    import sympy as sp

    def factors(x):
        _, rest = x.as_coeff_Mul()
        return [f for f in sp.Mul.make_args(rest) if f != 1]

    def rate_part(x):
        return [f for f in factors(x) if any((_joint_form(s.name) or (0, 0))[1] for s in f.free_symbols)]

    mine = rate_part(t)
    if mine and sum(1 for o in others if sorted(map(str, rate_part(o))) == sorted(map(str, mine))) == 1:
        chosen = mine
    else:
        chosen = factors(t)
    return " ".join(sorted((_shorthand(f) for f in chosen), key=lambda w: (not w[0].isalpha() or w[0] in "cs", w))) or "constant"


def _candidate_terms(expected):
    """(term, prefix factor, the terms it is named among): the top-level terms, the expanded terms and
    the terms inside one sum factor of a product (a2 a3 s3 s5 (a2 c2 + a3 c23 + d5 s234))."""
    import sympy as sp

    out = []
    if sp.count_ops(expected) > 300 or not _worth_simplifying(expected):
        return out  # no expanding (x - a)**6000 in the server process
    top = sp.Add.make_args(expected)
    if len(top) > 1:
        out += [(t, sp.Integer(1), top) for t in top]
    if expected.is_Mul:
        sums = [f for f in expected.args if f.is_Add]
        if len(sums) == 1:
            rest = expected / sums[0]
            inner = sp.Add.make_args(sums[0])
            out += [(t, rest, inner) for t in inner]
    expanded = sp.Add.make_args(sp.expand(expected))
    if 1 < len(expanded) <= 40:
        out += [(t, sp.Integer(1), expanded) for t in expanded if all(t != o[0] for o in out)]
    return out


def _one_term(expected, answer, c: Case) -> Found:
    """One term with the wrong coefficient (the sign, a missing factor 2, missing entirely)."""
    import sympy as sp

    ev = c.evaluator
    va, ve = ev.values(answer), ev.values(expected)
    for t, prefix, among in _candidate_terms(expected)[:60]:
        full = prefix * t
        vt = ev.values(full)
        ratios = [(a - e) / x for a, e, x in zip(va, ve, vt) if a is not None and e is not None and x is not None and abs(x) > 1e-9]
        if len(ratios) < 4 or max(ratios) - min(ratios) > 1e-6 * max(1.0, abs(ratios[0])):
            continue
        k = sp.nsimplify(round(ratios[0], 8), rational=True)
        if k == 0 or not c.same(answer, expected + k * full):
            continue
        rho = 1 + k
        name = f"the {_term_name(t, among)} term"
        if rho == -1:
            return "wrong sign", f"{name} has the wrong sign"
        if rho == 0:
            return "missing term", f"{name} is missing"
        if rho == sp.Rational(1, 2):
            return "missing factor 2", f"{name} is missing a factor 2"
        return "wrong coefficient", f"{name} has {_fmt(rho)} times its right coefficient"
    return _extra_term(expected, answer, c)


def _extra_term(expected, answer, c: Case) -> Found:
    """The answer is the right one plus one more term (written the same way, so that it shows after expanding)."""
    import sympy as sp

    diff = answer - expected
    if sp.count_ops(diff) > 150 or not _worth_simplifying(diff):
        return None
    extra = sp.expand(diff)
    if extra == 0 or extra.is_Add:
        return None
    return "extra term", f"the {_term_name(extra, [extra])} term does not belong in the answer"


def _fmt(x) -> str:
    return str(x)


def _entry_cause(expected, answer, c: Case) -> Found:
    same = lambda a, b: c.evaluator.same(a, b, c.rel_tol, c.abs_tol) is True  # noqa: E731
    if expected != 0 and same(answer, -expected):
        return "wrong sign", "wrong sign"
    if expected != 0 and same(answer, expected * 1000):
        return "mm vs m", "a factor 1000 too large: mm instead of m?"
    if expected != 0 and same(answer, expected / 1000):
        return "mm vs m", "a factor 1000 too small: m instead of mm?"
    for diagnose in (_numbers_for_symbols, _degrees, _rounding):
        found = _safely(diagnose, expected, answer, c)
        if found:
            return found
    if expected != 0 and same(answer, expected * 2):
        return "twice the value", "twice the right value: a missing 1/2?"
    return _one_term(expected, answer, c)


#: Whole-answer diagnoses, tried in order; the first that recognises the mistake is reported.
DIAGNOSES: list[Diagnosis] = [
    _hinted, _transposed_rotation, _transposed, _inverse, _row_order, _not_christoffel, _prismatic_columns,
    _sign_flip, _whole_numbers_for_symbols, _scale, _whole_degrees, _whole_rounding, _half, _theta_alpha,
    _modified_dh, _one_term_whole,
]
#: Per-entry diagnoses for matrices: ``f(expected_entry, answer_entry, case) -> (label, sentence) | None``.
ENTRY_DIAGNOSES: list[Callable[[Any, Any, Case], Found]] = [_entry_cause]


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
    signs: Mapping[Any, int] | None = None,
    values: Mapping[Any, Any] | None = None,
    hint_labels: Mapping[str, str] | None = None,
) -> Verdict:
    """Check ``text`` (what the student typed) against ``expected``; never raises for any text.

    ``expected``: sympy expression, sympy Matrix (or nested list) or number; names in ``text``
    are matched to its free symbols by name (``q_1`` for ``q1``, ``\\theta_1`` for ``theta1``,
    ``\\dot q_1`` for ``qd1``; θ1 is read as q1 when the answer is in q, with a note), and
    Spong's ``c12``/``s_{234}``/``c_\\theta`` mean cos(q1 + q2), sin(q2 + q3 + q4), cos(theta)
    unless they are symbols themselves.  ``names``: further sympy symbols the answer may use
    (e.g. all of the robot's parameters).  ``hints``: cause -> a likely wrong answer, reported
    when the answer equals it (``hint_labels``: cause -> label for ``Verdict.cause``).
    ``rel_tol``/``abs_tol``: accept numeric answers within this tolerance (e.g. measured values);
    by default equivalence is exact.  ``signs``: symbol -> +1/-1 for symbols known to be positive
    or negative (lengths, masses; a symbol's own sympy assumptions count too); every other
    symbol is real of either sign.  ``values``: symbol -> number, the exercise's parameter values
    (to recognise numbers written for symbols).  ``timeout_s`` bounds the symbolic confirmation
    (a numerically equal answer is accepted if it does not finish).

    >>> check_answer(0.5, "1/2").correct, check_answer(0.5, "sin(pi/6)").method
    (True, 'symbolic')
    >>> print(check_answer(1, "import os").feedback)
    I cannot read this answer: this is not a formula I can read near character 1: check brackets and operators (Python code is not accepted here: write a formula)
    """
    try:
        return _check(expected, text, dict(hints or {}), set(names), rel_tol, abs_tol, timeout_s,
                      dict(signs or {}), dict(values or {}), dict(hint_labels or {}))
    except (RecursionError, MemoryError):
        return Verdict(False, "I cannot read this answer: it is too complicated (too deeply nested or too large)")
    except Exception as exc:  # noqa: BLE001 - the contract: a verdict for any text, never a traceback
        return Verdict(False, f"I could not check this answer ({type(exc).__name__}); please write it another way.")


def _as_matrix(value):
    import sympy as sp

    if isinstance(value, sp.MatrixBase):
        return sp.Matrix(value), False
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist") and getattr(value, "ndim", 0) >= 1:
        return sp.Matrix(value.tolist() if hasattr(value, "tolist") else value), False
    return sp.Matrix([[sp.sympify(value)]]), True


def _check(expected, text, hints, names, rel_tol, abs_tol, timeout_s, signs, values, hint_labels) -> Verdict:
    import sympy as sp

    E, scalar = _as_matrix(expected)
    symbols = E.free_symbols | {s for s in names if getattr(s, "is_Symbol", False)}
    try:
        given, notes = _read(text, symbols, E.free_symbols)
    except FormulaError as exc:
        return Verdict(False, f"I cannot read this answer: {exc}")
    except (TypeError, ValueError, ArithmeticError, sp.SympifyError) as exc:
        return Verdict(False, f"I cannot read this answer: {type(exc).__name__}: {exc}")
    note = f" (I read {', '.join(n[5:] for n in notes)}.)" if notes else ""
    is_matrix = isinstance(given, sp.MatrixBase)
    if scalar and is_matrix:
        if given.shape == (1, 1):
            given, is_matrix = given[0, 0], False
        else:
            return Verdict(False, f"a single expression is expected, not a {_shape(given)} matrix", cause="wrong shape", method="")
    A = given if is_matrix and not scalar else sp.Matrix([[given]]) if not is_matrix else given
    if not scalar and not is_matrix:
        return Verdict(False, f"a {_shape(E)} matrix is expected, not a single expression: write [[a, b], [c, d]]", cause="wrong shape")
    hints = {cause: _as_matrix(wrong)[0] for cause, wrong in hints.items()}
    used = A.free_symbols | E.free_symbols | {s for h in hints.values() for s in h.free_symbols}
    evaluator = _Evaluator(used, signs)
    case = Case(E, A, scalar, hints, evaluator, rel_tol, abs_tol, values, hint_labels)

    if A.shape != E.shape:
        if A.shape == E.T.shape and case.same(A, E.T):
            if 1 in E.shape:
                kind = "column" if E.cols == 1 else "row"
                return Verdict(False, f"Right values, but a {kind} vector is expected ({_shape(E)}); you wrote a "
                                      f"{'row' if kind == 'column' else 'column'} ({_shape(A)})"
                                      f"{': write [[a], [b], [c]] or [a, b, c]' if kind == 'column' else ''}.",
                               cause="row vs column", method="numeric")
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
            s = evaluator.same(A[r, c], E[r, c], rel_tol, abs_tol, decisive=True)
            if s is False:
                wrong.append((r, c))
            elif s is None:
                undecided.append((r, c))

    method = "numeric"
    if not wrong and not tolerant:
        cells = undecided or [(r, c) for r in range(E.rows) for c in range(E.cols)]
        diffs = [A[r, c] - E[r, c] for r, c in cells]
        if undecided:
            proven = symbolic_zero(diffs, timeout_s)  # nothing else can decide these
        elif all(_worth_simplifying(d) for d in diffs):
            proven = _confirm(diffs, min(timeout_s, SYMBOLIC_BUDGET_S))
        else:
            proven = []
        if proven is not None and proven and all(proven):
            method, undecided = "symbolic", []
        elif undecided:
            if proven is None:
                return Verdict(False, "I could not decide this answer: it cannot be evaluated at the test points "
                                      "(a division by zero?) and simplifying it took too long.", method="numeric")
            wrong = [cell for cell, ok in zip(cells, proven) if not ok]
    elif undecided:
        wrong.extend(undecided)

    if not wrong:
        return Verdict(True, "Correct." + note, [], None, method)

    found = next((f for diagnose in DIAGNOSES if (f := _safely(diagnose, case))), None)
    stray = sorted(s.name for s in A.free_symbols - E.free_symbols)
    if stray and found is None:
        found = ("extra symbol", f"the right answer does not depend on {', '.join(stray)}")
    if scalar:
        feedback = "Not correct" + (f": {found[1]}." if found else ".") + note
        return Verdict(False, feedback, [], found[0] if found else None, method)
    wrong.sort()
    parts, labels = [], []
    for r, c in wrong:
        why = None if found else next((m for d in ENTRY_DIAGNOSES if (m := _safely(d, E[r, c], A[r, c], case))), None)
        if why:
            labels.append(why[0])
        parts.append(f"row {r + 1}, column {c + 1}" + (f" ({why[1]})" if why else ""))
    n = len(wrong)
    feedback = f"{n} entr{'y is' if n == 1 else 'ies are'} wrong: " + "; ".join(parts) + "."
    if found:
        feedback += f" Likely cause: {found[1]}."
        label = found[0]
    else:
        label = max(labels, key=labels.count) if labels else None
    return Verdict(False, feedback + note, wrong, label, method)


def _safely(fn, *args):
    try:
        return fn(*args)
    except Exception:  # noqa: BLE001 - a diagnosis that fails just does not apply
        return None


def _shape(M) -> str:
    return f"{M.rows} x {M.cols}"
