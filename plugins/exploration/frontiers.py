"""Frontier exploration goals (the default ``exploration`` plugin).

What it is: frontier cells (observed free cells 8-adjacent to unknown ones, the raster's
outside counting as unknown) clustered with ``scipy.ndimage.label``; each cluster large
enough becomes one goal: the cluster cell nearest its centroid that keeps ``clearance`` from
occupied cells, a view heading pointing into the unknown (the mean direction from the
cluster's cells to their unknown neighbours), and a rating = gain · exp(−cost / cost_scale),
where gain is the frontier's length in metres and cost the travel distance to it — geodesic
through known free space on a coarse grid (Dijkstra, ``scipy.sparse.csgraph``), or straight
line. Goals the robot cannot reach through known free space are dropped.

What it is not: a planner (the cost is an estimate on a coarse grid) or the DLM goal generator
of ALGORITHMS §9 (``dlm_goals``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ace_bt import StagePlugin, hookimpl
from ace_bt.geometry import Pose2D
from ace_bt.grid import P_FREE, P_OCC, OccupancyGrid
from ace_bt.messages import ExplorationGoal, FusedGrid
from ace_bt.stages import StageContext

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class FrontiersParams:
    """Parameters of :class:`Frontiers`."""

    period_s: float = 1.0  # the runner calls the stage at most this often (s)
    p_free: float = P_FREE  # observed cells below this are free
    p_occ: float = P_OCC  # cells at or above this are occupied
    min_size_m: float = 0.6  # frontiers shorter than this are ignored (m)
    clearance: float = 0.5  # a goal keeps this distance from occupied cells (m)
    cost: str = "geodesic"  # "geodesic" (through known free space) or "euclidean"
    coarse: float = 0.4  # cell size of the geodesic cost grid (m)
    cost_scale: float = 10.0  # rating = gain · exp(−cost / cost_scale) (m)
    max_goals: int = 20  # at most this many goals, best first


def frontier_cells(grid: OccupancyGrid, p_free: float = P_FREE) -> np.ndarray:
    """Boolean raster: observed free cells with an unknown 8-neighbour (outside = unknown)."""
    free = grid.observed & (grid.prob < p_free)
    near_unknown = ndimage.binary_dilation(~grid.observed, _EIGHT, border_value=1)
    return free & near_unknown


def _view_direction(unknown: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per cell: the sum of the (dx, dy) offsets to its unknown 8-neighbours."""
    u = np.pad(unknown.astype(np.float32), 1, constant_values=1.0)
    kx = np.array([[-1.0, 0.0, 1.0]] * 3, dtype=np.float32)
    ux = ndimage.correlate(u, kx, mode="constant")[1:-1, 1:-1]
    uy = ndimage.correlate(u, kx.T, mode="constant")[1:-1, 1:-1]
    return ux, uy


