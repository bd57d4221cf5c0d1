"""The checker is used by many browser tabs at once (one thread per check): a verdict must not
depend on what other threads do meanwhile.  mpmath's precision is process-global state that
``mpmath.workdps`` and sympy's ``nsimplify`` change and restore, so a 50-digit comparison that read
the global setting could run at 15 digits while another check was inside its own block (seen: a
right answer graded wrong about once in 200 checks, with 60 tabs answering together)."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import mpmath
import sympy as sp

from lessons import check_answer

q1, q2, a1, a2 = sp.symbols("q1 q2 a1 a2", real=True)
EXPECTED = a1 * a2 * sp.sin(q2) + a1 * sp.cos(q1) ** 2 * sp.sin(q1 + q2)


def test_a_right_answer_is_right_while_other_threads_change_mpmaths_precision():
    stop = threading.Event()

    def meddler():  # what sympy.nsimplify and mpmath.workdps do, as fast as possible
        while not stop.is_set():
            mpmath.mp.dps = 5
            mpmath.mp.dps = 15

    answers = ["a1 a2 sin(q2) + a1 cos(q1)^2 sin(q1 + q2)", "-a1 a2 sin(q2) + a1 cos(q1)^2 sin(q1 + q2)"] * 60
    t = threading.Thread(target=meddler, daemon=True)
    t.start()
    try:
        with ThreadPoolExecutor(16) as pool:
            verdicts = list(pool.map(lambda text: check_answer(EXPECTED, text), answers))
    finally:
        stop.set()
        t.join()
    right = [v.correct for text, v in zip(answers, verdicts) if not text.startswith("-")]
    wrong = [(v.correct, v.cause) for text, v in zip(answers, verdicts) if text.startswith("-")]
    assert all(right), f"{right.count(False)} of {len(right)} right answers graded wrong"
    assert set(wrong) == {(False, "wrong sign")}, set(wrong)
    mpmath.mp.dps = 15
