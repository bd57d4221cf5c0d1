"""Lessons and exercises as data, and the answer checker.

``import lessons`` is light: sympy is imported only when an answer is checked or an exercise's
expected answer is computed.

>>> import lessons
>>> lessons.check_answer(2, "1 + 1").correct
True
"""

from .check import Verdict, check_answer

__all__ = ["Verdict", "check_answer"]
