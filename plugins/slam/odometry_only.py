"""Plugin ``odometry_only``: dead reckoning, and a log-odds map built at the odometry pose.

What it is: the baseline SLAM is compared against. The pose estimate is the wheel odometry
itself (the map frame is the odometry frame: both start at the robot's start pose); scans are
integrated with the same inverse sensor model and free-space ray tracing as ``rbpf_grid``
(:mod:`mapping`) whenever the robot has travelled ``update_distance`` or turned
``update_angle``. What it is not: a filter; its drift is never corrected.
"""

from __future__ import annotations

from dataclasses import dataclass

from ace_bt import StagePlugin, hookimpl
from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import LaserScan, Odometry, PoseEstimate
from ace_bt.stages import StageContext

from .mapping import MapModel, SinglePoseMapper
from .motion import Trigger


@dataclass(frozen=True)
class MappingParams:
    """Parameters of the single-pose mappers (``odometry_only``, ``ground_truth``)."""

    resolution: float = 0.1  # grid cell edge (m)
    update_distance: float = 0.5  # travel that triggers a map update (m)
    update_angle: float = 0.3  # turn that triggers a map update (rad)
    min_returns: int = 20  # scans with fewer returns are not integrated
    l_occ: float = 0.85  # log-odds of a return
    l_free: float = -0.4  # log-odds of a beam passing
    l_clamp: float = 4.0  # log-odds clamp (±)
    max_range_free: float = 10.0  # free space along max-range beams (m)

    def map_model(self) -> MapModel:
        """The inverse sensor model."""
        return MapModel(
            self.resolution, self.l_occ, self.l_free, -self.l_clamp, self.l_clamp,
            self.max_range_free,
        )  # fmt: skip


class PoseMapper:
    """Maps scans at a pose given by :meth:`pose` (dead reckoning here); the update trigger
    and the output are shared with ``ground_truth``."""

    def __init__(self, params: MappingParams, ctx: StageContext) -> None:
        self.params = params
        self.mapper = SinglePoseMapper(params.map_model())
        self.trigger = Trigger(params.update_distance, params.update_angle)
        self.started = False
        self.grid: OccupancyGrid = self.mapper.render(0.0)

    def pose(self, odom: Odometry) -> Pose2D:
        """The pose to report and to map at."""
        return odom.pose

    def update(self, odom: Odometry, scan: LaserScan | None) -> PoseEstimate:
        """One control step; integrates the scan when the trigger fired."""
        self.trigger.observe(odom.pose)
        pose = self.pose(odom)
        updated = False
        if scan is not None and (not self.started or self.trigger.due):
            returns = int((scan.ranges < scan.range_max).sum())
            if returns >= self.params.min_returns:
                self.grid = self.mapper.add_scan(scan, pose, odom.stamp)
                self.trigger.reset()
                self.started = updated = True
        return PoseEstimate(odom.stamp, pose, self.grid, updated)


class OdometryOnly(PoseMapper):
    """Dead reckoning plus mapping; follows :class:`ace_bt.stages.SlamStage`."""


@hookimpl
def ace_slam_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="odometry_only",
            stage="slam",
            factory=OdometryOnly,
            params=MappingParams,
            summary="dead reckoning from wheel odometry, log-odds map at the odometry pose",
        )
    ]
