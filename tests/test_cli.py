"""The command line a user types: ``python -m app check-lessons`` and ``python -m app --help``."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app", *args], cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_check_lessons_accepts_the_shipped_lessons():
    result = run("check-lessons")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "no problems" in result.stdout + result.stderr
    assert "Traceback" not in result.stderr


def test_check_lessons_names_file_line_and_field_of_a_broken_lesson(tmp_path):
    good = (ROOT / "lessons" / "content" / "01_dh_ur5.toml").read_text()
    broken = tmp_path / "broken.toml"
    # Step 1's robot becomes one that does not exist: the line of `robot = ...` in step 1.
    broken.write_text(good.replace('robot = "ur5"', 'robot = "ur55"', 1))
    line = next(i for i, text in enumerate(broken.read_text().splitlines(), 1) if 'robot = "ur55"' in text)
    result = run("check-lessons", str(broken))
    assert result.returncode == 1
    out = result.stdout + result.stderr
    assert f"broken.toml:{line}" in out and "robot" in out, out
    assert "Traceback" not in out


def test_help_lists_the_options_and_the_other_commands():
    result = run("--help")
    assert result.returncode == 0
    for word in ("--host", "--port", "--robot", "--presenter", "check-lessons", "export"):
        assert word in result.stdout
