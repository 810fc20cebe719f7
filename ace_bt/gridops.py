"""Shared raster helpers for planners and roadmaps: blocked masks, inflation, windows, visibility.

What it is: small vectorised numpy/scipy functions over boolean rasters in a grid's cell layout
(``[row, col]``, row along +y; see :mod:`ace_bt.grid`): the planning mask of a grid (occupied is
``p >= P_OCC``; unknown counts as free, navigation is optimistic), inflation by a radius through
the Euclidean distance transform, crop windows around start and goal (so that nothing plans
over a whole city per query), many-segments-at-once line of sight, the recursive-split polyline
simplification, polyline resampling and path clearance. What it is not: a planner or a roadmap
(those are plugins), and it never reads the world.

Continuous cell coordinates: inside a :class:`Window`, the point ``(r, c)`` (floats) is the
cell centre of integer cell ``(r, c)``; metric ``(x, y)`` maps to
``c = (x - origin_x) / res - 0.5``, ``r = (y - origin_y) / res - 0.5``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ace_bt.grid import P_OCC, UNKNOWN, OccupancyGrid

# ------------------------------------------------------------------------ masks --


def blocked_mask(grid: OccupancyGrid, p_occ: float = P_OCC) -> np.ndarray:
    """Boolean raster of cells a robot may not enter: ``prob >= p_occ``. Unknown is free."""
    return np.asarray(grid.prob) >= p_occ


def distance_m(blocked: np.ndarray, resolution: float) -> np.ndarray:
    """Distance (m) from each cell centre to the nearest blocked cell centre (inf if none)."""
    if not blocked.any():
        return np.full(blocked.shape, np.inf)
    return ndimage.distance_transform_edt(~blocked) * resolution


def inflate(blocked: np.ndarray, radius_m: float, resolution: float) -> np.ndarray:
    """Cells whose centre lies within ``radius_m`` of a blocked cell's centre (EDT based).

    A blocked cell is always in the result; ``radius_m <= 0`` returns a copy.
    """
    if radius_m <= 0 or not blocked.any():
        return blocked.copy()
    return distance_m(blocked, resolution) <= radius_m + 1e-9


# ---------------------------------------------------------------------- windows --


@dataclass(frozen=True)
class Window:
    """A rectangle of cells in a grid's index space (it may reach beyond the grid: such cells
    are unknown, hence free). Half-open: rows ``row0:row1``, cols ``col0:col1``."""

    row0: int
    row1: int
    col0: int
    col1: int
    grid_origin: tuple[float, float]
    resolution: float

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the window."""
        return (self.row1 - self.row0, self.col1 - self.col0)

    @property
    def origin(self) -> tuple[float, float]:
        """Metric lower-left corner of the window's cell (0, 0)."""
        gx, gy = self.grid_origin
        return (gx + self.col0 * self.resolution, gy + self.row0 * self.resolution)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) in metres."""
        x0, y0 = self.origin
        rows, cols = self.shape
        return (x0, y0, x0 + cols * self.resolution, y0 + rows * self.resolution)

    def to_rc(self, xy: np.ndarray) -> np.ndarray:
        """Metric (N, 2) points → continuous window (row, col) (cell centres are integers)."""
        xy = np.asarray(xy, dtype=float)
        x0, y0 = self.origin
        c = (xy[..., 0] - x0) / self.resolution - 0.5
        r = (xy[..., 1] - y0) / self.resolution - 0.5
        return np.stack([r, c], axis=-1)

    def to_cell(self, xy: np.ndarray) -> np.ndarray:
        """Metric points → integer window cells containing them."""
        return np.floor(self.to_rc(xy) + 0.5).astype(np.int64)

    def to_xy(self, rc: np.ndarray) -> np.ndarray:
        """Continuous window (row, col) → metric (x, y)."""
        rc = np.asarray(rc, dtype=float)
        x0, y0 = self.origin
        x = x0 + (rc[..., 1] + 0.5) * self.resolution
        y = y0 + (rc[..., 0] + 0.5) * self.resolution
        return np.stack([x, y], axis=-1)

    def contains_xy(self, xy: np.ndarray, margin_m: float = 0.0) -> bool:
        """True if every point lies inside the window, at least ``margin_m`` from its border."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        x0, y0, x1, y1 = self.extent
        m = margin_m
        return bool(
            np.all(
                (xy[:, 0] >= x0 + m)
                & (xy[:, 0] <= x1 - m)
                & (xy[:, 1] >= y0 + m)
                & (xy[:, 1] <= y1 - m)
            )
        )


