"""THE ONE MODULE WITH JAVASCRIPT THAT KNOWS viser's PAGE (written for viser 1.1.1's dock client).

Presenter mode makes followers show the presenter's notebook tab (Lesson / Derivation / Matrices
...).  viser 1.1 has no server-side call that selects a panel's tab, and the server never hears
which tab a person clicked, so both halves run in the page.  Nothing else in app/ may depend on
viser's DOM; each piece is an ``add_html`` snippet whose hidden broken image runs a little script
from its ``onerror`` (``<script>`` does not run in markup set as innerHTML):

* :func:`report_tab_html` (the presenter's page): every 0.25 s it looks at the notebook's tab
  strip and, when another tab became the selected one, writes its title into a viser text field
  the way typing does (React's ``input`` event), so viser sends it to the server like any edit;
  :func:`hidden_field_css` hides that field's row.  The server shares the title with every follower.
* :func:`select_tab_html` (a follower's page): selects the tab with that title the way the keyboard
  does (Enter on the tab), retrying for up to 10 s while the page is still being built.

What the scripts rely on (viser 1.1.1, ``client/src/dock/TabGroupFrame.tsx``,
``components/common.tsx``): a panel's tab strip is a ``[role=tablist]`` whose ``[role=tab]``
children carry ``aria-selected`` and a ``title`` attribute = the tab's title; Enter on a tab
activates it (``tabListKeyDown`` -> ``activateTab``); a text field's ``<label for=UUID>`` sits in a
``.mantine-Flex-root`` row beside its ``<input>``, and that row's outer ``div`` is the field's box.
The notebook's strip is the one holding the ``anchor`` tab (the Lesson view's, the notebook's
first).  On a viser laid out differently the scripts find nothing and do nothing (no console
error): followers just keep their own tab.  ``tests/browser/test_classroom_browser.py`` checks
them in Chromium.

>>> "Derivation" in select_tab_html("Derivation", 3) and "onerror" in select_tab_html("Derivation", 3)
True
>>> "d5e4" in report_tab_html("d5e4", "Lesson")
True
"""

from __future__ import annotations

import html
import json

__all__ = ["hidden_field_css", "report_tab_html", "select_tab_html"]

VISER_VERSION = "1.1.1"
"""The viser version these scripts were written for and tested with."""

_RUN = ("<img alt='' src='data:image/gif;base64,AA' style='display:none' data-n='{nonce}' "
        "onerror=\"{script}\">")

_TABS = ("const tabs = [...document.querySelectorAll('[role=tablist]')]"
         ".filter(s => [...s.querySelectorAll('[role=tab]')].some(t => t.title === A))"
         ".flatMap(s => [...s.querySelectorAll('[role=tab]')]);")
"""JavaScript: ``tabs``, every tab button of the strip(s) holding the anchor tab ``A``."""

_REPORT = ("if (!window.__dhTabReport) { window.__dhTabReport = {last: null}; setInterval(() => {"
           " const st = window.__dhTabReport; const A = st.anchor; " + _TABS +
           " const on = tabs.filter(t => t.getAttribute('aria-selected') === 'true').map(t => t.title);"
           " const title = on.find(t => !(st.seen || []).includes(t)) || (st.last === null ? on[0] : undefined);"
           " if (title === undefined || title === st.last) { st.seen = on; return; }"
           " const label = document.querySelector('label[for=\"' + CSS.escape(st.uuid) + '\"]');"
           " const row = label && label.closest('.mantine-Flex-root');"
           " const input = row && row.querySelector('input');"
           " if (!input) return;"   # not rendered yet: the next tick tries again
           " Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set.call(input, title);"
           " input.dispatchEvent(new Event('input', {bubbles: true})); st.last = title; st.seen = on;"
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


def _script(js: str) -> str:
    return html.escape(js, quote=True)


def report_tab_html(uuid: str, anchor: str) -> str:
    """The presenter page's reporter: the title of the notebook tab selected there goes into the
    (hidden) text field whose wire id is ``uuid``, each time another tab is selected (and once at
    the start).  ``anchor``: a tab title of the notebook's strip."""
    js = _REPORT.replace("{uuid}", json.dumps(uuid)).replace("{anchor}", json.dumps(anchor))
    return _RUN.format(nonce=0, script=_script(js))


def select_tab_html(title: str, nonce: int, anchor: str = "Lesson") -> str:
    """A follower page's selector: select the notebook tab titled ``title`` (nothing if there is
    none).  ``nonce``: a new number for every request (the same markup would not run again; a newer
    request stops an older one's retries)."""
    js = (_SELECT.replace("{title}", json.dumps(title)).replace("{anchor}", json.dumps(anchor))
          .replace("{nonce}", str(int(nonce))))
    return _RUN.format(nonce=int(nonce), script=_script(js))


def hidden_field_css(uuid: str) -> str:
    """A ``<style>`` that hides the row (box) of the viser field whose label points at ``uuid``;
    the field stays in the page, so a script can still type into it."""
    uuid = "".join(ch for ch in uuid if ch.isalnum() or ch in "-_")  # (no escaping inside <style>)
    return ("<style>div:has(> .mantine-Flex-root > div > p > label[for=\"" + uuid + "\"])"
            "{display:none!important}</style>")
