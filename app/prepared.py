"""Prepared scenes: parsed once, prepared once, found again by their content.

A plan request may carry its scene inline, and the page or an API client sends the same
scene again and again. :class:`SceneCache` keeps parsed, validated scenes by a hash of
their content (the raw document with sorted keys, so member order does not matter; or a
stored plan's scene document), so a repeated inline scene costs what a ``scene_id`` does:
no parsing, no validation, and none of the preparation that :func:`prepare` does once per
scene (the union of the obstacles, the edge grids of the compiled legality kernels). A
:class:`camtrack.Scene` caches that work on itself; :func:`prepare` runs it up front, so
it is timed as its own stage and not inside the search.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import orjson

from camtrack.scene import Scene

__all__ = ["CachedScene", "SceneCache", "content_key", "prepare"]

_KINDS = ("motion", "view", "any")


@dataclass(frozen=True)
class CachedScene:
    """A parsed scene and its document as stored with each plan made on it (JSON text)."""

    scene: Scene
    doc_json: str


def content_key(raw: object) -> str | None:
    """The content hash of a raw JSON value (sorted keys); None when it cannot be hashed."""
    try:
        return hashlib.sha256(orjson.dumps(raw, option=orjson.OPT_SORT_KEYS)).hexdigest()
    except (TypeError, orjson.JSONEncodeError):
        return None


class SceneCache:
    """A thread-safe LRU of :class:`CachedScene` by content key (``size`` entries; 0 keeps none).

    Parameters
    ----------
    size : int
    on_lookup : callable, optional
        Called with ``"hit"`` or ``"miss"`` (the metrics' counter).
    """

    def __init__(self, size: int, on_lookup: Callable[[str], None] | None = None) -> None:
        self.size = size
        self._entries: OrderedDict[str, CachedScene] = OrderedDict()
        self._lock = threading.Lock()
        self._on_lookup = on_lookup or (lambda _r: None)

    def get(self, key: str | None) -> CachedScene | None:
        if key is None:
            return None
        with self._lock:
            entry = self._entries.get(key)
            if entry is not None:
                self._entries.move_to_end(key)
        self._on_lookup("hit" if entry is not None else "miss")
        return entry

    def put(self, key: str | None, entry: CachedScene) -> CachedScene:
        if key is None or self.size <= 0:
            return entry
        with self._lock:
            self._entries[key] = entry
            self._entries.move_to_end(key)
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)
        return entry

    def scene_of_doc(self, doc_json: str) -> Scene:
        """A stored scene document (a plan's inline scene), parsed once."""
        key = "doc:" + hashlib.sha256(doc_json.encode()).hexdigest()
        entry = self.get(key)
        if entry is None:
            entry = self.put(key, CachedScene(Scene.from_dict(orjson.loads(doc_json)), doc_json))
        return entry.scene


def prepare(scene: Scene) -> None:
    """Build what planning ``scene`` needs before the search: the edge grids (once per
    scene) and the prepared obstacle unions (once per scene and thread)."""
    for kind in _KINDS:
        scene.edge_grid(kind)
    _ = scene.motion_geometry, scene.view_geometry, scene.any_geometry
