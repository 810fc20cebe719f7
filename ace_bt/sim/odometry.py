"""Wheel odometry with SPEC's noise: Thrun's rot1/trans/rot2 model and a wheel-radius bias.

What it is: :class:`OdometrySensor`, turning each step's true motion into what the wheel
encoders report. The true motion is converted to wheel travel; the right wheel's radius is
0.5% larger than the odometry assumes, so it reports too little travel on the right; then the
reported motion is decomposed into rot1/trans/rot2 and each gets Gaussian noise in the
standard-deviation form of SPEC. What it is not: a pose estimator (odometry_only is a plugin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.messages import Odometry


@dataclass(frozen=True)
class OdometryParams:
    """Noise of the odometry (SPEC defaults)."""

    alpha: tuple[float, float, float, float] = (0.05, 0.05, 0.05, 0.05)
    right_wheel_scale: float = 1.005  # true right radius / assumed radius
    wheel_base: float = 0.5


class OdometrySensor:
    """Integrates noisy, biased wheel odometry from the robot's true per-step motion."""

    def __init__(self, params: OdometryParams, rng: np.random.Generator) -> None:
        self.p = params
        self.rng = rng
        self.x = self.y = self.th = 0.0

    def measure(self, stamp: float, dx: float, dy: float, dth: float, dt: float) -> Odometry:
        """One step: (dx, dy) true displacement in the robot frame of the step start, dth the
        true heading change."""
        a1, a2, a3, a4 = self.p.alpha
        b = self.p.wheel_base
        trans_true = math.hypot(dx, dy)
        if dx < 0:
            trans_true = -trans_true
        # wheel travel, and what the (biased) encoders report
        d_r = (trans_true + dth * b / 2.0) / self.p.right_wheel_scale
        d_l = trans_true - dth * b / 2.0
        trans = (d_r + d_l) / 2.0
        rot = (d_r - d_l) / b
        rot1 = rot2 = rot / 2.0
        t_abs = abs(trans)
        s_rot1 = a1 * abs(rot1) + a2 * t_abs
        s_trans = a3 * t_abs + a4 * (abs(rot1) + abs(rot2))
        s_rot2 = a1 * abs(rot2) + a2 * t_abs
        n = [float(v) for v in self.rng.standard_normal(3)]
        rot1 += s_rot1 * n[0]
        trans += s_trans * n[1]
        rot2 += s_rot2 * n[2]
        self.x += trans * math.cos(self.th + rot1)
        self.y += trans * math.sin(self.th + rot1)
        self.th = float(wrap_angle(self.th + rot1 + rot2))
        return Odometry(
            stamp,
            Pose2D(float(self.x), float(self.y), self.th),
            float(trans / dt),
            float((rot1 + rot2) / dt),
        )
