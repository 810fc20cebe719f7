"""Property: on random obstacle fields every returned path connects start and goal and keeps
out of the inflated obstacles; planners agree on whether a path exists."""

from __future__ import annotations

import numpy as np
import pytest
from ace_bt_plugins.planner.diffusion import Diffusion, DiffusionParams
from ace_bt_plugins.planner.grid_astar import GridAstar, GridAstarParams
from ace_bt_plugins.planner.visibility_voronoi import VisibilityVoronoi, VisibilityVoronoiParams
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from ace_bt.errors import NoPathFound
from ace_bt.grid import OccupancyGrid
from ace_bt.gridops import inflate, resample_polyline
from ace_bt.messages import FusedGrid
from ace_bt.stages import StageContext

RES = 0.1
INFLATION = 0.45
# cells are inflated centre to centre and segments are sampled every half cell, so a path may
# come up to half a cell diagonal closer to a blocked cell's centre than the inflation
TOLERANCE = 0.5 * RES * np.sqrt(2) + 1e-6


def _field(seed: int, n: int, size: int = 100):
    rng = np.random.default_rng(seed)
    p = np.zeros((size, size), np.float32)
    for _ in range(n):
        r, c = rng.integers(0, size, 2)
        h, w = rng.integers(1, size // 4, 2)
        p[r : r + h, c : c + w] = 1.0
    # unknown (0.5) patches are free for planning
    r, c = rng.integers(0, size - 10, 2)
    p[r : r + 10, c : c + 10] = np.where(p[r : r + 10, c : c + 10] > 0.9, 1.0, 0.5)
    return OccupancyGrid((0.0, 0.0), RES, p), rng


def _pick_free(infl, rng):
    free = np.argwhere(~infl)
    return free[rng.integers(len(free))]


def _planners():
    ctx = StageContext(rng=np.random.default_rng(0))
    return {
        "grid_astar": GridAstar(GridAstarParams(window_margin=3.0), ctx),
        "visibility_voronoi": VisibilityVoronoi(
            VisibilityVoronoiParams(window=12.0, window_margin=3.0), ctx
        ),
        "diffusion": Diffusion(DiffusionParams(window_margin=3.0), ctx),
    }


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1), st.integers(3, 30))
def test_paths_are_collision_free_and_connect(seed, n):
    grid, rng = _field(seed, n)
    blocked = grid.prob >= 0.65
    infl = inflate(blocked, INFLATION, RES)
    if (~infl).sum() < 2:
        return
    s_rc, g_rc = _pick_free(infl, rng), _pick_free(infl, rng)
    start = tuple(grid.cell_to_world(s_rc))
    goal = tuple(grid.cell_to_world(g_rc))
    fused = FusedGrid(0.0, grid, None)
    centres = grid.cell_to_world(np.argwhere(blocked))
    tree = cKDTree(centres) if len(centres) else None
    outcome = {}
    for name, planner in _planners().items():
        try:
            path = planner.plan(fused, None, start, goal)
        except NoPathFound:
            outcome[name] = False
            continue
        outcome[name] = True
        wp = path.waypoints
        assert np.allclose(wp[0], start) and np.allclose(wp[-1], goal), name
        if tree is not None:
            dense = resample_polyline(wp, RES / 10)
            d, _ = tree.query(dense)
            assert d.min() >= INFLATION - TOLERANCE, (name, d.min())
    assert len(set(outcome.values())) == 1, outcome


@pytest.mark.parametrize("seed", range(3))
def test_planners_find_a_path_whenever_astar_does(seed):
    grid, rng = _field(seed + 100, 12)
    infl = inflate(grid.prob >= 0.65, INFLATION, RES)
    start = tuple(grid.cell_to_world(_pick_free(infl, rng)))
    goal = tuple(grid.cell_to_world(_pick_free(infl, rng)))
    fused = FusedGrid(0.0, grid, None)
    results = {}
    for name, planner in _planners().items():
        try:
            results[name] = planner.plan(fused, None, start, goal).length
        except NoPathFound:
            results[name] = None
    if results["grid_astar"] is not None:
        assert all(v is not None for v in results.values()), results
        # visibility_voronoi is any-angle: never much longer than the 8-connected baseline
        assert results["visibility_voronoi"] <= 1.15 * results["grid_astar"] + 0.5
