"""The carriageway from the robot's own perception: ground a curb step below the sidewalk.

What it is: :class:`CarriagewayLayer`, fed every :class:`~ace_bt.messages.TraversabilityEstimate`
(the traversability stage's map-frame LMS400 points, z relative to the plane the robot drove
on) with the SLAM pose, giving a :class:`~ace_bt.messages.CarriagewayMap` — a layer of its
own that the navigator keeps out of unless the goal allows it (SPEC "The mission tree").
What it is not: a stage plugin (every traversability plugin's output feeds it alike), a
change to g^t or g^f (the carriageway is not an obstacle: the robot may cross it when led),
or a reader of the world (it never sees the world's areas: the information wall).

The rule, in four parts:

1. **Elevation map.** Each point's height is put on one reference, "level 0" = the plane the
   robot started on: h = z + drive level. Each cell keeps the count, sum and sum of squares of
   its heights, with bounded evidence (the oldest counts scaled down past ``max_hits``, as g^t
   does, so that a passing person's legs are forgotten). A cell is *ground* with at least
   ``min_hits`` heights spread by at most ``ground_std``: a curb face, the edge of a curb
   (half sidewalk, half street) and the foot of a pole or a person spread more.
2. **Drive level.** The robot is level (2.5-D) and the LMS400 sees the ground ~2.8 m ahead,
   so by the time the robot stands somewhere it has seen the ground under it: the drive level
   is the median height of the ground cells within ``footprint_m`` of the pose, adopted when
   it differs from the current level by more than ``level_tol`` (a dead band: on level ground
   the level does not random-walk with the range noise; down a ramp it follows in ~5 mm
   steps), by at most ``max_level_step`` per update.
3. **Sidewalk level.** The level the robot drives on when it stands on level ground (its
   footprint's heights within ``slope_dz``) that is not a curb step below the sidewalk level
   so far — at the start, the start level. A robot starting on the street takes the street
   for its "sidewalk" until it has climbed a ramp; then the layer is recomputed whole.
4. **Carriageway.** A ground cell whose height lies ``step_min``..``step_max`` below the
   sidewalk level (a curb step: the curb is 0.12 m in generated cities) and which is level:
   no ground cell within ``slope_radius`` differs from it by more than ``slope_dz`` while
   less than ``step_min`` (a gradual change is a slope — a ramp; a larger one is a step, the
   curb, which does not make the cell beside it a ramp), and at least ``min_level_neighbours``
   ground cells there agree with it within ``slope_dz``. So ramps, the traversable slopes
   joining the levels, stay out of it, down to their foot (their lower half lies in the
   height band; their slope, 0.1 on a 1.2 m ramp, gives 0.04 over ``slope_radius``; slopes
   under ``slope_dz / slope_radius`` = 5% count as level). ``slope_dz`` stays above the
   drive level's dead band plus its lag: cells seen from a ramp's side carry up to ~2 cm of
   error (0.015 broke the street beside a ramp into stripes of "sloped" cells).

Each update re-classifies only the cells the new points touched, plus ``slope_radius``.

Known limits: the street seen across a curb is only ground a curb below; the layer does not
know where one street ends and the next begins (no region growing: every such cell is
carriageway, which is what the navigator needs). Heights carry the LMS400's pitch error: with
the SPEC's shaking (±1° at 2.8 m ≈ ±5 cm) cell heights and the slope test are unreliable —
shaking is off by default; a shaking-robust version would register each scan's heights
against the elevation map before adding them (as the traversability rule's common mode does
against the previous scan).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import CarriagewayMap, TraversabilityEstimate


@dataclass(frozen=True)
class CarriagewayParams:
    """Parameters of the perceived carriageway (see the module docstring).

    Attributes:
        resolution: cell size of the layer (m).
        margin: extent added around the first points (m).
        z_min: points lower than this below the driving plane are not counted (m).
        z_max: points higher than this above it are not counted (objects, not ground).
        max_hits: bound on a cell's (weighted) height count.
        min_hits: a cell needs this many heights to be ground.
        ground_std: ... and heights spread by at most this (m).
        step_min: a carriageway cell lies at least this far below the sidewalk level (m) ...
        step_max: ... and at most this far.
        slope_radius: the level test looks at ground cells within this distance (m).
        slope_dz: ... a neighbour differing by more than this (and less than ``step_min``)
            makes the cell part of a slope (m).
        min_level_neighbours: ... and this many neighbours agreeing within ``slope_dz``
            make it level (a lone cell is not enough).
        footprint_m: the drive level is the median ground height within this of the pose.
        min_footprint_cells: ... over at least this many ground cells (else it stays).
        level_tol: the drive level's dead band (m).
        max_level_step: the drive level changes by at most this per update (m): a 20% ramp
            at 1 m/s and 20 scans a second; the robot cannot step down a curb, so a sudden
            change is a pose error putting the footprint over the street, which this
            outlasts for ~12 scans per curb height.
        classify_period_s: the touched cells are re-classified at most this often (s; the
            union of the boxes touched since, so nothing is skipped: 20 scans a second, one
            box each, cost ~3 ms a scan, the union every 0.25 s under 1 ms).
    """

    resolution: float = 0.1
    margin: float = 10.0
    z_min: float = -0.35
    z_max: float = 0.35
    max_hits: float = 40.0
    min_hits: int = 3
    ground_std: float = 0.015
    step_min: float = 0.06
    step_max: float = 0.25
    slope_radius: float = 0.4
    slope_dz: float = 0.02
    min_level_neighbours: int = 6
    footprint_m: float = 0.3
    min_footprint_cells: int = 5
    level_tol: float = 0.005
    max_level_step: float = 0.01
    classify_period_s: float = 0.25

    def __post_init__(self) -> None:
        if not self.resolution > 0:
            raise ValueError("resolution must be positive")
        if not 0 < self.step_min < self.step_max:
            raise ValueError("need 0 < step_min < step_max")
        if not 0 < self.slope_dz < self.step_min:
            raise ValueError("need 0 < slope_dz < step_min")


class CarriagewayLayer:
    """The perceived carriageway, updated in place (see the module docstring)."""

    def __init__(self, params: CarriagewayParams | None = None) -> None:
        self.p = params or CarriagewayParams()
        self.geom: OccupancyGrid | None = None  # geometry only (origin, resolution, growth)
        self.n = np.zeros((0, 0))
        self.s1 = np.zeros((0, 0))
        self.s2 = np.zeros((0, 0))
        self.mask = np.zeros((0, 0), dtype=bool)
        self.drive_level = 0.0
        self.sidewalk_level = 0.0
        self._seen: list[int] | None = None  # observed rows/cols box [r0, r1, c0, c1)
        self._dirty: list[int] | None = None  # touched since the last classification
        self._next_classify = -math.inf
        self.snapshot: CarriagewayMap | None = None

    # ------------------------------------------------------------------------ update --
    def update(self, trav: TraversabilityEstimate, pose: Pose2D) -> CarriagewayMap:
        """Count one scan's heights, re-classify where it fell, follow the robot's levels."""
        p = self.p
        pts = np.asarray(trav.points, dtype=float)
        ok = ~np.isnan(pts).any(axis=1)
        ok[ok] = (pts[ok, 2] >= p.z_min) & (pts[ok, 2] <= p.z_max)
        pts = pts[ok]
        here = np.array([[pose.x, pose.y]])
        box = np.vstack([pts[:, :2], here]) if len(pts) else here
        self._cover(box.min(axis=0), box.max(axis=0))
        if len(pts):
            self._count(pts[:, :2], pts[:, 2] + self.drive_level)
        self._track_levels(pose)
        if self._dirty is not None and trav.stamp >= self._next_classify:
            self._next_classify = trav.stamp + p.classify_period_s - 1e-9
            self._classify(*self._dirty)
            self._dirty = None
        assert self.geom is not None
        self.snapshot = CarriagewayMap(
            float(trav.stamp),
            self.geom.origin,
            self.geom.resolution,
            self.mask,
            self.drive_level,
            self.sidewalk_level,
        )
        return self.snapshot

    def _count(self, xy: np.ndarray, h: np.ndarray) -> None:
        g = self.geom
        assert g is not None
        rc = g.world_to_cell(xy)
        nx = g.shape[1]
        cells, inv = np.unique(rc[:, 0] * nx + rc[:, 1], return_inverse=True)
        k = np.bincount(inv).astype(float)
        s1 = np.bincount(inv, weights=h)
        s2 = np.bincount(inv, weights=h * h)
        r, c = np.divmod(cells, nx)
        old = self.n[r, c]
        # bounded evidence: scale the old counts down to leave room for the new ones
        room = np.maximum(self.p.max_hits - k, 0.0) / np.maximum(old, 1e-9)
        scale = np.where(old + k > self.p.max_hits, room, 1.0)
        self.n[r, c] = old * scale + k
        self.s1[r, c] = self.s1[r, c] * scale + s1
        self.s2[r, c] = self.s2[r, c] * scale + s2
        box = [int(r.min()), int(r.max()) + 1, int(c.min()), int(c.max()) + 1]
        self._seen = _union(self._seen, box)
        self._dirty = _union(self._dirty, box)

    def _track_levels(self, pose: Pose2D) -> None:
        p, g = self.p, self.geom
        assert g is not None
        rc = g.world_to_cell(np.array([[pose.x, pose.y]]))[0] + _disc(p.footprint_m, g.resolution)
        rc = rc[g.in_bounds(rc)]
        h, ground = self._ground(self.n[rc[:, 0], rc[:, 1]], rc)
        h = h[ground]
        if len(h) < p.min_footprint_cells:
            return
        m = float(np.median(h))
        if abs(m - self.drive_level) > p.level_tol:
            step = float(np.clip(m - self.drive_level, -p.max_level_step, p.max_level_step))
            self.drive_level += step
        level_here = float(np.ptp(h)) <= p.slope_dz
        if not level_here or self.drive_level < self.sidewalk_level - p.step_min:
            return  # on a slope, or on the low level: the sidewalk level stays
        moved = abs(self.drive_level - self.sidewalk_level)
        if moved > p.level_tol:
            self.sidewalk_level = self.drive_level
            if moved > p.step_min / 2 and self._seen is not None:  # a new level: all again
                self._classify(*self._seen)

    # ---------------------------------------------------------------- classification --
    def _ground(self, n: np.ndarray, rc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean heights and the ground test of cells ``rc`` (whose counts are ``n``)."""
        s1, s2 = self.s1[rc[:, 0], rc[:, 1]], self.s2[rc[:, 0], rc[:, 1]]
        return _mean_ground(n, s1, s2, self.p)

    def _classify(self, r0: int, r1: int, c0: int, c1: int) -> None:
        """Re-classify the cells [r0, r1) x [c0, c1) grown by ``slope_radius``."""
        p = self.p
        assert self.geom is not None
        ny, nx = self.geom.shape
        rad = math.ceil(p.slope_radius / self.geom.resolution)
        a0, a1 = max(r0 - rad, 0), min(r1 + rad, ny)
        b0, b1 = max(c0 - rad, 0), min(c1 + rad, nx)
        # heights of ground cells (NaN elsewhere) over the affected box padded by rad
        hp = np.full((a1 - a0 + 2 * rad, b1 - b0 + 2 * rad), np.nan)
        q0, q1, w0, w1 = max(a0 - rad, 0), min(a1 + rad, ny), max(b0 - rad, 0), min(b1 + rad, nx)
        n = self.n[q0:q1, w0:w1]
        mean, ground = _mean_ground(n, self.s1[q0:q1, w0:w1], self.s2[q0:q1, w0:w1], p)
        hp[q0 - (a0 - rad) : q1 - (a0 - rad), w0 - (b0 - rad) : w1 - (b0 - rad)] = np.where(
            ground, mean, np.nan
        )
        ha, hb = a1 - a0, b1 - b0
        centre = hp[rad : rad + ha, rad : rad + hb]
        sloped = np.zeros((ha, hb), dtype=bool)
        agree = np.zeros((ha, hb), dtype=np.int32)
        with np.errstate(invalid="ignore"):
            for dr, dc in _disc(p.slope_radius, self.geom.resolution):
                if dr == 0 and dc == 0:
                    continue
                d = np.abs(hp[rad + dr : rad + dr + ha, rad + dc : rad + dc + hb] - centre)
                sloped |= (d > p.slope_dz) & (d < p.step_min)
                agree += d <= p.slope_dz
            below = self.sidewalk_level - centre
            band = (below >= p.step_min) & (below <= p.step_max)
        self.mask[a0:a1, b0:b1] = band & ~sloped & (agree >= p.min_level_neighbours)

    # ------------------------------------------------------------------------ extent --
    def _cover(self, lo: np.ndarray, hi: np.ndarray) -> None:
        if self.geom is None:
            m = self.p.margin
            self.geom = OccupancyGrid.empty(
                lo[0] - m, lo[1] - m, hi[0] + m, hi[1] + m, resolution=self.p.resolution
            )
            shape = self.geom.shape
            self.n, self.s1, self.s2 = np.zeros(shape), np.zeros(shape), np.zeros(shape)
            self.mask = np.zeros(shape, dtype=bool)
            return
        old = self.geom.shape
        dr, dc = self.geom.ensure_contains(lo[0], lo[1], hi[0], hi[1])
        new = self.geom.shape
        if new == old:
            return
        pads = ((dr, new[0] - old[0] - dr), (dc, new[1] - old[1] - dc))
        self.n, self.s1, self.s2 = (np.pad(a, pads) for a in (self.n, self.s1, self.s2))
        self.mask = np.pad(self.mask, pads)
        self._seen, self._dirty = _moved(self._seen, dr, dc), _moved(self._dirty, dr, dc)


