"""Symbolic kinematics speed: cold UR5 det J, frames and J, and MathML rendering.

    /work/venv/bin/python benchmarks/bench_symbolic.py        (or benchmarks/run_all.py symbolic)

Every ratio is against a baseline measured in the same run on the same machine:
- ``robots.symbolic.det_jacobian(ur5)`` cold, in a fresh interpreter (imports done, caches empty),
  vs the naive route: the base-frame J from the raw products A_1...A_i, ``sympy.simplify(J.det())``,
  stopped at ``CAP`` seconds (then reported as "> CAP s" and the ratio is a lower bound);
- ``frames`` + ``jacobian`` of the UR5 cold vs the seed code's route (``trigsimp(expand(e))`` on each
  entry of each T_0^i and of J), same cap; and vs ``sympy.physics.mechanics`` building the same chain
  (frames by ``orientnew``, points by ``locatenew``, J from position and angular velocity);
- the 6 x 6 numeric Jacobian as MathML per call (slider callbacks): ``numeric_matrix_mathml`` vs
  LaTeX of a sympy Matrix of the same numbers through ``latex2mathml``.
Cold times are the best of ``REPEATS`` fresh interpreters, wall clock and CPU (process) time: the
machine is shared, and CPU time shows what the code costs when the box is busy.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.timing import best_per_call  # noqa: E402

CAP = 60.0
REPEATS = 3

Row = dict

_PRELUDE = f"""
import json, sys, time
sys.path.insert(0, {str(ROOT)!r})
import sympy as sp
import robots
from robots import symbolic
arm = robots.load("ur5")
t0, c0 = time.perf_counter(), time.process_time()
print(json.dumps({{"import_cpu": c0}}), flush=True)
"""
_REPORT = """
print(json.dumps({"wall": time.perf_counter() - t0, "cpu": time.process_time() - c0, "result": str(result)}))
"""

FAST_DET = "result = symbolic.det_jacobian(arm)"
FAST_FRAMES = "symbolic.frames(arm); result = symbolic.jacobian(arm)[0, 0]"

NAIVE_DET = """
T = [sp.eye(4)]
for entries in symbolic.row_entries(arm):
    T.append(T[-1] * symbolic.dh_matrix(*entries))
o_n = T[-1][:3, 3]
J = sp.Matrix.hstack(*[T[i][:3, 2].cross(o_n - T[i][:3, 3]).col_join(T[i][:3, 2]) for i in range(6)])
result = sp.simplify(J.det())
"""
SEED_FRAMES = """
def tidy(e):
    return sp.trigsimp(sp.expand(e)) if not e.is_number else e
T = [sp.eye(4)]
for entries in symbolic.row_entries(arm):
    T.append((T[-1] * symbolic.dh_matrix(*entries)).applyfunc(tidy))
o_n = T[-1][:3, 3]
J = sp.Matrix.hstack(*[T[i][:3, 2].cross(o_n - T[i][:3, 3]).applyfunc(tidy).col_join(T[i][:3, 2]) for i in range(6)])
result = J[0, 0]
"""
MECHANICS_FRAMES = """
from sympy.physics import mechanics as me
q = symbolic.joint_symbols(arm)
qt = me.dynamicsymbols(f"q1:{len(q) + 1}")
to_t = dict(zip(q, qt))
N = me.ReferenceFrame("N")
O = me.Point("O")
F, P, T = N, O, []
for i, (theta, d, a, alpha) in enumerate(symbolic.row_entries(arm), start=1):
    Z = F.orientnew(f"Z{i}", "Axis", [theta.xreplace(to_t), F.z])
    P = P.locatenew(f"O{i}", d.xreplace(to_t) * F.z + a * Z.x)
    F = Z.orientnew(f"F{i}", "Axis", [alpha, Z.x])
    T.append((N.dcm(F), P.pos_from(O).to_matrix(N)))
p = T[-1][1]
w = F.ang_vel_in(N).to_matrix(N)
qd = [x.diff(me.dynamicsymbols._t) for x in qt]
J = p.jacobian(qt).col_join(w.jacobian(qd))


class Check:  # printed after the timing: max |J - robots.jacobian| at a random pose
    def __str__(self):
        import numpy as np
        rng = np.random.default_rng(1)
        values = rng.uniform(-3, 3, len(q))
        subs = {**{s: arm.parameters[s.name] for s in J.free_symbols if s.name in arm.parameters},
                **dict(zip(qt, values))}
        ours = robots.jacobian(arm, values)
        theirs = np.array(J.xreplace(subs).evalf(), dtype=float)
        return str(float(np.max(np.abs(ours - theirs))))