def window_around(
    grid: OccupancyGrid,
    points: np.ndarray,
    margin_m: float,
    min_size_m: float = 0.0,
    snap_m: float = 0.0,
) -> Window:
    """The window covering ``points`` (metric, (N, 2)) plus ``margin_m`` on every side.

    Args:
        grid: the grid whose index space the window lives in.
        points: metric points to cover (e.g. start and goal).
        margin_m: extra border around their bounding box.
        min_size_m: grow each side symmetrically to at least this size.
        snap_m: if > 0, snap the bounds outwards to multiples of this (so that nearby queries
            share one window and a cached graph).
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    lo = pts.min(axis=0) - margin_m
    hi = pts.max(axis=0) + margin_m
    for k in range(2):
        short = min_size_m - (hi[k] - lo[k])
        if short > 0:
            lo[k] -= short / 2
            hi[k] += short / 2
    gx, gy = grid.origin
    res = grid.resolution
    if snap_m > 0:
        lo = np.floor((lo - (gx, gy)) / snap_m) * snap_m + (gx, gy)
        hi = np.ceil((hi - (gx, gy)) / snap_m) * snap_m + (gx, gy)
    col0 = math.floor((lo[0] - gx) / res)
    row0 = math.floor((lo[1] - gy) / res)
    col1 = math.ceil((hi[0] - gx) / res)
    row1 = math.ceil((hi[1] - gy) / res)
    return Window(row0, max(row1, row0 + 1), col0, max(col1, col0 + 1), (gx, gy), res)


def window_slices(
    grid: OccupancyGrid, win: Window
) -> tuple[tuple[slice, slice], tuple[slice, slice]]:
    """The part of ``win`` inside the grid: (grid slices, matching window slices), so that
    ``part[win_sl] = grid.prob[grid_sl]`` copies it (both empty if they do not overlap)."""
    ny, nx = grid.shape
    r0, r1 = max(win.row0, 0), min(win.row1, ny)
    c0, c1 = max(win.col0, 0), min(win.col1, nx)
    r1, c1 = max(r1, r0), max(c1, c0)
    g = (slice(r0, r1), slice(c0, c1))
    w = (slice(r0 - win.row0, r1 - win.row0), slice(c0 - win.col0, c1 - win.col0))
    return g, w


def crop(grid: OccupancyGrid, win: Window, fill: float = UNKNOWN) -> np.ndarray:
    """The window's part of ``grid.prob`` (a copy); cells beyond the grid hold ``fill``."""
    out = np.full(win.shape, fill, dtype=np.float32)
    g, w = window_slices(grid, win)
    out[w] = grid.prob[g]
    return out


def blocked_in_window(grid: OccupancyGrid, win: Window, p_occ: float = P_OCC) -> np.ndarray:
    """:func:`blocked_mask` of the window (cells beyond the grid are free)."""
    return crop(grid, win) >= p_occ


# ---------------------------------------------------------------- line of sight --

_MAX_SAMPLES = 1_000_000


