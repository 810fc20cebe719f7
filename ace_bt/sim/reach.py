"""Proof that a world's course and goal are reachable: the generator's acceptance check.

What it is: :func:`reachability_problems`, which rasterises a world document the way the
simulator's truth raster does (blocking prisms and curbs, where the composed ground jumps by
more than 3 cm), allows only sidewalk, ramp and crosswalk cells (never the bare carriageway),
and asks, with one Euclidean distance transform and one labelling (scipy.ndimage), whether a
disc of the robot's radius joins every consecutive pair of course waypoints, the start and
the goal place, with a clear width of the robot's diameter + 0.2 m beside every standing
pedestrian. It returns what fails (empty when all is well). What it is not: a planner (it
proves existence of a way, not which one) or a check of walkers (they move).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ace_bt.robot import RobotSpec
from ace_bt.sim.geom import contains
from ace_bt.sim.ground import CURB_JUMP, Ground
from ace_bt.sim.spec import WorldSpec
from ace_bt.sim.wall import inside

WALKABLE_KINDS = ("sidewalk", "ramp", "crosswalk")
PERSON_RADIUS = 0.25
"""A pedestrian's body radius (m), as the simulator's crowd uses."""


@dataclass(frozen=True)
class ReachParams:
    """How strict the check is (metres)."""

    resolution: float = 0.1
    robot_radius: float = RobotSpec().radius
    beside_person: float = 2.0 * RobotSpec().radius + 0.2  # free width beside a standing person
    waypoint_slack: float = 1.0  # an intermediate waypoint counts as reached within this
    end_slack: float = 0.5  # start, last waypoint and goal


@dataclass
class Rasters:
    """The rasters of one check, kept for tests and drawing: cell (r, c) has its centre at
    (x0 + (c + 0.5) res, y0 + (r + 0.5) res)."""

    x0: float
    y0: float
    res: float
    walkable: np.ndarray  # sidewalk, ramp or crosswalk on top
    blocked: np.ndarray  # blocking prism or curb
    free: np.ndarray  # where the robot's centre may be (people included)
    labels: np.ndarray

    def cell(self, xy: tuple[float, float]) -> tuple[int, int]:
        """(row, col) of a world point (unclipped)."""
        return (
            math.floor((xy[1] - self.y0) / self.res),
            math.floor((xy[0] - self.x0) / self.res),
        )

    def labels_near(self, xy: tuple[float, float], radius: float) -> set[int]:
        """Labels of free cells within ``radius`` of a point."""
        r, c = self.cell(xy)
        k = math.ceil(radius / self.res)
        ny, nx = self.labels.shape
        r0, r1, c0, c1 = max(0, r - k), min(ny, r + k + 1), max(0, c - k), min(nx, c + k + 1)
        if r0 >= r1 or c0 >= c1:
            return set()
        rr, cc = np.mgrid[r0:r1, c0:c1]
        near = (rr - r) ** 2 + (cc - c) ** 2 <= k * k
        lab = self.labels[r0:r1, c0:c1][near]
        return {int(v) for v in np.unique(lab) if v}


def _area_rasters(g: Ground, x0: float, y0: float, nx: int, ny: int, res: float):
    """(heights, top-area index or -1) at the cell centres, painted in area order."""
    heights = g.raster(x0, y0, nx, ny, res)
    top = np.full((ny, nx), -1, dtype=np.int64)
    xs = x0 + (np.arange(nx) + 0.5) * res
    ys = y0 + (np.arange(ny) + 0.5) * res
    for i, area in enumerate(g.areas):
        b = g.bbox[i]
        c0, c1 = np.searchsorted(xs, b[0]), np.searchsorted(xs, b[2], side="right")
        r0, r1 = np.searchsorted(ys, b[1]), np.searchsorted(ys, b[3], side="right")
        if c0 >= c1 or r0 >= r1:
            continue
        if g._rect[i]:
            top[r0:r1, c0:c1] = i
            continue
        gx, gy = np.meshgrid(xs[c0:c1], ys[r0:r1])
        mask = contains(area.polygon, np.stack([gx.ravel(), gy.ravel()], axis=1))
        sub = top[r0:r1, c0:c1]
        sub[mask.reshape(gx.shape)] = i
    return heights, top


def _curb_cells(heights: np.ndarray) -> np.ndarray:
    """Cells on either side of a jump of the composed ground by more than CURB_JUMP."""
    out = np.zeros(heights.shape, dtype=bool)
    jx = np.abs(np.diff(heights, axis=1)) > CURB_JUMP
    jy = np.abs(np.diff(heights, axis=0)) > CURB_JUMP
    out[:, :-1] |= jx
    out[:, 1:] |= jx
    out[:-1, :] |= jy
    out[1:, :] |= jy
    return out


def _prism_cells(g: Ground, spec: WorldSpec, x0: float, y0: float, shape, res: float):
    """Cells whose centre lies in a blocking prism (SPEC's blocking rule)."""
    ny, nx = shape
    out = np.zeros(shape, dtype=bool)
    for ob in spec.obstacles:
        if not g.blocks(ob):
            continue
        bx0, by0, bx1, by1 = ob.bbox()
        c0 = max(0, math.floor((bx0 - x0) / res - 0.5))
        c1 = min(nx, math.ceil((bx1 - x0) / res - 0.5) + 1)
        r0 = max(0, math.floor((by0 - y0) / res - 0.5))
        r1 = min(ny, math.ceil((by1 - y0) / res - 0.5) + 1)
        if c0 >= c1 or r0 >= r1:
            continue
        gx, gy = np.meshgrid(
            x0 + (np.arange(c0, c1) + 0.5) * res, y0 + (np.arange(r0, r1) + 0.5) * res
        )
        if ob.circle is not None:
            cx, cy, r = ob.circle
            ins = (gx - cx) ** 2 + (gy - cy) ** 2 <= r * r
        else:
            pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
            ins = contains(ob.polygon, pts).reshape(gx.shape)
        out[r0:r1, c0:c1] |= ins
    return out


@inside
def rasterise(spec: WorldSpec, params: ReachParams | None = None) -> Rasters:
    """The free space of the robot's centre over sidewalks, ramps and crosswalks, with the
    standing pedestrians and the free width beside them (see the module docstring)."""
    p = params or ReachParams()
    res = p.resolution
    bx0, by0, bx1, by1 = spec.bounds
    nx, ny = math.ceil((bx1 - bx0) / res), math.ceil((by1 - by0) / res)
    g = Ground(spec.areas)
    heights, top = _area_rasters(g, bx0, by0, nx, ny, res)
    kinds = np.array([a.kind in WALKABLE_KINDS for a in spec.areas] + [False])
    walkable = kinds[top]
    blocked = _curb_cells(heights) | _prism_cells(g, spec, bx0, by0, (ny, nx), res)
    # distance from a cell centre to the nearest cell the robot may not cover; the true edge
    # lies half a cell nearer, so the thresholds add res / 2
    dist = ndimage.distance_transform_edt(walkable & ~blocked) * res
    free = dist > p.robot_radius + res / 2.0
    standing = [q.at for q in spec.pedestrians if q.walk is None]
    half = p.beside_person / 2.0
    reach = PERSON_RADIUS + half + p.beside_person  # window where the stricter rule holds
    k = math.ceil(reach / res)
    for px, py in standing:
        r, c = int((py - by0) / res), int((px - bx0) / res)
        r0, r1, c0, c1 = max(0, r - k), min(ny, r + k + 1), max(0, c - k), min(nx, c + k + 1)
        if r0 >= r1 or c0 >= c1:
            continue
        gx, gy = np.meshgrid(
            bx0 + (np.arange(c0, c1) + 0.5) * res, by0 + (np.arange(r0, r1) + 0.5) * res
        )
        d_person = np.hypot(gx - px, gy - py)
        near = d_person <= reach
        tight = near & (
            (d_person <= PERSON_RADIUS + half + res / 2.0)
            | (dist[r0:r1, c0:c1] <= half + res / 2.0)
        )
        free[r0:r1, c0:c1] &= ~tight
    labels, _ = ndimage.label(free)
    return Rasters(bx0, by0, res, walkable, blocked, free, labels)


@inside
def reachability_problems(spec: WorldSpec, params: ReachParams | None = None) -> list[str]:
    """What keeps the robot from driving the world's course and reaching its goal place
    (empty when every consecutive pair of waypoints, the start and the goal are joined)."""
    p = params or ReachParams()
    ras = rasterise(spec, p)
    x, y, _ = spec.robot_start
    start = ras.labels_near((x, y), p.end_slack)
    out = []
    if not start:
        out.append(f"the start ({x:.1f}, {y:.1f}) is not free")
    course = list(spec.course)
    prev, prev_lab = "the start", start
    for k, pt in enumerate(course):
        slack = p.end_slack if k == len(course) - 1 else p.waypoint_slack
        lab = ras.labels_near(pt, slack)
        if not lab:
            out.append(f"course[{k}] ({pt[0]:.1f}, {pt[1]:.1f}) is not free")
        elif prev_lab and not (lab & prev_lab):
            out.append(f"course[{k}] ({pt[0]:.1f}, {pt[1]:.1f}) is cut off from {prev}")
        prev, prev_lab = f"course[{k}]", lab or prev_lab
    gx, gy = spec.places[spec.goal_name]
    goal = ras.labels_near((gx, gy), p.end_slack)
    if not goal:
        out.append(f"the goal {spec.goal_name!r} ({gx:.1f}, {gy:.1f}) is not free")
    elif start and not (goal & start):
        out.append(f"the goal {spec.goal_name!r} is cut off from the start")
    return out
