"""Driving viser's page in Debian's headless Chromium with Playwright (shared by tests and scripts).

Never ``playwright install``: we launch ``/usr/bin/chromium`` with software WebGL (SwiftShader).
Software rendering on two cores arrives in bursts, so every helper here waits for a DOM condition
instead of sleeping.

viser's sliders are Mantine sliders: a row holds ``<label for=UUID>`` text, the slider root
``#UUID`` with a ``[role=slider]`` thumb carrying ``aria-valuenow``, and an
``input.mantine-NumberInput-input`` number box; typing in the box and pressing Enter moves the joint.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
"""Debian's Chromium (``apt-get install chromium``); CI installs it."""

LAUNCH_ARGS = (
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
"""Chromium flags that work headless on this kind of machine (software WebGL, no network chatter)."""

TIMEOUT_MS = 60_000
"""Upper bound for any single DOM wait (software WebGL can stall the page for seconds)."""

TRACEBACK = re.compile(r"Traceback \(most recent call last\)|File \"[^\"]+\", line \d+")
"""Python traceback text, which must never reach a student's page."""


def launch(playwright):
    """Launch headless Debian Chromium through Playwright."""
    return playwright.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=list(LAUNCH_ARGS))


@dataclasses.dataclass
class ConsoleLog:
    """Console errors and uncaught page errors seen on one page."""

    errors: list[str] = dataclasses.field(default_factory=list)
    messages: list[str] = dataclasses.field(default_factory=list)

    def attach(self, page) -> "ConsoleLog":
        page.on("console", self._on_console)
        page.on("pageerror", lambda error: self.errors.append(f"pageerror: {error}"))
        return self

    def _on_console(self, message) -> None:
        line = f"{message.type}: {message.text}"
        self.messages.append(line)
        if message.type == "error":
            self.errors.append(line)


def xpath_literal(text: str) -> str:
    """``text`` as an XPath 1.0 string literal (handles both quote kinds)."""
    if '"' not in text:
        return f'"{text}"'
    if "'" not in text:
        return f"'{text}'"
    return "concat(" + ", '\"', ".join(f'"{part}"' for part in text.split('"')) + ")"


def open_app(page, url: str, *, sliders: int = 1) -> None:
    """Load the app and wait until at least ``sliders`` slider thumbs are on the page."""
    page.goto(url, wait_until="domcontentloaded", timeout=TIMEOUT_MS)
    page.wait_for_function(
        "n => document.querySelectorAll('[role=slider]').length >= n", arg=sliders, timeout=TIMEOUT_MS
    )


_SLIDER_LABELS_JS = """() => [...document.querySelectorAll('[role=slider]')].map(thumb => {
            const root = thumb.closest('.mantine-Slider-root');
            const label = root && root.id ? document.querySelector(`label[for="${CSS.escape(root.id)}"]`) : null;
            return label ? label.textContent.trim() : '';
        })"""


def slider_labels(page, *, joints_only: bool = True) -> list[str]:
    """The label texts of the joint slider rows ("q1 ...", in page order); ``joints_only=False``:
    of every slider (the simulation's torques too)."""
    labels = page.evaluate(_SLIDER_LABELS_JS)
    return [x for x in labels if re.match(r"q\d", x)] if joints_only else labels


def slider_row(page, label: str):
    """Locator of the Mantine flex row holding the input (slider, text, dropdown) labelled exactly ``label``."""
    return page.locator(
        f"xpath=//label[normalize-space(.)={xpath_literal(label)}]"
        "/ancestor::div[contains(concat(' ', @class, ' '), ' mantine-Flex-root ')][1]"
    )


