"""A tiny 2-D test bed for local controllers and trackers (tests and benchmarks).

What it is: a unicycle integrator, a vectorised ray caster against segments and circles that
produces :class:`ace_bt.messages.LaserScan` (LMS200-like: 181 beams over 180°, robot frame),
and pedestrians as discs walking polylines, which can be turned into ground-truth
:class:`ace_bt.messages.Track` tuples or noisy :class:`PersonDetections`. Its frame is the map
frame. What it is not: the simulator (:mod:`ace_bt.sim`): no physics, no curbs, no heights, no
odometry noise; nothing here is used by a plugin at run time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.messages import LaserScan, PersonDetections, Track

PERSON_RADIUS = 0.25


def unicycle_step(pose: Pose2D, v: float, omega: float, dt: float) -> Pose2D:
    """Integrate constant (v, ω) for ``dt`` exactly (an arc, or a line when ω ≈ 0)."""
    th = pose.theta
    if abs(omega) < 1e-9:
        return Pose2D(pose.x + v * dt * math.cos(th), pose.y + v * dt * math.sin(th), th)
    th1 = th + omega * dt
    rad = v / omega
    return Pose2D(
        pose.x + rad * (math.sin(th1) - math.sin(th)),
        pose.y - rad * (math.cos(th1) - math.cos(th)),
        float(wrap_angle(th1)),
    )


def ray_cast(
    origin: np.ndarray,
    angles: np.ndarray,
    segments: np.ndarray,
    circles: np.ndarray,
    range_max: float,
) -> np.ndarray:
    """Ranges from ``origin`` along world ``angles`` to the nearest segment (M, 4: x0 y0 x1
    y1) or circle (K, 3: cx cy r); ``range_max`` where nothing is hit."""
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (B, 2)
    best = np.full(len(angles), range_max)
    if len(segments):
        a = segments[:, :2] - origin
        e = segments[:, 2:] - segments[:, :2]  # (M, 2)
        den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]  # d × e
        safe = np.where(np.abs(den) > 1e-12, den, np.nan)
        t = (a[None, :, 0] * e[None, :, 1] - a[None, :, 1] * e[None, :, 0]) / safe
        u = (a[None, :, 0] * d[:, None, 1] - a[None, :, 1] * d[:, None, 0]) / safe
        hit = (t > 0.0) & (u >= 0.0) & (u <= 1.0)
        best = np.minimum(best, np.where(hit, t, np.inf).min(axis=1))
    if len(circles):
        c = circles[:, :2] - origin  # (K, 2)
        b = d @ c.T  # (B, K): projection of the centre on the ray
        disc = b * b - (np.einsum("ij,ij->i", c, c) - circles[:, 2] ** 2)[None, :]
        t = b - np.sqrt(np.where(disc >= 0.0, disc, np.nan))
        hit = (disc >= 0.0) & (t > 0.0)
        best = np.minimum(best, np.where(hit, t, np.inf).min(axis=1))
    return np.minimum(best, range_max)


def laser_scan(
    pose: Pose2D,
    segments: np.ndarray,
    circles: np.ndarray,
    stamp: float,
    beams: int = 181,
    range_max: float = 30.0,
    sigma: float = 0.0,
    rng: np.random.Generator | None = None,
) -> LaserScan:
    """An LMS200-like scan over the front half-plane, in the robot frame (mount at the
    centre)."""
    inc = math.pi / (beams - 1)
    local = -math.pi / 2.0 + inc * np.arange(beams)
    ranges = ray_cast(np.array([pose.x, pose.y]), local + pose.theta, segments, circles, range_max)
    if sigma > 0.0 and rng is not None:
        hit = ranges < range_max
        ranges = np.where(hit, ranges + rng.normal(0.0, sigma, beams), ranges)
    return LaserScan(stamp, -math.pi / 2.0, inc, ranges, range_max, Pose2D(0, 0, 0), 0.12)


@dataclass
class Pedestrian:
    """A disc walking a polyline at ``speed`` from ``start_s`` on, standing at its ends.

    It pauses while the robot is within ``courtesy`` (edge to edge) in front of it, or within
    ``courtesy_standing`` while the robot stands or creeps (< 0.2 m/s), so that a robot which
    waits is not run over: a harness rule standing in for people's own avoidance (people here
    never step aside, so two who wait for each other wait for ever)."""

    path: list[tuple[float, float]]
    speed: float = 1.2
    start_s: float = 0.0
    radius: float = PERSON_RADIUS
    courtesy: float = 0.3
    courtesy_standing: float = 0.6
    pos: np.ndarray = field(init=False)
    vel: np.ndarray = field(init=False)
    _leg: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        self.pos = np.array(self.path[0], dtype=float)
        self.vel = np.zeros(2)

    def step(
        self, t: float, dt: float, robot: Pose2D, robot_radius: float, robot_speed: float = 0.0
    ) -> None:
        """Advance by ``dt`` (``t`` is the time at the start of the step)."""
        self.vel = np.zeros(2)
        if t < self.start_s or self._leg >= len(self.path) - 1:
            return
        goal = np.array(self.path[self._leg + 1], dtype=float)
        to_goal = goal - self.pos
        dist = float(np.hypot(*to_goal))
        if dist < 1e-9:
            self._leg += 1
            return
        heading = to_goal / dist
        rel = np.array([robot.x, robot.y]) - self.pos
        gap = float(np.hypot(*rel)) - robot_radius - self.radius
        courtesy = self.courtesy_standing if abs(robot_speed) < 0.2 else self.courtesy
        if gap < courtesy and float(rel @ heading) > 0.0:
            return
        stride = min(self.speed * dt, dist)
        self.vel = heading * stride / dt
        self.pos = self.pos + heading * stride
        if stride >= dist - 1e-12:
            self._leg += 1


def true_tracks(peds: list[Pedestrian], stamp: float) -> tuple[Track, ...]:
    """Ground-truth tracks (ids = list positions)."""
    return tuple(
        Track(i, float(p.pos[0]), float(p.pos[1]), float(p.vel[0]), float(p.vel[1]), stamp)
        for i, p in enumerate(peds)
    )


def person_detections(
    positions: np.ndarray,
    pose: Pose2D,
    stamp: float,
    rng: np.random.Generator,
    sigma: float = 0.1,
    fov: float = math.radians(60.0),
    head_pan: float = 0.0,
    max_range: float = 15.0,
    miss: float = 0.0,
    false_alarms: np.ndarray | None = None,
) -> PersonDetections:
    """Noisy robot-frame detections of the map-frame ``positions`` inside the camera's view;
    each is dropped with probability ``miss``; ``false_alarms`` (robot frame) are appended."""
    local = pose.inverse_transform_points(np.asarray(positions, dtype=float).reshape(-1, 2))
    bearing = wrap_angle(np.arctan2(local[:, 1], local[:, 0]) - head_pan)
    seen = (np.abs(bearing) <= fov / 2.0) & (np.hypot(local[:, 0], local[:, 1]) <= max_range)
    seen &= rng.random(len(local)) >= miss
    out = local[seen] + rng.normal(0.0, sigma, (int(seen.sum()), 2))
    if false_alarms is not None and len(false_alarms):
        out = np.concatenate([out, np.asarray(false_alarms, dtype=float).reshape(-1, 2)])
    return PersonDetections(stamp, out, head_pan, fov)


def segment_distance(p: np.ndarray, segments: np.ndarray) -> float:
    """Least distance from point ``p`` to any segment (M, 4)."""
    a, b = segments[:, :2], segments[:, 2:]
    e = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, e) / np.einsum("ij,ij->i", e, e), 0.0, 1.0)
    foot = a + t[:, None] * e
    return float(np.min(np.hypot(foot[:, 0] - p[0], foot[:, 1] - p[1])))
