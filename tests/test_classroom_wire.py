"""The classroom with 60 raw websocket clients (no browsers; loopback only, bounded waits).

* The presenter token's rate limit: 60 tabs guess at once; only the first ~20 guesses are
  evaluated (the overall limit), the rest are refused unchecked, the terminal says someone is
  guessing, and even the right token typed at once is refused until the delay is over.
* The class overview: the presenter asks an exercise, 60 named students answer (right, wrong
  sign, mm vs m); the presenter's overview counts them (tried / right / diagnosed mistakes), the
  same numbers as ``python -m app report --progress DIR --csv`` computes from the saved files,
  and no student's tab ever receives the overview.

The expected det J of the course SCARA (rows v_x, v_y, v_z, w_z) is a hand derivation:
J = [[-a1 s1 - a2 s12, -a2 s12, 0, 0], [a1 c1 + a2 c12, a2 c12, 0, 0], [0, 0, -1, 0], [1, 1, 0, -1]]
is block triangular, det = (a1 a2 s2) * ((-1)(-1)) = a1 a2 sin q2.
"""

from __future__ import annotations

import asyncio
import contextlib
import csv
import io
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.support import wire_load
from tests.support.app_process import REPO, running_app

COURSE = Path(__file__).parent / "data" / "course"
CLASS = 60


def html_texts(client) -> list[str]:
    """The content of every live HTML element of a tab."""
    return [m["props"].get("content", "") for m in client.gui.values() if m["type"] == "GuiHtmlMessage"]


def status(client) -> str:
    return " ".join(t for t in html_texts(client) if "presenter" in t.lower() or "token" in t.lower())


def said(client, text: str, start: int = 0) -> bool:
    """Whether any HTML content sent to the tab (since message ``start``) contained ``text`` (the
    status line is shared with background jobs, so a message may since have been replaced)."""
    for m in client.messages[start:]:
        content = m.get("updates", {}).get("content") if m.get("type") == "GuiUpdateMessage" \
            else m.get("props", {}).get("content")
        if isinstance(content, str) and text in content:
            return True
    return False


def built(client) -> bool:
    """The tab's last view (the simulation's Play button) has arrived: every view is built."""
    return any(m["props"].get("label") == "Play" for m in client.gui.values())


