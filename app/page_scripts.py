"""The little JavaScript the page runs for us: scrolling into view, the 3D view's 40 %, the followed tab.

viser cannot scroll the page or limit a docked panel's width from the server, and the markup of
``gui.add_html`` is set as innerHTML, where a ``<script>`` would not run; an image that fails to
load does run its ``onerror`` handler.  :func:`on_mount` wraps a snippet that way; it runs each
time the element is (re)mounted, with the image's own scope in front of ``window``'s (an inline
handler's scope chain: say ``window.addEventListener``, not ``addEventListener``).

:data:`CANVAS_GUARD` keeps the 3D view at least :data:`MIN_CANVAS_SHARE` of the window width
whatever the user drags (issue 10).  It relies on viser 1.1's dock markup (not an API):
``[data-dock-region=left|right]`` are the docked regions and ``[data-dock-region-resize=edge]`` the
grips on their inner edges, whose drag reads ``clientX`` of the window's ``pointermove`` events.

* While a grip is dragged, a capturing ``pointermove`` listener clamps the event's ``clientX`` so
  that the dragged region never grows past ``(1 - MIN_CANVAS_SHARE) * innerWidth`` minus the other
  region (viser's own handler then sees the clamped position: the seam stops at the limit).
* When the regions already take more (a window made narrower, a wide panel width set by the
  server), the guard narrows them by the same drag viser's grips do (a synthetic press, move and
  release on the grip), each in proportion, so the canvas is back at its share.
* On a phone (viser's mobile breakpoint, 36em) the panels are one bottom sheet, open at first and
  up to 60 % of the height: the guard closes it once when the page loads, so the arm is in full view
  with the sheet's bar peeking at the bottom; a tap on the bar opens it (viser's own toggle).

``tests/browser/test_layout_browser.py`` drags the notebook's edge and checks the canvas.

The server keeps which notebook tab each page shows (``Session.shown_tab``: work for a tab nobody
sees can wait), and presenter mode makes followers show the presenter's tab (Lesson / Derivation /
Matrices ...).  viser 1.1 has no server-side call that selects a panel's tab, and the server never
hears which tab a person clicked, so both halves run in the page:

* :func:`report_tab_html` (every page): every 0.25 s it looks at the notebook's tab strip and,
  when another tab became the selected one, writes its title into a viser text field the way
  typing does (React's ``input`` event), so viser sends it to the server like any edit;
  :func:`hidden_field_css` hides that field's row.  The presenter's is shared with every follower.
* :func:`select_tab_html` (a follower's page): selects the tab with that title the way the keyboard
  does (Enter on the tab), retrying for up to 10 s while the page is still being built.

What the tab scripts rely on (viser 1.1.1, ``client/src/dock/TabGroupFrame.tsx``,
``components/common.tsx``): a panel's tab strip is a ``[role=tablist]`` whose ``[role=tab]``
children carry ``aria-selected`` and a ``title`` attribute = the tab's title; Enter on a tab
activates it (``tabListKeyDown`` -> ``activateTab``); a text field's ``<label for=UUID>`` sits in a
``.mantine-Flex-root`` row beside its ``<input>``, and that row's outer ``div`` is the field's box.
The notebook's strip is the one holding the ``anchor`` tab (the Lesson view's, the notebook's
first).  On a viser laid out differently the scripts find nothing and do nothing (no console
error): followers just keep their own tab.  ``tests/browser/test_classroom_browser.py`` checks
them in Chromium.

This is the one module of app/ with JavaScript that knows viser's page (written for viser
:data:`VISER_VERSION`); nothing else may depend on viser's DOM.

>>> on_mount("console.log(1)").startswith("<img")
True
>>> "Derivation" in select_tab_html("Derivation", 3) and "onerror" in select_tab_html("Derivation", 3)
True
"""

from __future__ import annotations

import html
import json
import math

__all__ = ["CANVAS_GUARD", "MIN_CANVAS_SHARE", "SEND_GUARD", "SOFTWARE_RENDERERS", "VISER_VERSION", "hidden_field_css",
           "on_mount", "parse_canvas_report", "report_pixel_ratio_html", "report_tab_html", "scroll_into_view",
           "select_tab_html"]

