"""Plugin ``ground_truth`` (traversability): classes from the simulator's oracle.

What it is: the points go into the map frame with the pose estimate, exactly as for the
estimating plugins, and are counted into the same grid g^t there; their classes come from
``ctx.oracle.points_traversable``, asked about where the points really are (the same cloud
put into the map frame with the oracle's true pose, so that a SLAM error misplaces the
points but never mislabels them). A baseline for experiments, never a default; it is the only
traversability plugin that gets an oracle. What it is not: a perception method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.traversability.counting_grid import CountingGrid, cloud_to_map
from ace_bt_plugins.traversability.stage_base import PointClassifierStage

from ace_bt import StagePlugin, hookimpl
from ace_bt.geometry import Pose2D
from ace_bt.messages import PointCloud, TraversabilityEstimate
from ace_bt.stages import Oracle, StageContext


@dataclass(frozen=True)
class GroundTruthTraversabilityParams:
    """Parameters.

    Attributes:
        resolution: cell size of g^t (m).
    """

    resolution: float = 0.1


class GroundTruthTraversability:
    """Follows :class:`ace_bt.stages.TraversabilityStage`; needs ``ctx.oracle``."""

    def __init__(self, params: GroundTruthTraversabilityParams, ctx: StageContext) -> None:
        if ctx.oracle is None:
            raise ValueError(
                "traversability plugin 'ground_truth' needs the simulator's oracle "
                "(ctx.oracle is None: it is only given to plugins named ground_truth "
                "when a simulated world is running)"
            )
        self._oracle: Oracle = ctx.oracle
        self._stage = PointClassifierStage(self._classify, CountingGrid(params.resolution))
        self._true: np.ndarray | None = None

    def _classify(self, points: np.ndarray) -> np.ndarray:
        true = self._true if self._true is not None else points
        out = np.zeros(len(points), dtype=bool)
        ok = ~np.isnan(true).any(axis=1)
        if ok.any():
            out[ok] = np.asarray(self._oracle.points_traversable(true[ok]), dtype=bool)
        return out

    def update(self, cloud: PointCloud, pose: Pose2D) -> TraversabilityEstimate:
        """Classify one cloud with the oracle and count it into g^t."""
        self._true = cloud_to_map(cloud, self._oracle.true_pose())
        return self._stage.update(cloud, pose)


@hookimpl
def ace_traversability_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="ground_truth",
            stage="traversability",
            factory=GroundTruthTraversability,
            params=GroundTruthTraversabilityParams,
            summary="oracle baseline: the simulator says which points are traversable",
        )
    ]
