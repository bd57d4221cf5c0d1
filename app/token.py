"""The presenter token and the rate limit on guessing it (pure: no viser, no threads of its own).

* :func:`new_token` makes a random token of 10 characters from an alphabet without look-alikes
  (no 0/O, 1/l/I): ``"K7XMP3RQ9T"``, about 50 bits.  The instructor may set one instead with
  ``--token`` or ``$DH_PRESENTER_TOKEN`` (:func:`validate_token`: at least 8 characters).
* :class:`PresenterGate` checks what a tab typed: constant-time comparison, and a rate limit per
  tab **and** overall.  After ``free_tries`` (5) wrong tries a tab must wait a delay that doubles
  with every further wrong try (1 s, 2 s, 4 s ... capped at 60 s); many tabs guessing together
  hit the overall limit (after 20 wrong tries in all, the same growing delay for everyone).  A
  check attempted before its delay is over is **refused without being evaluated**, and it starts
  the tab's delay again: a tab is checked only after it kept quiet for the delay, so a script
  gains nothing by trying faster, and twenty guesses in a second never get a 21st checked however
  the twenty were spaced (the overall delay does not restart, so nobody can lock the presenter out
  by guessing).  Guessing is logged as a warning in the terminal.

The clock is injected (``clock=time.monotonic`` by default), so tests need no sleeping:

>>> now = [0.0]
>>> gate = PresenterGate("K7XMP3RQ9T", clock=lambda: now[0])
>>> [gate.check("tab1", "WRONG").refused for _ in range(6)]
[False, False, False, False, False, True]
>>> r = gate.check("tab1", "K7XMP3RQ9T")          # too early: not even evaluated
>>> r.accepted, r.refused, r.retry_after_s
(False, True, 1.0)
>>> now[0] = 1.0
>>> gate.check("tab1", "k7xmp3rq9t").accepted     # generated tokens are case-insensitive
True
"""

from __future__ import annotations

import hashlib
import hmac
import logging
import math
import os
import secrets
import threading
import time
from dataclasses import dataclass
from typing import Callable, Hashable

__all__ = ["ALPHABET", "TOKEN_ENV", "Attempt", "PresenterGate", "new_token", "validate_token"]

log = logging.getLogger("app.token")

ALPHABET = "23456789ABCDEFGHJKMNPQRSTUVWXYZ"
"""Characters of a generated token: digits and capitals without 0/O, 1/I/L (31 symbols)."""
TOKEN_ENV = "DH_PRESENTER_TOKEN"
"""Environment variable that sets the presenter token (``--token`` wins over it)."""
DEFAULT_LENGTH = 10
MIN_LENGTH = 8
MAX_LENGTH = 128


def new_token(length: int = DEFAULT_LENGTH) -> str:
    """A random token of ``length`` (>= 8) characters from :data:`ALPHABET` (``secrets``).

    >>> t = new_token()
    >>> len(t), set(t) <= set(ALPHABET), not set(t) & set("0O1lI")
    (10, True, True)
    """
    if length < MIN_LENGTH:
        raise ValueError(f"a presenter token has at least {MIN_LENGTH} characters")
    return "".join(secrets.choice(ALPHABET) for _ in range(length))


def validate_token(text: str) -> str:
    """The token an instructor chose (``--token``), stripped; ``ValueError`` if it is too short,
    too long or has spaces or control characters.

    >>> validate_token("  class-2026-dh ")
    'class-2026-dh'
    >>> validate_token("abc")
    Traceback (most recent call last):
    ...
    ValueError: the presenter token must have at least 8 characters (got 3)
    """
    token = text.strip()
    if len(token) < MIN_LENGTH:
        raise ValueError(f"the presenter token must have at least {MIN_LENGTH} characters (got {len(token)})")
    if len(token) > MAX_LENGTH:
        raise ValueError(f"the presenter token must have at most {MAX_LENGTH} characters")
    if any(ch.isspace() or not ch.isprintable() for ch in token):
        raise ValueError("the presenter token must not contain spaces or control characters")
    return token


def token_from_env(value: str | None = None) -> str | None:
    """``value`` (the ``--token`` flag) if given, else ``$DH_PRESENTER_TOKEN`` if set, validated;
    None when neither is set (then a new token is made)."""
    chosen = value if value is not None else os.environ.get(TOKEN_ENV) or None
    return validate_token(chosen) if chosen is not None else None


@dataclass(frozen=True)
class Attempt:
    """The outcome of one :meth:`PresenterGate.check`."""

    accepted: bool
    """The text was the token: this tab is now the presenter (clear the field)."""
    refused: bool
    """Too early after wrong tries: the text was **not** evaluated."""
    retry_after_s: float
    """Seconds until this tab's next try is evaluated (0: at once)."""
    message: str
    """What to tell the person at the tab (never contains the token)."""


