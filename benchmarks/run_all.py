"""Run every ``benchmarks/bench_*.py`` and print one markdown table, with the machine it ran on.

    /work/venv/bin/python benchmarks/run_all.py                 # all of them
    /work/venv/bin/python benchmarks/run_all.py kinematics      # only bench_kinematics.py

Each benchmark module exposes ``run() -> list[dict]`` with keys name, value, unit, baseline,
ratio, note (see README.md).  A module that fails is reported as a row, the others still run.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import platform
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
KEYS = ("name", "value", "unit", "baseline", "ratio", "note")


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    try:
        import numpy

        np_version = f", numpy {numpy.__version__}"
    except ImportError:
        np_version = ""
    return f"{cpu}, {cores} cores available ({os.cpu_count()} online), Python {platform.python_version()}{np_version}, {platform.system()} {platform.release()}"


def discover(only: list[str]) -> list[Path]:
    paths = sorted(HERE.glob("bench_*.py"))
    if only:
        paths = [p for p in paths if any(o in p.stem for o in only)]
    return paths


def load(path: Path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def fmt(x) -> str:
    if x is None:
        return ""
    if isinstance(x, float):
        if math.isnan(x):
            return "n/a"
        if x == 0 or 1e-3 <= abs(x) < 1e5:
            return f"{x:.4g}" if abs(x) < 10 else f"{x:.1f}"
        return f"{x:.3e}"
    return str(x)


def print_table(results: dict[str, list[dict]], seconds: dict[str, float] | None = None) -> None:
    print(f"Machine: {machine()}")
    print(f"Date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print()
    print("| benchmark | measurement | value | unit | baseline | ratio | note |")
    print("|---|---|---:|---|---:|---:|---|")
    for module, rows in results.items():
        for r in rows:
            cells = [module, r.get("name", ""), fmt(r.get("value")), r.get("unit", ""), fmt(r.get("baseline")),
                     fmt(r.get("ratio")), str(r.get("note", "")).replace("|", "/")]
            print("| " + " | ".join(cells) + " |")
    if seconds:
        print()
        print("Wall time per module: " + ", ".join(f"{m} {s:.1f} s" for m, s in seconds.items()))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("only", nargs="*", help="run only modules whose name contains one of these")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE))
    results: dict[str, list[dict]] = {}
    seconds: dict[str, float] = {}
    failed = 0
    for path in discover(args.only):
        t0 = time.perf_counter()
        try:
            rows = list(load(path).run())
            for r in rows:
                missing = [k for k in KEYS if k not in r]
                if missing:
                    raise KeyError(f"row {r.get('name')!r} lacks {missing}")
        except Exception as exc:  # one broken benchmark must not hide the others
            failed += 1
            traceback.print_exc(file=sys.stderr)
            rows = [{"name": "FAILED", "value": None, "unit": "", "baseline": None, "ratio": None,
                     "note": f"{type(exc).__name__}: {exc}"}]
        results[path.stem] = rows
        seconds[path.stem] = time.perf_counter() - t0
    if not results:
        print("no benchmarks/bench_*.py matched", file=sys.stderr)
        return 1
    print_table(results, seconds)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
