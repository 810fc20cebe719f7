"""Extended Voronoi candidate cells from a Euclidean distance transform (ALGORITHMS §4.2).

What it is: the parameters of the extended Voronoi roadmap and the per-cell part of it: from
the occupied and observed masks, which cells lie on the *extended* Generalized Voronoi Graph
before thinning. What it is not: thinning, pruning or graph extraction (:mod:`skeleton`,
:mod:`skeleton_graph`), nor the incremental bookkeeping (:mod:`evg`).

The graph, as implemented here (the paper's one sentence, interpreted):

- Obstacles are the cells with p >= p_occ. Unknown cells are *not* obstacles (they are free
  for the distance transform), but no graph cell lies in unknown space: the graph is cut at
  the observed cells bordering unknown space, so its branches end at the frontiers.
- Ridge cells (the GVD): cells whose nearest obstacle cell differs from a 4-neighbour's
  nearest obstacle cell by more than ``max(ridge_min_separation_m, 2 d sin(angle/2))`` —
  two nearest obstacle points seen under at least ``ridge_min_angle_deg``, so a bump on a
  noisy wall, seen under a small angle, makes no ridge — or by more than
  ``ridge_pass_separation_m`` — a gap wide enough to pass, such as a ramp between two curb
  ends, whose bisector must reach the lines beyond it. Of each such pair of cells the one
  with the larger clearance is marked.
- Extension: ridges are kept only where the clearance is at most ``extension_m``; where the
  free space is wider than twice that, the graph follows the obstacles at the distance
  ``extension_m`` instead (the cells on that iso-distance line). So paths align with the
  obstacles in known space — a wide sidewalk or an intersection gets lines that run along the
  buildings and curbs at a fixed offset — as in Beeson et al.'s extended Voronoi graph. It
  also keeps the computation local: nothing depends on obstacles more than ``extension_m``
  away, which is what makes the windowed update exact.
- Cells with clearance below ``min_clearance_m`` (the robot radius) are never graph cells.

Clearance is the distance from a cell centre to the nearest occupied cell's centre minus half
a cell (about the distance to that cell's edge), in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ace_bt.grid import P_OCC


@dataclass(frozen=True)
class ExtendedVoronoiParams:
    """Parameters of the extended Voronoi roadmap."""

    p_occ: float = P_OCC
    """Cells with p >= p_occ are obstacles."""
    extension_m: float = 2.0
    """Ridges farther than this from obstacles are replaced by the iso-distance line."""
    ridge_min_angle_deg: float = 100.0
    """Two nearest obstacle points must be seen under at least this angle to make a ridge."""
    ridge_min_separation_m: float = 0.3
    """...and lie at least this far apart."""
    ridge_pass_separation_m: float = 1.2
    """Nearest obstacle points at least this far apart always make a ridge (a gap the robot
    passes through, e.g. a ramp between two curb ends), whatever the angle."""
    min_clearance_m: float = 0.4
    """No graph cell closer than this to an obstacle (the robot radius)."""
    chord_tolerance_m: float = 0.3
    """The roadmap's edges are the chain's pieces whose straight chord passes within this of
    every pixel (and keeps about ``min_clearance_m``; see :mod:`skeleton_graph`)."""
    prune_length_m: float = 1.5
    """End branches up to this long are removed (unless they end at a frontier)."""
    max_hole_cells: int = 16
    """Holes in the candidate cells up to this many cells are filled before thinning."""
    thin_margin_cells: int = 6
    """Window margin allowed for thinning's reach; exceeded windows are enlarged."""
    rebuild_fraction: float = 0.5
    """When the windows to recompute cover more than this fraction of the grid, rebuild."""
    period_s: float = 1.0
    """The runner calls the roadmap at most this often (seconds of simulated time)."""


def reach_cells(params: ExtendedVoronoiParams, resolution: float) -> int:
    """How far (cells) a change of the obstacle mask can move the candidate cells' inputs."""
    return math.ceil(params.extension_m / resolution) + 3


