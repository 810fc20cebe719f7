"""The ground: the height field composed from the areas, its curbs, and which prisms block.

What it is: :class:`Ground`, built once per world: the composed height at any points (a later
area overrides an earlier one; a ramp is linear along its axis, clamped), a cached raster
lookup for the LMS400's many rays, the curb segments (where the composed ground jumps by more
than :data:`CURB_JUMP`), and the blocking test for prisms (SPEC: [bottom, top] overlapping
[ground + 0.03, ground + 1.5]). What it is not: physics (:mod:`ace_bt.sim.physics` turns the
curbs and blocking prisms into pymunk shapes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ace_bt.robot import RobotSpec
from ace_bt.sim.geom import contains, polygon_distance, segment_distance
from ace_bt.sim.spec import CARRIAGEWAY_KINDS, Area, Prism, WorldSpec

CURB_JUMP = 0.03
"""A jump of the composed ground by more than this (m) is a curb."""
CLEARANCE_LOW = 0.03
"""A prism blocks when it reaches below ground + 1.5 and above ground + this (m)."""
SAMPLE_STEP = 0.05
"""Spacing of the samples along area edges when looking for curbs (m)."""
WINDOW_RES = 0.04
WINDOW_HALF = 6.0


@dataclass(frozen=True)
class Curb:
    """One straight curb piece (world frame) and the heights below and above it."""

    a: tuple[float, float]
    b: tuple[float, float]
    low: float
    high: float


class Ground:
    """The composed height field of a world's areas (see the module docstring)."""

    def __init__(self, areas: tuple[Area, ...], robot_height: float = RobotSpec().height) -> None:
        self.areas = areas
        self.robot_height = robot_height
        self.bbox = np.array(
            [
                [
                    a.polygon[:, 0].min(),
                    a.polygon[:, 1].min(),
                    a.polygon[:, 0].max(),
                    a.polygon[:, 1].max(),
                ]
                for a in areas
            ]
        )
        self._window: tuple | None = None
        self._rect = [_is_axis_rect(a.polygon) for a in areas]
        self._curbs: tuple[Curb, ...] | None = None

    # -- heights --------------------------------------------------------------------
    def _candidates(self, xmin: float, ymin: float, xmax: float, ymax: float) -> np.ndarray:
        b = self.bbox
        return np.nonzero(
            (b[:, 0] <= xmax) & (b[:, 2] >= xmin) & (b[:, 1] <= ymax) & (b[:, 3] >= ymin)
        )[0]

    def compose(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(heights, top area index or -1) at (N, 2) points; ground outside every area is 0."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        h = np.zeros(xy.shape[0])
        top = np.full(xy.shape[0], -1, dtype=np.int64)
        if xy.shape[0] == 0:
            return h, top
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        for i in self._candidates(lo[0], lo[1], hi[0], hi[1]):
            b = self.bbox[i]
            near = (xy[:, 0] >= b[0]) & (xy[:, 0] <= b[2]) & (xy[:, 1] >= b[1]) & (xy[:, 1] <= b[3])
            if not near.any():
                continue
            idx = np.nonzero(near)[0]
            ins = contains(self.areas[i].polygon, xy[idx])
            idx = idx[ins]
            h[idx] = self.areas[i].height_at(xy[idx])
            top[idx] = i
        return h, top

    def point(self, x: float, y: float) -> tuple[float, int]:
        """(height, top area index or -1) at one point; faster than :meth:`compose` for one."""
        b = self.bbox
        cand = np.nonzero((b[:, 0] <= x) & (b[:, 2] >= x) & (b[:, 1] <= y) & (b[:, 3] >= y))[0]
        for i in cand[::-1]:
            area = self.areas[i]
            if self._rect[i] or _inside(area.polygon, x, y):
                return float(area.height_at(np.array([[x, y]]))[0]) if area.axis else float(
                    area.height
                ), int(i)  # type: ignore[arg-type]
        return 0.0, -1

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """Exact composed height at (N, 2) points."""
        return self.compose(xy)[0]

    def is_carriageway(self, xy: np.ndarray) -> np.ndarray:
        """(N,) True where the top area is a street or a crosswalk."""
        _, top = self.compose(xy)
        kinds = np.array([a.kind in CARRIAGEWAY_KINDS for a in self.areas] + [False])
        return kinds[top]

    def lookup(self, xy: np.ndarray) -> np.ndarray:
        """Height at (N, 2) points from a cached raster (WINDOW_RES cells) round the points:
        fast, exact to ±WINDOW_RES/2 in xy. The window is rebuilt when points leave it."""
        xy = np.asarray(xy, dtype=float)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        w = self._window
        if w is None or lo[0] < w[0] or lo[1] < w[1] or hi[0] >= w[2] or hi[1] >= w[3]:
            centre = (lo + hi) / 2.0
            half = max(WINDOW_HALF, float((hi - lo).max()) / 2.0 + 1.0)
            n = math.ceil(2.0 * half / WINDOW_RES)
            # on a fixed lattice, so heights never depend on where earlier windows were
            x0 = math.floor((centre[0] - half) / WINDOW_RES) * WINDOW_RES
            y0 = math.floor((centre[1] - half) / WINDOW_RES) * WINDOW_RES
            w = (
                x0,
                y0,
                x0 + n * WINDOW_RES,
                y0 + n * WINDOW_RES,
                self.raster(x0, y0, n, n, WINDOW_RES),
            )
            self._window = w
        col = ((xy[:, 0] - w[0]) / WINDOW_RES).astype(np.int64)
        row = ((xy[:, 1] - w[1]) / WINDOW_RES).astype(np.int64)
        return w[4][row, col]

    def window(self, x: float, y: float, r: float) -> tuple:
        """The cached raster, made to cover the square of half-size ``r`` round (x, y):
        (x0, y0, x1, y1, heights); index it with :func:`window_lookup`."""
        w = self._window
        if w is None or x - r < w[0] or y - r < w[1] or x + r >= w[2] or y + r >= w[3]:
            self.lookup(np.array([[x - r, y - r], [x + r, y + r]]))
        return self._window  # type: ignore[return-value]

    def raster(self, x0: float, y0: float, nx: int, ny: int, res: float) -> np.ndarray:
        """(ny, nx) composed heights at the centres of cells of size ``res`` from (x0, y0)."""
        out = np.zeros((ny, nx))
        xs = x0 + (np.arange(nx) + 0.5) * res
        ys = y0 + (np.arange(ny) + 0.5) * res
        for i in self._candidates(x0, y0, x0 + nx * res, y0 + ny * res):
            b = self.bbox[i]
            c0, c1 = np.searchsorted(xs, b[0]), np.searchsorted(xs, b[2], side="right")
            r0, r1 = np.searchsorted(ys, b[1]), np.searchsorted(ys, b[3], side="right")
            if c0 >= c1 or r0 >= r1:
                continue
            gx, gy = np.meshgrid(xs[c0:c1], ys[r0:r1])
            area = self.areas[i]
            sub = out[r0:r1, c0:c1]
            pts = None
            if self._rect[i]:
                mask = np.ones(gx.shape, dtype=bool)
            else:
                pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
                mask = contains(area.polygon, pts).reshape(gx.shape)
            if area.axis is None:
                sub[mask] = float(area.height)  # type: ignore[arg-type]
            else:
                if pts is None:
                    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
                sub[mask] = area.height_at(pts).reshape(gx.shape)[mask]
        return out

    def height_range_near(self, x: float, y: float, radius: float) -> tuple[float, float]:
        """(min, max) surface height of the areas within ``radius`` (0 included)."""
        lo, hi = 0.0, 0.0
        for i in self._candidates(x - radius, y - radius, x + radius, y + radius):
            a, b = self.areas[i].height_range
            lo, hi = min(lo, a), max(hi, b)
        return lo, hi

    # -- curbs ----------------------------------------------------------------------
    def curbs(self) -> tuple[Curb, ...]:
        """Every curb piece: along area edges where the composed ground jumps > CURB_JUMP."""
        if self._curbs is None:
            out: list[Curb] = []
            for area in self.areas:
                p = area.polygon
                for a, b in zip(p, np.roll(p, -1, axis=0), strict=True):
                    out.extend(self._edge_curbs(a, b))
            self._curbs = tuple(out)
        return self._curbs

    def _edge_curbs(self, a: np.ndarray, b: np.ndarray) -> list[Curb]:
        length = float(np.hypot(*(b - a)))
        if length < 1e-9:
            return []
        n = max(1, math.ceil(length / SAMPLE_STEP))
        s = (np.arange(n) + 0.5) / n
        mid = a + s[:, None] * (b - a)
        normal = np.array([-(b - a)[1], (b - a)[0]]) / length * 0.01
        h1 = self.height_at(mid + normal)
        h2 = self.height_at(mid - normal)
        jump = np.abs(h1 - h2) > CURB_JUMP
        out = []
        i = 0
        while i < n:
            if not jump[i]:
                i += 1
                continue
            j = i
            while j + 1 < n and jump[j + 1]:
                j += 1
            pa = a + (i / n) * (b - a)
            pb = a + ((j + 1) / n) * (b - a)
            lo = float(np.minimum(h1[i : j + 1], h2[i : j + 1]).min())
            hi = float(np.maximum(h1[i : j + 1], h2[i : j + 1]).max())
            out.append(Curb((float(pa[0]), float(pa[1])), (float(pb[0]), float(pb[1])), lo, hi))
            i = j + 1
        return out

    def curb_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(starts, ends), each (C, 2), of the curb pieces."""
        cs = self.curbs()
        if not cs:
            return np.zeros((0, 2)), np.zeros((0, 2))
        return np.array([c.a for c in cs]), np.array([c.b for c in cs])

    # -- prisms ---------------------------------------------------------------------
    def blocks(self, prism: Prism) -> bool:
        """SPEC: a prism blocks the robot where [bottom, top] overlaps [g + 0.03, g + 1.5]."""
        centre = prism.polygon.mean(axis=0, keepdims=True)
        g = float(self.height_at(centre)[0])
        return prism.bottom < g + self.robot_height and prism.top > g + CLEARANCE_LOW


def ground_of(spec: WorldSpec) -> Ground:
    """The (cached) :class:`Ground` of a world."""
    cache = spec._data.setdefault("_cache", {})
    if "ground" not in cache:
        cache["ground"] = Ground(spec._data["areas"])
    return cache["ground"]


def start_problem(spec: WorldSpec, radius: float = RobotSpec().radius) -> str | None:
    """Why the robot cannot stand at the start (a prism or a curb within its radius), or None."""
    x, y, _ = spec._data["robot_start"]
    g = ground_of(spec)
    pt = np.array([[x, y]])
    for i, ob in enumerate(spec._data["obstacles"]):
        if g.blocks(ob) and polygon_distance(ob.polygon, pt)[0] < radius:
            return f"it overlaps obstacles[{i}] ({ob.kind})"
    a, b = _local_curbs(g, x, y, radius + 0.5)
    if a.shape[0] and segment_distance(pt, a, b).min() < radius:
        return "it lies within the robot's radius of a curb"
    return None


def _local_curbs(g: Ground, x: float, y: float, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Curb pieces near (x, y), computed only from the edges near the point."""
    out: list[Curb] = []
    for i in g._candidates(x - r, y - r, x + r, y + r):
        p = g.areas[i].polygon
        for a, b in zip(p, np.roll(p, -1, axis=0), strict=True):
            d = segment_distance(np.array([[x, y]]), a[None], b[None])[0, 0]
            if d < r:
                out.extend(g._edge_curbs(a, b))
    if not out:
        return np.zeros((0, 2)), np.zeros((0, 2))
    return np.array([c.a for c in out]), np.array([c.b for c in out])


def _is_axis_rect(poly: np.ndarray) -> bool:
    """True for a 4-vertex polygon whose edges are all axis-parallel."""
    if poly.shape[0] != 4:
        return False
    d = np.roll(poly, -1, axis=0) - poly
    return bool(np.all((np.abs(d[:, 0]) < 1e-12) | (np.abs(d[:, 1]) < 1e-12)))


def _inside(poly: np.ndarray, x: float, y: float) -> bool:
    """Point in polygon for one point (crossing number), in plain Python."""
    inside = False
    pts = poly.tolist()
    xj, yj = pts[-1]
    for xi, yi in pts:
        if (yi > y) != (yj > y) and x < (xj - xi) * (y - yi) / (yj - yi) + xi:
            inside = not inside
        xj, yj = xi, yi
    return inside


def window_lookup(w: tuple, xy: np.ndarray) -> np.ndarray:
    """Heights at (N, 2) points inside a window from :meth:`Ground.window` (unchecked)."""
    col = ((xy[:, 0] - w[0]) * (1.0 / WINDOW_RES)).astype(np.int64)
    row = ((xy[:, 1] - w[1]) * (1.0 / WINDOW_RES)).astype(np.int64)
    return w[4][row, col]