class PresenterGate:
    """Checks typed tokens with a per-tab and an overall rate limit (thread-safe).

    ``tab`` is any hashable id of a browser tab (viser's client id).  Counts of wrong tries are
    forgotten ``forget_after_s`` (10 min) after a tab's last wrong try; the right token resets the
    tab's count (not the overall one: someone else may be guessing).
    """

    def __init__(self, token: str, *, clock: Callable[[], float] = time.monotonic, free_tries: int = 5,
                 overall_free_tries: int = 20, base_delay_s: float = 1.0, max_delay_s: float = 60.0,
                 forget_after_s: float = 600.0):
        token = validate_token(token)
        self._fold = set(token) <= set(ALPHABET)
        """A token of the generated alphabet is compared without case (typed "k7xm..." works)."""
        self._digest = hashlib.sha256(token.encode("utf-8")).digest()
        self._clock = clock
        self.free_tries, self.overall_free_tries = free_tries, overall_free_tries
        self.base_delay_s, self.max_delay_s, self.forget_after_s = base_delay_s, max_delay_s, forget_after_s
        self._lock = threading.Lock()
        self._tabs: dict[Hashable, tuple[int, float]] = {}
        """tab -> (wrong tries, time of the last wrong try)."""
        self._overall: tuple[int, float] = (0, -math.inf)
        self._refused_logged: dict[Hashable, float] = {}

    # ------------------------------------------------------------------ public
    def matches(self, text: str) -> bool:
        """Constant-time comparison of ``text`` with the token (no rate limit: for tests and tools)."""
        guess = text.strip() if isinstance(text, str) else ""
        if self._fold:
            guess = guess.upper()
        return hmac.compare_digest(hashlib.sha256(guess.encode("utf-8", "replace")).digest(), self._digest)

    def retry_after(self, tab: Hashable) -> float:
        """Seconds until ``tab``'s next try is evaluated (0: now)."""
        with self._lock:
            return self._wait(tab, self._clock())

    def check(self, tab: Hashable, text: str) -> Attempt:
        """Evaluate ``text`` typed in ``tab`` unless it is too early after wrong tries."""
        with self._lock:
            now = self._clock()
            wait = self._wait(tab, now)
            if wait > 0:
                count, _last = self._tab_state(tab, now)
                if count:  # guessing on while refused: the tab's wait starts again from this try
                    self._tabs[tab] = (count, now)
                last = self._refused_logged.get(tab)
                if last is None or now - last >= 1.0:
                    self._refused_logged[tab] = now
                    log.warning("presenter token: a try from tab %s came %.1f s too early and was not checked "
                                "(someone is guessing?)", tab, wait)
                return Attempt(False, True, round(wait, 3),
                               f"Too many wrong tokens: wait {math.ceil(wait)} s before the next try.")
            if self.matches(text):
                self._tabs.pop(tab, None)
                self._refused_logged.pop(tab, None)
                return Attempt(True, False, 0.0, "You are the presenter.")
            count, _last = self._tab_state(tab, now)
            self._tabs[tab] = (count + 1, now)
            overall = self._overall_state(now)[0] + 1
            self._overall = (overall, now)
            wait = self._wait(tab, now)
            if count + 1 >= self.free_tries or overall >= self.overall_free_tries:
                log.warning("presenter token: %d wrong tries from tab %s (%d in all); next try in %.0f s",
                            count + 1, tab, overall, wait)
            text_wait = f" Wait {math.ceil(wait)} s before the next try." if wait > 0 else ""
            return Attempt(False, False, round(wait, 3), f"Wrong presenter token: nothing changed.{text_wait}")

    def forget(self, tab: Hashable) -> None:
        """Drop ``tab``'s own count (memory only: the overall limit still remembers its tries)."""
        with self._lock:
            self._tabs.pop(tab, None)
            self._refused_logged.pop(tab, None)

    # ------------------------------------------------------------------ internals (hold the lock)
    def _delay(self, wrong: int, free: int) -> float:
        """Delay after ``wrong`` wrong tries when ``free`` are free: 0, then base, 2 base, 4 base ..."""
        if wrong < free:
            return 0.0
        return min(self.max_delay_s, self.base_delay_s * 2.0 ** min(wrong - free, 60))

    def _tab_state(self, tab: Hashable, now: float) -> tuple[int, float]:
        count, last = self._tabs.get(tab, (0, -math.inf))
        if now - last >= self.forget_after_s:
            self._tabs.pop(tab, None)
            return 0, -math.inf
        return count, last

    def _overall_state(self, now: float) -> tuple[int, float]:
        count, last = self._overall
        if now - last >= self.forget_after_s:
            self._overall = (0, -math.inf)
            return 0, -math.inf
        return count, last

    def _wait(self, tab: Hashable, now: float) -> float:
        count, last = self._tab_state(tab, now)
        overall, overall_last = self._overall_state(now)
        tab_wait = last + self._delay(count, self.free_tries) - now if count else 0.0
        all_wait = overall_last + self._delay(overall, self.overall_free_tries) - now if overall else 0.0
        return max(0.0, tab_wait, all_wait)
