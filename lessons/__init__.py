"""Lessons and exercises as data, the answer checker, and self-study progress.

``import lessons`` is light: sympy is imported only when an answer is checked or an exercise's
expected answer is computed.

>>> import lessons
>>> lessons.check_answer(2, "1 + 1").correct
True
"""

from .check import Verdict, check_answer
from .loader import Library, load_exercises, load_lesson, load_lessons, load_library
from .model import Animation, BrokenLesson, DHTable, Exercise, Lesson, LessonFileError, Overlays, Step
from .progress import Progress, ProgressStore

__all__ = [
    "Animation",
    "BrokenLesson",
    "DHTable",
    "Exercise",
    "Lesson",
    "LessonFileError",
    "Library",
    "Overlays",
    "Progress",
    "ProgressStore",
    "Step",
    "Verdict",
    "check_answer",
    "load_exercises",
    "load_lesson",
    "load_lessons",
    "load_library",
]
