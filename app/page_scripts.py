"""The little JavaScript the page runs for us: scrolling something into view, and the 3D view's 40 %.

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

>>> on_mount("console.log(1)").startswith("<img")
True
"""

from __future__ import annotations

import html

__all__ = ["CANVAS_GUARD", "MIN_CANVAS_SHARE", "on_mount", "scroll_into_view"]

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