async def until(condition, *, timeout: float = 90.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not met within {timeout} s")
        await asyncio.sleep(0.05)


def test_sixty_tabs_guessing_get_about_twenty_guesses_checked_and_the_terminal_warns():
    with running_app(presenter=True, robot="planar2r") as app:
        async def scenario():
            async with contextlib.AsyncExitStack() as stack:
                clients = await wire_load.connect_many(stack, app.url, CLASS, sliders=2)
                await until(lambda: all(built(c) for c in clients), what="tabs built")
                # every follower's own controls are off (not only the sliders)
                await until(lambda: all(c.gui[c.uuid_of("Home")]["props"].get("disabled") for c in clients),
                            what="followers' Home buttons off")
                start = [len(c.messages) for c in clients]
                token_uuids = [c.uuid_of("Presenter token") for c in clients]
                # every tab guesses once, all together (a burst far inside one second per tab)
                await asyncio.gather(*(c.set_value(u, f"GUESS{i:03d}XYZ") for i, (c, u)
                                       in enumerate(zip(clients, token_uuids))))
                answered = lambda c, k: said(c, "Wrong presenter token", k) or said(c, "Too many wrong", k)  # noqa: E731
                await until(lambda: all(answered(c, k) for c, k in zip(clients, start)), what="every guess answered")
                checked = sum(said(c, "Wrong presenter token", k) for c, k in zip(clients, start))
                refused = sum(said(c, "Too many wrong", k) for c, k in zip(clients, start))
                assert checked + refused == CLASS
                assert 20 <= checked <= 26, (checked, refused)  # 20 free in all, then a doubling delay
                assert refused >= CLASS - 26
                # the right token, typed at once, is refused without being checked (by a tab whose guess
                # was checked: a tab refused already shows the same "Too many wrong" line, and a line
                # set to the same text is not sent again)
                i = next(i for i, (c, k) in enumerate(zip(clients, start)) if said(c, "Wrong presenter token", k))
                first = clients[i]
                before = len(first.messages)
                await first.set_value(token_uuids[i], app.token)
                await first.wait_for(lambda m: m.get("type") == "GuiUpdateMessage"
                                     and "Too many wrong" in str(m.get("updates", {}).get("content", "")),
                                     start=before, timeout=30)
                slider = wire_load.slider_by_prefix(first, "q1 ")
                assert first.gui[slider]["props"]["disabled"] is True  # still a follower
                # once the delay is over the right token is accepted (refused tries do not count)
                deadline = time.monotonic() + 90
                while not said(first, "You are the presenter", before):
                    assert time.monotonic() < deadline, status(first)
                    await first.set_value(token_uuids[i], app.token + " ")  # a new value: a new try
                    await asyncio.sleep(0.5)
                    await first.set_value(token_uuids[i], app.token)
                    await asyncio.sleep(0.5)
                await until(lambda: first.gui[slider]["props"]["disabled"] is False, what="presenter's sliders on")
                # the token does not stay in the presenter's page: the field is cleared and hidden
                await until(lambda: first.gui[token_uuids[i]].get("value") == ""
                            and not first.visible(token_uuids[i]), what="token field cleared and hidden")
                assert not any(app.token in t for t in html_texts(first))

        asyncio.run(scenario())
        log = app.log()
        assert "someone is guessing" in log or "wrong tries" in log, log[-2000:]
        assert app.token not in log.split(f"presenter token: {app.token}", 1)[1]


def _answers(n: int) -> list[tuple[str, str]]:
    """(student name, answer): half right, a third wrong sign, the rest mm vs m."""
    out = []
    for i in range(n):
        name = f"student{i:02d}"
        if i % 6 in (0, 1, 2):
            out.append((name, "a1*a2*sin(q2)"))
        elif i % 6 in (3, 4):
            out.append((name, "-a1*a2*sin(q2)"))
        else:
            out.append((name, "120*sin(q2)"))
    return out


def test_an_asked_exercise_is_answered_by_sixty_students_and_counted_in_the_presenters_overview(tmp_path,
                                                                                                monkeypatch):
    course = tmp_path / "course"
    shutil.copytree(COURSE, course)
    progress = tmp_path / "progress"
    monkeypatch.setenv("DH_PROGRESS_DIR", str(progress))
    answers = _answers(CLASS)
    right = sum(a == "a1*a2*sin(q2)" for _n, a in answers)
    sign = sum(a.startswith("-") for _n, a in answers)
    mm = CLASS - right - sign
    with running_app(presenter=True, robot="my_scara", extra_args=("--course", str(course))) as app:
        async def scenario():
            async with contextlib.AsyncExitStack() as stack:
                clients = await wire_load.connect_many(stack, app.url, CLASS + 1, sliders=4)
                await until(lambda: all(built(c) for c in clients), what="tabs built")
                presenter, students = clients[0], clients[1:]
                await presenter.set_value(presenter.uuid_of("Presenter token"), app.token)
                await until(lambda: said(presenter, "You are the presenter"), what="token accepted")
                await until(lambda: any("Class overview" in t for t in html_texts(presenter)), what="overview")
                lesson = next(m for m in presenter.elements("GuiDropdownMessage") if m["props"]["label"] == "Lesson")
                title = next(o for o in lesson["props"]["options"] if "A SCARA" in o)
                await presenter.set_value(lesson["uuid"], title)
                await until(lambda: any("scara_detj" in t for t in html_texts(presenter)), what="lesson's exercises")
                # the connected-tab count is live
                await until(lambda: any(f"Connected tabs: {CLASS + 1}" in t for t in html_texts(presenter)),
                            what="tab count")
                for (name, _a), s in zip(answers, students):
                    await s.set_value(s.uuid_of("Your name"), name)
                ask = next(m for m in presenter.elements("GuiDropdownMessage") if m["props"]["label"] == "Exercise")
                await presenter.set_value(ask["uuid"], "scara_detj")
                await presenter.click(presenter.uuid_of("Ask the class"))
                await asyncio.gather(*(s.wait_until(lambda c: _has_visible(c, "Send answer"), timeout=90)
                                       for s in students))
                assert all(any("What is" in t and "SCARA" in t for t in html_texts(s)) for s in students)
                for (_name, answer), s in zip(answers, students):
                    await s.set_value(s.uuid_of("Your answer"), answer)
                    await s.click(s.uuid_of("Send answer"))

                def counted() -> bool:
                    row = _row(presenter, "scara_detj")
                    return row is not None and row[:2] == (CLASS, right)
                await until(counted, timeout=180, what="answers counted")
                row_html = next(t for t in html_texts(presenter) if "scara_detj" in t and "Class overview" in t)
                assert f"wrong sign: {sign}" in row_html and f"mm vs m: {mm}" in row_html, row_html
                assert "student00" in row_html and "student59" in row_html
                # the solution, revealed by the presenter, reaches the students
                await presenter.click(presenter.uuid_of("Reveal the solution"))
                await asyncio.gather(*(s.wait_until(lambda c: any("Solution" in t for t in html_texts(c)), timeout=60)
                                       for s in students))
                # students never receive the overview
                for s in students:
                    assert not any("Class overview" in t or "Connected tabs" in t for t in html_texts(s))
                    assert not _has_visible(s, "Ask the class")

        asyncio.run(scenario())
    # the same numbers from the saved progress files (python -m app report)
    out = subprocess.run([sys.executable, "-m", "app", "report", "--progress", str(progress), "--course", str(course),
                          "--csv"], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    rows = {r["exercise"]: r for r in csv.DictReader(io.StringIO(out.stdout))}
    assert (int(rows["scara_detj"]["tried"]), int(rows["scara_detj"]["right"])) == (CLASS, right)


def _has_visible(client, label: str) -> bool:
    return any(m["props"].get("label") == label for m in client.elements())


def _row(client, exercise: str) -> tuple[int, int] | None:
    """(tried, right) of ``exercise`` in the presenter's overview table."""
    for text in html_texts(client):
        match = re.search(rf"<tr data-exercise=\"{exercise}\">.*?<td[^>]*>(\d+)</td><td[^>]*>(\d+)</td>", text, re.S)
        if match:
            return int(match.group(1)), int(match.group(2))
    return None


if __name__ == "__main__":  # pragma: no cover
    sys.exit(pytest.main([__file__, "-q"]))


def test_the_presenters_notebook_tab_reaches_following_tabs_only():
    """What the page scripts of app/page_scripts.py exchange, over the wire: the presenter's page
    writes the tab it shows into its hidden field; every following tab is sent the script that
    selects that tab, a tab working alone is sent nothing, and it gets the presenter's tab back when
    it follows again.  (tests/browser/test_classroom_browser.py runs the scripts in Chromium.)"""
    from app.page_scripts import select_tab_html

    def asked_for(client, title: str, start: int) -> bool:
        marker = select_tab_html(title, 1).split("onerror=", 1)[1].split("let tries", 1)[0]  # the request's title
        return said(client, marker, start)

    with running_app(presenter=True, robot="planar2r") as app:
        async def scenario():
            async with contextlib.AsyncExitStack() as stack:
                presenter, follower, alone = await wire_load.connect_many(stack, app.url, 3, sliders=2)
                await until(lambda: all(built(c) for c in (presenter, follower, alone)), what="tabs built")
                await presenter.set_value(presenter.uuid_of("Presenter token"), app.token)
                # (the state, not the status line: a background job's message may replace that one
                # in viser's outgoing buffer before it is sent)
                await until(lambda: said(presenter, "You are the presenter") or not any(
                    m["props"].get("label") == "Presenter token" for m in presenter.elements()), what="token accepted")
                field = presenter.uuid_of("Notebook tab shown")  # (hidden in the page by CSS, not by viser)
                # every page reports its own tab (session.shown_tab); only the presenter's is shared
                at = len(presenter.messages)
                await follower.set_value(follower.uuid_of("Notebook tab shown"), "Drives")
                await alone.set_value(alone.uuid_of("Follow the presenter"), False)
                await until(lambda: said(alone, "Working alone") or not any(
                    m["props"].get("disabled") for m in alone.elements("GuiSliderMessage")), what="working alone")
                start = [len(c.messages) for c in (follower, alone)]
                await presenter.set_value(field, "Derivation")   # what the presenter's page script does
                await until(lambda: asked_for(follower, "Derivation", start[0]), what="follower asked to show Derivation")
                await asyncio.sleep(1.0)  # (what reached the follower has had time to reach the other tab)
                assert not asked_for(alone, "Derivation", start[1])
                assert not asked_for(presenter, "Drives", at) and not asked_for(alone, "Drives", start[1])
                await presenter.set_value(field, "Class")        # the presenter's own tab: followers keep theirs
                await presenter.set_value(field, "Matrices")
                await until(lambda: asked_for(follower, "Matrices", start[0]), what="follower asked to show Matrices")
                assert not asked_for(follower, "Class", start[0])
                await alone.set_value(alone.uuid_of("Follow the presenter"), True)
                await until(lambda: asked_for(alone, "Matrices", start[1]), what="the returning tab asked to show Matrices")

        try:
            asyncio.run(scenario())
        except AssertionError as exc:
            raise AssertionError(f"{exc}\nthe app said:\n{app.log()[-3000:]}") from None
