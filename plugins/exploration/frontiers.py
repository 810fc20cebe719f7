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
    segment_m: float = 5.0  # longer frontiers are split into pieces within tiles this big (m)
    clearance: float = 0.5  # a goal keeps this distance from occupied cells (m)
    cost: str = "geodesic"  # "geodesic" (through known free space) or "euclidean"
    coarse: float = 0.4  # cell size of the geodesic cost grid (m)
    cost_scale: float = 10.0  # rating = gain · exp(−cost / cost_scale) (m)
    max_goals: int = 20  # at most this many goals, best first


_NEIGHBOURS = np.array([(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc])


def frontier_cells(grid: OccupancyGrid, p_free: float = P_FREE) -> np.ndarray:
    """Boolean raster: observed free cells with an unknown 8-neighbour (outside = unknown)."""
    u = np.pad(~grid.observed, 1, constant_values=True)
    ny, nx = grid.shape
    near = np.zeros((ny, nx), dtype=bool)
    for dr, dc in _NEIGHBOURS:
        near |= u[1 + dr : 1 + dr + ny, 1 + dc : 1 + dc + nx]
    return near & grid.observed & (grid.prob < p_free)


def _gather(raster: np.ndarray, rr: np.ndarray, cc: np.ndarray, offsets: np.ndarray, pad_value):
    """``raster[rr + dr, cc + dc]`` for every offset: (M, K), ``pad_value`` outside."""
    k = int(np.abs(offsets).max()) if len(offsets) else 0
    padded = np.pad(raster, k, constant_values=pad_value)
    return padded[rr[:, None] + k + offsets[None, :, 0], cc[:, None] + k + offsets[None, :, 1]]


def _disk(radius_cells: float) -> np.ndarray:
    """Offsets (K, 2) of the cells whose centres lie closer than ``radius_cells``."""
    k = math.ceil(radius_cells)
    dr, dc = np.mgrid[-k : k + 1, -k : k + 1]
    inside = dr**2 + dc**2 < radius_cells**2
    return np.stack([dr[inside], dc[inside]], axis=1)


def coarse_traversable(
    grid: OccupancyGrid, p_free: float, p_occ: float, coarse: float, radius: float
) -> tuple[np.ndarray, int]:
    """Cells ``factor`` times coarser, traversable where one of their cells is free and has
    no occupied cell closer than ``radius`` in either axis (a square footprint: conservative
    on diagonals). Returns (raster, factor)."""
    f = max(1, round(coarse / grid.resolution))
    ny, nx = grid.shape
    cy, cx = -(-ny // f), -(-nx // f)
    occ = grid.prob >= p_occ
    k = max(0, math.ceil(radius / grid.resolution - 1e-9) - 1)
    if k > 0 and occ.any():
        occ = ndimage.maximum_filter(occ.view(np.uint8), size=2 * k + 1).astype(bool)
    pad = np.zeros((cy * f, cx * f), dtype=bool)
    pad[:ny, :nx] = grid.observed & (grid.prob < p_free) & ~occ
    return pad.reshape(cy, f, cx, f).any(axis=(1, 3)), f


def geodesic_cost(trav: np.ndarray, step: float, start: tuple[int, int]) -> np.ndarray:
    """Travel distance (m) over 8-connected ``trav`` cells of size ``step`` from ``start``
    (moved to the nearest traversable cell within 1 m); inf where unreachable."""
    cy, cx = trav.shape
    out = np.full(trav.shape, np.inf)
    sr, sc = start
    if not trav.any() or not (0 <= sr < cy and 0 <= sc < cx):
        return out
    if not trav[sr, sc]:
        d, (ir, ic) = ndimage.distance_transform_edt(~trav, return_indices=True)
        if d[sr, sc] * step > 1.0:
            return out
        sr, sc = int(ir[sr, sc]), int(ic[sr, sc])
    idx = np.full(trav.shape, -1, dtype=np.int64)
    n = int(trav.sum())
    idx[trav] = np.arange(n)
    rows, cols, wts = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = idx[: cy - dr, max(0, -dc) : cx - max(0, dc)]
        b = idx[dr:, max(0, dc) : cx - max(0, -dc)]
        ok = (a >= 0) & (b >= 0)
        rows.append(a[ok])
        cols.append(b[ok])
        wts.append(np.full(int(ok.sum()), step * math.hypot(dr, dc)))
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
    graph = coo_matrix((w, (r, c)), shape=(n, n)).tocsr()
    out[trav] = dijkstra(graph, directed=False, indices=int(idx[sr, sc]))
    return out


def frontier_goals(
    grid: OccupancyGrid, robot_xy: tuple[float, float], params: FrontiersParams, radius: float
) -> list[ExplorationGoal]:
    """Rated frontier goals on ``grid`` for a robot at ``robot_xy`` (map frame), best first."""
    p, res = params, grid.resolution
    frontier = frontier_cells(grid, p.p_free)
    labels, n = ndimage.label(frontier, structure=_EIGHT)
    if n == 0:
        return []
    rr, cc = np.nonzero(frontier)
    # split long frontiers into pieces no larger than a tile of segment_m
    tile = max(1, round(p.segment_m / res))
    key = (labels[rr, cc].astype(np.int64) * (grid.shape[0] // tile + 1) + rr // tile) * (
        grid.shape[1] // tile + 1
    ) + cc // tile
    _, lab = np.unique(key, return_inverse=True)
    lab = lab.ravel() + 1
    index = np.arange(1, int(lab.max()) + 1)
    size_m = np.bincount(lab, minlength=len(index) + 1)[1:] * res
    cen_r = ndimage.mean(rr, lab, index)
    cen_c = ndimage.mean(cc, lab, index)
    d2 = ((rr - cen_r[lab - 1]) ** 2 + (cc - cen_c[lab - 1]) ** 2).astype(float)
    occupied = grid.prob >= p.p_occ
    if p.clearance > 0.0:
        blocked = _gather(occupied, rr, cc, _disk(p.clearance / res), False).any(axis=1)
        d2[blocked] = np.inf
    best = ndimage.minimum_position(d2, lab, index)
    best_d2 = ndimage.minimum(d2, lab, index)
    unknown_nb = _gather(~grid.observed, rr, cc, _NEIGHBOURS, True)
    sx = ndimage.sum_labels(unknown_nb @ _NEIGHBOURS[:, 1].astype(float), lab, index)
    sy = ndimage.sum_labels(unknown_nb @ _NEIGHBOURS[:, 0].astype(float), lab, index)
    cost_raster, factor = None, 1
    if p.cost == "geodesic":
        trav, factor = coarse_traversable(grid, p.p_free, p.p_occ, p.coarse, radius)
        start = grid.world_to_cell(np.array(robot_xy))
        start_c = (int(start[0]) // factor, int(start[1]) // factor)
        cost_raster = geodesic_cost(trav, factor * res, start_c)
        # a goal next to a wall may sit in a blocked coarse cell: reach it from a neighbour
        cost_raster = ndimage.minimum_filter(cost_raster, size=3, mode="nearest")
    goals = []
    for k in range(len(index)):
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
