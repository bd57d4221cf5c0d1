"""Self-study progress (steps seen, exercises solved) per student, kept in JSON files.

One file per student in a data folder (default ``var/progress/`` under the working directory).
A write never loses the previous state: the new content goes to a temporary file in the same
folder, is flushed and fsynced, the current file becomes the ``.bak`` copy and the temporary
file is moved into place with ``os.replace`` (so the file is never missing or half written).  Each file carries a SHA-256 checksum of its
content, so a truncated or edited file is detected on load: the last good state (the ``.bak``)
is used, the bad file is kept as ``.corrupt`` for inspection, and the problem is reported in
:attr:`Progress.problem`; nothing is silently reset.

Student names are free text; file names are derived from them (a slug plus a hash), so no name
can reach outside the data folder.

>>> import tempfile
>>> store = ProgressStore(tempfile.mkdtemp())
>>> p = store.mark_seen("Ada", "01_dh_ur5", 0)
>>> p = store.mark_solved("Ada", "ur5_a3")
>>> ProgressStore(store.folder).load("Ada").solved
frozenset({'ur5_a3'})
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import re
import shutil
import threading
import uuid
from dataclasses import dataclass, field, replace
from pathlib import Path

__all__ = ["Progress", "ProgressStore", "student_filename"]

log = logging.getLogger(__name__)
_VERSION = 1
_MAX_NAME = 200


@dataclass(frozen=True)
class Progress:
    """What one student has done."""

    student: str
    seen: dict[str, tuple[int, ...]] = field(default_factory=dict)
    """Lesson id -> 0-based indices of the steps seen, sorted."""
    solved: frozenset[str] = frozenset()
    """Ids of the exercises answered correctly."""
    problem: str | None = None
    """Set when the stored file was damaged: what happened and which copy was used."""

    def fraction(self, lesson_id: str, n_steps: int) -> float:
        """Share of the lesson's steps seen, 0..1."""
        return len(set(self.seen.get(lesson_id, ())) & set(range(n_steps))) / n_steps if n_steps else 0.0


def student_filename(student: str) -> str:
    """A safe file name for ``student``: letters, digits, '-' and '_' only, plus a hash of the
    exact name (so "Ana B" and "Ana_B" do not share a file).

    >>> student_filename("../../etc/passwd")
    'etc_passwd-3754d6cb.json'
    """
    if not isinstance(student, str) or not student.strip():
        raise ValueError("a student name (or browser id) is needed")
    if len(student) > _MAX_NAME:
        raise ValueError(f"the student name is too long (at most {_MAX_NAME} characters)")
    slug = re.sub(r"[^A-Za-z0-9_-]+", "_", student.strip()).strip("_-.")[:40] or "student"
    digest = hashlib.sha256(student.encode("utf-8")).hexdigest()[:8]
    return f"{slug}-{digest}.json"


def _checksum(payload: dict) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode("utf-8")).hexdigest()


