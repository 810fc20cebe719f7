"""The paper's three situations for visibility_voronoi (ALGORITHMS §4), against the textbook
grid A* (grid_astar with ``clearance_weight=0``)."""

from __future__ import annotations

import importlib.util
from pathlib import Path as FsPath

import numpy as np
import pytest
from ace_bt_plugins.planner.grid_astar import GridAstar, GridAstarParams
from ace_bt_plugins.planner.visgraph import BOX, VORONOI
from ace_bt_plugins.planner.visibility_voronoi import VisibilityVoronoi, VisibilityVoronoiParams

from ace_bt.gridops import inflate, path_clearance, polyline_collides
from ace_bt.messages import FusedGrid
from ace_bt.stages import StageContext

_spec = importlib.util.spec_from_file_location(
    "planner_scenes", FsPath(__file__).parent / "data" / "planner" / "scenes.py"
)
scenes = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(scenes)

RADIUS = 0.4


def _ctx():
    return StageContext(rng=np.random.default_rng(0))


def _run(scene):
    grid, start, goal = scene()
    fused = FusedGrid(0.0, grid, None)
    vv = VisibilityVoronoi(VisibilityVoronoiParams(), _ctx())
    pv = vv.plan(fused, None, start, goal)
    # the textbook grid A* (no clearance cost) is the baseline the paper's claims are about
    pa = GridAstar(GridAstarParams(clearance_weight=0.0), _ctx()).plan(fused, None, start, goal)
    blocked = grid.prob >= 0.65
    for p in (pv, pa):
        assert np.allclose(p.waypoints[0], start) and np.allclose(p.waypoints[-1], goal)
        assert not polyline_collides(p.waypoints, inflate(blocked, RADIUS, 0.1), (0, 0), 0.1)
    cv = path_clearance(pv.waypoints, blocked, (0, 0), 0.1) - RADIUS
    ca = path_clearance(pa.waypoints, blocked, (0, 0), 0.1) - RADIUS
    return vv, pv, pa, cv, ca


def test_narrow_sidewalk_gives_the_maximum_clearance_path():
    vv, pv, pa, cv, ca = _run(scenes.narrow_sidewalk)
    assert set(vv.last_node_kinds.tolist()) == {VORONOI}
    assert pv.length <= 1.10 * pa.length
    assert cv.min() >= 0.15 and cv.min() >= 1.5 * max(ca.min(), 0.01)
    # on the 2.4 m sidewalk the centre line has 1.2 - 0.4 = 0.8 m clearance
    assert cv.mean() > 0.6


def test_open_intersection_gives_the_shortest_bounding_box_path():
    vv, pv, pa, _cv, _ca = _run(scenes.open_intersection)
    assert BOX in vv.last_node_kinds.tolist()
    assert pv.length <= pa.length * 1.001
    straight = np.hypot(*(np.subtract(pv.waypoints[-1], pv.waypoints[0])))
    assert pv.length < 1.02 * straight


def test_mixed_scene_uses_both_kinds_of_node():
    vv, pv, pa, _cv, _ca = _run(scenes.mixed)
    kinds = set(vv.last_node_kinds.tolist())
    assert kinds == {BOX, VORONOI}
    assert pv.length <= 1.05 * pa.length


@pytest.mark.parametrize("weight", [0.0, 1.0])
def test_clearance_weight_never_lowers_clearance_on_the_narrow_sidewalk(weight):
    grid, start, goal = scenes.narrow_sidewalk()
    vv = VisibilityVoronoi(VisibilityVoronoiParams(clearance_weight=weight), _ctx())
    p = vv.plan(FusedGrid(0.0, grid, None), None, start, goal)
    c = path_clearance(p.waypoints, grid.prob >= 0.65, (0, 0), 0.1) - RADIUS
    assert c.min() >= 0.15
