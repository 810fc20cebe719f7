"""Planning in windows on a city-sized grid, window growth, the cached incremental graph, and
a roadmap given by the roadmap stage."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from ace_bt_plugins.planner.diffusion import Diffusion, DiffusionParams
from ace_bt_plugins.planner.grid_astar import GridAstar, GridAstarParams
from ace_bt_plugins.planner.visgraph import VORONOI, build_graph, candidate_pairs, node_keys
from ace_bt_plugins.planner.visibility_voronoi import VisibilityVoronoi, VisibilityVoronoiParams

from ace_bt.grid import OccupancyGrid
from ace_bt.messages import FusedGrid, Roadmap
from ace_bt.stages import StageContext


def _ctx():
    return StageContext(rng=np.random.default_rng(0))


@pytest.fixture(scope="module")
def city():
    """240 m × 160 m at 0.1 m (3.84 M cells), mostly unknown, a few blocks and a long wall."""
    p = np.full((1600, 2400), 0.5, np.float32)
    rng = np.random.default_rng(3)
    for _ in range(60):
        r, c = rng.integers(0, 1550), rng.integers(0, 2350)
        p[r : r + 40, c : c + 40] = 1.0
    p[700:710, 200:1400] = 1.0  # a 120 m wall at y = 70 m, x = 20..140 m
    return OccupancyGrid((0.0, 0.0), 0.1, p)


def _clear(grid, xy, r=1.5):
    (row, col) = grid.world_to_cell(np.array([xy]))[0]
    k = int(r / grid.resolution)
    grid.prob[row - k : row + k, col - k : col + k] = 0.0


def test_each_planner_plans_in_a_small_window_on_a_city_grid(city):
    grid = city.copy()
    start, goal = (150.0, 30.0), (170.0, 40.0)
    _clear(grid, start)
    _clear(grid, goal)
    fused = FusedGrid(0.0, grid, None)
    vv = VisibilityVoronoi(VisibilityVoronoiParams(), _ctx())
    df = Diffusion(DiffusionParams(), _ctx())
    for pl in (GridAstar(GridAstarParams(), _ctx()), vv, df):
        path = pl.plan(fused, None, start, goal)
        assert np.allclose(path.waypoints[0], start) and np.allclose(path.waypoints[-1], goal)
        assert 22.0 <= path.length < 40.0
    x0, y0, x1, y1 = vv._cache.extent
    assert (x1 - x0) * (y1 - y0) <= 90.0 * 90.0
    assert df.last_field.size <= 400 * 400


@pytest.mark.slow
def test_window_grows_around_a_long_wall(city):
    grid = city.copy()
    start, goal = (80.0, 66.0), (80.0, 74.0)  # either side of the wall, its ends 60 m away
    _clear(grid, start, 1.0)
    _clear(grid, goal, 1.0)
    fused = FusedGrid(0.0, grid, None)
    for pl in (
        GridAstar(GridAstarParams(), _ctx()),
        VisibilityVoronoi(VisibilityVoronoiParams(), _ctx()),
    ):
        path = pl.plan(fused, None, start, goal)
        assert path.length > 120.0  # around an end of the wall
        assert np.allclose(path.waypoints[-1], goal)


def _corridor():
    p = np.ones((300, 600), np.float32)
    p[100:130, 20:580] = 0.0  # a 3 m wide sidewalk, 56 m long
    return OccupancyGrid((0.0, 0.0), 0.1, p)


def test_cached_graph_is_reused_and_updated_incrementally():
    grid = _corridor()
    vv = VisibilityVoronoi(VisibilityVoronoiParams(), _ctx())
    start, goal = (4.0, 11.5), (55.0, 11.5)
    p1 = vv.plan(FusedGrid(0.0, grid, None), None, start, goal)
    assert vv.last_retested == -1  # built
    vv.plan(FusedGrid(1.0, grid, None), None, (5.0, 11.5), (54.0, 11.5))
    assert vv.last_retested == 0  # reused as is
    g2 = grid.copy()
    g2.prob[112:118, 450:456] = 1.0  # a 0.6 m box appears on the centre line
    fused = FusedGrid(2.0, g2, (112, 118, 450, 456))
    p2 = vv.plan(fused, None, start, goal)
    inc = vv._cache.graph
    assert p2.length > p1.length
    # the incrementally updated graph equals a fresh build on the new grid
    fresh = build_graph(inc.raw, inc.inflated, 0.1, vv.gparams)
    n_pairs = len(candidate_pairs(fresh.nodes, fresh.kind, fresh.signs, 15.0 / 0.1))
    assert 0 < vv.last_retested < n_pairs
    assert np.array_equal(
        np.sort(node_keys(fresh.nodes, fresh.kind, fresh.raw.shape)), np.sort(inc.keys())
    )

    def edge_set(g):
        k = g.keys()
        return {tuple(sorted((k[i], k[j]))) for i, j in g.edges}

    assert edge_set(fresh) == edge_set(inc)


def test_roadmap_samples_are_used_when_given():
    grid = _corridor()
    line = np.stack([np.linspace(3.0, 57.0, 55), np.full(55, 11.5)], axis=1)
    roadmap = Roadmap(
        stamp=0.0,
        nodes=line[[0, -1]],
        edges=np.array([[0, 1]]),
        clearance=np.array([1.5]),
        polylines=(line,),
        junction=np.array([False, False]),
    )
    vv = VisibilityVoronoi(VisibilityVoronoiParams(), _ctx())
    path = vv.plan(FusedGrid(0.0, grid, roadmap), roadmap, (4.0, 10.8), (55.0, 12.2))
    g = vv._cache.graph
    _x0, y0, _, _ = vv._cache.extent
    vor_y = y0 + (g.nodes[g.kind == VORONOI, 0] + 0.5) * 0.1
    assert len(vor_y) >= 20
    assert np.all(np.abs(vor_y - 11.5) <= 0.1)  # on the roadmap's line
    assert np.allclose(path.waypoints[-1], (55.0, 12.2))


def test_obstacles_just_outside_the_window_still_inflate_into_it():
    """The window planners inflate on a padded crop: a row of obstacle cells 0.3 m below the
    window's bottom edge blocks the window's first cells, and the distance map sees it."""
    from ace_bt_plugins.planner.common import make_problem

    from ace_bt.gridops import window_around

    p = np.zeros((100, 100), np.float32)
    p[4, :] = 1.0  # y = 0.45
    grid = OccupancyGrid((0.0, 0.0), 0.1, p)
    start, goal = (2.0, 3.6), (8.0, 3.6)
    win = window_around(grid, np.array([start, goal]), 3.0)  # bottom edge at y = 0.6
    assert win.row0 == 6
    prob = make_problem(grid, start, goal, win, 0.45, 0.65, 0.55)
    assert not prob.raw.any()
    inside = win.to_cell(np.array([[0.5, 1.0], [9.5, 1.0]]))[:, 1]  # window cols over the grid
    cols = slice(inside[0], inside[1])
    assert prob.inflated[0, cols].all() and prob.inflated[2, cols].all()
    assert not prob.inflated[4, cols].any()
    assert prob.dist[0, 50] == pytest.approx(0.2)
    for planner in (
        GridAstar(GridAstarParams(window_margin=3.0), _ctx()),
        GridAstar(GridAstarParams(window_margin=3.0, clearance_weight=1.0), _ctx()),
        Diffusion(DiffusionParams(window_margin=3.0), _ctx()),
    ):
        wp = planner.plan(FusedGrid(0.0, grid, None), None, (2.0, 1.0), (8.0, 1.0)).waypoints
        assert wp[:, 1].min() >= 0.45 + 0.45 - 0.05


def test_visibility_voronoi_keeps_the_inflation_from_obstacles_beyond_its_window():
    """visibility_voronoi inflates its own cached crop: a row of cells 5 cm beyond the
    window's top edge, and a wall leaving a gap just under it, made its path pass 0.40 m from
    that row (inflation 0.45 m). Obstacles just outside now inflate into the crop, also when
    the cached graph is updated."""
    from scipy.spatial import cKDTree

    from ace_bt.gridops import window_around

    res, p = 0.1, np.zeros((800, 1000), np.float32)  # 100 m x 80 m from (0, -20)
    start, goal = (10.0, 20.0), (70.0, 20.0)
    vv = VisibilityVoronoi(VisibilityVoronoiParams(), _ctx())
    pp = vv.params
    win = window_around(OccupancyGrid((0.0, -20.0), res, p), np.array([start, goal]),
                        pp.window_margin, min_size_m=pp.window, snap_m=pp.window_snap)  # fmt: skip
    top = win.extent[3]
    p[: round((top - 0.7 + 20) / res), 399:401] = 1.0  # wall at x = 40 up to the gap
    p[round((top + 0.05 + 20) / res), :] = 1.0  # the row beyond the window
    grid = OccupancyGrid((0.0, -20.0), res, p)
    occ = cKDTree(grid.cell_to_world(np.argwhere(p >= 0.65)))

    def least(path):
        wp = path.waypoints
        dense = np.concatenate([np.linspace(a, b, 400) for a, b in itertools.pairwise(wp)])
        return occ.query(dense)[0].min()

    assert least(vv.plan(FusedGrid(0.0, grid, None), None, start, goal)) >= vv.inflation - 1e-6
    # the cached graph of that window, updated after a change far from the edge, keeps it
    from ace_bt_plugins.planner.common import outside_inflation

    vv.graph_for(grid, win, None)
    p[100, 500] = 1.0
    grid2 = OccupancyGrid((0.0, -20.0), res, p)
    g = vv.graph_for(grid2, win, None)
    assert vv.last_retested >= 0  # updated, not rebuilt
    band = outside_inflation(grid2, win, vv.inflation)
    assert band[-1].all() and g.inflated[band].all()
