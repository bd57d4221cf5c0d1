"""Module-level functions for ``tests/test_workers.py`` (a worker process imports them by name)."""

from __future__ import annotations

import os
import time


def add(a, b):
    return a + b


def pid() -> int:
    return os.getpid()


def sleep_then_pid(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


def spin_forever() -> None:
    while True:
        pass


def fail(message: str) -> None:
    raise ValueError(message)


def allocate(mb: int) -> int:
    return len(bytearray(mb << 20))


def robot_identity(arm) -> tuple[str, int, int]:
    """The robot's name, its id in the worker and the id of ``robots.load(name)`` there."""
    import robots

    return arm.name, id(arm), id(robots.load(arm.name))


def unpicklable_result():
    return lambda: None


def chatty(x):
    """Prints to stdout (and at the C level) before answering: the reply must still arrive intact."""
    import os
    print("some library talking on stdout", flush=True)
    os.write(1, b"raw bytes on fd 1\n")
    return x * 2
