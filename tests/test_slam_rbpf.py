"""rbpf_grid, odometry_only and ground_truth on a synthetic city block with SPEC's noise.

The world, scanner and odometry are the harness in ``ace_bt.testing.slam_world`` (exact
ray casting, σ 1 cm, 1% max-range beams; Thrun odometry noise α = 0.05 and a 0.5% right-wheel
bias); the robot is driven on its TRUE pose by a waypoint follower, outside the plugins.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from ace_bt_plugins.slam.ground_truth import GroundTruthSlam
from ace_bt_plugins.slam.odometry_only import MappingParams, OdometryOnly
from ace_bt_plugins.slam.rbpf_grid import RbpfGrid, RbpfGridParams, low_variance_resample

from ace_bt.geometry import Pose2D
from ace_bt.messages import Odometry, PoseEstimate
from ace_bt.plugins import Registry, Selection, build_stage, make_plugin_manager
from ace_bt.stages import SlamStage, StageContext
from ace_bt.testing import slam_world as syn


def _run(plugin, frames):
    out = [plugin.update(f.odom, f.scan) for f in frames]
    return out, syn.ate([o.pose for o in out], [f.true_pose for f in frames])


def _frames(seed, legs=None, faults=None):
    world, course, start = syn.block_city()
    course = course[:legs] if legs else course
    return list(syn.drive(world, course, start, np.random.default_rng(seed), faults=faults))


class _Oracle:
    """Stands in for the simulator's oracle: replays the true poses of a recorded drive."""

    def __init__(self, frames):
        self.frames, self.k = frames, 0

    def true_pose(self) -> Pose2D:
        return self.frames[self.k].true_pose


def test_the_three_plugins_are_registered_and_follow_the_protocol():
    reg = Registry.collect(make_plugin_manager())
    assert {"rbpf_grid", "odometry_only", "ground_truth"} <= set(reg.stages["slam"])
    ctx = StageContext(rng=np.random.default_rng(0))
    for name in ("rbpf_grid", "odometry_only"):
        stage = build_stage(Selection.build(reg, "slam", name, {}), ctx)
        assert isinstance(stage, SlamStage)
    assert Selection.build(reg, "slam", "rbpf_grid", {"particles": 100}).params.particles == 100


def test_ground_truth_needs_the_oracle():
    with pytest.raises(ValueError, match="oracle"):
        GroundTruthSlam(MappingParams(), StageContext(rng=np.random.default_rng(0)))


def test_before_the_first_scan_the_estimate_is_the_odometry_and_the_map_unknown():
    f = RbpfGrid(RbpfGridParams(), StageContext(rng=np.random.default_rng(0)))
    frame = _frames(1, legs=1)[1]
    est = f.update(frame.odom, None)
    assert isinstance(est, PoseEstimate) and not est.updated
    assert est.pose == frame.odom.pose
    assert not est.grid.observed.any()


def test_low_variance_resampling_keeps_heavy_particles():
    w = np.array([0.0, 0.5, 0.0, 0.5])
    idx = low_variance_resample(w, np.random.default_rng(0))
    assert sorted(idx.tolist()) == [1, 1, 3, 3]


def test_rbpf_beats_odometry_on_two_streets():
    frames = _frames(5, legs=2)  # ~55 m: two streets and a corner
    rbpf = RbpfGrid(RbpfGridParams(), StageContext(rng=np.random.default_rng(5)))
    odo = OdometryOnly(MappingParams(), StageContext(rng=np.random.default_rng(5)))
    est, ate_rbpf = _run(rbpf, frames)
    _, ate_odo = _run(odo, frames)
    assert ate_rbpf < 0.2 < 1.0 < ate_odo, (ate_rbpf, ate_odo)
    assert rbpf.updates > 80 and all(math.isfinite(p) for e in est for p in e.pose)
    grid = est[-1].grid
    assert grid.observed.sum() > 50_000  # 0.1 m cells: > 500 m² seen
    # the map is the best particle's: p in (0, 1), unknown cells at 0.5
    assert grid.prob.min() > 0.0 and grid.prob.max() < 1.0
    assert np.all(grid.prob[~grid.observed] == 0.5)


def test_ground_truth_maps_at_the_true_pose():
    frames = _frames(5, legs=1)
    oracle = _Oracle(frames)
    gt = GroundTruthSlam(MappingParams(), StageContext(rng=np.random.default_rng(0), oracle=oracle))
    errs = []
    for k, f in enumerate(frames):
        oracle.k = k
        errs.append(gt.update(f.odom, f.scan).pose.distance_to(f.true_pose))
    assert max(errs) == 0.0


