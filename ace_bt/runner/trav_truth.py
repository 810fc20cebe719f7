"""What the simulator's truth says of each LMS400 point, and how often a traversability stage
agrees: summary.json's ``trav_accuracy``.

What it is: :func:`label_cloud` (one ground-truth label per point of a cloud, from the true
pose and the world's ground: "level" — the robot's own level, "ramp", "lower", "upper",
"face" — a curb step more than 3 cm from both its levels, "face_edge" — within 3 cm of one,
"obstacle"; "none" for rows without a return) and :class:`TravAccuracy`, the runner's tally
of a stage's classes against those labels. Both run on the runner's measuring side
(:func:`ace_bt.sim.wall.measuring`): the labels are truth, and nothing here reaches a plugin
or behaviour. The measurement harness :mod:`ace_bt.testing.traversability_course` uses the
same labels. What it is not: a traversability stage, or a check of the counting grid g^t
(only the per-point classes of each scan are scored).

Scored (:data:`SCORED`): ``level`` and ``ramp`` points are right when classified
traversable, ``curb`` (the "face" points) when classified non-traversable. Points near a
curb's edge, on other levels and on obstacles are not scored: the truth is ambiguous there
(within the 3 cm tolerance) or the stage's contract does not fix the answer.

Labels use the true hit point: the sensor-frame point put through the true pose and the
deterministic part of the shaking (``shake_amp_deg``·sin(2π·``shake_hz``·t)); the per-scan
jitter (SPEC 0.05°) is unknown here (≈ 2.5 mm of height at 2.8 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ace_bt.messages import PointCloud

LABELS = ("level", "ramp", "lower", "upper", "face", "face_edge", "obstacle")
STEP = 0.03
"""Height jump (m) above which the ground is a curb (SPEC): also the labels' tolerance."""

SCORED = {"level": ("level", True), "curb": ("face", False), "ramp": ("ramp", True)}
"""trav_accuracy key → (label, the class the truth says: traversable or not)."""


def label_cloud(sim: Any, cloud: PointCloud, shaking: bool) -> np.ndarray:
    """Ground-truth label per point (see the module docstring); "none" for NaN rows.

    Reads the simulator's truth (true pose, ground): call it on a measuring side.
    """
    m = cloud.mount
    pitch = m.pitch
    if shaking:
        p = sim.lms400.p
        pitch += math.radians(p.shake_amp_deg) * math.sin(2 * math.pi * p.shake_hz * cloud.stamp)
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


@dataclass
class TravAccuracy:
    """Per scored key (:data:`SCORED`): points the stage classified as the truth says, and
    all such points."""

    right: dict[str, int] = field(default_factory=lambda: dict.fromkeys(SCORED, 0))
    total: dict[str, int] = field(default_factory=lambda: dict.fromkeys(SCORED, 0))

    def add(self, labels: np.ndarray, traversable: np.ndarray) -> None:
        """Count one scan: its labels and the stage's classes, point for point."""
        for key, (label, says) in SCORED.items():
            mine = labels == label
            self.total[key] += int(np.count_nonzero(mine))
            self.right[key] += int(np.count_nonzero(traversable[mine] == says))

    def fractions(self) -> dict[str, float | None]:
        """key → share classified as the truth says (None: no such point was seen)."""
        return {k: round(self.right[k] / n, 4) if (n := self.total[k]) else None for k in SCORED}
