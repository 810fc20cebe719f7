"""The one true-pose course driver for harnesses: pure pursuit along a world's course.

What it is: :class:`TrueCourseFollower`, a pure-pursuit follower of a polyline steered on the
robot's TRUE pose, and :func:`drive_true_course`, which steps a :class:`ace_bt.sim.Simulator`
along its world's course with it and yields each sensor frame beside the true pose. The SLAM
harness (:func:`ace_bt.testing.slam_world.drive_simulator`) and the traversability harness
(:func:`ace_bt.testing.traversability_course.drive_course`) both drive with it, so that
perception stages are measured on streams driven the same way.

What it is not: a local planner or part of the runner. It stands OUTSIDE the information
wall (it steers on the truth so that the stream does not depend on any plugin); plugins under
test only ever get the frames' odometry, scans and clouds.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from ace_bt.geometry import Pose2D
from ace_bt.messages import VelocityCommand


class TrueCourseFollower:
    """Pure pursuit along a polyline (any frame: give poses in the polyline's frame).

    Args:
        course: the waypoints; consecutive points closer than 5 cm are merged.
        speed: cruise speed (m/s); slowed by the heading error, zero beyond ~70°.
        lookahead: distance along the polyline to the steering target (m).
        tolerance: the drive is done within this distance of the last waypoint (m).
    """

    def __init__(
        self,
        course: Sequence[Sequence[float]],
        speed: float = 0.8,
        lookahead: float = 1.0,
        tolerance: float = 0.5,
    ) -> None:
        pts = np.asarray(course, dtype=float)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0.05])
        self.pts = pts[keep]
        self.speed = speed
        self.lookahead = lookahead
        self.tolerance = tolerance
        self.i = 0
        self.done = False

    def command(self, pose: Pose2D) -> VelocityCommand:
        """(v, ω) towards the point ``lookahead`` ahead on the course."""
        p = np.array([pose.x, pose.y])
        while self.i < len(self.pts) - 1:
            a, b = self.pts[self.i], self.pts[self.i + 1]
            t = np.dot(p - a, b - a) / max(np.dot(b - a, b - a), 1e-9)
            if t < 1.0 and np.linalg.norm(b - p) > 0.3:
                break
            self.i += 1
        if self.i >= len(self.pts) - 1 and np.linalg.norm(self.pts[-1] - p) < self.tolerance:
            self.done = True
            return VelocityCommand(0.0, 0.0)
        target = self._ahead(p)
        alpha = math.atan2(target[1] - pose.y, target[0] - pose.x) - pose.theta
        alpha = (alpha + math.pi) % (2 * math.pi) - math.pi
        v = self.speed * max(0.2, math.cos(alpha)) if abs(alpha) < 1.2 else 0.0
        omega = float(np.clip(2.5 * alpha, -1.0, 1.0))
        return VelocityCommand(v, omega)

    def _ahead(self, p: np.ndarray) -> np.ndarray:
        left = self.lookahead
        j = self.i
        cur = p
        while j < len(self.pts) - 1:
            b = self.pts[j + 1]
            d = np.linalg.norm(b - cur)
            if d >= left:
                return cur + (b - cur) * (left / d)
            left -= d
            cur = b
            j += 1
        return self.pts[-1]


@dataclass(frozen=True)
class DrivenStep:
    """One control step of a true-pose drive: what the sensors said and where the robot was."""

    frame: object  # ace_bt.sim.SensorFrame
    true_world: Pose2D
    true_map: Pose2D


def drive_true_course(
    sim: object,
    *,
    speed: float = 0.8,
    time_limit: float = 900.0,
    max_steps: int | None = None,
    max_distance: float = math.inf,
) -> Iterator[DrivenStep]:
    """Step ``sim`` (an :class:`ace_bt.sim.Simulator`) along its world's course on the truth.

    Stops at the course's end, after ``time_limit`` simulated seconds, ``max_steps`` steps or
    ``max_distance`` metres driven, whichever comes first.
    """
    follower = TrueCourseFollower(list(sim.spec.course), speed=speed)
    travelled, steps = 0.0, 0
    last = sim.true_pose_world()
    while sim.time < time_limit and travelled < max_distance:
        if max_steps is not None and steps >= max_steps:
            return
        cmd = follower.command(sim.true_pose_world())
        if follower.done:
            return
        frame = sim.step(cmd)
        steps += 1
        now = sim.true_pose_world()
        travelled += now.distance_to(last)
        last = now
        yield DrivenStep(frame, now, sim.true_pose_map())
