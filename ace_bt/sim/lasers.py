"""The two laser scanners: the horizontal LMS200 and the tilted, downward-looking LMS400.

What it is: :class:`LaserScene` (the prisms as numpy segment/circle arrays, built once) and
the two sensors, vectorised numpy ray casters. The LMS200 sees a prism only where its bottom
< plane < top (plane = ground under the robot + 0.12 m) and pedestrians' legs; never the
ground, a curb, a car body above the plane or a bench seat. The LMS400 casts 3-D rays against
the composed height field (so it sees curbs and ramps) and the prisms' side and top faces (car
bodies, bench seats) and pedestrians. The robot stays level on ramps (the slope does not tilt
its sensors). What it is not: physics; and no sensor reports anything but ranges in its own
frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ace_bt.geometry import Pose2D, Pose3D
from ace_bt.messages import LaserScan, PointCloud
from ace_bt.sim.geom import contains, ray_circles, ray_segments
from ace_bt.sim.ground import Ground, window_lookup
from ace_bt.sim.spec import Prism

PEDESTRIAN_HEIGHT = 1.7
LEG_RADIUS = 0.07
LEG_OFFSET = 0.11
LMS200_MOUNT = Pose2D(0.25, 0.0, 0.0)
LMS400_MOUNT = Pose3D(0.3, 0.0, 1.0, 0.0, math.atan2(1.0, 2.5), 0.0)
"""1.0 m up, 0.3 m ahead, pitched down so the centre beam meets flat ground 2.8 m ahead."""


@dataclass(frozen=True)
class Lms200Params:
    """The horizontal scanner (SPEC defaults)."""

    beams: int = 181
    fov_deg: float = 180.0
    range_max: float = 30.0
    sigma: float = 0.01
    dropout: float = 0.01
    height: float = 0.12
    mount: Pose2D = LMS200_MOUNT


@dataclass(frozen=True)
class Lms400Params:
    """The tilted scanner: 70° fan, 211 beams, centre beam on the ground ~2.8 m ahead."""

    beams: int = 211
    fov_deg: float = 70.0
    range_max: float = 4.0
    sigma: float = 0.005
    mount: Pose3D = LMS400_MOUNT
    shake_amp_deg: float = 1.0
    shake_hz: float = 1.0
    shake_sigma_deg: float = 0.05
    march_samples: int = 16


class LaserScene:
    """The prisms (and the ground) as the ray casters need them."""

    def __init__(self, ground: Ground, obstacles: tuple[Prism, ...]) -> None:
        self.ground = ground
        self.prisms = obstacles
        sa, sb, sbot, stop, sidx = [], [], [], [], []
        cc, cr, cbot, ctop, cidx = [], [], [], [], []
        for i, ob in enumerate(obstacles):
            if ob.circle is not None:
                cc.append(ob.circle[:2])
                cr.append(ob.circle[2])
                cbot.append(ob.bottom)
                ctop.append(ob.top)
                cidx.append(i)
                continue
            p = ob.polygon
            for a, b in zip(p, np.roll(p, -1, axis=0), strict=True):
                sa.append(a)
                sb.append(b)
                sbot.append(ob.bottom)
                stop.append(ob.top)
                sidx.append(i)
        self.seg_a = np.array(sa, dtype=float).reshape(-1, 2)
        self.seg_b = np.array(sb, dtype=float).reshape(-1, 2)
        self.seg_mid = (self.seg_a + self.seg_b) / 2.0
        self.seg_half = np.linalg.norm(self.seg_b - self.seg_a, axis=1) / 2.0
        self.seg_bottom = np.array(sbot)
        self.seg_top = np.array(stop)
        self.seg_prism = np.array(sidx, dtype=np.int64)
        self.circ_c = np.array(cc, dtype=float).reshape(-1, 2)
        self.circ_r = np.array(cr, dtype=float)
        self.circ_bottom = np.array(cbot)
        self.circ_top = np.array(ctop)
        self.circ_prism = np.array(cidx, dtype=np.int64)
        self.prism_centre = np.array([ob.polygon.mean(axis=0) for ob in obstacles]).reshape(-1, 2)
        self.prism_rad = np.array(
            [np.linalg.norm(ob.polygon - ob.polygon.mean(axis=0), axis=1).max() for ob in obstacles]
        )

    def segments_near(self, xy: np.ndarray, r: float) -> np.ndarray:
        """Indices of prism edges within r of xy."""
        d = np.linalg.norm(self.seg_mid - xy, axis=1) - self.seg_half
        return np.nonzero(d < r)[0]

    def circles_near(self, xy: np.ndarray, r: float) -> np.ndarray:
        """Indices of circular prisms within r of xy."""
        d = np.linalg.norm(self.circ_c - xy, axis=1) - self.circ_r
        return np.nonzero(d < r)[0]


def leg_circles(peds: np.ndarray) -> np.ndarray:
    """(2P, 2) leg centres for pedestrians given as (P, 3) rows (x, y, heading)."""
    if peds.shape[0] == 0:
        return np.zeros((0, 2))
    ox = -np.sin(peds[:, 2]) * LEG_OFFSET
    oy = np.cos(peds[:, 2]) * LEG_OFFSET
    left = np.stack([peds[:, 0] + ox, peds[:, 1] + oy], axis=1)
    right = np.stack([peds[:, 0] - ox, peds[:, 1] - oy], axis=1)
    return np.concatenate([left, right])


class Lms200:
    """The horizontal laser: ranges in its own frame (see the module docstring)."""

    def __init__(self, params: Lms200Params, scene: LaserScene, rng: np.random.Generator) -> None:
        self.p = params
        self.scene = scene
        self.rng = rng
        inc = math.radians(params.fov_deg) / (params.beams - 1)
        self.angle_min = -math.radians(params.fov_deg) / 2.0
        self.inc = inc
        self.angles = self.angle_min + inc * np.arange(params.beams)

    def true_ranges(
        self, pose: tuple[float, float, float], ground_z: float, peds: np.ndarray
    ) -> np.ndarray:
        """Noise-free ranges (inf for no return) from the robot pose (world frame)."""
        x, y, th = pose
        m = self.p.mount
        c, s = math.cos(th), math.sin(th)
        o = np.array([x + c * m.x - s * m.y, y + s * m.x + c * m.y])
        a = self.angles + th + m.theta
        dirs = np.stack([np.cos(a), np.sin(a)], axis=1)
        plane = ground_z + self.p.height
        sc = self.scene
        t = np.full(self.p.beams, np.inf)
        idx = sc.segments_near(o, self.p.range_max)
        if idx.size:
            idx = idx[(sc.seg_bottom[idx] < plane) & (sc.seg_top[idx] > plane)]
        if idx.size:
            t = np.minimum(t, ray_segments(o, dirs, sc.seg_a[idx], sc.seg_b[idx]).min(axis=1))
        ci = sc.circles_near(o, self.p.range_max)
        if ci.size:
            ci = ci[(sc.circ_bottom[ci] < plane) & (sc.circ_top[ci] > plane)]
        if ci.size:
            t = np.minimum(t, ray_circles(o, dirs, sc.circ_c[ci], sc.circ_r[ci]).min(axis=1))
        if peds.shape[0]:
            legs = leg_circles(peds)
            near = np.linalg.norm(legs - o, axis=1) < self.p.range_max + 1.0
            if near.any():
                t = np.minimum(
                    t,
                    ray_circles(o, dirs, legs[near], np.full(int(near.sum()), LEG_RADIUS)).min(
                        axis=1
                    ),
                )
        return t

    def scan(
        self, stamp: float, pose: tuple[float, float, float], ground_z: float, peds: np.ndarray
    ) -> LaserScan:
        """One noisy scan (σ on every return, a fraction of beams dropped to range_max)."""
        t = self.true_ranges(pose, ground_z, peds)
        noise = self.rng.standard_normal(self.p.beams) * self.p.sigma
        drop = self.rng.random(self.p.beams) < self.p.dropout
        r = np.where(np.isfinite(t), t + noise, self.p.range_max)
        r = np.clip(r, 0.0, self.p.range_max)
        r[drop] = self.p.range_max
        return LaserScan(
            stamp, self.angle_min, self.inc, r, self.p.range_max, self.p.mount, self.p.height
        )


class Lms400:
    """The downward-looking laser: 3-D points in the sensor frame, NaN rows for no return."""

    def __init__(
        self,
        params: Lms400Params,
        scene: LaserScene,
        rng: np.random.Generator,
        shaking: bool = False,
    ) -> None:
        self.p = params
        self.scene = scene
        self.rng = rng
        self.shaking = shaking
        half = math.radians(params.fov_deg) / 2.0
        self.angles = np.linspace(-half, half, params.beams)
        self.local = np.stack(
            [np.cos(self.angles), np.sin(self.angles), np.zeros(params.beams)], axis=1
        )

    def _pitch(self, stamp: float) -> float:
        p = self.p.mount.pitch
        if self.shaking:
            p += math.radians(self.p.shake_amp_deg) * math.sin(
                2.0 * math.pi * self.p.shake_hz * stamp
            )
            p += math.radians(self.p.shake_sigma_deg) * float(self.rng.standard_normal())
        return p

    def true_ranges(
        self, stamp: float, pose: tuple[float, float, float], ground_z: float, peds: np.ndarray
    ) -> np.ndarray:
        """Noise-free ranges along the beams (inf for no return within range)."""
        x, y, th = pose
        m = self.p.mount
        mount = Pose3D(m.x, m.y, m.z, m.roll, self._pitch(stamp), m.yaw)
        c, s = math.cos(th), math.sin(th)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        rot = rz @ mount.rotation()
        o = np.array([x, y, ground_z]) + rz @ np.array([m.x, m.y, m.z])
        d = self.local @ rot.T  # (B, 3) unit
        rmax = self.p.range_max
        t = self._ground(o, d, x, y)
        t = np.minimum(t, self._prisms(o, d))
        if peds.shape[0]:
            t = np.minimum(t, self._pedestrians(o, d, peds, ground_z))
        t[t > rmax] = np.inf
        return t

    def _ground(self, o: np.ndarray, d: np.ndarray, x: float, y: float) -> np.ndarray:
        """Range to the height field along each beam: a fixed-point iteration from the highest
        surface nearby (exact on flat ground and ramps), and a march with interpolation for
        the beams where it does not settle (a curb face)."""
        g = self.scene.ground
        hmin, hmax = g.height_range_near(x, y, self.p.range_max + 1.0)
        dz = np.minimum(d[:, 2], -1e-6)
        t = (o[2] - hmax) / -dz
        if hmax - hmin < 1e-9:
            return t
        tmax = self.p.range_max + 0.5
        t = np.minimum(t, tmax)
        w = g.window(o[0], o[1], tmax + 0.1)
        for _ in range(3):
            p = o[None, :2] + t[:, None] * d[:, :2]
            t = np.minimum((o[2] - window_lookup(w, p)) / -dz, tmax)
        p = o[None, :2] + t[:, None] * d[:, :2]
        f = o[2] + t * dz - window_lookup(w, p)
        bad = np.abs(f) > 0.002
        if bad.any():
            t[bad] = self._march(o, d[bad], dz[bad], hmin, hmax)
        return t

    def _march(
        self, o: np.ndarray, d: np.ndarray, dz: np.ndarray, hmin: float, hmax: float
    ) -> np.ndarray:
        g = self.scene.ground
        t0 = (o[2] - hmax) / -dz - 0.01
        t1 = np.minimum((o[2] - hmin) / -dz + 0.01, self.p.range_max + 0.5)
        frac = np.linspace(0.0, 1.0, self.p.march_samples)
        ts = t0[:, None] + (t1 - t0)[:, None] * frac[None, :]  # (B, K)
        pts = o[None, None, :] + ts[..., None] * d[:, None, :]
        h = g.lookup(pts[..., :2].reshape(-1, 2)).reshape(ts.shape)
        f = pts[..., 2] - h
        below = f <= 0.0
        first = np.argmax(below, axis=1)
        out = np.full(d.shape[0], np.inf)
        rows = np.nonzero(below.any(axis=1))[0]
        j = first[rows]
        jm = np.maximum(j - 1, 0)
        fa, fb = f[rows, jm], f[rows, j]
        ta, tb = ts[rows, jm], ts[rows, j]
        w = np.where(fa - fb > 1e-12, fa / np.maximum(fa - fb, 1e-12), 0.0)
        out[rows] = ta + w * (tb - ta)
        return out

    def _prisms(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        sc = self.scene
        r = self.p.range_max
        t = np.full(d.shape[0], np.inf)
        oxy, dxy = o[:2], d[:, :2]
        idx = sc.segments_near(oxy, r)
        if idx.size:
            ts = ray_segments(oxy, dxy, sc.seg_a[idx], sc.seg_b[idx])
            z = o[2] + ts * d[:, 2:3]
            ok = (z >= sc.seg_bottom[idx][None]) & (z <= sc.seg_top[idx][None])
            t = np.minimum(t, np.where(ok, ts, np.inf).min(axis=1))
        ci = sc.circles_near(oxy, r)
        if ci.size:
            n = np.maximum(np.linalg.norm(dxy, axis=1, keepdims=True), 1e-9)
            ts = ray_circles(oxy, dxy / n, sc.circ_c[ci], sc.circ_r[ci]) / n
            z = o[2] + ts * d[:, 2:3]
            ok = (z >= sc.circ_bottom[ci][None]) & (z <= sc.circ_top[ci][None])
            t = np.minimum(t, np.where(ok, ts, np.inf).min(axis=1))
        # top faces of the prisms nearby that lie below the sensor
        near = np.nonzero(np.linalg.norm(sc.prism_centre - oxy, axis=1) - sc.prism_rad < r)[0]
        for i in near:
            ob = sc.prisms[i]
            if ob.top >= o[2]:
                continue
            tt = (o[2] - ob.top) / np.maximum(-d[:, 2], 1e-9)
            cand = tt < t
            if not cand.any():
                continue
            p = oxy[None] + tt[cand, None] * dxy[cand]
            if ob.circle is not None:
                ins = np.hypot(p[:, 0] - ob.circle[0], p[:, 1] - ob.circle[1]) <= ob.circle[2]
            else:
                ins = contains(ob.polygon, p)
            ci2 = np.nonzero(cand)[0][ins]
            t[ci2] = tt[ci2]
        return t

    def _pedestrians(
        self, o: np.ndarray, d: np.ndarray, peds: np.ndarray, ground_z: float
    ) -> np.ndarray:
        oxy, dxy = o[:2], d[:, :2]
        near = np.linalg.norm(peds[:, :2] - oxy, axis=1) < self.p.range_max + 1.0
        if not near.any():
            return np.full(d.shape[0], np.inf)
        n = np.maximum(np.linalg.norm(dxy, axis=1, keepdims=True), 1e-9)
        c = peds[near, :2]
        ts = ray_circles(oxy, dxy / n, c, np.full(c.shape[0], 0.25)) / n
        z = o[2] + ts * d[:, 2:3]
        ok = (z >= ground_z - 0.2) & (z <= ground_z + PEDESTRIAN_HEIGHT)
        return np.where(ok, ts, np.inf).min(axis=1)

    def scan(
        self, stamp: float, pose: tuple[float, float, float], ground_z: float, peds: np.ndarray
    ) -> PointCloud:
        """One noisy scan: (beams, 3) points in the sensor frame; NaN where no return."""
        t = self.true_ranges(stamp, pose, ground_z, peds)
        r = t + self.rng.standard_normal(t.shape[0]) * self.p.sigma
        pts = self.local * r[:, None]
        pts[~np.isfinite(t)] = np.nan
        return PointCloud(stamp, pts, self.p.mount)
