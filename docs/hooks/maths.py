"""MkDocs hook: maths rendered to MathML when the site is built, so pages need no script.

``pymdownx.arithmatex`` (``generic: true``) marks ``$...$`` as ``<span class="arithmatex">\\(...\\)</span>``
and ``$$...$$`` as ``<div class="arithmatex">\\[...\\]</div>``; this hook replaces each with the
MathML that ``latex2mathml`` makes of it. Browsers render MathML natively (Chromium 109+, Firefox,
Safari), so the site loads no maths script or font from anywhere.
"""

from __future__ import annotations

import html
import re

from latex2mathml.converter import convert

_INLINE = re.compile(r'<span class="arithmatex">\\\((.*?)\\\)</span>', re.S)
_BLOCK = re.compile(r'<div class="arithmatex">\\\[(.*?)\\\]</div>', re.S)


def _mathml(tex: str, display: str) -> str:
    return convert(html.unescape(tex).strip(), display=display)


def on_page_content(content: str, **kwargs) -> str:
    content = _BLOCK.sub(lambda m: f'<div class="arithmatex">{_mathml(m.group(1), "block")}</div>', content)
    return _INLINE.sub(lambda m: f'<span class="arithmatex">{_mathml(m.group(1), "inline")}</span>', content)