class ProgressStore:
    """Progress files in ``folder`` (created on first write).  Thread-safe within one process."""

    def __init__(self, folder: str | Path = "var/progress"):
        self.folder = Path(folder)
        self._lock = threading.Lock()

    # -- paths -----------------------------------------------------------------------------
    def path(self, student: str) -> Path:
        """The file of ``student`` (always directly inside :attr:`folder`)."""
        p = self.folder / student_filename(student)
        assert p.parent == self.folder
        return p

    # -- reading ---------------------------------------------------------------------------
    def load(self, student: str) -> Progress:
        """The stored progress of ``student`` (empty if none); never raises for a damaged file."""
        with self._lock:
            return self._load(student)

    def _load(self, student: str) -> Progress:
        main = self.path(student)
        bak = main.with_suffix(".json.bak")
        if not main.exists() and not bak.exists():
            return Progress(student)
        state, why = self._read(main, student)
        if state is not None:
            return state
        backup, why_bak = self._read(bak, student)
        corrupt = main.with_suffix(".json.corrupt")
        if main.exists() and not corrupt.exists():
            try:
                corrupt.write_bytes(main.read_bytes())
            except OSError:
                pass
        if backup is not None:
            problem = f"{main.name}: {why}; using the last good copy ({bak.name}); the damaged file is kept as {corrupt.name}"
            log.warning("progress: %s", problem)
            return replace(backup, problem=problem)
        problem = f"{main.name}: {why}; the backup is not usable either ({why_bak}); starting empty, the damaged file is kept as {corrupt.name}"
        log.error("progress: %s", problem)
        return Progress(student, problem=problem)

    def _read(self, path: Path, student: str) -> tuple[Progress | None, str]:
        try:
            raw = path.read_bytes()
        except FileNotFoundError:
            return None, "missing"
        except OSError as exc:
            return None, f"cannot read ({exc.strerror})"
        try:
            doc = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            return None, "not valid JSON (truncated or damaged)"
        if not isinstance(doc, dict) or not isinstance(doc.get("payload"), dict):
            return None, "not a progress file"
        payload = doc["payload"]
        if doc.get("checksum") != _checksum(payload):
            return None, "checksum mismatch (the file was damaged or edited)"
        if payload.get("version") != _VERSION or payload.get("student") != student:
            return None, "belongs to another student or another version"
        seen = payload.get("seen", {})
        solved = payload.get("solved", [])
        if not isinstance(seen, dict) or not isinstance(solved, list):
            return None, "malformed content"
        try:
            seen_t = {str(k): tuple(sorted({int(i) for i in v})) for k, v in seen.items()}
        except (TypeError, ValueError):
            return None, "malformed content"
        return Progress(student, seen_t, frozenset(str(s) for s in solved)), ""

    # -- writing ---------------------------------------------------------------------------
    def save(self, progress: Progress) -> None:
        """Write ``progress`` atomically (temp file + fsync + os.replace, previous file kept as .bak)."""
        with self._lock:
            self._save(progress)

    def _save(self, progress: Progress) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        main = self.path(progress.student)
        bak = main.with_suffix(".json.bak")
        payload = {"version": _VERSION, "student": progress.student,
                   "seen": {k: list(v) for k, v in sorted(progress.seen.items())}, "solved": sorted(progress.solved)}
        data = json.dumps({"payload": payload, "checksum": _checksum(payload)}, indent=1, sort_keys=True).encode("utf-8")
        tmp = main.with_name(f".{main.name}.{uuid.uuid4().hex[:8]}.tmp")
        link = main.with_name(f".{main.name}.{uuid.uuid4().hex[:8]}.bak.tmp")
        try:
            with open(tmp, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            if main.exists() and self._read(main, progress.student)[0] is not None:
                # keep the last good copy as .bak; main itself is never missing
                try:
                    os.link(main, link)
                except OSError:
                    shutil.copyfile(main, link)
                os.replace(link, bak)
            os.replace(tmp, main)
            self._fsync_dir()
        finally:
            for leftover in (tmp, link):
                if leftover.exists():
                    leftover.unlink()

    def _fsync_dir(self) -> None:
        try:
            fd = os.open(self.folder, os.O_RDONLY)
        except OSError:
            return
        try:
            os.fsync(fd)
        except OSError:
            pass
        finally:
            os.close(fd)

    # -- updates ---------------------------------------------------------------------------
    def mark_seen(self, student: str, lesson_id: str, step: int) -> Progress:
        """Record that ``student`` saw step ``step`` (0-based) of ``lesson_id``; returns the new state."""
        with self._lock:
            p = self._load(student)
            steps = tuple(sorted(set(p.seen.get(lesson_id, ())) | {int(step)}))
            if steps == p.seen.get(lesson_id):
                return p
            p = replace(p, seen={**p.seen, lesson_id: steps})
            self._save(p)
            return p

    def mark_solved(self, student: str, exercise_id: str) -> Progress:
        """Record that ``student`` solved ``exercise_id``; returns the new state."""
        with self._lock:
            p = self._load(student)
            if exercise_id in p.solved:
                return p
            p = replace(p, solved=p.solved | {exercise_id})
            self._save(p)
            return p
