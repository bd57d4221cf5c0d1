"""Command line: ``python -m app [--host 127.0.0.1] [--port 8080] [--robot ur5] [--presenter]``."""

from __future__ import annotations

import argparse
import sys


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m app", description="Start the DH classroom server (viser) and print its URL.")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1: this machine only)")
    parser.add_argument("--port", type=int, default=8080, help="TCP port (default 8080)")
    parser.add_argument("--robot", default="ur5", help="robot shown first (default ur5)")
    parser.add_argument("--presenter", action="store_true", help="one instructor drives, every other tab follows")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    print("the server is not built yet", file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
