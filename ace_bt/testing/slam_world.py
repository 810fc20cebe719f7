"""A tiny exact 2-D world for testing and benchmarking SLAM plugins without the simulator.

What it is: walls as line segments (boxes and polygons), an exact vectorised ray caster that
produces :class:`~ace_bt.messages.LaserScan` messages like SPEC's LMS200 (181 beams over 180°,
30 m, σ 1 cm, 1% of beams max-range), odometry with SPEC's noise (Thrun's rot1/trans/rot2 in
standard-deviation form, α = 0.05 each, per 20 Hz step, and a right wheel 0.5% larger than
nominal), and a waypoint follower that drives the TRUE pose along a course. Used by
tests/test_slam_*.py and bench/bench_slam.py as a harness.

What it is not: part of any SLAM plugin (no plugin imports it), nor the simulator
(:mod:`ace_bt.sim` is the real world: heights, pedestrians, pymunk).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from ace_bt_plugins.slam.motion import decompose

from ace_bt.geometry import IDENTITY, Pose2D, wrap_angle
from ace_bt.messages import LaserScan, Odometry

LMS200_MOUNT = Pose2D(0.25, 0.0, 0.0)


def box(cx: float, cy: float, length: float, width: float, yaw: float = 0.0) -> np.ndarray:
    """The four wall segments (4, 4) of a rectangle: x0, y0, x1, y1 rows."""
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = length / 2, width / 2
    corners = [(cx + c * x - s * y, cy + s * x + c * y) for x, y in
               ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]  # fmt: skip
    return polygon(corners)


def polygon(points: Sequence[tuple[float, float]]) -> np.ndarray:
    """The closed outline of a polygon as (N, 4) segments."""
    p = np.asarray(points, dtype=float)
    return np.concatenate([p, np.roll(p, -1, axis=0)], axis=1)


def circle(cx: float, cy: float, r: float, n: int = 12) -> np.ndarray:
    """A pole: an n-gon outline."""
    a = np.linspace(0, 2 * math.pi, n, endpoint=False)
    return polygon(list(zip(cx + r * np.cos(a), cy + r * np.sin(a), strict=True)))


def cast(segments: np.ndarray, origin: np.ndarray, dirs: np.ndarray, range_max: float):
    """Exact ranges from ``origin`` along unit ``dirs`` (B, 2) to the nearest segment."""
    p = segments[:, :2]
    e = segments[:, 2:] - p
    w = p - origin  # (M, 2)
    den = dirs[:, 0:1] * e[None, :, 1] - dirs[:, 1:2] * e[None, :, 0]  # (B, M)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / den
        u = (w[None, :, 0] * dirs[:, 1:2] - w[None, :, 1] * dirs[:, 0:1]) / den
    ok = (np.abs(den) > 1e-12) & (t > 0) & (u >= 0) & (u <= 1)
    t = np.where(ok, t, np.inf)
    return np.minimum(t.min(axis=1), range_max)


@dataclass
class World:
    """Walls as segments; a scanner and an odometer with SPEC's noise."""

    segments: np.ndarray
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    beams: int = 181
    range_max: float = 30.0
    sigma: float = 0.01
    p_max_range: float = 0.01
    mount: Pose2D = LMS200_MOUNT

    def scan(self, pose: Pose2D, stamp: float, max_range_burst: bool = False) -> LaserScan:
        """A noisy LMS200 scan at the true ``pose``."""
        angle_min, inc = -math.pi / 2, math.pi / (self.beams - 1)
        ang = angle_min + inc * np.arange(self.beams)
        sensor = pose.compose(self.mount)
        dirs = np.stack([np.cos(ang + sensor.theta), np.sin(ang + sensor.theta)], axis=1)
        r = cast(self.segments, np.array([sensor.x, sensor.y]), dirs, self.range_max)
        r = r + self.rng.normal(0.0, self.sigma, r.shape)
        r[(r >= self.range_max - 1e-6) | (self.rng.random(r.shape) < self.p_max_range)] = (
            self.range_max
        )
        if max_range_burst:
            r[:] = self.range_max
        r = np.clip(r, 0.0, self.range_max)
        return LaserScan(stamp, angle_min, inc, r, self.range_max, self.mount, 0.12)


