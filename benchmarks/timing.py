"""The one timing helper of the benchmarks: best-of-N mean time per call.

On a shared 2-core machine the least disturbed batch is the closest to the true cost, so every
benchmark takes the minimum over a few batches, never a mean over everything.

>>> best_per_call(lambda: None, calls=10, repeats=2) < 1e-3
True
"""

from __future__ import annotations

import time
from typing import Callable


def best_per_call(fn: Callable[[], object], *, calls: int = 200, repeats: int = 5,
                  clock: Callable[[], float] = time.perf_counter, warm: bool = True) -> float:
    """Seconds per call of ``fn()``: the best of ``repeats`` batches of ``calls`` calls, timed with
    ``clock`` (``time.process_time`` for CPU time).  ``warm``: one untimed call first."""
    if warm:
        fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = clock()
        for _ in range(calls):
            fn()
        best = min(best, (clock() - t0) / calls)
    return best


def per_call_us(fn: Callable[[], object], *, calls: int = 2000, repeats: int = 7) -> float:
    """:func:`best_per_call` in microseconds (wall clock)."""
    return best_per_call(fn, calls=calls, repeats=repeats) * 1e6
