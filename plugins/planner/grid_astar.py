"""grid_astar: 8-connected A* on the inflated fused grid, the baseline planner.

What it is: a heap A* with the octile-distance heuristic over the free cells of a crop window
(obstacles ``p >= p_occ`` inflated by the robot radius plus ``margin``; unknown is free),
followed by line-of-sight string pulling so that the waypoints are few and still never enter
the inflated obstacles. Endpoint and window rules: :mod:`ace_bt_plugins.planner.common`.
What it is not: a clearance-aware planner (it hugs the inflated obstacles; that is what the
other planners are measured against).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.planner.common import Problem, WindowPlanParams, plan_path

from ace_bt import StagePlugin, hookimpl
from ace_bt.errors import NoPathFound
from ace_bt.gridops import shortcut_path
from ace_bt.messages import FusedGrid, Path, Roadmap
from ace_bt.stages import StageContext

_SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class GridAstarParams(WindowPlanParams):
    """Parameters of :class:`GridAstar` (the window ones from :class:`WindowPlanParams`)."""

    simplify: bool = True
    """String-pull the cell path into few line-of-sight waypoints."""


def astar_cells(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray:
    """8-connected A* over ``free`` (True = traversable). A diagonal step may pass between
    two blocked cells' corners (half a cell diagonal from their centres, inside the inflation
    margin), so that A* agrees with 8-connected labelling. Returns the (K, 2) cell path.

    Raises:
        NoPathFound: if the goal is unreachable.
    """
    rows, cols = free.shape
    fl = np.ascontiguousarray(free).ravel().tolist()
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
            nd = gcost + w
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
        cells = astar_cells(~prob.inflated, prob.start_rc, prob.goal_rc)
        if self.params.simplify:
            return shortcut_path(prob.inflated, cells.astype(float))
        return cells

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
