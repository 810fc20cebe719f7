"""visibility_voronoi: ACE's dual planner, bounding-box visibility graph + Voronoi graph, A*.

What it is: the default planner (ALGORITHMS §4). Inside a crop window around start and goal
(at least ``window`` metres a side, snapped to ``window_snap`` so that nearby queries share
it) it builds the combined graph of :mod:`ace_bt_plugins.planner.visgraph` — free vertices of
the inflated obstacles' bounding boxes joined by bitangent visibility edges, plus samples of
the Voronoi graph (the roadmap stage's, when it passes one; else computed from the window's
distance transform) — and searches it. In open space the result hugs bounding boxes (short);
on narrow sidewalks the boxes of curbs and walls cover the sidewalk, their vertices are not
free, and the path runs along the Voronoi samples (maximum clearance).

Improvement over the paper (measured in ``bench/bench_planner.py``, where ``clearance_weight=0``
is the paper's plain Euclidean cost as a variant): edges pay extra per metre where their
clearance beyond the inflation is under ``clearance_ref`` (default weight 1). A path that only
grazes a corner pays little, so open-space paths stay the shortest bounding-box paths, while on
narrow sidewalks the path keeps to the Voronoi line past furniture instead of hugging it.

Caching: the graph is kept with the window's raw raster. Each query crops the grid again and
compares (under a millisecond); changed cells trigger :func:`visgraph.update_graph`, which
re-tests only the pairs that touch new nodes or cross the changed region. This does not rely
on ``FusedGrid.changed`` (which covers only the last fusion step, while the planner runs only
now and then), so no change is ever missed. Obstacles just beyond the window inflate into it
(:func:`~ace_bt_plugins.planner.common.outside_inflation`, four border strips, about 1 ms a
query); without that a path along the window's edge passed 0.40 m from a cell 5 cm outside it
(inflation 0.45 m). The distance map and the edge costs still see only the window.

Failure handling: the endpoint and window rules of :mod:`ace_bt_plugins.planner.common`. If
the graph has no path although start and goal are connected in the window (a passage without
nodes), the planner falls back to grid A* in the same window (logged), so it never reports
no_path wrongly. What it is not: a local avoider (no moving obstacles) or a smoother.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.planner.common import (
    ClearancePlanParams,
    connectivity,
    outside_inflation,
    problem_from,
)
from ace_bt_plugins.planner.grid_astar import astar_cells
from ace_bt_plugins.planner.visgraph import GraphParams, VisGraph, build_graph, query, update_graph

from ace_bt import StagePlugin, hookimpl
from ace_bt.errors import NoPathFound
from ace_bt.grid import OccupancyGrid
from ace_bt.gridops import Window, blocked_in_window, inflate, shortcut_path, window_around
from ace_bt.messages import FusedGrid, Path, Roadmap
from ace_bt.stages import StageContext

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class VisibilityVoronoiParams(ClearancePlanParams):
    """Parameters of :class:`VisibilityVoronoi` (lengths in metres; margin, p_occ,
    window_margin, max_window, clearance_weight and clearance_ref from
    :class:`~ace_bt_plugins.planner.common.ClearancePlanParams`; here the clearance penalty is
    integrated along each graph edge)."""

    window: float = 60.0
    """Least side of the planning window."""
    window_snap: float = 10.0
    """Window bounds snap to multiples of this (queries nearby reuse the cached graph)."""
    voronoi_spacing: float = 2.0
    """Spacing of the Voronoi samples inserted into the graph."""
    narrow_spacing: float = 0.4
    """Spacing of the Voronoi samples where the clearance is under ``narrow_clearance``."""
    narrow_clearance: float = 1.0
    """Clearance (m) under which a place counts as narrow."""
    voronoi_ratio: float = 0.75
    """Pruning: feature points of neighbouring cells must be this fraction of their summed
    clearances apart for the cells to count as Voronoi."""
    max_edge: float = 15.0
    """Longest visibility edge that involves a Voronoi sample (box–box edges are unlimited)."""
    voronoi_keep: float = 0.9
    """An edge between two Voronoi samples must keep this fraction of its ends' clearance."""
    use_roadmap: bool = True
    """Take the Voronoi samples from the roadmap stage when it provides a roadmap."""


@dataclass
class _Cache:
    extent: tuple[float, float, float, float]
    resolution: float
    graph: VisGraph
    outside: np.ndarray  # what obstacles beyond the window inflate into it


