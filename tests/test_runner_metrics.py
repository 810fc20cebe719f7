"""summary.json's map and trajectory metrics, on grids and poses built by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.runner.metrics import EpisodeMetrics, map_metrics


def truth() -> OccupancyGrid:
    g = OccupancyGrid.empty(0, 0, 10, 10, 0.5)  # 20 x 20 cells
    g.prob[:] = 0.0
    g.prob[:, 10:12] = 1.0  # a wall at x in [5, 6)
    g.observed[:] = True
    return g


def test_perfect_map_scores_one():
    est = truth().copy()
    assert map_metrics(est, truth()) == (1.0, 1.0)


def test_only_observed_cells_count():
    est = OccupancyGrid.empty(0, 0, 10, 10, 0.5)
    est.prob[:, :] = 0.1
    est.observed[:, :10] = True  # the left half, all free, and truly free
    agreement, iou = map_metrics(est, truth())
    assert agreement == 1.0
    assert iou == 1.0  # no occupied cell on either side among observed cells


def test_a_missed_wall_lowers_agreement_and_iou():
    est = truth().copy()
    est.prob[:, 11] = 0.1  # half the wall seen as free
    agreement, iou = map_metrics(est, truth())
    assert agreement == pytest.approx(1 - 20 / 400)
    assert iou == pytest.approx(0.5)


def test_finer_shifted_estimate_is_compared_cell_centre_by_cell_centre():
    est = OccupancyGrid.empty(-2, -2, 12, 12, 0.1)
    est.prob[:] = 0.1
    est.observed[:] = True
    xy = est.cell_to_world(np.stack(np.nonzero(np.ones(est.shape, bool)), axis=1))
    wall = (xy[:, 0] >= 5.0) & (xy[:, 0] < 6.0) & (xy[:, 1] >= 0.0) & (xy[:, 1] < 10.0)
    est.prob.ravel()[wall] = 0.9
    agreement, iou = map_metrics(est, truth())
    assert agreement == 1.0 and iou == pytest.approx(1.0, abs=0.03)  # outside: free


def test_nothing_observed_gives_none():
    assert map_metrics(OccupancyGrid.empty(0, 0, 1, 1), truth()) == (None, None)


def test_trajectory_metrics():
    m = EpisodeMetrics()
    for i in range(11):
        true = Pose2D(0.1 * i, 0.0, 0.0)
        m.step(true, Pose2D(0.1 * i, 0.3, 0.0), 2.0 - 0.1 * i, None)
    d = m.as_dict()
    assert d["path_length_m"] == pytest.approx(1.0)
    assert d["slam_ate_m"] == pytest.approx(0.3)
    assert d["min_clearance_m"] == pytest.approx(1.0)
    assert d["min_person_distance_m"] is None
    assert EpisodeMetrics().slam_ate_m is None
    assert not math.isinf(d["min_clearance_m"])
