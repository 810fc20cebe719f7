"""Log-odds occupancy mapping of LMS200 scans with free-space ray tracing, for many poses.

What it is: the inverse sensor model shared by the three SLAM plugins. A scan is traced ONCE
in the robot frame (:func:`scan_samples`): every robot-frame cell a beam crosses before its
end point gives one free sample (a point on the beam in that cell, the one nearest the
return), every return one occupied sample (at the measured point). For P poses the samples
are transformed into global cells together (:func:`sample_cells`, numpy over poses x
samples), written to a :class:`~tiles.TileStore` (:func:`integrate`), and compared with each
pose's map by the map correlation of ALGORITHMS §1 eq 3-5 (:func:`map_correlation`).
:class:`SinglePoseMapper` is the one-grid mapper the baselines use.

Choices (the paper leaves them open): free samples are deduplicated in the robot frame, so a
transformed pose sees about one sample per cell (rare duplicates or holes after rotation are
accepted and filled by the next scans); a cell crossed and hit in the same scan ends occupied
(occupied samples are written last); free space stops ``free_stop`` before a return, and
further before returns at grazing incidence (``grazing_clearance``; measured: without it,
grazing beams erode walls and bias the scan matcher's heading by about 0.15° per match);
max-range beams clear free space only up to ``max_range_free`` metres, and a max-range beam
whose two neighbours have returns (a dropout) no further than the farther of them (``dropout_cut``;
measured on the recorded default course, ground_truth: building interiors cut by dropout rays
were 3.8% of the observed cells, g^b agreement 0.913 -> 0.956, and the runner's fused
map_agreement of a ground_truth run (experiments/slam.yaml, seed 1) 0.956); free samples
farther than ``thin_beyond`` from the sensor (and not in the correlation band) are kept on a
robot-frame checkerboard only, since the next scans, 0.5 m on, fill the other half (measured:
a third fewer samples on the synthetic block, so placing and writing them for 30 particles
costs a third less; ground_truth agreement on the recorded course 0.956 either way, observed
cells -1.3%); log-odds are clamped to [l_min, l_max]; a cell is observed once its log-odds
is non-zero.

What it is not: a scan matcher (:mod:`scanmatch`) or a particle filter (:mod:`rbpf_grid`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import LaserScan

from .tiles import TILE_BITS, TileStore


@dataclass(frozen=True)
class MapModel:
    """Inverse sensor model in log-odds."""

    resolution: float = 0.1  # cell edge (m)
    l_occ: float = 0.85  # log-odds added where a beam ends
    l_free: float = -0.4  # log-odds added where a beam passes
    l_min: float = -4.0  # clamp (keeps the map able to change)
    l_max: float = 4.0
    max_range_free: float = 10.0  # free space cleared along max-range beams (m); 0: none
    free_stop: float = 0.2  # free space stops this far before a return (m)
    grazing_clearance: float = 3.0  # a beam hitting a surface at incidence angle a (judged
    # from the neighbouring returns) stops clearing free_stop + clearance * res * (1/sin a - 1)
    # before its return: a beam grazing a wall would otherwise erode the wall cells it passes
    corr_band: float = 0.3  # m_local: the returns and the free cells this close before them
    thin_beyond: float = 5.0  # free samples farther than this from the sensor (m; 0: none) and
    # not in the correlation band are kept only on a checkerboard of robot-frame cells: the
    # robot moves between updates, so the next scans fill the other half
    dropout_cut: bool = True  # a max-range beam whose two neighbours have returns is a dropout:
    # it clears free space no further than the farther neighbour's return (minus free_stop);
    # its 10 m of free space would otherwise cut through the wall the neighbours hit


@dataclass(frozen=True)
class ScanSamples:
    """One scan traced in the robot frame, in cell units (metres / resolution).

    ``points`` is (S, 2): free samples first, then ``n_occ`` occupied ones; ``value`` is the
    local map m_local at each sample (0 free, 1 occupied); ``delta`` the log-odds increment.
    """

    points: np.ndarray
    value: np.ndarray
    delta: np.ndarray
    n_occ: int
    hits: np.ndarray  # (K, 2) metric return points in the robot frame (for scan matching)
    band: np.ndarray  # indices of the samples that form the local map m_local (eq 3)

    @property
    def reach(self) -> float:
        """Largest distance of a sample from the robot (cells)."""
        if not self.size:
            return 0.0
        return float(np.sqrt(np.max(np.sum(self.points.astype(float) ** 2, axis=1))))

    @property
    def size(self) -> int:
        """Number of samples."""
        return int(self.points.shape[0])


def scan_samples(scan: LaserScan, model: MapModel) -> ScanSamples:
    """Trace a scan in the robot frame: one free sample per crossed cell, and the returns.

    Args:
        scan: the LMS200 scan (NaN or non-finite ranges are treated as max range).
        model: resolution, free-space limits and the correlation band.
    """
    res = model.resolution
    ranges = np.asarray(scan.ranges, dtype=float)
    ranges = np.where(np.isfinite(ranges), ranges, scan.range_max)
    ang = scan.angles
    hit = (ranges < scan.range_max) & (ranges > 0.0)
    m = scan.mount
    dirs = np.stack([np.cos(ang + m.theta), np.sin(ang + m.theta)], axis=1)
    origin = np.array([m.x, m.y])
    ends = origin + dirs * ranges[:, None]
    stop = model.free_stop + model.grazing_clearance * res * (
        1.0 / _incidence(ends, hit, dirs) - 1.0
    )
    free_len = np.where(hit, ranges - stop, _max_range_free(ranges, hit, scan.range_max, model))
    free_len = np.clip(free_len, 0.0, None)
    hits = ends[hit]
    step = 0.5 * res
    n_steps = np.ceil(free_len / step).astype(int)
    total = int(n_steps.sum())
    free = np.zeros((0, 2))
    to_hit = np.zeros(0)
    if total:
        beam = np.repeat(np.arange(ranges.size), n_steps)
        first = np.repeat(np.cumsum(n_steps) - n_steps, n_steps)
        t = (np.arange(total) - first + 0.5) * step
        pts = origin + dirs[beam] * t[:, None]
        # robot-frame cells as indices into a scratch raster around the sensor
        # (sized by this scan's reach, int32: the raster is filled once per scan)
        reach = max(float(ranges[hit].max(initial=0.0)), float(free_len.max()))
        half = math.ceil((reach + math.hypot(m.x, m.y)) / res) + 2
        side = 2 * half + 1
        cells = np.floor(pts / res).astype(np.int32) + half
        key = cells[:, 1] * side + cells[:, 0]
        hit_cells = np.floor(hits / res).astype(np.int32) + half
        owner = np.full(side * side, -1, dtype=np.int32)
        # one point ON a beam per robot-frame cell: samples run outwards along each beam and
        # the last write wins, so it is the one nearest its beam's return
        index = np.arange(total, dtype=np.int32)
        owner[key] = index
        # a cell holding a return of this scan ends occupied: no free sample there
        owner[hit_cells[:, 1] * side + hit_cells[:, 0]] = -1
        first = np.take(owner, key) == index
        remaining = np.where(hit[beam], ranges[beam] - t, np.inf)
        if model.thin_beyond > 0.0:
            far = (t > model.thin_beyond) & (remaining > model.corr_band)
            first &= ~far | (((cells[:, 0] + cells[:, 1]) & 1) == 0)
        first_in_cell = np.flatnonzero(first)
        free = pts[first_in_cell] / res
        to_hit = remaining[first_in_cell]
    pts = np.concatenate([free, hits / res]).astype(np.float32)
    n_free, n_occ = free.shape[0], hits.shape[0]
    value = np.concatenate([np.zeros(n_free), np.ones(n_occ)]).astype(np.float32)
    delta = np.concatenate([np.full(n_free, model.l_free), np.full(n_occ, model.l_occ)])
    band = np.concatenate([np.flatnonzero(to_hit <= model.corr_band), n_free + np.arange(n_occ)])
    return ScanSamples(pts, value, delta.astype(np.float32), n_occ, hits, band)


def _max_range_free(
    ranges: np.ndarray, hit: np.ndarray, range_max: float, model: MapModel
) -> np.ndarray:
    """Free length of every beam that has no return: ``max_range_free``, or, for a dropout
    (both neighbours have returns), the farther neighbour's range minus ``free_stop``."""
    out = np.full(ranges.shape, min(model.max_range_free, range_max))
    if not model.dropout_cut or ranges.size < 3:
        return out
    drop = ~hit[1:-1] & hit[:-2] & hit[2:]
    lim = np.maximum(ranges[:-2], ranges[2:]) - model.free_stop
    out[1:-1] = np.where(drop, np.minimum(out[1:-1], lim), out[1:-1])
    return out


