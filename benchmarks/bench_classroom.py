"""Classroom: 60 raw websocket clients on one machine (no browsers), app vs bare viser.

Presenter mode: one instructor types the token and moves q1 at 30 Hz; we time send -> arrival of
each value at every follower (one clock: this process).  The baseline is viser's bare broadcast
round trip measured in the same run: ``tests.support.bare_viser --presenter`` (same slider labels,
same token field, one frame per tab, nothing else in the callback).  Goal: p95 < 100 ms.

Per-tab mode (the default): 60 tabs each move their own q1 at 10 Hz, once every tab is built and
the server is quiet (a class at work; connecting is timed on its own below); a move is timed until the
tab receives its new DH frame 1 pose.  Quiet, against bare viser's per-tab round trip (same
class, same harness); then while tab 0 derives the UR5's symbolic A_i, T, J and tab 1 its det J
(worker processes), against the same app class without the derivations, so that ratio is what the
heavy work costs the other tabs (1.0: nothing).

Also: time to connect the class, and server memory per tab (``/proc/<pid>/status``).
Set ``DH_BENCH_CLIENTS`` for a smaller class (default 60).

Issue 12's larger class, each against bare viser in the same run: presenter mode with
``DH_BENCH_FOLLOWERS`` (200) followers at 30 Hz (lag, the worst follower's updates per second, the
final pose), ``DH_BENCH_TABS`` (120) tabs moving their own arms at 10 Hz (once built, and also from
the moment each has its sliders, while the class is still being built), and ``CLIENTS`` tabs
connecting all at once, timed and as server CPU seconds per tab (``/proc/<pid>/stat``: robust to a
shared machine, where wall times are not).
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
FOLLOWERS = int(os.environ.get("DH_BENCH_FOLLOWERS", "200"))
TABS = int(os.environ.get("DH_BENCH_TABS", "120"))


def _presenter_run(module: str, followers: int = CLIENTS, *, batch: int = 10) -> dict:
    from tests.support import wire_load  # noqa: PLC0415
    from tests.support.app_process import running_app  # noqa: PLC0415

    async def scenario(app) -> dict:
        pid = app.process.pid
        idle = await wire_load.warm_rss_mb(app, settle_s=3.0, timeout=120.0)
        async with contextlib.AsyncExitStack() as stack:
            t0, cpu0 = time.perf_counter(), wire_load.cpu_s(pid)
            clients = await wire_load.connect_many(stack, app.url, followers + 1, batch=batch)
            connect_s, connect_cpu_s = time.perf_counter() - t0, wire_load.cpu_s(pid) - cpu0
            # ... and every tab's whole build (its views, their scene nodes, the labels sent again at
            # the tab report), not just the joint sliders, which come early in the app's build
            built_s = await wire_load.wait_built(clients, quiet_s=0.5) - t0
            built_cpu_s = wire_load.cpu_s(pid) - cpu0
            await asyncio.sleep(3.0)  # the server trims its heap 2 s after the last tab came
            full = wire_load.rss_mb(pid)
            cpu0 = wire_load.cpu_s(pid)
            result = await wire_load.presenter_classroom(app.url, app.token, clients=clients, rate_hz=30.0,
                                                         updates=UPDATES, settle_s=60.0)
        return {"result": result, "connect_s": connect_s, "per_tab_mb": (full - idle) / (followers + 1),
                "connect_cpu_per_tab_s": connect_cpu_s / (followers + 1), "built_s": built_s,
                "built_cpu_per_tab_s": built_cpu_s / (followers + 1), "run_cpu_s": wire_load.cpu_s(pid) - cpu0}

    with running_app(presenter=True, module=module, timeout=120.0) as app:
        return asyncio.run(scenario(app))


HEAVY = ("Derive symbolic Aᵢ, T, J", "Derive det J (symbolic)")


def _per_tab_run(heavy: bool, module: str | None = None, tabs: int = CLIENTS, *, built_first: bool = True) -> dict:
    """``tabs`` tabs move their own q1 at 10 Hz (``heavy``: while two of them derive).  ``built_first``:
    the moves begin once every tab is built and the server is quiet (a class at work); otherwise as
    soon as each tab has its joint sliders, while the server is still building the class."""
    from tests.support import wire_load  # noqa: PLC0415
    from tests.support.app_process import running_app  # noqa: PLC0415

    def deriving(c) -> bool:
        return any("deriving" in str(g.get("props", {}).get("content", "")) for g in c.gui.values())

    async def scenario(app):
        async with contextlib.AsyncExitStack() as stack:
            clients = await wire_load.connect_many(stack, app.url, tabs)
            if built_first:
                await wire_load.wait_built(clients, quiet_s=0.5)
                await wire_load.wait_quiet(app.process.pid)
            t0 = time.perf_counter()

            async def finished(c) -> float:  # when this tab's derivation ended (seconds after t0)
                await c.wait_until(deriving, timeout=60.0)  # its click took effect
                await c.wait_until(lambda c: not deriving(c), timeout=300.0)
                return time.perf_counter() - t0

            watchers = [asyncio.ensure_future(finished(c)) for c in clients[:len(HEAVY)]] if heavy else []
            result = await wire_load.per_tab_classroom(app.url, clients=clients, rate_hz=10.0, updates=30,
                                                       heavy_button=HEAVY if heavy else None, settle_s=60.0)
            moved_s = time.perf_counter() - t0
            heavy_s = max(await asyncio.gather(*watchers)) if watchers else None
            return result, moved_s, heavy_s

    with running_app(timeout=120.0, module=module) as app:
        result, moved_s, heavy_s = asyncio.run(scenario(app))
        return {"result": result, "moved_s": moved_s, "heavy_s": heavy_s}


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
    rows.append({"name": f"connect {CLIENTS + 1} tabs (GUI + scene received)", "value": round(app["built_s"], 2),
                 "unit": "s", "baseline": round(bare["built_s"], 2), "ratio": round(app["built_s"] / bare["built_s"], 2),
                 "note": f"10 connections at a time, until every tab's last build message; baseline: bare viser; "
                         f"the joint sliders: {app['connect_s']:.2f} s (bare {bare['connect_s']:.2f} s)"})
    rows.append({"name": "server memory per connected tab", "value": round(app["per_tab_mb"], 2), "unit": "MB",
                 "baseline": round(bare["per_tab_mb"], 2),
                 "ratio": round(app["per_tab_mb"] / bare["per_tab_mb"], 1) if bare["per_tab_mb"] > 0 else None,
                 "note": "RSS growth / tabs, 3 s after they connected; the UR5 meshes are shared by every tab; "
                         "baseline: bare viser"})
    bare_tabs = _per_tab_run(heavy=False, module="tests.support.bare_viser")["result"]
    quiet = _per_tab_run(heavy=False)["result"]
    heavy = _per_tab_run(heavy=True)
    per_tab = heavy["result"]
    for q in (50, 95):
        rows.append({"name": f"per-tab, {CLIENTS} tabs at 10 Hz: lag p{q}",
                     "value": round(quiet.p(q) * 1e3, 1), "unit": "ms", "baseline": round(bare_tabs.p(q) * 1e3, 1),
                     "ratio": round(quiet.p(q) / bare_tabs.p(q), 2),
                     "note": "send -> the tab's own new frame-1 pose (UR5, all overlays); baseline: bare viser, "
                             "two frames and a readout per tab, same run"
                             + (f"; seen individually {100 * quiet.delivered_fraction:.0f} % "
                                f"(bare {100 * bare_tabs.delivered_fraction:.0f} %)" if q == 95 else "")})
    for q in (50, 95):
        rows.append({"name": f"per-tab, {CLIENTS} tabs at 10 Hz + symbolic A_i/T/J and det J derivations: lag p{q}",
                     "value": round(per_tab.p(q) * 1e3, 1), "unit": "ms", "baseline": round(quiet.p(q) * 1e3, 1),
                     "ratio": round(per_tab.p(q) / quiet.p(q), 2),
                     "note": "send -> the tab's own new frame-1 pose; baseline: the same class without the derivations"
                             + (f"; worst tab p95 {max(per_tab.per_client_p95_s) * 1e3:.0f} ms, seen individually "
                                f"{100 * per_tab.delivered_fraction:.0f} %; the derivations (worker processes) were done "
                                f"{heavy['heavy_s']:.1f} s after the moves began, the moves took {heavy['moved_s']:.1f} s"
                                if q == 95 else "")})
    rows += _large_class_rows()
    return rows


def _large_class_rows() -> list[dict]:
    """Issue 12's goals: 200 followers, 120 own-arm tabs, a class connecting at once."""
    rows = []
    bare, app = _presenter_run("tests.support.bare_viser", FOLLOWERS), _presenter_run("app", FOLLOWERS)
    b, a = bare["result"], app["result"]
    seconds = UPDATES / 30.0
    rows.append({"name": f"presenter, {FOLLOWERS} followers, 30 Hz: lag p95", "value": round(a.p(95) * 1e3, 1),
                 "unit": "ms", "baseline": round(b.p(95) * 1e3, 1), "ratio": round(a.p(95) / b.p(95), 2),
                 "note": "send -> follower's slider value; baseline: bare viser broadcast, same run; goal < 150 ms ("
                         + ("met" if a.p(95) < 0.15 else "NOT met") + f"); p50 {a.p(50) * 1e3:.0f} ms (bare {b.p(50) * 1e3:.0f})"})
    rows.append({"name": f"presenter, {FOLLOWERS} followers: the worst follower's updates", "value": round(a.min_fraction() * UPDATES / seconds, 1),
                 "unit": "1/s", "baseline": round(b.min_fraction() * UPDATES / seconds, 1),
                 "ratio": round(a.min_fraction() / b.min_fraction(), 2) if b.min_fraction() else None,
                 "note": f"of 30/s sent; goal >= 15/s ({'met' if a.min_fraction() >= 0.5 else 'NOT met'}); every follower on the final pose: "
                         f"{'yes' if not a.not_final else 'NO ' + str(len(a.not_final))}; server CPU during the moves "
                         f"{app['run_cpu_s']:.2f} s (bare {bare['run_cpu_s']:.2f} s), i.e. "
                         f"{app['run_cpu_s'] / (FOLLOWERS * UPDATES) * 1e6:.0f} us per follower update "
                         f"(bare {bare['run_cpu_s'] / (FOLLOWERS * UPDATES) * 1e6:.0f} us); load average "
                         f"{os.getloadavg()[0]:.1f}"})
    bare_tabs = _per_tab_run(heavy=False, module="tests.support.bare_viser", tabs=TABS)["result"]
    own = _per_tab_run(heavy=False, tabs=TABS)["result"]
    rows.append({"name": f"per-tab, {TABS} tabs at 10 Hz: lag p95", "value": round(own.p(95) * 1e3, 1), "unit": "ms",
                 "baseline": round(bare_tabs.p(95) * 1e3, 1), "ratio": round(own.p(95) / bare_tabs.p(95), 2),
                 "note": "send -> the tab's own new frame-1 pose, every tab built; baseline: bare viser, same run; "
                         "goal ratio <= 1.5 (" + ("met" if own.p(95) <= 1.5 * bare_tabs.p(95) else "NOT met") + ")"})
    bare_early = _per_tab_run(heavy=False, module="tests.support.bare_viser", tabs=TABS, built_first=False)["result"]
    early = _per_tab_run(heavy=False, tabs=TABS, built_first=False)["result"]
    rows.append({"name": f"per-tab, {TABS} tabs at 10 Hz while the class is still being built: lag p95",
                 "value": round(early.p(95) * 1e3, 1), "unit": "ms", "baseline": round(bare_early.p(95) * 1e3, 1),
                 "ratio": round(early.p(95) / bare_early.p(95), 2),
                 "note": "each tab moves as soon as it has its joint sliders, while the server still builds the "
                         "other tabs' views (a UR5 tab is ~40 ms of server CPU, bare viser's ~12 ms: see the "
                         "connect rows); baseline: bare viser, same run"})
    bare_burst = _presenter_run("tests.support.bare_viser", CLIENTS - 1, batch=CLIENTS)
    burst = _presenter_run("app", CLIENTS - 1, batch=CLIENTS)
    rows.append({"name": f"connect {CLIENTS} tabs at once (GUI + scene received)", "value": round(burst["built_s"], 2),
                 "unit": "s", "baseline": round(bare_burst["built_s"], 2),
                 "ratio": round(burst["built_s"] / bare_burst["built_s"], 2),
                 "note": "every connection opened together, until every tab's last build message (0.5 s quiet); "
                         "baseline: bare viser; goal ratio <= 3 ("
                         + ("met" if burst["built_s"] <= 3 * bare_burst["built_s"] else "NOT met")
                         + f"); the joint sliders: {burst['connect_s']:.2f} s (bare {bare_burst['connect_s']:.2f} s)"})
    rows.append({"name": "server CPU to connect one tab", "value": round(burst["built_cpu_per_tab_s"] * 1e3, 1),
                 "unit": "ms", "baseline": round(bare_burst["built_cpu_per_tab_s"] * 1e3, 1),
                 "ratio": round(burst["built_cpu_per_tab_s"] / bare_burst["built_cpu_per_tab_s"], 1)
                 if bare_burst["built_cpu_per_tab_s"] > 0 else None,
                 "note": f"/proc CPU seconds of the server while {CLIENTS} tabs connected at once and were built, per "
                         "tab (one core connects 1000 / value tabs per second); baseline: bare viser"})
    return rows


if __name__ == "__main__":  # python benchmarks/bench_classroom.py [large]: all rows, or issue 12's only
    for row in (_large_class_rows() if sys.argv[1:] == ["large"] else run()):
        print(row)
