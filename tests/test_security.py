"""Security of a server a whole class connects to.

* it listens on 127.0.0.1 unless told otherwise, and warns when told otherwise;
* in presenter mode only the token holder drives the shared arm, even for a raw client that
  ignores the disabled sliders;
* nothing a student types reaches ``eval``/``exec``/``sympify``: a static scan of the source plus
  hostile text typed into every text field of a live tab and into the answer checker;
* no file outside viser's client bundle is served (path traversal).

Progress file names built from student names are covered in ``tests/test_progress.py``
(``test_names_never_leave_the_data_folder``).
"""

from __future__ import annotations

import ast
import asyncio
import http.client
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.support import wire_load  # noqa: E402
from tests.support.app_process import free_port, running_app  # noqa: E402

HOSTILE = (
    "__import__('os').system('touch {marker}')",
    "eval(\"__import__('os').system('touch {marker}')\")",
    "().__class__.__bases__[0].__subclasses__()",
    "open('{marker}', 'w')",
    "lambda: 1",
    "exec('import os')",
    "q1.__globals__",
    "\\input{{/etc/passwd}}",
    "x" * 100_000,
)
"""Things a student (or a script pretending to be one) might type into an answer field."""


# ---------------------------------------------------------------------- binding
def _listening_addresses(pid_port: int) -> set[str]:
    """Local addresses in LISTEN state on ``pid_port``, from /proc/net/tcp{,6}."""
    found = set()
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except FileNotFoundError:
            continue
        for line in lines:
            fields = line.split()
            address, port = fields[1].split(":")
            if fields[3] == "0A" and int(port, 16) == pid_port:  # 0A = LISTEN
                if width == 8:
                    found.add(".".join(str(int(address[i : i + 2], 16)) for i in (6, 4, 2, 0)))
                else:
                    found.add("ipv6:" + address)
    return found


