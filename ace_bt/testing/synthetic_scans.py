"""Synthetic LMS400-like scans over a small analytic scene, for tests and benchmarks.

What it is: a height field composed of axis-aligned rectangles (flat areas and linear
ramps; a later area overrides an earlier one, as in the world format), box prisms with
[bottom, top], a downward-tilted line scanner ray-cast against them (range noise, optional
shaking of the pitch), and per-point ground-truth labels ("level", "ramp", "lower", "upper",
"face", "face_edge", "obstacle"). What it is not: the simulator (:mod:`ace_bt.sim`); no
plugin may use it at run time — labels are truth, for scoring only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ace_bt.geometry import Pose2D, Pose3D
from ace_bt.messages import PointCloud
from ace_bt.runner.trav_truth import LABELS, STEP  # one definition for both label makers


@dataclass(frozen=True)
class Area:
    """An axis-aligned rectangle of ground: flat (h0 == h1) or a ramp along ``axis``."""

    kind: str
    box: tuple[float, float, float, float]  # xmin, ymin, xmax, ymax
    h0: float
    h1: float | None = None
    axis: str = "x"  # ramp: h0 at the low end of this axis, h1 at the high end


@dataclass(frozen=True)
class Prism:
    """An axis-aligned box obstacle with its z range."""

    box: tuple[float, float, float, float]
    bottom: float
    top: float


@dataclass(frozen=True)
class Scene:
    """Ground areas (later ones override earlier ones) and prisms."""

    areas: tuple[Area, ...]
    prisms: tuple[Prism, ...] = ()

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height at (x, y)."""
        h = np.zeros(np.broadcast(x, y).shape)
        for a in self.areas:
            x0, y0, x1, y1 = a.box
            inside = (x >= x0) & (x < x1) & (y >= y0) & (y < y1)
            if a.h1 is None or a.h1 == a.h0:
                h = np.where(inside, a.h0, h)
            else:
                u = (x - x0) / (x1 - x0) if a.axis == "x" else (y - y0) / (y1 - y0)
                h = np.where(inside, a.h0 + np.clip(u, 0, 1) * (a.h1 - a.h0), h)
        return h

    def kind(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Index into ``areas`` of the area that defines the ground at (x, y) (-1: none)."""
        k = np.full(np.broadcast(x, y).shape, -1)
        for i, a in enumerate(self.areas):
            x0, y0, x1, y1 = a.box
            k = np.where((x >= x0) & (x < x1) & (y >= y0) & (y < y1), i, k)
        return k

    def in_prism(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """True inside any prism."""
        out = np.zeros(np.broadcast(x, y, z).shape, dtype=bool)
        for p in self.prisms:
            x0, y0, x1, y1 = p.box
            out |= (x >= x0) & (x < x1) & (y >= y0) & (y < y1) & (z > p.bottom) & (z < p.top)
        return out

    def solid(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """True below the ground or inside a prism."""
        return (z < self.height(x, y)) | self.in_prism(x, y, z)


@dataclass(frozen=True)
class Scanner:
    """A tilted line scanner: beams over ``fov`` in the sensor's x-y plane.

    Defaults: 250 beams over 70 degrees, mounted 1.0 m above the ground and pitched so that
    the middle beam meets flat ground 2.5 m ahead of the sensor; sigma 5 mm in range; shaking
    1 degree at 1 Hz plus 0.05 degree per scan (SPEC) when ``shake``.
    """

    n_beams: int = 250
    fov: float = math.radians(70.0)
    mount: Pose3D = field(
        default_factory=lambda: Pose3D(0.3, 0.0, 1.0, 0.0, math.atan2(1.0, 2.5), 0.0)
    )
    range_max: float = 5.0
    sigma: float = 0.005
    shake: bool = False
    shake_amp: float = math.radians(1.0)
    shake_hz: float = 1.0
    shake_sigma: float = math.radians(0.05)
    march_step: float = 0.02

    def directions(self) -> np.ndarray:
        """(n, 3) unit beam directions in the sensor frame."""
        phi = np.linspace(-self.fov / 2, self.fov / 2, self.n_beams)
        return np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=1)

    def scan(
        self, scene: Scene, pose: Pose2D, stamp: float, rng: np.random.Generator
    ) -> tuple[PointCloud, np.ndarray]:
        """One cloud from the true pose; returns (cloud, labels) with labels per beam."""
        pitch = self.mount.pitch
        if self.shake:
            pitch += self.shake_amp * math.sin(2 * math.pi * self.shake_hz * stamp)
            pitch += rng.normal(0.0, self.shake_sigma)
        true_mount = self.mount._replace(pitch=pitch)
        dirs_s = self.directions()
        ground = float(scene.height(np.array(pose.x), np.array(pose.y)))
        origin_r = np.array([self.mount.x, self.mount.y, self.mount.z])
        dirs_r = dirs_s @ true_mount.rotation().T
        origin = pose.transform_points(origin_r[None, :])[0] + np.array([0.0, 0.0, ground])
        dirs = pose.transform_points(dirs_r) - np.array([pose.x, pose.y, 0.0])
        rng_m = self._cast(scene, origin, dirs)
        hit = np.isfinite(rng_m)
        noisy = rng_m + rng.normal(0.0, self.sigma, rng_m.shape)
        pts_s = np.where(hit[:, None], noisy[:, None] * dirs_s, np.nan)
        labels = self._labels(scene, origin, dirs, rng_m, ground)
        return PointCloud(stamp, pts_s, self.mount), labels

    def _cast(self, scene: Scene, origin: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        t = np.arange(0.3, self.range_max, self.march_step)
        p = origin[None, None, :] + t[None, :, None] * dirs[:, None, :]
        solid = scene.solid(p[..., 0], p[..., 1], p[..., 2])
        first = np.argmax(solid, axis=1)
        found = solid[np.arange(len(dirs)), first] & (first > 0)
        lo = t[np.maximum(first - 1, 0)]
        hi = t[first]
        for _ in range(12):  # bisection on the free/solid boundary
            mid = 0.5 * (lo + hi)
            q = origin[None, :] + mid[:, None] * dirs
            s = scene.solid(q[:, 0], q[:, 1], q[:, 2])
            hi = np.where(s, mid, hi)
            lo = np.where(s, lo, mid)
        return np.where(found, hi, np.inf)

    def _labels(
        self, scene: Scene, origin: np.ndarray, dirs: np.ndarray, r: np.ndarray, ground: float
    ) -> np.ndarray:
        out = np.full(len(r), "none", dtype=object)
        ok = np.isfinite(r)
        q = origin[None, :] + np.where(ok, r, 0.0)[:, None] * dirs
        x, y, z = q[:, 0], q[:, 1], q[:, 2]
        h = scene.height(x, y)
        horiz = dirs[:, :2] / np.maximum(np.linalg.norm(dirs[:, :2], axis=1, keepdims=True), 1e-9)
        h_ahead = scene.height(x + 0.01 * horiz[:, 0], y + 0.01 * horiz[:, 1])
        h_back = scene.height(x - 0.01 * horiz[:, 0], y - 0.01 * horiz[:, 1])
        obstacle = scene.in_prism(x, y, z + 0.002) | scene.in_prism(
            x + 0.01 * horiz[:, 0], y + 0.01 * horiz[:, 1], z
        )
        face = (np.maximum(h, h_ahead) - z > 0.005) & ~obstacle
        edge = face & ((z - np.minimum(h_back, h) < STEP) | (np.maximum(h, h_ahead) - z < STEP))
        area = scene.kind(x, y)
        kinds = np.array([a.kind for a in scene.areas] + ["none"], dtype=object)
        ramp = kinds[area] == "ramp"
        level = np.abs(h - ground) < STEP
        out[ok & level] = "level"
        out[ok & ~level & (h < ground)] = "lower"
        out[ok & ~level & (h > ground)] = "upper"
        out[ok & ramp] = "ramp"
        out[ok & face] = "face"
        out[ok & edge] = "face_edge"
        out[ok & obstacle] = "obstacle"
        return out


def drive(
    scene: Scene,
    start: Pose2D,
    distance: float,
    scanner: Scanner,
    rng: np.random.Generator,
    speed: float = 1.0,
    rate_hz: float = 20.0,
) -> list[tuple[Pose2D, PointCloud, np.ndarray]]:
    """Scans along a straight drive: (true pose, cloud, labels) per scan."""
    out = []
    n = int(distance / speed * rate_hz) + 1
    for i in range(n):
        s = speed * i / rate_hz
        pose = Pose2D(
            start.x + s * math.cos(start.theta), start.y + s * math.sin(start.theta), start.theta
        )
        cloud, labels = scanner.scan(scene, pose, i / rate_hz, rng)
        out.append((pose, cloud, labels))
    return out


# ------------------------------------------------------------------------- scenes --


def sidewalk_scene() -> Scene:
    """The robot on a sidewalk (+0.12) along +x at y = 0, street (0) for y < -1.0.

    A lowered curb (ramp down towards -y) at x in [6, 8], a bench seat on the sidewalk at
    x in [12, 13.5], and a parked car body on the street at x in [15, 19].
    """
    return Scene(
        areas=(
            Area("street", (-50, -50, 50, 50), 0.0),
            Area("sidewalk", (-50, -1.0, 50, 3.0), 0.12),
            Area("ramp", (6.0, -1.0, 8.0, 0.2), 0.0, 0.12, axis="y"),
        ),
        prisms=(
            Prism((12.0, 0.8, 13.5, 1.3), 0.45, 0.9),
            Prism((15.0, -2.8, 19.0, -1.2), 0.3, 1.5),
        ),
    )


def crossing_scene() -> Scene:
    """The robot on the street (0) driving +x towards a ramp up to the sidewalk (+0.12).

    The curb line is x = 4; the ramp (x in [4, 5.5], |y| < 1) rises along +x; beside it the
    curb faces the robot head-on.
    """
    return Scene(
        areas=(
            Area("street", (-50, -50, 50, 50), 0.0),
            Area("sidewalk", (4.0, -50, 50, 50), 0.12),
            Area("ramp", (4.0, -1.0, 5.5, 1.0), 0.0, 0.12, axis="x"),
        ),
    )


def drop_scene() -> Scene:
    """The robot on a sidewalk (+0.12) driving +x towards a curb down to the street (0) at
    x = 4, all across the scan line (a corner where the sidewalk ends at a carriageway)."""
    return Scene(
        areas=(
            Area("street", (-50, -50, 50, 50), 0.0),
            Area("sidewalk", (-50, -50, 4.0, 50), 0.12),
        ),
    )


def traversable_share(labels: list[np.ndarray], traversable: list[np.ndarray]) -> dict:
    """Per label: (share of points classified traversable, number of points)."""
    lab = np.concatenate(labels)
    trav = np.concatenate(traversable)
    return {
        str(k): (float(trav[lab == k].mean()), int((lab == k).sum()))
        for k in LABELS
        if (lab == k).any()
    }