VISER_VERSION = "1.1.1"
"""The viser version these scripts were written for and tested with."""

MIN_CANVAS_SHARE = 0.4
"""The 3D view keeps at least this share of the window width (the two docked regions share the rest)."""


def on_mount(js: str) -> str:
    """Markup that runs ``js`` when the browser mounts it (an invisible image that fails to load;
    ``this`` is the image)."""
    return (f"<img alt='' src='data:image/gif;base64,AA' style='display:none' "
            f"onerror=\"{html.escape(js, quote=True)}\">")


def scroll_into_view(selector: str | None = None) -> str:
    """Markup that scrolls its parent (or the element matching CSS ``selector``) into view, nearest edge.

    >>> 'scrollIntoView' in scroll_into_view('#dh-step-3')
    True
    """
    target = "this.parentNode" if selector is None else f"document.querySelector('{selector}')"
    return on_mount(f"{target} && {target}.scrollIntoView({{block:'nearest'}})")


_GUARD_JS = """
if (window.dhCanvasGuard) return;
window.dhCanvasGuard = true;
const KEEP = %(share)s;
const region = e => document.querySelector('[data-dock-region=' + e + ']');
const width = e => { const r = region(e); return r ? r.getBoundingClientRect().width : 0; };
const other = e => e === 'left' ? 'right' : 'left';
const most = e => (1 - KEEP) * window.innerWidth - width(other(e));
let drag = null;
window.addEventListener('pointerdown', ev => {
  const grip = ev.target.closest ? ev.target.closest('[data-dock-region-resize]') : null;
  drag = grip ? {edge: grip.dataset.dockRegionResize, x0: ev.clientX, w0: width(grip.dataset.dockRegionResize),
                 id: ev.pointerId} : null;
}, true);
window.addEventListener('pointermove', ev => {
  if (!drag || ev.pointerId !== drag.id) return;
  const sign = drag.edge === 'left' ? 1 : -1, limit = most(drag.edge);
  if (drag.w0 + sign * (ev.clientX - drag.x0) <= limit) return;
  Object.defineProperty(ev, 'clientX', {value: drag.x0 + sign * (Math.max(limit, 0) - drag.w0)});
}, true);
const end = ev => { if (drag && ev.pointerId === drag.id) drag = null; };
window.addEventListener('pointerup', end, true);
window.addEventListener('pointercancel', end, true);
const resize = (edge, to) => {
  const grip = document.querySelector('[data-dock-region-resize=' + edge + '] > div');
  if (!grip || drag) return;
  const b = grip.getBoundingClientRect(), x = b.left + b.width / 2, y = b.top + b.height / 2;
  const dx = (edge === 'left' ? 1 : -1) * (to - width(edge)), id = 9071;
  const opts = x => ({bubbles: true, cancelable: true, composed: true, pointerId: id, isPrimary: true,
                      button: 0, buttons: 1, clientX: x, clientY: y, pointerType: 'mouse'});
  grip.dispatchEvent(new PointerEvent('pointerdown', opts(x)));
  window.dispatchEvent(new PointerEvent('pointermove', opts(x + dx)));
  window.dispatchEvent(new PointerEvent('pointerup', {...opts(x + dx), buttons: 0}));
};
let fitting = 0;
const fit = () => {
  const l = width('left'), r = width('right'), room = (1 - KEEP) * window.innerWidth;
  if (l + r <= room + 1) { fitting = 0; return; }
  if (++fitting > 20) return;
  const f = room / (l + r);
  if (l > 0) resize('left', Math.floor(l * f));
  if (r > 0) resize('right', Math.floor(r * f));
};
let due = null;
const soon = () => { if (due === null) due = setTimeout(() => { due = null; fit(); }, 150); };
window.addEventListener('resize', () => { fitting = 0; soon(); });
const watch = new ResizeObserver(soon);
const attach = () => { for (const e of ['left', 'right']) { const r = region(e); if (r && !r.dhWatched) {
  r.dhWatched = true; watch.observe(r); } } };
new MutationObserver(attach).observe(document.body, {childList: true, subtree: true});
attach();
soon();
const handle = () => { for (const p of document.querySelectorAll('.mantine-Paper-root')) {
  if (getComputedStyle(p).position !== 'fixed') continue;
  const h = [...p.querySelectorAll('div')].find(d => d.style.cursor === 'pointer' && d.style.height === '3.5em');
  if (h) return h; } return null; };
if (window.matchMedia('(max-width: 36em)').matches) { const h = handle(); if (h) h.click(); }
"""

