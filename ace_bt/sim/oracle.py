"""Ground truth in the map frame: the truth raster for metrics and the ``ground_truth`` oracle.

What it is: :func:`truth_raster` (blocking prisms and curbs rasterised in the map frame, every
cell observed) and :class:`SimOracle`, the :class:`ace_bt.stages.Oracle` the simulator hands
to plugins named ``ground_truth`` (the one way past the information wall a plugin has). What
it is not: available to any other plugin.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.sim.geom import contains
from ace_bt.sim.wall import inside, truth

if TYPE_CHECKING:
    from ace_bt.sim.simulator import Simulator


def _blocked_cells(sim: Simulator, grid: OccupancyGrid, frame: Pose2D) -> np.ndarray:
    """Boolean raster of ``grid`` (whose metric frame is ``frame`` in the world) marking
    blocking prisms and curbs."""
    res = grid.resolution
    ny, nx = grid.shape
    blocked = np.zeros((ny, nx), dtype=bool)
    g = sim.ground
    for ob in sim.spec.obstacles:
        if not g.blocks(ob):
            continue
        local = frame.inverse_transform_points(ob.polygon)
        rc0 = grid.world_to_cell(local.min(axis=0, keepdims=True))[0]
        rc1 = grid.world_to_cell(local.max(axis=0, keepdims=True))[0]
        r0, r1 = max(0, rc0[0]), min(ny - 1, rc1[0])
        c0, c1 = max(0, rc0[1]), min(nx - 1, rc1[1])
        if r0 > r1 or c0 > c1:
            continue
        rr, cc = np.mgrid[r0 : r1 + 1, c0 : c1 + 1]
        centres = grid.cell_to_world(np.stack([rr.ravel(), cc.ravel()], axis=1))
        world = frame.transform_points(centres)
        if ob.circle is not None:
            ins = np.hypot(world[:, 0] - ob.circle[0], world[:, 1] - ob.circle[1]) <= ob.circle[2]
        else:
            ins = contains(ob.polygon, world)
        blocked[rr.ravel()[ins], cc.ravel()[ins]] = True
    for cb in g.curbs():
        a, b = np.array(cb.a), np.array(cb.b)
        n = max(2, math.ceil(np.hypot(*(b - a)) / (res / 2.0)) + 1)
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        rc = grid.world_to_cell(frame.inverse_transform_points(pts))
        ok = grid.in_bounds(rc)
        blocked[rc[ok, 0], rc[ok, 1]] = True
    return blocked


def truth_raster(sim: Simulator, resolution: float) -> OccupancyGrid:
    """Map-frame raster of what blocks the robot (1) and what does not (0), all observed."""
    cache = sim.spec._data.setdefault("_cache", {})
    key = ("truth", round(resolution, 6), tuple(sim.start))
    if key not in cache:
        x0, y0, x1, y1 = sim.spec.bounds
        corners = sim.start.inverse_transform_points(
            np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        )
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        grid = OccupancyGrid.empty(lo[0], lo[1], hi[0], hi[1], resolution)
        blocked = _blocked_cells(sim, grid, sim.start)
        grid.prob = blocked.astype(np.float32)
        grid.observed = np.ones(blocked.shape, dtype=bool)
        cache[key] = grid
    return cache[key].copy()


class SimOracle:
    """Ground truth for ``ground_truth`` plugins, in the map frame (see ace_bt.stages.Oracle).

    Made only on an allowed side of the wall (``Simulator.oracle``); its methods then run on
    the simulator's side wherever they are called from: holding the oracle is the permission.
    """

    @truth
    def __init__(self, sim: Simulator) -> None:
        self._sim = sim
        self._reach: tuple[OccupancyGrid, np.ndarray] | None = None

    @inside
    def true_pose(self) -> Pose2D:
        """The robot's true pose now (map frame)."""
        return self._sim.true_pose_map()

    @inside
    def truth_grid(self, resolution: float) -> OccupancyGrid:
        """Blocking prisms and curbs = 1, else 0, every cell observed (map frame)."""
        return truth_raster(self._sim, resolution)

    @inside
    def points_traversable(self, points: np.ndarray) -> np.ndarray:
        """For (N, 3) map-frame points: True where the ground is reachable from the start
        without a curb step and no prism blocks it (z is not used)."""
        pts = np.asarray(points, dtype=float)
        if self._reach is None:
            grid = truth_raster(self._sim, 0.1)
            free = grid.prob < 0.5
            labels, _ = ndimage.label(free)
            rc = grid.world_to_cell(np.zeros((1, 2)))[0]
            lab = labels[rc[0], rc[1]] if grid.in_bounds(rc[None])[0] else 0
            self._reach = (grid, (labels == lab) & free if lab else free)
        grid, reach = self._reach
        rc = grid.world_to_cell(pts[:, :2])
        ok = grid.in_bounds(rc)
        out = np.zeros(pts.shape[0], dtype=bool)
        out[ok] = reach[rc[ok, 0], rc[ok, 1]]
        return out