@dataclass
class Odometer:
    """SPEC's odometry: Thrun's model (std-dev form, per step) and a right-wheel radius bias."""

    rng: np.random.Generator
    alphas: tuple[float, float, float, float] = (0.05, 0.05, 0.05, 0.05)
    right_wheel_bias: float = 0.005
    wheel_base: float = 0.5
    pose: Pose2D = IDENTITY

    def step(self, true_delta: Pose2D) -> Pose2D:
        """Measure one step of true motion ``true_delta`` (robot frame); returns the pose."""
        rot1, trans, rot2 = decompose(true_delta)
        dtheta = rot1 + rot2
        # the encoders see the right wheel travel (1 + bias) times its true distance
        dl = trans - dtheta * self.wheel_base / 2
        dr = (trans + dtheta * self.wheel_base / 2) * (1.0 + self.right_wheel_bias)
        trans, dtheta = (dl + dr) / 2, (dr - dl) / self.wheel_base
        rot1 = rot1 * dtheta / (rot1 + rot2) if abs(rot1 + rot2) > 1e-12 else 0.0
        rot2 = dtheta - rot1
        a1, a2, a3, a4 = self.alphas
        at = abs(trans)
        n = self.rng.normal(0.0, 1.0, 3)
        r1 = rot1 + n[0] * (a1 * abs(rot1) + a2 * at)
        tr = trans + n[1] * (a3 * at + a4 * (abs(rot1) + abs(rot2)))
        r2 = rot2 + n[2] * (a1 * abs(rot2) + a2 * at)
        th = self.pose.theta + r1
        self.pose = Pose2D(
            self.pose.x + tr * math.cos(th),
            self.pose.y + tr * math.sin(th),
            float(wrap_angle(th + r2)),
        )
        return self.pose


@dataclass(frozen=True)
class Frame:
    """One control step of a drive: the true pose and what the sensors said."""

    true_pose: Pose2D
    odom: Odometry
    scan: LaserScan | None


def follow(
    pose: Pose2D, target: tuple[float, float], v_max: float = 1.0, w_max: float = 1.0
) -> tuple[float, float]:
    """A simple (v, ω) towards ``target``: turn in place when facing away."""
    err = float(wrap_angle(math.atan2(target[1] - pose.y, target[0] - pose.x) - pose.theta))
    w = max(-w_max, min(w_max, 2.0 * err))
    v = v_max * max(0.0, math.cos(err)) ** 4
    return v, w


def drive(
    world: World,
    course: Sequence[tuple[float, float]],
    start: Pose2D,
    rng: np.random.Generator,
    dt: float = 0.05,
    scan_every: int = 2,
    tolerance: float = 0.3,
    max_steps: int = 100_000,
    faults: dict[int, str] | None = None,
    v_max: float = 1.0,
) -> Iterator[Frame]:
    """Drive the TRUE pose through ``course`` (world frame) and yield sensor frames.

    Poses in the frames are in the map frame (relative to ``start``), as the plugins see
    them. ``faults`` maps a step index to "drop_scan", "max_range" (that step's scan is all
    max-range) or "slip" (the odometry jumps by 0.5 m and 10°). ``v_max`` is the follower's
    top speed (m/s).
    """
    faults = faults or {}
    odo = Odometer(rng)
    true = start
    v = w = 0.0
    wp = 0
    for k in range(max_steps):
        if wp >= len(course):
            return
        if math.hypot(course[wp][0] - true.x, course[wp][1] - true.y) < tolerance:
            wp += 1
            if wp >= len(course):
                return
        v_cmd, w_cmd = follow(true, course[wp], v_max=v_max)
        v += max(-0.5 * dt, min(0.5 * dt, v_cmd - v))
        w += max(-1.0 * dt, min(1.0 * dt, w_cmd - w))
        delta = Pose2D(v * dt, 0.0, w * dt) if abs(w) < 1e-9 else _arc(v, w, dt)
        true = true.compose(delta)
        op = odo.step(delta)
        if faults.get(k) == "slip":
            odo.pose = op = op.compose(Pose2D(0.5, 0.0, math.radians(10.0)))
        stamp = (k + 1) * dt
        scan = None
        if k % scan_every == 0 and faults.get(k) != "drop_scan":
            scan = world.scan(true, stamp, max_range_burst=faults.get(k) == "max_range")
        yield Frame(true.relative_to(start), Odometry(stamp, op, v, w), scan)