CANVAS_GUARD = on_mount("(() => {" + " ".join(
    line.strip() for line in _GUARD_JS.strip().splitlines()) % {"share": MIN_CANVAS_SHARE} + "})()")
"""Markup that installs the canvas guard once per page (see the module docstring); harmless when
mounted again (it checks ``window.dhCanvasGuard``)."""


# ------------------------------------------------------------------ no edit lost on the way to the server

_SEND_JS = """
if (window.dhSendGuard) return;
window.dhSendGuard = true;
const sent = new Map(), touched = new Map();
const hook = () => { const m = window.__viserMutable;
  if (!m || typeof m.sendMessage !== 'function' || m.sendMessage.dhWrapped) return;
  const send = m.sendMessage;
  const wrapped = msg => { if (msg && msg.type === 'GuiUpdateMessage' && msg.updates && 'value' in msg.updates)
    sent.set(msg.uuid, msg.updates.value); return send(msg); };
  wrapped.dhWrapped = true; m.sendMessage = wrapped; };
const rowOf = t => { let f = t && t.closest ? t.closest('.mantine-Flex-root') : null;
  while (f) { const l = f.querySelector('label[for]'); if (l) return [l.htmlFor, f];
    f = f.parentElement ? f.parentElement.closest('.mantine-Flex-root') : null; } return null; };
const shown = row => { const thumb = row.querySelector('[role=slider]');
  if (thumb) { const v = parseFloat(thumb.getAttribute('aria-valuenow')); return Number.isFinite(v) ? v : undefined; }
  const box = row.querySelector('input[type=checkbox]'); if (box) return box.checked;
  const text = row.querySelector('textarea, input.mantine-TextInput-input, input.mantine-Select-input');
  return text ? text.value : undefined; };
const typed = (t, row) => { if (t.type === 'checkbox') return t.checked;
  if (row.querySelector('[role=slider]')) { const v = parseFloat(t.value); return Number.isFinite(v) ? v : undefined; }
  if (t.tagName === 'TEXTAREA' || (t.classList && t.classList.contains('mantine-TextInput-input'))) return t.value;
  return undefined; };
const same = (a, b) => typeof a === 'number' && typeof b === 'number' ?
  Math.abs(a - b) <= 1e-9 * Math.max(1, Math.abs(b)) : a === b;
const flush = except => { const m = window.__viserMutable; if (!m || typeof m.sendMessage !== 'function') return;
  for (const [uuid, e] of [...touched]) { if (uuid === except) continue; touched.delete(uuid);
    const now = e.row.isConnected ? shown(e.row) : undefined;
    if (now === undefined) continue;
    const v = e.want !== undefined ? e.want : now;
    if (e.want !== undefined ? !same(now, v) : same(e.before, now)) continue;
    if (sent.has(uuid) && same(sent.get(uuid), v)) continue;
    m.sendMessage({type: 'GuiUpdateMessage', uuid: uuid, updates: {value: v}}); } };
let due = null;
const later = () => { clearTimeout(due); due = setTimeout(() => { hook(); flush(null); }, 150); };
const seen = ev => { hook(); const found = rowOf(ev.target); flush(found ? found[0] : null);
  if (found) { const [uuid, row] = found, old = touched.get(uuid);
    const want = ev.type === 'input' || ev.type === 'change' ? typed(ev.target, row) : undefined;
    if (want !== undefined) touched.set(uuid, {row: row, want: want});
    else if (!old) touched.set(uuid, {row: row, before: shown(row)}); }
  later(); };
for (const type of ['pointerdown', 'keydown', 'input', 'change']) window.addEventListener(type, seen, true);
"""