@pytest.mark.parametrize("fault", ["drop_scan", "max_range", "slip"])
def test_faults_are_survived_and_the_error_recovers_within_10_m(fault):
    faults = {k: fault for k in range(300, 310)} if fault != "slip" else {300: "slip"}
    frames = _frames(6, legs=2, faults=faults)
    rbpf = RbpfGrid(RbpfGridParams(), StageContext(rng=np.random.default_rng(6)))
    est, _ = _run(rbpf, frames)
    assert all(math.isfinite(v) for e in est for v in e.pose)
    err = np.array([e.pose.distance_to(f.true_pose) for e, f in zip(est, frames, strict=True)])
    steps = [a.true_pose.distance_to(b.true_pose) for a, b in itertools.pairwise(frames)]
    travelled = np.cumsum([0.0, *steps])
    after = np.flatnonzero(travelled > travelled[300] + 10.0)
    assert err[after].max() < 0.3, (fault, err[300:].max(), err[after].max())


@pytest.mark.slow
def test_full_loop_rbpf_ate_is_small_and_odometry_drifts():
    frames = _frames(7)
    rbpf = RbpfGrid(RbpfGridParams(), StageContext(rng=np.random.default_rng(7)))
    _, ate_rbpf = _run(rbpf, frames)
    _, ate_odo = _run(OdometryOnly(MappingParams(), StageContext(rng=np.random.default_rng(7))),
                      frames)  # fmt: skip
    assert ate_rbpf < 0.25 and ate_odo > 1.0, (ate_rbpf, ate_odo)


def _still(world, pose, t0, n, dt=0.05):
    """Odometry and scans of a robot standing at ``pose`` for ``n`` control steps."""
    for k in range(n):
        t = t0 + k * dt
        yield Odometry(t, pose, 0.0, 0.0), world.scan(pose, t)


def test_standing_still_the_map_clears_where_a_pedestrian_stood():
    """A pedestrian's legs mapped while the robot arrives are cleared once they have gone
    and the robot waits (refreshes while still), and stay when refreshing is off."""
    walls = syn.polygon([(-2, -4), (12, -4), (12, 4), (-2, 4)])
    legs = syn.circle(4.0, 0.0, 0.15)
    pose = Pose2D(0.0, 0.0, 0.0)
    with_legs = syn.World(np.concatenate([walls, legs]), rng=np.random.default_rng(3))
    without = syn.World(walls, rng=np.random.default_rng(4))
    cell = None
    for period, expect_free in ((0.5, True), (0.0, False)):
        f = RbpfGrid(RbpfGridParams(refresh_period=period), StageContext(np.random.default_rng(0)))
        for odom, scan in _still(with_legs, pose, 0.0, 5):  # the first scan: legs mapped
            f.update(odom, scan)
        cell = f.grid.world_to_cell(np.array([[3.86, 0.0]]))[0]
        assert f.grid.prob[cell[0], cell[1]] > 0.6
        for odom, scan in _still(without, pose, 0.25, 200):  # 10 s still, legs gone
            f.update(odom, scan)
        p = f.grid.prob[cell[0], cell[1]]
        assert (p < 0.4) == expect_free, (period, p)
        assert (f.refreshes > 0) == expect_free


def _narrow_start() -> tuple[list, np.ndarray]:
    """The first 4 s of the narrow world's course (seed 1, recorded from a live episode):
    (odometry, scan-or-None) per step, and the true poses."""
    from pathlib import Path

    from ace_bt.messages import LaserScan

    d = np.load(Path(__file__).parent / "data" / "slam" / "narrow_start_seed1.npz")
    a_min, inc, r_max, mx, my, mth, height = d["scan_meta"]
    scans = iter(d["ranges"])
    steps = []
    for (t, x, y, th, v, w), has in zip(d["odom"], d["has_scan"], strict=True):
        scan = None
        if has:
            scan = LaserScan(t, a_min, inc, next(scans).astype(float), r_max,
                             Pose2D(mx, my, mth), height)  # fmt: skip
        steps.append((Odometry(t, Pose2D(x, y, th), v, w), scan))
    return steps, d["truth"]


@pytest.mark.parametrize(
    ("fault_margin", "fault_after", "slides"), [(0.05, 5, False), (0.05, 0, True), (None, 0, False)]
)
def test_the_first_updates_along_a_facade_keep_the_odometry(fault_margin, fault_after, slides):
    """Along a plain facade the map of the first scan has far wall returns metres apart; the
    first update's unpulled fit slid 0.27 m back along the wall by aliasing with them and
    overruled correct odometry, for good (narrow world, seed 1: 0.3 m along-track from the
    first metre, 0.9 m later, stuck at the bench gap). The matcher may overrule the odometry
    only from the ``fault_after``-th update on, and never with ``fault_margin`` None."""
    steps, truth = _narrow_start()
    # the slide was measured with 0.5 m updates (the defaults then); at 0.3 m the first
    # update's map is another one and does not alias so (worst 0.05 m with the override on)
    params = RbpfGridParams(fault_margin=fault_margin, fault_after=fault_after, update_distance=0.5)
    f = RbpfGrid(params, StageContext(rng=np.random.default_rng(1)))
    worst = max(
        f.update(odom, scan).pose.distance_to(Pose2D(*t))
        for (odom, scan), t in zip(steps, truth, strict=True)
    )
    if slides:
        assert worst > 0.2  # the failure this guards against
    else:
        assert worst < 0.1
