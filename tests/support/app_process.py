"""Start the classroom app (``python -m app``) as a subprocess on a free port, and always stop it.

Shared by the browser tests, ``scripts/screenshots.py`` and ``benchmarks/bench_latency.py``::

    with running_app(presenter=True) as app:
        print(app.url, app.token)

The module to start is ``app`` unless the environment variable ``DH_APP_MODULE`` names another one
with the same command line (``tests.support.bare_viser`` is a stand-in used to check the harness).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import re
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
"""The repository root (the app is started with this as working directory)."""

_URL = re.compile(r"(https?://[\w.\-\[\]:]+:\d+)")
_TOKEN = re.compile(r"presenter token:\s*(\S+)", re.IGNORECASE)
_APP_READY = "DH classroom running: "  # the app's own line, printed after viser's banner and the server start


class AppStartError(RuntimeError):
    """The app exited, printed no URL, or never answered HTTP 200; the message carries its output."""


@dataclasses.dataclass
class AppProcess:
    """A running app subprocess."""

    process: subprocess.Popen = dataclasses.field(repr=False)
    url: str
    """HTTP URL the app printed, e.g. ``http://127.0.0.1:40123``."""
    token: str | None
    """The presenter token it printed (presenter mode), else None."""
    output: list[str] = dataclasses.field(repr=False)
    """Every stdout/stderr line so far (appended by a reader thread)."""

    def log(self) -> str:
        """The app's output so far, for failure messages."""
        return "".join(self.output[-200:])


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port that was free a moment ago (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind((host, 0))
        return sock.getsockname()[1]


def _http_ok(url: str) -> bool:
    try:
        with urllib.request.urlopen(url, timeout=2) as response:
            return response.status == 200
    except (urllib.error.URLError, ConnectionError, TimeoutError, OSError):
        return False


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is not None:
        return
    process.terminate()
    try:
        process.wait(timeout=5)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=5)


@contextlib.contextmanager
def running_app(
    *,
    presenter: bool = False,
    robot: str | None = None,
    extra_args: tuple[str, ...] = (),
    timeout: float = 60.0,
    module: str | None = None,
) -> Iterator[AppProcess]:
    """Start the app on a free loopback port, wait for its URL (and token) and HTTP 200, yield it,
    and stop it on exit whatever happened.  Raises :class:`AppStartError` with the app's output if it
    does not come up within ``timeout`` seconds."""
    module = module or os.environ.get("DH_APP_MODULE", "app")
    port = free_port()
    command = [sys.executable, "-m", module, "--host", "127.0.0.1", "--port", str(port)]
    if robot is not None:
        command += ["--robot", robot]
    if presenter:
        command.append("--presenter")
    command += list(extra_args)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    process = subprocess.Popen(
        command,
        cwd=REPO,
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        bufsize=1,
    )
    output: list[str] = []
    reader = threading.Thread(target=lambda: output.extend(iter(process.stdout.readline, "")), daemon=True)
    reader.start()
    try:
        url = token = None
        deadline = time.monotonic() + timeout
        while True:
            text = "".join(output)
            if url is None and (match := _URL.search(text)):
                url = match.group(1).replace("0.0.0.0", "127.0.0.1")
            if presenter and token is None and (match := _TOKEN.search(text)):
                token = match.group(1)
            announced = module != "app" or _APP_READY in text  # viser's banner comes first: wait for ours
            if url is not None and announced and (token is not None or not presenter) and _http_ok(url):
                break
            if process.poll() is not None:
                time.sleep(0.2)  # let the reader drain the last lines
                raise AppStartError(f"{' '.join(command)} exited with {process.returncode}:\n{''.join(output)}")
            if time.monotonic() > deadline:
                missing = "URL" if url is None else ("presenter token" if presenter and token is None else "HTTP 200")
                raise AppStartError(f"{' '.join(command)}: no {missing} within {timeout} s:\n{''.join(output)}")
            time.sleep(0.1)
        yield AppProcess(process, url, token, output)
    finally:
        _stop(process)
        reader.join(timeout=2)
        if process.stdout is not None:
            process.stdout.close()
