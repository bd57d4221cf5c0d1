"""The real browser shows what we claim: the app in headless Chromium, driven like a student would.

Expected values come from the robot files (``robots.load``), not from the app: the slider labels are
the UR5 joint labels plus ``[deg]``, the sliders start at the file's home pose in degrees, and
q5 = 0 is the UR5 wrist singularity (axes 4 and 6 parallel, det J has the factor sin q5).
Every wait is on a DOM condition; nothing here sleeps or measures time.
"""

from __future__ import annotations

import math

import pytest

import robots
from tests.support.browser import (
    TRACEBACK,
    open_app,
    page_text,
    set_slider,
    slider_labels,
    slider_row,
    slider_value,
    text_containing,
    wait_slider_value,
)

pytestmark = pytest.mark.browser

UR5 = robots.load("ur5")
LABELS = [f"{label} [deg]" for label in UR5.joint_labels]
HOME_DEG = [math.degrees(q) for q in UR5.home]


def _readout(page) -> str:
    """Text of the Jacobian readout: the smallest element containing ``det J``."""
    return text_containing(page, "det J")


def _wait_readout_change(page, before: str) -> str:
    page.wait_for_function(
        """before => { let best = null;
            for (const el of document.querySelectorAll('body *')) {
                const t = el.innerText || '';
                if (t.includes('det J') && (best === null || t.length < best.length)) best = t;
            }
            return best !== null && best !== before; }""",
        arg=before,
        timeout=30_000,
    )
    return _readout(page)


def _assert_no_traceback(page) -> None:
    text = page_text(page)
    match = TRACEBACK.search(text)
    assert match is None, f"traceback text on the page: ...{text[max(0, match.start() - 200):match.end() + 400]}"


def test_page_loads_with_ur5_joint_sliders(app, new_page):
    page = new_page()
    open_app(page, app.url, sliders=UR5.n)
    labels = slider_labels(page)
    for label in LABELS:
        assert labels.count(label) == 1, f"slider {label!r} missing or repeated; sliders: {labels}"
    for button in ("Home", "Zero", "Random"):
        assert page.get_by_role("button", name=button, exact=True).count() == 1, f"no {button!r} button"
    assert "det J" in page_text(page)
    _assert_no_traceback(page)


def test_sliders_start_at_home_pose_in_degrees(app, new_page):
    page = new_page()
    open_app(page, app.url, sliders=UR5.n)
    shown = [slider_value(page, label) for label in LABELS]
    assert shown == pytest.approx(HOME_DEG, abs=1e-6), "sliders must show the robot file's home pose in degrees"
    boxes = [float(slider_row(page, label).locator("input.mantine-NumberInput-input").input_value()) for label in LABELS]
    assert boxes == pytest.approx(HOME_DEG, abs=1e-6)


def test_q5_zero_reports_wrist_singularity(app, new_page):
    page = new_page()
    open_app(page, app.url, sliders=UR5.n)
    before = _readout(page)
    assert "det J" in before
    assert "wrist singularity" not in before, f"home pose is not wrist-singular, readout says: {before!r}"

    set_slider(page, LABELS[4], 0.0)
    after = _wait_readout_change(page, before)
    # The factor of det J that vanishes: sin q5 (UR5 det J = a2 a3 s3 s5 (...)).
    page.wait_for_function(
        """() => [...document.querySelectorAll('body *')].some(el => {
            const t = el.innerText || '';
            return t.includes('det J') && t.includes('singular') && t.includes('wrist') && t.includes('sin q5'); })""",
        timeout=30_000,
    )
    assert "singular" in page_text(page) and "wrist" in page_text(page), after
    _assert_no_traceback(page)


def test_tabs_keep_their_own_pose_by_default(app, new_page):
    first, second = new_page(), new_page()
    open_app(first, app.url, sliders=UR5.n)
    open_app(second, app.url, sliders=UR5.n)

    before = _readout(first)
    set_slider(first, LABELS[1], -45.0)
    _wait_readout_change(first, before)  # the server has handled the first tab's move

    # A round trip through the second tab: once its own move is reflected, anything the server
    # would have pushed to it because of the first tab's move has been pushed too.
    before = _readout(second)
    set_slider(second, LABELS[2], 45.0)
    _wait_readout_change(second, before)
    assert slider_value(second, LABELS[1]) == pytest.approx(HOME_DEG[1]), "tab 2 followed tab 1's q2"
    assert slider_value(first, LABELS[2]) == pytest.approx(HOME_DEG[2]), "tab 1 followed tab 2's q3"

    late = new_page()  # a tab opened afterwards starts at home, not at another tab's pose
    open_app(late, app.url, sliders=UR5.n)
    assert [slider_value(late, label) for label in LABELS] == pytest.approx(HOME_DEG)


def test_presenter_drives_and_follower_follows(presenter_app, new_page):
    assert presenter_app.token, "presenter mode must print 'presenter token: XXXX'"
    presenter, follower = new_page(), new_page()
    open_app(presenter, presenter_app.url, sliders=UR5.n)
    open_app(follower, presenter_app.url, sliders=UR5.n)

    token_box = slider_row(presenter, "Presenter token").locator("input")
    token_box.fill(presenter_app.token)
    token_box.press("Enter")

    # Keep moving until the follower shows it: the token is handled asynchronously, and a move made
    # before it is accepted may be (rightly) ignored. Bounded by the waits' own timeouts.
    target = 40.0
    set_slider(presenter, LABELS[0], target)
    wait_slider_value(follower, LABELS[0], target)
    set_slider(presenter, LABELS[4], 0.0)
    wait_slider_value(follower, LABELS[4], 0.0)
    _assert_no_traceback(follower)
