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
def bundled_scenes(directory: Path = BUNDLED_DIR) -> dict[str, Scene]:
    """All bundled scenes by id (the file's stem), in name order."""
    out: dict[str, Scene] = {}
    for path in sorted(Path(directory).glob("*.json")):
        try:
            out[path.stem] = Scene.from_dict(json.loads(path.read_text(encoding="utf-8")))
        except (SceneError, ValueError) as e:  # a broken bundled scene is a bug: say which
            raise SceneError(str(path.name), str(e)) from None
    return out


def bundled_scene(scene_id: str) -> Scene | None:
    """One bundled scene, or None."""
    return bundled_scenes().get(scene_id)
