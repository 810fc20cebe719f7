"""Pure-pursuit path following (the baseline ``local`` plugin).

What it is: steers along the arc through a lookahead point on the path (curvature
κ = 2·y / L² in the robot frame), with the speed limited by the curvature (|κ|·v ≤ ω_max), by
the distance left to the goal (v² ≤ 2·a·d) and by the acceleration limits, stepping from the
last command while the odometry agrees with it (:mod:`.velocity`); turns in place when the
lookahead point lies behind. What it is not: obstacle avoidance — it ignores the scan and
the tracks entirely, which is what makes it a baseline.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.local.path_follow import lookahead
from ace_bt_plugins.local.velocity import planned_from

from ace_bt import StagePlugin, hookimpl
from ace_bt.geometry import Pose2D
from ace_bt.messages import LaserScan, Path, Track
from ace_bt.stages import StageContext


@dataclass(frozen=True)
class PurePursuitParams:
    """Parameters of :class:`PurePursuit`."""

    lookahead_min: float = 0.6  # lookahead at standstill (m)
    lookahead_gain: float = 0.6  # lookahead grows by this many seconds of travel (s)
    speed: float = 1.0  # cruise speed, capped by the robot's v_max (m/s)
    rotate_threshold: float = 1.2  # turn in place above this bearing (rad)
    goal_tolerance: float = 0.2  # stop within this distance of the last waypoint (m)
    velocity_trust: float = 0.15  # the last command stands for the current speed while the
    # odometry's (noisy) speed lies this near it (m/s; rad/s for the turn rate times 2);
    # stepping from the noisy value each step made the command a random walk (measured on an
    # L-shaped path with SPEC's noise: 1.7-3.2 m cross-track error at the corner, and a bench
    # hit on the default world's course)


class PurePursuit:
    """Follows :class:`ace_bt.stages.LocalStage`."""

    def __init__(self, params: PurePursuitParams, ctx: StageContext) -> None:
        self.params = params
        self.robot = ctx.robot
        self._last: tuple[float, float] | None = None  # the last command sent

    def command(
        self,
        pose: Pose2D,
        velocity: tuple[float, float],
        path: Path,
        scan: LaserScan | None,
        tracks: Sequence[Track],
        stamp: float,
    ) -> tuple[float, float]:
        """The next (v, ω); ``scan`` and ``tracks`` are ignored."""
        v0, w0 = planned_from(velocity, self._last, self.robot, self.params.velocity_trust)
        self._last = self._command(pose, v0, w0, path)
        return self._last

    def _command(self, pose: Pose2D, v0: float, w0: float, path: Path) -> tuple[float, float]:
        p, r = self.params, self.robot
        wp = np.asarray(path.waypoints, dtype=float).reshape(-1, 2)
        if len(wp) == 0:
            return self._limit(v0, w0, 0.0, 0.0)
        local = pose.inverse_transform_points(wp)
        dist_l = p.lookahead_min + p.lookahead_gain * max(0.0, v0)
        la = lookahead(local, np.zeros(2), dist_l)
        d_goal = math.hypot(*la.goal)
        if d_goal < p.goal_tolerance:
            return self._limit(v0, w0, 0.0, 0.0)
        lx, ly = float(la.point[0]), float(la.point[1])
        bearing = math.atan2(ly, lx)
        if abs(bearing) > p.rotate_threshold:
            w_des = math.copysign(
                min(r.omega_max, 0.8 * math.sqrt(2.0 * r.omega_acc_max * abs(bearing))), bearing
            )
            return self._limit(v0, w0, 0.0, w_des)
        kappa = 2.0 * ly / max(lx * lx + ly * ly, 1e-6)
        remaining = max(la.remaining, d_goal) - p.goal_tolerance
        v_des = min(p.speed, r.v_max, math.sqrt(2.0 * r.acc_max * max(0.0, remaining)))
        if abs(kappa) > 1e-9:
            v_des = min(v_des, r.omega_max / abs(kappa))
        v = self._limit(v0, w0, v_des, 0.0)[0]
        return self._limit(v0, w0, v, kappa * v)

    def _limit(self, v0: float, w0: float, vt: float, wt: float) -> tuple[float, float]:
        """One step from (v0, w0) towards (vt, wt) within the acceleration and speed limits."""
        r = self.robot
        dv, dw = r.acc_max * r.dt, r.omega_acc_max * r.dt
        v = float(np.clip(v0 + np.clip(vt - v0, -dv, dv), -r.v_max, r.v_max))
        w = float(np.clip(w0 + np.clip(wt - w0, -dw, dw), -r.omega_max, r.omega_max))
        return v, w


@hookimpl
def ace_local_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="pure_pursuit",
            stage="local",
            factory=PurePursuit,
            params=PurePursuitParams,
            summary="pure pursuit of a lookahead point; ignores obstacles (baseline)",
        )
    ]
