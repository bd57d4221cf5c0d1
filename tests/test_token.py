"""The presenter token (app/token.py): unambiguous, long enough, compared in constant time, and
rate limited per tab and overall.  The clock is injected: no sleeping, no timed assertions."""

from __future__ import annotations

import logging
import sys

import pytest

from app.token import ALPHABET, PresenterGate, new_token, token_from_env, validate_token

TOKEN = "K7XMP3RQ9T"


class Clock:
    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock() -> Clock:
    return Clock()


def test_the_module_does_not_import_viser():
    import subprocess

    code = "import sys, app.token; print('viser' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "False"


def test_generated_tokens_are_long_random_and_unambiguous():
    tokens = {new_token() for _ in range(200)}
    assert len(tokens) == 200
    for t in tokens:
        assert len(t) >= 8 and set(t) <= set(ALPHABET)
        assert not set(t) & set("0O1lI")
    assert not set(ALPHABET) & set("0O1lI")
    # every symbol is used (not a hex token): 200 x 10 draws from 31 symbols
    assert set("".join(tokens)) == set(ALPHABET)
    with pytest.raises(ValueError):
        new_token(6)


def test_a_chosen_token_is_validated(monkeypatch):
    assert validate_token(" my-class-token ") == "my-class-token"
    for bad in ("short", "has a space", "x" * 129, "tab\there1"):
        with pytest.raises(ValueError):
            validate_token(bad)
    monkeypatch.setenv("DH_PRESENTER_TOKEN", "from-the-env")
    assert token_from_env(None) == "from-the-env"
    assert token_from_env("from-the-flag") == "from-the-flag"
    monkeypatch.delenv("DH_PRESENTER_TOKEN")
    assert token_from_env(None) is None


def test_the_right_token_is_accepted_and_wrong_ones_are_not(clock):
    gate = PresenterGate(TOKEN, clock=clock)
    r = gate.check("a", "K7XMP3RQ9X")
    assert not r.accepted and not r.refused and "Wrong" in r.message and TOKEN not in r.message
    assert gate.check("a", f"  {TOKEN.lower()} ").accepted  # generated alphabet: case and spaces ignored
    custom = PresenterGate("Class-2026-dh", clock=clock)
    assert custom.check("a", "Class-2026-dh").accepted
    assert not custom.check("b", "class-2026-DH").accepted  # a chosen token is compared exactly
    assert not gate.matches(TOKEN[:-1]) and not gate.matches(TOKEN + "2") and not gate.matches("")


def test_after_five_wrong_tries_a_growing_delay_and_early_tries_are_not_evaluated(clock):
    gate = PresenterGate(TOKEN, clock=clock)
    evaluated = []
    real = gate.matches
    gate.matches = lambda text: evaluated.append(text) or real(text)  # count evaluations
    for k in range(5):
        r = gate.check("tab", f"WRONG{k}xyz")
        assert not r.refused
    assert r.retry_after_s == pytest.approx(1.0)  # the 5th wrong try starts the delay
    # too early: the right token is refused without being evaluated
    before = len(evaluated)
    r = gate.check("tab", TOKEN)
    assert r.refused and not r.accepted and r.retry_after_s == pytest.approx(1.0)
    assert len(evaluated) == before and "wait 1 s" in r.message
    # delays double: 1, 2, 4, 8 s after the 5th, 6th, 7th, 8th wrong try
    expected = [2.0, 4.0, 8.0]
    for delay in expected:
        clock.now += gate.retry_after("tab")
        r = gate.check("tab", "WRONGAGAIN")
        assert not r.refused and r.retry_after_s == pytest.approx(delay)
    clock.now += 7.9
    assert gate.check("tab", TOKEN).refused
    clock.now += 0.1
    assert gate.check("tab", TOKEN).refused  # the early try started the 8 s wait again
    clock.now += 8.0
    assert gate.check("tab", TOKEN).accepted
    assert gate.retry_after("tab") == 0  # the right token resets the tab's count


