"""MovingAI scenario files (``.scen``) as a grid map's default tour.

A ``.scen`` file (Sturtevant 2012) starts with ``version 1`` (or ``version 1.0``) and lists
one problem per line, tab-separated: ``bucket map width height sx sy gx gy optimal``
(cells counted from the top-left, ``optimal`` the 8-connected optimal length without
corner cutting).

The tour is the single longest problem (largest ``optimal``; the first such line on a
tie) whose start and goal both have *clearance*: every cell of their 3 x 3 neighbourhood
is passable (no blocked or water cell, not the map's edge), so the guide stands at least
one free cell away from anything blocked. An end without clearance may move to the
nearest cell with clearance at most :data:`SNAP` cells away (Chebyshev; the nearest by
straight distance, then the first in row order): some benchmark files start every
problem in the cell next to the map's wall (``arena.map.scen``). Problems whose ends
needed no move are preferred; the summary says when an end moved. One long problem makes a good tour on these
maps: the benchmark verified its optimal length, and the guide's path between the two
ends crosses the map the way the benchmark's hardest problems do; chaining unrelated
problems would only add jumps between random points. The two cell centres become the
tour's waypoints, ``((sx + 0.5) * cell, (H - sy - 0.5) * cell)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from camtrack.scene.model import SceneError

__all__ = ["SNAP", "ScenPick", "pick_scen_tour", "read_scen"]

#: How far (cells, Chebyshev) an end without clearance may move to a cell with clearance.
SNAP = 2


@dataclass(frozen=True)
class ScenPick:
    """The problem chosen as the tour.

    Attributes
    ----------
    line : int
        Its line in the file (1-based).
    bucket : int
    start, goal : (int, int)
        ``(x, y)`` cells, y counted from the top.
    optimal : float
        The benchmark's optimal length, cells.
    candidates : int
        How many problems had clearance at both ends.
    problems : int
        How many problems the file has.
    moved : bool
        Whether an end moved to a cell with clearance (see :data:`SNAP`).
    """

    line: int
    bucket: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal: float
    candidates: int
    problems: int
    moved: bool = False


def read_scen(text: str, *, where: str = "scen") -> np.ndarray:
    """Parse a ``.scen`` file.

    Returns
    -------
    ndarray, shape (n, 9), float
        Per problem: line number, bucket, width, height, sx, sy, gx, gy, optimal.

    Raises
    ------
    SceneError
        For a missing ``version`` line or a malformed problem line (naming the line).
    """
    if not isinstance(text, str):
        raise SceneError(where, f"expected the .scen file's text, got {type(text).__name__}")
    lines = text.splitlines()
    first = next((k for k, ln in enumerate(lines) if ln.strip()), None)
    if first is None or not lines[first].strip().lower().startswith("version"):
        raise SceneError(f"{where} line {1 if first is None else first + 1}",
                         "not a MovingAI .scen file: expected a 'version 1' line first")
    rows = []
    for k in range(first + 1, len(lines)):
        ln = lines[k].strip()
        if not ln:
            continue
        parts = ln.split("\t") if "\t" in ln else ln.split()
        if len(parts) != 9:
            raise SceneError(f"{where} line {k + 1}", f"expected 9 fields (bucket map width height sx sy gx gy "
                                                      f"optimal), got {len(parts)}")
        try:
            vals = [int(parts[0])] + [int(v) for v in parts[2:8]] + [float(parts[8])]
        except ValueError:
            raise SceneError(f"{where} line {k + 1}", f"expected integers and a length, got {ln[:80]!r}") from None
        if not math.isfinite(vals[-1]) or vals[-1] < 0:
            raise SceneError(f"{where} line {k + 1}", f"optimal length must be a finite number >= 0, got {parts[8]!r}")
        rows.append([k + 1, *vals])
    if not rows:
        raise SceneError(where, "no problems in the .scen file")
    return np.asarray(rows, dtype=float)


def pick_scen_tour(passable: np.ndarray, text: str, *, where: str = "scen") -> ScenPick:
    """The longest problem of a ``.scen`` with clearance at both ends (see the module docstring).

    Parameters
    ----------
    passable : ndarray of bool, shape (H, W)
        The map's walkable cells, row 0 the file's top row.
    text : str
        The ``.scen`` file's text.

    Raises
    ------
    SceneError
        For a malformed file, problems made for a map of another size or outside it,
        or no problem with clearance at both ends.
    """
    rows = read_scen(text, where=where)
    h, w = passable.shape
    wrong = np.nonzero((rows[:, 2] != w) | (rows[:, 3] != h))[0]
    if len(wrong):
        r = rows[int(wrong[0])]
        raise SceneError(f"{where} line {int(r[0])}", f"problem for a {int(r[2])} x {int(r[3])} map, but the map is "
                                                       f"{w} x {h}")
    xs, ys = rows[:, [4, 6]].astype(int), rows[:, [5, 7]].astype(int)
    out = np.nonzero(((xs < 0) | (xs >= w) | (ys < 0) | (ys >= h)).any(axis=1))[0]
    if len(out):
        raise SceneError(f"{where} line {int(rows[int(out[0]), 0])}", "start or goal outside the map")
    p = np.pad(passable, 1, constant_values=False)
    clear = np.ones_like(passable)
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            clear &= p[dy: dy + h, dx: dx + w]
    ok = clear[ys[:, 0], xs[:, 0]] & clear[ys[:, 1], xs[:, 1]]
    if ok.any():
        cand = np.nonzero(ok)[0]
        best = int(cand[np.argmax(rows[cand, 8])])  # argmax keeps the first of equal lengths
        r = rows[best]
        return ScenPick(int(r[0]), int(r[1]), (int(r[4]), int(r[5])), (int(r[6]), int(r[7])), float(r[8]), len(cand),
                        len(rows))
    snapped = [(k, _snap(clear, xs[k, 0], ys[k, 0]), _snap(clear, xs[k, 1], ys[k, 1])) for k in range(len(rows))]
    snapped = [(k, a, b) for k, a, b in snapped if a is not None and b is not None and a != b]
    if not snapped:
        raise SceneError(where, f"none of the {len(rows)} problems has a free cell all around its start and its "
                                f"goal, or such a cell within {SNAP} cells: no tour taken")
    k, a, b = max(snapped, key=lambda t: (rows[t[0], 8], -t[0]))
    r = rows[k]
    return ScenPick(int(r[0]), int(r[1]), a, b, float(r[8]), len(snapped), len(rows), True)


def _snap(clear: np.ndarray, x: int, y: int) -> tuple[int, int] | None:
    """The cell with clearance nearest to (x, y) within :data:`SNAP` cells, or None."""
    h, w = clear.shape
    best = None
    for yy in range(max(0, y - SNAP), min(h, y + SNAP + 1)):
        for xx in range(max(0, x - SNAP), min(w, x + SNAP + 1)):
            if clear[yy, xx]:
                d = (xx - x) ** 2 + (yy - y) ** 2
                if best is None or d < best[0]:
                    best = (d, (xx, yy))
    return None if best is None else best[1]
