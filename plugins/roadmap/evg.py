"""The extended Voronoi graph of an occupancy grid, built once and then updated by windows.

What it is: :class:`ExtendedVoronoiGraph` — the candidate cells (:mod:`gvd`), filled,
thinned and pruned (:mod:`skeleton`), and the graph over the skeleton
(:mod:`skeleton_graph`) — with an exact windowed update. What it is not: the stage plugin
(:mod:`extended_voronoi` wraps this for the runner).

Incremental update: the obstacle and observed masks are compared with the cached ones; the
changed cells are grouped into windows (tiles of :data:`TILE` cells, 8-connected). For each
window W:

1. the candidate cells can change only within ``A = W + reach`` (reach = the extension
   distance plus 3 cells: nothing farther than the extension distance from an obstacle
   matters, see :mod:`gvd`); they are recomputed there from a distance transform over
   ``A + reach``;
2. the skeleton can change only within ``B = A + m``, where m bounds how far hole filling,
   thinning and pruning carry a change (the filled holes' extent + the thinning sub-iterations +
   twice the pruning length + 3); it is recomputed on ``C = B + m`` and spliced in on B
   (if thinning took more sub-iterations than ``thin_margin_cells``, C is enlarged);
3. the graph re-derives the nodes and edges that touch B (:meth:`SkeletonGraph.replace`).

The result equals a full rebuild on the final grid (tested): same skeleton cells, and the
same nodes and edges up to their ids. When the windows would cover more than
``rebuild_fraction`` of the grid, a full rebuild is cheaper and is done instead.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from scipy import ndimage

from .gvd import ExtendedVoronoiParams, candidates, clearance, reach_cells
from .skeleton import fill_small_holes, frontier_cells, hole_extent, prune_spurs, thin
from .skeleton_graph import SkeletonGraph

log = logging.getLogger(__name__)

TILE = 32
"""Changed cells are grouped into windows on tiles of this many cells."""

Window = tuple[int, int, int, int]


class ExtendedVoronoiGraph:
    """The extended GVD of one grid, with windowed updates.

    Args:
        params: the roadmap's parameters.
    """

    def __init__(self, params: ExtendedVoronoiParams) -> None:
        self.params = params
        self.graph: SkeletonGraph | None = None
        self.occupied = np.zeros((0, 0), dtype=bool)
        self.observed = np.zeros((0, 0), dtype=bool)
        self.origin = (0.0, 0.0)
        self.resolution = 0.0
        self.full_builds = 0
        self.window_updates = 0
        self.enlarged = 0

    # ------------------------------------------------------------------- public --
    def matches(self, shape: tuple[int, int], origin: tuple[float, float], res: float) -> bool:
        """Whether the cache covers a grid of this geometry."""
        return (
            self.graph is not None
            and self.occupied.shape == tuple(shape)
            and tuple(origin) == tuple(self.origin)
            and res == self.resolution
        )

    def regrid(self, shape: tuple[int, int], origin: tuple[float, float]) -> bool:
        """Follow a grid that grew (:meth:`OccupancyGrid.ensure_contains`): pad the caches
        and move the graph, which stays exact because the new cells are unknown.

        Returns:
            False if the new geometry is not a whole-cell enlargement of the cached one.
        """
        if self.graph is None:
            return False
        res = self.resolution
        dr = round((self.origin[1] - origin[1]) / res)
        dc = round((self.origin[0] - origin[0]) / res)
        ny, nx = self.occupied.shape
        exact = abs(self.origin[1] - dr * res - origin[1]) < 1e-6 * max(1.0, abs(origin[1]))
        exact &= abs(self.origin[0] - dc * res - origin[0]) < 1e-6 * max(1.0, abs(origin[0]))
        if not exact or dr < 0 or dc < 0 or shape[0] < ny + dr or shape[1] < nx + dc:
            return False
        pads = ((dr, shape[0] - ny - dr), (dc, shape[1] - nx - dc))
        reach = reach_cells(self.params, res)
        self.occupied = np.pad(self.occupied, pads)
        self.observed = np.pad(self.observed, pads)
        self.cand = np.pad(self.cand, pads)
        self.d2 = np.pad(self.d2, pads, constant_values=reach * reach)
        self.origin = (float(origin[0]), float(origin[1]))
        self.graph = self.graph.regrid(tuple(shape), (dr, dc), self.origin)
        return True

    def build(
        self,
        occupied: np.ndarray,
        observed: np.ndarray,
        origin: tuple[float, float],
        resolution: float,
    ) -> None:
        """Full build from the obstacle and observed masks."""
        self.occupied = occupied.copy()
        self.observed = observed.copy()
        self.origin = (float(origin[0]), float(origin[1]))
        self.resolution = float(resolution)
        self.cand, self.d2 = candidates(occupied, observed, resolution, self.params)
        whole = (0, occupied.shape[0], 0, occupied.shape[1])
        skel, _ = self._skeletonize(whole)
        self.graph = SkeletonGraph(
            occupied.shape,
            self.origin,
            self.resolution,
            chord_tolerance_m=self.params.chord_tolerance_m,
            chord_keep_m=self.params.min_clearance_m - 0.5 * self.resolution,
        )
        self.graph.set_known(whole, observed)
        self.graph.replace(whole, skel, self._clear_at(skel, whole))
        self.full_builds += 1

    def update(self, occupied: np.ndarray, observed: np.ndarray) -> int:
        """Bring the graph up to date with new masks of the same geometry.

        Returns:
            The number of windows recomputed (0 when nothing changed).
        """
        diff = (occupied != self.occupied) | (observed != self.observed)
        windows = change_windows(diff)
        if not windows:
            return 0
        reach = reach_cells(self.params, self.resolution)
        inner = [self._grow(w, reach + 2) for w in windows]
        m = 2 * (self._fixed_margin() + self.params.thin_margin_cells)
        work = sum(_area(self._grow(a, m + reach)) for a in inner)
        if work > self.params.rebuild_fraction * occupied.size:
            self.build(occupied, observed, self.origin, self.resolution)
            return len(windows)
        self.occupied = occupied.copy()
        self.observed = observed.copy()
        assert self.graph is not None
        for w in windows:
            self.graph.set_known(w, observed[_sl(w)])
        for a in inner:  # all candidates first, so that every skeleton window sees them
            e = self._grow(a, reach + 2)
            cand, d2 = candidates(occupied[_sl(e)], observed[_sl(e)], self.resolution, self.params)
            crop = (slice(a[0] - e[0], a[1] - e[0]), slice(a[2] - e[2], a[3] - e[2]))
            self.cand[_sl(a)] = cand[crop]
            self.d2[_sl(a)] = d2[crop]
        for a in inner:
            self._update_skeleton(a)
        self.window_updates += len(windows)
        return len(windows)

    def skeleton(self) -> np.ndarray:
        """The current skeleton raster."""
        assert self.graph is not None
        return self.graph.skeleton()

    # ----------------------------------------------------------------- internals --
    def _fixed_margin(self) -> int:
        prune = math.ceil(self.params.prune_length_m / self.resolution)
        return hole_extent(self.params.max_hole_cells) + 2 * prune + 3

    def _update_skeleton(self, a: Window) -> None:
        assert self.graph is not None
        thin_reach = self.params.thin_margin_cells
        while True:
            m = self._fixed_margin() + thin_reach
            b = self._grow(a, m)
            c = self._grow(b, m)
            skel, active = self._skeletonize(c)
            if active <= thin_reach or c == (0, self.cand.shape[0], 0, self.cand.shape[1]):
                break
            log.debug("thinning reached %d cells; enlarging the window", active)
            self.enlarged += 1
            thin_reach = active
        crop = (slice(b[0] - c[0], b[1] - c[0]), slice(b[2] - c[2], b[3] - c[2]))
        skel = skel[crop]
        self.graph.replace(b, skel, self._clear_at(skel, b))

    def _clear_at(self, skel: np.ndarray, w: Window) -> np.ndarray:
        out = np.zeros(skel.shape, dtype=np.float32)
        out[skel] = clearance(self.d2[_sl(w)][skel], self.resolution)
        return out

    def _skeletonize(self, c: Window) -> tuple[np.ndarray, int]:
        filled = fill_small_holes(self.cand[_sl(c)], self.params.max_hole_cells)
        skel, active = thin(filled, offset=self._anchor(c))
        ring = np.zeros((c[1] - c[0] + 2, c[3] - c[2] + 2), dtype=bool)
        g = self._grow(c, 1)
        ring[g[0] - c[0] + 1 : g[1] - c[0] + 1, g[2] - c[2] + 1 : g[3] - c[2] + 1] = self.observed[
            _sl(g)
        ]
        protect = frontier_cells(ring)
        prune = math.ceil(self.params.prune_length_m / self.resolution)
        return prune_spurs(skel, protect, prune), active

    def _anchor(self, c: Window) -> tuple[int, int]:
        """World-anchored cell index of the window's corner (thinning parity must not change
        when the grid grows)."""
        res = self.resolution
        return (c[0] + round(self.origin[1] / res), c[2] + round(self.origin[0] / res))

    def _grow(self, w: Window, m: int) -> Window:
        ny, nx = self.occupied.shape
        return (max(0, w[0] - m), min(ny, w[1] + m), max(0, w[2] - m), min(nx, w[3] + m))


def _area(w: Window) -> int:
    return (w[1] - w[0]) * (w[3] - w[2])


def _sl(w: Window) -> tuple[slice, slice]:
    return (slice(w[0], w[1]), slice(w[2], w[3]))


def change_windows(diff: np.ndarray, tile: int = TILE) -> list[Window]:
    """Group changed cells into windows: bounding boxes of 8-connected groups of tiles.

    Args:
        diff: which cells changed.
        tile: tile size in cells.

    Returns:
        Half-open (row0, row1, col0, col1) windows, empty when nothing changed.
    """
    ny, nx = diff.shape
    changed_rows = np.flatnonzero(diff.any(axis=1))
    if changed_rows.size == 0:
        return []
    sub_r, cols = np.nonzero(diff[changed_rows])
    rows = changed_rows[sub_r]
    tiles = np.zeros((-(-ny // tile), -(-nx // tile)), dtype=bool)
    tiles[rows // tile, cols // tile] = True
    labels, _ = ndimage.label(tiles, structure=np.ones((3, 3), dtype=bool))
    out = []
    lab = labels[rows // tile, cols // tile]
    for k in range(1, int(lab.max()) + 1):
        sel = lab == k
        r, c = rows[sel], cols[sel]
        out.append((int(r.min()), int(r.max()) + 1, int(c.min()), int(c.max()) + 1))
    return out
