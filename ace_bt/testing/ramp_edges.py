"""Measurement harness: how well g^t shows a ramp's side edges as the robot comes near them.

What it is: OUTSIDE the information wall, for tests and diagnosis only. A ramp's *side
edges* are the curb pieces (:meth:`ace_bt.sim.ground.Ground.curbs`) that lie on a ramp
area's boundary: where the lowered ramp meets the raised sidewalk beside it, a step from 0
at the ramp's top to the full curb at its foot. :class:`RampEdgeWatch` is an ``until``
predicate for :func:`ace_bt.testing.run_test_episode` (it never stops the episode): at the
first step at which the robot's edge (its true pose, the robot disc) comes within
``near_m`` of a side edge, it records the share of that edge's cells occupied in g^t, and
over the whole episode the least gap between the robot's edge and each side edge.

An edge's cells: samples every 0.05 m along the curb piece, each moved into the map frame
through the robot's current pose *estimate* (world → true robot frame → estimated map
frame: where the robot's own map has that edge right now, so that SLAM drift does not count
against the traversability stage), and counted occupied when a g^t cell within ``tol_m`` of
the sample has p ≥ :data:`ace_bt.grid.P_OCC` (a step's hits fall on either side of a cell
boundary). What it is not: a plugin or part of the runner; it reads the simulator's truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ace_bt.grid import P_OCC, OccupancyGrid
from ace_bt.sim.wall import measuring

SAMPLE_M = 0.05


@dataclass(frozen=True)
class SideEdge:
    """One ramp side edge (world frame): the curb piece a-b of ramp area ``area``."""

    area: int
    a: tuple[float, float]
    b: tuple[float, float]
    low: float
    high: float

    def samples(self) -> np.ndarray:
        """(n, 2) points every :data:`SAMPLE_M` along the edge, ends included."""
        a, b = np.array(self.a), np.array(self.b)
        n = max(2, int(np.ceil(np.hypot(*(b - a)) / SAMPLE_M)) + 1)
        s = np.linspace(0.0, 1.0, n)[:, None]
        return a + s * (b - a)

    def distance(self, xy: np.ndarray) -> float:
        """Distance (m) from a point to the edge segment."""
        a, b = np.array(self.a), np.array(self.b)
        d = b - a
        s = float(np.clip(np.dot(xy - a, d) / max(float(np.dot(d, d)), 1e-12), 0.0, 1.0))
        return float(np.hypot(*(xy - (a + s * d))))


def ramp_side_edges(ground) -> list[SideEdge]:
    """Every curb piece lying on a ramp's boundary (both ends within 1 cm of it)."""
    out = []
    for curb in ground.curbs():
        a, b = np.array(curb.a), np.array(curb.b)
        for i, area in enumerate(ground.areas):
            if area.kind != "ramp":
                continue
            if _on_boundary(area.polygon, a) and _on_boundary(area.polygon, b):
                out.append(SideEdge(i, curb.a, curb.b, curb.low, curb.high))
                break
    return out


def _on_boundary(polygon: np.ndarray, p: np.ndarray, tol: float = 0.01) -> bool:
    poly = np.asarray(polygon, dtype=float)
    for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        d = b - a
        s = float(np.clip(np.dot(p - a, d) / max(float(np.dot(d, d)), 1e-12), 0.0, 1.0))
        if np.hypot(*(p - (a + s * d))) <= tol:
            return True
    return False


def occupied_mask(grid: OccupancyGrid, pts_map: np.ndarray, tol_m: float = 0.05) -> np.ndarray:
    """(N,) bool: map-frame points with an occupied g^t cell within ``tol_m`` of them."""
    occ = grid.prob >= P_OCC
    hit = np.zeros(len(pts_map), dtype=bool)
    for dx in (-tol_m, 0.0, tol_m):
        for dy in (-tol_m, 0.0, tol_m):
            rc = grid.world_to_cell(pts_map + np.array([dx, dy]))
            ok = grid.in_bounds(rc)
            r, c = rc[ok, 0], rc[ok, 1]
            hit[np.nonzero(ok)[0]] |= occ[r, c]
    return hit


@dataclass
class EdgeRecord:
    """What :class:`RampEdgeWatch` saw of one side edge."""

    edge: SideEdge
    share: float | None = None  # occupied share when the robot's edge first came near
    occupied: np.ndarray | None = None  # ... per sample (SideEdge.samples order)
    t_near: float | None = None
    least_gap: float = float("inf")  # least robot-edge distance over the episode (m)


@dataclass
class RampEdgeWatch:
    """``until`` predicate recording each side edge's :class:`EdgeRecord` (module docstring).

    Args:
        near_m: the robot's edge within this of a side edge is "near" (issue 14: 0.6 m).
        tol_m: see :func:`occupied_mask`.
        ramps: only side edges of these ramp areas (indices into the ground's areas); None:
            every ramp.
    """

    near_m: float = 0.6
    tol_m: float = 0.05
    ramps: tuple[int, ...] | None = None
    records: list[EdgeRecord] = field(default_factory=list)
    _ready: bool = False

    def __call__(self, episode) -> bool:
        with measuring():
            self._watch(episode)
        return False

    def _watch(self, episode) -> None:
        sim = episode.sim
        if not self._ready:
            edges = ramp_side_edges(sim.ground)
            if self.ramps is not None:
                edges = [e for e in edges if e.area in self.ramps]
            self.records = [EdgeRecord(e) for e in edges]
            self._ready = True
        true = sim.true_pose_world()
        xy = np.array([true.x, true.y])
        radius = episode.config.robot.radius
        trav = episode.perception.trav
        for rec in self.records:
            gap = rec.edge.distance(xy) - radius
            rec.least_gap = min(rec.least_gap, gap)
            if rec.share is not None or gap > self.near_m:
                continue
            rec.t_near = episode.t
            samples = rec.edge.samples()
            if trav is None:
                rec.occupied = np.zeros(len(samples), dtype=bool)
            else:
                # world -> true robot frame -> where the estimate puts the robot in the map
                robot = true.inverse_transform_points(samples)
                pts = episode.perception.pose.transform_points(robot)
                rec.occupied = occupied_mask(trav.grid, pts, self.tol_m)
            rec.share = float(rec.occupied.mean())
