"""Classroom: 60 raw websocket clients on one machine (no browsers), app vs bare viser.

Presenter mode: one instructor types the token and moves q1 at 30 Hz; we time send -> arrival of
each value at every follower (one clock: this process).  The baseline is viser's bare broadcast
round trip measured in the same run: ``tests.support.bare_viser --presenter`` (same slider labels,
same token field, one frame per tab, nothing else in the callback).  Goal: p95 < 100 ms.

Per-tab mode (the default): 60 tabs each move their own q1 at 10 Hz while tab 0 starts the
symbolic det J derivation; a move is timed until the tab receives its new DH frame 1 pose.  The
baseline is the same class without the derivation, so the ratio is what the heavy work costs the
other tabs (1.0: nothing).

Also: time to connect the class, and server memory per tab (``/proc/<pid>/status``).
Set ``DH_BENCH_CLIENTS`` for a smaller class (default 60).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

CLIENTS = int(os.environ.get("DH_BENCH_CLIENTS", "60"))
UPDATES = 60
"""Presenter updates per run (2 s at 30 Hz)."""


def _presenter_run(module: str) -> dict:
    from tests.support import wire_load  # noqa: PLC0415
    from tests.support.app_process import running_app  # noqa: PLC0415

    async def scenario(app) -> dict:
        pid = app.process.pid
        async with wire_load.TimedClient.connect(app.url) as warm:
            await wire_load.wait_sliders(warm, 6, timeout=120.0)
        idle = wire_load.rss_mb(pid)
        async with contextlib.AsyncExitStack() as stack:
            t0 = time.perf_counter()
            clients = await wire_load.connect_many(stack, app.url, CLIENTS + 1)
            connect_s = time.perf_counter() - t0
            full = wire_load.rss_mb(pid)
            result = await wire_load.presenter_classroom(app.url, app.token, clients=clients, rate_hz=30.0,
                                                         updates=UPDATES, settle_s=60.0)
        return {"result": result, "connect_s": connect_s, "per_tab_mb": (full - idle) / (CLIENTS + 1)}

    with running_app(presenter=True, module=module, timeout=120.0) as app:
        return asyncio.run(scenario(app))


def _per_tab_run(heavy: bool) -> dict:
    from tests.support import wire_load  # noqa: PLC0415
    from tests.support.app_process import running_app  # noqa: PLC0415

    async def scenario(app):
        async with contextlib.AsyncExitStack() as stack:
            clients = await wire_load.connect_many(stack, app.url, CLIENTS)
            return await wire_load.per_tab_classroom(app.url, clients=clients, rate_hz=10.0, updates=30,
                                                     heavy_button="Derive det J (symbolic)" if heavy else None,
                                                     settle_s=60.0)

    with running_app(timeout=120.0) as app:
        return {"result": asyncio.run(scenario(app))}


def run() -> list[dict]:
    bare = _presenter_run("tests.support.bare_viser")
    app = _presenter_run("app")
    b, a = bare["result"], app["result"]
    rows = []
    for q in (50, 95):
        rows.append({"name": f"presenter, {CLIENTS} followers, 30 Hz: lag p{q}", "value": round(a.p(q) * 1e3, 1),
                     "unit": "ms", "baseline": round(b.p(q) * 1e3, 1), "ratio": round(a.p(q) / b.p(q), 2),
                     "note": "send -> follower's slider value; baseline: bare viser broadcast, same run"
                             + ("; goal p95 < 100 ms (" + ("met" if a.p(95) < 0.1 else "NOT met") + ")" if q == 95 else "")})
    rows.append({"name": f"presenter, {CLIENTS} followers: updates seen individually", "value": round(100 * a.delivered_fraction, 1),
                 "unit": "%", "baseline": round(100 * b.delivered_fraction, 1),
                 "ratio": round(a.delivered_fraction / b.delivered_fraction, 2) if b.delivered_fraction else None,
                 "note": f"the rest superseded in viser's outgoing buffer; every follower on the final value: "
                         f"{'yes' if not a.not_final else 'NO ' + str(len(a.not_final))}"})
    rows.append({"name": f"connect {CLIENTS + 1} tabs (GUI + scene received)", "value": round(app["connect_s"], 2),
                 "unit": "s", "baseline": round(bare["connect_s"], 2), "ratio": round(app["connect_s"] / bare["connect_s"], 2),
                 "note": "10 connections at a time; baseline: bare viser"})
    rows.append({"name": "server memory per connected tab", "value": round(app["per_tab_mb"], 2), "unit": "MB",
                 "baseline": round(bare["per_tab_mb"], 2),
                 "ratio": round(app["per_tab_mb"] / bare["per_tab_mb"], 1) if bare["per_tab_mb"] > 0 else None,
                 "note": "RSS growth / tabs; baseline: bare viser"})
    quiet = _per_tab_run(heavy=False)["result"]
    per_tab = _per_tab_run(heavy=True)["result"]
    for q in (50, 95):
        rows.append({"name": f"per-tab, {CLIENTS} tabs at 10 Hz + one det J derivation: lag p{q}",
                     "value": round(per_tab.p(q) * 1e3, 1), "unit": "ms", "baseline": round(quiet.p(q) * 1e3, 1),
                     "ratio": round(per_tab.p(q) / quiet.p(q), 2),
                     "note": "send -> the tab's own new frame-1 pose; baseline: the same class without the derivation"
                             + (f"; worst tab p95 {max(per_tab.per_client_p95_s) * 1e3:.0f} ms, seen individually "
                                f"{100 * per_tab.delivered_fraction:.0f} %" if q == 95 else "")})
    return rows


if __name__ == "__main__":
    for row in run():
        print(row)