def line_of_sight(
    mask: np.ndarray, a_rc: np.ndarray, b_rc: np.ndarray, step: float = 0.5
) -> np.ndarray:
    """For many segments at once: True where the segment a→b crosses no True cell of ``mask``.

    Segments are sampled at least every ``step`` cells along their longer axis (0.5 by
    default: a line can then only clip the corner of a blocked cell, never pass through its
    middle); samples round to the nearest cell. Samples outside the raster count as blocked.
    Segments are bucketed by length (powers of two samples) and each bucket is tested as one
    broadcast array, so the cost is about two array operations per sample.

    Args:
        mask: (rows, cols) boolean raster, True = blocked.
        a_rc: (N, 2) continuous (row, col) of the segment starts.
        b_rc: (N, 2) continuous (row, col) of the ends.
        step: sampling step in cells.

    Returns:
        (N,) boolean.
    """
    flat = np.append(np.ascontiguousarray(mask).ravel(), True)
    out = np.zeros(len(np.atleast_2d(a_rc)), dtype=bool)
    for sel, lin in _segment_samples(mask.shape, a_rc, b_rc, step):
        out[sel] = ~flat[lin].any(axis=1)
    return out


def segment_min(
    values: np.ndarray, a_rc: np.ndarray, b_rc: np.ndarray, step: float = 0.5
) -> np.ndarray:
    """For many segments at once: the least value of ``values`` sampled along each segment
    (sampling as in :func:`line_of_sight`; outside the raster counts as -inf).

    With ``values`` a distance map (:func:`distance_m`) this is each segment's clearance; the
    segment is collision-free against a radius-``R`` inflation iff the result exceeds ``R``.
    """
    flat = np.append(np.ascontiguousarray(values, dtype=np.float32).ravel(), -np.inf)
    out = np.full(len(np.atleast_2d(a_rc)), np.inf, dtype=np.float32)
    for sel, lin in _segment_samples(values.shape, a_rc, b_rc, step):
        out[sel] = flat[lin].min(axis=1)
    return out


def segment_mean(
    values: np.ndarray, a_rc: np.ndarray, b_rc: np.ndarray, step: float = 0.5
) -> np.ndarray:
    """For many segments at once: the mean of ``values`` sampled along each segment (sampling
    as in :func:`line_of_sight`; samples outside the raster count as 0). Times the segment's
    length, this approximates the line integral of ``values``."""
    flat = np.append(np.ascontiguousarray(values, dtype=np.float32).ravel(), 0.0)
    out = np.zeros(len(np.atleast_2d(a_rc)), dtype=np.float32)
    for sel, lin in _segment_samples(values.shape, a_rc, b_rc, step):
        out[sel] = flat[lin].mean(axis=1)
    return out


