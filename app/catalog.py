"""The scene catalogue: bundled scenes (read-only) and uploaded ones (in the store).

Parsed scenes are kept in a small LRU cache: a :class:`Scene` caches its prepared
geometry, so planning the same scene again skips that work.
"""

from __future__ import annotations

import re
import secrets
import threading
import unicodedata
from collections import OrderedDict

import orjson

from app.store import SceneRow, Store, as_utc, dumps, utcnow
from camtrack.scene import Scene

__all__ = ["SCENE_ID_PATTERN", "SceneCatalog", "slugify"]

SCENE_ID_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_-]{0,99}$"


def slugify(name: str, max_len: int = 40) -> str:
    text = unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode()
    slug = re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:max_len].strip("-")
    return slug or "scene"


class SceneCatalog:
    def __init__(self, store: Store, bundled: dict[str, Scene], cache_size: int = 64) -> None:
        self.store = store
        self.bundled = dict(bundled)
        self._cache: OrderedDict[str, Scene] = OrderedDict()
        self._cache_size = cache_size
        self._lock = threading.Lock()
        self._deletions = 0  # bumped by every delete: a read that raced one is not cached

    def is_bundled(self, scene_id: str) -> bool:
        return scene_id in self.bundled

    def get(self, scene_id: str) -> Scene | None:
        """A scene by id, or None (thread-safe; the planning request's ``scene_lookup``)."""
        if scene_id in self.bundled:
            return self.bundled[scene_id]
        with self._lock:
            sc = self._cache.get(scene_id)
            if sc is not None:
                self._cache.move_to_end(scene_id)
                return sc
            deletions = self._deletions
        row = self.store.get_scene(scene_id)
        if row is None:
            return None
        sc = Scene.from_dict(orjson.loads(row.doc))
        self._remember(scene_id, sc, deletions)
        return sc

    def _remember(self, scene_id: str, scene: Scene, deletions: int | None = None) -> None:
        if self._cache_size <= 0:
            return
        with self._lock:
            if deletions is not None and deletions != self._deletions:
                return  # a scene was deleted while this one was read: it may be the one
            self._cache[scene_id] = scene
            self._cache.move_to_end(scene_id)
            while len(self._cache) > self._cache_size:
                self._cache.popitem(last=False)

    def add(self, scene: Scene, source_format: str) -> SceneRow:
        """Store an uploaded scene under a new id: slug of its name + a random suffix."""
        base = slugify(scene.name)
        while True:
            sid = f"{base}-{secrets.token_hex(3)}"
            if sid not in self.bundled and self.store.get_scene(sid) is None:
                break
        row = SceneRow(id=sid, name=scene.name, created_at=utcnow(), source_format=source_format,
                       sha256=scene.sha256, obstacle_count=len(scene.obstacles), has_tour=scene.tour is not None,
                       bounds=dumps(list(scene.bounds)), doc=dumps(scene.to_dict()))
        self.store.add_scene(row)
        self._remember(sid, scene)
        return row

    def delete(self, scene_id: str) -> bool:
        deleted = self.store.delete_scene(scene_id)
        with self._lock:
            self._cache.pop(scene_id, None)
            self._deletions += 1
        return deleted

    def summaries(self) -> list[dict]:
        out = [bundled_summary(sid, sc) for sid, sc in self.bundled.items()]
        out += [row_summary(r) for r in self.store.list_scenes()]
        return out


def bundled_summary(sid: str, sc: Scene) -> dict:
    return {"id": sid, "name": sc.name, "bounds": list(sc.bounds), "obstacle_count": len(sc.obstacles),
            "has_tour": sc.tour is not None, "bundled": True, "units": sc.units, "sha256": sc.sha256,
            "source_format": "camtrack.scene/1", "created_at": None}


def row_summary(r: SceneRow) -> dict:
    return {"id": r.id, "name": r.name, "bounds": orjson.loads(r.bounds), "obstacle_count": r.obstacle_count,
            "has_tour": r.has_tour, "bundled": False, "units": orjson.loads(r.doc).get("units", "m"),
            "sha256": r.sha256, "source_format": r.source_format, "created_at": as_utc(r.created_at)}