def _arc(v: float, w: float, dt: float) -> Pose2D:
    th = w * dt
    r = v / w
    return Pose2D(r * math.sin(th), r * (1 - math.cos(th)), th)


def ate(estimates: Sequence[Pose2D], truths: Sequence[Pose2D]) -> float:
    """RMS position error (m) between matched estimate and true poses."""
    e = np.array([[a.x - b.x, a.y - b.y] for a, b in zip(estimates, truths, strict=True)])
    return float(np.sqrt(np.mean(np.sum(e * e, axis=1)))) if e.size else 0.0


def block_city(rng: np.random.Generator | None = None) -> tuple[World, list, Pose2D]:
    """A 44 m x 34 m block with buildings around a loop street, poles and parked cars.

    Returns:
        (world, course in world coordinates, start pose).
    """
    rng = rng or np.random.default_rng(1)
    segs = [
        box(22, 17, 24, 14),  # central block
        polygon([(0, 0), (44, 0), (44, 34), (0, 34)]),  # outer facades
        box(10, 6.5, 3, 1.5), box(30, 27.5, 4, 1.8, 0.05), box(36, 7.5, 4, 1.8),  # cars
        circle(6, 17, 0.15), circle(38, 20, 0.15), circle(20, 28, 0.2), circle(28, 6.5, 0.2),
        box(2, 31, 1.0, 3.0), box(41, 3, 2.0, 2.0),  # kiosks
    ]  # fmt: skip
    world = World(np.concatenate(segs), rng=rng)
    course = [(38, 5), (39.5, 29), (5, 29.5), (4.5, 5), (20, 4.5)]
    return world, course, Pose2D(8.0, 4.5, 0.0)


def plain_block(
    loops: int = 3,
    width: float = 45.0,
    height: float = 30.0,
    rng: np.random.Generator | None = None,
) -> tuple[World, list, Pose2D]:
    """A block with plain facades and a loop street of ``width`` x ``height`` metres (the
    defaults: a 150 m loop), driven ``loops`` times anticlockwise from its south-west corner.

    The street is 8 m wide between the block's facades (3 m left of the path) and the outer
    facades (5 m right of it); the only features are a kiosk beside the south street and a pole
    and a parked car on the north street, so along each street the scan constrains the
    cross-track position and the heading, and only the corners, the kiosk, the pole and the car
    constrain the position along it.

    Returns:
        (world, course in world coordinates, start pose); the loop is closed ``loops`` times
        at the start corner (the course ends there).
    """
    rng = rng or np.random.default_rng(2)
    w, h = width, height
    segs = [
        polygon([(3.0, 3.0), (w - 3.0, 3.0), (w - 3.0, h - 3.0), (3.0, h - 3.0)]),  # the block
        polygon([(-5.0, -5.0), (w + 5.0, -5.0), (w + 5.0, h + 5.0), (-5.0, h + 5.0)]),  # outer
        box(0.6 * w, -3.5, 2.0, 1.5),  # kiosk on the south street's outer side
        circle(0.3 * w, h + 3.5, 0.15),  # a pole and a parked car on the north street
        box(0.7 * w, h + 4.0, 4.0, 1.8),
    ]
    world = World(np.concatenate(segs), rng=rng)
    corners = [(w, 0.0), (w, h), (0.0, h), (0.0, 0.0)]
    return world, corners * loops, Pose2D(2.0, 0.0, 0.0)


# ----------------------------------------------------------------- the real simulator --


