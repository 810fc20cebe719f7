"""Log-odds mapping with free-space ray tracing, and the map correlation of eq 3-5."""

from __future__ import annotations

import math

import numpy as np
from ace_bt_plugins.slam.mapping import (
    MapModel,
    SinglePoseMapper,
    map_correlation,
    place,
    scan_samples,
)

from ace_bt.geometry import Pose2D
from ace_bt.messages import LaserScan
from ace_bt.testing import slam_world as syn


def _scan(ranges, range_max=30.0) -> LaserScan:
    r = np.asarray(ranges, dtype=float)
    n = r.size
    return LaserScan(0.0, -math.pi / 2, math.pi / (n - 1), r, range_max, Pose2D(0, 0, 0), 0.12)


def _wall_world():
    """A 10 m x 10 m room around the origin, walls 5 m from it, noise-free."""
    return syn.World(syn.box(0.0, 0.0, 10.0, 10.0), sigma=0.0, p_max_range=0)


def test_a_wall_ahead_is_occupied_the_space_before_it_free_and_behind_it_unknown():
    world = _wall_world()
    scan = world.scan(Pose2D(-0.25, 0, 0), 0.0)
    grid = SinglePoseMapper(MapModel()).add_scan(scan, Pose2D(-0.25, 0.0, 0.0), 1.0)
    # the sensor sits 0.25 m ahead of the robot, so it is at the origin: the wall is at x = 5
    assert grid.value_at(np.array([[5.02, 0.03]]))[0] > 0.65
    assert grid.value_at(np.array([[2.5, 0.0]]))[0] < 0.45  # one free update: l = -0.4
    rc = grid.world_to_cell(np.array([[7.0, 0.0], [2.5, 1.0], [-3.0, 0.0]]))
    assert grid.observed[rc[:, 0], rc[:, 1]].tolist() == [False, True, False]
    assert grid.stamp == 1.0


def test_free_samples_are_about_one_per_cell_and_returns_come_last():
    scan = _wall_world().scan(Pose2D(-0.25, 0, 0), 0.0)
    s = scan_samples(scan, MapModel())
    assert s.n_occ == 181
    assert np.all(s.value[-s.n_occ :] == 1) and np.all(s.value[: -s.n_occ] == 0)
    # the half room (50 m²) holds 5000 cells, less the strip before the walls
    n_free = s.size - s.n_occ
    assert 3500 < n_free < 5000
    cells = np.floor(s.points[: -s.n_occ]).astype(int)
    assert np.unique(cells, axis=0).shape[0] == n_free


def test_max_range_beams_clear_only_up_to_max_range_free_and_a_blank_scan_is_empty():
    s = scan_samples(_scan(np.full(181, 30.0)), MapModel(max_range_free=0.0))
    assert s.size == 0
    s = scan_samples(_scan(np.full(181, 30.0)), MapModel(max_range_free=3.0))
    assert s.n_occ == 0
    assert np.hypot(*(s.points.T * 0.1)).max() <= 3.0 + 1e-6


def test_nan_ranges_are_treated_as_max_range():
    r = np.full(181, 4.0)
    r[10] = np.nan
    s = scan_samples(_scan(r), MapModel())
    assert s.n_occ == 180 and np.isfinite(s.points).all()


def test_map_correlation_drops_away_from_the_pose_the_map_was_built_at():
    world, _, start = syn.block_city(np.random.default_rng(2))
    model = MapModel()
    mapper = SinglePoseMapper(model)
    for dx in np.arange(0.0, 3.0, 0.5):
        pose = Pose2D(dx, 0.0, 0.0)
        mapper.add_scan(world.scan(start.compose(pose), 0.0), pose, 0.0)
    s = scan_samples(world.scan(start.compose(Pose2D(1.25, 0.0, 0.0)), 0.0), model)
    poses = np.array([[1.25, 0, 0], [1.25, 0.1, 0], [1.25, -0.1, 0], [1.25, 0, 0.05]])
    store = mapper.store
    rho = np.array([map_correlation(store, place(store, s, p[None, :], 0.1), s)[0] for p in poses])
    assert rho[0] > 0.7
    assert np.all(rho[0] > rho[1:] + 0.05), rho


