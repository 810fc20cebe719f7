"""Revisits in rbpf_grid: the scan matched against the OLD part of a particle's map.

What it is: the loop-closing help of issue 14 item 2. Every particle's map keeps, per cell, the
distance the filter had travelled when the cell was first hit (a stamped
:class:`~tiles.TileStore`, copied on write with its tile, so each lineage has its own). Cells
first hit more than ``age`` metres ago are the map's old part. On every update:

1. :class:`Drift` grows the uncertainty of the robot's pose against the old map by the
   odometry's noise over the update (variances per metre along and across the motion, of the
   heading per metre and per radian turned, rotated into the map frame);
2. :func:`match_old` looks for a revisit: if enough of the scan's returns, at the predicted
   pose, lie within the drift's window of old cells of the best particle's map, it searches
   the pose on a likelihood field of the old cells ONLY, over an anisotropic window of
   ``sigmas`` standard deviations along the drift covariance's principal axes (a plain
   facade leaves the along-track error large, so the window is long along it and narrow
   across), then refines by Gauss-Newton on the fine field; the information of the fit is the
   negative Hessian of its per-beam log-likelihood (numerical, so a direction the old map
   does not constrain, along a plain wall, has none), tempered by ``info_scale``;
3. the caller (rbpf_grid) fuses the old-map fit with the local match in information form,
   x = x_loc + (P⁻¹ + I)⁻¹ I (x_old - x_loc), rejects it when the Mahalanobis distance of the
   innovation under P + I⁻¹ exceeds ``gate`` (aliasing), and shrinks the drift to
   (P⁻¹ + I)⁻¹;
4. :func:`old_log_likelihood` scores every particle's pose on its OWN old cells (the
   likelihood field with outliers, per beam, over a temperature): on a revisit it joins the
   weights, so particles whose map disagrees with the revisited part lose weight and are
   dropped at the next resampling.

Why the old part only: on a revisit the last metres' cells were mapped at the drifted pose,
and a match against the whole map follows them; the old cells are the loop's first pass.
Why a window scaled by the drift: the error against the old map grows with the distance
driven since the area was last matched (along a plain facade only the corners correct it),
so a fixed window is either too small at the first revisit or needlessly wide afterwards.
Like GMapping, this keeps to one particle filter (no pose graph); like Cartographer's and
slam_toolbox's loop-closure searches, the window is a correlative search on a coarse field
refined on a fine one, but it is bounded by the drift's covariance, not a fixed radius.

What it is not: a pose-graph back end (the map drawn on the first pass is kept as drawn;
what a revisit corrects is the pose from there on), nor the local scan matcher
(:mod:`scanmatch`). It reads only scans, odometry and the particles' maps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from .scanmatch import MatchParams, _Field
from .tiles import TileStore

PRE_POINTS = 4
"""Points checked on each beam before its return (at 1..4 times ``pre`` off the surface): a
beam that passed an old wall ends behind it for any shift up to the window's."""


HESSIAN_POINTS = 150
"""Returns the information is computed on."""


