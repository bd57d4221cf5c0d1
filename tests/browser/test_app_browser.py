"""The real browser shows what we claim: the app in headless Chromium, driven like a student would.

Expected values come from the robot files (``robots.load``), not from the app: the slider labels are
the UR5 joint labels plus ``[deg]``, the sliders start at the file's home pose in degrees, and
q5 = 0 is the UR5 wrist singularity (axes 4 and 6 parallel, det J has the factor sin q5).
Every wait is on a DOM condition; nothing here sleeps or measures time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import robots
from tests.support.browser import (
    TRACEBACK,
    SceneWatch,
    choose_option,
    open_app,
    open_folder,
    page_text,
    set_slider,
    slider_labels,
    slider_row,
    slider_value,
    wait_slider_count,
    text_containing,
    until,
    wait_slider_value,
    wait_text_containing,
)

pytestmark = pytest.mark.browser

UR5 = robots.load("ur5")
LABELS = [f"{label} [deg]" for label in UR5.joint_labels]
HOME_DEG = [math.degrees(q) for q in UR5.home]


READOUT = "det J"
"""The Jacobian readout is found as the smallest button-free element whose text contains this (and more)."""


def _open(page, url: str, n: int = UR5.n) -> str:
    """Load the app, wait for ``n`` sliders and the Jacobian readout; return the readout text."""
    open_app(page, url, sliders=n)
    return wait_text_containing(page, READOUT)


def _assert_no_traceback(page) -> None:
    text = page_text(page)
    match = TRACEBACK.search(text)
    assert match is None, f"traceback text on the page: ...{text[max(0, match.start() - 200):match.end() + 400]}"


def test_page_loads_with_ur5_sliders_at_home_and_switches_robot(app, new_page):
    page = new_page()
    readout = _open(page, app.url)
    labels = slider_labels(page)
    assert labels == LABELS, f"the UR5 sliders, in joint order, labelled from the robot file: {labels}"
    for button in ("Home", "Zero", "Random"):
        assert page.get_by_role("button", name=button, exact=True).count() == 1, f"no {button!r} button"
    assert "det J" in readout
    assert text_containing(page, READOUT, "singular") == "", "the home pose is regular, yet reported singular"

    shown = [slider_value(page, label) for label in LABELS]
    assert shown == pytest.approx(HOME_DEG, abs=1e-6), "sliders must show the robot file's home pose in degrees"
    boxes = [float(slider_row(page, label).locator("input.mantine-NumberInput-input").input_value()) for label in LABELS]
    assert boxes == pytest.approx(HOME_DEG, abs=1e-6), "the number boxes must show degrees too"
    _assert_no_traceback(page)

    # The robot dropdown: the planar 2R brings its own two sliders at its own home pose.
    planar = robots.load("planar2r")
    planar_labels = [f"{label} [deg]" for label in planar.joint_labels]
    choose_option(page, "Robot", "planar2r")
    wait_slider_count(page, planar.n)
    assert slider_labels(page) == planar_labels
    home = [math.degrees(q) for q in planar.home]
    assert [slider_value(page, label) for label in planar_labels] == pytest.approx(home)
    wait_text_containing(page, READOUT, "sin q2")  # planar 2R: det J = l1 l2 sin q2
    _assert_no_traceback(page)


def test_q5_zero_reports_wrist_singularity(app, new_page):
    page = new_page()
    before = _open(page, app.url)
    assert text_containing(page, READOUT, "wrist singularity") == "", f"home is not wrist-singular: {before!r}"

    set_slider(page, LABELS[4], 0.0)
    # The factor of det J that vanishes: sin q5 (UR5 det J = a2 a3 s3 s5 (...)), named with its kind.
    after = wait_text_containing(page, READOUT, "singular", "wrist", "sin q5", changed_from=before)
    assert "det J" in after
    _assert_no_traceback(page)


def test_tabs_keep_their_own_pose_by_default(app, new_page):
    first, second = new_page(), new_page()
    before_first = _open(first, app.url)
    before_second = _open(second, app.url)

    set_slider(first, LABELS[1], -45.0)
    wait_text_containing(first, READOUT, changed_from=before_first)  # the server has handled tab 1's move

    # A round trip through the second tab: once its own move is reflected, anything the server
    # would have pushed to it because of the first tab's move has been pushed too.
    set_slider(second, LABELS[2], 45.0)
    wait_text_containing(second, READOUT, changed_from=before_second)
    assert slider_value(second, LABELS[1]) == pytest.approx(HOME_DEG[1]), "tab 2 followed tab 1's q2"
    assert slider_value(first, LABELS[2]) == pytest.approx(HOME_DEG[2]), "tab 1 followed tab 2's q3"

    late = new_page()  # a tab opened afterwards starts at home, not at another tab's pose
    _open(late, app.url)
    assert [slider_value(late, label) for label in LABELS] == pytest.approx(HOME_DEG)


def test_presenter_drives_and_follower_follows(presenter_app, new_page):
    assert presenter_app.token, "presenter mode must print 'presenter token: XXXX'"
    presenter, follower = new_page(), new_page()
    _open(presenter, presenter_app.url)
    _open(follower, presenter_app.url)

    token_box = slider_row(presenter, "Presenter token").locator("input")
    token_box.fill(presenter_app.token)  # accepted as typed; the field then leaves the presenter's page

    # set_slider waits for the number box to be editable, i.e. for the token to be accepted.
    set_slider(presenter, LABELS[0], 40.0)
    wait_slider_value(follower, LABELS[0], 40.0)
    set_slider(presenter, LABELS[4], 0.0)
    wait_slider_value(follower, LABELS[4], 0.0)
    wait_text_containing(follower, READOUT, "singular", "wrist")  # the follower's readout follows too
    _assert_no_traceback(follower)


def _view_clip(page) -> dict:
    """The 3D view's screenshot clip, below the software-WebGL notice headless Chromium shows at its top."""
    box = page.locator("canvas").first.bounding_box()
    return {"x": box["x"], "y": box["y"] + 180, "width": box["width"], "height": box["height"] - 200}


