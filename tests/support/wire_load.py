"""Many raw viser clients at once: the classroom scenarios shared by ``tests/test_load.py`` and
``benchmarks/bench_classroom.py``.

Built on :class:`tests.support.viser_wire.WireClient` (the wire protocol lives there).  A
:class:`TimedClient` also notes *when* each watched slider value arrived, so one clock (this
process's ``time.perf_counter``) times the whole round trip: the instructor's send -> the server's
callbacks -> every follower's websocket.

Scenarios (run them inside ``asyncio.run``):

* :func:`presenter_classroom` -- one instructor types the presenter token and moves q1 at a fixed
  rate; every follower must receive every value;
* :func:`per_tab_classroom` -- every tab moves its own q1 at a fixed rate, optionally while one tab
  runs a heavy derivation.

Memory is read from ``/proc/<pid>/status`` (no psutil needed).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import math
import os
import statistics
import time
from pathlib import Path
from typing import Any

from .viser_wire import WireClient

__all__ = [
    "ClassroomResult",
    "TimedClient",
    "connect_many",
    "cpu_s",
    "wait_built",
    "per_tab_classroom",
    "percentile",
    "presenter_classroom",
    "rss_mb",
    "warm_rss_mb",
    "slider_by_prefix",
    "wait_sliders",
    "wait_quiet",
    "tracebacks",
]


@dataclasses.dataclass
class TimedClient(WireClient):
    """A :class:`WireClient` that timestamps the values of the sliders listed in ``watch``."""

    watch: dict[str, list[tuple[float, Any]]] = dataclasses.field(default_factory=dict)
    """uuid -> [(arrival perf_counter, value), ...] for each watched GUI input."""

    watch_q1: dict[str, list[tuple[float, float]]] = dataclasses.field(default_factory=dict)
    """scene node name -> [(arrival perf_counter, q1 in degrees read from its orientation), ...]."""

    def _track(self, message: dict) -> None:
        super()._track(message)
        kind = message.get("type")
        if kind == "SetOrientationMessage":
            arrivals = self.watch_q1.get(message.get("name"))
            if arrivals is not None:
                w, x, y, z = (float(v) for v in message["wxyz"])
                # First column of R(wxyz) is DH frame 1's x axis = (cos q1, sin q1, 0).
                arrivals.append((time.perf_counter(), math.degrees(math.atan2(2 * (x * y + w * z),
                                                                             1 - 2 * (y * y + z * z)))))
        elif kind == "GuiUpdateMessage":
            arrivals = self.watch.get(message.get("uuid"))
            if arrivals is not None and "value" in message.get("updates", {}):
                arrivals.append((time.perf_counter(), message["updates"]["value"]))


def rss_mb(pid: int) -> float:
    """Resident set size of process ``pid`` in MB (Linux ``/proc``)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmRSS for pid {pid}")


def tracebacks(log: str) -> list[str]:
    """The Python tracebacks in an app's output, except those of an optional view that failed to
    build (``<module>.build failed:``): the app shows those in their own tab by design, and they
    come from that view's code, not from what a load or fault test does."""
    lines = log.splitlines()
    return ["\n".join(lines[max(0, i - 1): i + 12]) for i, line in enumerate(lines)
            if "Traceback (most recent call last)" in line and not (i and "build failed" in lines[i - 1])]


def percentile(values: list[float], p: float) -> float:
    """The ``p``-th percentile (0..100) by linear interpolation; ``nan`` for no values."""
    if not values:
        return float("nan")
    if len(values) == 1:
        return values[0]
    return statistics.quantiles(values, n=100, method="inclusive")[min(98, max(0, round(p) - 1))]


def slider_by_prefix(client: WireClient, prefix: str) -> str:
    """uuid of the one slider whose label starts with ``prefix`` (e.g. ``"q1 "``)."""
    found = [m["uuid"] for m in client.elements("GuiSliderMessage") if m["props"].get("label", "").startswith(prefix)]
    if len(found) != 1:
        raise KeyError(f"{len(found)} sliders start with {prefix!r}: {client.labels('GuiSliderMessage')}")
    return found[0]


async def wait_sliders(client: WireClient, count: int, *, timeout: float = 30.0) -> None:
    """Wait until the tab's GUI is built: ``count`` joint sliders are live."""
    await client.wait_until(lambda c: len(c.elements("GuiSliderMessage")) >= count, timeout=timeout)