def test_a_dropout_between_wall_returns_clears_no_free_space_through_the_wall():
    world = _wall_world()
    scan = world.scan(Pose2D(-0.25, 0, 0), 0.0)
    ranges = scan.ranges.copy()
    ranges[90] = scan.range_max  # the beam straight ahead (x axis) reads max range
    scan = LaserScan(scan.stamp, scan.angle_min, scan.angle_increment, ranges, scan.range_max,
                     scan.mount, scan.height)  # fmt: skip
    grid = SinglePoseMapper(MapModel()).add_scan(scan, Pose2D(-0.25, 0.0, 0.0), 1.0)
    rc = grid.world_to_cell(np.array([[6.0, 0.0], [8.0, 0.0], [4.0, 0.0]]))
    assert grid.observed[rc[:, 0], rc[:, 1]].tolist() == [False, False, True]
    # an open sector (every beam max range) still clears max_range_free
    free = scan_samples(_scan(np.full(181, 30.0)), MapModel())
    assert free.reach * 0.1 > 9.5


def test_the_grid_reports_where_it_changed_so_fusion_can_update_only_there():
    world = _wall_world()
    mapper = SinglePoseMapper(MapModel())
    grid = mapper.add_scan(world.scan(Pose2D(-0.25, 0, 0), 0.0), Pose2D(-0.25, 0.0, 0.0), 1.0)
    rev = grid.revision
    assert grid.changes_since(rev) is None
    again = mapper.add_scan(world.scan(Pose2D(-0.25, 0, 0), 0.0), Pose2D(-0.25, 0.0, 0.0), 2.0)
    assert again is grid and grid.revision == rev + 1
    x0, y0, x1, y1 = grid.changes_since(rev)
    assert x0 <= 0.0 and y0 <= -5.0 and x1 >= 5.0 and y1 >= 5.0  # the half room ahead
    assert mapper.render(3.0).changes_since(rev + 1) is None  # nothing written: no change


def _one_facade_rho(turns, unseen_returns):
    """ρ of a scan along a single facade (on the left, 3 m away, 35 m long) with the robot
    turned by each of ``turns`` (rad) from the pose the map was built at."""
    world = syn.World(np.array([[-5.0, 3.0, 30.0, 3.0]]), sigma=0.0, p_max_range=0)
    model = MapModel()
    mapper = SinglePoseMapper(model)
    for dx in np.arange(0.0, 2.0, 0.5):
        mapper.add_scan(world.scan(Pose2D(dx, 0.0, 0.0), 0.0), Pose2D(dx, 0.0, 0.0), 0.0)
    s = scan_samples(world.scan(Pose2D(2.0, 0.0, 0.0), 0.0), model)
    store = mapper.store
    flats = [place(store, s, np.array([[2.0, 0.0, th]]), 0.1) for th in turns]
    return [map_correlation(store, f, s, unseen_returns=unseen_returns)[0] for f in flats]


def test_returns_turned_behind_a_facade_cost_correlation_only_when_counted():
    """Turning left moves the far returns on a left facade behind it, into cells the laser
    never saw; turning right moves them into the free street. Left out of the overlap (the
    default), returns behind the facade cost nothing; counted at the prior 0.5, they do."""
    at, left, right = _one_facade_rho([0.0, 0.02, -0.02], unseen_returns=False)
    assert at - left < 0.05 < 0.3 < at - right, (at, left, right)
    at, left, right = _one_facade_rho([0.0, 0.02, -0.02], unseen_returns=True)
    assert at - left > 0.1 and at - right > 0.1, (at, left, right)
