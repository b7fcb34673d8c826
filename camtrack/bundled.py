"""The scenes bundled with camtrack (``scenes/*.json`` beside the package)."""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

from camtrack.scene import Scene, SceneError

__all__ = ["BUNDLED_DIR", "DEFAULT_SCENE", "bundled_scene", "bundled_scenes"]

BUNDLED_DIR = Path(__file__).resolve().parent.parent / "scenes"
DEFAULT_SCENE = "factory"


@lru_cache(maxsize=1)
def _ids(directory: Path) -> tuple[str, ...]:
    return tuple(path.stem for path in sorted(Path(directory).glob("*.json")))


@lru_cache(maxsize=None)
def _load(directory: Path, scene_id: str) -> Scene:
    path = Path(directory) / f"{scene_id}.json"
    try:
        return Scene.from_dict(json.loads(path.read_text(encoding="utf-8")))
    except (SceneError, ValueError) as e:  # a broken bundled scene is a bug: say which
        raise SceneError(str(path.name), str(e)) from None


def bundled_scenes(directory: Path = BUNDLED_DIR) -> dict[str, Scene]:
    """All bundled scenes by id (the file's stem), in name order."""
    return {sid: _load(directory, sid) for sid in _ids(directory)}


def bundled_scene(scene_id: str) -> Scene | None:
    """One bundled scene (read on first use: the CLI needs one, not all nine), or None."""
    if scene_id not in _ids(BUNDLED_DIR):
        return None
    return _load(BUNDLED_DIR, scene_id)
