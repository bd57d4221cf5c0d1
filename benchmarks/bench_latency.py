"""Slider-to-scene latency over the real websocket, app against bare viser, at 1, 20, 50 and 60 clients.

Both servers run as subprocesses on loopback ports, started the same way (``tests/support/app_process``):

* baseline: ``tests/support/bare_viser.py``, a bare viser server whose per-tab slider callback sets
  one frame pose (and one small HTML text): viser's own round trip with the least work;
* the app: ``python -m app`` with the UR5.

Raw websocket clients (``tests/support/viser_wire.py``, no browser) connect, register and, on the
app, report that their notebook shows the Lesson tab, as every page does once loaded. In each
round every connected client sends a ``GuiUpdateMessage`` for its own q2 slider at the same moment
and times how long until the first scene pose message (``SetPositionMessage``,
``SetOrientationMessage``, ``SceneNodeUpdateMessage``) comes back on its connection.  Reported: the
median and 90th percentile per client count, with the bare server's numbers from the same run as
baseline.  Bounded: a fixed number of rounds, 10 s per wait; stops by itself.
Run: ``python benchmarks/bench_latency.py``.
"""

from __future__ import annotations

import asyncio
import contextlib
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tests.support import app_process, viser_wire, wire_load  # noqa: E402

CLIENT_COUNTS = (1, 20, 50, 60)
ROUNDS = {1: 20, 20: 8, 50: 5, 60: 5}
"""Rounds per client count (every client moves once per round)."""
SLIDER = "q2 (shoulder lift) [deg]"
VALUES = (-80.0, -100.0)
"""q2 alternates between these (degrees): regular poses, so every move changes the scene."""
POSE_MESSAGES = frozenset({"SetPositionMessage", "SetOrientationMessage", "SceneNodeUpdateMessage"})
WAIT = 10.0


def _percentile(values: list[float], fraction: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(fraction * (len(ordered) - 1))))]


async def _one_move(client: viser_wire.WireClient, uuid: str, value: float) -> float:
    start_index = len(client.messages)
    start = time.perf_counter()
    await client.set_value(uuid, value)
    await client.wait_for(lambda m: m.get("type") in POSE_MESSAGES, start=start_index, timeout=WAIT)
    return time.perf_counter() - start


async def _measure(url: str) -> dict[int, list[float]]:
    """Latencies (s) per client count against one server."""
    results: dict[int, list[float]] = {}
    async with contextlib.AsyncExitStack() as stack:
        clients: list[tuple[viser_wire.WireClient, str]] = []
        moves = 0  # q2 alternates across all rounds: every move is a change for every client
        for count in CLIENT_COUNTS:
            while len(clients) < count:
                client = await stack.enter_async_context(viser_wire.WireClient.connect(url))
                await client.wait_until(lambda c: any(
                    m["props"].get("label") == SLIDER for m in c.elements("GuiSliderMessage")), timeout=60.0)
                if any(m["props"].get("label") == wire_load.TAB_FIELD for m in client.elements()):
                    # as a page does once loaded: its notebook shows the Lesson tab (the app computes
                    # the Matrices and Derivation numbers only while their tab is shown)
                    await client.set_value(client.uuid_of(wire_load.TAB_FIELD), "Lesson")
                clients.append((client, client.slider_uuid(SLIDER)))
            latencies = []
            for round_index in range(ROUNDS[count]):
                value = VALUES[moves % 2]
                moves += 1
                try:
                    latencies += await asyncio.gather(*(_one_move(c, uuid, value) for c, uuid in clients))
                except TimeoutError as error:
                    raise TimeoutError(f"{url}: {count} clients, round {round_index}: {error}") from None
            results[count] = latencies
    return results


def _run_against(module: str) -> dict[int, list[float]]:
    with app_process.running_app(module=module) as server:
        return asyncio.run(_measure(server.url))


def run() -> list[dict]:
    """Measure the bare baseline then the app; one row per client count and statistic."""
    bare = _run_against("tests.support.bare_viser")
    app = _run_against("app")
    rows = []
    for count in CLIENT_COUNTS:
        for label, fraction in (("median", 0.5), ("p90", 0.9)):
            value = 1e3 * _percentile(app[count], fraction)
            baseline = 1e3 * _percentile(bare[count], fraction)
            rows.append(
                {
                    "name": f"slider_to_scene_{count}_clients_{label}",
                    "value": value,
                    "unit": "ms",
                    "baseline": baseline,
                    "ratio": value / baseline,
                    "note": f"{len(app[count])} moves (every client at once, {ROUNDS[count]} rounds); "
                    f"baseline: bare viser, one frame pose per slider",
                }
            )
    return rows


def main() -> None:
    for row in run():
        print(
            f"{row['name']:34s} {row['value']:8.1f} {row['unit']}  x{row['ratio']:5.2f} of "
            f"{row['baseline']:.1f} {row['unit']}  {row['note']}"
        )


if __name__ == "__main__":
    main()
