"""Plugin ``ground_truth`` (stage slam): the oracle baseline, the true pose and a map built at it.

What it is: the upper bound SLAM plugins are compared against. The pose is
``ctx.oracle.true_pose()`` (map frame, i.e. relative to the true start pose), and scans are
integrated at that pose exactly as ``odometry_only`` does at the odometry pose. Only a plugin
named ``ground_truth`` is given an oracle (SPEC "The information wall"); summary.json records
its use. What it is not: the truth raster (``Oracle.truth_grid``): g^b still shows only what
the LMS200 sees.
"""

from __future__ import annotations

from ace_bt import StagePlugin, hookimpl
from ace_bt.geometry import Pose2D
from ace_bt.messages import Odometry
from ace_bt.stages import StageContext

from .odometry_only import MappingParams, PoseMapper


class GroundTruthSlam(PoseMapper):
    """True pose plus mapping; follows :class:`ace_bt.stages.SlamStage`."""

    def __init__(self, params: MappingParams, ctx: StageContext) -> None:
        if ctx.oracle is None:
            raise ValueError(
                "slam plugin 'ground_truth' needs the simulator's oracle (ctx.oracle is None): "
                "it runs only inside a simulated episode"
            )
        self.oracle = ctx.oracle
        super().__init__(params, ctx)

    def pose(self, odom: Odometry) -> Pose2D:
        """The true pose (map frame)."""
        return self.oracle.true_pose()


@hookimpl
def ace_slam_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="ground_truth",
            stage="slam",
            factory=GroundTruthSlam,
            params=MappingParams,
            summary="oracle: the true pose, log-odds map built at it (baseline only)",
        )
    ]
