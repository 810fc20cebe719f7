"""frontiers: goals at the known/unknown boundary, ratings, reachability, nothing when known."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ace_bt_plugins.exploration.frontiers import (
    Frontiers,
    FrontiersParams,
    frontier_cells,
    frontier_goals,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import FusedGrid
from ace_bt.stages import ExplorationStage, StageContext

RES = 0.1


def room(known_until_x: float, size: float = 10.0) -> OccupancyGrid:
    """A walled square room; cells left of ``known_until_x`` are observed (free or wall)."""
    g = OccupancyGrid.empty(0.0, 0.0, size, size, RES)
    n = g.shape[0]
    wall = np.zeros(g.shape, dtype=bool)
    wall[:3, :] = wall[-3:, :] = wall[:, :3] = wall[:, -3:] = True
    xs = g.cell_to_world(np.stack(np.nonzero(np.ones(g.shape)), axis=1))[:, 0].reshape(n, n)
    seen = xs < known_until_x
    g.observed[seen] = True
    g.prob[seen] = np.where(wall[seen], 0.95, 0.05)
    return g


def goals(g, xy=(2.0, 5.0), **kw):
    return frontier_goals(g, xy, FrontiersParams(**kw), radius=0.4)


def test_half_known_room_has_goals_at_the_boundary_looking_into_the_unknown() -> None:
    out = goals(room(5.0), segment_m=20.0)
    assert len(out) == 1
    g = out[0]
    assert abs(g.x - 4.95) < 0.11 and 1.0 < g.y < 9.0
    assert abs(g.heading) < 0.1  # looking +x, into the unknown half
    assert g.rating > 0


def test_long_frontiers_are_split_into_pieces() -> None:
    out = goals(room(5.0))  # the 9.4 m frontier, in tiles of 5 m
    assert len(out) == 2
    assert all(abs(g.x - 4.95) < 0.11 and abs(g.heading) < 0.1 for g in out)
    assert sorted(round(g.y) for g in out) == [3, 7]


def test_goal_keeps_clearance_from_walls() -> None:
    grid = room(5.0)
    for g in goals(grid):
        rc = grid.world_to_cell(np.array([g.x, g.y]))
        assert grid.observed[rc[0], rc[1]] and grid.prob[rc[0], rc[1]] < 0.35
        assert min(g.y - 0.3, 9.7 - g.y) >= 0.5


def test_no_goals_when_everything_is_known() -> None:
    assert goals(room(100.0)) == []


def _two_doors(door_a: tuple[float, float], door_b: tuple[float, float]) -> OccupancyGrid:
    """A known room (x < 6) whose east wall at x = 6 has two doors onto unknown space."""
    g = room(6.3)
    g.prob[:, 57:63] = 0.95
    for y0, y1 in (door_a, door_b):
        rows = slice(int(y0 / RES), int(y1 / RES))
        g.prob[rows, 57:63] = 0.05  # the doorway is seen free; beyond it is unknown
    return g


def test_larger_frontier_rates_higher_at_equal_distance() -> None:
    out = goals(_two_doors((2.0, 3.0), (6.5, 8.5)), xy=(3.0, 5.0))
    assert len(out) == 2
    assert out[0].y > out[1].y  # the 2 m door beats the 1 m door
    assert out[0].rating > out[1].rating


def test_closer_frontier_rates_higher_at_equal_size() -> None:
    out = goals(_two_doors((1.0, 2.5), (7.5, 9.0)), xy=(4.0, 2.0))
    assert len(out) == 2 and out[0].y < 5.0 < out[1].y


def test_frontiers_smaller_than_min_size_are_ignored() -> None:
    g = _two_doors((2.0, 2.4), (6.0, 8.0))
    assert len(goals(g, clearance=0.1, cost="euclidean")) == 1
    assert len(goals(g, clearance=0.1, cost="euclidean", min_size_m=0.2)) == 2
    # and the robot (0.8 m wide) fits through a 0.4 m door neither to stand in it nor to pass
    assert len(goals(g, min_size_m=0.2, cost="euclidean")) == 1
    assert len(goals(g, min_size_m=0.2, clearance=0.1)) == 1


def test_unreachable_frontier_is_dropped_by_geodesic_cost_only() -> None:
    g = room(5.0)
    g.prob[:, 18:22] = 0.95  # a wall across the room at x = 2: the robot is shut in at x < 1.8
    assert goals(g, xy=(1.0, 5.0)) == []
    assert len(goals(g, xy=(1.0, 5.0), cost="euclidean")) == 2


def test_geodesic_cost_goes_round_a_wall() -> None:
    g = room(8.0)
    g.prob[20:100, 48:52] = 0.95  # a wall from the bottom up to y = 2 m short of the top
    near = goals(g, xy=(4.0, 5.0), cost="euclidean")[0].rating
    far = goals(g, xy=(4.0, 5.0))[0].rating
    assert far < near  # the detour round the wall costs more than the straight line


def test_frontier_cells_are_free_and_next_to_unknown() -> None:
    g = room(5.0)
    f = frontier_cells(g)
    assert f.any()
    assert np.all(g.observed[f]) and np.all(g.prob[f] < 0.35)
    cols = np.nonzero(f.any(axis=0))[0]
    assert set(cols) == {49}


def test_plugin_follows_the_protocol() -> None:
    stage = Frontiers(FrontiersParams(period_s=2.0), StageContext(np.random.default_rng(0)))
    assert isinstance(stage, ExplorationStage) and stage.period_s == 2.0
    out = stage.goals(FusedGrid(0.0, room(5.0), None), Pose2D(2.0, 5.0, 0.0), 0.0)
    assert len(out) == 2
    with pytest.raises(ValueError, match="geodesic"):
        Frontiers(FrontiersParams(cost="astar"), StageContext(np.random.default_rng(0)))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), known=st.floats(0.1, 0.9))
def test_random_maps_give_sorted_goals_on_free_cells(seed, known) -> None:
    rng = np.random.default_rng(seed)
    g = OccupancyGrid.empty(0.0, 0.0, 6.0, 6.0, RES)
    blobs = ndimage_blobs(rng, g.shape, known)
    g.observed[:] = blobs
    g.prob[:] = np.where(blobs, np.where(rng.random(g.shape) < 0.03, 0.95, 0.05), 0.5)
    out = goals(g, xy=(3.0, 3.0), cost="euclidean")
    assert [x.rating for x in out] == sorted((x.rating for x in out), reverse=True)
    for x in out:
        rc = g.world_to_cell(np.array([x.x, x.y]))
        assert g.observed[rc[0], rc[1]] and g.prob[rc[0], rc[1]] < 0.35
        assert math.isfinite(x.heading) and x.rating > 0


def ndimage_blobs(rng, shape, fraction):
    from scipy import ndimage

    noise = ndimage.gaussian_filter(rng.random(shape), 4.0)
    return noise < np.quantile(noise, fraction)


def test_the_raster_edge_counts_as_unknown() -> None:
    g = OccupancyGrid.empty(0.0, 0.0, 4.0, 4.0, RES)
    g.observed[:] = True
    g.prob[:] = 0.05  # all seen free, no walls: the map simply ends
    out = goals(g, xy=(2.0, 2.0), segment_m=1.0)
    assert out and all(min(x.x, x.y, 4.0 - x.x, 4.0 - x.y) < 0.6 for x in out)


def test_check_plugin() -> None:
    import ace_bt_plugins.exploration.frontiers as module

    from ace_bt.testing import check_plugin

    assert check_plugin(module)
