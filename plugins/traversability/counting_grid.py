"""The traversability grid g^t: a probabilistic counting model over classified points.

What it is: per-cell counts of hits and of non-traversable hits; a cell's probability is
``non-traversable hits / all hits`` (ALGORITHMS §2: no beam model, only cells that contain
measurements are updated), exposed as an :class:`ace_bt.grid.OccupancyGrid` that grows with
the explored area. It also records, per update, the metric box that changed, so that fusion
can update only there (:class:`ace_bt.grid.TrackedGrid`). What it is not: the classification
(:mod:`.ace_core`) or the fusion (:mod:`ace_bt_plugins.fusion.ace_max`).
"""

from __future__ import annotations

import numpy as np

from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid, TrackedGrid
from ace_bt.messages import PointCloud


class CountingGrid:
    """Counts hits per cell; :attr:`grid` is the g^t published to fusion.

    Args:
        resolution: cell size (m); may be finer than g^b's.
        margin: extra extent added around the first points (m).
    """

    def __init__(self, resolution: float = 0.1, margin: float = 10.0) -> None:
        self.resolution = float(resolution)
        self.margin = float(margin)
        self.grid: TrackedGrid | None = None
        self.hits = np.zeros((0, 0), dtype=np.int32)
        self.blocked = np.zeros((0, 0), dtype=np.int32)

    def add(self, xy: np.ndarray, traversable: np.ndarray, stamp: float = 0.0) -> None:
        """Count (N, 2) map-frame points with their classes; NaN rows are skipped."""
        xy = np.asarray(xy, dtype=float)
        ok = ~np.isnan(xy).any(axis=1)
        xy, traversable = xy[ok], np.asarray(traversable, dtype=bool)[ok]
        if len(xy) == 0:
            return
        self.cover(xy.min(axis=0), xy.max(axis=0))
        g = self.grid
        assert g is not None
        rc = g.world_to_cell(xy)
        nx = g.shape[1]
        flat = rc[:, 0] * nx + rc[:, 1]
        cells, inverse = np.unique(flat, return_inverse=True)
        hits = np.bincount(inverse, minlength=len(cells)).astype(np.int32)
        blocked = np.bincount(inverse, weights=~traversable, minlength=len(cells))
        r, c = np.divmod(cells, nx)
        self.hits[r, c] += hits
        self.blocked[r, c] += blocked.astype(np.int32)
        g.prob[r, c] = self.blocked[r, c] / self.hits[r, c]
        g.observed[r, c] = True
        g.stamp = stamp
        res = self.resolution
        x0, y0 = g.origin
        g.record(
            (
                x0 + c.min() * res,
                y0 + r.min() * res,
                x0 + (c.max() + 1) * res,
                y0 + (r.max() + 1) * res,
            )
        )

    def cover(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Create or grow the grid so the box from ``lo`` to ``hi`` (x, y) lies inside."""
        if self.grid is None:
            m = self.margin
            base = OccupancyGrid.empty(
                lo[0] - m, lo[1] - m, hi[0] + m, hi[1] + m, resolution=self.resolution
            )
            self.grid = TrackedGrid(base.origin, base.resolution, base.prob, base.observed)
            self.hits = np.zeros(base.shape, dtype=np.int32)
            self.blocked = np.zeros(base.shape, dtype=np.int32)
            return
        old = self.grid.shape
        dr, dc = self.grid.ensure_contains(lo[0], lo[1], hi[0], hi[1])
        new = self.grid.shape
        if new != old:
            pads = ((dr, new[0] - old[0] - dr), (dc, new[1] - old[1] - dc))
            self.hits = np.pad(self.hits, pads)
            self.blocked = np.pad(self.blocked, pads)


def cloud_to_map(cloud: PointCloud, pose: Pose2D) -> np.ndarray:
    """LMS400 points into the map frame with the pose estimate; z stays relative to the
    driving plane (the robot frame's z = 0 is the ground under the robot). NaN rows stay."""
    robot = cloud.mount.to_robot(np.asarray(cloud.points, dtype=float))
    return pose.transform_points(robot)
