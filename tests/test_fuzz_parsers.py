"""Fuzzing the parsers that read files, by mutating the real files (hypothesis).

What the other fuzz tests already cover (not repeated): random text into ``robots.expr.parse``
(``tests/test_expr.py``), random *field values* in robot tables (``tests/test_registry.py``),
random text into ``lessons.check_answer`` (``tests/test_check_answer.py``).

Here: whole-file mutations (lines deleted, duplicated, swapped, values replaced, truncation, stray
bytes) of the shipped robot, lesson and exercise files, plus random LaTeX into the LaTeX reader
and random bytes into a progress file.  The property each time: the loader either accepts the
file or raises its own typed error naming the file -- never another exception, never a hang.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robots
from lessons import loader
from lessons.latex import to_plain
from lessons.model import LessonFileError
from lessons.progress import ProgressStore, student_filename
from robots.expr import FormulaError

REPO = Path(__file__).resolve().parents[1]
ROBOT_FILES = sorted((REPO / "robots" / "data").glob("*.toml"))
LESSON_FILES = sorted(loader.CONTENT_DIR.glob("*.toml"))
EXERCISE_FILES = sorted(loader.EXERCISE_DIR.glob("*.toml"))

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                            HealthCheck.too_slow])

toml_values = st.one_of(
    st.integers(-10**6, 10**6).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),  # inf / nan are TOML literals too
    st.text(max_size=12).map(json.dumps),
    st.sampled_from(['""', "[]", "{}", "[1, 2]", '["a"]', "true", "false", '{ x = 1 }', "[[1, 2], [3]]",
                     '"q1 +"', '"pi/2"', '"__import__(\'os\')"', "-0.0", "1e308", '"\\u0000"']),
)


@st.composite
def mutated(draw, text: str) -> str:
    """``text`` with 1-3 random line-level mutations."""
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 3))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["delete", "duplicate", "swap", "value", "truncate", "bytes", "header"]))
        if action == "delete":
            del lines[i]
        elif action == "duplicate":
            lines.insert(i, lines[i])
        elif action == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif action == "value" and "=" in lines[i]:
            key = lines[i].split("=", 1)[0]
            lines[i] = f"{key}= {draw(toml_values)}"
        elif action == "truncate":
            cut = draw(st.integers(0, len(lines[i])))
            lines = lines[:i] + [lines[i][:cut]]
        elif action == "bytes":
            lines.insert(i, draw(st.text(max_size=20)))
        elif action == "header":
            lines.insert(i, draw(st.sampled_from(["[[dh]]", "[[step]]", "[[exercise]]", "[visual]", "[[links]]",
                                                  "[step.overlays]", "[[table]]", "[x]"])))
    return "\n".join(lines) + "\n"


def _original(files: list[Path]):
    return st.sampled_from(files).map(lambda p: (p, p.read_text(encoding="utf-8")))


@pytest.mark.parametrize("path", ROBOT_FILES, ids=lambda p: p.name)
def test_mutated_robot_files_raise_only_robot_file_error(tmp_path_factory, path):
    text = path.read_text(encoding="utf-8")
    folder = tmp_path_factory.mktemp("robot")
    target = folder / path.name

    @SETTINGS
    @given(mutated(text))
    def check(new_text):
        target.write_text(new_text, encoding="utf-8")
        try:
            arm = robots.load_file(target)
        except robots.RobotFileError as exc:
            assert target.name in str(exc)
        else:  # accepted: it must be a usable robot
            q = [0.0] * arm.n
            assert robots.fk(arm, q).shape == (len(arm.dh) + 1, 4, 4)

    check()


@pytest.mark.parametrize("path", LESSON_FILES, ids=lambda p: p.name)
def test_mutated_lesson_files_raise_only_lesson_file_error(tmp_path_factory, path):
    """``load_lesson`` itself (``load_lessons`` would hide a crash behind a BrokenLesson)."""
    text = path.read_text(encoding="utf-8")
    library = loader.load_library()
    target = tmp_path_factory.mktemp("lesson") / path.name

    @SETTINGS
    @given(mutated(text))
    def check(new_text):
        target.write_text(new_text, encoding="utf-8")
        try:
            lesson = loader.load_lesson(target, library)
        except LessonFileError as exc:
            assert target.name in str(exc) and exc.field
        else:
            assert lesson.title and lesson.steps

    check()


@pytest.mark.parametrize("path", EXERCISE_FILES, ids=lambda p: p.name)
def test_mutated_exercise_files_report_errors_not_exceptions(tmp_path_factory, path):
    text = path.read_text(encoding="utf-8")
    folder = tmp_path_factory.mktemp("exercises")
    target = folder / path.name

    @SETTINGS
    @given(mutated(text))
    def check(new_text):
        target.write_text(new_text, encoding="utf-8")
        library = loader.load_library(folder)
        for error in library.errors:
            assert isinstance(error, LessonFileError) and target.name in str(error)

    check()


latex_tokens = st.sampled_from([
    "\\frac", "\\sqrt", "\\sin", "\\cos", "\\theta", "\\alpha", "\\dot", "\\ddot", "\\left(", "\\right)",
    "\\begin{bmatrix}", "\\end{bmatrix}", "\\begin{pmatrix}", "\\end{pmatrix}", "&", "\\\\", "{", "}", "^", "_",
    "q_1", "q_{2}", "1", "2.5", "+", "-", "\\cdot", "\\times", "(", ")", "[", "]", "\\pi", " ", "\\input", "\\def",
    "\\mathrm{d}", "\\,", "\\!", "x", "\\operatorname{atan2}", "\\%", "\\\\\\\\",
])


@settings(max_examples=300, deadline=None)
@given(st.lists(latex_tokens, max_size=40).map("".join))
def test_latex_reader_raises_only_formula_error(text):
    try:
        plain = to_plain(text, frozenset({"q1", "q2", "theta", "alpha"}))
    except FormulaError:
        return
    assert isinstance(plain, str)
    try:  # whatever it produced is for the safe parser, which must refuse or accept cleanly
        robots.expr.parse(plain, None, allow_matrix=True)
    except FormulaError:
        pass


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(raw=st.one_of(st.binary(max_size=300), st.text(max_size=300).map(str.encode),
                     st.dictionaries(st.text(max_size=8), st.recursive(
                         st.none() | st.booleans() | st.integers() | st.text(max_size=8),
                         lambda kids: st.lists(kids, max_size=3) | st.dictionaries(st.text(max_size=5), kids, max_size=3),
                         max_leaves=10), max_size=4).map(lambda d: json.dumps(d).encode())))
def test_any_progress_file_content_loads_without_raising_and_is_reported(tmp_path, raw):
    store = ProgressStore(tmp_path)
    path = tmp_path / student_filename("Ada")
    path.write_bytes(raw)
    state = store.load("Ada")
    assert state.student == "Ada"
    assert state.problem is not None  # random content never passes the checksum: reported, not silent
    assert not state.solved and not state.seen
