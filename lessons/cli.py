"""``python -m lessons check [PATH]`` / ``python -m app check-lessons [PATH]``: validate lesson files.

Checks every lesson in ``content/`` and every exercise and DH table in ``exercises/`` (or the
files under PATH: a folder holding ``content/`` and ``exercises/``, a folder of ``.toml`` files,
or one file), computes every expected answer from the robot models, and prints each problem as
``file:line: field: message``.  Exit code 1 if there is any problem.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

__all__ = ["check_lessons_main", "main"]


def _split(path: Path | None) -> tuple[list[Path], list[Path]]:
    """(lesson paths, exercise paths) to check."""
    from .loader import CONTENT_DIR, EXERCISE_DIR

    if path is None:
        return [CONTENT_DIR], [EXERCISE_DIR]
    if path.is_dir() and ((path / "content").is_dir() or (path / "exercises").is_dir()):
        return ([path / "content"] if (path / "content").is_dir() else []), \
               ([path / "exercises"] if (path / "exercises").is_dir() else [])
    files = sorted(path.glob("*.toml")) if path.is_dir() else [path]
    lessons, exercises = [], []
    for f in files:
        try:
            data = tomllib.loads(f.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            lessons.append(f)  # the lesson loader reports the problem with its line
            continue
        (exercises if ("exercise" in data or "table" in data) and "step" not in data else lessons).append(f)
    return lessons, exercises


def check_lessons_main(argv: list[str]) -> int:
    """Validate lesson and exercise files; print ``file:line: field: message`` per problem."""
    from .loader import Library, load_library, load_lessons

    parser = argparse.ArgumentParser(prog="check-lessons", description=__doc__.splitlines()[0])
    parser.add_argument("path", nargs="?", type=Path, help="folder or file (default: the built-in lessons)")
    args = parser.parse_args(argv)
    if args.path is not None and not args.path.exists():
        print(f"{args.path}: file: does not exist", file=sys.stderr)
        return 1
    lesson_paths, exercise_paths = _split(args.path)
    problems: list[str] = []
    builtin = load_library(compute=True)
    exercises, tables = dict(builtin.exercises), dict(builtin.tables)
    if args.path is None:
        problems += [str(e) for e in builtin.errors]
    for p in exercise_paths:
        lib = load_library(p, compute=True)
        problems += [str(e) for e in lib.errors]
        exercises.update(lib.exercises)
        tables.update(lib.tables)
    library = Library(exercises, tables, ())
    n_lessons = 0
    for p in lesson_paths:
        for lesson in load_lessons(p, library):
            n_lessons += 1
            if lesson.broken:
                problems.append(str(lesson.error))
    for line in problems:
        print(line)
    n_ex = len(exercises)
    print(f"{n_lessons} lesson(s), {n_ex} exercise(s), {len(tables)} table(s): "
          + (f"{len(problems)} problem(s)" if problems else "no problems"), file=sys.stderr)
    return 1 if problems else 0


def main(argv: list[str] | None = None) -> int:
    """``python -m lessons check [PATH]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] != "check":
        print("usage: python -m lessons check [PATH]", file=sys.stderr)
        return 2
    return check_lessons_main(argv[1:])
