"""The perception half of one control step: slam → traversability → fusion → tracking → roadmap
→ exploration, each stage at its own rate, with failures contained; and the perceived
carriageway (:mod:`ace_bt.runner.carriageway`), from each traversability output.

What it is: :func:`build_stages` (one stage object per selection, each with its own generator
derived from the episode seed and the stage name, and an oracle only for plugins named
``ground_truth``) and :class:`Perception`, which feeds a :class:`ace_bt.messages.SensorFrame`
through the chosen stages and keeps their newest outputs. A stage's documented error
(:class:`ace_bt.errors.StageError`) is reported for ``/error``; a
:class:`ace_bt.plugins.PluginFailure` disables that stage for the rest of the episode and is
reported once. What it is not: the tree, navigation or the world (see
:mod:`ace_bt.runner.episode`). It is also what :mod:`ace_bt.runner.record` replays into.

Rates: SLAM is called every step (it triggers its own scan integration); traversability on
each new LMS400 cloud; fusion when g^b or g^t changed; tracking every step; roadmap when the
fused grid changed; exploration every step. A stage object's ``period_s`` attribute makes the
runner call it at most that often.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ace_bt.errors import StageError
from ace_bt.geometry import IDENTITY, Pose2D
from ace_bt.messages import (
    CarriagewayMap,
    ExplorationGoal,
    FusedGrid,
    PoseEstimate,
    Roadmap,
    SensorFrame,
    Track,
    TraversabilityEstimate,
)
from ace_bt.plugins import PluginFailure, Selection, Stages, build_stage
from ace_bt.robot import RobotSpec
from ace_bt.runner.carriageway import CarriagewayLayer
from ace_bt.stages import STAGE_NAMES, Oracle, StageContext

NAV_STAGES = frozenset({"slam", "traversability", "fusion", "roadmap", "planner", "local"})
"""Stages navigation cannot do without: their plugin failure fails navigation for good."""


def stage_rng(seed: int, stage: str) -> np.random.Generator:
    """The generator of one stage: derived from the episode seed and the stage name only."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(stage.encode())]))


def build_stages(
    selections: Mapping[str, Selection],
    seed: int,
    robot: RobotSpec | None = None,
    oracle: Oracle | None = None,
) -> Stages:
    """Instantiate the chosen plugins (in data-flow order).

    Raises:
        PluginFailure: a plugin raised while being built (the CLI reports it, exit 2).
    """
    robot = robot or RobotSpec()
    objects: dict[str, Any] = {}
    names: dict[str, str] = {}
    for stage in STAGE_NAMES:
        sel = selections.get(stage)
        if sel is None:
            continue
        ctx = StageContext(
            rng=stage_rng(seed, stage),
            robot=robot,
            oracle=oracle if sel.plugin.name == "ground_truth" else None,
        )
        objects[stage] = build_stage(sel, ctx)
        names[stage] = sel.plugin.name
    return Stages(objects, names)


@dataclass
class StepReport:
    """What went wrong in one perception step."""

    errors: list[StageError] = field(default_factory=list)
    failures: list[PluginFailure] = field(default_factory=list)


class Perception:
    """Runs the perception stages on sensor frames and holds their newest outputs."""

    def __init__(self, stages: Stages) -> None:
        self.stages = stages
        self.active = {s: stages.has(s) for s in STAGE_NAMES}
        self.period = {s: stages.period(s) for s in STAGE_NAMES if stages.has(s)}
        self._next = dict.fromkeys(self.period, -math.inf)
        self.estimate: PoseEstimate | None = None
        self.trav: TraversabilityEstimate | None = None
        self.fused: FusedGrid | None = None
        self.tracks: tuple[Track, ...] = ()
        self.roadmap: Roadmap | None = None
        self.goals: tuple[ExplorationGoal, ...] = ()
        # the carriageway is a layer of its own, built here on whichever traversability
        # plugin runs (its map-frame points), never from the world
        self.carriageway_layer = CarriagewayLayer()
        self.carriageway: CarriagewayMap | None = None
        self._gb_dirty = False
        self._gt_dirty = False
        self._fused_dirty = False

    @property
    def pose(self) -> Pose2D:
        """The newest pose estimate (identity before the first)."""
        return self.estimate.pose if self.estimate is not None else IDENTITY

    def _due(self, stage: str, t: float) -> bool:
        if not self.active[stage]:
            return False
        if t < self._next[stage]:
            return False
        period = self.period[stage]
        self._next[stage] = t + period - 1e-9 if period > 0 else -math.inf
        return True

    def _run(self, stage: str, report: StepReport, fn: Any, *args: Any) -> Any:
        try:
            return fn(*args)
        except PluginFailure as exc:
            self.active[stage] = False
            report.failures.append(exc)
        except StageError as exc:
            report.errors.append(exc)
        return None

    def step(self, frame: SensorFrame) -> StepReport:
        """Feed one frame through every due stage (SPEC "Data flow" order)."""
        t = frame.stamp
        report = StepReport()
        st = self.stages
        if self._due("slam", t):
            est = self._run("slam", report, st.slam, frame.odometry, frame.scan)
            if est is not None:
                self.estimate = est
                self._gb_dirty = self._gb_dirty or est.updated or self.fused is None
        if frame.cloud is not None and self._due("traversability", t):
            trav = self._run("traversability", report, st.traversability, frame.cloud, self.pose)
            if trav is not None:
                self.trav, self._gt_dirty = trav, True
                self.carriageway = self.carriageway_layer.update(trav, self.pose)
        if (
            self.estimate is not None
            and (self._gb_dirty or self._gt_dirty)
            and self._due("fusion", t)
        ):
            gt = self.trav.grid if self.trav is not None else None
            fused = self._run("fusion", report, st.fusion, self.estimate.grid, gt, t)
            if fused is not None:
                self.fused = fused
                self._gb_dirty = self._gt_dirty = False
                self._fused_dirty = (
                    self._fused_dirty or fused.changed is not None or self.roadmap is None
                )
        if self._due("tracking", t):
            tracks = self._run("tracking", report, st.tracking, frame.persons, self.pose, t)
            if tracks is not None:
                self.tracks = tuple(tracks)
        if self.fused is not None and self._fused_dirty and self._due("roadmap", t):
            roadmap = self._run("roadmap", report, st.roadmap, self.fused)
            if roadmap is not None:
                self.roadmap, self._fused_dirty = roadmap, False
        if self.fused is not None and self._due("exploration", t):
            goals = self._run("exploration", report, st.exploration, self.fused, self.pose, t)
            if goals is not None:
                self.goals = tuple(goals)
        return report
