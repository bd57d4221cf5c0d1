"""Static export (``python -m app export``): the files, the recorded poses, and the page in Chromium.

The exported ``scene.viser`` is decoded independently (zstd + msgpack, viser's documented layout)
and the recorded frame poses are compared with ``robots.fk``; then the folder is served by
``python -m http.server`` on loopback (no app running) and headless Chromium must show a canvas
with no console errors and no request leaving the machine.
"""

from __future__ import annotations

import math
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import msgpack
import numpy as np
import pytest
import zstandard

import robots
from tests.support.browser import ConsoleLog
from tests.support.scene_chain import received_world_frames

REPO = Path(__file__).resolve().parents[2]
POSES_DEG = ("0,-90,90,-90,-90,0", "30,-60,45,-90,10,20")


def _run_export(out: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app", "export", *args, "--out", str(out)], cwd=REPO,
                          capture_output=True, text=True, timeout=180)


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("export") / "ur5"
    args = ["--robot", "ur5"]
    for pose in POSES_DEG:
        args += ["--pose", pose]
    done = _run_export(out, *args)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Traceback" not in done.stdout + done.stderr
    return out


def read_viser_file(path: Path) -> dict:
    """Decode a ``.viser`` recording: [u64 inner size][zstd([u64 msgpack len][msgpack][buffers])]."""
    data = path.read_bytes()
    size = int.from_bytes(data[:8], "little")
    inner = zstandard.ZstdDecompressor().decompressobj().decompress(data[8:])
    assert len(inner) == size
    n = int.from_bytes(inner[:8], "little")
    return msgpack.unpackb(inner[8 : 8 + n], raw=False, strict_map_key=False)


def test_export_writes_a_self_contained_page_and_a_recording(exported):
    index, scene = exported / "index.html", exported / "scene.viser"
    assert index.is_file() and scene.is_file()
    html = index.read_text(encoding="utf-8")
    assert "window.__VISER_EMBED_DATA__=" in html
    # Offline: no script, stylesheet or font from another host.
    for marker in ('src="http', "src='http", 'href="http', "href='http", "url(http"):
        assert marker not in html, marker


def test_recorded_frames_are_the_forward_kinematics_of_each_pose(exported):
    doc = read_viser_file(exported / "scene.viser")
    arm = robots.load("ur5")
    messages = doc["messages"]
    times = sorted({t for t, _ in messages})
    assert len(times) == len(POSES_DEG)  # the scene at t = 0, then one batch of pose updates per pose
    assert doc["durationSeconds"] == pytest.approx(len(POSES_DEG) * 1.5)  # each pose is held 1.5 s
    for t, pose in zip(times, POSES_DEG):
        q = [math.radians(float(v)) for v in pose.split(",")]
        T = robots.fk(arm, q)
        shown = received_world_frames([m for stamp, m in messages if stamp <= t + 1e-9], "/robots/ur5", len(arm.dh))
        for i in range(1, len(arm.dh) + 1):  # each frame nested in the previous: composed as the browser does
            np.testing.assert_allclose(shown[i][:3, 3], T[i][:3, 3], atol=1e-6)
            np.testing.assert_allclose(shown[i][:3, :3], T[i][:3, :3], atol=1e-6)
    kinds = {m["type"] for _, m in messages}
    assert {"FrameMessage", "LabelMessage"} <= kinds
    assert any("Mesh" in k for k in kinds), kinds  # the UR5 meshes are in the file


def test_export_refuses_bad_input_in_one_line(tmp_path):
    for args, words in ((["--robot", "r2d2"], "unknown robot"), (["--robot", "ur5", "--pose", "1,2"], "6 joints"),
                        (["--robot", "ur5", "--pose", "a,b,c,d,e,f"], "comma-separated numbers")):
        done = _run_export(tmp_path / "x", *args)
        assert done.returncode == 2, done
        assert words in done.stderr and "Traceback" not in done.stderr, done.stderr


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.browser
def test_exported_page_opens_from_a_static_server_without_the_app(exported, new_page):
    port = _free_port()
    server = subprocess.Popen([sys.executable, "-m", "http.server", str(port), "--bind", "127.0.0.1",
                               "--directory", str(exported)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        url = f"http://127.0.0.1:{port}/index.html"
        deadline = time.monotonic() + 20
        while True:
            try:
                with urllib.request.urlopen(url, timeout=2) as r:
                    assert r.status == 200
                    break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)
        page = new_page()
        console = ConsoleLog().attach(page)  # the fixture checks again at teardown
        requests: list[str] = []
        page.on("request", lambda request: requests.append(request.url))
        page.goto(url, wait_until="domcontentloaded", timeout=30_000)
        page.wait_for_selector("canvas", state="attached", timeout=30_000)
        page.wait_for_function("() => [...document.querySelectorAll('canvas')].some(c => c.width > 0 && c.height > 0)",
                               timeout=30_000)
        page.wait_for_timeout(1500)  # let the recording play its first frames (errors would show now)
        assert console.errors == [], console.errors
        outside = [u for u in requests if not u.startswith((f"http://127.0.0.1:{port}/", "data:", "blob:"))]
        assert outside == [], outside
    finally:
        server.terminate()
        server.wait(timeout=10)
