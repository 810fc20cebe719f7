"""The odometry motion model and the update trigger.

What it is: Thrun's ``sample_motion_model_odometry`` (Probabilistic Robotics, table 5.6) in the
standard-deviation form SPEC uses for the simulated odometry (σ_rot1 = α1|δrot1| + α2 δtrans,
σ_trans = α3 δtrans + α4(|δrot1| + |δrot2|), σ_rot2 = α1|δrot2| + α2 δtrans), vectorised over
particles with an explicit generator; backward motion is decomposed with a negative
translation so the rotations stay small. :class:`Trigger` accumulates travelled distance and
turned angle between filter updates. What it is not: odometry simulation (the simulator's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ace_bt.geometry import Pose2D, wrap_angle


def decompose(delta: Pose2D) -> tuple[float, float, float]:
    """(rot1, trans, rot2) of a relative motion ``delta`` (in the start pose's frame)."""
    trans = math.hypot(delta.x, delta.y)
    if trans < 1e-6:
        return 0.0, 0.0, float(wrap_angle(delta.theta))
    rot1 = math.atan2(delta.y, delta.x)
    if abs(rot1) > math.pi / 2:  # driving backwards
        rot1 = float(wrap_angle(rot1 - math.pi))
        trans = -trans
    return rot1, trans, float(wrap_angle(delta.theta - rot1))


def sample_motion(
    poses: np.ndarray,
    delta: Pose2D,
    alphas: tuple[float, float, float, float],
    rng: np.random.Generator,
) -> np.ndarray:
    """Move every particle by a noisy copy of ``delta``.

    Args:
        poses: (P, 3) particle poses (x, y, theta); not modified.
        delta: the (corrected) odometry motion since the last update, in the frame of the
            previous pose.
        alphas: α1..α4 of the standard-deviation form.
        rng: the plugin's generator.

    Returns:
        (P, 3) new poses.
    """
    a1, a2, a3, a4 = alphas
    rot1, trans, rot2 = decompose(delta)
    n = poses.shape[0]
    at = abs(trans)
    r1 = rot1 + rng.normal(0.0, 1.0, n) * (a1 * abs(rot1) + a2 * at)
    tr = trans + rng.normal(0.0, 1.0, n) * (a3 * at + a4 * (abs(rot1) + abs(rot2)))
    r2 = rot2 + rng.normal(0.0, 1.0, n) * (a1 * abs(rot2) + a2 * at)
    out = np.empty_like(poses)
    heading = poses[:, 2] + r1
    out[:, 0] = poses[:, 0] + tr * np.cos(heading)
    out[:, 1] = poses[:, 1] + tr * np.sin(heading)
    out[:, 2] = wrap_angle(heading + r2)
    return out


def as_array(p: Pose2D) -> np.ndarray:
    """A pose as a (3,) array."""
    return np.array([p.x, p.y, p.theta], dtype=float)


def as_pose(a: np.ndarray) -> Pose2D:
    """A (3,) array as a pose."""
    return Pose2D(float(a[0]), float(a[1]), float(wrap_angle(float(a[2]))))


@dataclass
class Trigger:
    """Fires once the robot has travelled ``distance`` metres or turned ``angle`` radians
    (accumulated along the odometry) since the last :meth:`reset`."""

    distance: float
    angle: float
    travelled: float = 0.0
    turned: float = 0.0
    _last: Pose2D | None = None

    def observe(self, odom: Pose2D) -> None:
        """Accumulate the motion from the previous odometry pose to ``odom``."""
        if self._last is not None:
            d = odom.relative_to(self._last)
            self.travelled += math.hypot(d.x, d.y)
            self.turned += abs(d.theta)
        self._last = odom

    @property
    def due(self) -> bool:
        """True when an update should run."""
        return self.travelled >= self.distance or self.turned >= self.angle

    def reset(self) -> None:
        """Start accumulating afresh."""
        self.travelled = self.turned = 0.0
