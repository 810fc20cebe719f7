"""Recording an episode's sensor stream, and replaying it into any sensor-driven stage.

What it is: :class:`Recorder` (the runner adds each step's :class:`SensorFrame`, the command
sent, the SLAM pose estimate and — for evaluation only — the true pose in the map frame) and
:func:`save_recording` / :func:`load_recording` (a gzip-compressed pickle of a
:class:`Recording`); :func:`replay`, which builds one stage from a selection and feeds it the
recorded input, yielding its outputs step by step, so that plugins are compared on identical
input. What it is not: a simulator (a replay cannot react to different commands) nor an oracle
(the true poses are returned beside the outputs for scoring; a stage never gets them, so
``ground_truth`` plugins cannot be replayed).

What each stage gets on replay:

- slam: ``update(odometry, scan)`` for every frame;
- traversability: ``update(cloud, recorded_pose)`` for every frame with a cloud;
- tracking: ``update(persons, recorded_pose, stamp)`` for every frame;
- local: ``command(recorded_pose, (v, ω), path, scan, (), stamp)`` with a ``path`` you give,
  after ``observe_map(fused)`` once when you give a ``fused`` grid and the plugin has that
  optional method (the runner hands it every new fused grid; a replay has only the one).

:func:`replay_pipeline` feeds the frames through a whole perception pipeline instead (slam →
traversability → fusion → tracking → roadmap → exploration, as the runner does), so the
map-driven stages can be compared on identical input too.

Pickle files are trusted input: load only recordings you made.
"""

from __future__ import annotations

import gzip
import pickle
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ace_bt.errors import InputError
from ace_bt.geometry import Pose2D
from ace_bt.messages import FusedGrid, SensorFrame, VelocityCommand
from ace_bt.messages import Path as WaypointPath
from ace_bt.plugins import Selection
from ace_bt.robot import RobotSpec

FORMAT_VERSION = 1


@dataclass
class Recording:
    """A recorded sensor stream (one entry per control step)."""

    seed: int
    frames: list[SensorFrame] = field(default_factory=list)
    commands: list[VelocityCommand] = field(default_factory=list)
    estimates: list[Pose2D | None] = field(default_factory=list)
    truth: list[Pose2D] = field(default_factory=list)
    version: int = FORMAT_VERSION

    def __len__(self) -> int:
        return len(self.frames)


class Recorder:
    """Collects a :class:`Recording` while an episode runs and saves it at the end."""

    def __init__(self, path: str | Path, seed: int = 0) -> None:
        self.path = Path(path)
        self.recording = Recording(seed)

    def add(
        self,
        frame: SensorFrame,
        command: VelocityCommand,
        estimate: Any,
        true_pose: Any,
    ) -> None:
        """Append one step."""
        rec = self.recording
        rec.frames.append(frame)
        rec.commands.append(command)
        rec.estimates.append(Pose2D(*estimate) if estimate is not None else None)
        rec.truth.append(Pose2D(*true_pose))

    def save(self) -> Path:
        """Write the recording; returns its path."""
        save_recording(self.recording, self.path)
        return self.path


