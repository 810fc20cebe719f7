"""Plugin ``height_threshold``: static height thresholds, the naive baseline.

What it is: a point is traversable iff ``z_lower < z < z_upper`` (z relative to the driving
plane), counted into the same grid g^t as ``ace_neighbours``. It is the method the ACE paper
argues against: it fails on negative slopes (ramps down) and when the robot shakes. What it is
not: a neighbourhood rule (see :mod:`.ace_neighbours`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.traversability.counting_grid import CountingGrid
from ace_bt_plugins.traversability.stage_base import PointClassifierStage

from ace_bt import StagePlugin, hookimpl
from ace_bt.geometry import Pose2D
from ace_bt.messages import PointCloud, TraversabilityEstimate
from ace_bt.stages import StageContext


@dataclass(frozen=True)
class HeightThresholdParams:
    """Parameters.

    Attributes:
        z_lower: lower height bound (m, relative to the driving plane).
        z_upper: upper height bound (m).
        resolution: cell size of g^t (m).
    """

    z_lower: float = -0.02
    z_upper: float = 0.02
    resolution: float = 0.1


class HeightThreshold:
    """Follows :class:`ace_bt.stages.TraversabilityStage`."""

    def __init__(self, params: HeightThresholdParams, ctx: StageContext) -> None:
        if not params.z_lower < params.z_upper:
            raise ValueError("z_lower must be below z_upper")
        self.params = params
        self._stage = PointClassifierStage(self._classify, CountingGrid(params.resolution))

    def _classify(self, points: np.ndarray) -> np.ndarray:
        z = points[:, 2]
        with np.errstate(invalid="ignore"):
            return (z > self.params.z_lower) & (z < self.params.z_upper)

    def update(self, cloud: PointCloud, pose: Pose2D) -> TraversabilityEstimate:
        """Threshold one cloud and count it into g^t."""
        return self._stage.update(cloud, pose)


@hookimpl
def ace_traversability_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="height_threshold",
            stage="traversability",
            factory=HeightThreshold,
            params=HeightThresholdParams,
            summary="naive baseline: z_lower < z < z_upper per point; counting grid g^t",
        )
    ]
