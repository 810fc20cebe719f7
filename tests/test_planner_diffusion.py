"""Unsteady diffusion (ALGORITHMS §10): update, convergence, steady state, underflow, segments."""

from __future__ import annotations

import numpy as np
import pytest
from ace_bt_plugins.planner.diffusion import Diffusion, DiffusionParams
from ace_bt_plugins.planner.diffusion_core import (
    _diffuse_log,
    ascend,
    check_gamma,
    diffuse,
    segments,
    steady_state,
)

from ace_bt.grid import OccupancyGrid
from ace_bt.gridops import inflate, line_of_sight
from ace_bt.messages import FusedGrid
from ace_bt.stages import StageContext


def _free(shape=(30, 40)):
    free = np.ones(shape, bool)
    free[5:25, 18:21] = False  # a wall with gaps above and below
    return free


def test_one_update_matches_the_formula():
    free = np.ones((5, 5), bool)
    free[0, 0] = False
    lu = diffuse(free, (2, 2), 1, 0.02)
    u = np.exp(lu)
    assert u[2, 2] == 1.0
    assert np.isclose(u[1, 1], 1 / 9)  # (Σ neighbours + u)/(1+M) − γu with u = 0
    u2 = np.exp(diffuse(free, (2, 2), 2, 0.02))
    # second step at (1, 2): the goal holds 1; (1,1), (1,3), (2,1), (2,3) and itself 1/9
    expect = (1 + 4 / 9 + 1 / 9) / 9 - 0.02 * (1 / 9)
    assert np.isclose(u2[1, 2], expect)
    assert u2[0, 0] == 0.0


def test_four_neighbour_variant_and_gamma_bounds():
    lu = diffuse(np.ones((5, 5), bool), (2, 2), 1, 0.0, neighbours=4)
    u = np.exp(lu)
    assert np.isclose(u[1, 2], 0.2) and u[1, 1] == 0.0
    with pytest.raises(ValueError):
        check_gamma(0.1, 8)
    with pytest.raises(ValueError):
        DiffusionParams(mode="fast")


def test_log_space_kernel_equals_the_linear_one():
    free = _free()
    lin = diffuse(free, (15, 5), 60, 0.01)
    part = diffuse(free, (15, 5), 20, 0.01)
    rest = _diffuse_log(free, (15, 5), 40, 0.01, 8, part)
    ok = np.isfinite(lin)
    assert np.array_equal(ok, np.isfinite(rest))
    assert np.allclose(lin[ok], rest[ok], atol=1e-9)


def test_no_underflow_far_from_the_goal():
    free = np.ones((3, 1200), bool)  # a long corridor: far values are below float64's range
    lu = diffuse(free, (1, 0), 1300, 0.0)
    assert np.isfinite(lu[1, 1199]) and lu[1, 1199] < -800  # e^-800 underflows float64
    path = ascend(lu, (1, 1199), (1, 0), free)
    assert path is not None and len(path) == 1200


def test_iterations_converge_to_the_steady_state_and_give_the_same_path():
    free = _free()
    goal, start = (15, 3), (12, 36)
    steady = steady_state(free, goal, 0.01)
    prev = None
    for k in (100, 400, 3000):
        lu = diffuse(free, goal, k, 0.01)
        err = np.nanmax(np.abs(np.exp(lu) - np.exp(steady)))
        if prev is not None:
            assert err < prev
        prev = err
    assert prev < 1e-12
    p_unsteady = ascend(lu, start, goal, free)
    p_steady = ascend(steady, start, goal, free)
    assert p_unsteady is not None
    assert np.array_equal(p_unsteady, p_steady)


def test_ascent_climbs_and_avoids_obstacles():
    free = _free()
    lu = steady_state(free, (15, 3), 0.01)
    path = ascend(lu, (15, 36), (15, 3), free)
    assert tuple(path[0]) == (15, 36) and tuple(path[-1]) == (15, 3)
    assert free[path[:, 0], path[:, 1]].all()
    vals = lu[path[:, 0], path[:, 1]]
    assert np.all(np.diff(vals) > 0)


@pytest.mark.parametrize("mode", ["deviation", "shortest"])
def test_segment_modes_are_collision_free(mode):
    free = _free()
    blocked = ~free
    lu = steady_state(free, (15, 3), 0.0)
    cells = ascend(lu, (15, 36), (15, 3), free)
    seg = segments(cells, blocked, tol=1.0, min_len=2.0, mode=mode)
    assert np.array_equal(seg[0], cells[0]) and np.array_equal(seg[-1], cells[-1])
    assert line_of_sight(blocked, seg[:-1], seg[1:]).all()
    assert len(seg) < len(cells)


def test_shortest_mode_is_no_longer_than_minimal_deviation():
    free = _free()
    lu = steady_state(free, (15, 3), 0.0)
    cells = ascend(lu, (15, 36), (15, 3), free)
    dev = segments(cells, ~free, 0.5, 1.0, "deviation")
    sho = segments(cells, ~free, 0.5, 1.0, "shortest")

    def length(p):
        return np.linalg.norm(np.diff(p, axis=0), axis=1).sum()

    assert length(sho) <= length(dev) + 1e-9
    assert len(sho) <= len(dev)


@pytest.mark.parametrize("mode", ["unsteady", "steady"])
def test_plugin_plans_around_a_wall(mode):
    p = np.zeros((60, 80), np.float32)
    p[10:50, 38:41] = 1.0
    grid = OccupancyGrid((0.0, 0.0), 0.1, p)
    pl = Diffusion(DiffusionParams(mode=mode), StageContext(rng=np.random.default_rng(0)))
    path = pl.plan(FusedGrid(0.0, grid, None), None, (1.0, 3.0), (7.0, 3.0))
    infl = inflate(p >= 0.65, 0.45, 0.1)
    rc = grid.world_to_cell(path.waypoints).astype(float)
    assert line_of_sight(infl, rc[:-1], rc[1:]).all()
    assert np.allclose(path.waypoints[0], (1.0, 3.0)) and np.allclose(
        path.waypoints[-1], (7.0, 3.0)
    )
    assert 6.0 < path.length < 12.0