def _incidence(ends: np.ndarray, hit: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """sin of the angle between each beam and the surface it hit (from the neighbouring
    returns; 1 where the surface direction is unknown), floored at 0.05."""
    out = np.ones(ends.shape[0])
    if ends.shape[0] < 3:
        return out
    tangent = ends[2:] - ends[:-2]
    length = np.hypot(tangent[:, 0], tangent[:, 1])
    ok = hit[2:] & hit[:-2] & hit[1:-1] & (length > 1e-6) & (length < 3.0)
    cross = np.abs(dirs[1:-1, 0] * tangent[:, 1] - dirs[1:-1, 1] * tangent[:, 0])
    out[1:-1] = np.where(ok, cross / np.maximum(length, 1e-9), 1.0)
    return np.maximum(out, 0.05)


def sample_cells(
    samples: ScanSamples, poses: np.ndarray, resolution: float
) -> tuple[np.ndarray, np.ndarray]:
    """Global (rows, cols) of every sample for every pose, each (P, S) int32.

    Args:
        samples: the traced scan.
        poses: (P, 3) robot poses (x, y, theta) in the map frame.
        resolution: cell edge (m).
    """
    q = samples.points
    c = np.cos(poses[:, 2]).astype(np.float32)[:, None]
    s = np.sin(poses[:, 2]).astype(np.float32)[:, None]
    tx = (poses[:, 0] / resolution).astype(np.float32)[:, None]
    ty = (poses[:, 1] / resolution).astype(np.float32)[:, None]
    qx, qy = np.ascontiguousarray(q[:, 0]), np.ascontiguousarray(q[:, 1])
    a = np.multiply(c, qx)
    b = np.multiply(s, qy)
    a -= b
    a += tx
    np.floor(a, out=a)
    cols = a.astype(np.int32)
    np.multiply(s, qx, out=a)
    np.multiply(c, qy, out=b)
    a += b
    a += ty
    np.floor(a, out=a)
    return a.astype(np.int32), cols


def place(store: TileStore, samples: ScanSamples, poses: np.ndarray, res: float) -> np.ndarray:
    """Transform the samples to every pose, grow the store to fit, make the touched tiles
    private to each grid (copy on write), and return (P, S) indices into ``pool.ravel()``."""
    rows, cols = sample_cells(samples, poses, res)
    reach = samples.reach + 2.0  # cells
    r_c, c_c = poses[:, 1] / res, poses[:, 0] / res
    store.ensure_cells(
        math.floor(r_c.min() - reach), math.ceil(r_c.max() + reach),
        math.floor(c_c.min() - reach), math.ceil(c_c.max() + reach),
    )  # fmt: skip
    tiles = store.global_tiles(rows, cols)
    store.make_writable_global(tiles)
    flat = np.left_shift(rows, TILE_BITS, out=rows)
    flat += cols
    flat += np.take(store.base_table().reshape(-1), tiles)
    return flat


def integrate(
    store: TileStore,
    flat: np.ndarray,
    samples: ScanSamples,
    model: MapModel,
    stamp: float | None = None,
) -> None:
    """Add the scan's log-odds to every grid at its pose (``flat`` from :func:`place`); with
    ``stamp`` and a stamped store, every cell the scan observes keeps the least stamp it was
    observed at (when the cell was first seen, free or occupied)."""
    pool = store.pool.reshape(-1)
    new = np.take(pool, flat)
    new += samples.delta[None, :]
    np.clip(new, model.l_min, model.l_max, out=new)
    # duplicates: the last write wins, and occupied samples come last
    pool[flat.ravel()] = new.ravel()
    if stamp is not None and store.stamps is not None:
        stamps = store.stamps.reshape(-1)
        cells = flat.ravel()
        stamps[cells] = np.minimum(np.take(stamps, cells), np.float32(stamp))


def map_correlation(
    store: TileStore,
    flat: np.ndarray,
    samples: ScanSamples,
    min_overlap: int = 20,
    unseen_returns: bool = False,
) -> np.ndarray:
    """ALGORITHMS §1 eq 3-4: correlation ρ of each particle's map with the scan's local map.

    The local map m_local is the scan's returns (1) and the free cells within
    ``MapModel.corr_band`` before them (0), at the particle's pose; the overlap is the part of
    it the particle's map has observed; m is the map's occupancy probability there, m̄ the
    mean of both maps over the overlap. Returns (P,) ρ in [-1, 1]; NaN where the overlap has
    fewer than ``min_overlap`` cells or either map has no variance over it.

    ``unseen_returns`` True also counts the scan's returns whose cell the particle's map has
    not observed, at the prior 0.5. Left out (the default), a return turned behind a wall,
    into cells a facade's front never lets the laser see, costs nothing, while one turned into
    the street in front costs correlation: the weights favour poses turned towards the
    facades. Measured: turning 0.02 rad towards a lone facade raised ρ by 0.013 (away: -0.41;
    counted: -0.18 and -0.44), and replayed in rbpf_grid with 0.3 m updates (narrow world,
    seed 1) the best particle's heading crept 1.2° in 150 s (under 0.1° counted). Not the
    default: with 0.5 m updates counting raised the recorded default course's ATE on 3 of 5
    filter seeds (0.27-0.38 m against 0.15-0.16).
    """
    lo = store.pool.reshape(-1)[flat[:, samples.band]]
    mask = lo != 0.0
    if unseen_returns:
        mask |= (samples.value[samples.band] > 0.5)[None, :]
    m = np.where(mask, 1.0 / (1.0 + np.exp(-lo)), 0.0)
    ml = np.where(mask, samples.value[samples.band][None, :], 0.0)
    n = mask.sum(axis=1).astype(float)
    sm, sl = m.sum(axis=1), ml.sum(axis=1)
    smm, sml = (m * m).sum(axis=1), (m * ml).sum(axis=1)
    sll = sl  # ml is 0 or 1
    with np.errstate(invalid="ignore", divide="ignore"):
        mbar = (sm + sl) / (2.0 * n)
        cov = sml - mbar * (sm + sl) + n * mbar**2
        vm = smm - 2.0 * mbar * sm + n * mbar**2
        vl = sll - 2.0 * mbar * sl + n * mbar**2
        rho = cov / np.sqrt(vm * vl)
    bad = (n < min_overlap) | ~(vm > 1e-9) | ~(vl > 1e-9) | ~np.isfinite(rho)
    return np.where(bad, np.nan, rho)


class SinglePoseMapper:
    """One log-odds grid built at externally given poses (odometry or ground truth).

    Args:
        model: the inverse sensor model.
    """

    def __init__(self, model: MapModel) -> None:
        self.model = model
        self.store = TileStore(1)
        self.grid: OccupancyGrid | None = None
        self._shown: np.ndarray | None = None

    def add_scan(self, scan: LaserScan, pose: Pose2D, stamp: float) -> OccupancyGrid:
        """Integrate ``scan`` taken at ``pose`` and return the (in-place updated) grid."""
        samples = scan_samples(scan, self.model)
        if samples.size:
            poses = np.array([[pose.x, pose.y, pose.theta]])
            flat = place(self.store, samples, poses, self.model.resolution)
            integrate(self.store, flat, samples, self.model)
        return self.render(stamp)

    def render(self, stamp: float) -> OccupancyGrid:
        """The grid as probabilities with its observed mask."""
        if self.store.table.shape[1] == 0:
            self.store.ensure_cells(0, 0, 0, 0)
        self.grid, self._shown = self.store.render(0, self.grid, self._shown, self.model.resolution)
        self.store.clear_written()
        self.grid.stamp = stamp
        return self.grid
