"""Scan matching against a map built at known poses."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from ace_bt_plugins.slam.mapping import MapModel, SinglePoseMapper, scan_samples
from ace_bt_plugins.slam.scanmatch import MatchParams, match

from ace_bt.geometry import Pose2D
from ace_bt.testing import slam_world as syn


@pytest.fixture(scope="module")
def mapped():
    world, _, start = syn.block_city(np.random.default_rng(3))
    mapper = SinglePoseMapper(MapModel())
    for dx in np.arange(0.0, 6.0, 0.5):
        pose = Pose2D(dx, 0.0, 0.0)
        mapper.add_scan(world.scan(start.compose(pose), 0.0), pose, 0.0)
    return world, start, mapper


@pytest.mark.parametrize(
    "offset, tol",
    [((0.04, -0.04, 0.01), 0.06), ((0.5, 0.2, math.radians(10)), 0.1), ((-0.4, 0.3, -0.15), 0.1)],
)
def test_matcher_recovers_an_offset_prediction(mapped, offset, tol):
    world, start, mapper = mapped
    true = Pose2D(3.2, 0.05, 0.02)
    hits = scan_samples(world.scan(start.compose(true), 0.0), MapModel()).hits
    predicted = true.compose(Pose2D(*offset))
    got = match(mapper.store, 0, 0.1, hits, predicted, MatchParams())
    assert got is not None and got.score > 0.8
    d = got.pose.relative_to(true)
    assert math.hypot(d.x, d.y) < tol
    assert abs(d.theta) < math.radians(0.5)


def test_nothing_to_match_returns_none(mapped):
    _, _, mapper = mapped
    assert match(mapper.store, 0, 0.1, np.zeros((0, 2)), Pose2D(0, 0, 0), MatchParams()) is None
    far = np.array([[1.0, 0.0]] * 30)
    assert match(mapper.store, 0, 0.1, far, Pose2D(500.0, 500.0, 0), MatchParams()) is None


def test_released_heading_overrules_a_firm_pull_towards_a_turned_prediction(mapped):
    """The odometry's heading is off by 2° (an excursion of its noise over an update or two); a
    firm heading pull keeps half of it, the heading released alone finds the scan's heading.
    (On the recorded course the pull kept 1.1° of 1.65°: a facade seen at grazing angles
    constrains the heading less than this block does, so the pull here is firmer.)"""
    world, start, mapper = mapped
    true = Pose2D(3.2, 0.05, 0.02)
    hits = scan_samples(world.scan(start.compose(true), 0.0), MapModel()).hits
    predicted = true.compose(Pose2D(0.0, 0.0, math.radians(2.0)))
    firm = MatchParams(prior_theta=0.005, fault_margin=math.inf)
    kept = match(mapper.store, 0, 0.1, hits, predicted, firm)
    released = match(mapper.store, 0, 0.1, hits, predicted, replace(firm, heading_margin=0.03))
    assert kept is not None and released is not None
    assert kept.method == "local" and released.method == "heading"
    assert abs(kept.pose.relative_to(true).theta) > math.radians(0.5)
    assert abs(released.pose.relative_to(true).theta) < math.radians(0.3)
    assert released.score > kept.score + 0.03