def _labels_checkbox(page):
    """View > Labels of ``page`` (the folder opened first when it is closed)."""
    box = page.get_by_label("Labels", exact=True)
    open_folder(page, "View", box)
    return box


def test_followers_see_the_frame_labels_apart_on_their_own_screens(presenter_app, new_page):
    """Presenter mode at 1280x720 (a projector and two student laptops): the presenter turns the
    frames and meshes off and the labels off and on again; on each follower's screen the labels
    {0}..{6} then appear as seven separate boxes.  The followers' pages are the slow ones here
    (three software-rendered pages on one machine take up to a minute to draw their first labels),
    so the wait is long; a page that lost its labels would never show them."""
    size = {"width": 1280, "height": 720}
    presenter, followers = new_page(**size), [new_page(**size), new_page(**size)]
    for page in (presenter, *followers):
        _open(page, presenter_app.url)
    slider_row(presenter, "Presenter token").locator("input").fill(presenter_app.token)
    set_slider(presenter, LABELS[0], 45.0)   # waits for the token to be accepted (the box editable)
    for follower in followers:
        wait_slider_value(follower, LABELS[0], 45.0)
    _labels_checkbox(presenter)
    for name in ("Frames", "Meshes", "Labels"):
        presenter.get_by_label(name, exact=True).click()
    clips = [_view_clip(page) for page in followers]
    without = []
    for follower, clip in zip(followers, clips):
        checkbox = _labels_checkbox(follower)
        follower.wait_for_function("box => !box.checked", arg=checkbox.element_handle(), timeout=60_000)
        without.append(_canvas_picture(follower, clip))
    presenter.get_by_label("Labels", exact=True).click()
    for k, (follower, clip, bare) in enumerate(zip(followers, clips, without)):
        blobs = []
        for _ in range(40):                  # up to 40 settled pictures, 2 s or more apart
            blobs = _blobs(np.abs(_canvas_picture(follower, clip) - bare) > 40)
            if len(blobs) == 7:
                break
            follower.wait_for_timeout(2000)
        assert len(blobs) == 7, f"follower {k + 1}: {len(blobs)} separate label boxes on screen, not 7: {sorted(blobs)}"


def test_six_joint_angles_typed_in_a_row_all_reach_the_arm(app, new_page):
    """viser's page sends one panel's edits through a 50 ms throttle that keeps only the latest
    message: six boxes typed in a row (faster than a person, as a test script or a paste does) must
    still all reach the server (``app.page_scripts.SEND_GUARD``).  The readout is the server's: its
    det J is that of all six angles, computed here from the robot file."""
    page = new_page()
    before = _open(page, app.url)
    pose_deg = (20.0, -100.0, 80.0, -60.0, -70.0, 30.0)
    for label, value in zip(LABELS, pose_deg):   # no wait in between: each edit within ms of the last
        box = slider_row(page, label).locator("input.mantine-NumberInput-input")
        box.fill(f"{value:g}")
        box.press("Enter")
    det = float(np.linalg.det(robots.jacobian(UR5, np.radians(pose_deg))))
    after = wait_text_containing(page, READOUT, f"det J = {det:.4g}", changed_from=before)
    assert [slider_value(page, label) for label in LABELS] == pytest.approx(pose_deg), after
    _assert_no_traceback(page)