def _start(args: list[str]) -> tuple[subprocess.Popen, list[str]]:
    proc = subprocess.Popen([sys.executable, "-m", "app", *args], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    lines: list[str] = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if "DH classroom running" in line:
            return proc, lines
    proc.kill()
    raise AssertionError("the app did not start:\n" + "".join(lines))


def _stop(proc: subprocess.Popen) -> str:
    proc.send_signal(signal.SIGINT)
    out, _ = proc.communicate(timeout=30)
    return out


def test_default_bind_is_loopback_only():
    port = free_port()
    proc, lines = _start(["--port", str(port), "--robot", "planar2r"])
    try:
        addresses = _listening_addresses(port)
    finally:
        out = _stop(proc)
    assert addresses == {"127.0.0.1"}, addresses
    assert "warning" not in "".join(lines).lower() + out.lower()


def test_binding_all_interfaces_prints_a_warning():
    port = free_port()
    proc, lines = _start(["--host", "0.0.0.0", "--port", str(port), "--robot", "planar2r"])
    try:
        addresses = _listening_addresses(port)
    finally:
        out = _stop(proc)
    text = "".join(lines) + out
    assert "0.0.0.0" in addresses
    assert re.search(r"warning: binding 0\.0\.0\.0: .*other machines", text), text


# ---------------------------------------------------------------------- presenter token
def test_only_the_token_holder_drives_the_shared_arm():
    """A raw client without the token sends GuiUpdateMessage to its (disabled) joint sliders, to
    the presenter's slider uuids and a wrong token: the presenter's pose and every follower's
    pose stay at the presenter's value."""

    async def scenario(app):
        async with wire_load.TimedClient.connect(app.url) as presenter, \
                wire_load.TimedClient.connect(app.url) as follower, \
                wire_load.TimedClient.connect(app.url) as intruder:
            for c in (presenter, follower, intruder):
                await wire_load.wait_sliders(c, 6)
            await presenter.set_value(presenter.uuid_of("Presenter token"), app.token)
            mine = wire_load.slider_by_prefix(presenter, "q1 ")
            await presenter.wait_until(lambda c: not c.gui[mine]["props"].get("disabled", False), timeout=20.0)
            node = "/robots/ur5/frame0/frame1"
            for c in (presenter, follower, intruder):
                c.watch_q1[node] = []
            await presenter.set_value(mine, 33.0)
            await follower.wait_until(lambda c: any(abs(v - 33.0) < 0.02 for _, v in c.watch_q1[node]), timeout=20)

            await intruder.set_value(intruder.uuid_of("Presenter token"), "WRONG1")
            targets = [wire_load.slider_by_prefix(intruder, f"q{k} ") for k in range(1, 7)]
            targets += [m["uuid"] for m in presenter.elements("GuiSliderMessage")]  # not its own: ignored
            for k, uuid in enumerate(targets):
                await intruder.set_value(uuid, -120.0 + k)
            # A marker move by the presenter afterwards: once every tab shows it, all earlier
            # messages have been handled (one websocket, in order).
            await asyncio.sleep(0.5)
            await presenter.set_value(mine, 34.0)
            for c in (presenter, follower, intruder):
                if c is not presenter:
                    await c.wait_until(lambda c: any(abs(v - 34.0) < 0.02 for _, v in c.watch_q1[node]), timeout=20)
            await asyncio.sleep(0.5)
            return {name: [round(v, 1) for _, v in c.watch_q1[node]]
                    for name, c in (("presenter", presenter), ("follower", follower), ("intruder", intruder))}

    with running_app(presenter=True) as app:
        seen = asyncio.run(scenario(app))
        log = app.log()
    # Every tab only ever shows the presenter's values (33 then 34), never an intruder's (-120..-103).
    for name in ("presenter", "follower", "intruder"):
        assert set(seen[name]) <= {33.0, 34.0}, seen
    for name in ("follower", "intruder"):
        assert seen[name][-1] == 34.0, seen
    assert not wire_load.tracebacks(log), wire_load.tracebacks(log)[:3]


# ---------------------------------------------------------------------- no eval of user text
SOURCE_DIRS = ("app", "lessons", "robots")
EXEC_ALLOWED = {
    ("robots/expr.py", "exec"): "compiles the validated formula tree, never raw text",
    ("robots/kinematics.py", "exec"): "straight-line arithmetic generated from the DH table",
    ("robots/kinematics.py", "compile"): "the same generated source, compiled once per robot",
    ("robots/rigid_body.py", "exec"): "straight-line arithmetic generated from the DH table and mass data "
                                      "(only float reprs and our own names)",
    ("robots/rigid_body.py", "compile"): "the same generated source, compiled once per robot",
    ("robots/workers.py", "exec"): "sympy.lambdify's own output, generated in our worker process from "
                                   "expressions built by the validated parser (lambdify itself execs it too)",
    ("robots/workers.py", "compile"): "the same lambdify output, compiled once when it arrives",
}
"""(file, builtin) pairs allowed to exec, each with the reason (reviewed by hand)."""


def _calls(tree: ast.AST):
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
            if name:
                yield node, name


def scan_source() -> list[str]:
    """Calls that could run or parse text as code, outside the reviewed list (``file:line: call``)."""
    problems = []
    for folder in SOURCE_DIRS:
        for path in sorted((REPO / folder).rglob("*.py")):
            rel = path.relative_to(REPO).as_posix()
            tree = ast.parse(path.read_text(encoding="utf-8"), rel)
            for node, name in _calls(tree):
                where = f"{rel}:{node.lineno}"
                if name in ("eval", "parse_expr", "parse_latex", "literal_eval"):
                    problems.append(f"{where}: {name}()")
                elif name == "__import__" and not (node.args and isinstance(node.args[0], ast.Constant)):
                    problems.append(f"{where}: __import__() of a computed module name")
                elif name in ("exec", "compile") and isinstance(node.func, ast.Name) and (rel, name) not in EXEC_ALLOWED:
                    problems.append(f"{where}: {name}() (not in the reviewed list)")
                elif name in ("sympify", "S") and node.args and isinstance(node.args[0], ast.Constant) \
                        and isinstance(node.args[0].value, str):
                    problems.append(f"{where}: {name}() of a string literal")
                elif name in ("sympify", "S") and node.args and isinstance(node.args[0], (ast.JoinedStr, ast.BinOp)):
                    problems.append(f"{where}: {name}() of built-up text")
    return problems


def test_no_eval_exec_or_string_parsing_on_user_text_in_the_source():
    # In a fresh interpreter: CPython 3.11's ast.parse can raise a spurious SystemError ("AST
    # constructor recursion depth mismatch") after an earlier test hit the recursion limit.
    code = "import json, tests.test_security as t; print(json.dumps(t.scan_source()))"
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    problems = json.loads(done.stdout.strip().splitlines()[-1])
    assert problems == [], "\n".join(problems)


def test_sympy_never_parses_a_string_while_checking_answers(monkeypatch, tmp_path):
    """sympify() only ever sees sympy objects: its string parser is made to fail loudly, and every
    hostile text still comes back as a clean refusal (and nothing touches the disk)."""
    import sympy
    import sympy.parsing.sympy_parser as parser

    import lessons
    from robots.expr import FormulaError, parse

    def forbidden(*args, **kwargs):
        raise AssertionError(f"sympy was asked to parse a string: {args[:1]!r}")

    monkeypatch.setattr(parser, "parse_expr", forbidden)
    q1 = sympy.Symbol("q1")
    for template in HOSTILE:
        marker = tmp_path / "pwned"
        text = template.format(marker=marker)
        verdict = lessons.check_answer(sympy.sin(q1), text, timeout_s=2.0)
        assert verdict.correct is False and verdict.feedback, text[:80]
        assert "Traceback" not in verdict.feedback and len(verdict.feedback) < 600
        with pytest.raises(FormulaError):
            parse(text, {"q1"})
        assert not marker.exists(), f"{text[:80]!r} reached the operating system"


def test_hostile_text_in_every_text_field_of_a_live_tab(tmp_path):
    """Type each hostile string into every text input the app shows (presenter token, answers,
    whatever exists when this runs): the server stays up, nothing runs, no traceback."""
    marker = tmp_path / "pwned"

    async def scenario(app):
        async with wire_load.TimedClient.connect(app.url) as tab:
            await wire_load.wait_sliders(tab, 2)
            await asyncio.sleep(1.0)  # the optional views (lessons, dynamics) build after the sliders
            fields = [m["uuid"] for m in tab.elements("GuiTextMessage")]
            for template in HOSTILE[:8]:
                for uuid in fields:
                    await tab.set_value(uuid, template.format(marker=marker))
            await asyncio.sleep(1.0)
            return fields

    with running_app(presenter=True, robot="planar2r") as app:
        fields = asyncio.run(scenario(app))
        time.sleep(0.5)
        alive = app.process.poll() is None
        log = app.log()
    assert fields, "the tab has no text field at all (the presenter token field was expected)"
    assert alive and not marker.exists()
    assert not wire_load.tracebacks(log), wire_load.tracebacks(log)[:3]


# ---------------------------------------------------------------------- files served
TRAVERSALS = (
    "/../../etc/passwd",
    "/..%2f..%2f..%2fetc%2fpasswd",
    "/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
    "/assets/../../../../etc/passwd",
    "//etc/passwd",
    "/....//....//etc/passwd",
    "/app/server.py",
    "/robots/data/ur5.toml",
    "/../pyproject.toml",
    "/lessons/progress.py",
    "/%2e%2e/pyproject.toml",
)


@pytest.fixture(scope="module")
def app_for_http():
    with running_app(robot="planar2r") as app:
        yield app


@pytest.mark.parametrize("path", TRAVERSALS)
def test_no_file_outside_the_client_bundle_is_served(app_for_http, path):
    host, port = app_for_http.url.split("//")[1].rstrip("/").rsplit(":", 1)
    conn = http.client.HTTPConnection(host, int(port), timeout=10)
    try:
        conn.putrequest("GET", path, skip_host=False, skip_accept_encoding=True)  # sent verbatim
        conn.endheaders()
        response = conn.getresponse()
        body = response.read()
    finally:
        conn.close()
    assert b"root:x:0:0" not in body
    assert b"[project]" not in body and b"import viser" not in body and b"[[dh]]" not in body
    assert b"def " not in body[:2000] or response.status == 404
    assert response.status in (200, 400, 403, 404), response.status
    if response.status == 200:  # a single-page app may answer unknown paths with its own index
        assert body.lstrip().lower().startswith(b"<!doctype html"), body[:200]