@dataclass(frozen=True)
class RevisitParams:
    """Settings of the revisit match."""

    age: float = 50.0  # cells first hit more than this many metres of travel ago are old
    # (more than the LMS200 sees ahead along one street, so a street being explored is new)
    match_range: float = 20.0  # returns closer than this are matched (m); 30 (a cross
    # street's facades at a plain street's end) gave a plain corridor's end a pull along it
    # (grazing returns: their points before the return are placed from a noisy incidence)
    radius: float = 3.0  # a revisit: the robot within this of where it was ``age`` metres ago
    after: float = 5.0  # the old part: cells first hit up to this far past the earliest pass
    # within ``radius`` (m of travel); later cells, seen from afar on the way back, carry the
    # drift that the revisit is to correct
    min_fraction: float = 0.3  # a revisit: at least this share of returns near old cells
    near: float = 0.3  # "near": within the window plus this of an old cell (m)
    min_cells: int = 20  # fewer old occupied cells in the window: no revisit
    var_along: float = 1e-3  # drift variance growth along the motion (m² per m)
    var_lateral: float = 1e-4  # across it (m² per m)
    var_theta: float = 1e-6  # heading (rad² per m)
    var_turn: float = 1e-4  # heading (rad² per rad turned)
    sigmas: float = 3.0  # the window's half-width in standard deviations
    window_xy: tuple[float, float] = (0.15, 1.5)  # its half-width's floor and cap (m)
    window_theta: tuple[float, float] = (0.01, 0.12)  # (rad)
    step_xy: float = 0.1  # search step (m)
    step_theta: float = 0.01  # (rad)
    sigma: float = 0.1  # fine field width (m)
    sigma_coarse: float = 0.2  # search field width (m)
    outlier: float = 0.05  # ε of the per-beam likelihood log(ε + (1 - ε) f)
    on_wall: float = 0.07  # a return this close to an old wall cell's centre is on it (f = 1),
    # and so is a return in a cell the old part never observed: then the end of the old part
    # of a plain facade does not pull the scan along it (unobserved cells at f 0.5 gained 15
    # nats a metre sliding the returns beyond its end onto observed wall; at 0.95, below a
    # Gaussian wall's 0.96-1, still 1 nat a metre, and fused every update that carried the
    # pose 1.4 m along; above it, the pull reversed)
    info_scale: float = 0.05  # the returns' information times this (they are not independent)
    min_inliers: float = 0.3  # the fit needs this share of returns on old cells (f > 0.5)
    gate: float = 16.3  # Mahalanobis gate of the innovation (χ², 3 dof, 99.9%)
    temperature: float = 20.0  # the particles' old-map log-likelihood over this joins weights
    pre: float = 0.5  # a return whose beam, this far before it, is on an old wall went through
    # the wall: disagreement (behind a wall is never observed, so the unobserved-is-on-a-wall
    # rule alone would let a scan slide through a cross wall ahead)


@dataclass(frozen=True)
class OldMatch:
    """The pose fitted to the old cells, its information (3 x 3, map frame), the share of
    returns near old cells at the prediction, and the field it was fitted on."""

    pose: np.ndarray
    info: np.ndarray
    fraction: float
    field: _Field
    points: np.ndarray


class Trail:
    """Where the robot was (the filter's pose per update) and the distance travelled then."""

    def __init__(self) -> None:
        self._xy: list[tuple[float, float]] = []
        self._at: list[float] = []

    def add(self, x: float, y: float, travelled: float) -> None:
        """Append one update's pose."""
        self._xy.append((x, y))
        self._at.append(travelled)

    def revisits(self, x: float, y: float, now: float, p: RevisitParams) -> float | None:
        """The distance travelled at the earliest pass within ``radius`` of (x, y) among the
        poses of ``age`` metres ago or more (None: not a revisit)."""
        old = int(np.searchsorted(np.asarray(self._at), now - p.age, side="right"))
        if old == 0:
            return None
        xy = np.asarray(self._xy[:old])
        near = np.flatnonzero((xy[:, 0] - x) ** 2 + (xy[:, 1] - y) ** 2 <= p.radius**2)
        return float(self._at[int(near[0])]) if near.size else None