def _union(box: list[int] | None, other: list[int]) -> list[int]:
    """The bounding box of two [r0, r1, c0, c1) boxes (``box`` may be None)."""
    if box is None:
        return list(other)
    return [
        min(box[0], other[0]),
        max(box[1], other[1]),
        min(box[2], other[2]),
        max(box[3], other[3]),
    ]


def _moved(box: list[int] | None, dr: int, dc: int) -> list[int] | None:
    """A box after the grid grew by (dr, dc) cells before its origin."""
    return None if box is None else [box[0] + dr, box[1] + dr, box[2] + dc, box[3] + dc]


def _mean_ground(
    n: np.ndarray, s1: np.ndarray, s2: np.ndarray, p: CarriagewayParams
) -> tuple[np.ndarray, np.ndarray]:
    """(mean height, is ground) per cell from its count and sums."""
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = s1 / n
        var = s2 / n - mean * mean
    ground = (n >= p.min_hits) & (np.sqrt(np.maximum(np.nan_to_num(var), 0.0)) <= p.ground_std)
    return mean, ground


@functools.lru_cache(maxsize=8)
def _disc(radius: float, resolution: float) -> np.ndarray:
    """(K, 2) cell offsets within ``radius`` of a cell centre."""
    n = math.ceil(radius / resolution)
    r, c = np.mgrid[-n : n + 1, -n : n + 1]
    keep = (r * r + c * c) * resolution**2 <= radius * radius + 1e-9
    return np.stack([r[keep], c[keep]], axis=1)
