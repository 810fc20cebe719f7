"""Measurement harness: drive a simulated world's course and score traversability per point.

What it is: OUTSIDE the information wall, for tests and benchmarks only — it steps
:class:`ace_bt.sim.Simulator` along the course on the TRUE pose (the harnesses' one
follower, :mod:`ace_bt.testing.course_driver`), feeds
each LMS400 cloud to the traversability stages under test with the ODOMETRY pose (an
estimate, never the truth), and labels every point from the simulator's ground truth
("level": the robot's own level, "ramp", "lower", "upper", "face": a curb step more than
3 cm from both its levels, "face_edge": within 3 cm of one, "obstacle"). No plugin imports
it. What it is not: the episode runner (no SLAM, planner or tree) or a plugin.

Labels use the true hit point: the sensor-frame point put through the true pose and the
deterministic part of the shaking (1°·sin(2π·1 Hz·t)); the per-scan 0.05° jitter is unknown
here (≈ 2.5 mm of height at 2.8 m).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ace_bt.messages import PointCloud

from .course_driver import drive_true_course
from .synthetic_scans import LABELS, STEP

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


def label_cloud(sim, cloud: PointCloud, shaking: bool) -> np.ndarray:
    """Ground-truth label per point (see the module docstring); "none" for NaN rows."""
    m = cloud.mount
    pitch = m.pitch + (math.radians(1.0) * math.sin(2 * math.pi * cloud.stamp) if shaking else 0)
    true_mount = m._replace(pitch=pitch)
    pose = sim.true_pose_world()
    ground = float(sim.ground.height_at(np.array([[pose.x, pose.y]]))[0])
    pts = pose.transform_points(true_mount.to_robot(cloud.points)) + np.array([0, 0, ground])
    out = np.full(len(pts), "none", dtype=object)
    ok = ~np.isnan(pts).any(axis=1)
    q = pts[ok]
    sensor = pose.transform_points(np.array([[m.x, m.y, 0.0]]))[0, :2]
    u = q[:, :2] - sensor
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-9)
    heights = [sim.ground.height_at(q[:, :2] + s * u) for s in (-0.03, -0.015, 0.0, 0.015, 0.03)]
    h = heights[2]
    h_lo, h_hi = np.min(heights, axis=0), np.max(heights, axis=0)
    z = q[:, 2]
    jump = h_hi - h_lo > STEP
    face = jump & (z > h_lo + 0.005) & (z < h_hi - 0.005)
    edge = face & ((z - h_lo < STEP) | (h_hi - z < STEP))
    obstacle = ~face & (z - h_hi > STEP)
    _, top = sim.ground.compose(q[:, :2])
    kinds = np.array([a.kind for a in sim.ground.areas] + ["none"], dtype=object)
    ramp = kinds[top] == "ramp"
    level = np.abs(h - ground) < STEP
    lab = np.where(level, "level", np.where(h < ground, "lower", "upper")).astype(object)
    lab[ramp] = "ramp"
    lab[face] = "face"
    lab[edge] = "face_edge"
    lab[obstacle] = "obstacle"
    out[ok] = lab
    return out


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
