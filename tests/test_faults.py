"""Faults a classroom server meets: clients that vanish mid-message, garbage on the websocket,
lesson files broken while the server runs, Ctrl-C during a progress write or with a class connected.

Each test damages one thing and then checks that the *rest* still works: a healthy tab connects
and its slider moves its arm (the server answers with the new pose of DH frame 1), and the
server's output holds no Python traceback.

Already covered elsewhere (not repeated here): port in use and Ctrl-C on an idle server
(``tests/test_app_unit.py``), truncated / edited / doubly damaged progress files and SIGKILL during
writes (``tests/test_progress.py``).
"""

from __future__ import annotations

import asyncio
import base64
import os
import shutil
import signal
import socket
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import msgpack
import pytest

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.support import wire_load  # noqa: E402
from tests.support.wire_load import tracebacks  # noqa: E402
from tests.support.app_process import running_app  # noqa: E402
from tests.support.viser_wire import subprotocol  # noqa: E402


@pytest.fixture(scope="module")
def app():
    with running_app(robot="planar2r") as running:
        yield running


def _host_port(url: str) -> tuple[str, int]:
    host, port = url.split("//", 1)[1].rstrip("/").rsplit(":", 1)
    return host, int(port)


def _raw_websocket(url: str) -> socket.socket:
    """A plain TCP socket that has completed viser's websocket handshake (so we can send anything)."""
    host, port = _host_port(url)
    sock = socket.create_connection((host, port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                  f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                  f"Sec-WebSocket-Protocol: {subprotocol()}\r\n\r\n").encode())
    reply = b""
    while b"\r\n\r\n" not in reply:
        chunk = sock.recv(4096)
        if not chunk:
            raise ConnectionError(f"handshake refused: {reply!r}")
        reply += chunk
    assert reply.startswith(b"HTTP/1.1 101"), reply[:200]
    return sock


def _frame_header(length: int, opcode: int = 2) -> bytes:
    """A masked client frame header (FIN set) announcing ``length`` payload bytes; mask key 0."""
    if length < 126:
        head = struct.pack("!BB", 0x80 | opcode, 0x80 | length)
    elif length < 1 << 16:
        head = struct.pack("!BBH", 0x80 | opcode, 0x80 | 126, length)
    else:
        head = struct.pack("!BBQ", 0x80 | opcode, 0x80 | 127, length)
    return head + b"\0\0\0\0"  # a zero mask leaves the payload as is


def _healthy(url: str, node: str = "/robots/planar2r/frame0/frame1") -> None:
    """A fresh tab connects and every one of its 5 slider moves comes back as a new pose."""

    async def run():
        async with wire_load.TimedClient.connect(url) as tab:
            await wire_load.wait_sliders(tab, 2, timeout=30.0)
            return await wire_load.per_tab_classroom(url, clients=[tab], rate_hz=20.0, updates=5, node=node,
                                                     settle_s=15.0)

    result = asyncio.run(run())
    assert result.followers == 1 and not result.not_final and not result.out_of_order, result.summary()
    assert result.delivered >= 1


def _no_traceback(app) -> None:
    time.sleep(0.3)
    log = app.log()
    assert app.process.poll() is None, f"the server died:\n{log[-3000:]}"
    assert not tracebacks(log), tracebacks(log)[:3]


# ---------------------------------------------------------------------- the websocket
def test_client_dropping_mid_message_leaves_the_others_served(app):
    # 1) a half-sent HTTP upgrade request, 2) a frame header announcing 5000 bytes followed by 100,
    # 3) half of a registered client's camera message: each connection is then cut.
    host, port = _host_port(app.url)
    with socket.create_connection((host, port), timeout=10) as sock:
        sock.sendall(b"GET / HTTP/1.1\r\nHost: x\r\nUpgrade: webs")
    with _raw_websocket(app.url) as sock:
        sock.sendall(_frame_header(5000) + b"\x81" * 100)
    camera = msgpack.packb({"type": "ViewerCameraMessage", "wxyz": [1, 0, 0, 0]}, use_bin_type=True)
    with _raw_websocket(app.url) as sock:
        sock.sendall(_frame_header(len(camera)) + camera[: len(camera) // 2])
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))  # RST, not FIN
    _healthy(app.url)
    _no_traceback(app)


@pytest.mark.parametrize("payload", [
    pytest.param(os.urandom(64), id="garbage-bytes"),
    pytest.param(b"\xc1\xc1\xc1", id="invalid-msgpack"),
    pytest.param(msgpack.packb([1, 2, 3]), id="msgpack-list-not-dict"),
    pytest.param(msgpack.packb({"no": "type"}), id="no-type"),
    pytest.param(msgpack.packb({"type": "NoSuchMessage", "x": 1}), id="unknown-type"),
    pytest.param(msgpack.packb({"type": "GuiUpdateMessage", "uuid": "nope", "updates": {"value": 1}}),
                 id="update-unknown-uuid"),
    pytest.param(msgpack.packb({"type": "ViewerCameraMessage", "wxyz": "north"}), id="camera-wrong-fields"),
    pytest.param(b"\x00" * (8 << 20), id="huge-8MB"),
])
def test_malformed_message_leaves_the_others_served(app, payload):
    with _raw_websocket(app.url) as sock:
        sock.sendall(_frame_header(len(payload)) + payload)
        time.sleep(0.2)
    _healthy(app.url)
    _no_traceback_but_viser_may_log(app)


