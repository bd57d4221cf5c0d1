"""Step text (Markdown with ``$...$`` / ``$$...$$`` math) -> HTML with MathML, for ``gui.add_html``.

Math is cut out before Markdown runs (so ``_`` and ``*`` inside formulas stay math), converted
to MathML (``robots.printing`` when it offers ``latex_to_mathml``, else ``latex2mathml``), and put
back.  Raw HTML in the Markdown is escaped: lesson text cannot inject scripts.

>>> html = to_html("The twist $\\\\alpha_1 = 90^\\\\circ$ is **not** zero.")
>>> "<math" in html and "<strong>not</strong>" in html
True
"""

from __future__ import annotations

import html as _html
import re
from functools import lru_cache

__all__ = ["MathError", "math_to_mathml", "split_math", "to_html"]


class MathError(ValueError):
    """Math in a text that is not closed or does not convert."""


#: OpenType MATH fonts (stretchy brackets in Chromium's MathML), system-installed, never downloaded.
MATH_FONTS = "'DejaVu Math TeX Gyre', 'STIX Two Math', 'Latin Modern Math', math"
_MATH = re.compile(r"(?<!\\)\$\$(.+?)(?<!\\)\$\$|(?<!\\)\$(.+?)(?<!\\)\$", re.DOTALL)


def split_math(text: str) -> list[tuple[str, str]]:
    """[("text" | "inline" | "display", piece), ...]; raises :class:`MathError` on an unclosed $.

    >>> split_math("a $x$ b $$y$$")
    [('text', 'a '), ('inline', 'x'), ('text', ' b '), ('display', 'y')]
    """
    out: list[tuple[str, str]] = []
    pos = 0
    for m in _MATH.finditer(text):
        if m.start() > pos:
            out.append(("text", text[pos:m.start()]))
        out.append(("display", m.group(1)) if m.group(1) is not None else ("inline", m.group(2)))
        pos = m.end()
    rest = text[pos:]
    if re.search(r"(?<!\\)\$", rest):
        line = text[:pos].count("\n") + rest[: re.search(r"(?<!\\)\$", rest).start()].count("\n") + 1
        raise MathError(f"unclosed $ in the text (line {line} of the text)")
    if rest:
        out.append(("text", rest))
    return out


@lru_cache(maxsize=4096)
def math_to_mathml(latex: str, display: bool = False) -> str:
    """``<math>`` markup for one LaTeX formula; raises :class:`MathError`."""
    try:
        from robots import printing  # type: ignore[attr-defined]

        convert = getattr(printing, "latex_to_mathml", None)
    except ImportError:
        convert = None
    try:
        if convert is not None:
            out = convert(latex, display=display)
        else:
            import latex2mathml.converter

            out = latex2mathml.converter.convert(latex, display="block" if display else "inline")
    except Exception as exc:  # noqa: BLE001 - any converter failure is a content error
        raise MathError(f"cannot convert the math ${latex[:60]}$ to MathML: {exc}") from None
    if "style=" not in out.split(">", 1)[0]:
        out = out.replace("<math", f'<math style="font-family: {MATH_FONTS}"', 1)
    return out


def to_html(text: str) -> str:
    """HTML for ``gui.add_html``: Markdown (CommonMark, tables) with math as MathML."""
    pieces = split_math(text)
    maths: list[str] = []
    buf = []
    for kind, piece in pieces:
        if kind == "text":
            buf.append(piece)
        else:
            maths.append(math_to_mathml(piece.strip(), display=kind == "display"))
            token = f"MATHPLACEHOLDER{len(maths) - 1}X"
            buf.append(f"\n\n{token}\n\n" if kind == "display" else token)
    body = _markdown("".join(buf))
    body = re.sub(r"<p>\s*(MATHPLACEHOLDER\d+X)\s*</p>", r"\1", body)
    return re.sub(r"MATHPLACEHOLDER(\d+)X", lambda m: maths[int(m.group(1))], body)


def _markdown(text: str) -> str:
    try:
        from markdown_it import MarkdownIt
    except ImportError:  # plain paragraphs, escaped
        return "".join(f"<p>{_html.escape(p.strip())}</p>" for p in text.split("\n\n") if p.strip())
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    return md.render(text)
