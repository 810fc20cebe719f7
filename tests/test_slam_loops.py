"""rbpf_grid's improved proposal: spread where the scan says nothing, loops closed by selection.

The world, scanner and odometry are the harness in ``ace_bt.testing.slam_world`` (exact ray
casting, SPEC's noise); the robot is driven on its TRUE pose by the harness's follower.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from ace_bt_plugins.slam.mapping import MapModel, integrate, place, scan_samples
from ace_bt_plugins.slam.proposal import ProposalParams, improved_proposal, odometry_precision
from ace_bt_plugins.slam.rbpf_grid import RbpfGrid, RbpfGridParams
from ace_bt_plugins.slam.tiles import TileStore

from ace_bt.geometry import Pose2D
from ace_bt.stages import StageContext
from ace_bt.testing import slam_world as syn


def _corridor_store(world, n: int):
    """n grids sharing one map of a plain corridor built from scans at true poses."""
    model = MapModel()
    one = TileStore(1)
    for x in np.arange(0.0, 12.0, 0.5):
        samples = scan_samples(world.scan(Pose2D(x, 0.0, 0.0), 0.0), model)
        flat = place(one, samples, np.array([[x, 0.0, 0.0]]), model.resolution)
        integrate(one, flat, samples, model)
    return one.broadcast(n)


def test_the_proposal_spreads_along_a_plain_corridor_and_not_across_it():
    """Two plain parallel walls: the scan fixes the cross-track position and the heading, not
    the position along them; the draws keep the odometry's spread along and lose it across."""
    walls = np.concatenate(
        [syn.polygon([(-40, 2.5), (60, 2.5), (60, 2.6), (-40, 2.6)]),
         syn.polygon([(-40, -3.5), (60, -3.5), (60, -3.6), (-40, -3.6)])]
    )  # fmt: skip
    world = syn.World(walls, rng=np.random.default_rng(0), p_max_range=0.0)
    n = 200
    store = _corridor_store(world, n)
    rng = np.random.default_rng(1)
    truth = np.array([6.0, 0.0, 0.0])
    # the particles' guesses scattered by 3 cm and 0.5°, the odometry predicting the truth
    start = truth + rng.normal(0.0, 1.0, (n, 3)) * [0.03, 0.03, math.radians(0.5)]
    predicted = np.tile(truth, (n, 1))
    p = ProposalParams()
    prior = odometry_precision(predicted, 0.3, 0.0, p)
    hits = world.scan(Pose2D(*truth), 0.0)
    samples = scan_samples(hits, MapModel())
    prop = improved_proposal(store, 0.1, samples.hits, start, predicted, prior, p, rng)
    assert prop is not None
    along, across = prop.sampled[:, 0].std(), prop.sampled[:, 1].std()
    heading = prop.sampled[:, 2].std()
    # along: the odometry's σ over 0.3 m (√(2e-4 · 0.3) = 7.7 mm); across: the walls'
    assert 0.005 < along < 0.012, along
    assert across < 0.4 * along, (along, across)
    assert heading < math.radians(0.3), math.degrees(heading)
    # the fits moved the scattered guesses onto the walls: cross-track and heading errors
    # shrink far below the 3 cm and 0.5° scatter
    assert np.abs(prop.fit[:, 1]).mean() < 0.015
    assert np.abs(prop.fit[:, 2]).mean() < math.radians(0.15)
    # the weights of the fits that converged barely differ (they differ along the corridor,
    # which the scan cannot see): the middle 80% lie within a nat
    lo, hi = np.percentile(prop.log_eta, [10, 90])
    assert hi - lo < 1.0, (lo, hi)


def test_an_unknown_proposal_is_refused():
    with pytest.raises(ValueError, match="proposal"):
        RbpfGrid(RbpfGridParams(proposal="magic"), StageContext(rng=np.random.default_rng(0)))


@dataclass
class _LoopRun:
    """A filter driven three times round the plain block."""

    loop_ends: list[float]  # the error (m) where each loop ends (closest to its start corner)
    survivors: list[float] = field(default_factory=list)  # per resampling: the kept copies'
    killed: list[float] = field(default_factory=list)  # and the dropped particles' mean error
    n_eff: list[float] = field(default_factory=list)
    resampled_in_revisits: int = 0


@functools.cache  # two tests read the improved proposal's run
def _three_loops(params: RbpfGridParams, seed: int) -> _LoopRun:
    world, course, start = syn.plain_block(loops=3)
    frames = list(syn.drive(world, course, start, np.random.default_rng(seed)))
    f = RbpfGrid(params, StageContext(rng=np.random.default_rng(seed)))
    corner = (-2.0, 0.0)  # the start corner (world (0, 0)) in the map frame
    n = len(frames)
    run = _LoopRun([])
    errors, travelled = [], 0.0
    for k, fr in enumerate(frames):
        out = f.update(fr.odom, fr.scan)
        errors.append(out.pose.distance_to(fr.true_pose))
        if k:
            travelled += fr.true_pose.distance_to(frames[k - 1].true_pose)
        d = f.diagnostics
        if not out.updated or d.last_poses is None:
            continue
        run.n_eff.append(d.n_eff[-1])
        if d.last_ancestors is None:
            continue
        t = fr.true_pose
        e = np.hypot(d.last_poses[:, 0] - t.x, d.last_poses[:, 1] - t.y)
        dead = np.setdiff1d(np.arange(e.size), d.last_ancestors)
        if dead.size:
            run.survivors.append(float(e[d.last_ancestors].mean()))
            run.killed.append(float(e[dead].mean()))
        run.resampled_in_revisits += travelled > 150.0
    dist = np.array([math.hypot(fr.true_pose.x - corner[0], fr.true_pose.y - corner[1])
                     for fr in frames])  # fmt: skip
    for loop in range(3):
        a, b = int(n * (loop + 0.5) / 3), int(n * (loop + 1) / 3) if loop < 2 else n
        run.loop_ends.append(errors[a + int(np.argmin(dist[a:b]))])
    return run


IMPROVED = RbpfGridParams(proposal="improved")


@pytest.mark.slow
@pytest.mark.parametrize("params", [RbpfGridParams(), IMPROVED], ids=["refined", "improved"])
def test_three_loops_of_a_plain_block_end_where_they_started(params):
    """Three 150 m loops of a block with plain facades: every loop ends within 0.2 m of the
    truth, and the third within the first + 0.05 m (revisiting the mapped block does not add
    the error of a loop). Measured (drive seed 0): refined 0.082 / 0.070 / 0.070 m, improved
    0.154 / 0.190 / 0.187 m."""
    run = _three_loops(params, seed=0)
    assert max(run.loop_ends) < 0.2, run.loop_ends
    assert run.loop_ends[2] <= run.loop_ends[0] + 0.05, run.loop_ends


@pytest.mark.slow
def test_the_improved_proposal_resamples_on_revisits():
    """The improved proposal's weights select: N_eff falls below N/2 and the filter resamples,
    also while the robot drives round the block it has already mapped (after the first
    150 m), where the refined proposal's weights never do (N_eff ≈ 29.9 of 30, issue 14)."""
    run = _three_loops(IMPROVED, seed=0)
    assert min(run.n_eff) < 0.5 * IMPROVED.particles
    assert run.resampled_in_revisits >= 5, run.resampled_in_revisits
    assert len(run.survivors) == len(run.killed) > 0