def test_wrong_value_types_on_a_real_slider_change_nothing_for_the_others(app):
    """A registered tab sends nonsense values to its own joint slider; another tab is unaffected and
    the sender's tab keeps working afterwards."""

    async def run():
        async with wire_load.TimedClient.connect(app.url) as bad:
            await wire_load.wait_sliders(bad, 2)
            uuid = wire_load.slider_by_prefix(bad, "q1 ")
            for value in ("abc", None, [1, 2], {"x": 1}, float("nan"), 1e308, -1e308):
                await bad.set_value(uuid, value)
            await asyncio.sleep(0.3)
            again = await wire_load.per_tab_classroom(app.url, clients=[bad], rate_hz=20.0, updates=3,
                                                      node="/robots/planar2r/frame0/frame1", settle_s=15.0)
            return again

    again = asyncio.run(run())
    assert not again.not_final and not again.out_of_order, again.summary()
    _healthy(app.url)


def _no_traceback_but_viser_may_log(app) -> None:
    """The server stays up; if it logs the bad message, it does so without a Python traceback."""
    _no_traceback(app)


# ---------------------------------------------------------------------- lesson files
def test_lesson_file_broken_while_running_shows_the_error_and_others_keep_working(tmp_path):
    import lessons.loader as loader

    folder = tmp_path / "content"
    shutil.copytree(loader.CONTENT_DIR, folder)
    files = sorted(folder.glob("*.toml"))
    assert len(files) >= 2, files
    before = loader.load_lessons(folder)
    assert all(not x.broken for x in before)
    victim = files[0]
    lines = victim.read_text(encoding="utf-8").splitlines()
    bad_line = min(5, len(lines))
    lines.insert(bad_line - 1, 'title = "unterminated')  # invalid TOML on this (1-based) line
    victim.write_text("\n".join(lines) + "\n", encoding="utf-8")

    after = loader.load_lessons(folder)  # the reload the app performs
    broken = [x for x in after if x.broken]
    assert len(broken) == 1, after
    message = str(broken[0].error)
    assert victim.name in message and f":{bad_line}" in message, message
    ok = [x for x in after if not x.broken]
    assert sorted(x.id for x in ok) == sorted(x.id for x in before if x.path.name != victim.name)
    for survivor in ok:  # the lessons that still load are exactly as before
        assert survivor == next(x for x in before if x.id == survivor.id)
    # Fixing the file brings it back.
    shutil.copy(loader.CONTENT_DIR / victim.name, victim)
    assert all(not x.broken for x in loader.load_lessons(folder))


# ---------------------------------------------------------------------- Ctrl-C
WRITER = textwrap.dedent("""
    import sys
    from lessons.progress import ProgressStore
    store = ProgressStore(sys.argv[1])
    print("ready", flush=True)
    k = 0
    while True:
        store.mark_solved("Ada", f"ex{k:05d}")
        k += 1
""")


@pytest.mark.parametrize("delay", [0.05, 0.13, 0.31, 0.5, 0.77])
def test_ctrl_c_during_progress_writes_leaves_a_valid_file(tmp_path, delay):
    from lessons.progress import ProgressStore

    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path)], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode != 0 and "KeyboardInterrupt" in err  # it was stopped mid-loop
    state = ProgressStore(tmp_path).load("Ada")
    assert state.problem is None, state.problem
    k = len(state.solved)
    assert k >= 1 and state.solved == {f"ex{i:05d}" for i in range(k)}  # a prefix, nothing half-written


def test_ctrl_c_with_a_class_connected_stops_cleanly():
    """SIGINT while 10 tabs are connected and one is deriving symbolically: exit 0 or 130, no traceback."""

    async def connect(url):
        clients = []
        for _ in range(10):
            cm = wire_load.TimedClient.connect(url)
            clients.append((cm, await cm.__aenter__()))
        await asyncio.gather(*(wire_load.wait_sliders(c, 6, timeout=60.0) for _, c in clients))
        first = clients[0][1]
        await wire_load.show_tab(first, "Matrices")
        await first.wait_until(lambda cl: "Derive det J (symbolic)" in cl.labels("GuiButtonMessage"), timeout=60.0)
        await first.click(first.uuid_of("Derive det J (symbolic)", "GuiButtonMessage"))
        await asyncio.sleep(0.5)
        return clients

    with running_app() as running:
        loop = asyncio.new_event_loop()
        try:
            loop.run_until_complete(connect(running.url))
            running.process.send_signal(signal.SIGINT)
            code = running.process.wait(timeout=30)
        finally:
            loop.close()
        time.sleep(0.3)
        log = running.log()
    assert code in (0, 130), log[-3000:]
    assert not tracebacks(log), tracebacks(log)[:3]
