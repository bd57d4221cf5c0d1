"""Command line: ``python -m app [--host 127.0.0.1] [--port 8080] [--robot ur5|PATH.toml] [--course DIR]
[--presenter [--token TOKEN]]``;
``python -m app export --robot ur5 --out DIR`` writes a static page (see :mod:`app.export`);
``python -m app check-lessons [PATH]`` validates lesson and exercise files or a course folder (see
:mod:`lessons.cli`); ``python -m app report --progress DIR [--csv]`` prints the class overview (see
:mod:`lessons.overview`)."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading

from .addresses import is_loopback, student_urls, url


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m app", description="Start the DH classroom server (viser) and print its URL.",
        epilog="Other commands: 'python -m app check-lessons [PATH]' validates lesson and exercise files or a "
               "course folder; 'python -m app report --progress DIR [--csv]' prints the class overview; "
               "'python -m app export --robot ur5 --out DIR' writes a static page that opens without the server.")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1: this machine only)")
    parser.add_argument("--port", type=int, default=8080, help="TCP port (default 8080)")
    parser.add_argument("--robot", default="ur5",
                        help="robot shown first: a name (built-in or from --course) or a robot file PATH.toml (default ur5)")
    parser.add_argument("--course", metavar="DIR", default=None,
                        help="the instructor's course folder (DIR/robots/*.toml, DIR/lessons/...), read beside the "
                             "built-in lessons and reloaded when a file changes (default: $DH_COURSE_DIR if set)")
    parser.add_argument("--presenter", action="store_true", help="one instructor drives, every other tab follows")
    parser.add_argument("--token", default=None,
                        help="presenter token, at least 8 characters; implies --presenter (default: "
                             "$DH_PRESENTER_TOKEN if set, else a random one, printed)")
    return parser


def resolve_robot(arg: str) -> str:
    """The robot name for ``--robot``: a known name as it is, or a robot file (``*.toml``, or any
    existing file) loaded and registered under its name.  Raises ``ValueError`` (a file's problem
    as ``file:line: field: message``)."""
    import os  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    import robots  # noqa: PLC0415

    path = Path(arg)
    if not (arg.endswith(".toml") or os.sep in arg or path.is_file()):
        return arg  # a name: start() says if it is unknown
    if not path.is_file():
        raise ValueError(f"{arg}: robot file not found")
    if path.resolve() == (robots.registry.DATA_DIR / path.name).resolve():
        return path.stem  # the built-in file itself
    arm = robots.load_file(path)  # RobotFileError is a ValueError
    if arm.name in robots.registered() and robots.registered()[arm.name] != str(path):
        raise ValueError(f"{path}: name: robot {arm.name!r} is already defined in {robots.registered()[arm.name]}")
    robots.register(arm, path)
    return arm.name


class _OneLineClientErrors(logging.Filter):
    """A tab that sends a malformed websocket message is dropped by viser; say so in one line
    instead of the websockets library's traceback (the server keeps serving everyone else)."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.exc_info and record.getMessage() == "connection handler failed":
            exc = record.exc_info[1]
            record.msg, record.args = "dropped a websocket client after a malformed message (%s: %s)", (
                type(exc).__name__, exc)
            record.exc_info, record.exc_text = None, None
            record.levelno, record.levelname = logging.WARNING, "WARNING"
        return True


def _print_urls(host: str, port: int) -> None:
    """The address to open: on a network bind, every URL students can type (one per interface)."""
    if is_loopback(host):
        print(f"DH classroom running: {url(host, port)}  (Ctrl-C stops)", flush=True)
        return
    urls = student_urls(host, port)
    if not urls:  # bound to every interface of a machine that has no network address yet
        print(f"DH classroom running: {url('127.0.0.1', port)}  (Ctrl-C stops; no network address found "
              "besides loopback: students cannot reach it yet)", flush=True)
        return
    print(f"students open {'any of: ' if len(urls) > 1 else ''}{'  '.join(urls)}\n"
          f"DH classroom running: {urls[0]}  (Ctrl-C stops)", flush=True)  # one write: "running" is the last line


def _open_course(folder: str | None):
    """The course of ``--course`` (or ``$DH_COURSE_DIR``), loaded, or None; its problems are logged."""
    import os  # noqa: PLC0415

    from lessons.course import COURSE_ENV, Course  # noqa: PLC0415

    folder = folder if folder is not None else (os.environ.get(COURSE_ENV) or None)
    if folder is None:
        return None
    course = Course.load(folder)
    cat = course.catalogue
    print(f"course {folder}: {len(cat.robots)} robot(s) ({', '.join(cat.robots) or 'none'}), "
          + (f"{len(cat.problems)} problem(s) (listed above; the rest is in use)" if cat.problems else "no problems")
          + "; watching for changes", flush=True)
    return course


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["export"]:  # python -m app export --robot ur5 --out DIR
        from .export import main as export_main  # noqa: PLC0415

        return export_main(argv[1:])
    if argv[:1] == ["check-lessons"]:  # python -m app check-lessons [PATH]
        from lessons.cli import check_lessons_main  # noqa: PLC0415

        return check_lessons_main(argv[1:])
    if argv[:1] == ["report"]:  # python -m app report --progress DIR [--csv]
        from lessons.overview import report_main  # noqa: PLC0415

        return report_main(argv[1:])
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)
    logging.getLogger("websockets.server").addFilter(_OneLineClientErrors())
    from .server import PortInUse, start  # noqa: PLC0415  (viser is heavy: after --help)

    if not is_loopback(args.host):
        print(f"warning: binding {args.host}: the app is reachable from other machines on the network",
              file=sys.stderr, flush=True)
    course = None
    try:
        from .token import token_from_env  # noqa: PLC0415

        presenter = args.presenter or args.token is not None  # --token implies --presenter
        token = token_from_env(args.token) if presenter else None
        course = _open_course(args.course)
        robot = resolve_robot(args.robot)
        app = start(args.host, args.port, robot, presenter=presenter, course=course, token=token)
    except PortInUse as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        if course is not None:
            course.close()
        return 1
    except (ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        if course is not None:
            course.close()
        return 2
    stop = threading.Event()  # before the URL is printed: a SIGTERM from then on stops cleanly
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    _print_urls(args.host, app.server.get_port())
    if app.token is not None:
        print(f"presenter token: {app.token}", flush=True)

    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    print("stopping…", flush=True)
    app.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