def save_recording(recording: Recording, path: str | Path) -> None:
    """Write a recording (gzip pickle)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wb", compresslevel=1) as fh:
        pickle.dump(recording, fh, protocol=pickle.HIGHEST_PROTOCOL)


def load_recording(path: str | Path) -> Recording:
    """Read a recording written by :func:`save_recording`.

    A recording is a pickle: trusted input only. Unpickling a file someone else made can run
    arbitrary code, so load only recordings you recorded or trust.

    Raises:
        InputError: missing file or not a recording.
    """
    try:
        with gzip.open(path, "rb") as fh:
            rec = pickle.load(fh)  # trusted input: recordings the user made
    except FileNotFoundError:
        raise InputError("no such file", str(path)) from None
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError) as exc:
        raise InputError(f"not an ace-bt recording: {exc}", str(path)) from None
    if not isinstance(rec, Recording):
        raise InputError("not an ace-bt recording", str(path))
    return rec


def replay(
    recording: Recording | str | Path,
    selection: Selection,
    *,
    seed: int | None = None,
    robot: RobotSpec | None = None,
    path: WaypointPath | None = None,
    fused: FusedGrid | None = None,
) -> Iterator[tuple[int, Any, Pose2D]]:
    """Feed a recorded stream into one freshly built stage.

    Args:
        recording: a :class:`Recording` or the file holding one.
        selection: the plugin to replay into (its stage decides what it gets; module docstring).
        seed: the stage's generator seed (default: the recording's episode seed).
        robot: the robot limits for the stage's context.
        path: for a local stage, the waypoints it should follow.
        fused: for a local stage, a fused grid handed to its optional ``observe_map``.

    Yields:
        (step index, the stage's output, the true pose in the map frame at that step).

    Raises:
        InputError: the stage cannot be replayed (ground_truth plugins, map-driven stages).
    """
    from ace_bt.runner.pipeline import build_stages

    rec = recording if isinstance(recording, Recording) else load_recording(recording)
    stage, name = selection.plugin.stage, selection.plugin.name
    if name == "ground_truth":
        raise InputError(f"{stage} plugin 'ground_truth' needs the simulator; it cannot replay")
    if stage not in ("slam", "traversability", "tracking", "local"):
        raise InputError(f"stage {stage!r} is map-driven; replay feeds sensor-driven stages")
    if stage == "local" and path is None:
        raise InputError("replaying a local stage needs the path it should follow")
    stages = build_stages({stage: selection}, rec.seed if seed is None else seed, robot)
    scan = None
    if stage == "local" and fused is not None:
        stages.notify("local", "observe_map", fused)
    for i, frame in enumerate(rec.frames):
        pose = rec.estimates[i] or Pose2D(0.0, 0.0, 0.0)
        truth = rec.truth[i]
        if stage == "slam":
            yield i, stages.slam(frame.odometry, frame.scan), truth
        elif stage == "traversability":
            if frame.cloud is not None:
                yield i, stages.traversability(frame.cloud, pose), truth
        elif stage == "tracking":
            yield i, tuple(stages.tracking(frame.persons, pose, frame.stamp)), truth
        else:
            scan = frame.scan or scan
            vel = (frame.odometry.v, frame.odometry.omega)
            yield i, stages.local(pose, vel, path, scan, (), frame.stamp), truth


def replay_pipeline(
    recording: Recording | str | Path,
    selections: dict[str, Selection],
    *,
    seed: int | None = None,
    robot: RobotSpec | None = None,
) -> Iterator[tuple[int, Any, Pose2D]]:
    """Feed a recorded stream through the perception stages the runner would run.

    Args:
        recording: a :class:`Recording` or the file holding one.
        selections: stage → plugin for any of slam, traversability, fusion, tracking,
            roadmap, exploration (slam is required; planner and local are ignored).
        seed: the stages' seed (default: the recording's episode seed).
        robot: the robot limits.

    Yields:
        (step index, the :class:`ace_bt.runner.pipeline.Perception` after that step — its
        ``estimate``, ``trav``, ``fused``, ``tracks``, ``roadmap``, ``goals`` — and the
        true pose in the map frame). The Perception object is the same one each time.

    Raises:
        InputError: a ground_truth plugin, or no slam stage.
    """
    from ace_bt.runner.pipeline import Perception, build_stages

    rec = recording if isinstance(recording, Recording) else load_recording(recording)
    chosen = {s: sel for s, sel in selections.items() if s not in ("planner", "local")}
    if "slam" not in chosen:
        raise InputError("replaying a pipeline needs a slam stage")
    for stage, sel in chosen.items():
        if sel.plugin.name == "ground_truth":
            raise InputError(f"{stage} plugin 'ground_truth' needs the simulator; it cannot replay")
    perception = Perception(build_stages(chosen, rec.seed if seed is None else seed, robot))
    for i, frame in enumerate(rec.frames):
        report = perception.step(frame)
        if report.failures:
            raise report.failures[0]
        yield i, perception, rec.truth[i]
