"""A* on 8-connected grids: MovingAI optimal lengths and unit cases."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from camtrack.guide.gridsearch import GridPath, GridSearchError, NoPathError, SearchTimeout, astar_grid
from camtrack.scene.movingai import read_movingai_map

DATA = Path(__file__).parent / "data" / "movingai"
SCENARIOS = [
    ("arena", "arena.map.scen"),
    ("room-32-32-4", "room-32-32-4-even-1.scen"),
]


def _scen_rows(scen: str) -> list[tuple[int, int, int, int, float]]:
    """``.scen`` rows as (sx, sy, gx, gy, optimal); x is the column, y the row."""
    rows = []
    for line in (DATA / "scen" / scen).read_text().splitlines()[1:]:
        if not line.strip():
            continue
        f = line.split("\t")
        rows.append((int(f[4]), int(f[5]), int(f[6]), int(f[7]), float(f[8])))
    return rows


def _check_path(passable: np.ndarray, p: GridPath, start, goal) -> None:
    cells = p.cells
    assert cells.ndim == 2 and cells.shape[1] == 2
    assert tuple(cells[0]) == tuple(start) and tuple(cells[-1]) == tuple(goal)
    assert passable[cells[:, 0], cells[:, 1]].all()
    d = np.diff(cells, axis=0)
    assert np.all(np.abs(d).max(axis=1) == 1), "consecutive cells must be 8-neighbours"
    diag = np.all(np.abs(d) == 1, axis=1)
    # no corner cutting: both orthogonal cells of every diagonal move are passable
    prev = cells[:-1][diag]
    dd = d[diag]
    assert passable[prev[:, 0] + dd[:, 0], prev[:, 1]].all()
    assert passable[prev[:, 0], prev[:, 1] + dd[:, 1]].all()
    assert math.isclose(p.length, (~diag).sum() + math.sqrt(2) * diag.sum(), rel_tol=1e-12)


@pytest.mark.parametrize(("map_name", "scen"), SCENARIOS)
def test_movingai_optimal_lengths(map_name: str, scen: str) -> None:
    m = read_movingai_map((DATA / "maps" / f"{map_name}.map").read_text())
    rows = _scen_rows(scen)
    assert rows
    for sx, sy, gx, gy, optimal in rows:
        p = astar_grid(m.passable, (sy, sx), (gy, gx))
        assert math.isclose(p.length, optimal, rel_tol=1e-5), (sx, sy, gx, gy, p.length, optimal)
        _check_path(m.passable, p, (sy, sx), (gy, gx))


def test_corner_cutting_forbidden_2x2() -> None:
    grid = np.array([[True, False], [False, True]])
    with pytest.raises(NoPathError):
        astar_grid(grid, (0, 0), (1, 1))
    grid = np.array([[True, True], [False, True]])
    p = astar_grid(grid, (0, 0), (1, 1))
    assert p.length == pytest.approx(2.0)
    assert p.cells.tolist() == [[0, 0], [0, 1], [1, 1]]


def test_open_grid_diagonal_and_octile() -> None:
    grid = np.ones((10, 20), dtype=bool)
    p = astar_grid(grid, (0, 0), (9, 9))
    assert p.length == pytest.approx(9 * math.sqrt(2))
    p = astar_grid(grid, (0, 0), (3, 19))
    assert p.length == pytest.approx(16 + 3 * math.sqrt(2))
    _check_path(grid, p, (0, 0), (3, 19))
    # an open grid should not need many expansions (tie-breaking toward depth)
    assert p.expanded < 200


def test_start_equals_goal() -> None:
    grid = np.ones((3, 3), dtype=bool)
    p = astar_grid(grid, (1, 1), (1, 1))
    assert p.cells.tolist() == [[1, 1]] and p.length == 0.0


def test_unreachable_goal_raises() -> None:
    grid = np.ones((5, 5), dtype=bool)
    grid[:, 2] = False
    with pytest.raises(NoPathError, match="not reachable"):
        astar_grid(grid, (0, 0), (4, 4))
    assert issubclass(NoPathError, GridSearchError) and issubclass(GridSearchError, ValueError)


def test_wall_detour_is_contiguous_and_passable() -> None:
    grid = np.ones((12, 12), dtype=bool)
    grid[1:11, 6] = False
    p = astar_grid(grid, (5, 1), (5, 10))
    _check_path(grid, p, (5, 1), (5, 10))
    assert p.length > 9


@pytest.mark.parametrize(
    ("grid", "start", "goal", "match"),
    [
        (np.ones((3, 3), dtype=int), (0, 0), (1, 1), "bool"),
        ([[True, True]], (0, 0), (0, 1), "numpy array"),
        (np.ones(4, dtype=bool), (0, 0), (0, 1), "2-D"),
        (np.ones((0, 3), dtype=bool), (0, 0), (0, 1), "empty"),
        (np.ones((3, 3), dtype=bool), (3, 0), (1, 1), "outside"),
        (np.ones((3, 3), dtype=bool), (0, 0), (1, -1), "outside"),
        (np.ones((3, 3), dtype=bool), (0.0, 0), (1, 1), "integers"),
        (np.ones((3, 3), dtype=bool), (0,), (1, 1), "pair"),
        (np.array([[False, True], [True, True]]), (0, 0), (1, 1), "not passable"),
        (np.array([[True, True], [True, False]]), (0, 0), (1, 1), "not passable"),
    ],
)
def test_bad_inputs(grid, start, goal, match) -> None:
    with pytest.raises(GridSearchError, match=match) as info:
        astar_grid(grid, start, goal)
    assert not isinstance(info.value, NoPathError)


def test_deadline_in_the_past_times_out() -> None:
    grid = np.ones((200, 200), dtype=bool)
    grid[1:, 100] = False  # a long detour, many expansions
    with pytest.raises(SearchTimeout):
        astar_grid(grid, (199, 0), (199, 199), deadline=time.monotonic() - 1.0)
    # a generous deadline does not interfere
    p = astar_grid(grid, (199, 0), (199, 199), deadline=time.monotonic() + 60.0)
    _check_path(grid, p, (199, 0), (199, 199))


def test_numpy_integer_cells_accepted() -> None:
    grid = np.ones((4, 4), dtype=bool)
    p = astar_grid(grid, (np.int64(0), np.int32(0)), tuple(np.array([3, 3])))
    assert p.length == pytest.approx(3 * math.sqrt(2))
