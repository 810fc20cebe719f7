"""The counting grid g^t and the plugins' registration."""

from __future__ import annotations

import numpy as np
import pytest
from ace_bt_plugins.traversability.counting_grid import CountingGrid
from ace_bt_plugins.traversability.ground_truth import (
    GroundTruthTraversability,
    GroundTruthTraversabilityParams,
)

from ace_bt.geometry import Pose2D
from ace_bt.plugins import make_plugin_manager
from ace_bt.stages import StageContext, TraversabilityStage
from ace_bt.testing.synthetic_scans import Scanner, crossing_scene


def test_counting_model_and_only_hit_cells_change() -> None:
    g = CountingGrid(0.1)
    g.add(
        np.array([[0.01, 0.01], [0.02, 0.03], [0.05, 0.05], [0.51, 0.0]]),
        np.array([True, False, False, True]),
    )
    grid = g.grid
    rc = grid.world_to_cell(np.array([[0.01, 0.01], [0.51, 0.0]]))
    assert grid.prob[rc[0, 0], rc[0, 1]] == pytest.approx(2 / 3)
    assert grid.prob[rc[1, 0], rc[1, 1]] == 0.0
    assert grid.observed.sum() == 2


def test_grid_grows_and_keeps_counts() -> None:
    g = CountingGrid(0.05, margin=1.0)
    g.add(np.array([[0.0, 0.0]]), np.array([False]))
    g.add(np.array([[30.0, -20.0]]), np.array([True]))
    grid = g.grid
    for xy, p in (((0.0, 0.0), 1.0), ((30.0, -20.0), 0.0)):
        rc = grid.world_to_cell(np.array([xy]))[0]
        assert grid.prob[rc[0], rc[1]] == p
        assert g.hits[rc[0], rc[1]] == 1
    assert grid.observed.sum() == 2


def test_plugins_are_registered_and_follow_the_protocol() -> None:
    pm = make_plugin_manager()
    plugins = {p.name: p for ps in pm.hook.ace_traversability_plugins() for p in ps}
    assert {"ace_neighbours", "height_threshold", "ground_truth"} <= set(plugins)
    fusion = {p.name for ps in pm.hook.ace_fusion_plugins() for p in ps}
    assert "ace_max" in fusion
    for name in ("ace_neighbours", "height_threshold"):
        p = plugins[name]
        stage = p.factory(p.params(), StageContext(np.random.default_rng(0)))
        assert isinstance(stage, TraversabilityStage)


def test_ground_truth_needs_the_oracle_and_asks_it() -> None:
    with pytest.raises(ValueError, match="oracle"):
        GroundTruthTraversability(
            GroundTruthTraversabilityParams(), StageContext(np.random.default_rng(0))
        )

    class Oracle:
        def true_pose(self):
            return Pose2D(0.0, 0.0, 0.0)

        def truth_grid(self, resolution):
            raise NotImplementedError

        def points_traversable(self, points):
            return points[:, 0] < 3.0

    stage = GroundTruthTraversability(
        GroundTruthTraversabilityParams(), StageContext(np.random.default_rng(0), oracle=Oracle())
    )
    cloud, _ = Scanner().scan(crossing_scene(), Pose2D(0.5, 0, 0), 0.0, np.random.default_rng(0))
    est = stage.update(cloud, Pose2D(0.5, 0, 0))
    ok = ~np.isnan(est.points).any(axis=1)
    # The oracle was asked where the points really are (true pose 0.5 m behind the estimate).
    np.testing.assert_array_equal(est.traversable[ok], est.points[ok, 0] - 0.5 < 3.0)
