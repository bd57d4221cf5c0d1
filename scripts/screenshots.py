"""Screenshots of the real app for the README, taken in Debian's headless Chromium.

Starts ``python -m app`` on a free loopback port and writes into ``docs/screenshots/``:

* ``ur5_default.png``: the UR5 at its home pose with the DH frames;
* ``ur5_wrist_singularity.png``: after "Jump to wrist singularity" (q5 = 0), with the highlight and
  the readout naming the vanishing factor;
* ``ur5_matrices.png``: the Matrices tab (A_i, T_0^6 as MathML);
* ``planar2r.png``: the planar 2R picked in the robot dropdown.

Every step waits for a DOM condition (software WebGL renders in bursts).  Needs /usr/bin/chromium.
Run: ``python scripts/screenshots.py [--out docs/screenshots]``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from tests.support import app_process  # noqa: E402
from tests.support.browser import (  # noqa: E402
    CHROMIUM,
    TIMEOUT_MS,
    ConsoleLog,
    choose_option,
    click_button,
    launch,
    open_app,
    wait_slider_count,
    wait_text_containing,
)

SHOT_TIMEOUT_MS = 180_000
"""A screenshot waits for a rendered frame; with software WebGL on a busy machine that can take long."""


def _settle(page) -> None:
    """Wait for two animation frames, so the 3D view has drawn the latest state."""
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def _dismiss_notifications(page) -> None:
    """Close viser's "Software WebGL rendering detected" toast (it would cover the scene)."""
    close = page.locator(".mantine-Notification-root button")
    for i in range(close.count()):
        close.nth(i).click(force=True, timeout=TIMEOUT_MS)
    page.wait_for_function(
        "() => document.querySelectorAll('.mantine-Notification-root').length === 0", timeout=TIMEOUT_MS
    )


def _shot(page, path: Path) -> None:
    _settle(page)
    page.screenshot(path=str(path), timeout=SHOT_TIMEOUT_MS)
    print(f"wrote {path}")


def _tab(page, name: str) -> None:
    tab = page.get_by_role("tab", name=name, exact=True)
    tab.click(force=True, timeout=TIMEOUT_MS)
    page.wait_for_function("el => el.getAttribute('aria-selected') === 'true'", arg=tab.element_handle(), timeout=TIMEOUT_MS)


def take(out: Path) -> list[Path]:
    from playwright.sync_api import sync_playwright

    out.mkdir(parents=True, exist_ok=True)
    written = []
    with app_process.running_app() as app, sync_playwright() as playwright:
        browser = launch(playwright)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            log = ConsoleLog().attach(page)
            open_app(page, app.url, sliders=6)
            wait_text_containing(page, "det J")
            _dismiss_notifications(page)
            written.append(out / "ur5_default.png")
            _shot(page, written[-1])

            click_button(page, "Jump to wrist singularity")
            wait_text_containing(page, "det J", "singular", "wrist")
            written.append(out / "ur5_wrist_singularity.png")
            _shot(page, written[-1])

            _tab(page, "Matrices")
            page.wait_for_function(
                "() => [...document.querySelectorAll('math')].some(m => m.getBoundingClientRect().height > 0)",
                timeout=TIMEOUT_MS,
            )
            # Scroll the panel so the numeric A_i and T_0^6 under the DH table are in the picture.
            page.evaluate(
                """() => { const shown = [...document.querySelectorAll('math')].filter(m => m.getBoundingClientRect().height > 0);
                    shown[shown.length - 1].scrollIntoView({block: 'end'}); }"""
            )
            written.append(out / "ur5_matrices.png")
            _shot(page, written[-1])

            choose_option(page, "Robot", "planar2r")
            wait_slider_count(page, 2)
            wait_text_containing(page, "det J", "sin q2")
            _tab(page, "Jacobian")
            written.append(out / "planar2r.png")
            _shot(page, written[-1])
            if log.errors:
                print("console errors:\n" + "\n".join(log.errors), file=sys.stderr)
        finally:
            browser.close()
    return written


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "screenshots")
    args = parser.parse_args()
    if not CHROMIUM.exists():
        print(f"{CHROMIUM} is missing (apt-get install chromium)", file=sys.stderr)
        return 2
    take(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