result = Check()
"""


def row(name: str, value: float, unit: str, baseline: float | None = None, ratio: float | None = None, note: str = "") -> Row:
    return {"name": name, "value": value, "unit": unit, "baseline": baseline, "ratio": ratio, "note": note}


def cold(code: str, *, cap: float = CAP) -> dict:
    """Run ``code`` after the prelude in a fresh interpreter: {"wall", "cpu", "result"}, or, when it runs
    past ``cap`` wall seconds, {"wall": None, "cpu_used": CPU seconds it had used when stopped}."""
    import os

    start = time.perf_counter()
    p = subprocess.Popen([sys.executable, "-c", _PRELUDE + code + _REPORT], stdout=subprocess.PIPE, text=True)
    import_cpu = json.loads(p.stdout.readline())["import_cpu"]  # the imports are not timed
    try:
        out, _ = p.communicate(timeout=cap)
    except subprocess.TimeoutExpired:
        p.kill()
        _, _, usage = os.wait4(p.pid, 0)
        p.returncode = -9
        p.stdout.close()
        return {"wall": None, "cpu_used": usage.ru_utime + usage.ru_stime - import_cpu}
    return {**json.loads(out.strip().splitlines()[-1]), "total": time.perf_counter() - start}


def best_cold(code: str, repeats: int = REPEATS) -> dict:
    runs = [cold(code) for _ in range(repeats)]
    if any(r["wall"] is None for r in runs):
        raise RuntimeError("the fast route ran past the cap")
    return {key: min(r[key] for r in runs) for key in ("wall", "cpu", "total")} | {"result": runs[0]["result"]}


def per_call_us(fn: Callable[[], object], *, calls: int = 200, repeats: int = 5) -> float:
    return best_per_call(fn, calls=calls, repeats=repeats) * 1e6


def _vs(name: str, fast: dict, base: dict, what: str) -> list[Row]:
    if base["wall"] is None:
        return [row(f"{name} (wall)", fast["wall"], "s", None, CAP / fast["wall"],
                    f"baseline {what}: > {CAP:.0f} s (stopped); ratio is a lower bound"),
                row(f"{name} (CPU)", fast["cpu"], "s", None, base["cpu_used"] / fast["cpu"],
                    f"baseline {what}: > {base['cpu_used']:.1f} s CPU when stopped; ratio is a lower bound")]
    return [row(f"{name} ({label})", fast[key], "s", base[key], base[key] / fast[key], f"baseline {what}; ratio = speed-up")
            for key, label in (("wall", "wall"), ("cpu", "CPU"))]


def run() -> list[Row]:
    import numpy as np
    import sympy as sp

    import robots
    from robots import printing

    rows: list[Row] = []
    det = best_cold(FAST_DET)
    expected = "a2*a3*(a2*cos(q2) + a3*cos(q2 + q3) + d5*sin(q2 + q3 + q4))*sin(q3)*sin(q5)"
    if det["result"] != expected:
        raise AssertionError(f"det_jacobian(ur5) gave {det['result']}")
    naive = cold(NAIVE_DET)
    if naive["wall"] is not None:  # same det? (it would be in unfactored form)
        arm = robots.load("ur5")
        q = np.random.default_rng(0).uniform(-3, 3, 6)
        values = {**{k: v for k, v in arm.parameters.items()}, **{f"q{i + 1}": x for i, x in enumerate(q)}}
        a, b = (float(sp.sympify(r).subs(values)) for r in (naive["result"], expected))
        if abs(a - b) > 1e-9:
            raise AssertionError("the naive det J differs from det_jacobian")
    rows += _vs("UR5 det J, factored, cold", det, naive, "sympy.simplify(det J) of the raw base-frame J")
    rows.append(row("UR5 det J, whole fresh process", det["total"], "s", None, None,
                    "interpreter start + import sympy, robots.symbolic + det_jacobian (wall); target < 3 s"))

    frames = best_cold(FAST_FRAMES)
    seed = cold(SEED_FRAMES)
    rows += _vs("UR5 frames T_0^i + J, cold", frames, seed, "trigsimp(expand(entry)) per entry (the seed code)")
    mech = best_cold(MECHANICS_FRAMES)
    if not float(mech["result"]) < 1e-9:
        raise AssertionError(f"sympy.physics.mechanics' UR5 Jacobian differs from robots.jacobian by {mech['result']}")
    rows += [row(f"UR5 frames T_0^i + J, cold vs sympy.physics.mechanics ({label})", frames[key], "s", mech[key],
                 mech[key] / frames[key],
                 "baseline: the same DH chain as mechanics ReferenceFrame.orientnew + Point.locatenew, J from "
                 "the tool point's position and F6's angular velocity (unsimplified, as mechanics gives it); "
                 f"same J checked numerically (max diff {float(mech['result']):.1e}); ratio = speed-up")
             for key, label in (("wall", "wall"), ("cpu", "CPU"))]

    arm = robots.load("ur5")
    J = robots.kinematics(arm, arm.home).jacobian
    fast_us = per_call_us(lambda: printing.numeric_matrix_mathml(J, 3))
    slow_us = per_call_us(lambda: printing.latex_to_mathml.__wrapped__(sp.latex(sp.Matrix(np.round(J, 3)))), calls=20)
    rows.append(row("6x6 numeric J as MathML", fast_us, "us/call", slow_us, slow_us / fast_us,
                    "baseline: sympy Matrix -> latex -> latex2mathml (uncached); target: well under a 5 ms callback"))
    t0 = time.perf_counter()
    printing.dh_table_mathml(arm, symbolic=True)
    first = time.perf_counter() - t0
    cached_us = per_call_us(lambda: printing.dh_table_mathml(arm, symbolic=True), calls=2000)
    rows.append(row("UR5 symbolic DH table as MathML, cached", cached_us, "us/call", first * 1e6, first * 1e6 / cached_us,
                    "baseline: the first (uncached) call in this process"))
    return rows


def main() -> None:
    rows = run()
    print(f"| {'measurement':44} | {'value':>10} | {'unit':7} | {'baseline':>10} | {'ratio':>8} | note")
    print(f"|{'-' * 46}|{'-' * 12}|{'-' * 9}|{'-' * 12}|{'-' * 10}|------")
    for r in rows:
        base = "-" if r["baseline"] is None else f"{r['baseline']:.4g}"
        ratio = "-" if r["ratio"] is None else (f">{r['ratio']:.3g}" if r["baseline"] is None else f"{r['ratio']:.3g}")
        print(f"| {r['name']:44} | {r['value']:10.4g} | {r['unit']:7} | {base:>10} | {ratio:>8} | {r['note']}")


if __name__ == "__main__":
    main()