class Drift:
    """The pose's uncertainty against the old map (3 x 3 covariance, map frame), grown by the
    odometry's noise and shrunk by old-map fits."""

    def __init__(self, p: RevisitParams) -> None:
        self.p = p
        self.cov = np.diag([1e-4, 1e-4, 1e-6])

    def grow(self, heading: float, trans: float, turn: float) -> None:
        """Add one update's noise: ``trans`` metres and ``turn`` radians at ``heading``."""
        p = self.p
        c, s = math.cos(heading), math.sin(heading)
        rot = np.array([[c, -s], [s, c]])
        q = rot @ np.diag([p.var_along * trans, p.var_lateral * trans]) @ rot.T
        self.cov[:2, :2] += q
        self.cov[2, 2] += p.var_theta * trans + p.var_turn * abs(turn)

    def window(self) -> tuple[np.ndarray, np.ndarray, float]:
        """The search window: principal axes (2 x 2, columns), their half-widths (m) and the
        heading half-width (rad)."""
        p = self.p
        val, vec = np.linalg.eigh(self.cov[:2, :2])
        half = np.clip(p.sigmas * np.sqrt(np.maximum(val, 0.0)), *p.window_xy)
        th = float(np.clip(p.sigmas * math.sqrt(max(self.cov[2, 2], 0.0)), *p.window_theta))
        return vec, half, th

    def fuse(self, x_loc: np.ndarray, fit: OldMatch) -> np.ndarray | None:
        """The local pose corrected by the old-map fit (information form), or None when the
        fit fails the gate; shrinks the drift when it passes."""
        r = fit.pose - x_loc
        r[2] = (r[2] + math.pi) % (2 * math.pi) - math.pi
        info = fit.info
        post = np.linalg.inv(np.linalg.inv(self.cov) + info)
        # (P + I⁻¹)⁻¹ = I - I (P⁻¹ + I)⁻¹ I (Woodbury): no inverse of a singular I
        maha = float(r @ (info - info @ post @ info) @ r)
        if maha > self.p.gate:
            return None
        self.cov = 0.5 * (post + post.T)
        out = x_loc + post @ info @ r
        out[2] = (out[2] + math.pi) % (2 * math.pi) - math.pi
        return out


def _returns(hits: np.ndarray, mp: MatchParams, reach: float) -> np.ndarray:
    near = hits[np.hypot(hits[:, 0], hits[:, 1]) < reach]
    if near.shape[0] > mp.max_points:
        near = near[np.linspace(0, near.shape[0] - 1, mp.max_points).astype(int)]
    return near


