"""Fixtures shared by the lesson tests: the built-in library, computed once per test run.

A test module takes them with ``from tests.support.lesson_library import ex, library  # noqa: F401``
(not a tests/conftest.py: with --doctest-modules it would clash with tests/browser/conftest.py)."""

from __future__ import annotations

import pytest

from lessons import load_library


@pytest.fixture(scope="session")
def library():
    """The built-in lessons and exercises with every expected answer computed (``compute=True``)."""
    lib = load_library(compute=True)
    assert lib.errors == ()
    return lib


@pytest.fixture(scope="session")
def ex(library):
    """The library's exercises by id: ``ex["ur5_det_j"].value``."""
    return library.exercises