SEND_GUARD = on_mount("(() => {" + " ".join(line.strip() for line in _SEND_JS.strip().splitlines()) + "})()")
"""Markup that makes sure every edit reaches the server (see below); harmless when mounted again.

viser 1.1's page sends the edits of one panel through one 50 ms throttle that keeps only the
latest message (``client/src/ControlPanel/Generated.tsx``, ``WebsocketUtils.ts``): a value set in
one input less than 50 ms after another input's was shown on the page and never sent, so the arm
stayed where the server had it while the box showed the new number (typing six joint angles in a
row, or an answer followed at once by Check).  The guard wraps ``window.__viserMutable.sendMessage``
(which viser exposes for tests) to note the last value sent per input, remembers the inputs the
person touched, and before any next action (a press, a key, an edit elsewhere: in the capture
phase, so before viser's own handler) and 150 ms after the last one, sends the shown value of a
touched input whose last sent value differs, in the order they were made.  Sliders (the thumb's
``aria-valuenow``), checkboxes, text fields, text areas and dropdowns; a row is the
``.mantine-Flex-root`` holding the input's ``<label for=UUID>``.  An input that was never sent
(the server's own values) is left alone.  Checked by
``tests/browser/test_app_browser.py::test_six_joint_angles_typed_in_a_row_all_reach_the_arm``."""


# ------------------------------------------------------------------ the followed notebook tab

_TABS = ("const tabs = [...document.querySelectorAll('[role=tablist]')]"
         ".filter(s => [...s.querySelectorAll('[role=tab]')].some(t => t.title === A))"
         ".flatMap(s => [...s.querySelectorAll('[role=tab]')]);")
"""JavaScript: ``tabs``, every tab button of the strip(s) holding the anchor tab ``A``."""

_TYPE_INTO_FIELD = (" const label = document.querySelector('label[for=\"' + CSS.escape(st.uuid) + '\"]');"
                    " const row = label && label.closest('.mantine-Flex-root');"
                    " const input = row && row.querySelector('input');"
                    " if (!input) return;"   # not rendered yet: the next tick tries again
                    " Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set.call(input, VALUE);"
                    " input.dispatchEvent(new Event('input', {bubbles: true}));")
"""JavaScript: type ``VALUE`` into the hidden text field whose wire id is ``st.uuid``, as typing would
(React's ``input`` event: viser sends it to the server like any edit); returns when it is not there yet."""

_REPORT = ("if (!window.__dhTabReport) { window.__dhTabReport = {last: null}; setInterval(() => {"
           " const st = window.__dhTabReport; const A = st.anchor; " + _TABS +
           " const on = tabs.filter(t => t.getAttribute('aria-selected') === 'true').map(t => t.title);"
           " const title = on.find(t => !(st.seen || []).includes(t)) || (st.last === null ? on[0] : undefined);"
           " if (title === undefined || title === st.last) { st.seen = on; return; }"
           + _TYPE_INTO_FIELD.replace("VALUE", "title") +
           " st.last = title; st.seen = on;"
           " }, 250); }"
           " window.__dhTabReport.uuid = {uuid}; window.__dhTabReport.anchor = {anchor}; window.__dhTabReport.last = null;")

_SELECT = ("const want = {title}, A = {anchor}; let tries = 0; const go = () => {"
           " if (window.__dhTabWant !== {nonce}) return; " + _TABS +
           " const tab = tabs.find(t => t.title === want);"
           " if (tab) { if (tab.getAttribute('aria-selected') === 'true') { window.__dhTabDone = {nonce}; return; }"
           " tab.dispatchEvent(new KeyboardEvent('keydown', {key: 'Enter', bubbles: true, cancelable: true}));"
           " if (++tries > 5) return; }"
           " else if (++tries > 50) return;"
           " setTimeout(go, 200); };"
           " if (window.__dhTabDone !== {nonce}) { window.__dhTabWant = {nonce}; go(); }")
"""(A request runs once: markup that viser mounts again, e.g. a re-opened panel, does not re-select.)"""


def report_tab_html(uuid: str, anchor: str) -> str:
    """A page's reporter: the title of the notebook tab selected there goes into the
    (hidden) text field whose wire id is ``uuid``, each time another tab is selected (and once at
    the start).  ``anchor``: a tab title of the notebook's strip."""
    js = _REPORT.replace("{uuid}", json.dumps(uuid)).replace("{anchor}", json.dumps(anchor))
    return on_mount(js)


