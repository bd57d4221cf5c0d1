"""Kinematics speed: robots.kinematics against plain numpy, batch against per-call, import time.

    /work/venv/bin/python benchmarks/bench_kinematics.py        (or benchmarks/run_all.py)

Every ratio is against a baseline measured in the same run on the same machine:
- UR5 frames + J + det J per call: ``robots.kinematics`` vs the textbook numpy code below
  (an ``np.array`` per A_i, ``@``, ``np.cross``, ``np.linalg.det``), checked to give the same numbers;
- ``robots.kinematics_batch`` on 10 000 configurations (plus a stacked det) vs per-call, per configuration;
- ``import robots`` in a fresh interpreter vs ``import numpy`` (robots needs numpy anyway);
- the UR5 meshes: first ``robots.urdf.visual_meshes`` call vs yourdfpy loading the same URDF with meshes;
- Robotics Toolbox for Python ``jacob0`` on the same DH table, if it can be imported (here or by the
  interpreter named in ``$RTB_PYTHON``); it is not a project dependency.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import robots  # noqa: E402
from benchmarks.timing import per_call_us  # noqa: E402

Row = dict


def row(name: str, value: float, unit: str, baseline: float | None = None, ratio: float | None = None, note: str = "") -> Row:
    return {"name": name, "value": value, "unit": unit, "baseline": baseline, "ratio": ratio, "note": note}


# -- the plain baseline ------------------------------------------------------------------------
def numpy_kinematics(dh: list[tuple[float, float, float, float]], q: np.ndarray) -> tuple[list[np.ndarray], np.ndarray, float]:
    """Frames, geometric J [v; w] at o_n and det J, the way a course notebook writes it (revolute joints)."""
    T = np.eye(4)
    frames = [T]
    for (theta, d, a, alpha), qi in zip(dh, q):
        ct, st = np.cos(qi + theta), np.sin(qi + theta)
        ca, sa = np.cos(alpha), np.sin(alpha)
        A = np.array([[ct, -st * ca, st * sa, a * ct],
                      [st, ct * ca, -ct * sa, a * st],
                      [0.0, sa, ca, d],
                      [0.0, 0.0, 0.0, 1.0]])
        T = T @ A
        frames.append(T)
    o_n = T[:3, 3]
    J = np.empty((6, len(dh)))
    for i in range(len(dh)):
        z, o = frames[i][:3, 2], frames[i][:3, 3]
        J[:3, i] = np.cross(z, o_n - o)
        J[3:, i] = z
    return frames, J, float(np.linalg.det(J))


# -- measurements --------------------------------------------------------------------------------
def bench_per_call(arm: robots.Robot, Q: np.ndarray) -> list[Row]:
    dh = [(r.theta, r.d, r.a, r.alpha) for r in arm.dh]
    for q in Q[:50]:  # same numbers, or the comparison means nothing
        k = robots.kinematics(arm, q)
        frames, J, det = numpy_kinematics(dh, q)
        assert np.allclose(k.frames, frames, atol=1e-12) and np.allclose(k.jacobian, J, atol=1e-12)
        assert abs(k.det - det) < 1e-12
    qs = [list(map(float, q)) for q in Q[:64]]
    state = {"i": 0}

    def ours():
        state["i"] = (state["i"] + 1) & 63
        return robots.kinematics(arm, qs[state["i"]])

    def plain():
        state["i"] = (state["i"] + 1) & 63
        return numpy_kinematics(dh, Q[state["i"]])

    t_ours, t_plain = per_call_us(ours), per_call_us(plain, calls=500)
    t_fk = per_call_us(lambda: robots.fk(arm, qs[0]))
    t_j = per_call_us(lambda: robots.jacobian(arm, qs[0]))
    return [
        row("UR5 frames+J+det, robots.kinematics", t_ours, "us/call", t_plain, t_plain / t_ours,
            "baseline: plain numpy per call (np.array per A_i, @, np.cross, det); speed-up = baseline/value"),
        row("UR5 robots.fk (7 frames)", t_fk, "us/call", None, None, ""),
        row("UR5 robots.jacobian", t_j, "us/call", None, None, ""),
    ], t_ours


def bench_batch(arm: robots.Robot, Q: np.ndarray, t_per_call: float) -> list[Row]:
    def batch():
        F, J = robots.kinematics_batch(arm, Q)
        return F, J, np.linalg.det(J)

    F, J, det = batch()
    k = robots.kinematics(arm, Q[123])
    assert np.allclose(F[123], k.frames) and abs(det[123] - k.det) < 1e-12
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        batch()
        runs.append(time.perf_counter() - t0)
    t_batch = min(runs) / len(Q) * 1e6
    dets = []
    for _ in range(5):
        t0 = time.perf_counter()
        np.linalg.det(J)
        dets.append(time.perf_counter() - t0)
    t_det = min(dets) / len(Q) * 1e6
    return [row(f"UR5 kinematics_batch ({len(Q)} q) + stacked det", t_batch, "us/config", t_per_call, t_per_call / t_batch,
                "baseline: robots.kinematics per call (frames, J, det); target ratio >= 10"),
            row("  of which np.linalg.det on the (m, 6, 6) stack", t_det, "us/config", t_batch, t_det / t_batch,
                "ratio = share of the batch time")]


def import_seconds(module: str, repeats: int = 5) -> float:
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    times = [float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                                  cwd=ROOT, env=env).stdout) for _ in range(repeats)]
    return statistics.median(times)


def bench_import() -> list[Row]:
    t_numpy = import_seconds("numpy")
    t_robots = import_seconds("robots")
    code = "import sys, robots; print(sorted(m for m in ('sympy', 'trimesh', 'yourdfpy', 'scipy', 'viser') if m in sys.modules))"
    heavy = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT).stdout.strip()
    return [row("import robots (fresh interpreter)", t_robots, "s", t_numpy, t_robots / t_numpy,
                f"baseline: import numpy; target < 0.5 s; heavy modules loaded: {heavy}")]


MESH_SCRIPT = r"""
import sys, time, json
sys.path.insert(0, sys.argv[1])
t0 = time.perf_counter()
import robots, robots.urdf, trimesh, yourdfpy
arm = robots.load("ur5")
t1 = time.perf_counter()
if sys.argv[2] == "ours":
    parts = robots.urdf.visual_meshes(arm)
    t2 = time.perf_counter()
    robots.urdf.visual_meshes(arm)
    t3 = time.perf_counter()
    print(json.dumps({"imports": t1 - t0, "first": t2 - t1, "cached": t3 - t2,
                      "parts": len(parts), "faces": sum(len(p.mesh.faces) for p in parts)}))