def geodesic_cost(
    traversable: np.ndarray, resolution: float, start_rc: tuple[int, int], coarse: float
) -> tuple[np.ndarray, int]:
    """Travel distance (m) from ``start_rc`` through ``traversable`` cells, on cells
    ``factor`` times coarser (a coarse cell is traversable if any of its cells is).

    Returns:
        (coarse distance raster, inf where unreachable; the factor).
    """
    f = max(1, round(coarse / resolution))
    ny, nx = traversable.shape
    cy, cx = -(-ny // f), -(-nx // f)
    pad = np.zeros((cy * f, cx * f), dtype=bool)
    pad[:ny, :nx] = traversable
    trav = pad.reshape(cy, f, cx, f).any(axis=(1, 3))
    idx = np.full(trav.shape, -1, dtype=np.int64)
    idx[trav] = np.arange(int(trav.sum()))
    rows, cols, wts = [], [], []
    step = f * resolution
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = idx[: cy - dr, max(0, -dc) : cx - max(0, dc)]
        b = idx[dr:, max(0, dc) : cx - max(0, -dc)]
        ok = (a >= 0) & (b >= 0)
        rows.append(a[ok])
        cols.append(b[ok])
        wts.append(np.full(int(ok.sum()), step * math.hypot(dr, dc)))
    n = int(trav.sum())
    out = np.full(trav.shape, np.inf)
    sr, sc = start_rc[0] // f, start_rc[1] // f
    if n == 0 or not (0 <= sr < cy and 0 <= sc < cx):
        return out, f
    if idx[sr, sc] < 0:  # start just off the traversable set: take the nearest within 1 m
        d, (ir, ic) = ndimage.distance_transform_edt(~trav, return_indices=True)
        if d[sr, sc] * step > 1.0:
            return out, f
        sr, sc = int(ir[sr, sc]), int(ic[sr, sc])
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
    graph = coo_matrix((w, (r, c)), shape=(n, n)).tocsr()
    dist = dijkstra(graph, directed=False, indices=int(idx[sr, sc]))
    out[trav] = dist
    return out, f


def frontier_goals(
    grid: OccupancyGrid, robot_xy: tuple[float, float], params: FrontiersParams, radius: float
) -> list[ExplorationGoal]:
    """Rated frontier goals on ``grid`` for a robot at ``robot_xy`` (map frame), best first."""
    p, res = params, grid.resolution
    frontier = frontier_cells(grid, p.p_free)
    labels, n = ndimage.label(frontier, structure=_EIGHT)
    if n == 0:
        return []
    index = np.arange(1, n + 1)
    size_m = ndimage.sum_labels(frontier, labels, index) * res
    occupied = grid.prob >= p.p_occ
    d_occ = ndimage.distance_transform_edt(~occupied) * res if occupied.any() else None
    rr, cc = np.nonzero(frontier)
    lab = labels[rr, cc]
    cen_r = ndimage.mean(rr, lab, index)  # per-cluster centroid (cells)
    cen_c = ndimage.mean(cc, lab, index)
    d2 = (rr - cen_r[lab - 1]) ** 2 + (cc - cen_c[lab - 1]) ** 2
    if d_occ is not None:
        d2 = np.where(d_occ[rr, cc] >= p.clearance, d2, np.inf)
    best = ndimage.minimum_position(d2, lab, index)
    best_d2 = ndimage.minimum(d2, lab, index)
    ux, uy = _view_direction(~grid.observed)
    sx = ndimage.sum_labels(ux[rr, cc], lab, index)
    sy = ndimage.sum_labels(uy[rr, cc], lab, index)
    cost_raster, factor = None, 1
    if p.cost == "geodesic":
        trav = grid.observed & (grid.prob < p.p_free)
        if d_occ is not None:
            trav &= d_occ >= radius
        start = grid.world_to_cell(np.array(robot_xy))
        cost_raster, factor = geodesic_cost(trav, res, (int(start[0]), int(start[1])), p.coarse)
    goals = []
    for k in range(n):
        if size_m[k] < p.min_size_m or not np.isfinite(best_d2[k]):
            continue
        i = int(best[k][0])
        r, c = int(rr[i]), int(cc[i])
        x, y = grid.cell_to_world(np.array([r, c]))
        if cost_raster is not None:
            cost = float(cost_raster[r // factor, c // factor])
            if not np.isfinite(cost):
                continue
        else:
            cost = math.hypot(x - robot_xy[0], y - robot_xy[1])
        heading = math.atan2(sy[k], sx[k])
        if math.hypot(sx[k], sy[k]) < 1e-6:
            heading = math.atan2(y - robot_xy[1], x - robot_xy[0])
        rating = float(size_m[k] * math.exp(-cost / p.cost_scale))
        goals.append(ExplorationGoal(float(x), float(y), heading, rating))
    goals.sort(key=lambda g: -g.rating)
    return goals[: p.max_goals]


class Frontiers:
    """Follows :class:`ace_bt.stages.ExplorationStage`."""

    def __init__(self, params: FrontiersParams, ctx: StageContext) -> None:
        if params.cost not in ("geodesic", "euclidean"):
            raise ValueError(
                f"frontiers: cost must be 'geodesic' or 'euclidean', not {params.cost!r}"
            )
        self.params = params
        self.period_s = params.period_s
        self.radius = ctx.robot.radius

    def goals(self, fused: FusedGrid, pose: Pose2D, stamp: float) -> list[ExplorationGoal]:
        """Rated goals on the fused grid, best first."""
        return frontier_goals(fused.grid, (pose.x, pose.y), self.params, self.radius)


@hookimpl
def ace_exploration_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="frontiers",
            stage="exploration",
            factory=Frontiers,
            params=FrontiersParams,
            summary="frontier clusters rated by length against geodesic travel cost",
        )
    ]
