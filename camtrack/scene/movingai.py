"""MovingAI grid maps (``.map``, Sturtevant 2012).

Format: ``type octile``, ``height H``, ``width W``, ``map``, then H rows of W characters.
``.`` ``G`` ``S`` are passable (``S`` is swamp), ``@`` ``O`` ``T`` are blocked, ``W`` is
water: not walkable, but one can see across it, so it becomes a ``"motion"`` obstacle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camtrack.scene.model import DEFAULT_LIMITS, Scene, SceneError, SceneLimits, Tour
from camtrack.scene.raster import occupancy_to_obstacles, raster_bounds
from camtrack.scene.scen import pick_scen_tour

__all__ = ["MovingAIMap", "movingai_to_scene", "read_movingai_map"]

_PASSABLE = frozenset(".GS")
_BLOCKED = frozenset("@OT")
_WATER = frozenset("W")
MAX_CELLS = 16_000_000


def _codes(chars: frozenset[str]) -> np.ndarray:
    return np.array(sorted(ord(c) for c in chars), dtype=np.uint32)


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
    cut = []
    for r, row in enumerate(rows):
        row = row.rstrip("\r\n")
        if len(row) < w:
            raise SceneError(f"{where} row {r}", f"has {len(row)} cells, header says {w}")
        cut.append(row[:w])
    # vectorised: one code point per cell (16 million cells parse in well under a second)
    codes = np.frombuffer("".join(cut).encode("utf-32-le"), dtype="<u4").reshape(h, w)
    passable = np.isin(codes, _codes(_PASSABLE))
    water = np.isin(codes, _codes(_WATER))
    bad = ~(passable | water | np.isin(codes, _codes(_BLOCKED)))
    if bad.any():
        r, c = (int(v) for v in np.argwhere(bad)[0])
        raise SceneError(f"{where} row {r} column {c}", f"unknown cell character {chr(codes[r, c])!r}")
    return MovingAIMap(passable, water)


def movingai_to_scene(text: str, *, name: str, cell_size: float = 1.0, where: str | None = None,
                      limits: SceneLimits | None = None, scen: str | None = None) -> Scene:
    """Import a MovingAI ``.map`` as a :class:`Scene`.

    Cell (row r, column c) of the file covers ``x in [c, c + 1) * cell_size`` and
    ``y in [H - 1 - r, H - r) * cell_size``: the file's first map row is the top. A
    MovingAI ``.scen`` start ``(sx, sy)`` is therefore the scene point
    ``((sx + 0.5) * cell_size, (H - sy - 0.5) * cell_size)``.

    Parameters
    ----------
    text : str
        The file's text.
    name : str
        Scene name.
    cell_size : float
        Side of one cell in scene units, > 0.
    where : str, optional
        Prefix for error locations (defaults to ``name``).
    limits : SceneLimits, optional
    scen : str, optional
        The text of a ``.scen`` file for this map: its longest problem with clearance
        at both ends becomes the default tour (:func:`camtrack.scene.scen.pick_scen_tour`).

    Returns
    -------
    Scene
        Bounds ``[0, 0, W * cell_size, H * cell_size]``; blocked cells (``@ O T``) as
        obstacles ``blocks="both"`` (ids ``blocked-k``), water (``W``) as obstacles
        ``blocks="motion"``, kind ``"water"`` (ids ``water-k``). Units ``"cell"`` (a
        MovingAI grid has no unit of length), ``resolution`` = ``cell_size``; a tour only
        from ``scen``; the summary in ``extra["import"]``.

    Raises
    ------
    SceneError
        For a malformed map (see :func:`read_movingai_map`) or ``.scen``, or a bad
        ``cell_size``.
    """
    if not isinstance(name, str):
        raise SceneError("name", "must be a string")
    if isinstance(cell_size, bool) or not isinstance(cell_size, (int, float)) or not (
        np.isfinite(cell_size) and cell_size > 0
    ):
        raise SceneError("cell_size", f"must be a finite number > 0, got {cell_size!r}")
    m = read_movingai_map(text, where=where or name or "map")
    blocked = ~m.passable & ~m.water
    common = dict(origin=(0.0, 0.0), resolution=float(cell_size), row0_is_top=True)
    limits = limits or DEFAULT_LIMITS
    obstacles = occupancy_to_obstacles(blocked, blocks="both", id_prefix="blocked", limits=limits, **common)
    obstacles += occupancy_to_obstacles(m.water, blocks="motion", id_prefix="water", kind="water", limits=limits,
                                        **common)
    summary = {"format": "movingai", "units": "cell", "resolution": float(cell_size),
               "grid": [m.width, m.height], "blocked": sum(o.kind is None for o in obstacles),
               "water": sum(o.kind == "water" for o in obstacles), "warnings": []}
    tour = None
    if scen is not None:
        pick = pick_scen_tour(m.passable, scen, where=f"{where or name or 'map'} scen")
        wps = np.array([[(x + 0.5) * cell_size, (m.height - y - 0.5) * cell_size] for x, y in (pick.start, pick.goal)])
        tour = Tour(wps)
        summary["tour"] = {"from": "scen", "line": pick.line, "bucket": pick.bucket, "optimal": pick.optimal,
                           "candidates": pick.candidates, "problems": pick.problems}
        if pick.moved:
            summary["warnings"].append(f"no .scen problem has clearance at both ends: line {pick.line}'s ends moved "
                                       "to the nearest cells with a free cell all around")
    scene = Scene(
        name=name,
        bounds=raster_bounds(m.passable.shape, origin=(0.0, 0.0), resolution=float(cell_size)),
        obstacles=tuple(obstacles),
        tour=tour,
        units="cell",
        description=f"MovingAI grid map, {m.width} x {m.height} cells of {cell_size:g}",
        extra={"import": summary},
        resolution=float(cell_size),
    )
    scene.validate(limits=limits)
    return scene
