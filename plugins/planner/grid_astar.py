"""grid_astar: 8-connected A* on the inflated fused grid, the baseline planner.

What it is: a heap A* with the octile-distance heuristic over the free cells of a crop window
(obstacles ``p >= p_occ`` inflated by the robot radius plus ``margin``; unknown is free),
followed by line-of-sight string pulling so that the waypoints are few and still never enter
the inflated obstacles. Endpoint, window and clearance rules:
:mod:`ace_bt_plugins.planner.common`.

Clearance (``clearance_weight`` > 0; default 0, the textbook baseline the other planners are
measured against, and what experiments/baseline.yaml runs with pure_pursuit): each step costs
its length × (1 + ``clearance_weight`` × the penalty of the cell it enters), the penalty
computed on the window's distance transform (1 at the inflation, 0 from ``clearance_ref``
beyond it), and the string pulling never brings the path nearer to an obstacle than the cell
path came (up to that cap). Without it the path runs along the inflation, from a corner of one
inflated obstacle to the next: in the narrow world's 1.2 m gap beside a bench it passed 0.5 m
from the bench's cells where the gap's middle was 0.7 m from both sides, and dynamic_window,
which keeps radius + squeeze_margin = 0.5 m from map cells, could not follow it (course,
seed 1: stuck). experiments/course_check.yaml sets ``clearance_weight: 1``. The heuristic
stays admissible (every step costs at least its length). What it is not: a smoother
(waypoints are cell centres joined by straight segments).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.planner.common import (
    ClearancePlanParams,
    Problem,
    clearance_penalty,
    plan_path,
    pull_keeping_clearance,
)

from ace_bt import StagePlugin, hookimpl
from ace_bt.errors import NoPathFound
from ace_bt.gridops import shortcut_path
from ace_bt.messages import FusedGrid, Path, Roadmap
from ace_bt.stages import StageContext

_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class GridAstarParams(ClearancePlanParams):
    """Parameters of :class:`GridAstar` (the window and clearance ones from
    :class:`~ace_bt_plugins.planner.common.ClearancePlanParams`)."""

    clearance_weight: float = 0.0
    """Extra cost per metre below ``clearance_ref`` beyond the inflation (default 0: the
    textbook grid A*, which hugs the inflated obstacles; 1 keeps clearance where space
    allows, see the module docstring)."""

    simplify: bool = True
    """String-pull the cell path into few line-of-sight waypoints."""


def astar_cells(
    free: np.ndarray,
    start: tuple[int, int],
    goal: tuple[int, int],
    cost: np.ndarray | None = None,
) -> np.ndarray:
    """8-connected A* over ``free`` (True = traversable). A diagonal step may pass between
    two blocked cells' corners (half a cell diagonal from their centres, inside the inflation
    margin), so that A* agrees with 8-connected labelling. Returns the (K, 2) cell path.

    ``cost``: optional per-cell factor >= 1 (same shape); a step costs its length times the
    factor of the cell it enters. The octile heuristic stays admissible.

    Raises:
        NoPathFound: if the goal is unreachable.
    """
    rows, cols = free.shape
    fl = np.ascontiguousarray(free).ravel().tolist()
    if cost is not None:
        if cost.shape != free.shape or np.any(cost[free] < 1.0):
            raise ValueError("cost must have the grid's shape and be >= 1 on free cells")
        cf = np.ascontiguousarray(cost, dtype=float).ravel().tolist()
    else:
        cf = None
    s = start[0] * cols + start[1]
    g = goal[0] * cols + goal[1]
    gr, gc = goal
    moves = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0)]
    moves += [(-1, -1, _SQRT2), (-1, 1, _SQRT2), (1, -1, _SQRT2), (1, 1, _SQRT2)]
    dist = {s: 0.0}
    parent = {s: -1}
    closed = set()
    heap = [(0.0, 0.0, s)]
    while heap:
        _, neg_g, u = heapq.heappop(heap)
        gcost = -neg_g
        if u in closed:
            continue
        if u == g:
            break
        closed.add(u)
        ur, uc = divmod(u, cols)
        for dr, dc, w in moves:
            vr, vc = ur + dr, uc + dc
            if not (0 <= vr < rows and 0 <= vc < cols):
                continue
            v = vr * cols + vc
            if not fl[v] or v in closed:
                continue
            nd = gcost + (w if cf is None else w * cf[v])
            if nd < dist.get(v, math.inf):
                dist[v] = nd
                parent[v] = u
                ar, ac = abs(vr - gr), abs(vc - gc)
                h = max(ar, ac) + (_SQRT2 - 1.0) * min(ar, ac)
                heapq.heappush(heap, (nd + h, -nd, v))
    if g not in parent:
        raise NoPathFound("A*: goal unreachable")
    out = []
    v = g
    while v != -1:
        out.append(divmod(v, cols))
        v = parent[v]
    return np.array(out[::-1], dtype=np.int64)


class GridAstar:
    """The baseline planner (follows :class:`ace_bt.stages.PlannerStage`)."""

    def __init__(self, params: GridAstarParams, ctx: StageContext) -> None:
        self.params = params
        self.ctx = ctx

    def _solve(self, prob: Problem) -> np.ndarray:
        p = self.params
        if p.clearance_weight <= 0 or p.clearance_ref <= 0:
            cells = astar_cells(~prob.inflated, prob.start_rc, prob.goal_rc)
            return shortcut_path(prob.inflated, cells.astype(float)) if p.simplify else cells
        res = prob.win.resolution
        inflation = self.ctx.robot.radius + p.margin
        dist = prob.distance()
        cost = 1.0 + p.clearance_weight * clearance_penalty(dist, inflation, p.clearance_ref)
        cells = astar_cells(~prob.inflated, prob.start_rc, prob.goal_rc, cost)
        if not p.simplify:
            return cells
        cap = inflation + p.clearance_ref
        return pull_keeping_clearance(cells.astype(float), prob.inflated, dist, cap, 0.5 * res)

    def plan(
        self,
        fused: FusedGrid,
        roadmap: Roadmap | None,
        start: tuple[float, float],
        goal: tuple[float, float],
    ) -> Path:
        """Plan from start to goal (map frame, metres); raises the typed planning errors."""
        return plan_path(fused, start, goal, self._solve, self.params, self.ctx.robot.radius)


@hookimpl
def ace_planner_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="grid_astar",
            stage="planner",
            factory=GridAstar,
            params=GridAstarParams,
            summary="8-connected A* on the inflated grid, string-pulled (baseline)",
        )
    ]