def _canvas_picture(page, clip) -> np.ndarray:
    """The 3D view's pixels in ``clip`` once two screenshots in a row agree (the render has settled)."""
    import io  # noqa: PLC0415

    from PIL import Image  # noqa: PLC0415

    last = None
    for _ in range(60):
        now = np.asarray(Image.open(io.BytesIO(page.screenshot(clip=clip))).convert("L")).astype(int)
        if last is not None and np.array_equal(now, last):
            return now
        last = now
        page.wait_for_timeout(500)
    return last


def test_the_frame_labels_are_drawn_when_the_page_first_loads(app, new_page):
    """viser 1.1's page drops the 3D labels that reach it while it is still starting (every {i} was
    missing after a fast connect); the app sends them again once the page reports it has loaded.
    What a person sees: unticking View > Labels changes the picture, where the labels were."""
    page = new_page(width=1600, height=1000)
    _open(page, app.url)
    clip = _view_clip(page)
    page.wait_for_timeout(3000)  # the page's first tab report (every 0.25 s) and the labels sent again
    with_labels = _canvas_picture(page, clip)
    _labels_checkbox(page).click()
    page.wait_for_function("() => true")
    without = _canvas_picture(page, clip)
    changed = int((np.abs(with_labels - without) > 60).sum())
    assert changed > 300, f"unticking Labels changed {changed} pixels of the 3D view: the frame labels were not drawn"


def test_a_page_that_draws_in_software_gets_no_shadows(app, new_page):
    """Headless Chromium draws WebGL with SwiftShader, as a laptop without a usable GPU does: the page
    reports it and the server turns this tab's shadows off (each frame drawn once, not twice)."""
    page = new_page(width=1280, height=720)
    scene = SceneWatch.attach(page)
    _open(page, app.url)
    renderer = page.evaluate("""() => { const gl = document.createElement('canvas').getContext('webgl2');
        const info = gl.getExtension('WEBGL_debug_renderer_info');
        return gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER); }""")
    assert "swiftshader" in renderer.lower(), f"this test needs a software renderer, the page has {renderer!r}"
    until(page, lambda: (True, False) in scene.lights, "the lights without shadows")
    assert scene.lights[-1] == (True, False), scene.lights  # lights on, only their shadows off
    assert slider_labels(page) == LABELS and wait_text_containing(page, READOUT)  # the page is as it was


def _blobs(mask: np.ndarray, min_px: int = 60) -> list[tuple[int, int, int, int, int]]:
    """Connected regions of a boolean picture grown by one pixel: (pixels, x0, y0, x1, y1) of each
    with at least ``min_px`` pixels."""
    grown = mask.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            grown |= np.roll(np.roll(mask, dy, 0), dx, 1)
    seen = np.zeros(mask.shape, bool)
    out = []
    for y, x in zip(*np.nonzero(grown)):
        if seen[y, x]:
            continue
        seen[y, x] = True
        todo, pixels, ys, xs = [(y, x)], 0, [], []
        while todo:
            cy, cx = todo.pop()
            pixels += 1
            ys.append(cy)
            xs.append(cx)
            for ny, nx in ((cy + 1, cx), (cy - 1, cx), (cy, cx + 1), (cy, cx - 1)):
                if 0 <= ny < mask.shape[0] and 0 <= nx < mask.shape[1] and grown[ny, nx] and not seen[ny, nx]:
                    seen[ny, nx] = True
                    todo.append((ny, nx))
        if pixels >= min_px:
            out.append((pixels, min(xs), min(ys), max(xs), max(ys)))
    return out


@pytest.mark.parametrize("size", [(1600, 1000), (1280, 720)])
def test_no_frame_label_covers_another(app, new_page, size):
    """What a person sees: the UR5's seven frame labels {0}..{6} are seven separate boxes on screen
    (at the home pose {3}, {4} and {5} sit within 10 cm; viser's fixed anchors let them meet), so
    the picture with the labels differs from the one without in seven separate places."""
    page = new_page(width=size[0], height=size[1])
    _open(page, app.url)
    clip = _view_clip(page)
    _labels_checkbox(page)
    for name in ("Frames", "Meshes"):   # the labels alone on the grid
        page.get_by_label(name, exact=True).click()
    page.wait_for_timeout(1500)         # the layout runs once the view has been still for 0.3 s
    with_labels = _canvas_picture(page, clip)
    page.get_by_label("Labels", exact=True).click()
    page.wait_for_function("() => true")
    without = _canvas_picture(page, clip)
    blobs = _blobs(np.abs(with_labels - without) > 40)
    assert len(blobs) == 7, f"{len(blobs)} separate label boxes on screen, not 7: {sorted(blobs)}"
