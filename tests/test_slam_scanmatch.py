"""Scan matching against a map built at known poses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ace_bt_plugins.slam import synthetic as syn
from ace_bt_plugins.slam.mapping import MapModel, SinglePoseMapper, scan_samples
from ace_bt_plugins.slam.scanmatch import MatchParams, match

from ace_bt.geometry import Pose2D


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
