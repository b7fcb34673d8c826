"""User text at the API's edge: names that other people's browsers and files will show.

Scene names, obstacle ids and kinds, units, uploaded file names and the opaque ids of
headers (``X-Request-Id``, ``X-Camtrack-Session``) are limited in length and to printable
characters (``str.isprintable``: no control characters, no bidirectional overrides or
other format characters, no line or paragraph separators). A scene description may hold
line breaks and tabs, nothing else unprintable. What fails is a :class:`LimitError`
naming the field (422). Escaping for HTML, CSV or a 3D label is the renderer's job; this
only keeps what can be stored and echoed small and plain.
"""

from __future__ import annotations

from typing import Any

from app.errors import LimitError
from camtrack.errors import prefixed
from camtrack.scene import Scene

__all__ = ["MAX_DESCRIPTION_CHARS", "MAX_HEADER_ID_CHARS", "check_header_id", "check_name", "check_scene_text"]

MAX_DESCRIPTION_CHARS = 10_000
MAX_HEADER_ID_CHARS = 128
_DESCRIPTION_EXTRA = str.maketrans("", "", "\n\r\t")


def check_name(value: Any, where: str, max_chars: int, *, allow_empty: bool = True) -> None:
    """``value`` is a printable string of at most ``max_chars`` characters.

    Raises
    ------
    LimitError
        At ``where``, saying what is wrong (the value itself is not echoed).
    """
    if not isinstance(value, str):
        raise LimitError(where, "must be a string")
    if len(value) > max_chars:
        raise LimitError(where, f"{len(value)} characters, more than the limit of {max_chars}")
    if not value and not allow_empty:
        raise LimitError(where, "must not be empty")
    if not value.isprintable():
        bad = next(c for c in value if not c.isprintable())
        raise LimitError(where, f"unprintable character U+{ord(bad):04X} at position {value.index(bad)}: "
                                "names take printable characters only")


def check_scene_text(scene: Scene, max_chars: int, where: str = "") -> None:
    """The names of a parsed scene: its name, units, description, obstacle ids and kinds.

    ``where`` prefixes the fields (``"scene"`` for a plan request's inline scene).
    """
    check_name(scene.name, prefixed(where, "name"), max_chars)
    check_name(scene.units, prefixed(where, "units"), 32)
    desc = scene.description
    if len(desc) > MAX_DESCRIPTION_CHARS:
        raise LimitError(prefixed(where, "description"),
                         f"{len(desc)} characters, more than the limit of {MAX_DESCRIPTION_CHARS}")
    check_name(desc.translate(_DESCRIPTION_EXTRA), prefixed(where, "description"), MAX_DESCRIPTION_CHARS)
    for i, o in enumerate(scene.obstacles):
        check_name(o.id, prefixed(where, f"obstacles[{i}].id"), max_chars)
        if o.kind is not None:
            check_name(o.kind, prefixed(where, f"obstacles[{i}].kind"), 64)


def check_header_id(value: str | None, header: str) -> str | None:
    """An opaque id sent in ``header``: printable ASCII without spaces, at most
    :data:`MAX_HEADER_ID_CHARS` characters; ``None`` (or empty) stays ``None``."""
    if not value:
        return None
    if len(value) > MAX_HEADER_ID_CHARS or not value.isascii() or not value.isprintable() or " " in value:
        raise LimitError(header.lower(), f"must be at most {MAX_HEADER_ID_CHARS} printable ASCII characters "
                                         "without spaces", source="header")
    return value
