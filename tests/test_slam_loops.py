"""rbpf_grid's improved proposal: spread where the scan says nothing, loops closed by selection.

The world, scanner and odometry are the harness in ``ace_bt.testing.slam_world`` (exact ray
casting, SPEC's noise); the robot is driven on its TRUE pose by the harness's follower.
"""

from __future__ import annotations

import math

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
