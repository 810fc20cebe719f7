"""Shared 2-D geometry: poses, frame transforms and angle helpers.

What it is: small value types and vectorised numpy helpers used by the simulator, the runner
and every plugin. What it is not: a geometry library (no polygons or booleans here; those
belong to the simulator, which is the only code that knows about world polygons).

Conventions: metres and radians; angles counter-clockwise from +x; a pose (x, y, theta)
maps points from its own frame into the parent frame: p_parent = R(theta) p_local + (x, y).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (or array of angles) to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class Pose2D(NamedTuple):
    """A planar pose; immutable like pymunk's Vec2d."""

    x: float
    y: float
    theta: float

    def compose(self, other: Pose2D) -> Pose2D:
        """``self ⊕ other``: ``other`` is expressed in this pose's frame."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            float(wrap_angle(self.theta + other.theta)),
        )

    def inverse(self) -> Pose2D:
        """The pose ``q`` with ``self.compose(q) == identity``."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, float(-self.theta))

    def relative_to(self, base: Pose2D) -> Pose2D:
        """This pose expressed in ``base``'s frame (``base⁻¹ ⊕ self``)."""
        return base.inverse().compose(self)

    def transform_points(self, pts: np.ndarray) -> np.ndarray:
        """Map (N, 2) points (or (N, 3), z untouched) from this pose's frame to the parent."""
        pts = np.asarray(pts, dtype=float)
        out = pts.copy()
        c, s = math.cos(self.theta), math.sin(self.theta)
        out[..., 0] = c * pts[..., 0] - s * pts[..., 1] + self.x
        out[..., 1] = s * pts[..., 0] + c * pts[..., 1] + self.y
        return out

    def inverse_transform_points(self, pts: np.ndarray) -> np.ndarray:
        """Map (N, 2) or (N, 3) points from the parent frame into this pose's frame."""
        return self.inverse().transform_points(pts)

    def distance_to(self, other: Pose2D) -> float:
        """Euclidean distance between the positions."""
        return math.hypot(self.x - other.x, self.y - other.y)


IDENTITY = Pose2D(0.0, 0.0, 0.0)


class Pose3D(NamedTuple):
    """A sensor mounting pose on the robot: position and roll/pitch/yaw (radians).

    Rotation order is yaw, then pitch, then roll (R = Rz(yaw) Ry(pitch) Rx(roll)); positive
    pitch tilts the sensor's +x axis downwards (nose down), as for the LMS400.
    """

    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float

    def rotation(self) -> np.ndarray:
        """The 3x3 rotation matrix from the sensor frame to the robot frame."""
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        # The usual right-handed Ry(pitch) already sends +x towards -z for pitch > 0.
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
        return rz @ ry @ rx

    def to_robot(self, pts: np.ndarray) -> np.ndarray:
        """Map (N, 3) points from the sensor frame into the robot frame."""
        return np.asarray(pts, dtype=float) @ self.rotation().T + np.array([self.x, self.y, self.z])
