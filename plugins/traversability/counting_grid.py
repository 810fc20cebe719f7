"""The traversability grid g^t: a probabilistic counting model over classified points.

What it is: per-cell counts of hits and of non-traversable hits; a cell's probability is
``non-traversable hits / all hits`` (ALGORITHMS §2: no beam model, only cells that contain
measurements are updated), exposed as an :class:`ace_bt.grid.OccupancyGrid` that grows with
the explored area. It also records, per update, the metric box that changed, so that fusion
can update only there (:class:`ace_bt.grid.TrackedGrid`). What it is not: the classification
(:mod:`.ace_core`) or the fusion (:mod:`ace_bt_plugins.fusion.ace_max`).

Two additions for dynamic scenes (people walking through the LMS400's view), both off by
default here (``CountingGrid()`` is §2's model exactly) and on in ``ace_neighbours``:

- **Bounded evidence** (``max_hits``). §2 counts for ever: a cell where a passing pedestrian
  was hit for a second (up to ~17 points per 0.1 m cell and scan, measured in
  tests/test_local_sim_sidewalk.py) needs more later ground hits than that to become
  traversable again. With ``max_hits`` finite, a cell about to hold more than ``max_hits``
  hits first scales its old counts down (both alike, keeping their ratio) to leave room for
  the new ones: p is the blocked share of roughly the last ``max_hits`` hits (exponential
  forgetting per hit). Static obstacles and ground keep their p, since new hits agree with
  the old ones. ``max_hits = inf`` is §2's counting model (the limit case).
- **Free space of tall evidence** (:meth:`CountingGrid.carve`, ``tall_z``). Forgetting needs
  new hits, and the LMS400 sees the ground only ~2-3 m ahead: a pedestrian who walked across
  1.25 m in front of the stopped robot was hit on the body 0.3-0.7 m up, and the ground
  there is never seen again from that pose (seed 0 of the sidewalk test: a wall of p ≈ 0.9
  cells that walled the robot in). But the rays that hit the body pass through the same
  place once the person has gone, and end on the ground beyond. So each cell also keeps the
  height range [z_lo, z_hi] and the horizontal centroid of its non-traversable hits at or
  above ``tall_z`` (0.2 m: above any curb or step, i.e. an object, not the ground), and
  whether it ever had one below ``tall_z``. A ray that passes within ``carve_radius`` of that
  centroid (more than ``carve_end`` before its own hit) at a height in [z_lo, z_hi +
  ``carve_up``] contradicts the evidence: an object standing there at those heights would
  have stopped it. Each such ray counts ``carve_weight`` traversable hits of the cell (with
  bounded evidence a few scans clear it). ``carve_up`` (0.15 m in ``ace_neighbours``) covers
  a robot driving closer, whose rays cross a cell at rising heights; the sensor is 1 m up,
  so for anything taller than that (people, poles, car bodies up to 1.5 m) every height a
  ray can have inside their range is a contradiction. Never carved: cells with any low
  non-traversable hit (curb faces, things seen near their foot), so curbs keep §2's model;
  a car body or bench seat keeps its cells, as rays at its heights end on it. Limits: an
  object whose top was seen (a bench seat) can be carved by rays up to ``carve_up`` above
  it; heights are relative to the plane the robot drove on when they were seen, so after
  stepping down a curb an old range is off by the curb's height. ``carve_radius`` 0.03 m:
  with 0.05 m, rays passing just beyond the end of a bench seat cleared the cells its end
  reaches into (32 -> 28 cells standing 1.2 m before it); the rays that hit a person lie
  ~6 mm apart at 1.25 m, so a person's cells still clear within two scans. Measured: on the
  synthetic sidewalk (curb, lowered curb, bench seat, car body, shaking) all 531 of §2's
  occupied cells stay occupied (tests/test_traversability_forgetting.py); over the whole
  munich_mini course 2129 of 2133 (shaking, seed 1) and 815 of 820 (no shaking), none of
  the lost ones within a cell of a blocking prism or curb.
- **Reclaimed ground** (``reclaim_dz``, off by default here, on in ``ace_neighbours``). The
  rule finds a lower level traversable only through a chain of links from the robot's own
  level (down a ramp); ground seen before the chain reached it was counted blocked, and
  bounded evidence then needs about as many traversable hits as it had blocked ones (a
  scan line passes a cell once as the robot drives on: munich_mini's first crossing, seen
  from the sidewalk while the robot talked to a person beside the ramp, stayed occupied at
  the ramp's foot when the chain got there, and the robot lost its leader). So each cell
  also keeps the heights of its blocked hits below ``tall_z``; a scan bringing at least
  ``reclaim_min`` traversable hits whose mean lies within ``reclaim_dz`` of theirs, while
  they spread by at most ``reclaim_std`` (ground, not a curb face) and the cell holds no
  tall evidence and no step's edge (``add(edge=...)``: the lips, blocked on purpose), drops
  them: the same ground, found reachable since. Heights are relative to the plane the robot
  drove on, so after a change of level old heights do not match and nothing is dropped.
  The cell's traversable heights are kept too, for :meth:`CountingGrid.ground_near`.
"""

