"""What a stage plugin is, what it gets, and what each stage must provide.

What it is: the :class:`StagePlugin` descriptor that ``ace_*_plugins`` hooks return; the
:class:`StageContext` a plugin is built with (its own random generator, the robot's spec, and
an oracle *only* for plugins named ``ground_truth``); one :class:`typing.Protocol` per stage,
which the runner calls; and :class:`Oracle`, the interface the simulator offers to
ground-truth plugins. What it is not: the plugin manager (:mod:`ace_bt.plugins`) or the
hooks (:mod:`ace_bt.hookspecs`).

A plugin's parameters are a frozen dataclass (``params``); the experiment file's mapping is
checked against it by :mod:`ace_bt.validation` before anything runs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import (
    ExplorationGoal,
    FusedGrid,
    LaserScan,
    Odometry,
    Path,
    PersonDetections,
    PointCloud,
    PoseEstimate,
    Roadmap,
    Track,
    TraversabilityEstimate,
)
from ace_bt.robot import RobotSpec

STAGE_NAMES = (
    "slam",
    "traversability",
    "fusion",
    "tracking",
    "roadmap",
    "planner",
    "local",
    "exploration",
)
"""Every stage, in the order of one control step (SPEC "Data flow")."""

DEFAULT_PLUGINS = {
    "slam": "rbpf_grid",
    "traversability": "ace_neighbours",
    "fusion": "ace_max",
    "tracking": "nearest_neighbour",
    "roadmap": "extended_voronoi",
    "planner": "visibility_voronoi",
    "local": "dynamic_window",
    "exploration": "frontiers",
}
"""SPEC's default plugin per stage. ``ground_truth`` is never a default."""


@dataclass(frozen=True)
class NoParams:
    """Parameters of a plugin that takes none."""


class Oracle(Protocol):
    """Ground truth, offered by the simulator to plugins named ``ground_truth`` only.

    All quantities are in the map frame (the robot's true start pose), so a ground-truth
    plugin's output is interchangeable with an estimating plugin's.
    """

    def true_pose(self) -> Pose2D:
        """The robot's true pose now."""
        ...

    def truth_grid(self, resolution: float) -> OccupancyGrid:
        """A raster of what blocks the robot (prisms in its height band, and curbs); every cell
        observed; p = 1 blocked, 0 free."""
        ...

    def points_traversable(self, points: np.ndarray) -> np.ndarray:
        """For (N, 3) map-frame points: True where the ground there is reachable without a
        curb step and no prism blocks it."""
        ...


@dataclass(frozen=True)
class StageContext:
    """What a plugin is built with.

    Attributes:
        rng: the plugin's own generator, derived from the episode seed and the stage name.
        robot: the robot's limits.
        oracle: ground truth; set only for plugins named ``ground_truth``.
    """

    rng: np.random.Generator
    robot: RobotSpec = field(default_factory=RobotSpec)
    oracle: Oracle | None = None


@dataclass(frozen=True)
class StagePlugin:
    """One implementation of one stage, as returned by an ``ace_<stage>_plugins`` hook.

    Attributes:
        name: the name experiments select it by (unique within the stage).
        stage: one of :data:`STAGE_NAMES`.
        factory: ``factory(params, ctx) -> stage object`` following the stage's protocol.
        params: frozen dataclass of its parameters, all with defaults.
        summary: one line for ``ace-bt plugins``.
    """

    name: str
    stage: str
    factory: Callable[[Any, StageContext], Any]
    params: type = NoParams
    summary: str = ""

    def __post_init__(self) -> None:
        if self.stage not in STAGE_NAMES:
            raise ValueError(f"plugin {self.name!r}: unknown stage {self.stage!r}")


# ------------------------------------------------------------------- stage protocols --
# Each stage object may set ``period_s``: the runner then calls it at most that often
# (default: every control step, or every new message for sensor-driven stages).


@runtime_checkable
class SlamStage(Protocol):
    """Called every control step; integrates a scan when its own trigger fires (e.g. after
    0.5 m or 0.3 rad) and otherwise dead-reckons from odometry."""

    def update(self, odom: Odometry, scan: LaserScan | None) -> PoseEstimate: ...


@runtime_checkable
class TraversabilityStage(Protocol):
    """Called for each new LMS400 cloud with the current pose estimate."""

    def update(self, cloud: PointCloud, pose: Pose2D) -> TraversabilityEstimate: ...


@runtime_checkable
class FusionStage(Protocol):
    """Fuses g^b and g^t (g^t may be None before the first LMS400 scan)."""

    def update(self, gb: OccupancyGrid, gt: OccupancyGrid | None, stamp: float) -> FusedGrid: ...


@runtime_checkable
class TrackingStage(Protocol):
    """Called every control step (``detections`` None when no new image)."""

    def update(
        self, detections: PersonDetections | None, pose: Pose2D, stamp: float
    ) -> Sequence[Track]: ...


@runtime_checkable
class RoadmapStage(Protocol):
    """Builds or incrementally updates the roadmap from the fused grid."""

    def update(self, fused: FusedGrid) -> Roadmap: ...


@runtime_checkable
class PlannerStage(Protocol):
    """Plans from start to goal (map frame). Raises :class:`ace_bt.errors.PlanningError`
    subclasses (NoPathFound, StartOccupied, GoalOccupied)."""

    def plan(
        self,
        fused: FusedGrid,
        roadmap: Roadmap | None,
        start: tuple[float, float],
        goal: tuple[float, float],
    ) -> Path: ...


@runtime_checkable
class LocalStage(Protocol):
    """Turns waypoints into (v, omega) every control step, avoiding what the scan and the
    tracks show. ``velocity`` is the current (v, omega) from odometry.

    Optional: ``observe_map(fused: FusedGrid) -> None``. A plugin that defines it is handed
    each new fused grid (g^b and g^t fused: curbs, bench seats and car bodies the scan plane
    misses) whenever one is available, before that step's ``command``; the runner calls it
    through :meth:`ace_bt.plugins.Stages.notify`, so an exception in it is a
    :class:`ace_bt.plugins.PluginFailure` of the local stage like one in ``command``. It is
    not part of the protocol check: a plugin without it gets scan-and-tracks avoidance only.
    """

    def command(
        self,
        pose: Pose2D,
        velocity: tuple[float, float],
        path: Path,
        scan: LaserScan | None,
        tracks: Sequence[Track],
        stamp: float,
    ) -> tuple[float, float]: ...


@runtime_checkable
class ExplorationStage(Protocol):
    """Rates candidate exploration goals on the current maps."""

    def goals(self, fused: FusedGrid, pose: Pose2D, stamp: float) -> Sequence[ExplorationGoal]: ...


STAGE_PROTOCOLS: dict[str, type] = {
    "slam": SlamStage,
    "traversability": TraversabilityStage,
    "fusion": FusionStage,
    "tracking": TrackingStage,
    "roadmap": RoadmapStage,
    "planner": PlannerStage,
    "local": LocalStage,
    "exploration": ExplorationStage,
}