class VisibilityVoronoi:
    """The default planner (follows :class:`ace_bt.stages.PlannerStage`)."""

    def __init__(self, params: VisibilityVoronoiParams, ctx: StageContext) -> None:
        self.params = params
        self.ctx = ctx
        self.inflation = ctx.robot.radius + params.margin
        self.gparams = GraphParams(
            inflation=self.inflation,
            spacing=params.voronoi_spacing,
            ratio=params.voronoi_ratio,
            max_edge=params.max_edge,
            clearance_weight=params.clearance_weight,
            clearance_ref=params.clearance_ref,
            voronoi_keep=params.voronoi_keep,
            narrow_clearance=params.narrow_clearance,
            narrow_spacing=params.narrow_spacing,
        )
        self._cache: _Cache | None = None
        self.last_retested = -1
        """Pairs re-tested by the last query's graph update (-1: full build; 0: reused)."""
        self.last_node_kinds: np.ndarray | None = None
        """visgraph.BOX / VORONOI of the last path's inner nodes (None: grid A* fallback)."""

    # -- windows and the cached graph ---------------------------------------------------
    def _window(self, grid: OccupancyGrid, pts: np.ndarray, margin: float) -> Window:
        """The cached window if it holds both points well inside and is not much larger than
        a fresh one (a window grown for one hard query is not kept for easy ones)."""
        c = self._cache
        p = self.params
        fresh = window_around(grid, pts, margin, min_size_m=p.window, snap_m=p.window_snap)
        if c is not None and c.resolution == grid.resolution and margin <= p.window_margin:
            win = _window_at(grid, c.extent)
            small = win.shape[0] * win.shape[1] <= 4 * fresh.shape[0] * fresh.shape[1]
            if small and win.contains_xy(pts, margin_m=min(margin, 0.25 * p.window)):
                return win
        return fresh

    def graph_for(self, grid: OccupancyGrid, win: Window, roadmap: Roadmap | None) -> VisGraph:
        """The graph of ``win`` on ``grid``: cached, updated incrementally, or built."""
        raw = blocked_in_window(grid, win, self.params.p_occ)
        outside = outside_inflation(grid, win, self.inflation, self.params.p_occ)
        rm = roadmap if self.params.use_roadmap else None
        c = self._cache
        if (
            c is not None
            and c.resolution == grid.resolution
            and np.allclose(c.extent, win.extent)
            and c.graph.raw.shape == raw.shape
            and np.array_equal(c.outside, outside)
        ):
            g, self.last_retested = update_graph(c.graph, raw, self.gparams, rm, win.to_rc, outside)
        else:
            infl = inflate(raw, self.inflation, grid.resolution) | outside
            g = build_graph(raw, infl, grid.resolution, self.gparams, rm, win.to_rc)
            self.last_retested = -1
        self._cache = _Cache(win.extent, grid.resolution, g, outside)
        return g

    # -- planning -------------------------------------------------------------------------
    def plan(
        self,
        fused: FusedGrid,
        roadmap: Roadmap | None,
        start: tuple[float, float],
        goal: tuple[float, float],
    ) -> Path:
        """Plan from start to goal (map frame, metres); raises the typed planning errors."""
        grid = fused.grid
        p = self.params
        pts = np.array([start, goal], dtype=float)
        margin = p.window_margin
        escape = self.inflation + grid.resolution
        while True:
            win = self._window(grid, pts, margin)
            g = self.graph_for(grid, win, roadmap)
            prob = problem_from(win, g.raw, g.inflated, start, goal, escape)
            found = query(g, prob.start_rc, prob.goal_rc, self.gparams)
            if found is not None:
                cells, idx = found
                inner = idx[1:-1]
                self.last_node_kinds = g.kind[inner[inner < len(g.nodes)]]
                return Path(stamp=fused.stamp, waypoints=prob.waypoints(cells))
            same, open_border = connectivity(~g.inflated, prob.start_rc, prob.goal_rc)
            if same:
                log.info("visibility_voronoi: graph has no path; grid A* fallback in window")
                self.last_node_kinds = None
                raw_path = astar_cells(~g.inflated, prob.start_rc, prob.goal_rc)
                cells = shortcut_path(g.inflated, raw_path.astype(float))
                return Path(stamp=fused.stamp, waypoints=prob.waypoints(cells))
            x0, y0, x1, y1 = win.extent
            if not open_border or max(x1 - x0, y1 - y0) >= p.max_window:
                raise NoPathFound(f"no path from {tuple(start)} to {tuple(goal)}")
            margin = max(margin, max(x1 - x0, y1 - y0) / 2) * 2


def _window_at(grid: OccupancyGrid, extent: tuple[float, float, float, float]) -> Window:
    """The window of ``grid`` covering a metric extent (robust to grid growth)."""
    gx, gy = grid.origin
    r = grid.resolution
    c0 = math.floor((extent[0] - gx) / r + 0.5)
    r0 = math.floor((extent[1] - gy) / r + 0.5)
    c1 = math.floor((extent[2] - gx) / r + 0.5)
    r1 = math.floor((extent[3] - gy) / r + 0.5)
    return Window(r0, r1, c0, c1, (gx, gy), r)


@hookimpl
def ace_planner_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="visibility_voronoi",
            stage="planner",
            factory=VisibilityVoronoi,
            params=VisibilityVoronoiParams,
            summary="bounding-box visibility graph + Voronoi samples, A* (ACE, default)",
        )
    ]
