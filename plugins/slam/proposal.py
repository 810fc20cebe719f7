"""The improved proposal of rbpf_grid: every particle matched against its own map.

What it is: for P particles at once (numpy over particles x returns), the scan's returns are
scored on each particle's OWN log-odds map (a :class:`~tiles.TileStore` grid) by a smooth
likelihood field, a particle's pose is fitted to it by Fisher scoring with the odometry
motion as a Gaussian prior, the fit's information matrix gives a Gaussian proposal to sample
from, and the Laplace approximation of the normaliser η = ∫ p(z|m,x) p(x|x',u) dx is the
particle's weight factor (Grisetti, Stachniss & Burgard 2007, "Improved techniques for grid
mapping with Rao-Blackwellized particle filters", eq 9-19; GMapping is their implementation).

Choices:

- **The field.** The occupied cells (log-odds above ``occ_logodds``) of a 7 x 7-cell patch
  around each return, read from the particle's own grid, each contribute a Gaussian of width
  ``sigma`` around its centre: s(q) = Σ exp(-|q - c|²/2σ²) / Z, with Z = √(2π)σ/res, the sum
  along a straight one-cell wall, so that a wall's field is smooth along it and Gaussian
  across (a nearest-cell distance field has a saw-tooth along a wall, which the Hessian reads
  as a constraint along it); f = 1 - exp(-s) saturates on thick walls. The patch is read once
  per update at the initial guess (the fit moves the returns by centimetres: 3 cells of
  margin).
- **The per-beam likelihood** is the likelihood-field model with outliers, ℓ = log(ε + (1-ε)
  f) per return, summed and divided by ``temperature`` (the returns are not independent: a
  wall's returns share its error; GMapping smooths the same way). The log-likelihood
  differences between particles are then a few nats where their maps disagree by a
  decimetre, and fractions of a nat where they agree.
- **The fit** is Fisher scoring: the step solves (I + Q⁻¹) δ = ∇L - Q⁻¹(x - x_pred), where I
  is the information of the returns (each return contributes f·a aᵀ/(σ² T), a the Jacobian of
  its distance along the field's gradient direction) and Q the odometry's covariance over the
  update. Directions the scan leaves unconstrained (along a plain facade) have no
  information, and the prior holds them at the odometry's prediction.
- **The proposal** is N(x*, (I + Q⁻¹)⁻¹), its standard deviations capped per coordinate
  (``cap_xy``, ``cap_theta``) and floored (``floor_xy``, ``floor_theta``); ``spread``
  scales it.
- **The weight** is log η ≈ L(x*) - ½ Δᵀ Q⁻¹ Δ - ½ log det(I + Q⁻¹) (Laplace, Δ = x* - x_pred).

What it is not: the single best-map matcher (:mod:`scanmatch`) that gives every particle its
initial guess, nor the filter (:mod:`rbpf_grid`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .tiles import TileStore

PATCH = 3  # cells of the field patch each side of a return's cell


@dataclass(frozen=True)
class ProposalParams:
    """Settings of the improved proposal."""

    sigma: float = 0.1  # likelihood-field width (m)
    points: int = 80  # returns used per particle (subsampled evenly)
    match_range: float = 20.0  # returns closer than this (m)
    occ_logodds: float = 0.5  # cells above this log-odds are obstacles
    iterations: int = 3  # Fisher-scoring steps
    outlier: float = 0.05  # ε of ℓ = log(ε + (1 - ε) f)
    temperature: float = 5.0  # log η is divided by this (the returns are not independent)
    point_sigma: float = 0.1  # a return's standard deviation along the field's gradient in the
    # information matrix (m)
    odom_var_xy: float = 2e-4  # odometry variance along the motion per metre travelled (m²/m)
    odom_var_lateral: float = 2e-5  # across the motion (m²/m)
    odom_var_theta: float = 2e-4  # heading variance per metre travelled (rad²/m)
    odom_var_turn: float = 2.5e-4  # heading variance per radian turned (rad²/rad)
    odom_var_floor: float = 1e-6  # floor of each prior variance (m², rad²)
    spread: float = 1.0  # scale of the proposal's standard deviations (0: the fit itself)
    floor_xy: float = 0.002  # proposal standard deviation floor (m)
    floor_theta: float = 0.0005  # (rad)
    cap_xy: float = 0.05  # proposal standard deviation cap (m)
    cap_theta: float = 0.01  # (rad)


@dataclass(frozen=True)
class Proposal:
    """The fitted poses x* (P, 3), the samples drawn around them (P, 3), the log weight
    factors log η (P,), and the per-return likelihood of the fits (P, K) for diagnostics."""

    fit: np.ndarray
    sampled: np.ndarray
    log_eta: np.ndarray
    field: np.ndarray


class _Patches:
    """The occupied cell centres near every return of every particle, from its own grid."""

    def __init__(self, store: TileStore, q: np.ndarray, res: float, p: ProposalParams) -> None:
        # q: (P, K, 2) returns at the initial guesses (m)
        off = np.arange(-PATCH, PATCH + 1)
        dr, dc = (a.ravel() for a in np.meshgrid(off, off, indexing="ij"))
        r = np.floor(q[:, :, 1] / res).astype(np.int64)[:, :, None] + dr
        c = np.floor(q[:, :, 0] / res).astype(np.int64)[:, :, None] + dc
        n, k, m = r.shape
        lo = store.gather(r.reshape(n, -1), c.reshape(n, -1)).reshape(n, k, m)
        self.occ = lo > p.occ_logodds
        self.cx = ((c + 0.5) * res).astype(float)
        self.cy = ((r + 0.5) * res).astype(float)
        self.inv2s2 = 1.0 / (2.0 * p.sigma**2)
        self.z = math.sqrt(2.0 * math.pi) * p.sigma / res

    def field(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """f (P, K) and its gradient (P, K, 2) at returns q (P, K, 2)."""
        dx = q[:, :, 0:1] - self.cx
        dy = q[:, :, 1:2] - self.cy
        g = np.exp(-(dx * dx + dy * dy) * self.inv2s2) * self.occ
        s = g.sum(axis=2) / self.z
        k = -2.0 * self.inv2s2 / self.z
        gs = np.stack([(g * dx).sum(axis=2) * k, (g * dy).sum(axis=2) * k], axis=2)
        e = np.exp(-s)
        return 1.0 - e, gs * e[:, :, None], s


def select_returns(hits: np.ndarray, p: ProposalParams) -> np.ndarray:
    """At most ``points`` returns (robot frame) closer than ``match_range``, evenly spread."""
    near = hits[np.hypot(hits[:, 0], hits[:, 1]) < p.match_range]
    if near.shape[0] > p.points:
        near = near[np.linspace(0, near.shape[0] - 1, p.points).astype(int)]
    return near


def odometry_precision(
    poses: np.ndarray, trans: float, turn: float, p: ProposalParams
) -> np.ndarray:
    """Q⁻¹ (P, 3, 3) of a motion of ``trans`` metres and ``turn`` radians from each pose, in
    the map frame: along and across the heading, and the heading."""
    va = max(p.odom_var_xy * abs(trans), p.odom_var_floor)
    vl = max(p.odom_var_lateral * abs(trans), p.odom_var_floor)
    vt = max(p.odom_var_theta * abs(trans) + p.odom_var_turn * abs(turn), p.odom_var_floor)
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    out = np.zeros((poses.shape[0], 3, 3))
    out[:, 0, 0] = c * c / va + s * s / vl
    out[:, 1, 1] = s * s / va + c * c / vl
    out[:, 0, 1] = out[:, 1, 0] = c * s * (1.0 / va - 1.0 / vl)
    out[:, 2, 2] = 1.0 / vt
    return out


def _transform(pts: np.ndarray, x: np.ndarray) -> np.ndarray:
    c, s = np.cos(x[:, 2:3]), np.sin(x[:, 2:3])
    qx = c * pts[None, :, 0] - s * pts[None, :, 1] + x[:, 0:1]
    qy = s * pts[None, :, 0] + c * pts[None, :, 1] + x[:, 1:2]
    return np.stack([qx, qy], axis=2)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _terms(patches: _Patches, pts: np.ndarray, x: np.ndarray, p: ProposalParams):
    """Log-likelihood L (P,), its gradient (P, 3), the information I (P, 3, 3) and f (P, K)."""
    q = _transform(pts, x)
    f, grad, _ = patches.field(q)
    eps = p.outlier
    like = eps + (1.0 - eps) * f
    loglik = np.log(like).sum(axis=1)
    # the Jacobian of a return's position by (x, y, θ): [[1, 0, -ry], [0, 1, rx]]
    rx, ry = q[:, :, 0] - x[:, 0:1], q[:, :, 1] - x[:, 1:2]
    gl = (1.0 - eps) * grad / like[:, :, None]
    g = np.stack([gl[..., 0], gl[..., 1], -ry * gl[..., 0] + rx * gl[..., 1]], axis=2)
    gradient = g.sum(axis=1)
    norm = np.hypot(grad[..., 0], grad[..., 1])
    ok = norm > 1e-9
    nx = np.where(ok, grad[..., 0] / np.where(ok, norm, 1.0), 0.0)
    ny = np.where(ok, grad[..., 1] / np.where(ok, norm, 1.0), 0.0)
    a = np.stack([nx, ny, -ry * nx + rx * ny], axis=2)
    w = f * ok / p.point_sigma**2
    info = np.einsum("pk,pki,pkj->pij", w, a, a)
    return loglik, gradient, info, f


def improved_proposal(
    store: TileStore,
    res: float,
    hits: np.ndarray,
    start: np.ndarray,
    predicted: np.ndarray,
    prior: np.ndarray,
    p: ProposalParams,
    rng: np.random.Generator,
) -> Proposal | None:
    """Fit every particle's pose to its own grid and draw its proposal.

    Args:
        store: the particles' grids (grid i is particle i's).
        res: cell edge (m).
        hits: the scan's returns (K, 2) in the robot frame (m).
        start: (P, 3) initial guesses (the particles moved by the best map's matched motion).
        predicted: (P, 3) the odometry's prediction (the prior's mean).
        prior: (P, 3, 3) the prior's precision Q⁻¹ (:func:`odometry_precision`).
        p: settings.
        rng: the filter's generator.

    Returns:
        The proposal, or None when there are too few returns.
    """
    pts = select_returns(hits, p)
    if pts.shape[0] < 10:
        return None
    x = start.astype(float).copy()
    patches = _Patches(store, _transform(pts, x), res, p)
    for _ in range(p.iterations):
        _, grad, info, _ = _terms(patches, pts, x, p)
        d = x - predicted
        d[:, 2] = _wrap(d[:, 2])
        h = info + prior
        h = h + np.einsum("pii->pi", h)[:, :, None] * np.eye(3) * 0.05  # Levenberg damping
        rhs = grad - np.einsum("pij,pj->pi", prior, d)
        step = np.linalg.solve(h, rhs[:, :, None])[:, :, 0]
        step[:, :2] = np.clip(step[:, :2], -0.1, 0.1)
        step[:, 2] = np.clip(step[:, 2], -0.05, 0.05)
        x += step
    loglik, _, info, f = _terms(patches, pts, x, p)
    d = x - predicted
    d[:, 2] = _wrap(d[:, 2])
    h = info + prior
    log_eta = (
        loglik - 0.5 * np.einsum("pi,pij,pj->p", d, prior, d) - 0.5 * np.linalg.slogdet(h)[1]
    ) / p.temperature
    sampled = x + _draw(np.linalg.inv(h), p, rng)
    sampled[:, 2] = _wrap(sampled[:, 2])
    return Proposal(x, sampled, log_eta, f)


def _draw(cov: np.ndarray, p: ProposalParams, rng: np.random.Generator) -> np.ndarray:
    """One draw (P, 3) from N(0, cov) per particle, the standard deviations capped and
    floored per coordinate (D Σ D with D diagonal keeps Σ's correlations) and scaled."""
    sd = np.sqrt(np.maximum(np.einsum("pii->pi", cov), 1e-18))
    lo = np.array([p.floor_xy, p.floor_xy, p.floor_theta])
    hi = np.array([p.cap_xy, p.cap_xy, p.cap_theta])
    scale = np.clip(sd, lo, hi) / sd * p.spread
    cov = cov * scale[:, :, None] * scale[:, None, :]
    chol = np.linalg.cholesky(cov + np.eye(3) * 1e-12)
    return np.einsum("pij,pj->pi", chol, rng.standard_normal((cov.shape[0], 3)))
