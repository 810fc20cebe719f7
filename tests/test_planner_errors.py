"""Typed planning errors and the endpoint rule, for every built-in planner."""

from __future__ import annotations

import numpy as np
import pytest
from ace_bt_plugins.planner.diffusion import Diffusion, DiffusionParams
from ace_bt_plugins.planner.grid_astar import GridAstar, GridAstarParams
from ace_bt_plugins.planner.visibility_voronoi import VisibilityVoronoi, VisibilityVoronoiParams

from ace_bt.errors import ErrorCode, GoalOccupied, NoPathFound, StartOccupied
from ace_bt.grid import OccupancyGrid
from ace_bt.gridops import inflate
from ace_bt.messages import FusedGrid
from ace_bt.plugins import make_plugin_manager
from ace_bt.stages import PlannerStage, StageContext

PLANNERS = {
    "grid_astar": lambda ctx: GridAstar(GridAstarParams(), ctx),
    "visibility_voronoi": lambda ctx: VisibilityVoronoi(VisibilityVoronoiParams(), ctx),
    "diffusion": lambda ctx: Diffusion(DiffusionParams(), ctx),
}


def _planner(name):
    return PLANNERS[name](StageContext(rng=np.random.default_rng(0)))


def _room_grid():
    """20 m × 12 m, a closed room (walls 0.2 m) at x 12..18, y 3..9, a pillar at (5, 6)."""
    p = np.zeros((120, 200), np.float32)
    p[30:90, 120:122] = p[30:90, 178:180] = 1
    p[30:32, 120:180] = p[88:90, 120:180] = 1
    p[58:62, 48:52] = 1
    return FusedGrid(0.0, OccupancyGrid((0.0, 0.0), 0.1, p), None)


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_planners_follow_the_protocol_and_register(name):
    assert isinstance(_planner(name), PlannerStage)
    pm = make_plugin_manager()
    names = {p.name for group in pm.hook.ace_planner_plugins() for p in group}
    assert name in names


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_no_path_into_a_closed_room(name):
    with pytest.raises(NoPathFound) as e:
        _planner(name).plan(_room_grid(), None, (3.0, 3.0), (15.0, 6.0))
    assert e.value.code is ErrorCode.NO_PATH


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_start_in_an_occupied_cell(name):
    with pytest.raises(StartOccupied) as e:
        _planner(name).plan(_room_grid(), None, (5.0, 6.0), (2.0, 2.0))
    assert e.value.code is ErrorCode.START_OCCUPIED


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_goal_in_an_occupied_cell(name):
    with pytest.raises(GoalOccupied) as e:
        _planner(name).plan(_room_grid(), None, (2.0, 2.0), (12.1, 6.0))
    assert e.value.code is ErrorCode.GOAL_OCCUPIED


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_start_inside_the_inflation_escapes_and_goal_snaps_out(name):
    fused = _room_grid()
    start = (5.0, 5.6)  # 0.15 m below the pillar's face at y = 5.8: inflated, not occupied
    goal = (11.7, 6.0)  # 0.25 m left of the room's wall at x = 12.0
    path = _planner(name).plan(fused, None, start, goal)
    wp = path.waypoints
    assert np.allclose(wp[0], start)
    infl = inflate(fused.grid.prob >= 0.65, 0.45, 0.1)
    second = fused.grid.world_to_cell(wp[1:2])[0]
    assert not infl[second[0], second[1]]
    assert np.hypot(*(wp[-1] - goal)) <= 0.45 + 0.15
    last = fused.grid.world_to_cell(wp[-1:])[0]
    assert not infl[last[0], last[1]]


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_start_equals_goal(name):
    path = _planner(name).plan(_room_grid(), None, (2.0, 2.0), (2.0, 2.0))
    assert path.length < 1e-9 and len(path.waypoints) >= 1


@pytest.mark.parametrize("module", ["grid_astar", "visibility_voronoi", "diffusion"])
def test_check_plugin_passes(module):
    import importlib

    from ace_bt.testing import check_plugin

    mod = importlib.import_module(f"ace_bt_plugins.planner.{module}")
    assert check_plugin(mod) == [f"planner/{module}: descriptor, protocol, smoke call, determinism"]