def _world(pts: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(x[2]), math.sin(x[2])
    return c * pts[:, 0] - s * pts[:, 1] + x[0], s * pts[:, 0] + c * pts[:, 1] + x[1]


class _OldField:
    """The likelihood of returns on the old part: ``field.fine`` / ``.coarse`` are the old
    walls' fields with 1 on a wall and in cells the old part never observed; ``wall`` is the
    fine field of the old walls alone, read just before each return (a beam that ends behind
    an old wall passed through it)."""

    def __init__(self, field: _Field, wall: np.ndarray, pre: float) -> None:
        self.field, self.wall, self.pre = field, wall, pre

    def before(self, pts: np.ndarray) -> np.ndarray:
        """(PRE_POINTS, K, 2): points 1, 2, ... times ``pre`` metres off the surface before
        each return, towards the robot (robot frame): along the beam by that over the sine of
        its incidence (from the neighbouring returns), so that a beam grazing a wall is not
        read as passing it."""
        r = np.hypot(pts[:, 0], pts[:, 1])
        # no surface known (an end of the scan, or neighbours far apart): no check (the
        # point is put at the robot, which is never in a wall)
        sin = np.zeros(r.shape)
        if pts.shape[0] >= 3:
            tangent = pts[2:] - pts[:-2]
            length = np.hypot(tangent[:, 0], tangent[:, 1])
            ok = (length > 1e-6) & (length < 1.0 + 0.2 * r[1:-1])
            cross = np.abs(pts[1:-1, 0] * tangent[:, 1] - pts[1:-1, 1] * tangent[:, 0])
            sin[1:-1] = np.where(ok, cross / np.maximum(length * r[1:-1], 1e-9), 0.0)
        out = []
        for k in range(1, PRE_POINTS + 1):
            back = np.where(sin > 0.05, k * self.pre / np.maximum(sin, 0.05), r)
            out.append(pts * (np.maximum(r - back, 0.0) / np.maximum(r, 1e-9))[:, None])
        return np.stack(out)

    def _cells(self, wx: np.ndarray, wy: np.ndarray, shape) -> tuple[np.ndarray, ...]:
        f = self.field
        rows = np.floor(wy / f.res).astype(np.int64) - f.r0
        cols = np.floor(wx / f.res).astype(np.int64) - f.c0
        ok = (rows >= 0) & (cols >= 0) & (rows < shape[0]) & (cols < shape[1])
        return np.where(ok, rows, 0), np.where(ok, cols, 0), ok

    def values(self, pts: np.ndarray, pre: np.ndarray, x: np.ndarray) -> np.ndarray:
        """v per return at pose ``x``: the fine field at the return times one minus the old
        walls' field just before it."""
        on = self.field.sample(*_world(pts, x))[0]
        through = np.zeros(on.shape)
        for q in pre:
            r, c, ok = self._cells(*_world(q, x), self.wall.shape)
            through = np.maximum(through, np.where(ok, self.wall[r, c], 0.0))
        return on * (1.0 - through)

    def loglik(self, pts: np.ndarray, pre: np.ndarray, x: np.ndarray, eps: float) -> float:
        """Σ log(ε + (1 - ε) v) at pose ``x``."""
        return float(np.log(eps + (1.0 - eps) * self.values(pts, pre, x)).sum())


def _information(
    of: _OldField, pts: np.ndarray, pre: np.ndarray, x: np.ndarray, p: RevisitParams
) -> np.ndarray:
    """The negative Hessian of the per-beam log-likelihood at ``x`` (central differences),
    its negative eigenvalues dropped, times ``info_scale``."""
    h = np.array([0.1, 0.1, 0.01])  # a cell: the field is flat on a wall
    if pts.shape[0] > HESSIAN_POINTS:  # 19 evaluations: on evenly spread returns, rescaled
        idx = np.linspace(0, pts.shape[0] - 1, HESSIAN_POINTS).astype(int)
        scale = pts.shape[0] / HESSIAN_POINTS
        return scale * _information(of, pts[idx], pre[:, idx], x, p)

    def ll(y: np.ndarray) -> float:
        return of.loglik(pts, pre, y, p.outlier)

    hess = np.zeros((3, 3))
    f0 = ll(x)
    e = np.eye(3) * h
    for i in range(3):
        hess[i, i] = (ll(x + e[i]) - 2 * f0 + ll(x - e[i])) / h[i] ** 2
        for j in range(i + 1, 3):
            num = ll(x + e[i] + e[j]) - ll(x + e[i] - e[j]) - ll(x - e[i] + e[j])
            hess[i, j] = hess[j, i] = (num + ll(x - e[i] - e[j])) / (4 * h[i] * h[j])
    val, vec = np.linalg.eigh(-hess)
    return (vec * np.maximum(val, 0.0)) @ vec.T * p.info_scale


def _grid_scores(
    of: _OldField, pts, pre, x0, off, thetas, raster: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Mean v (nearest cells of ``raster`` at the returns) over offsets (M, 2) x headings:
    (scores (T, M))."""
    out = np.empty((thetas.size, off.shape[0]))
    for i, th in enumerate(thetas):
        x = np.array([x0[0], x0[1], th])
        wx, wy = _world(pts, x)
        r, c, ok = of._cells(wx[None, :] + off[:, 0:1], wy[None, :] + off[:, 1:2], raster.shape)
        on = np.where(ok, raster[r, c], 0.0)
        through = np.zeros(on.shape)
        for q in pre:
            bx, by = _world(q, x)
            r, c, ok = of._cells(
                bx[None, :] + off[:, 0:1], by[None, :] + off[:, 1:2], of.wall.shape
            )
            through = np.maximum(through, np.where(ok, of.wall[r, c], 0.0))
        out[i] = (on * (1.0 - through)).mean(axis=1)
    return out, thetas


def _search(
    of: _OldField,
    pts: np.ndarray,
    pre: np.ndarray,
    x0: np.ndarray,
    drift: Drift,
    p: RevisitParams,
) -> np.ndarray:
    """Correlative search on the coarse field over the drift's window, then on the fine one
    over a step around the best (nearest cells; ties, along a plain wall, go to the
    prediction)."""
    axes, half, th_half = drift.window()
    ka = np.arange(-math.floor(half[0] / p.step_xy), math.floor(half[0] / p.step_xy) + 1)
    kb = np.arange(-math.floor(half[1] / p.step_xy), math.floor(half[1] / p.step_xy) + 1)
    a, b = (g.ravel() * p.step_xy for g in np.meshgrid(ka, kb))
    off = a[:, None] * axes[:, 0] + b[:, None] * axes[:, 1]  # (M, 2)
    kt = math.floor(th_half / p.step_theta)
    thetas = x0[2] + np.arange(-kt, kt + 1) * p.step_theta
    scores, _ = _grid_scores(of, pts, pre, x0, off, thetas, of.field.coarse)
    scores -= 1e-3 * (np.hypot(a / half[0], b / half[1])[None, :]
                      + (np.abs(thetas - x0[2]) / th_half)[:, None])  # fmt: skip
    t, m = np.unravel_index(int(np.argmax(scores)), scores.shape)
    best = np.array([x0[0] + off[m, 0], x0[1] + off[m, 1], thetas[t]])
    fine = np.arange(-2, 3) * (p.step_xy / 4)
    fx, fy = (g.ravel() for g in np.meshgrid(fine, fine))
    f_off = np.stack([fx, fy], axis=1)
    f_th = best[2] + np.arange(-2, 3) * (p.step_theta / 4)
    scores, _ = _grid_scores(of, pts, pre, best, f_off, f_th, of.field.fine)
    scores -= 1e-4 * (np.hypot(fx, fy)[None, :] + np.abs(f_th - best[2])[:, None] * 10.0)
    t, m = np.unravel_index(int(np.argmax(scores)), scores.shape)
    return np.array([best[0] + f_off[m, 0], best[1] + f_off[m, 1], f_th[t]])


def _old_field(
    old: np.ndarray, seen: np.ndarray, r0: int, c0: int, res: float, p: RevisitParams
) -> tuple[_Field, np.ndarray]:
    """The fields of the old walls, flat (1) within ``on_wall`` of a wall and in cells the old
    part never observed, falling off as Gaussians beyond (fine, coarse); and the fine one
    without the unobserved cells (the walls alone)."""
    d = np.maximum(distance_transform_edt(~old) * res - p.on_wall, 0.0)
    wall = np.exp(-(d * d) / (2.0 * p.sigma**2)).astype(np.float32)
    field = _Field.__new__(_Field)
    field.r0, field.c0, field.res = r0, c0, res
    field.fine = np.where(seen, wall, np.float32(1.0))
    coarse = np.exp(-(d * d) / (2.0 * p.sigma_coarse**2)).astype(np.float32)
    field.coarse = np.where(seen, coarse, np.float32(1.0))
    return field, wall


def match_old(
    store: TileStore,
    grid: int,
    res: float,
    hits: np.ndarray,
    predicted: np.ndarray,
    before: float,
    drift: Drift,
    p: RevisitParams,
    mp: MatchParams,
) -> OldMatch | None:
    """Fit the scan to the old cells of grid ``grid`` near ``predicted`` (x, y, θ).

    Args:
        store: the particles' stamped grids.
        grid: the particle whose map is matched (the best).
        res: cell edge (m).
        hits: the scan's returns (K, 2), robot frame.
        predicted: where the caller's local match (or the odometry) puts the robot.
        before: the old part is the cells first hit at or before this distance travelled (m;
            the stamps' unit).
        drift: the uncertainty against the old map (sets the window).
        p: settings; ``mp`` the scan matcher's (range, returns, occupancy threshold).

    Returns:
        The fit, or None when this is no revisit (too few returns near old cells) or the fit
        is poor.
    """
    pts = _returns(hits, mp, p.match_range)
    if pts.shape[0] < mp.min_points:
        return None
    _, half, th_half = drift.window()
    wx, wy = _world(pts, predicted)
    reach = float(np.hypot(pts[:, 0], pts[:, 1]).max()) * th_half
    margin = float(half.max()) + reach + 1.0
    r0, r1 = math.floor((wy.min() - margin) / res), math.floor((wy.max() + margin) / res)
    c0, c1 = math.floor((wx.min() - margin) / res), math.floor((wx.max() + margin) / res)
    lo = store.window(grid, r0, r1, c0, c1)
    seen = store.window(grid, r0, r1, c0, c1, stamps=True) <= before
    old = (lo > mp.occ_logodds) & seen
    if np.count_nonzero(old) < p.min_cells:
        return None
    field, wall = _old_field(old, seen, r0, c0, res, p)
    of = _OldField(field, wall, p.pre)
    # a revisit: returns within the window of old cells (the coarse field there is above
    # exp(-d²/2σc²) at d = window + near)
    d = float(half.max()) + p.near
    rows = np.floor(wy / res).astype(np.int64) - r0
    cols = np.floor(wx / res).astype(np.int64) - c0
    near = (field.coarse[rows, cols] > math.exp(-(d * d) / (2.0 * p.sigma_coarse**2))) & seen[
        rows, cols
    ]
    fraction = float(np.mean(near))
    if fraction < p.min_fraction:
        return None
    pre = of.before(pts)
    fit = _search(of, pts, pre, predicted, drift, p)
    if np.mean(of.values(pts, pre, fit) > 0.5) < p.min_inliers:
        return None
    return OldMatch(fit, _information(of, pts, pre, fit, p), fraction, field, pts)


def old_log_likelihood(
    store: TileStore,
    res: float,
    hits: np.ndarray,
    poses: np.ndarray,
    before: float,
    p: RevisitParams,
    mp: MatchParams,
    points: int = 80,
) -> np.ndarray:
    """Every particle's per-beam log-likelihood of the scan on its OWN old cells, over the
    temperature (P,): the likelihood field with outliers, Σ log(ε + (1 - ε) f), f from the
    occupied cells first hit at or before ``before`` (nearest 5 x 5 cells)."""
    pts = _returns(hits, mp, p.match_range)
    if pts.shape[0] > points:
        pts = pts[np.linspace(0, pts.shape[0] - 1, points).astype(int)]
    n, k = poses.shape[0], pts.shape[0]
    c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
    qx = c * pts[None, :, 0] - s * pts[None, :, 1] + poses[:, 0:1]
    qy = s * pts[None, :, 0] + c * pts[None, :, 1] + poses[:, 1:2]
    off = np.arange(-2, 3)
    dr, dc = (a.ravel() for a in np.meshgrid(off, off, indexing="ij"))
    r = np.floor(qy / res).astype(np.int64)[:, :, None] + dr
    col = np.floor(qx / res).astype(np.int64)[:, :, None] + dc
    lo = store.gather(r.reshape(n, -1), col.reshape(n, -1)).reshape(n, k, -1)
    st = store.gather(r.reshape(n, -1), col.reshape(n, -1), stamps=True).reshape(n, k, -1)
    seen = st <= before
    old = (lo > mp.occ_logodds) & seen
    ex = qx[:, :, None] - (col + 0.5) * res
    ey = qy[:, :, None] - (r + 0.5) * res
    g = np.exp(-(ex * ex + ey * ey) / (2.0 * p.sigma**2)) * old
    f = 1.0 - np.exp(-g.sum(axis=2))
    # on a wall, or in a cell the old part never observed: 1 (as in match_old)
    f = np.where(seen[:, :, dr.size // 2], np.minimum(f / 0.9, 1.0), 1.0)
    # returns with no old cell near them at any particle's pose say nothing: left out (for
    # every particle alike, so that missing the old map is not free)
    seen = old.any(axis=2).any(axis=0)
    ll = (np.log(p.outlier + (1.0 - p.outlier) * f) * seen).sum(axis=1)
    return ll / p.temperature
