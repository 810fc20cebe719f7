"""Synthetic occupancy grids for testing and benchmarking the roadmaps.

What it is: small functions that draw boolean obstacle rasters (True = blocked) of shapes the
roadmaps must handle — a corridor, a sidewalk between a wall and a curb line, an open
intersection, a city of blocks with sidewalks, curbs, ramps and clutter — and wrap them as
:class:`~ace_bt.grid.OccupancyGrid`. What it is not: the simulator's truth raster (that comes
from a world file through :mod:`ace_bt.sim`); nothing here is used by the plugins themselves.

Rows run along +y, columns along +x (as in :mod:`ace_bt.grid`).
"""

from __future__ import annotations

import numpy as np

from ace_bt.grid import OccupancyGrid


def to_grid(
    occupied: np.ndarray,
    resolution: float,
    observed: np.ndarray | None = None,
    origin: tuple[float, float] = (0.0, 0.0),
) -> OccupancyGrid:
    """An occupancy grid with p = 1 on obstacles, 0 on observed free cells and 0.5 unknown."""
    obs = np.ones(occupied.shape, dtype=bool) if observed is None else observed
    prob = np.where(occupied, 1.0, 0.0)
    prob[~obs] = 0.5
    return OccupancyGrid(origin, resolution, prob, obs.copy())


def corridor(length_m: float, width_m: float, resolution: float, margin_m: float = 1.0):
    """Two straight walls along x, ``width_m`` of free cells between them.

    Returns:
        ``(occupied, (y_wall_low, y_wall_high))``: the raster and the walls' row indices.
    """
    nx = round(length_m / resolution)
    w = round(width_m / resolution)
    m = round(margin_m / resolution)
    occ = np.zeros((2 * m + w + 2, nx), dtype=bool)
    occ[m, :] = True
    occ[m + w + 1, :] = True
    return occ, (m, m + w + 1)


def city(
    width_m: float,
    height_m: float,
    resolution: float,
    rng: np.random.Generator,
    block_m: float = 40.0,
    street_m: float = 10.0,
    sidewalk_m: float = 3.0,
    clutter: int = 6,
    noise: float = 0.02,
) -> np.ndarray:
    """A grid city: building blocks, sidewalks around them bounded by curb lines (with gaps
    for ramps at the corners), poles and benches on the sidewalks, parked cars along the curbs,
    and noisy building walls.

    Args:
        width_m: extent along x.
        height_m: extent along y.
        resolution: cell size (m).
        rng: random generator for the clutter and the wall noise.
        block_m: period of the block pattern (block plus street).
        street_m: carriageway width.
        sidewalk_m: sidewalk width.
        clutter: obstacles per block side.
        noise: probability that a cell next to a wall is blocked.

    Returns:
        The obstacle raster.
    """
    r = resolution
    ny, nx = round(height_m / r), round(width_m / r)
    occ = np.zeros((ny, nx), dtype=bool)
    period = round(block_m / r)
    st = round(street_m / r)
    sw = round(sidewalk_m / r)
    for y0 in range(st // 2, ny, period):
        for x0 in range(st // 2, nx, period):
            bx0, bx1 = x0, min(nx, x0 + period - st)
            by0, by1 = y0, min(ny, y0 + period - st)
            _block(occ, rng, (by0, by1, bx0, bx1), sw, r, clutter)
    edge = free_edge_cells(occ)
    occ |= edge & (rng.random(occ.shape) < noise)
    return occ


def _block(occ, rng, box, sw, r, clutter) -> None:
    by0, by1, bx0, bx1 = box
    if by1 - by0 <= 2 * sw + 4 or bx1 - bx0 <= 2 * sw + 4:
        return
    # curb line around the block, with ramp gaps near the corners
    ramp = round(2.0 / r)
    gap0 = round(1.0 / r)
    occ[by0, bx0:bx1] = True
    occ[by1 - 1, bx0:bx1] = True
    occ[by0:by1, bx0] = True
    occ[by0:by1, bx1 - 1] = True
    for x in (bx0 + gap0, bx1 - gap0 - ramp):
        occ[by0, x : x + ramp] = False
        occ[by1 - 1, x : x + ramp] = False
    for y in (by0 + gap0, by1 - gap0 - ramp):
        occ[y : y + ramp, bx0] = False
        occ[y : y + ramp, bx1 - 1] = False
    # building
    occ[by0 + sw + 1 : by1 - sw - 1, bx0 + sw + 1 : bx1 - sw - 1] = True
    # poles and benches on the sidewalk, cars on the street along the curb
    for _ in range(clutter):
        side = int(rng.integers(4))
        t = float(rng.uniform(0.15, 0.85))
        inset = int(rng.integers(2, max(3, sw // 3)))
        if side < 2:
            x = int(bx0 + t * (bx1 - bx0))
            y = by0 + inset if side == 0 else by1 - 1 - inset
            _put(occ, y, x, 2, 2 if rng.random() < 0.6 else 8)
            cy = by0 - round(1.2 / r) if side == 0 else by1 + round(1.2 / r)
            _put(occ, cy, x, round(0.9 / r), round(2.2 / r))
        else:
            y = int(by0 + t * (by1 - by0))
            x = bx0 + inset if side == 2 else bx1 - 1 - inset
            _put(occ, y, x, 2 if rng.random() < 0.6 else 8, 2)
            cx = bx0 - round(1.2 / r) if side == 2 else bx1 + round(1.2 / r)
            _put(occ, y, cx, round(2.2 / r), round(0.9 / r))


def _put(occ: np.ndarray, y: int, x: int, hy: int, hx: int) -> None:
    ny, nx = occ.shape
    occ[max(0, y - hy) : min(ny, y + hy + 1), max(0, x - hx) : min(nx, x + hx + 1)] = True


def free_edge_cells(occ: np.ndarray) -> np.ndarray:
    """Free cells 4-adjacent to an obstacle."""
    p = np.pad(occ, 1)
    near = p[:-2, 1:-1] | p[2:, 1:-1] | p[1:-1, :-2] | p[1:-1, 2:]
    return near & ~occ
