"""Scan matching of one LMS200 scan against one log-odds map (the best particle's).

What it is: a likelihood-field matcher. The map's occupied cells (log-odds above a
threshold) in a window around the predicted scan (its returns' bounding box plus 1 m) are
turned into a distance field with ``scipy.ndimage.distance_transform_edt``; a scan pose
scores the mean of exp(-d²/2σ²) over its returns. From the predicted pose a Gauss-Newton
refinement (bilinear field and gradient, Levenberg damping, and a weak pull towards the
prediction so that directions the scan leaves unconstrained — along a featureless street —
follow the odometry) runs, and once more without the pull: if that fits clearly better
(``fault_margin``) the odometry was wrong and the unpulled pose wins. If the score stays
below ``accept`` (or the caller says the odometry jumped), a correlative search over a wide
window (±``window_xy``, ±``window_theta``, on a field built over a window widened to match)
with a wider field (σ_coarse) finds the basin and Gauss-Newton refines from there without the
pull (this is what recovers a wheel slip). With ``heading_margin`` the fit is also run with
only the heading pull released, and wins by that margin. A result below ``min_score`` is
rejected (the caller keeps the odometry). Measured precision against a map built at the true
poses (0.1 m cells, tests/test_slam_scanmatch.py): about 3 cm and 0.2°, limited by the cell
size.
Trimming (``trim``: returns whose field value is under it leave the Gauss-Newton steps) is
off: measured on the recorded default course (rbpf_grid, filter seeds 0-3) trim 0.1 and 0.2
raised the ATE (mean 0.63 and 0.67 m against 0.37 m). Tried and not kept: Gauss-Newton on the
capped point-to-obstacle distances, Σ min(d, 0.3 m)²/σ², instead of Σ (1 - f)². Near the fit
(1 - f)² grows as d⁴, so the pull towards the odometry wins corrections of a centimetre or two
and the pose follows the odometry along a street; the distances are quadratic there. On
bench/bench_slam.py's recording that took rbpf_grid from 0.324 to 0.135 m (with the pulls
0.015 m / 0.02 rad; filter seeds 0-9 0.107-0.206 m), but on the 36 closed-loop course-check
streams of bench/bench_slam_streams.py it doubled the mean (0.394 against 0.195 m, 12 streams
over 0.3 m against 4), and live 4 of the 36 course checks ended stuck and 3 collided (the
defaults then, rbpf-grid-coarse now: 1 stuck, none collided).

What it is not: a particle filter; it is called once per filter update, not per particle
(ALGORITHMS §1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.ndimage import distance_transform_edt

from ace_bt.geometry import Pose2D

from .tiles import TileStore


@dataclass(frozen=True)
class MatchParams:
    """Scan-matcher settings."""

    match_range: float = 20.0  # use returns closer than this (m)
    max_points: int = 150  # subsample returns to at most this many
    min_points: int = 15  # fewer usable returns or map obstacles: no matching
    occ_logodds: float = 0.5  # map cells above this log-odds are obstacles
    sigma: float = 0.1  # fine likelihood-field width (m)
    sigma_coarse: float = 0.25  # field width for the wide search (m)
    iterations: int = 12  # Gauss-Newton iterations
    accept: float = 0.5  # score under which the wide search runs
    min_score: float = 0.3  # score under which the result is rejected
    window_xy: float = 0.7  # wide search half-width (m)
    window_theta: float = 0.26  # wide search half-angle (rad)
    step_xy: float = 0.1  # wide search translation step (m)
    step_theta: float = 0.02  # wide search rotation step (rad)
    prior_xy: float = 0.02  # scale of the pull towards the odometry prediction (m)
    prior_theta: float = 0.05  # the same for heading (rad)
    fault_margin: float = 0.05  # score gain that overrides the pull (odometry fault)
    heading_margin: float = 0.0  # score gain by which a fit with the heading pull released (the
    # position pull kept) overrules the pulled fit; 0: off. A firm heading pull otherwise keeps
    # an excursion of the odometry's heading noise (SPEC's α2 δtrans is about 0.15° per 20 Hz
    # step and rotation) in the pose, and the map is built turned from there on
    wide_margin: float = 0.0  # the wide search's fit replaces the local one only when it
    # scores this much better
    trim: float = 0.0  # from the third Gauss-Newton iteration on, returns whose field value is
    # below this are left out (outliers: a pedestrian's legs), if at least half remain; 0: off


@dataclass(frozen=True)
class MatchResult:
    """The matched pose, its score (mean field value, 0..1) and how it was found; with the
    field and the returns it was matched on, so other poses can be refined on them
    (:func:`refine_poses`)."""

    pose: Pose2D
    score: float
    method: str  # "local" | "unpulled" (odometry overridden) | "heading" (its heading) | "wide"
    field: _Field | None = None
    points: np.ndarray | None = None


class _Field:
    """Likelihood fields over a cell window whose cell (0, 0) is global cell (r0, c0)."""

    def __init__(
        self, lo: np.ndarray, r0: int, c0: int, res: float, p: MatchParams, coarse: bool
    ) -> None:
        occ = lo > p.occ_logodds
        d = distance_transform_edt(~occ) * res
        if coarse:  # only the wide search needs it
            self.coarse = np.exp(-(d**2) / (2 * p.sigma_coarse**2)).astype(np.float32)
        self.fine = np.exp(-(d**2) / (2 * p.sigma**2)).astype(np.float32)
        self.r0, self.c0, self.res = r0, c0, res

    def sample(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """Bilinear fine field and its metric gradient at map points (0 outside)."""
        f = self.fine
        u = x / self.res - self.c0 - 0.5
        v = y / self.res - self.r0 - 0.5
        j0, i0 = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
        ok = (i0 >= 0) & (j0 >= 0) & (i0 < f.shape[0] - 1) & (j0 < f.shape[1] - 1)
        i0, j0 = np.where(ok, i0, 0), np.where(ok, j0, 0)
        a, b = u - j0, v - i0
        f00, f01, f10, f11 = f[i0, j0], f[i0, j0 + 1], f[i0 + 1, j0], f[i0 + 1, j0 + 1]
        val = (1 - a) * (1 - b) * f00 + a * (1 - b) * f01 + (1 - a) * b * f10 + a * b * f11
        gx = ((1 - b) * (f01 - f00) + b * (f11 - f10)) / self.res
        gy = ((1 - a) * (f10 - f00) + a * (f11 - f01)) / self.res
        return np.where(ok, val, 0.0), np.where(ok, gx, 0.0), np.where(ok, gy, 0.0)


def _score(field: _Field, pts: np.ndarray, pose: np.ndarray) -> float:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    wx = c * pts[:, 0] - s * pts[:, 1] + pose[0]
    wy = s * pts[:, 0] + c * pts[:, 1] + pose[1]
    return float(field.sample(wx, wy)[0].mean())


def _refine(
    field: _Field, pts: np.ndarray, pose: np.ndarray, p: MatchParams, prior: np.ndarray
) -> np.ndarray:
    """Gauss-Newton on Σ (1 - f)² + n·0.01·|ξ - prior|²_Σ (a weak pull towards the odometry
    prediction ``prior``, so that directions the scan does not constrain — along a straight
    street — follow the odometry instead of drifting), Levenberg-damped."""
    x = pose.astype(float).copy()
    px, py = pts[:, 0], pts[:, 1]
    w = 0.01 * pts.shape[0] / np.array([p.prior_xy, p.prior_xy, p.prior_theta]) ** 2
    for it in range(p.iterations):
        c, s = math.cos(x[2]), math.sin(x[2])
        wx, wy = c * px - s * py + x[0], s * px + c * py + x[1]
        f, gx, gy = field.sample(wx, wy)
        jac = np.stack([gx, gy, gx * (-s * px - c * py) + gy * (c * px - s * py)], axis=1)
        if p.trim > 0.0 and it >= 2:
            keep = f >= p.trim
            if 2 * np.count_nonzero(keep) >= f.size:
                jac, f = jac[keep], f[keep]
        h = jac.T @ jac + np.diag(w)
        h += np.diag(np.diag(h)) * 0.1
        dx = x - prior
        dx[2] = (dx[2] + math.pi) % (2 * math.pi) - math.pi
        step = np.linalg.solve(h, jac.T @ (1.0 - f) - w * dx)
        step[:2] = np.clip(step[:2], -0.2, 0.2)
        step[2] = np.clip(step[2], -0.1, 0.1)
        x += step
        if abs(step[0]) + abs(step[1]) < 1e-4 and abs(step[2]) < 1e-4:
            break
    return x


def refine_poses(
    field: _Field, pts: np.ndarray, poses: np.ndarray, p: MatchParams, iterations: int
) -> np.ndarray:
    """A few Gauss-Newton steps of many poses (P, 3) at once on one field: the cost of
    :func:`_refine`, each pose pulled towards where it started (so directions the scan leaves
    unconstrained keep their spread). Returns the refined (P, 3) poses."""
    x = poses.astype(float).copy()
    px, py = pts[None, :, 0], pts[None, :, 1]
    w = 0.01 * pts.shape[0] / np.array([p.prior_xy, p.prior_xy, p.prior_theta]) ** 2
    for _ in range(iterations):
        c, s = np.cos(x[:, 2:3]), np.sin(x[:, 2:3])
        wx, wy = c * px - s * py + x[:, 0:1], s * px + c * py + x[:, 1:2]
        f, gx, gy = (a.reshape(wx.shape) for a in field.sample(wx.ravel(), wy.ravel()))
        jac = np.stack([gx, gy, gx * (-s * px - c * py) + gy * (c * px - s * py)], axis=2)
        h = np.einsum("pni,pnj->pij", jac, jac) + np.diag(w)
        h += np.einsum("pii->pi", h)[:, :, None] * np.eye(3) * 0.1
        dx = x - poses
        dx[:, 2] = (dx[:, 2] + math.pi) % (2 * math.pi) - math.pi
        g = np.einsum("pni,pn->pi", jac, 1.0 - f) - w * dx
        step = np.linalg.solve(h, g[:, :, None])[:, :, 0]
        step[:, :2] = np.clip(step[:, :2], -0.2, 0.2)
        step[:, 2] = np.clip(step[:, 2], -0.1, 0.1)
        x += step
    return x


def _wide(field: _Field, pts: np.ndarray, pose: np.ndarray, p: MatchParams) -> np.ndarray:
    """Correlative search on the coarse field, nearest-cell lookups."""
    res, fc = field.res, field.coarse
    k = round(p.window_xy / p.step_xy)
    offs = np.arange(-k, k + 1) * p.step_xy
    dx, dy = (a.ravel() for a in np.meshgrid(offs, offs))
    thetas = pose[2] + np.arange(-p.window_theta, p.window_theta + 1e-9, p.step_theta)
    best, best_pose = -1.0, pose
    for th in thetas:
        c, s = math.cos(th), math.sin(th)
        wx = c * pts[:, 0] - s * pts[:, 1] + pose[0]
        wy = s * pts[:, 0] + c * pts[:, 1] + pose[1]
        cols = np.floor((wx[None, :] + dx[:, None]) / res).astype(np.int64) - field.c0
        rows = np.floor((wy[None, :] + dy[:, None]) / res).astype(np.int64) - field.r0
        ok = (rows >= 0) & (cols >= 0) & (rows < fc.shape[0]) & (cols < fc.shape[1])
        vals = np.where(ok, fc[np.where(ok, rows, 0), np.where(ok, cols, 0)], 0.0)
        scores = vals.mean(axis=1)
        # tie-break towards the prediction
        scores -= 1e-3 * (np.hypot(dx, dy) / p.window_xy + abs(th - pose[2]) / p.window_theta)
        m = int(np.argmax(scores))
        if scores[m] > best:
            best, best_pose = float(scores[m]), np.array([pose[0] + dx[m], pose[1] + dy[m], th])
    return best_pose


def _field(
    store: TileStore,
    grid: int,
    res: float,
    wx: np.ndarray,
    wy: np.ndarray,
    margin: float,
    p: MatchParams,
    coarse: bool,
) -> _Field | None:
    """The fields over the predicted returns' bounding box plus ``margin`` metres."""
    r0, r1 = math.floor((wy.min() - margin) / res), math.floor((wy.max() + margin) / res)
    c0, c1 = math.floor((wx.min() - margin) / res), math.floor((wx.max() + margin) / res)
    lo = store.window(grid, r0, r1, c0, c1)
    if np.count_nonzero(lo > p.occ_logodds) < p.min_points:
        return None
    return _Field(lo, r0, c0, res, p, coarse)