def open_folder(page, title: str, inside) -> None:
    """Open the controls folder titled ``title`` unless ``inside`` (a locator of a widget in it) is
    already visible, and wait until that widget is visible and has stopped moving.

    One click, then a wait for its effect: clicking again before a slow page has started the opening
    animation would close the folder again (seen in CI at 1280x720)."""
    shown = "e => e.checkVisibility() && e.getBoundingClientRect().height > 0"
    for _ in range(3):
        if inside.count() and inside.first.evaluate(shown):
            break
        header = page.get_by_text(title, exact=True).filter(visible=True).first
        header.evaluate("e => e.scrollIntoView({block: 'center'})")
        header.click(force=True, timeout=TIMEOUT_MS)
        try:
            inside.first.wait_for(state="visible", timeout=TIMEOUT_MS // 3)
        except Exception:  # noqa: BLE001 - the click did not open it (it landed mid-render): once more
            continue
        break
    inside.first.wait_for(state="visible", timeout=TIMEOUT_MS)
    bottom, was = (lambda: inside.first.evaluate("e => e.getBoundingClientRect().bottom")), None
    for _ in range(TIMEOUT_MS // 200):  # the opening animation has ended when it stops moving
        now = bottom()
        if now == was:
            return
        was = now
        page.wait_for_timeout(200)


def slider_value(page, label: str) -> float:
    """The slider's current value, read from its thumb's ``aria-valuenow``."""
    return float(slider_row(page, label).locator("[role=slider]").get_attribute("aria-valuenow", timeout=TIMEOUT_MS))


def set_slider(page, label: str, value: float) -> None:
    """Type ``value`` into the slider's number box and press Enter, then wait for the thumb to show it."""
    box = slider_row(page, label).locator("input.mantine-NumberInput-input")
    box.fill(_format(value), timeout=TIMEOUT_MS)
    box.press("Enter", timeout=TIMEOUT_MS)
    wait_slider_value(page, label, value)


def wait_slider_value(page, label: str, value: float, *, tolerance: float = 1e-6) -> None:
    """Wait until the thumb of slider ``label`` reports ``value`` (within ``tolerance``)."""
    thumb = slider_row(page, label).locator("[role=slider]")
    thumb.wait_for(state="attached", timeout=TIMEOUT_MS)  # a disabled (follower) thumb is hidden
    thumb.evaluate(
        """(el, [want, tol, timeout]) => new Promise((resolve, reject) => {
            const ok = () => Math.abs(parseFloat(el.getAttribute('aria-valuenow')) - want) <= tol;
            if (ok()) return resolve();
            const obs = new MutationObserver(() => { if (ok()) { obs.disconnect(); resolve(); } });
            obs.observe(el, {attributes: true});
            setTimeout(() => { obs.disconnect();
                reject(new Error(`slider stayed at ${el.getAttribute('aria-valuenow')}, wanted ${want}`)); }, timeout);
        })""",
        [value, tolerance, TIMEOUT_MS],
    )


def click_button(page, text: str) -> None:
    """Click the visible viser button whose text is exactly ``text``, with a real mouse click.

    ``force``: Playwright's "stable" check waits for quiet animation frames, which a page rendering
    software WebGL may not give for a long time; the button is still there and clickable.  A real
    click, not ``dispatch_event``: buttons in viser's docked panels ignore a dispatched click."""
    button = page.get_by_role("button", name=text, exact=True).filter(visible=True).first
    button.wait_for(timeout=TIMEOUT_MS)
    button.click(force=True, timeout=TIMEOUT_MS)


def open_tab(page, name: str) -> None:
    """Select the viser tab called ``name`` and wait until it is the selected one.

    A real (forced) click, repeated while the tab is not selected: Mantine tabs ignore a dispatched
    click event, and a click that lands while the page is still mounting the tab group is lost."""
    import time  # noqa: PLC0415

    tab = page.get_by_role("tab", name=name, exact=True).filter(visible=True)
    tab.wait_for(timeout=TIMEOUT_MS)
    deadline = time.monotonic() + TIMEOUT_MS / 1000.0
    while True:
        tab.click(force=True, timeout=TIMEOUT_MS)
        try:
            page.wait_for_function("el => el.getAttribute('aria-selected') === 'true'", arg=tab.element_handle(),
                                   timeout=5_000)
            return
        except Exception:  # noqa: BLE001 - playwright's TimeoutError: click again
            if time.monotonic() > deadline:
                raise


def choose_option(page, label: str, option: str) -> None:
    """Pick ``option`` in the viser dropdown (Mantine Select) labelled ``label``."""
    row_input = slider_row(page, label).locator("input.mantine-Select-input")
    row_input.wait_for(timeout=TIMEOUT_MS)
    choice = page.get_by_role("option", name=option, exact=True)
    for _ in range(3):   # (a click may land while the page is busy and open no list: close, open again)
        row_input.click(force=True, timeout=TIMEOUT_MS)
        try:
            choice.wait_for(timeout=10_000)
            break
        except Exception:  # noqa: BLE001 - playwright's TimeoutError
            page.keyboard.press("Escape")
    choice.wait_for(timeout=TIMEOUT_MS)
    choice.click(force=True, timeout=TIMEOUT_MS)


def wait_slider_count(page, n: int) -> None:
    """Wait until exactly ``n`` joint slider thumbs ("q1 ..." rows) are on the page."""
    page.wait_for_function(
        "([n, js]) => eval(js)().filter(x => /^q\\d/.test(x)).length === n", arg=[n, _SLIDER_LABELS_JS],
        timeout=TIMEOUT_MS)


def wait_text(page, *needles: str, within: str = "body") -> None:
    """Wait until the text of the first element matching CSS ``within`` contains every needle."""
    page.wait_for_function(
        """([sel, needles]) => { const el = document.querySelector(sel);
            return el !== null && needles.every(n => el.innerText.includes(n)); }""",
        arg=[within, list(needles)],
        timeout=TIMEOUT_MS,
    )


SMALLEST_CONTAINING = """const smallest = (needle, also = []) => { let best = null;
    for (const el of document.querySelectorAll('body *')) {
        if (el.closest('button') || el.querySelector('button')) continue;
        const t = el.innerText || '';
        if (!t.includes(needle) || t.trim() === needle || !also.every(a => t.includes(a))) continue;
        if (best === null || t.length < best.length) best = t;
    }
    return best; };"""
"""JavaScript defining ``smallest(needle, also)``: the innerText of the smallest element whose text
contains ``needle``, more than just ``needle`` (a folder titled "det J" gives way to the readout under
it) and every string in ``also``; elements in or around buttons never count (so neither a
"Derive det J" button nor a panel holding "Jump to wrist singularity" buttons does); null if none."""


def text_containing(page, needle: str, *also: str) -> str:
    """innerText of the smallest button-free element containing ``needle`` and ``also`` ('' if none)."""
    return page.evaluate(
        "([needle, also]) => { " + SMALLEST_CONTAINING + " return smallest(needle, also) || ''; }", [needle, list(also)]
    )


def wait_text_containing(page, needle: str, *also: str, changed_from: str | None = None) -> str:
    """Wait until :func:`text_containing` finds an element for ``needle`` and ``also`` whose text
    (if ``changed_from`` is given) differs from ``changed_from``; return that text."""
    page.wait_for_function(
        "([needle, also, before]) => { " + SMALLEST_CONTAINING + """
            const t = smallest(needle, also);
            return t !== null && (before === null || t !== before); }""",
        arg=[needle, list(also), changed_from],
        timeout=TIMEOUT_MS,
    )
    return text_containing(page, needle, *also)


def until(page, predicate, what: str, timeout_ms: int = 120_000) -> None:
    """Wait, letting the page's event loop run (websocket frames arrive meanwhile), until the Python
    ``predicate()`` holds; fail naming ``what``."""
    for _ in range(timeout_ms // 250):
        if predicate():
            return
        page.wait_for_timeout(250)
    raise AssertionError(f"not seen within {timeout_ms / 1000:g} s: {what}")


def page_text(page) -> str:
    """All visible text of the page."""
    return page.evaluate("() => document.body.innerText")


def _format(value: float) -> str:
    return json.dumps(float(value)) if value != int(value) else str(int(value))



class SceneWatch:
    """The 3D scene as this page's viser client received it: every scene node the server created
    and has not removed, read from the page's own websocket frames (3D labels are drawn in WebGL,
    so they are not DOM text).  ``attach(page)`` before loading the app.

    ``nodes()``: name -> {"type", "visible", "text" (labels)}; a removed node takes its subtree
    with it, as in viser's client.  ``look_at`` / ``camera_position``: every camera look-at point and
position the server sent, in order; ``lights``: every default-lights setting, (enabled, cast_shadow),
in order."""

    def __init__(self) -> None:
        self._nodes: dict[str, dict] = {}
        self.look_at: list[tuple[float, float, float]] = []
        self.camera_position: list[tuple[float, float, float]] = []
        self.lights: list[tuple[bool, bool]] = []

    @classmethod
    def attach(cls, page) -> "SceneWatch":
        watch = cls()
        page.on("websocket", lambda ws: ws.on("framereceived", watch._on_frame))
        return watch

    def _on_frame(self, payload) -> None:
        from tests.support.viser_wire import decode_frame  # noqa: PLC0415

        if not isinstance(payload, (bytes, bytearray)):
            return
        try:
            messages, _ = decode_frame(bytes(payload))
        except Exception:  # noqa: BLE001 - not a message frame
            return
        for m in messages:
            kind, name = m.get("type", ""), m.get("name")
            if kind == "SetCameraLookAtMessage":
                self.look_at.append(tuple(float(x) for x in m["look_at"]))
            elif kind == "SetCameraPositionMessage":
                self.camera_position.append(tuple(float(x) for x in m["position"]))
            elif kind == "EnableLightsMessage":
                self.lights.append((bool(m["enabled"]), bool(m["cast_shadow"])))
            if not isinstance(name, str):
                continue
            if kind == "RemoveSceneNodeMessage":
                for key in [k for k in self._nodes if k == name or k.startswith(name + "/")]:
                    del self._nodes[key]
            elif kind == "SetSceneNodeVisibilityMessage":
                if name in self._nodes:
                    self._nodes[name]["visible"] = bool(m.get("visible"))
            elif "props" in m and not kind.startswith("Set"):
                props = m.get("props") or {}
                self._nodes[name] = {"type": kind, "visible": bool(props.get("visible", True)),
                                     "text": props.get("text", "")}

    def nodes(self) -> dict[str, dict]:
        return dict(self._nodes)

    def shown(self, name: str) -> bool:
        """Whether ``name`` and every ancestor exist and are visible."""
        parts = name.strip("/").split("/")
        for k in range(1, len(parts) + 1):
            node = self._nodes.get("/" + "/".join(parts[:k]))
            if node is not None and not node["visible"]:
                return False
        return name in self._nodes

    def labels(self) -> list[str]:
        """Texts of the labels that are shown."""
        return [n["text"] for name, n in self._nodes.items() if n["type"] == "LabelMessage" and self.shown(name)]


PHONE_SHEET = """() => {
    for (const p of document.querySelectorAll('.mantine-Paper-root')) {
        if (getComputedStyle(p).position !== 'fixed') continue;
        const h = [...p.querySelectorAll('div')].find(d => d.style.cursor === 'pointer' && d.style.height === '3.5em');
        if (!h) continue;
        const b = p.getBoundingClientRect(), hb = h.getBoundingClientRect();
        return {top: b.top, bottom: b.bottom, left: b.left, height: b.height, bar: hb.height, text: h.innerText,
                viewport: innerHeight};
    }
    return null;
}"""
"""JavaScript: viser's phone bottom sheet ({top, bottom, height, bar (its handle's height), text, viewport}) or null."""


def open_phone_sheet(page) -> None:
    """On a phone: wait for the sheet to close after load (app.page_scripts does it once), then tap
    its bar until it is open."""
    page.wait_for_function(f"() => {{ const s = ({PHONE_SHEET})(); return s !== null && s.height <= s.bar + 12 "
                           "&& s.text.includes('Connected'); }", timeout=TIMEOUT_MS)
    page.get_by_text("Connected", exact=True).first.click(force=True, timeout=TIMEOUT_MS)
    page.wait_for_function(f"() => {{ const s = ({PHONE_SHEET})(); return s !== null && s.height > 3 * s.bar; }}",
                           timeout=TIMEOUT_MS)
