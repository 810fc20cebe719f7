"""Measurement harness: drive a simulated world's course and score traversability per point.

What it is: OUTSIDE the information wall, for tests and benchmarks only — it steps
:class:`ace_bt.sim.Simulator` along the course on the TRUE pose (the harnesses' one
follower, :mod:`ace_bt.testing.course_driver`), feeds
each LMS400 cloud to the traversability stages under test with the ODOMETRY pose (an
estimate, never the truth), and labels every point from the simulator's ground truth
("level": the robot's own level, "ramp", "lower", "upper", "face": a curb step more than
3 cm from both its levels, "face_edge": within 3 cm of one, "obstacle"). No plugin imports
it. What it is not: the episode runner (no SLAM, planner or tree) or a plugin.

The labels are :func:`ace_bt.runner.trav_truth.label_cloud`'s, the ones summary.json's
``trav_accuracy`` is scored on.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ace_bt.runner.trav_truth import label_cloud

from .course_driver import drive_true_course
from .synthetic_scans import LABELS

Stage = object  # anything with update(cloud, pose) -> TraversabilityEstimate


@dataclass
class Tally:
    """Per label: points classified traversable and all points."""

    trav: dict = field(default_factory=lambda: dict.fromkeys(LABELS, 0))
    total: dict = field(default_factory=lambda: dict.fromkeys(LABELS, 0))
    seconds: float = 0.0
    scans: int = 0

    def add(self, labels: np.ndarray, trav: np.ndarray) -> None:
        """Count one scan."""
        for k in LABELS:
            m = labels == k
            self.total[k] += int(m.sum())
            self.trav[k] += int(trav[m].sum())

    def share(self, label: str) -> float:
        """Share of the label's points classified traversable (NaN when none)."""
        n = self.total[label]
        return self.trav[label] / n if n else math.nan


def drive_course(
    stages: dict[str, Callable[[], Stage]],
    *,
    world: str = "munich_mini.yaml",
    seed: int = 1,
    shaking: bool = True,
    max_distance: float = math.inf,
    time_limit: float = 900.0,
    speed: float = 0.8,
) -> dict[str, Tally]:
    """Drive the world's course and score each stage's classes per label.

    Args:
        stages: name -> factory of a traversability stage (a fresh one is built here).
        world: a world file in the installed worlds folder.
        seed: the episode seed.
        shaking: shake the LMS400 (SPEC).
        max_distance: stop after this much travel along the course (m).
        time_limit: simulated seconds.
        speed: the follower's cruise speed (m/s).

    Returns:
        name -> :class:`Tally` (with the time spent in each stage's update).
    """
    import time

    from ace_bt.paths import data_dir
    from ace_bt.sim import Simulator, load_world

    spec = load_world(data_dir("worlds") / world)
    sim = Simulator(spec, seed, shaking=shaking)
    built = {k: f() for k, f in stages.items()}
    tallies = {k: Tally() for k in stages}
    for step in drive_true_course(
        sim, speed=speed, time_limit=time_limit, max_distance=max_distance
    ):
        cloud = step.frame.cloud
        if cloud is None:
            continue
        labels = label_cloud(sim, cloud, shaking)
        for k, stage in built.items():
            t0 = time.perf_counter()
            est = stage.update(cloud, step.frame.odometry.pose)
            tallies[k].seconds += time.perf_counter() - t0
            tallies[k].scans += 1
            tallies[k].add(labels, est.traversable)
    return tallies
