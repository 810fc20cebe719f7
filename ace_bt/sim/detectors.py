"""The vision stand-ins: intersection detector, person detector, place recogniser.

What it is: three small sensors that turn world truth into anonymous, noisy detections in the
robot frame, as the real vision would. The intersection detector computes the carriageway
bearings from the ground's carriageway geometry (sampling a circle round the junction, widened
until the circle leaves the junction), never from ``streets``, and counts its range from the
junction's carriageway square (:func:`junction_squares`: where the strips of the carriageways
that leave it overlap; the centre point when fewer than two cross), so that wide streets are
seen from their corners; it misses a whole pass with probability ``miss``. The person detector sees
pedestrians within range inside the panned camera's field of view, unless a tall prism hides
them. What it is not: tracking or matching (the robot's stages do that).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ace_bt.geometry import wrap_angle
from ace_bt.messages import IntersectionDetection, PersonDetections, PlaceRecognition
from ace_bt.sim.geom import polygon_distance, ray_segments
from ace_bt.sim.ground import Ground
from ace_bt.sim.lasers import LaserScene


@dataclass(frozen=True)
class VisionParams:
    """Camera and detector noise (SPEC defaults where SPEC gives them)."""

    fov_deg: float = 100.0
    person_range: float = 15.0
    person_sigma: float = 0.1
    intersection_range: float = 8.0
    intersection_sigma: float = 0.5
    bearing_sigma_deg: float = 5.0
    miss: float = 0.1
    place_range: float = 10.0
    place_sigma: float = 0.2
    occluder_min_top: float = 1.0  # prisms whose top is above ground + this hide people
    bearing_probe_radius: float = 8.0  # the first of the widening probe circles
    bearing_probe_count: int = 72
    near_junction: float = 3.0  # this close to its square, a junction is seen outside the FOV


def _carriageway_runs(
    ground: Ground, xy: tuple[float, float], radius: float, n: int
) -> list[tuple[float, float]] | None:
    """(world-frame bearing of its centre, angular span) of each run of carriageway on a
    circle of ``radius`` round a junction; None when the whole circle is carriageway."""
    a = (np.arange(n) + 0.5) * (2.0 * math.pi / n)
    pts = np.stack([xy[0] + radius * np.cos(a), xy[1] + radius * np.sin(a)], axis=1)
    on = ground.is_carriageway(pts)
    if on.all():
        return None
    start = int(np.argmin(on))  # a sample off the carriageway
    on = np.roll(on, -start)
    a = np.roll(a, -start)
    out = []
    i = 0
    while i < n:
        if not on[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and on[j + 1]:
            j += 1
        ang = np.unwrap(a[i : j + 1])
        out.append((float(wrap_angle(ang.mean())), (j - i + 1) * 2.0 * math.pi / n))
        i = j + 1
    return out


PROBE_RADII = (1.0, 1.5, 2.0, 3.0)
"""Probe circle radii, as multiples of ``bearing_probe_radius``, tried until one leaves the
junction: not all carriageway (a wide junction swallows the first), and no run of carriageway
on it as wide as :data:`MAX_RUN_DEG` (the circle still inside the junction's square there)."""

MAX_RUN_DEG = 150.0
"""A run of carriageway this wide (degrees of the probe circle) is two streets or more,
joined inside the junction: one street of width w spans 2·asin(w / 2r), 105° for a 12.7 m
street on the 8 m circle. Without this test a junction at a generated city's edge (two or
three 11-13 m streets, the outer sidewalk on the fourth side) was probed at 8 m, inside its
square's corners, and came out with one bearing and no square: the detector then counted
its range from the centre, 10.5 m from the corner the robot stood at, and never saw it
(generated city 11: 4 of 16 junctions; cities 11-20: 14 of 160)."""


def junction_bearings(
    ground: Ground, xy: tuple[float, float], radius: float, n: int
) -> tuple[tuple[float, ...], float]:
    """(bearings, probe radius used): the world-frame bearings of the carriageways leaving a
    junction, the centres of the runs of carriageway (:func:`_carriageway_runs`) on the first
    probe circle round it that leaves it (:data:`PROBE_RADII`); when none does, on the first
    that is not all carriageway."""
    fallback: tuple[tuple[float, ...], float] | None = None
    for k in PROBE_RADII:
        runs = _carriageway_runs(ground, xy, k * radius, n)
        if runs is None:
            continue
        found = (tuple(b for b, _ in runs), k * radius)
        if all(span < math.radians(MAX_RUN_DEG) for _, span in runs):
            return found
        fallback = fallback or found
    return fallback or ((), radius)


def _strip(ground: Ground, xy: np.ndarray, bearing: float, r: float, step: float = 0.05):
    """(point on its centre line, unit direction, width) of the carriageway leaving along
    ``bearing``, measured across it at 1.5 ``r`` from the junction; None if not found."""
    u = np.array([math.cos(bearing), math.sin(bearing)])
    n = np.array([-u[1], u[0]])
    c = np.asarray(xy, dtype=float) + u * 1.5 * r  # past the probe circle: off the square
    s = np.arange(-4.0 * r, 4.0 * r + step, step)
    on = ground.is_carriageway(c + s[:, None] * n)
    mid = int(np.argmin(np.abs(s)))
    if not on[mid]:
        return None
    lo = mid
    while lo > 0 and on[lo - 1]:
        lo -= 1
    hi = mid
    while hi + 1 < s.size and on[hi + 1]:
        hi += 1
    s0, s1 = s[lo] - step / 2, s[hi] + step / 2
    return c + n * (s0 + s1) / 2, u, float(s1 - s0)


def junction_squares(
    ground: Ground, xy: tuple[float, float], bearings: tuple[float, ...], r: float
) -> list[np.ndarray]:
    """The junction's carriageway square: for each pair of non-parallel carriageways that
    leave it, the parallelogram where their strips overlap ((4, 2) corners each). Empty
    when fewer than two non-parallel carriageways leave (a dead end, a bend-free road)."""
    strips = [s for s in (_strip(ground, np.asarray(xy), b, r) for b in bearings) if s]
    out = []
    for (ci, ui, wi), (cj, uj, wj) in itertools.combinations(strips, 2):
        sin = float(ui[0] * uj[1] - ui[1] * uj[0])
        if abs(sin) < 0.5:  # parallel (or within 30 degrees of it)
            continue
        # where the centre lines cross: ci + a ui = cj + b uj
        a = float(((cj - ci)[0] * uj[1] - (cj - ci)[1] * uj[0]) / sin)
        c = ci + a * ui
        ea, eb = ui * (wj / 2 / abs(sin)), uj * (wi / 2 / abs(sin))
        out.append(np.array([c - ea - eb, c + ea - eb, c + ea + eb, c - ea + eb]))
    return out


def to_robot(pose: tuple[float, float, float], xy: np.ndarray) -> np.ndarray:
    """World (N, 2) points into the robot frame."""
    x, y, th = pose
    c, s = math.cos(th), math.sin(th)
    d = np.asarray(xy, dtype=float) - np.array([x, y])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


class Vision:
    """The camera-based detectors (see the module docstring)."""

    def __init__(
        self,
        params: VisionParams,
        ground: Ground,
        scene: LaserScene,
        intersections: dict[str, tuple[float, float]],
        goal: tuple[str, tuple[float, float]],
        rng: np.random.Generator,
    ) -> None:
        self.p = params
        self.rng = rng
        # one stream per detector, so that one detector's draws (which depend on the junction
        # geometry, the field of view, ...) never shift another's noise
        self._person_rng, self._place_rng = rng.spawn(2)
        self.scene = scene
        self.goal = goal
        self.junctions = np.array(list(intersections.values()), dtype=float).reshape(-1, 2)
        probed = [
            junction_bearings(
                ground, tuple(xy), params.bearing_probe_radius, params.bearing_probe_count
            )
            for xy in self.junctions
        ]
        self.bearings = [b for b, _ in probed]
        self.squares = [
            junction_squares(ground, tuple(xy), b, r)
            for xy, (b, r) in zip(self.junctions, probed, strict=True)
        ]
        self._in_range = np.zeros(len(self.junctions), dtype=bool)
        self._missed = np.zeros(len(self.junctions), dtype=bool)

    def _in_fov(
        self, pose: tuple[float, float, float], head_pan: float, local: np.ndarray
    ) -> np.ndarray:
        bearing = np.arctan2(local[:, 1], local[:, 0])
        return np.abs(wrap_angle(bearing - head_pan)) <= math.radians(self.p.fov_deg) / 2.0

    def intersection(
        self, stamp: float, pose: tuple[float, float, float], head_pan: float
    ) -> IntersectionDetection | None:
        """The nearest visible junction within range, or None (one miss draw per pass)."""
        if self.junctions.shape[0] == 0:
            return None
        d = self.square_distances(pose[:2])
        inr = d <= self.p.intersection_range
        entering = inr & ~self._in_range
        for i in np.nonzero(entering)[0]:
            self._missed[i] = self.rng.random() < self.p.miss
        self._in_range = inr
        local = to_robot(pose, self.junctions)
        near = d < self.p.near_junction
        ok = inr & ~self._missed & (self._in_fov(pose, head_pan, local) | near)
        if not ok.any():
            return None
        i = int(np.argmin(np.where(ok, d, np.inf)))
        pos = local[i] + self.rng.standard_normal(2) * self.p.intersection_sigma
        sig = math.radians(self.p.bearing_sigma_deg)
        b = np.array(self.bearings[i], dtype=float)
        noisy = (
            wrap_angle(b - pose[2] + self.rng.standard_normal(b.shape[0]) * sig) if b.size else b
        )
        return IntersectionDetection(
            stamp, (float(pos[0]), float(pos[1])), tuple(float(v) for v in noisy)
        )

    def square_distances(self, xy) -> np.ndarray:
        """(J,) distance from a point to each junction's carriageway square (0 on it; to the
        centre point for a junction without a square)."""
        p = np.array([[float(xy[0]), float(xy[1])]])
        d = np.hypot(self.junctions[:, 0] - p[0, 0], self.junctions[:, 1] - p[0, 1])
        for i, squares in enumerate(self.squares):
            if squares:
                d[i] = min(float(polygon_distance(q, p)[0]) for q in squares)
        return d

    def _occluded(
        self, pose: tuple[float, float, float], targets: np.ndarray, ground_z: float
    ) -> np.ndarray:
        sc = self.scene
        o = np.array(pose[:2])
        idx = sc.segments_near(o, self.p.person_range)
        if idx.size:
            idx = idx[sc.seg_top[idx] > ground_z + self.p.occluder_min_top]
        if not idx.size or not targets.shape[0]:
            return np.zeros(targets.shape[0], dtype=bool)
        dirs = targets - o
        t = ray_segments(o, dirs, sc.seg_a[idx], sc.seg_b[idx]).min(axis=1)
        return t < 0.97

    def persons(
        self,
        stamp: float,
        pose: tuple[float, float, float],
        head_pan: float,
        peds: np.ndarray,
        ground_z: float,
    ) -> PersonDetections:
        """Noisy robot-frame positions of the pedestrians the camera sees (possibly none)."""
        fov = math.radians(self.p.fov_deg)
        if peds.shape[0] == 0:
            return PersonDetections(stamp, np.zeros((0, 2)), head_pan, fov)
        local = to_robot(pose, peds[:, :2])
        d = np.hypot(local[:, 0], local[:, 1])
        ok = (d <= self.p.person_range) & self._in_fov(pose, head_pan, local)
        if ok.any():
            ok[ok] = ~self._occluded(pose, peds[ok, :2], ground_z)
        noise = self._person_rng.standard_normal((peds.shape[0], 2)) * self.p.person_sigma
        return PersonDetections(stamp, (local + noise)[ok], head_pan, fov)

    def place(self, stamp: float, pose: tuple[float, float, float]) -> PlaceRecognition | None:
        """The goal's name and noisy robot-frame position when within range."""
        name, xy = self.goal
        local = to_robot(pose, np.array([xy]))[0]
        if math.hypot(*local) > self.p.place_range:
            return None
        local = local + self._place_rng.standard_normal(2) * self.p.place_sigma
        return PlaceRecognition(stamp, name, (float(local[0]), float(local[1])))
