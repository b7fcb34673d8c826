"""MovingAI grid maps (``.map``, Sturtevant 2012).

Format: ``type octile``, ``height H``, ``width W``, ``map``, then H rows of W characters.
``.`` ``G`` ``S`` are passable (``S`` is swamp), ``@`` ``O`` ``T`` are blocked, ``W`` is
water: not walkable, but one can see across it, so it becomes a ``"motion"`` obstacle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camtrack.scene.model import SceneError

__all__ = ["MovingAIMap", "read_movingai_map"]

_PASSABLE = frozenset(".GS")
_BLOCKED = frozenset("@OT")
_WATER = frozenset("W")
MAX_CELLS = 16_000_000


@dataclass(frozen=True)
class MovingAIMap:
    """A parsed ``.map``.

    Attributes
    ----------
    passable : ndarray of bool, shape (H, W)
        Row 0 is the file's first map row (the top, y = H - 1 in scene coordinates).
    water : ndarray of bool, shape (H, W)
    """

    passable: np.ndarray
    water: np.ndarray

    @property
    def height(self) -> int:
        return self.passable.shape[0]

    @property
    def width(self) -> int:
        return self.passable.shape[1]


def read_movingai_map(text: str, *, where: str = "map") -> MovingAIMap:
    """Parse the text of a MovingAI ``.map`` file.

    Raises
    ------
    SceneError
        For a missing header, bad dimensions, short rows or unknown characters.
    """
    lines = text.splitlines()
    header: dict[str, str] = {}
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        i += 1
        if not line:
            continue
        if line == "map":
            break
        parts = line.split()
        if len(parts) != 2:
            raise SceneError(f"{where} line {i}", f"expected a 'key value' header line, got {line[:60]!r}")
        header[parts[0]] = parts[1]
    else:
        raise SceneError(where, "no 'map' line: not a MovingAI .map file")
    for key in ("height", "width"):
        if key not in header:
            raise SceneError(f"{where} header", f"missing '{key}'")
    try:
        h, w = int(header["height"]), int(header["width"])
    except ValueError:
        raise SceneError(f"{where} header", "height and width must be integers") from None
    if h <= 0 or w <= 0 or h * w > MAX_CELLS:
        raise SceneError(f"{where} header", f"dimensions {w} x {h} out of range (1 .. {MAX_CELLS} cells)")
    rows = lines[i : i + h]
    if len(rows) < h:
        raise SceneError(where, f"truncated: header says {h} rows, found {len(rows)}")
    passable = np.zeros((h, w), dtype=bool)
    water = np.zeros((h, w), dtype=bool)
    for r, row in enumerate(rows):
        row = row.rstrip("\r\n")
        if len(row) < w:
            raise SceneError(f"{where} row {r}", f"has {len(row)} cells, header says {w}")
        for c, ch in enumerate(row[:w]):
            if ch in _PASSABLE:
                passable[r, c] = True
            elif ch in _WATER:
                water[r, c] = True
            elif ch not in _BLOCKED:
                raise SceneError(f"{where} row {r} column {c}", f"unknown cell character {ch!r}")
    return MovingAIMap(passable, water)