def drive_simulator(spec, seed: int, max_steps: int, speed: float = 0.8):
    """Drive :class:`ace_bt.sim.Simulator` along the world's course on the TRUE pose with the
    harnesses' one follower (:mod:`ace_bt.testing.course_driver`) and return (sensor frames,
    true map-frame poses, simulator)."""
    from ace_bt.sim import Simulator

    from .course_driver import drive_true_course

    sim = Simulator(spec, seed)
    steps = list(drive_true_course(sim, speed=speed, max_steps=max_steps, time_limit=math.inf))
    return [s.frame for s in steps], [s.true_map for s in steps], sim


def map_scores(grid, truth) -> tuple[float, float, int]:
    """(agreement over observed cells, IoU of occupied cells, observed cells) of a g^b grid
    against a truth raster (both map frame; p >= 0.65 is occupied)."""
    from ace_bt.grid import P_OCC

    rc = np.argwhere(grid.observed)
    if rc.shape[0] == 0:
        return 0.0, 0.0, 0
    xy = grid.cell_to_world(rc)
    blocked = truth.value_at(xy) >= 0.5
    occ = grid.prob[rc[:, 0], rc[:, 1]] >= P_OCC
    agree = float(np.mean(occ == blocked))
    union = np.count_nonzero(occ | blocked)
    iou = float(np.count_nonzero(occ & blocked) / union) if union else 1.0
    return agree, iou, int(rc.shape[0])


class ReplayOracle:
    """Ground truth for replaying a recorded stream into ``ground_truth``: the recorded true
    pose of the current step (set ``k`` before each update)."""

    def __init__(self, truth) -> None:
        self.truth, self.k = truth, 0

    def true_pose(self) -> Pose2D:
        """The true map-frame pose at step ``k``."""
        return self.truth[self.k]


# ------------------------------------------------------- generated cities, loops of one block --

PLAIN_CITY = {
    "furniture": (),
    "cars": False,
    "walkers": False,
    "fences": (0, 0),
    "standing": (0, 0),
    "block_w": (38.0, 54.0),
    "block_h": (28.0, 40.0),
}
"""Generator options for a city of plain facades: no furniture, cars, fences or people, and
blocks whose sidewalk loop is about 150 m (120-180 m)."""


def loop_city(seed: int, loops: int = 3, blocks: tuple[int, int] = (2, 2)):
    """A generated city (:func:`ace_bt.sim.generate.generate_world`, :data:`PLAIN_CITY`)
    whose course is its first block loop driven ``loops`` times; no pedestrians.

    Returns:
        (world spec, the loop's length in metres).
    """
    from ace_bt.sim import load_world
    from ace_bt.sim.generate import GenParams, generate_world

    doc = generate_world(blocks, seed, params=GenParams(**PLAIN_CITY))
    course = doc["course"]
    back = next(i for i in range(2, len(course)) if course[i] == course[0])
    loop = course[: back + 1]
    length = float(sum(math.dist(a, b) for a, b in itertools.pairwise(loop)))
    doc["course"] = loop + loop[1:] * (loops - 1)
    doc["pedestrians"] = []
    return load_world(doc, source=f"loop city {seed}"), length


def drive_loops(seed: int, loops: int = 3, speed: float = 0.8, sim_seed: int = 1):
    """:func:`loop_city` driven on the TRUE pose (the LMS400 off: SLAM reads the LMS200 and
    the odometry). Returns (sensor frames, true map-frame poses, loop length)."""
    from ace_bt.sim import Simulator
    from ace_bt.sim.simulator import SimParams

    from .course_driver import drive_true_course

    spec, length = loop_city(seed, loops)
    sim = Simulator(spec, sim_seed, params=SimParams(lms400_every=10**9))
    steps = list(drive_true_course(sim, speed=speed, time_limit=math.inf))
    return [s.frame for s in steps], [s.true_map for s in steps], length


def loop_end_errors(errors: Sequence[float], truth: Sequence[Pose2D], loops: int) -> list[float]:
    """The error where each loop ends: at the step of each loop's second half closest to the
    start (the map frame's origin)."""
    n = len(truth)
    dist = np.array([math.hypot(t.x, t.y) for t in truth])
    out = []
    for k in range(loops):
        a, b = int(n * (k + 0.5) / loops), int(n * (k + 1) / loops) if k < loops - 1 else n
        out.append(float(errors[a + int(np.argmin(dist[a:b]))]))
    return out