def cpu_s(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far (Linux ``/proc``)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def wait_quiet(pid: int, *, below_s: float = 0.05, every_s: float = 0.5, timeout: float = 60.0) -> bool:
    """Wait until process ``pid`` used less than ``below_s`` CPU seconds in ``every_s`` (its start-up
    warm-up done, say); False if it was still busy after ``timeout`` seconds."""
    deadline = time.perf_counter() + timeout
    while time.perf_counter() < deadline:
        before = cpu_s(pid)
        await asyncio.sleep(every_s)
        if cpu_s(pid) - before < below_s:
            return True
    return False


async def warm_rss_mb(app, *, sliders: int = 6, settle_s: float = 1.0, timeout: float = 60.0) -> float:
    """The server's RSS (MB) with no tab connected but everything loaded: one tab connects (the
    meshes and views load on first use), leaves, the server's CPU goes quiet (its start-up warm-up
    done, as before a class arrives), and ``settle_s`` later the RSS is read."""
    async with TimedClient.connect(app.url) as warm:
        await wait_sliders(warm, sliders, timeout=timeout)
    await wait_quiet(app.process.pid, timeout=timeout)
    await asyncio.sleep(settle_s)
    return rss_mb(app.process.pid)


TAB_FIELD = "Notebook tab shown"
"""The hidden field into which a page's script reports its notebook tab (``app.session``)."""


async def connect_many(stack: contextlib.AsyncExitStack, url: str, n: int, *, batch: int = 10,
                       sliders: int = 6, report_tab: str | None = "Lesson") -> list[TimedClient]:
    """Open ``n`` registered clients (``batch`` at a time) and wait until each has its sliders.

    ``report_tab``: then each client reports that notebook tab as shown, as a page's script does once
    it has loaded (the app then computes a tab's numbers only while it is shown); None, or a server
    without the field (bare viser), reports nothing."""
    clients: list[TimedClient] = []
    for start in range(0, n, batch):
        group = await asyncio.gather(*(stack.enter_async_context(TimedClient.connect(url))
                                       for _ in range(min(batch, n - start))))
        clients.extend(group)
    await asyncio.gather(*(wait_sliders(c, sliders, timeout=60.0) for c in clients))
    if report_tab is not None:
        for c in clients:
            if any(m["props"].get("label") == TAB_FIELD for m in c.elements()):
                await c.set_value(c.uuid_of(TAB_FIELD), report_tab)
    return clients


async def show_tab(client: WireClient, title: str, *, timeout: float = 60.0) -> None:
    """Report notebook tab ``title`` as shown, as a page's script does when a person opens it: the
    app makes the widgets of a tab like Matrices then (``View.lazy_tab``)."""
    await client.wait_until(lambda cl: TAB_FIELD in cl.labels(), timeout=timeout)
    await client.set_value(client.uuid_of(TAB_FIELD), title)


async def wait_built(clients: list[WireClient], *, quiet_s: float = 0.5, timeout: float = 120.0) -> float:
    """Wait until no client has received anything for ``quiet_s`` (each tab's whole build, GUI and
    scene, has arrived); returns when the last frame of any of them arrived (``time.perf_counter``)."""
    deadline = time.perf_counter() + timeout
    while True:
        now = time.perf_counter()
        last = max(c.last_frame_at for c in clients)
        if now - last >= quiet_s:
            return last
        if now > deadline:
            raise TimeoutError(f"the tabs still received messages after {timeout} s")
        await asyncio.sleep(min(quiet_s, max(0.01, quiet_s - (now - last))))


@dataclasses.dataclass
class ClassroomResult:
    """What the followers saw during one scenario run.

    viser synchronises *state*: a value pushed for the same property while an older one is still
    waiting in the server's outgoing buffer (its window is 1/60 s) replaces it.  So a follower may
    skip an intermediate value that was superseded before it was sent; it must still end on the
    final value and never go back to an older one.  ``missing`` lists the skipped values,
    ``not_final`` and ``out_of_order`` the real failures.
    """

    sent: list[tuple[float, float]]
    """(send perf_counter, value) of every update, in order."""
    missing: dict[int, list[float]]
    """follower index -> the sent values it never received (empty when every update arrived)."""
    lags_s: list[float]
    """Send -> arrival delay of every (update, follower) pair that arrived, seconds."""
    per_client_p95_s: list[float] = dataclasses.field(default_factory=list)
    """Each follower's own p95 lag, seconds."""
    not_final: list[int] = dataclasses.field(default_factory=list)
    """Followers that never received the last value."""
    out_of_order: list[int] = dataclasses.field(default_factory=list)
    """Followers that received an older value after a newer one."""
    followers: int = 0
    fractions: list[float] = dataclasses.field(default_factory=list)
    """Each follower's share of the updates it received individually."""
    pairs: int = 0
    """(update, follower) pairs expected."""

    @property
    def delivered(self) -> int:
        return len(self.lags_s)

    @property
    def delivered_fraction(self) -> float:
        """Share of the (update, follower) pairs delivered individually (1.0: nothing coalesced)."""
        return self.delivered / self.pairs if self.pairs else float("nan")

    def min_fraction(self) -> float:
        """The worst follower's share of updates received individually."""
        return min(self.fractions) if self.fractions else float("nan")

    def p(self, q: float) -> float:
        return percentile(self.lags_s, q)

    def summary(self) -> str:
        return (f"{self.followers} followers x {len(self.sent)} updates: delivered {self.delivered_fraction:.0%} "
                f"(worst follower {self.min_fraction():.0%}), not on the final value: {self.not_final}, "
                f"out of order: {self.out_of_order}, lag p50 {self.p(50) * 1e3:.0f} ms p95 {self.p(95) * 1e3:.0f} ms")

    def merge(self, other: "ClassroomResult") -> None:
        """Add another tab's result (per-tab scenarios), renumbering its followers after ours."""
        base = self.followers
        self.sent.extend(other.sent)
        self.lags_s.extend(other.lags_s)
        self.per_client_p95_s.extend(other.per_client_p95_s)
        self.missing.update({base + i: v for i, v in other.missing.items()})
        self.not_final.extend(base + i for i in other.not_final)
        self.out_of_order.extend(base + i for i in other.out_of_order)
        self.followers += other.followers
        self.fractions.extend(other.fractions)
        self.pairs += other.pairs


def _collect(sent: list[tuple[float, float]], arrivals: list[list[tuple[float, Any]]], *,
             tolerance: float = 1e-6) -> ClassroomResult:
    result = ClassroomResult(sent, {}, [], [], followers=len(arrivals), pairs=len(arrivals) * len(sent))
    for i, got in enumerate(arrivals):
        order = []  # indices into sent, in arrival order
        for _, x in got:
            k = next((k for k, (_, v) in enumerate(sent) if abs(float(x) - v) <= tolerance), None)
            if k is not None:
                order.append(k)
        if any(b < a for a, b in zip(order, order[1:])):
            result.out_of_order.append(i)
        if not order or order[-1] != len(sent) - 1:
            result.not_final.append(i)
        mine = []
        for t_sent, v in sent:
            t = next((t for t, x in got if abs(float(x) - v) <= tolerance), None)
            if t is None:
                result.missing.setdefault(i, []).append(v)
            else:
                mine.append(t - t_sent)
        result.lags_s.extend(mine)
        result.fractions.append(len(mine) / len(sent) if sent else float("nan"))
        result.per_client_p95_s.append(percentile(mine, 95))
    return result


async def _drive(client: WireClient, uuid: str, values: list[float], rate_hz: float) -> list[tuple[float, float]]:
    """Send ``values`` to one slider on a fixed schedule (no catch-up bursts); returns send times."""
    sent = []
    period = 1.0 / rate_hz
    t0 = time.perf_counter()
    for k, v in enumerate(values):
        delay = t0 + k * period - time.perf_counter()
        if delay > 0:
            await asyncio.sleep(delay)
        sent.append((time.perf_counter(), v))
        await client.set_value(uuid, v)
    return sent


async def _settle(clients: list[TimedClient], uuids: list[str], last: float, timeout: float) -> None:
    """Wait until every client has received ``last`` on its watched slider (or the timeout)."""
    def arrived(c: TimedClient, u: str) -> bool:
        return any(round(float(v), 6) == round(last, 6) for _, v in c.watch[u])

    with contextlib.suppress(TimeoutError):
        await asyncio.gather(*(c.wait_until(lambda c, u=u: arrived(c, u), timeout=timeout)
                               for c, u in zip(clients, uuids)))


async def presenter_classroom(url: str, token: str, *, followers: int = 60, rate_hz: float = 30.0,
                              updates: int = 90, joint: str = "q1 ", settle_s: float = 20.0,
                              clients: list[TimedClient] | None = None) -> ClassroomResult:
    """One instructor + ``followers`` tabs: the instructor becomes presenter with ``token`` and moves
    ``joint`` ``updates`` times at ``rate_hz``; returns who received which value and when.

    With ``clients`` (instructor first) the connections are reused, otherwise they are opened here.
    """
    async with contextlib.AsyncExitStack() as stack:
        if clients is None:
            clients = await connect_many(stack, url, followers + 1)
        instructor, crowd = clients[0], clients[1:]
        await instructor.set_value(instructor.uuid_of("Presenter token"), token)
        mine = slider_by_prefix(instructor, joint)
        await instructor.wait_until(lambda c: not c.gui[mine]["props"].get("disabled", False), timeout=20.0)
        uuids = [slider_by_prefix(c, joint) for c in crowd]
        for c, u in zip(crowd, uuids):
            c.watch[u] = []
        # Distinct, in-range values (degrees), none equal to the starting pose.
        values = [round(10.0 + 0.5 * k, 1) for k in range(1, updates + 1)]
        sent = await _drive(instructor, mine, values, rate_hz)
        await _settle(crowd, uuids, values[-1], settle_s)
        return _collect(sent, [c.watch[u] for c, u in zip(crowd, uuids)])


async def per_tab_classroom(url: str, *, tabs: int = 60, rate_hz: float = 10.0, updates: int = 30,
                            joint: str = "q1 ", node: str = "/robots/ur5/frame0/frame1", settle_s: float = 20.0,
                            heavy_button: str | tuple[str, ...] | None = None, heavy_tab: str = "Matrices",
                            clients: list[TimedClient] | None = None) -> ClassroomResult:
    """Every tab moves its own ``joint`` (q1) at ``rate_hz``.  With ``heavy_button`` (a button label,
    e.g. ``"Derive det J (symbolic)"``, or several) tab k opens notebook tab ``heavy_tab``, presses
    label k there and then moves its arm like the rest.

    viser does not echo a tab's own slider change back to it, so a move counts as delivered when
    the server sends that tab the new pose of ``node`` (DH frame 1): its x axis is
    (cos q1, sin q1, 0) whatever alpha_1, so q1 is read back from the quaternion.
    """
    async with contextlib.AsyncExitStack() as stack:
        if clients is None:
            clients = await connect_many(stack, url, tabs)
        for c in clients:
            c.watch_q1[node] = []
        labels = (heavy_button,) if isinstance(heavy_button, str) else tuple(heavy_button or ())
        for c, label in zip(clients, labels):
            await show_tab(c, heavy_tab)  # as a person opens the tab before pressing its button
            await c.wait_until(lambda cl, label=label: label in cl.labels("GuiButtonMessage"), timeout=60.0)
            await c.click(c.uuid_of(label, "GuiButtonMessage"))
        per_tab = await asyncio.gather(*(_own_arm(c, joint, node, rate_hz, updates, settle_s, offset=i)
                                         for i, c in enumerate(clients)))
        merged = ClassroomResult(sent=[], missing={}, lags_s=[])
        for r in per_tab:
            merged.merge(r)
        return merged


async def _own_arm(client: TimedClient, joint: str, node: str, rate_hz: float, updates: int, settle_s: float,
                   *, offset: int) -> ClassroomResult:
    uuid = slider_by_prefix(client, joint)
    # Distinct values per tab on a 0.5 deg grid (q1's slider step is 0.1 deg).
    values = [round(-80.0 + 0.5 * k + 0.1 * (offset % 4), 1) for k in range(1, updates + 1)]
    await asyncio.sleep(0.7 * offset / max(rate_hz, 1e-9) / 60.0)  # spread the tabs over one period
    sent = await _drive(client, uuid, values, rate_hz)
    arrivals = client.watch_q1[node]

    def done(_c) -> bool:
        return any(abs(v - values[-1]) < 0.02 for _, v in arrivals)

    with contextlib.suppress(TimeoutError):
        await client.wait_until(done, timeout=settle_s)
    return _collect(sent, [arrivals], tolerance=0.02)