else:
    yourdfpy.URDF.load(str(arm.visual.urdf), load_meshes=True, build_scene_graph=True,
                       filename_handler=lambda fname: str(arm.visual.urdf.parent / fname))
    print(json.dumps({"first": time.perf_counter() - t1}))
"""


def bench_meshes() -> list[Row]:
    import json

    def once(mode: str) -> dict:
        out = subprocess.run([sys.executable, "-c", MESH_SCRIPT, str(ROOT), mode], capture_output=True, text=True, check=True)
        return json.loads(out.stdout.strip().splitlines()[-1])

    runs = [once("ours") for _ in range(3)]
    r = min(runs, key=lambda x: x["first"])
    base = min(once("yourdfpy")["first"] for _ in range(3))
    return [
        row("UR5 visual_meshes, first call (fresh interpreter)", r["first"], "s", base, r["first"] / base,
            f"{r['parts']} parts, {r['faces']} faces; baseline: yourdfpy.URDF.load(load_meshes=True), fresh interpreter; "
            f"importing robots.urdf + trimesh + yourdfpy took {r['imports']:.2f} s before either"),
        row("UR5 visual_meshes, cached call", r["cached"] * 1e6, "us", None, None, "loaded once per process"),
    ]


RTB_SCRIPT = r"""
import sys, time, json
sys.path.insert(0, sys.argv[1])
import numpy as np, robots
import roboticstoolbox as rtb
arm = robots.load("ur5")
links = [rtb.RevoluteDH(d=r.d, a=r.a, alpha=r.alpha, offset=r.theta) for r in arm.dh]
model = rtb.DHRobot(links, name="ur5-official")   # the official table: not rtb's built-in UR5 (d1 typo)
Q = np.random.default_rng(0).uniform(-np.pi, np.pi, (64, 6))
worst = max(float(abs(model.jacob0(q) - robots.jacobian(arm, q)).max()) for q in Q)
def best(fn, calls=1000, repeats=5):
    fn(Q[0]); out = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for i in range(calls):
            fn(Q[i & 63])
        out = min(out, (time.perf_counter() - t0) / calls)
    return out * 1e6
print(json.dumps({"rtb": best(model.jacob0), "ours": best(lambda q: robots.jacobian(arm, q)),
                  "worst": worst, "version": rtb.__version__}))
"""


def bench_rtb() -> list[Row]:
    candidates = [sys.executable]
    if os.environ.get("RTB_PYTHON"):
        candidates.append(os.environ["RTB_PYTHON"])
    for python in candidates:
        try:
            out = subprocess.run([python, "-c", RTB_SCRIPT, str(ROOT)], capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.TimeoutExpired):
            continue
        if out.returncode == 0:
            import json

            r = json.loads(out.stdout.strip().splitlines()[-1])
            where = "" if python == sys.executable else f" (interpreter {python})"
            return [row("UR5 robots.jacobian vs RTB jacob0", r["ours"], "us/call", r["rtb"], r["rtb"] / r["ours"],
                        f"baseline: roboticstoolbox-python {r['version']} DHRobot.jacob0 on the official table{where}; "
                        f"max |J difference| {r['worst']:.1e}")]
    return [row("UR5 robots.jacobian vs RTB jacob0", float("nan"), "us/call", None, None,
                "roboticstoolbox-python not importable (set RTB_PYTHON to an interpreter that has it)")]


def run() -> list[Row]:
    arm = robots.load("ur5")
    Q = np.random.default_rng(2026).uniform(-np.pi, np.pi, (10_000, arm.n))
    per_call, t_ours = bench_per_call(arm, Q)
    return per_call + bench_batch(arm, Q, t_ours) + bench_import() + bench_meshes() + bench_rtb()


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).parent))
    from run_all import print_table

    print_table({"bench_kinematics": run()})
