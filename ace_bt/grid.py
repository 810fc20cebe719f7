"""The occupancy grid shared by SLAM, traversability, fusion, roadmaps and planners.

What it is: one dataclass holding a probability raster in the map frame, with the
conversions between metric coordinates and cells, a "has any update touched this cell" mask,
and growth in whole chunks as the explored area widens; :class:`TrackedGrid` adds a log of
where it changed, so that consumers (fusion) can work only there. What it is not: a mapping
algorithm (log-odds updates, ray tracing and counting models live in the plugins that own
them).

Layout: ``prob[row, col]`` with ``row`` along +y and ``col`` along +x; cell (0, 0) has its lower
left corner at ``origin``; cell centres are at ``origin + (index + 0.5) * resolution``.
``prob`` is the probability of being occupied; unknown cells hold :data:`UNKNOWN` (0.5) and have
``observed`` False. Consumers must treat a grid they receive as read-only.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

UNKNOWN = 0.5
P_OCC = 0.65
"""Default threshold: a cell with p >= P_OCC is occupied for planning (ALGORITHMS §3)."""
P_FREE = 0.35
"""Default threshold below which an observed cell counts as free."""

GROW_CHUNK_M = 10.0
"""Grids grow by at least this margin so that growth is rare (amortised)."""


@dataclass
class OccupancyGrid:
    """A probability raster in the map frame (see the module docstring for the layout)."""

    origin: tuple[float, float]
    resolution: float
    prob: np.ndarray
    observed: np.ndarray = field(default=None)  # type: ignore[assignment]
    stamp: float = 0.0

    def __post_init__(self) -> None:
        self.prob = np.asarray(self.prob, dtype=np.float32)
        if self.observed is None:
            self.observed = np.zeros(self.prob.shape, dtype=bool)
        if self.observed.shape != self.prob.shape:
            raise ValueError("observed mask and prob raster differ in shape")

    # -- construction -----------------------------------------------------------------
    @classmethod
    def empty(
        cls, xmin: float, ymin: float, xmax: float, ymax: float, resolution: float = 0.1
    ) -> OccupancyGrid:
        """An all-unknown grid covering the rectangle (snapped outwards to whole cells)."""
        nx = max(1, math.ceil((xmax - xmin) / resolution))
        ny = max(1, math.ceil((ymax - ymin) / resolution))
        return cls((float(xmin), float(ymin)), float(resolution), np.full((ny, nx), UNKNOWN))

    def copy(self) -> OccupancyGrid:
        """A deep copy."""
        return OccupancyGrid(
            self.origin, self.resolution, self.prob.copy(), self.observed.copy(), self.stamp
        )

    # -- geometry ---------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        return self.prob.shape  # type: ignore[return-value]

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the covered rectangle."""
        ny, nx = self.prob.shape
        x0, y0 = self.origin
        return (x0, y0, x0 + nx * self.resolution, y0 + ny * self.resolution)

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) metric points → (N, 2) integer (row, col); may lie outside the grid."""
        xy = np.asarray(xy, dtype=float)
        col = np.floor((xy[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((xy[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return np.stack([row, col], axis=-1)

    def cell_to_world(self, rc: np.ndarray) -> np.ndarray:
        """(N, 2) (row, col) → (N, 2) metric cell centres (x, y)."""
        rc = np.asarray(rc, dtype=float)
        x = self.origin[0] + (rc[..., 1] + 0.5) * self.resolution
        y = self.origin[1] + (rc[..., 0] + 0.5) * self.resolution
        return np.stack([x, y], axis=-1)

    def in_bounds(self, rc: np.ndarray) -> np.ndarray:
        """Boolean mask: which (row, col) lie inside the raster."""
        rc = np.asarray(rc)
        ny, nx = self.prob.shape
        return (rc[..., 0] >= 0) & (rc[..., 0] < ny) & (rc[..., 1] >= 0) & (rc[..., 1] < nx)

    def value_at(self, xy: np.ndarray) -> np.ndarray:
        """Occupancy probability at metric points; UNKNOWN outside the raster."""
        rc = self.world_to_cell(np.atleast_2d(xy))
        ok = self.in_bounds(rc)
        out = np.full(rc.shape[0], UNKNOWN, dtype=np.float32)
        out[ok] = self.prob[rc[ok, 0], rc[ok, 1]]
        return out

    # -- derived rasters --------------------------------------------------------------
    def occupied(self, p_occ: float = P_OCC) -> np.ndarray:
        """Boolean raster of cells with p >= p_occ (ALGORITHMS §3 thresholding)."""
        return self.prob >= p_occ

    def free(self, p_free: float = P_FREE) -> np.ndarray:
        """Boolean raster of observed cells with p < p_free."""
        return self.observed & (self.prob < p_free)

    def unknown(self) -> np.ndarray:
        """Boolean raster of cells no update has touched."""
        return ~self.observed

    # -- growth -----------------------------------------------------------------------
    def ensure_contains(
        self, xmin: float, ymin: float, xmax: float, ymax: float
    ) -> tuple[int, int]:
        """Grow (in place) so the rectangle is covered; returns the (rows, cols) shift of old
        cells, so callers holding cell indices can move them. Grows by at least GROW_CHUNK_M."""
        gx0, gy0, gx1, gy1 = self.extent
        if xmin >= gx0 and ymin >= gy0 and xmax <= gx1 and ymax <= gy1:
            return (0, 0)
        r = self.resolution
        pad = GROW_CHUNK_M
        add_left = math.ceil(max(0.0, gx0 - xmin + pad) / r) if xmin < gx0 else 0
        add_bottom = math.ceil(max(0.0, gy0 - ymin + pad) / r) if ymin < gy0 else 0
        add_right = math.ceil(max(0.0, xmax - gx1 + pad) / r) if xmax > gx1 else 0
        add_top = math.ceil(max(0.0, ymax - gy1 + pad) / r) if ymax > gy1 else 0
        pads = ((add_bottom, add_top), (add_left, add_right))
        self.prob = np.pad(self.prob, pads, constant_values=UNKNOWN)
        self.observed = np.pad(self.observed, pads, constant_values=False)
        self.origin = (gx0 - add_left * r, gy0 - add_bottom * r)
        return (add_bottom, add_left)


Box = tuple[float, float, float, float]
"""A metric rectangle (xmin, ymin, xmax, ymax)."""


@dataclass
class TrackedGrid(OccupancyGrid):
    """An OccupancyGrid that remembers where it changed, so fusion can work only there.

    ``revision`` counts updates; ``changes_since(rev)`` returns the metric box covering
    every update after ``rev`` (None when nothing changed), or the whole extent when the log
    no longer reaches back that far. Metric boxes survive growth, unlike cell windows.
    """

    revision: int = 0
    log: deque = field(default_factory=lambda: deque(maxlen=256))

    def record(self, box: Box) -> None:
        """Note one update covering ``box``."""
        self.revision += 1
        self.log.append((self.revision, box))

    def changes_since(self, revision: int) -> Box | None:
        """The box covering the updates after ``revision``; see the class docstring."""
        if revision >= self.revision:
            return None
        if not self.log or self.log[0][0] > revision + 1:
            return self.extent
        boxes = np.array([b for r, b in self.log if r > revision])
        return (boxes[:, 0].min(), boxes[:, 1].min(), boxes[:, 2].max(), boxes[:, 3].max())