from __future__ import annotations

import math

import numpy as np

from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid, TrackedGrid
from ace_bt.messages import PointCloud


class CountingGrid:
    """Counts hits per cell; :attr:`grid` is the g^t published to fusion.

    Args:
        resolution: cell size (m); may be finer than g^b's.
        margin: extra extent added around the first points (m).
        max_hits: bound on a cell's (weighted) hits; older counts are scaled down to make
            room for new ones (module docstring); inf: count for ever (ALGORITHMS §2).
        tall_z: non-traversable hits at or above this height (m, relative to the driving
            plane) are tall evidence that :meth:`carve` may contradict; inf: no carving.
        carve_end: a ray carves only cells more than this (m, horizontally) before its hit.
        carve_step: spacing of the samples along a ray (m, under the cell size).
        carve_up: a ray also contradicts tall evidence up to this far above its seen range
            (m): a robot driving closer sees a cell's object at rising heights.
        carve_weight: traversable hits a contradicting ray counts.
        carve_radius: ... when it passes this near (m, horizontally) the centroid of the
            cell's tall hits: where the object was, not through the free part of a cell
            that an object's face merely reaches into.
        reclaim_dz: a cell's blocked ground (non-traversable hits below ``tall_z`` whose
            heights spread by at most ``reclaim_std``) is dropped when a scan brings at
            least ``reclaim_min`` traversable hits whose mean height lies within this (m)
            of theirs: the same ground, found reachable since (module docstring); inf: off.
        reclaim_std: see ``reclaim_dz`` (m).
        reclaim_min: see ``reclaim_dz``.
    """

    def __init__(
        self,
        resolution: float = 0.1,
        margin: float = 10.0,
        max_hits: float = math.inf,
        tall_z: float = math.inf,
        carve_end: float = 0.15,
        carve_step: float = 0.04,
        carve_up: float = 0.0,
        carve_weight: float = 1.0,
        carve_radius: float = 0.03,
        reclaim_dz: float = math.inf,
        reclaim_std: float = 0.015,
        reclaim_min: int = 2,
    ) -> None:
        if not max_hits > 0:
            raise ValueError("max_hits must be positive (inf: no bound)")
        if not carve_step > 0:
            raise ValueError("carve_step must be positive")
        self.resolution = float(resolution)
        self.margin = float(margin)
        self.max_hits = float(max_hits)
        self.tall_z = float(tall_z)
        self.carve_end = float(carve_end)
        self.carve_step = float(carve_step)
        self.carve_up = float(carve_up)
        self.carve_weight = float(carve_weight)
        self.carve_radius = float(carve_radius)
        self.reclaim_dz = float(reclaim_dz)
        self.reclaim_std = float(reclaim_std)
        self.reclaim_min = int(reclaim_min)
        self.grid: TrackedGrid | None = None
        # float counts: bounded evidence scales them (with max_hits = inf they stay integral)
        self.hits = np.zeros((0, 0), dtype=np.float64)
        self.blocked = np.zeros((0, 0), dtype=np.float64)
        # tall evidence: height range of non-traversable hits >= tall_z; any lower ones
        self.z_lo = np.zeros((0, 0), dtype=np.float32)
        self.z_hi = np.zeros((0, 0), dtype=np.float32)
        self.low = np.zeros((0, 0), dtype=bool)
        self.tall_sum = np.zeros((0, 0, 3), dtype=np.float64)  # x, y sums and count
        # blocked ground: count, sum and sum of squares of the heights of the blocked hits
        # below tall_z (scaled with the counts); edge cells (a step's lip) are never reclaimed
        self.ground = np.zeros((0, 0, 3), dtype=np.float64)
        self.edge = np.zeros((0, 0), dtype=bool)
        # traversable ground: count and sum of the heights of the traversable hits (scaled
        # with the counts), for :meth:`ground_near`
        self.level = np.zeros((0, 0, 2), dtype=np.float64)

    # -- counting -----------------------------------------------------------------------
    def add(
        self,
        xy: np.ndarray,
        traversable: np.ndarray,
        stamp: float = 0.0,
        z: np.ndarray | None = None,
        edge: np.ndarray | None = None,
    ) -> None:
        """Count (N, 2) map-frame points with their classes; NaN rows are skipped.

        Args:
            z: (N,) their heights (relative to the driving plane), for reclaiming blocked
                ground (``reclaim_dz``); None: no heights, nothing reclaimed or remembered.
            edge: (N,) bool: points whose cells hold a step's edge (never reclaimed).
        """
        xy = np.asarray(xy, dtype=float)
        ok = ~np.isnan(xy).any(axis=1)
        if z is not None:
            ok &= ~np.isnan(np.asarray(z, dtype=float))
        xy, traversable = xy[ok], np.asarray(traversable, dtype=bool)[ok]
        if len(xy) == 0:
            return
        cells, inverse = np.unique(self._cell_keys(xy), return_inverse=True)
        hits = np.bincount(inverse, minlength=len(cells)).astype(np.float64)
        blocked = np.bincount(inverse, weights=~traversable, minlength=len(cells))
        r, c = self._row_col(cells)
        if edge is not None:
            e = np.asarray(edge, dtype=bool)[ok]
            self.edge[r, c] |= np.bincount(inverse, weights=e, minlength=len(cells)) > 0
        reclaim = z is not None and math.isfinite(self.reclaim_dz)
        if reclaim:
            zs = np.asarray(z, dtype=float)[ok]
            self._reclaim(r, c, inverse, zs, traversable)
        self._count(r, c, hits, blocked, stamp)
        if z is not None:
            zs = np.asarray(z, dtype=float)[ok]
            n = len(cells)
            self.level[r, c] += np.stack(
                [
                    np.bincount(inverse, weights=traversable, minlength=n),
                    np.bincount(inverse, weights=np.where(traversable, zs, 0.0), minlength=n),
                ],
                axis=1,
            )
        if reclaim:  # after the scaling: this scan's blocked ground counts in full
            low = ~traversable & (zs < self.tall_z)
            n = len(cells)
            self.ground[r, c] += np.stack(
                [
                    np.bincount(inverse, weights=low, minlength=n),
                    np.bincount(inverse, weights=np.where(low, zs, 0.0), minlength=n),
                    np.bincount(inverse, weights=np.where(low, zs * zs, 0.0), minlength=n),
                ],
                axis=1,
            )

    def _reclaim(
        self, r: np.ndarray, c: np.ndarray, inverse: np.ndarray, z: np.ndarray, trav: np.ndarray
    ) -> None:
        """Drop the blocked ground of cells this scan finds traversable at its height
        (module docstring, "Reclaimed ground")."""
        n = len(r)
        nt = np.bincount(inverse, weights=trav, minlength=n)
        zt = np.bincount(inverse, weights=np.where(trav, z, 0.0), minlength=n)
        g = self.ground[r, c]
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = g[:, 1] / g[:, 0]
            std = np.sqrt(np.maximum(g[:, 2] / g[:, 0] - mean * mean, 0.0))
            same = np.abs(zt / nt - mean) < self.reclaim_dz
        drop = (
            (nt >= self.reclaim_min)
            & (g[:, 0] > 0)
            & (std <= self.reclaim_std)
            & same
            & ~self.edge[r, c]
            & ~np.isfinite(self.z_lo[r, c])  # no tall evidence: an object, not ground
        )
        if drop.any():
            rd, cd = r[drop], c[drop]
            stale = self.ground[rd, cd, 0]
            self.blocked[rd, cd] = np.maximum(self.blocked[rd, cd] - stale, 0.0)
            self.hits[rd, cd] = np.maximum(self.hits[rd, cd] - stale, 0.0)
            self.ground[rd, cd] = 0.0

    def ground_near(
        self, xy: np.ndarray, z: np.ndarray, dz: float, min_hits: float = 3.0
    ) -> np.ndarray:
        """(N,) bool: points (map frame, heights relative to the driving plane) with a
        traversable cell of the grid (p < 0.5) within one cell of theirs whose traversable
        hits (at least ``min_hits``) lie on average within ``dz`` of their height: ground
        already found reachable, at their height, right beside them. NaN rows: False."""
        xy = np.asarray(xy, dtype=float)
        z = np.asarray(z, dtype=float)
        out = np.zeros(len(xy), dtype=bool)
        g = self.grid
        ok = ~(np.isnan(xy).any(axis=1) | np.isnan(z))
        if g is None or not ok.any():
            return out
        rc = g.world_to_cell(xy[ok])
        zk = z[ok]
        found = np.zeros(len(rc), dtype=bool)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                q = rc + np.array([dr, dc])
                inside = g.in_bounds(q)
                qr, qc = q[inside, 0], q[inside, 1]
                lv = self.level[qr, qc]
                with np.errstate(invalid="ignore", divide="ignore"):
                    near = (
                        (lv[:, 0] >= min_hits)
                        & g.observed[qr, qc]
                        & (g.prob[qr, qc] < 0.5)
                        & (np.abs(lv[:, 1] / lv[:, 0] - zk[inside]) < dz)
                    )
                found[np.nonzero(inside)[0][near]] = True
        out[ok] = found
        return out

    def mark_edges(self, xy: np.ndarray, weight: float, stamp: float = 0.0) -> None:
        """The cells of (N, 2) points that lie beside an impassable edge seen only after they
        were counted (a step between two scans, :func:`.ace_core.cross_scan_lips`): every hit
        counted in them so far becomes blocked (it was ground beside the edge, no evidence
        against it, as :class:`.stage_base.PointClassifierStage` counts the points of a lip's
        cell in its own scan), each point adds ``weight`` blocked hits, and the cells are
        edge cells (never reclaimed)."""
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        xy = xy[~np.isnan(xy).any(axis=1)]
        if len(xy) == 0:
            return
        cells, n = np.unique(self._cell_keys(xy), return_counts=True)
        r, c = self._row_col(cells)
        self.blocked[r, c] = self.hits[r, c]
        self.edge[r, c] = True  # blocked on purpose: never reclaimed as ground
        extra = n * float(weight)
        self._count(r, c, extra, extra, stamp)

    def _count(
        self, r: np.ndarray, c: np.ndarray, hits: np.ndarray, blocked: np.ndarray, stamp: float
    ) -> None:
        """Add counts to distinct cells (bounded by ``max_hits``); update p and the record."""
        g = self.grid
        assert g is not None
        old_h, old_b = self.hits[r, c], self.blocked[r, c]
        if math.isfinite(self.max_hits):
            # scale the old counts so that old + new stays within max_hits (a new scan with
            # more than max_hits points in one cell replaces the old evidence entirely)
            room = np.maximum(self.max_hits - hits, 0.0)
            over = old_h > room
            scale = np.where(over, room / np.where(over, old_h, 1.0), 1.0)
            old_h, old_b = old_h * scale, old_b * scale
            self.ground[r, c] *= scale[:, None]
            self.level[r, c] *= scale[:, None]
        self.hits[r, c] = old_h + hits
        self.blocked[r, c] = old_b + blocked
        g.prob[r, c] = self.blocked[r, c] / self.hits[r, c]
        g.observed[r, c] = True
        g.stamp = stamp
        res = self.resolution
        x0, y0 = g.origin
        g.record(
            (
                x0 + c.min() * res,
                y0 + r.min() * res,
                x0 + (c.max() + 1) * res,
                y0 + (r.max() + 1) * res,
            )
        )

    # -- free space of tall evidence ----------------------------------------------------
    def carve(
        self, origin: np.ndarray, points: np.ndarray, traversable: np.ndarray, stamp: float = 0.0
    ) -> None:
        """One scan's rays against the tall evidence (module docstring), then this scan's
        non-traversable hits into the height ranges. Call after :meth:`add` of the same scan.

        Args:
            origin: (3,) the sensor in the map frame (z relative to the driving plane).
            points: (N, 3) the scan's map-frame hits; NaN rows (no return) are skipped.
            traversable: (N,) their classes.
        """
        if not math.isfinite(self.tall_z) or self.grid is None:
            return
        points = np.asarray(points, dtype=float)
        ok = ~np.isnan(points).any(axis=1)
        pts, trav = points[ok], np.asarray(traversable, dtype=bool)[ok]
        if len(pts) == 0:
            return
        self._carve_rays(np.asarray(origin, dtype=float), pts, stamp)
        self._remember_heights(pts[~trav])

    def _carve_rays(self, origin: np.ndarray, pts: np.ndarray, stamp: float) -> None:
        g = self.grid
        assert g is not None
        if not np.isfinite(self.z_lo).any():
            return  # no tall evidence anywhere yet
        d = pts - origin
        horiz = np.hypot(d[:, 0], d[:, 1])
        # samples along each ray from the sensor to carve_end before its hit, while the ray
        # is at or above tall_z (it descends towards the ground ahead)
        span = np.maximum(horiz - self.carve_end, 0.0)
        k = int(np.ceil(span.max() / self.carve_step)) if len(span) else 0
        if k == 0:
            return
        s = (np.arange(1, k + 1) * self.carve_step)[None, :] / np.maximum(horiz, 1e-9)[:, None]
        inside = s * horiz[:, None] <= span[:, None]
        z = origin[2] + s * d[:, 2:3]
        keep = inside & (z >= self.tall_z)
        ray, step = np.nonzero(keep)
        if len(ray) == 0:
            return
        ss = s[ray, step]
        x = origin[0] + ss * d[ray, 0]
        y = origin[1] + ss * d[ray, 1]
        zz = z[ray, step]
        rc = g.world_to_cell(np.stack([x, y], axis=1))
        ny, nx = g.shape
        in_grid = g.in_bounds(rc)
        ray, zz, rc = ray[in_grid], zz[in_grid], rc[in_grid]
        r, c = rc[:, 0], rc[:, 1]
        hit = (zz >= self.z_lo[r, c]) & (zz <= self.z_hi[r, c] + self.carve_up) & ~self.low[r, c]
        if not hit.any():
            return
        ray, r, c, x, y = ray[hit], r[hit], c[hit], x[in_grid][hit], y[in_grid][hit]
        sums = self.tall_sum[r, c]
        n_tall = sums[:, 2]
        hit = np.hypot(x - sums[:, 0] / n_tall, y - sums[:, 1] / n_tall) <= self.carve_radius
        if not hit.any():
            return
        flat = r[hit] * nx + c[hit]
        # one count per ray and cell (a ray crosses a cell in several samples)
        pairs = np.unique(ray[hit].astype(np.int64) * (ny * nx) + flat)
        cells, n = np.unique(pairs % (ny * nx), return_counts=True)
        rr, cc = np.divmod(cells, nx)
        self._count(rr, cc, self.carve_weight * n, np.zeros(len(cells)), stamp)

    def _remember_heights(self, blocked_pts: np.ndarray) -> None:
        g = self.grid
        assert g is not None
        if len(blocked_pts) == 0:
            return
        rc = g.world_to_cell(blocked_pts[:, :2])
        ok = g.in_bounds(rc)
        rc, z = rc[ok], blocked_pts[ok, 2]
        tall = z >= self.tall_z
        np.minimum.at(self.z_lo, (rc[tall, 0], rc[tall, 1]), z[tall].astype(np.float32))
        np.maximum.at(self.z_hi, (rc[tall, 0], rc[tall, 1]), z[tall].astype(np.float32))
        self.low[rc[~tall, 0], rc[~tall, 1]] = True
        idx = (rc[tall, 0], rc[tall, 1])
        np.add.at(self.tall_sum[..., 0], idx, blocked_pts[ok][tall, 0])
        np.add.at(self.tall_sum[..., 1], idx, blocked_pts[ok][tall, 1])
        np.add.at(self.tall_sum[..., 2], idx, 1.0)

    # -- extent -------------------------------------------------------------------------
    def in_cells_of(self, xy: np.ndarray, seeds: np.ndarray) -> np.ndarray:
        """(N,) bool: which of the (N, 2) points (NaN rows never) share a cell with one of
        the points ``seeds`` marks. Grows the grid to hold the points, as :meth:`add` of the
        same points would, so that cells are numbered as :meth:`add` numbers them."""
        xy = np.asarray(xy, dtype=float)
        seeds = np.asarray(seeds, dtype=bool)
        out = np.zeros(len(xy), dtype=bool)
        ok = ~np.isnan(xy).any(axis=1)
        if not (seeds & ok).any():
            return out
        key = self._cell_keys(xy[ok])
        out[ok] = np.isin(key, key[seeds[ok]])
        return out

    def _cell_keys(self, xy: np.ndarray) -> np.ndarray:
        """The flat cell numbers (row * columns + column) of (N, 2) points (no NaN, N >= 1),
        the grid grown first to hold them; :meth:`_row_col` turns them back."""
        self.cover(xy.min(axis=0), xy.max(axis=0))
        g = self.grid
        assert g is not None
        rc = g.world_to_cell(xy)
        return rc[:, 0] * g.shape[1] + rc[:, 1]

    def _row_col(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rows, columns) of flat cell numbers from :meth:`_cell_keys`."""
        assert self.grid is not None
        return np.divmod(keys, self.grid.shape[1])

    def cover(self, lo: np.ndarray, hi: np.ndarray) -> None:
        """Create or grow the grid so the box from ``lo`` to ``hi`` (x, y) lies inside."""
        if self.grid is None:
            m = self.margin
            base = OccupancyGrid.empty(
                lo[0] - m, lo[1] - m, hi[0] + m, hi[1] + m, resolution=self.resolution
            )
            self.grid = TrackedGrid(base.origin, base.resolution, base.prob, base.observed)
            self.hits = np.zeros(base.shape, dtype=np.float64)
            self.blocked = np.zeros(base.shape, dtype=np.float64)
            self.z_lo = np.full(base.shape, np.inf, dtype=np.float32)
            self.z_hi = np.full(base.shape, -np.inf, dtype=np.float32)
            self.low = np.zeros(base.shape, dtype=bool)
            self.tall_sum = np.zeros((*base.shape, 3), dtype=np.float64)
            self.ground = np.zeros((*base.shape, 3), dtype=np.float64)
            self.edge = np.zeros(base.shape, dtype=bool)
            self.level = np.zeros((*base.shape, 2), dtype=np.float64)
            return
        old = self.grid.shape
        dr, dc = self.grid.ensure_contains(lo[0], lo[1], hi[0], hi[1])
        new = self.grid.shape
        if new != old:
            pads = ((dr, new[0] - old[0] - dr), (dc, new[1] - old[1] - dc))
            self.hits = np.pad(self.hits, pads)
            self.blocked = np.pad(self.blocked, pads)
            self.z_lo = np.pad(self.z_lo, pads, constant_values=np.inf)
            self.z_hi = np.pad(self.z_hi, pads, constant_values=-np.inf)
            self.low = np.pad(self.low, pads)
            self.tall_sum = np.pad(self.tall_sum, (*pads, (0, 0)))
            self.ground = np.pad(self.ground, (*pads, (0, 0)))
            self.edge = np.pad(self.edge, pads)
            self.level = np.pad(self.level, (*pads, (0, 0)))


def cloud_to_map(cloud: PointCloud, pose: Pose2D) -> np.ndarray:
    """LMS400 points into the map frame with the pose estimate; z stays relative to the
    driving plane (the robot frame's z = 0 is the ground under the robot). NaN rows stay."""
    robot = cloud.mount.to_robot(np.asarray(cloud.points, dtype=float))
    return pose.transform_points(robot)


def sensor_in_map(cloud: PointCloud, pose: Pose2D) -> np.ndarray:
    """(3,) the cloud's sensor origin in the map frame (z above the driving plane)."""
    return pose.transform_points(cloud.mount.to_robot(np.zeros((1, 3))))[0]
