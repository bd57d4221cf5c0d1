"""Spong's notation on screen (issue #10): no raw underscores and no "lc2"-style names in any text a
person reads in the notebook, in headless Chromium.

Every notebook tab of the planar 2R (Lesson: every lesson's first page, and every step of the 2R
dynamics lesson; Derivation; Matrices; Drives; Trajectory) is opened and its visible text is read
node by node.  Formulas in MathML are not prose (their subscripts are drawn as subscripts, so
``<msub>`` text reads "lc1" in the DOM but shows l with c1 below); neither is ``<code>`` (the names a
student types, ``lc1``) nor the text inside input boxes.  Everything else must be free of ``_`` and
of ``lc1`` / ``lc₁`` tokens.
"""

from __future__ import annotations

import re

import pytest

import robots
from lessons import load_lessons, load_library
from tests.support.browser import TIMEOUT_MS, choose_option, open_app, open_tab

pytestmark = pytest.mark.browser

PLANAR = robots.load("planar2r")
WAIT_MS = 120_000
BAD = re.compile(r"_|\blc\d|lc[₀-₉]|\bl_?c[ijk]\b")

PROSE = """() => {
    const root = document.querySelector('[data-dock-region=left]') || document.body;
    const walk = document.createTreeWalker(root, NodeFilter.SHOW_TEXT);
    const out = [];
    for (let n = walk.nextNode(); n; n = walk.nextNode()) {
        const el = n.parentElement;
        if (!el || el.closest('math, code, pre, style, script, textarea, input, [role=option]')) continue;
        if (!n.textContent.trim() || !el.checkVisibility()) continue;
        const b = el.getBoundingClientRect();
        if (b.width === 0 || b.height === 0) continue;
        out.push(n.textContent);
    }
    return out;
}"""


def _offenders(page, where: str) -> list[str]:
    texts = page.evaluate(PROSE)
    assert texts, f"{where}: no visible text in the notebook"
    return [f"{where}: {t.strip()[:120]!r}" for t in texts if BAD.search(t)]


def test_no_raw_underscores_or_lc_names_in_the_notebook(planar_app, new_page):
    page = new_page(width=1600, height=1000)
    open_app(page, planar_app.url, sliders=PLANAR.n)
    bad: list[str] = []

    open_tab(page, "Derivation")
    page.wait_for_function("() => document.body.innerText.includes('steps below')", timeout=WAIT_MS)
    bad += _offenders(page, "Derivation")
    for tab in ("Matrices", "Drives", "Trajectory"):
        open_tab(page, tab)
        page.wait_for_function("() => document.querySelector('[data-dock-region=left] math') !== null "
                               "|| document.querySelector('[data-dock-region=left] svg') !== null", timeout=WAIT_MS)
        bad += _offenders(page, tab)

    lessons = list(load_lessons(library=load_library()))
    open_tab(page, "Lesson")
    for i, lesson in enumerate(lessons):
        choose_option(page, "Lesson", f"{i + 1}. {lesson.title}")
        steps = lesson.steps if lesson.title.startswith("Dynamics of the 2R") else lesson.steps[:1]
        for k, step in enumerate(steps):
            if k:
                choose_option(page, "Step", f"{k + 1}. {step.title}")
            page.wait_for_function("t => document.body.innerText.includes(t)", arg=step.title, timeout=WAIT_MS)
            bad += _offenders(page, f"lesson {i + 1}, step {k + 1}")
    assert bad == [], "raw notation on screen:\n" + "\n".join(bad[:40])
