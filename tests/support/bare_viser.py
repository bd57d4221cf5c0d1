"""A bare viser server: the baseline for the latency benchmark and a stand-in app for harness checks.

Each browser tab (client) gets its own joint sliders and two coordinate frames; moving a slider sets
their poses and a small HTML readout, nothing else: ``/tool`` (turned about y by q5) and
``/robots/ur5/frame0/frame1`` (turned about z by q1, named and turned like the app's DH frame 1, so the
per-tab classroom scenario of ``wire_load`` reads q1 back from either server).  That is viser's own round trip with the
least possible work in the callback, so ``benchmarks/bench_latency.py`` measures the app against it.

Run it like the app (same flags, same printed lines) to exercise the browser harness without the app::

    python -m tests.support.bare_viser --port 8090 [--presenter]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import random
import secrets
import threading
import time

import viser

JOINT_LABELS = ("q1 (shoulder pan)", "q2 (shoulder lift)", "q3 (elbow)", "q4 (wrist 1)", "q5 (wrist 2)", "q6 (wrist 3)")
"""Slider labels like the app's UR5 labels (without the ``[deg]`` unit, added below)."""
HOME_DEG = (0.0, -90.0, 90.0, -90.0, -90.0, 0.0)
"""The UR5 home pose of ``robots/data/ur5.toml``, degrees."""


@dataclasses.dataclass
class BareServer:
    """A running bare server; ``close()`` stops it."""

    server: viser.ViserServer
    url: str
    token: str | None

    def close(self) -> None:
        self.server.stop()


def _readout(q_deg: list[float]) -> str:
    s5 = math.sin(math.radians(q_deg[4]))
    text = "q = (" + ", ".join(f"{v:.1f}" for v in q_deg) + f") deg, det J ~ sin q5 = {s5:.2f}"
    if abs(s5) < 0.05:
        text += f"<br><b>singular</b>: wrist singularity: sin q5 = {s5:.2f}"
    return f"<div class='readout'>{text}</div>"


def start(*, host: str = "127.0.0.1", port: int = 0, presenter: bool = False) -> BareServer:
    """Start a bare server in this process (``port=0``: any free port) and return it."""
    server = viser.ViserServer(host=host, port=port, verbose=False)
    token = secrets.token_hex(3) if presenter else None
    lock = threading.RLock()  # viser runs on_update callbacks synchronously on assignment
    tabs: dict[int, dict] = {}
    driver: list[int | None] = [None]

    def apply(client: viser.ClientHandle, q_deg: list[float]) -> None:
        tab = tabs[client.client_id]
        tab["q"] = list(q_deg)
        tab["frame"].position = (0.1 * math.radians(q_deg[0]), 0.1 * math.radians(q_deg[1]), 0.1 * math.radians(q_deg[2]))
        tab["frame"].wxyz = (math.cos(math.radians(q_deg[4]) / 2), 0.0, math.sin(math.radians(q_deg[4]) / 2), 0.0)
        half = math.radians(q_deg[0]) / 2
        tab["frame1"].wxyz = (math.cos(half), 0.0, 0.0, math.sin(half))
        tab["readout"].content = _readout(q_deg)

    @server.on_client_connect
    def _(client: viser.ClientHandle) -> None:
        frame = client.scene.add_frame("/tool", axes_length=0.1, axes_radius=0.005)
        frame1 = client.scene.add_frame("/robots/ur5/frame0/frame1", axes_length=0.1, axes_radius=0.005)
        sliders = [
            client.gui.add_slider(f"{label} [deg]", min=-180.0, max=180.0, step=0.1, initial_value=HOME_DEG[i])
            for i, label in enumerate(JOINT_LABELS)
        ]
        home = [s.value for s in sliders]
        for name, pose in (("Home", home), ("Zero", [0.0] * 6), ("Random", None)):
            button = client.gui.add_button(name)

            @button.on_click
            def _(_event: viser.GuiEvent, pose=pose) -> None:
                values = pose if pose is not None else [random.uniform(-180.0, 180.0) for _ in sliders]
                for s, v in zip(sliders, values):
                    s.value = v

        readout = client.gui.add_html(_readout([s.value for s in sliders]))
        token_box = client.gui.add_text("Presenter token", initial_value="") if presenter else None
        with lock:
            tabs[client.client_id] = {"client": client, "sliders": sliders, "frame": frame, "frame1": frame1, "readout": readout, "q": None}

        def on_move(_event: viser.GuiEvent) -> None:
            with lock:
                if tabs[client.client_id].get("syncing"):
                    return  # our own assignments below, one per slider: apply once at the end
                q_deg = [s.value for s in sliders]
                apply(client, q_deg)
                if presenter and driver[0] == client.client_id:
                    for other_id, tab in list(tabs.items()):
                        if other_id != client.client_id and tab["q"] != q_deg:
                            tab["syncing"] = True
                            try:
                                for s, v in zip(tab["sliders"], q_deg):
                                    s.value = v
                            finally:
                                tab["syncing"] = False
                            apply(tab["client"], q_deg)

        for s in sliders:
            s.on_update(on_move)
        if token_box is not None:

            @token_box.on_update
            def _(_event: viser.GuiEvent) -> None:
                if token_box.value.strip() == token:
                    driver[0] = client.client_id

        with lock:
            apply(client, [s.value for s in sliders])

    @server.on_client_disconnect
    def _(client: viser.ClientHandle) -> None:
        with lock:
            tabs.pop(client.client_id, None)

    return BareServer(server, f"http://{host}:{server.get_port()}", token)


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m tests.support.bare_viser", description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8090)
    parser.add_argument("--presenter", action="store_true")
    parser.add_argument("--robot", default="ur5", help="ignored (accepted for the app's command line)")
    args = parser.parse_args()
    bare = start(host=args.host, port=args.port, presenter=args.presenter)
    print(bare.url, flush=True)
    if bare.token is not None:
        print(f"presenter token: {bare.token}", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        bare.close()


if __name__ == "__main__":
    main()
