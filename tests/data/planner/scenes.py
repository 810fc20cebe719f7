"""Synthetic occupancy rasters for the planner tests and bench (p = 1 blocked, 0 free).

Loaded by path (``load_scenes()`` in the tests), not installed. Each builder returns
(OccupancyGrid, start, goal) in metres; resolution 0.1 m; origin (0, 0).
"""

from __future__ import annotations

import numpy as np

from ace_bt.grid import OccupancyGrid

RES = 0.1


def _grid(p: np.ndarray) -> OccupancyGrid:
    g = OccupancyGrid((0.0, 0.0), RES, p.astype(np.float32))
    g.observed[:] = True
    return g


def _box(p, x0, y0, x1, y1, v=1.0):
    p[round(y0 / RES) : round(y1 / RES), round(x0 / RES) : round(x1 / RES)] = v


def narrow_sidewalk():
    """A 2.4 m sidewalk around a building corner (an L: 40 m east, then 40 m north), walled
    in on both sides (facade and curb joined at the ends)."""
    p = np.ones((600, 500))
    _box(p, 2, 10, 40, 12.4, 0.0)
    _box(p, 37.6, 10, 40, 50, 0.0)
    return _grid(p), (4.0, 11.2), (38.8, 48.0)


def open_intersection():
    """A 40 m × 40 m open square with parked cars and poles between start and goal."""
    p = np.zeros((400, 400))
    _box(p, 14, 16, 18.5, 18)  # car
    _box(p, 20, 22, 22, 26.5)  # car
    _box(p, 24, 12, 24.3, 12.3)  # pole
    _box(p, 10, 26, 10.3, 26.3)  # pole
    return _grid(p), (6.0, 10.0), (34.0, 30.0)


def mixed():
    """An open square (left) joined to a narrow jogging sidewalk (right) by a short gap."""
    p = np.zeros((300, 800))
    _box(p, 12, 8, 16, 10)  # car in the open part
    _box(p, 35, 0, 80, 10)  # curb side of the sidewalk
    _box(p, 55, 10, 80, 11)
    _box(p, 35, 12.4, 55, 30)  # facade
    _box(p, 55, 13.4, 80, 30)
    return _grid(p), (4.0, 5.0), (76.0, 12.2)


def random_field(seed: int, n_obstacles: int, size: int = 120):
    """Random boxes in a size×size-cell square."""
    rng = np.random.default_rng(seed)
    p = np.zeros((size, size))
    for _ in range(n_obstacles):
        r, c = rng.integers(0, size, 2)
        h, w = rng.integers(1, size // 4, 2)
        p[r : r + h, c : c + w] = 1.0
    return _grid(p)