def _overrules(
    field: _Field, near: np.ndarray, x0: np.ndarray, released: MatchParams, beat: float
) -> tuple[np.ndarray, float] | None:
    """The fit from ``x0`` with the pulls of ``released`` and its score, if that beats ``beat``."""
    fit = _refine(field, near, x0, released, x0)
    fit_score = _score(field, near, fit)
    return (fit, fit_score) if fit_score > beat else None


def match(
    store: TileStore,
    grid: int,
    resolution: float,
    hits: np.ndarray,
    predicted: Pose2D,
    params: MatchParams,
    trust_odometry: bool = True,
    fault_override: bool = True,
) -> MatchResult | None:
    """Match the returns ``hits`` (robot frame, metres) against grid ``grid`` of ``store``.

    ``trust_odometry`` False (the caller saw the odometry jump) drops the pull towards the
    prediction and always runs the wide search. ``fault_override`` False keeps the pulled
    fit however much better the unpulled one scores (a map of a scan or two, whose far
    returns are metres apart along a facade, scores a slide along it better by aliasing).

    Returns:
        The matched pose, or None when there is too little to match against (or the best
        score is under ``min_score``).
    """
    if hits.shape[0] == 0:
        return None
    near = hits[np.hypot(hits[:, 0], hits[:, 1]) < params.match_range]
    if near.shape[0] < params.min_points:
        return None
    if near.shape[0] > params.max_points:
        near = near[np.linspace(0, near.shape[0] - 1, params.max_points).astype(int)]
    x0 = np.array(predicted, dtype=float)
    c, s = math.cos(x0[2]), math.sin(x0[2])
    wx = c * near[:, 0] - s * near[:, 1] + x0[0]
    wy = s * near[:, 0] + c * near[:, 1] + x0[1]
    field = _field(store, grid, resolution, wx, wy, 1.0, params, coarse=False)
    if field is None:
        return None
    free = replace(params, prior_xy=1e3, prior_theta=1e3)
    if not trust_odometry:
        params = replace(free, accept=2.0)
    local = _refine(field, near, x0, params, x0)
    score = _score(field, near, local)
    method = "local"
    # without the pull: if the scan fits clearly better far from the prediction, the
    # odometry was wrong (a wheel slip) and the pull must not hold the pose back
    if fault_override:
        won = _overrules(field, near, x0, free, score + params.fault_margin)
        if won is not None:
            (local, score), method = won, "unpulled"
    # the heading alone released: an odometry heading excursion, while the position pull still
    # holds directions the scan leaves open (a slide along a facade is a translation); an
    # untrusted odometry has no pull left to release
    if params.heading_margin > 0.0 and method == "local" and trust_odometry:
        turned = replace(params, prior_theta=1e3)
        won = _overrules(field, near, x0, turned, score + params.heading_margin)
        if won is not None:
            (local, score), method = won, "heading"
    if score < params.accept:
        # a wide search means the odometry is not trusted: no pull towards it
        reach = math.hypot(*np.abs(near).max(axis=0)) * params.window_theta
        wfield = _field(store, grid, resolution, wx, wy, params.window_xy + reach + 1.0,
                        params, coarse=True)  # fmt: skip
        if wfield is not None:
            start = _wide(wfield, near, x0, params)
            wide = _refine(wfield, near, start, free, start)
            wide_score = _score(wfield, near, wide)
            if wide_score > score + params.wide_margin:
                local, score, method = wide, wide_score, "wide"
    if score < params.min_score:
        return None
    used = wfield if method == "wide" else field
    return MatchResult(
        Pose2D(float(local[0]), float(local[1]), float(local[2])), score, method, used, near
    )
