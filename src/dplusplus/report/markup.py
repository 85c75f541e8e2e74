"""Markdown to a self-contained HTML page.

Python-Markdown (the ``report`` extra) renders the page, with its ``tables``
extension; images are embedded as base64 so the page stands alone.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

_STYLE = """body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em;line-height:1.4}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:2px 8px;text-align:right}
th{background:#eee}img{max-width:100%;border:1px solid #ddd}code{background:#f4f4f4}"""


def _embed(body: str, base: Path) -> str:
    def sub(m: re.Match[str]) -> str:
        src = m.group(1)
        f = base / src
        if src.startswith(("data:", "http:", "https:")) or not f.is_file():
            return m.group(0)
        return f'src="data:image/png;base64,{base64.b64encode(f.read_bytes()).decode("ascii")}"'

    return re.sub(r'src="([^"]+)"', sub, body)


def to_html(md: str, title: str, base: Path) -> str:
    """A whole HTML page for ``md``, its images (relative to ``base``) embedded."""
    import markdown  # a dependency, imported only here: the rest of the package does without it

    body = markdown.markdown(md, extensions=["tables"])
    return (
        f'<!DOCTYPE html>\n<html><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f"<style>{_STYLE}</style></head><body>\n{_embed(body, base)}\n</body></html>\n"
    )