def test_twenty_wrong_guesses_in_a_second_do_not_get_a_21st_checked(clock):
    gate = PresenterGate(TOKEN, clock=clock)
    results = []
    for k in range(20):
        clock.now += 0.05
        results.append(gate.check("tab", f"GUESS{k:03d}xx"))
    assert sum(not r.refused for r in results) == 5  # only the first five were evaluated
    clock.now += 0.01
    r = gate.check("tab", TOKEN)
    assert r.refused and not r.accepted


def test_a_tab_that_keeps_guessing_faster_than_its_delay_is_never_checked(clock):
    gate = PresenterGate(TOKEN, clock=clock)
    evaluated = []
    real = gate.matches
    gate.matches = lambda text: evaluated.append(text) or real(text)
    for k in range(5):
        gate.check("tab", f"WRONG{k}xyz")
    for gap in (0.9, 0.99, 0.5, 0.9, 0.9, 0.9):  # never a full second of quiet: more than the 1 s in all
        clock.now += gap
        assert gate.check("tab", "WRONGAGAIN").refused
    clock.now += 0.9
    assert gate.check("tab", TOKEN).refused and len(evaluated) == 5
    clock.now += 1.0  # quiet for the delay: checked
    assert gate.check("tab", TOKEN).accepted
    # other tabs are not held up by one tab's guessing
    assert not gate.check("other", "WRONGWRONG").refused


def test_the_overall_limit_catches_many_tabs(clock):
    gate = PresenterGate(TOKEN, clock=clock)
    # 20 tabs, 1 wrong try each (no tab reaches its own limit): the overall limit starts
    for k in range(20):
        assert not gate.check(f"tab{k}", "WRONGWRONG").refused
    fresh = gate.check("new-tab", TOKEN)
    assert fresh.refused and not fresh.accepted  # everyone waits now, the presenter too
    clock.now += fresh.retry_after_s
    assert gate.check("new-tab", TOKEN).accepted


def test_wrong_tries_are_forgotten_after_a_quiet_while(clock):
    gate = PresenterGate(TOKEN, clock=clock, forget_after_s=600)
    for _ in range(8):
        clock.now += gate.retry_after("t")
        gate.check("t", "WRONGWRONG")
    assert gate.retry_after("t") > 0
    clock.now += 600
    assert gate.retry_after("t") == 0
    r = gate.check("t", "WRONGWRONG")
    assert r.retry_after_s == 0  # counting starts again


def test_the_delay_is_capped(clock):
    gate = PresenterGate(TOKEN, clock=clock, max_delay_s=60)
    for _ in range(30):
        clock.now += gate.retry_after("t")
        r = gate.check("t", "WRONGWRONG")
    assert r.retry_after_s == 60


def test_guessing_is_logged_in_the_terminal(clock, caplog):
    gate = PresenterGate(TOKEN, clock=clock)
    with caplog.at_level(logging.WARNING, logger="app.token"):
        for _ in range(4):
            gate.check("tab7", "WRONGWRONG")
        assert not caplog.records  # a few typos are not an alarm
        gate.check("tab7", "WRONGWRONG")
        gate.check("tab7", "WRONGWRONG")  # too early
    text = caplog.text
    assert "5 wrong tries from tab tab7" in text and "not checked" in text
    assert TOKEN not in text and "WRONGWRONG" not in text  # neither the token nor the guesses are logged


def test_thread_safe_counting(clock):
    import threading

    gate = PresenterGate(TOKEN, clock=clock, free_tries=1000, overall_free_tries=1000)
    barrier = threading.Barrier(8)

    def worker(k):
        barrier.wait()
        for _ in range(50):
            gate.check(f"t{k}", "WRONGWRONG")

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    # 400 wrong tries in all: one more reaches the overall limit of 1000 only after 600 more
    for _ in range(599):
        assert not gate.check("x", "WRONGWRONG").refused
    assert gate.check("x", "WRONGWRONG").retry_after_s > 0
