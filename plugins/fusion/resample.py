"""g^t onto g^b's cells (ALGORITHMS §3): plain numpy, any resolutions and origins.

What it is: :func:`pt_max_window` gives, for a window of g^b cells, p^t_max — the maximum of
the *observed* g^t cells whose centres lie in each g^b cell when g^t is finer, else p^t of the
g^t cell containing the g^b cell's centre — and whether any such g^t cell was observed.
Axis-aligned grids make the mapping separable: per axis a monotone index map, then a
segmented maximum (``np.maximum.reduceat``) or a gather. What it is not: the fusion rule
(:mod:`.ace_max`).
"""

from __future__ import annotations

import numpy as np

from ace_bt.grid import OccupancyGrid

Window = tuple[int, int, int, int]
"""Cell window (row0, row1, col0, col1), half-open."""


def _axis_segments(
    b0: float, wb: float, lo: int, hi: int, t0: float, wt: float, nt: int
) -> tuple[np.ndarray, np.ndarray]:
    """For g^b cells lo..hi-1 along one axis: [start, stop) of the g^t cells whose centres
    fall in each (g^t finer). Empty segments have start == stop."""
    edges = b0 + np.arange(lo, hi + 1) * wb  # g^b cell edges
    # g^t centre j is at t0 + (j + 0.5) wt; first j with centre >= edge:
    first = np.ceil((edges - t0) / wt - 0.5 - 1e-9).astype(np.int64)
    first = np.clip(first, 0, nt)
    return first[:-1], first[1:]


def _axis_gather(b0: float, wb: float, lo: int, hi: int, t0: float, wt: float) -> np.ndarray:
    """For g^b cells lo..hi-1 along one axis: the g^t index containing each cell centre."""
    centres = b0 + (np.arange(lo, hi) + 0.5) * wb
    return np.floor((centres - t0) / wt).astype(np.int64)


def pt_max_window(
    gb: OccupancyGrid, gt: OccupancyGrid, window: Window
) -> tuple[np.ndarray, np.ndarray]:
    """p^t_max and "some g^t cell observed" over a window of g^b cells.

    Args:
        gb: the basic grid (defines the cells).
        gt: the traversability grid (any resolution and origin).
        window: (row0, row1, col0, col1) of g^b cells, half-open.

    Returns:
        (p, observed): float32 and bool arrays of the window's shape; p is 0 where no
        observed g^t cell maps to the cell.
    """
    r0, r1, c0, c1 = window
    shape = (r1 - r0, c1 - c0)
    p_out = np.zeros(shape, dtype=np.float32)
    o_out = np.zeros(shape, dtype=bool)
    if shape[0] <= 0 or shape[1] <= 0:
        return p_out, o_out
    ny, nx = gt.shape
    # Unobserved g^t cells must not contribute: p = 0 there (below any p_occ).
    (bx, by), wb = gb.origin, gb.resolution
    (tx, ty), wt = gt.origin, gt.resolution
    if wt < wb:
        rs, re = _axis_segments(by, wb, r0, r1, ty, wt, ny)
        cs, ce = _axis_segments(bx, wb, c0, c1, tx, wt, nx)
        rows = np.nonzero(re > rs)[0]
        cols = np.nonzero(ce > cs)[0]
        if len(rows) == 0 or len(cols) == 0:
            return p_out, o_out
        ta, tb = rs[rows[0]], re[rows[-1]]
        ua, ub = cs[cols[0]], ce[cols[-1]]
        sub_obs = gt.observed[ta:tb, ua:ub]
        sub_p = np.where(sub_obs, gt.prob[ta:tb, ua:ub], np.float32(0.0))
        p = np.maximum.reduceat(sub_p, rs[rows] - ta, axis=0)
        p = np.maximum.reduceat(p, cs[cols] - ua, axis=1)
        o = np.logical_or.reduceat(sub_obs, rs[rows] - ta, axis=0)
        o = np.logical_or.reduceat(o, cs[cols] - ua, axis=1)
        p_out[np.ix_(rows, cols)] = p
        o_out[np.ix_(rows, cols)] = o
        return p_out, o_out
    ri = _axis_gather(by, wb, r0, r1, ty, wt)
    ci = _axis_gather(bx, wb, c0, c1, tx, wt)
    rok = (ri >= 0) & (ri < ny)
    cok = (ci >= 0) & (ci < nx)
    if not rok.any() or not cok.any():
        return p_out, o_out
    rows, cols = np.nonzero(rok)[0], np.nonzero(cok)[0]
    sel = np.ix_(ri[rows], ci[cols])
    obs = gt.observed[sel]
    p_out[np.ix_(rows, cols)] = np.where(obs, gt.prob[sel], np.float32(0.0))
    o_out[np.ix_(rows, cols)] = obs
    return p_out, o_out


def box_to_window(grid: OccupancyGrid, box: tuple[float, float, float, float]) -> Window | None:
    """The cells of ``grid`` that a metric box (xmin, ymin, xmax, ymax) touches, clipped to
    the grid; None when they do not overlap."""
    x0, y0 = grid.origin
    w = grid.resolution
    ny, nx = grid.shape
    eps = 1e-6  # boxes made of cell edges must not grow by a cell through rounding
    c0 = max(0, int(np.floor((box[0] - x0) / w + eps)))
    r0 = max(0, int(np.floor((box[1] - y0) / w + eps)))
    c1 = min(nx, int(np.ceil((box[2] - x0) / w - eps)))
    r1 = min(ny, int(np.ceil((box[3] - y0) / w - eps)))
    if r1 <= r0 or c1 <= c0:
        return None
    return (r0, r1, c0, c1)


def union(a: Window | None, b: Window | None) -> Window | None:
    """The bounding window of two windows (None is empty)."""
    if a is None:
        return b
    if b is None:
        return a
    return (min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3]))
