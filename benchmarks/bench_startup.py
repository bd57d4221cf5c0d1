"""Start-up: from ``python -m app`` to the first HTTP 200, and what the imports cost.

Baselines measured in the same run: a bare viser server (``tests.support.bare_viser``, same
command line) for the time to HTTP 200, and ``import numpy`` for the import times.  Goals: HTTP 200
under 1.5 s on this machine; ``import robots`` under 0.5 s.

The import rows come from ``python -X importtime`` in a fresh interpreter: for each heavy package
the cumulative time of its first import, and who pulled it in at start-up (the app should import
only what the first page needs; sympy is for derivations, which run later).
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REPEATS = int(os.environ.get("DH_BENCH_REPEATS", "3"))
HEAVY = ("sympy", "trimesh", "scipy", "yourdfpy", "viser", "numpy", "lessons", "robots", "collada", "lxml",
         "msgspec", "websockets", "rich", "imageio", "PIL", "latex2mathml")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _http_ok(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=1) as r:
            return r.status == 200
    except (urllib.error.URLError, OSError):
        return False


def time_to_http_200(module: str, *extra: str, sliders: int = 0) -> float:
    """Seconds from spawning ``python -m module --port P`` to its first HTTP 200 (process then stopped).

    With ``sliders``: to the moment a raw websocket client (connected right after the 200) has
    received that many joint sliders, i.e. the first tab is usable."""
    port = _free_port()
    url = f"http://127.0.0.1:{port}/"
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", module, "--host", "127.0.0.1", "--port", str(port), *extra],
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while not _http_ok(url):
            if proc.poll() is not None:
                raise RuntimeError(f"{module} exited with {proc.returncode} before serving")
            if time.perf_counter() - t0 > 120:
                raise RuntimeError(f"{module}: no HTTP 200 within 120 s")
            time.sleep(0.01)
        if sliders:
            _wait_first_tab(url, sliders)
        return time.perf_counter() - t0
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


def _wait_first_tab(url: str, sliders: int) -> None:
    import asyncio  # noqa: PLC0415

    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    from tests.support.viser_wire import WireClient  # noqa: PLC0415

    async def go():
        async with WireClient.connect(url) as client:
            await client.wait_until(lambda c: len(c.elements("GuiSliderMessage")) >= sliders, timeout=120.0)

    asyncio.run(go())


def import_time(statement: str) -> float:
    """Wall seconds of ``python -c statement`` minus an empty interpreter's start (best of REPEATS)."""
    def once(code: str) -> float:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], cwd=REPO, check=True)
        return time.perf_counter() - t0

    empty = min(once("pass") for _ in range(REPEATS))
    return max(0.0, min(once(statement) for _ in range(REPEATS)) - empty)


def importtime_table(statement: str) -> dict[str, tuple[float, str]]:
    """package -> (cumulative seconds of its first import, the module that imported it) from -X importtime."""
    out = subprocess.run([sys.executable, "-X", "importtime", "-c", statement], cwd=REPO, capture_output=True,
                         text=True, check=True).stderr
    rows = []
    for line in out.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)", line)
        if m:
            rows.append((int(m.group(2)) / 1e6, len(m.group(3)), m.group(4)))
    found: dict[str, tuple[float, str]] = {}
    # importtime prints children before their parent; the parent is the next row with a smaller indent.
    for k, (cum, depth, name) in enumerate(rows):
        top = name.split(".")[0]
        if top in HEAVY and name == top and top not in found:
            parent = next((n for c, d, n in rows[k + 1 :] if d < depth), "<main>")
            found[top] = (cum, parent)
    return found


def run() -> list[dict]:
    results = []
    bare = min(time_to_http_200("tests.support.bare_viser") for _ in range(REPEATS))
    app = min(time_to_http_200("app") for _ in range(REPEATS))
    results.append({"name": "python -m app -> first HTTP 200", "value": round(app, 3), "unit": "s",
                    "baseline": round(bare, 3), "ratio": round(app / bare, 2),
                    "note": f"baseline: bare viser server, same command line; goal < 1.5 s "
                            f"({'met' if app < 1.5 else 'NOT met'}); best of {REPEATS}"})
    bare_tab = min(time_to_http_200("tests.support.bare_viser", sliders=6) for _ in range(REPEATS))
    app_tab = min(time_to_http_200("app", sliders=6) for _ in range(REPEATS))
    results.append({"name": "python -m app -> first tab has its 6 UR5 sliders", "value": round(app_tab, 3), "unit": "s",
                    "baseline": round(bare_tab, 3), "ratio": round(app_tab / bare_tab, 2),
                    "note": "raw websocket client connected after the first 200; includes the lazy mesh load "
                            f"(trimesh) of the first tab; baseline: bare viser; best of {REPEATS}"})
    numpy_s = import_time("import numpy")
    for statement in ("import robots", "import lessons", "import app.server", "import viser"):
        s = import_time(statement)
        note = "baseline: import numpy"
        if statement == "import robots":
            note += f"; goal < 0.5 s ({'met' if s < 0.5 else 'NOT met'})"
        results.append({"name": statement, "value": round(s, 3), "unit": "s", "baseline": round(numpy_s, 3),
                        "ratio": round(s / numpy_s, 2) if numpy_s else None, "note": note})
    table = importtime_table("import app.server as s; a = s.start('127.0.0.1', 0, 'ur5'); a.server.stop()")
    for top, (cum, parent) in sorted(table.items(), key=lambda kv: -kv[1][0]):
        if cum < 0.02:
            continue
        results.append({"name": f"start-up imports {top}", "value": round(cum, 3), "unit": "s", "baseline": None,
                        "ratio": None, "note": f"first imported by {parent.replace('<main>', 'app.server.start')} "
                                "(python -X importtime over import + start(), before any tab; cumulative)"})
    return results


if __name__ == "__main__":
    for row in run():
        print(row)