def candidates(
    occupied: np.ndarray, observed: np.ndarray, resolution: float, params: ExtendedVoronoiParams
) -> tuple[np.ndarray, np.ndarray]:
    """Candidate cells of the extended GVD and the squared obstacle distances.

    Exact in the cells whose distance to the raster's border exceeds :func:`reach_cells`
    (beyond that an obstacle outside the raster could matter).

    Args:
        occupied: obstacle mask.
        observed: cells any update touched.
        resolution: cell size (m).
        params: the roadmap's parameters.

    Returns:
        ``(cand, d2)``: the boolean candidate mask, and the squared distance (in cells²) from
        each cell centre to the nearest occupied cell centre, int32, clamped at
        ``reach_cells² ``; see :func:`clearance`.
    """
    reach = reach_cells(params, resolution)
    free = ~occupied
    if not occupied.any():
        return np.zeros(occupied.shape, dtype=bool), np.full(occupied.shape, reach**2, np.int32)
    feat = ndimage.distance_transform_edt(free, return_distances=False, return_indices=True)
    ny, nx = occupied.shape
    d2 = feat[0] - np.arange(ny, dtype=np.int32)[:, None]
    d2 *= d2
    dc = feat[1] - np.arange(nx, dtype=np.int32)[None, :]
    dc *= dc
    d2 += dc
    del dc
    ext2 = (params.extension_m / resolution) ** 2
    cand = _ridges(d2, feat, free, params, resolution)
    cand &= d2 <= ext2
    cand |= (d2 >= ext2) & (_min4(d2) < ext2)
    cand &= observed
    cand &= free
    cand &= d2 >= ((params.min_clearance_m + 0.5 * resolution) / resolution) ** 2
    np.minimum(d2, reach * reach, out=d2)
    return cand, d2


def clearance(d2: np.ndarray, resolution: float) -> np.ndarray:
    """Clearance (m) from squared cell distances: centre distance less half a cell."""
    return np.sqrt(d2.astype(np.float64)) * resolution - 0.5 * resolution


def _ridges(
    d2: np.ndarray,
    feat: np.ndarray,
    free: np.ndarray,
    params: ExtendedVoronoiParams,
    resolution: float,
) -> np.ndarray:
    ratio2 = np.float32((2.0 * math.sin(math.radians(params.ridge_min_angle_deg) / 2.0)) ** 2)
    min_sep2 = np.float32((params.ridge_min_separation_m / resolution) ** 2)
    pass_sep2 = np.float32((params.ridge_pass_separation_m / resolution) ** 2)
    ridge = np.zeros(d2.shape, dtype=bool)
    fr, fc = feat[0], feat[1]
    for axis in (0, 1):
        a = (slice(None, -1), slice(None)) if axis == 0 else (slice(None), slice(None, -1))
        b = (slice(1, None), slice(None)) if axis == 0 else (slice(None), slice(1, None))
        sep2 = fr[a] - fr[b]
        sep2 *= sep2
        ec = fc[a] - fc[b]
        ec *= ec
        sep2 += ec
        del ec
        # most neighbours share (nearly) the same nearest obstacle: test the rest only
        i, j = np.nonzero(sep2 > min_sep2)
        sep = sep2[i, j]
        ia, ja = i, j
        ib, jb = (i + 1, j) if axis == 0 else (i, j + 1)
        da, db = d2[ia, ja], d2[ib, jb]
        thr = np.clip(ratio2 * np.maximum(da, db), min_sep2, pass_sep2)
        jump = (sep > thr) & free[ia, ja] & free[ib, jb]
        first = da >= db
        ridge[ia[jump & first], ja[jump & first]] = True
        ridge[ib[jump & ~first], jb[jump & ~first]] = True
    return ridge


def _min4(d: np.ndarray) -> np.ndarray:
    """The smallest of each cell's 4 neighbours (the maximum value beyond the border)."""
    out = np.full(d.shape, np.iinfo(d.dtype).max, dtype=d.dtype)
    np.minimum(out[1:], d[:-1], out=out[1:])
    np.minimum(out[:-1], d[1:], out=out[:-1])
    np.minimum(out[:, 1:], d[:, :-1], out=out[:, 1:])
    np.minimum(out[:, :-1], d[:, 1:], out=out[:, :-1])
    return out
