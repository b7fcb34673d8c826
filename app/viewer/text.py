"""User text in viser's markdown: data, never markup.

viser renders markdown with raw HTML enabled, so a scene named ``<img src=x onerror=...>``
or ``[x](javascript:...)`` would run in every viewer. :func:`md_text` escapes HTML's
special characters as entities and markdown's punctuation with backslashes, so the text
shows exactly as written and nothing in it can open a tag, a link or a code span.
"""

from __future__ import annotations

__all__ = ["md_text", "plain"]

_HTML = {"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;"}
_MD = set("\\`*_{}[]()#+-.!|~:=$")


def md_text(value: object, max_chars: int = 200) -> str:
    """``value`` as literal text inside viser markdown (cut at ``max_chars``)."""
    text = str(value)
    if len(text) > max_chars:
        text = text[: max_chars - 1] + "…"
    out = []
    for ch in text:
        if ch in _HTML:
            out.append(_HTML[ch])
        elif ch in _MD:
            out.append("\\" + ch)
        elif ch in "\r\n\t":
            out.append(" ")
        else:
            out.append(ch)
    return "".join(out)


def plain(value: object, max_chars: int = 120) -> str:
    """``value`` for a plain-text place (a GUI label, a notification): one line, cut."""
    text = " ".join(str(value).split())
    return text if len(text) <= max_chars else text[: max_chars - 1] + "…"