_RATIO = ("const st = window.__dhRatioReport = window.__dhRatioReport || {last: null};"
          " st.uuid = {uuid}; st.last = null;"
          " if (!st.timer) st.timer = setInterval(() => {"
          " const c = [...document.querySelectorAll('canvas')].reduce((a, b) => !a || b.width > a.width ? b : a, null);"
          " if (!c || !c.clientWidth) return;"
          " if (st.soft === undefined) { st.soft = false;"  # a context of its own: never the viewer's canvas
          " const gl = document.createElement('canvas').getContext('webgl'); if (gl) {"
          " const info = gl.getExtension('WEBGL_debug_renderer_info');"
          " const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER)).toLowerCase();"
          " st.soft = SOFTWARE.some(s => name.includes(s));"
          " const lose = gl.getExtension('WEBGL_lose_context'); if (lose) lose.loseContext(); } }"
          " const ratio = String(Math.round(1000 * c.width / c.clientWidth) / 1000) + (st.soft ? ' software' : '');"
          " if (ratio === st.last) return;"
          + _TYPE_INTO_FIELD.replace("VALUE", "ratio") + " st.last = ratio; }, 500);")


SOFTWARE_RENDERERS = ("swiftshader", "llvmpipe", "softpipe", "software")
"""Words in a WebGL renderer's name that mean it draws on the CPU (the ones viser's own "Software
WebGL rendering detected" notice looks for)."""


def report_pixel_ratio_html(uuid: str) -> str:
    """A page's reporter of the 3D canvas' pixel ratio (its drawing buffer's width over its CSS
    width: viser's camera reports the canvas size in buffer pixels, and viser caps and lowers the
    ratio under load, so it is not ``window.devicePixelRatio``), written into the (hidden) text
    field ``uuid`` as typing would, once the canvas is there and whenever it changes; checked
    every 0.5 s.  The ratio is followed by `` software`` when the page's WebGL renderer is one of
    :data:`SOFTWARE_RENDERERS`: "1.5" or "1 software", see :func:`parse_canvas_report`.  The
    renderer is read once, from a throw-away context of its own (asking the viewer's canvas could
    make its context before viser does, with other attributes), then released.

    >>> "clientWidth" in report_pixel_ratio_html("abc")
    True
    """
    return on_mount(_RATIO.replace("{uuid}", json.dumps(uuid)).replace("SOFTWARE", json.dumps(SOFTWARE_RENDERERS)))


def parse_canvas_report(text: str) -> tuple[float, bool] | None:
    """(pixel ratio, drawn in software) from a report of :func:`report_pixel_ratio_html`; None if
    it is not one (a ratio outside 0.25..8 included).

    >>> parse_canvas_report("1.5"), parse_canvas_report("1 software"), parse_canvas_report("x")
    ((1.5, False), (1.0, True), None)
    """
    words = text.split()
    try:
        ratio = float(words[0]) if words else math.nan
    except ValueError:
        return None
    if not (math.isfinite(ratio) and 0.25 <= ratio <= 8.0):
        return None
    return ratio, "software" in words[1:]


def select_tab_html(title: str, nonce: int, anchor: str = "Lesson") -> str:
    """A follower page's selector: select the notebook tab titled ``title`` (nothing if there is
    none).  ``nonce``: a new number for every request (the same markup would not run again; a newer
    request stops an older one's retries)."""
    js = (_SELECT.replace("{title}", json.dumps(title)).replace("{anchor}", json.dumps(anchor))
          .replace("{nonce}", str(int(nonce))))
    return on_mount(js)


def hidden_field_css(uuid: str) -> str:
    """A ``<style>`` that hides the row (box) of the viser field whose label points at ``uuid``;
    the field stays in the page, so a script can still type into it."""
    uuid = "".join(ch for ch in uuid if ch.isalnum() or ch in "-_")  # (no escaping inside <style>)
    return ("<style>div:has(> .mantine-Flex-root > div > p > label[for=\"" + uuid + "\"])"
            "{display:none!important}</style>")