def _segment_samples(shape: tuple[int, int], a_rc: np.ndarray, b_rc: np.ndarray, step: float):
    """Yield (segment indices, (n, K) flat sample indices); outside samples → rows*cols."""
    a = np.atleast_2d(np.asarray(a_rc, dtype=np.float32))
    b = np.atleast_2d(np.asarray(b_rc, dtype=np.float32))
    if a.shape[0] == 0:
        return
    rows, cols = shape
    d = b - a
    need = np.ceil(np.abs(d).max(axis=1) / step).astype(np.int64) + 1
    bucket = np.ceil(np.log2(np.maximum(need, 2))).astype(np.int64)
    for k in np.unique(bucket):
        idx = np.nonzero(bucket == k)[0]
        n = 1 << int(k)
        per = max(1, _MAX_SAMPLES // n)
        t = np.linspace(0.0, 1.0, n, dtype=np.float32)
        for s0 in range(0, len(idx), per):
            sel = idx[s0 : s0 + per]
            r = np.rint(a[sel, 0:1] + d[sel, 0:1] * t).astype(np.int32)
            c = np.rint(a[sel, 1:2] + d[sel, 1:2] * t).astype(np.int32)
            lin = r * cols + c
            lin[(r < 0) | (r >= rows) | (c < 0) | (c >= cols)] = rows * cols
            yield sel, lin


def shortcut_path(mask: np.ndarray, rc: np.ndarray, step: float = 0.5) -> np.ndarray:
    """Greedy string pulling: from each kept vertex jump to the farthest later vertex in line
    of sight (all candidates tested at once). Keeps ends; never adds a collision the input
    polyline did not have."""
    rc = np.asarray(rc, dtype=float)
    if len(rc) <= 2:
        return rc.copy()
    keep = [0]
    i = 0
    n = len(rc)
    while i < n - 1:
        cand = np.arange(i + 1, n)
        ok = line_of_sight(mask, np.repeat(rc[i : i + 1], len(cand), axis=0), rc[cand], step)
        ok[0] = True  # the next vertex is always reachable along the input
        j = int(cand[np.nonzero(ok)[0].max()])
        keep.append(j)
        i = j
    return rc[keep]


# --------------------------------------------------------------------- polylines --


def simplify_polyline(points: np.ndarray, tol: float, min_len: float = 0.0) -> np.ndarray:
    """Recursive split (ALGORITHMS §10): split a chord at the point farthest from it until
    every point is within ``tol`` of its segment, or the piece's chord is shorter than
    ``min_len``.

    Args:
        points: (N, 2) polyline (any units).
        tol: largest allowed distance of a dropped point from its segment.
        min_len: pieces with a chord shorter than this are not split further.

    Returns:
        The kept points (a subsequence of ``points``), ends included.
    """
    return np.asarray(points, dtype=float)[simplify_indices(points, tol, min_len)]


def simplify_indices(points: np.ndarray, tol: float, min_len: float = 0.0) -> np.ndarray:
    """The indices :func:`simplify_polyline` keeps (increasing)."""
    pts = np.asarray(points, dtype=float)
    n = len(pts)
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[0] = keep[-1] = True
    stack = [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        chord = pts[j] - pts[i]
        clen = float(np.hypot(*chord))
        if clen < min_len:
            continue
        inner = pts[i + 1 : j] - pts[i]
        if clen > 0:
            dev = np.abs(chord[0] * inner[:, 1] - chord[1] * inner[:, 0]) / clen
        else:
            dev = np.hypot(inner[:, 0], inner[:, 1])
        k = int(np.argmax(dev))
        if dev[k] <= tol:
            continue
        m = i + 1 + k
        keep[m] = True
        stack.extend([(i, m), (m, j)])
    return np.nonzero(keep)[0]


def resample_polyline(points: np.ndarray, step: float) -> np.ndarray:
    """Points along the polyline every ``step`` (ends included)."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 2:
        return pts.copy()
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate(([0.0], np.cumsum(seg)))
    if cum[-1] == 0:
        return pts[:1].copy()
    s = np.append(np.arange(0.0, cum[-1], step), cum[-1])
    return np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], axis=1)


def path_clearance(
    waypoints: np.ndarray, blocked: np.ndarray, origin: tuple[float, float], resolution: float
) -> np.ndarray:
    """Distance (m) from points along a metric polyline to the nearest blocked cell's edge,
    sampled every half cell; ``blocked`` is a raster with lower-left corner ``origin``.

    The distance to the cell's edge is the centre distance minus half a cell (so a path along a
    wall's face measures ~0). Samples beyond the raster count as free of obstacles there.
    """
    pts = resample_polyline(np.asarray(waypoints, dtype=float), resolution / 2)
    dist = distance_m(blocked, resolution)
    col = np.floor((pts[:, 0] - origin[0]) / resolution).astype(np.int64)
    row = np.floor((pts[:, 1] - origin[1]) / resolution).astype(np.int64)
    row = row.clip(0, blocked.shape[0] - 1)
    col = col.clip(0, blocked.shape[1] - 1)
    return np.maximum(dist[row, col] - resolution / 2, 0.0)


def polyline_collides(
    waypoints: np.ndarray, blocked: np.ndarray, origin: tuple[float, float], resolution: float
) -> bool:
    """True if any point along the metric polyline (every quarter cell) lies in a blocked cell."""
    pts = resample_polyline(np.asarray(waypoints, dtype=float), resolution / 4)
    col = np.floor((pts[:, 0] - origin[0]) / resolution).astype(np.int64)
    row = np.floor((pts[:, 1] - origin[1]) / resolution).astype(np.int64)
    inside = (row >= 0) & (row < blocked.shape[0]) & (col >= 0) & (col < blocked.shape[1])
    return bool(blocked[row[inside], col[inside]].any())
