"""Self-study progress: survives a restart and a crash mid-write, detects damaged files, keeps
every file inside the data folder whatever the student name."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from lessons.progress import Progress, ProgressStore, student_filename


def test_progress_persists_across_a_restart(tmp_path):
    store = ProgressStore(tmp_path / "var" / "progress")
    store.mark_seen("ada", "01_dh_ur5", 0)
    store.mark_seen("ada", "01_dh_ur5", 2)
    store.mark_solved("ada", "ur5_a3")
    store.mark_seen("bob", "04_dynamics_2r", 1)
    again = ProgressStore(tmp_path / "var" / "progress")  # a new server process would do this
    p = again.load("ada")
    assert p.seen == {"01_dh_ur5": (0, 2)} and p.solved == frozenset({"ur5_a3"}) and p.problem is None
    assert p.fraction("01_dh_ur5", 4) == 0.5
    assert again.load("bob").seen == {"04_dynamics_2r": (1,)}
    assert again.load("nobody") == Progress("nobody")


def test_persists_in_a_real_second_process(tmp_path):
    folder = tmp_path / "p"
    ProgressStore(folder).mark_solved("ada", "x")
    code = textwrap.dedent(f"""
        from lessons.progress import ProgressStore
        print(sorted(ProgressStore({str(folder)!r}).load("ada").solved))
    """)
    root = Path(__file__).resolve().parent.parent
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root,
                         env={**os.environ, "PYTHONPATH": str(root)}, check=True).stdout
    assert out.strip() == "['x']"


class Crash(BaseException):
    """Stands for the process dying (not an Exception: nothing may catch it)."""


def test_crash_before_the_file_is_replaced_keeps_the_old_state(tmp_path, monkeypatch):
    store = ProgressStore(tmp_path)
    store.mark_solved("ada", "first")
    real_fsync = os.fsync

    def dying_fsync(fd):
        raise Crash()

    monkeypatch.setattr(os, "fsync", dying_fsync)
    with pytest.raises(Crash):
        store.mark_solved("ada", "second")
    monkeypatch.setattr(os, "fsync", real_fsync)
    p = ProgressStore(tmp_path).load("ada")
    assert p.solved == frozenset({"first"}) and p.problem is None


def test_crash_between_backup_and_replace_recovers_from_the_backup(tmp_path, monkeypatch):
    store = ProgressStore(tmp_path)
    store.mark_solved("ada", "first")
    store.mark_solved("ada", "second")
    real_replace = os.replace
    calls = []

    def dying_replace(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:  # main -> .bak done, temp -> main not yet
            raise Crash()
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", dying_replace)
    with pytest.raises(Crash):
        store.mark_solved("ada", "third")
    monkeypatch.setattr(os, "replace", real_replace)
    p = ProgressStore(tmp_path).load("ada")
    assert p.solved == frozenset({"first", "second"})


def test_kill_during_many_writes_never_loses_the_file(tmp_path):
    """A real process killed at a random moment while writing: the file is always readable."""
    root = Path(__file__).resolve().parent.parent
    code = textwrap.dedent(f"""
        import sys
        from lessons.progress import ProgressStore
        s = ProgressStore({str(tmp_path)!r})
        s.mark_solved("ada", "e0")
        print("ready", flush=True)
        for i in range(1, 100000):
            s.mark_solved("ada", f"e{{i}}")
    """)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, cwd=root,
                            env={**os.environ, "PYTHONPATH": str(root)})
    assert proc.stdout.readline().strip() == "ready"
    # let it write for a while, then kill it mid-flight
    for _ in range(50):
        if len(ProgressStore(tmp_path).load("ada").solved) > 20:
            break
    proc.kill()
    proc.wait()
    p = ProgressStore(tmp_path).load("ada")
    assert "e0" in p.solved and len(p.solved) >= 1
    n = len(p.solved)
    assert p.solved == frozenset(f"e{i}" for i in range(n))  # a consistent prefix, nothing lost in between


def test_truncated_file_is_detected_and_the_last_good_copy_used(tmp_path):
    store = ProgressStore(tmp_path)
    store.mark_solved("ada", "first")
    store.mark_solved("ada", "second")
    path = store.path("ada")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # torn write
    p = ProgressStore(tmp_path).load("ada")
    assert p.solved == frozenset({"first"})  # the .bak
    assert p.problem and "not valid JSON" in p.problem and ".bak" in p.problem
    assert path.with_suffix(".json.corrupt").read_bytes() == data[: len(data) // 2]  # evidence kept


def test_edited_file_fails_the_checksum(tmp_path):
    store = ProgressStore(tmp_path)
    store.mark_solved("ada", "first")
    store.mark_solved("ada", "second")
    path = store.path("ada")
    doc = json.loads(path.read_text())
    doc["payload"]["solved"].append("cheat")
    path.write_text(json.dumps(doc))
    p = ProgressStore(tmp_path).load("ada")
    assert "cheat" not in p.solved and "checksum" in p.problem


def test_both_copies_damaged_is_reported_not_silently_reset(tmp_path):
    store = ProgressStore(tmp_path)
    store.mark_solved("ada", "first")
    store.mark_solved("ada", "second")
    path = store.path("ada")
    path.write_text("{")
    path.with_suffix(".json.bak").write_text("")
    p = ProgressStore(tmp_path).load("ada")
    assert p.solved == frozenset() and p.problem and "backup is not usable" in p.problem
    # the next save does not destroy the evidence
    store.mark_solved("ada", "third")
    assert path.with_suffix(".json.corrupt").read_text() == "{"


@pytest.mark.parametrize("name", ["../../etc/passwd", "/etc/passwd", "..", ".", "a/b\\c", "C:\\x", "CON", "x\x00y",
                                  "José Müller", "名前", " spaced  name ", "-rf", ".hidden"])
def test_names_never_leave_the_data_folder(tmp_path, name):
    folder = tmp_path / "data"
    store = ProgressStore(folder)
    store.mark_solved(name, "e")
    assert store.path(name).parent == folder
    assert {p.parent for p in tmp_path.rglob("*") if p.is_file()} == {folder}
    assert ProgressStore(folder).load(name).solved == frozenset({"e"})
    assert "/" not in student_filename(name) and "\\" not in student_filename(name) and "\x00" not in student_filename(name)


def test_similar_names_do_not_share_a_file():
    assert student_filename("Ana B") != student_filename("Ana_B")


@pytest.mark.parametrize("bad", ["", "   ", "x" * 1000, None])
def test_bad_names_are_refused(tmp_path, bad):
    with pytest.raises(ValueError):
        ProgressStore(tmp_path).mark_solved(bad, "e")
