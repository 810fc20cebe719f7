"""The ACE neighbour rule (ALGORITHMS §2) as plain numpy functions.

What it is: classification of one LMS400 scan (map-frame points, z relative to the driving
plane, rows in beam order, NaN rows for beams without return) given the previous scan and its
classes. What it is not: the stage plugin (:mod:`.ace_neighbours`), the frame transform or the
counting grid (:mod:`.counting_grid`).

The rule, for every new point x_i with candidates x_{t,i-k..i+k} and x_{t-1,i-k..i+k}:
x_i is traversable if (a) ``z_lower < z_i < z_upper``, or (b) ``|z_i - z_nn| < z_diff`` and
its nearest candidate x_nn is traversable. The first scan uses (a) alone.

Two formulations are offered (``rule``):

``"paper"`` — the literal reading. x_nn is the single nearest candidate over both scans; when
it lies in the previous scan its class is known; when it is a point of the current scan the
class follows the chain of nearest neighbours (open: resolved as the least fixed point,
"propagate outward from the points that pass (a) until nothing changes"), computed with
pointer doubling (log2 n vectorised sweeps). A chain that closes on itself without reaching a
point passing (a) or the previous scan stays non-traversable.

``"components"`` (default) — the same two conditions with the within-scan propagation as
connected components. The literal rule presumes the previous scan lies nearer than the
in-scan neighbours (the real LMS400 scans at hundreds of Hz: a few mm between scans). At the
simulated rate (one scan per control step: ~5 cm between scans at 1 m/s against ~1.5 cm
between beams) the nearest candidate is practically always an in-scan neighbour, nearest
neighbour pairs close on themselves, and the region can neither grow across scans nor along
a ramp. So each point gets its nearest candidate *in each scan*: its nearest in-scan
candidate on either side (i-k..i-1, i+1..i+k) is a within-scan link when ``|dz| < z_diff``,
and its nearest previous-scan candidate is a cross-scan link when ``|dz| < z_diff`` and that
candidate is traversable. The within-scan links form components (the propagation "outward
until nothing changes" in closed form); a component is traversable if one of its points
passes (a) or if at least ``vote`` of its points that have a previous-scan candidate hold a
cross-scan link (``vote = 0``: any one link, the literal "propagation" semantics).

Improvement, measured in bench/bench_perception.py (``slope_max = inf`` switches it off):
a cross-scan link also needs ``|dz| <= slope_max * d_xy + slope_tol`` with ``d_xy`` the
horizontal distance to the candidate. A vertical curb face seen head-on by the tilted scanner
climbs by ``travel * tan(depression)`` per scan with no horizontal displacement, which
``z_diff`` alone lets through scan after scan; shaking moves the reconstructed points along
the beam (a slope of ``tan(depression)``), a ramp along its surface, and both pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

RULES = ("components", "paper")


@dataclass(frozen=True)
class AceRule:
    """Parameters of the neighbour rule (paper values as defaults, ACE §VI).

    Attributes:
        k: neighbourhood half-width in beam indices.
        z_lower: condition (a) lower height bound (m, relative to the driving plane).
        z_upper: condition (a) upper height bound (m).
        z_diff: condition (b) largest height step to a traversable nearest neighbour (m).
        rule: "components" (default) or "paper" (the literal single-nearest-neighbour rule).
        vote: "components" only: fraction of a component's points with a previous-scan
            candidate that must hold a cross-scan link; 0 means any one.
        slope_max: cross-scan links need |dz| <= slope_max * d_xy + slope_tol; inf: off.
        slope_tol: height tolerance of that guard (m), for range noise.
    """

    k: int = 5
    z_lower: float = -0.02
    z_upper: float = 0.02
    z_diff: float = 0.025
    rule: str = "components"
    vote: float = 0.5
    slope_max: float = 1.5
    slope_tol: float = 0.008
    max_incline: float = 90.0
    chord: int = 2
    chord_slope_max: float = 0.25
    veto: bool = True

    def __post_init__(self) -> None:
        if self.rule not in RULES:
            raise ValueError(f"rule must be one of {RULES}, not {self.rule!r}")
        if self.k < 1:
            raise ValueError("k must be at least 1")
        if not self.z_lower < self.z_upper:
            raise ValueError("z_lower must be below z_upper")


def condition_a(points: np.ndarray, rule: AceRule) -> np.ndarray:
    """Condition (a): ``z_lower < z < z_upper`` (False for NaN rows)."""
    z = points[:, 2]
    with np.errstate(invalid="ignore"):
        return (z > rule.z_lower) & (z < rule.z_upper)


def classify_scan(
    points: np.ndarray,
    prev_points: np.ndarray | None,
    prev_traversable: np.ndarray | None,
    rule: AceRule,
) -> np.ndarray:
    """Classify one scan.

    Args:
        points: (N, 3) map-frame points of the new scan in beam order; NaN rows allowed.
        prev_points: (M, 3) the previous scan, or None for the first scan.
        prev_traversable: (M,) its classes.
        rule: the parameters.

    Returns:
        (N,) bool: traversable (False for NaN rows).
    """
    points = np.asarray(points, dtype=float)
    a = condition_a(points, rule)
    if prev_points is None or len(prev_points) == 0 or len(points) == 0:
        return a
    prev_points = np.asarray(prev_points, dtype=float)
    prev_traversable = np.asarray(prev_traversable, dtype=bool)
    if rule.rule == "paper":
        return _classify_paper(points, prev_points, prev_traversable, a, rule)
    return _classify_components(points, prev_points, prev_traversable, a, rule)


# ------------------------------------------------------------------------ candidates --


def _window(points: np.ndarray, n: int, offsets: np.ndarray) -> np.ndarray:
    """(N, len(offsets), 3): points[i + d] for each i < n, NaN outside the array."""
    m = len(points)
    idx = np.arange(n)[:, None] + offsets[None, :]
    out = points[np.clip(idx, 0, max(m - 1, 0))]
    out[(idx < 0) | (idx >= m)] = np.nan
    return out


def _nearest(points: np.ndarray, cands: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column of the nearest candidate per row, and its distance (inf when none)."""
    d2 = np.sum((cands - points[:, None, :]) ** 2, axis=2)
    d2 = np.where(np.isnan(d2), np.inf, d2)
    col = np.argmin(d2, axis=1)
    return col, np.sqrt(d2[np.arange(len(points)), col])


def _steep(points: np.ndarray, nn_prev: np.ndarray, rule: AceRule) -> np.ndarray:
    """Points whose local surface, spanned by the in-scan chord x_{i+c} - x_{i-c} and the
    vector to the nearest previous-scan candidate, is inclined more than ``max_incline``.
    Degenerate spans (short or parallel vectors, NaN) are never steep."""
    c = rule.chord
    n = len(points)
    t1 = _window(points, n, np.array([c]))[:, 0] - _window(points, n, np.array([-c]))[:, 0]
    out = np.zeros(n, dtype=bool)
    if math.isfinite(rule.chord_slope_max):
        with np.errstate(invalid="ignore", divide="ignore"):
            slope = np.abs(t1[:, 2]) / np.hypot(t1[:, 0], t1[:, 1])
        out |= slope > rule.chord_slope_max
    if rule.max_incline >= 90.0:
        return out
    t2 = nn_prev - points
    nrm = np.cross(t1, t2)
    with np.errstate(invalid="ignore", divide="ignore"):
        size = np.linalg.norm(nrm, axis=1)
        ok = size > 0.3 * np.linalg.norm(t1, axis=1) * np.linalg.norm(t2, axis=1)
        ok &= np.linalg.norm(t2, axis=1) > 0.01
        cos_tilt = np.abs(nrm[:, 2]) / size
        return out | (ok & (cos_tilt < math.cos(math.radians(rule.max_incline))))


def _cross_links(
    points: np.ndarray,
    prev_points: np.ndarray,
    prev_traversable: np.ndarray,
    rule: AceRule,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per point: has a previous-scan candidate; holds a cross-scan link (condition (b));
    is steep (see :func:`_steep`)."""
    n, k = len(points), rule.k
    offsets = np.arange(-k, k + 1)
    col, dist = _nearest(points, _window(prev_points, n, offsets))
    has = np.isfinite(dist)
    j = np.clip(np.arange(n) + offsets[col], 0, len(prev_points) - 1)
    nn = prev_points[j]
    steep = _steep(points, np.where(has[:, None], nn, np.nan), rule)
    with np.errstate(invalid="ignore"):
        dz = np.abs(points[:, 2] - nn[:, 2])
        ok = has & (dz < rule.z_diff) & prev_traversable[j]
        if math.isfinite(rule.slope_max):
            dxy = np.hypot(points[:, 0] - nn[:, 0], points[:, 1] - nn[:, 1])
            climbs = has & (dz < rule.z_diff) & (dz > rule.slope_max * dxy + rule.slope_tol)
            ok &= ~climbs
            if rule.veto:
                steep |= climbs
    return has, ok & ~steep, steep


# ---------------------------------------------------------------- "components" rule --


def _classify_components(
    points: np.ndarray,
    prev_points: np.ndarray,
    prev_traversable: np.ndarray,
    a: np.ndarray,
    rule: AceRule,
) -> np.ndarray:
    n, k = len(points), rule.k
    valid = ~np.isnan(points).any(axis=1)
    # Nearest in-scan candidate on the right (i+1..i+k); the left one follows by symmetry.
    right = _window(points, n, np.arange(1, k + 1))
    d2 = np.sum((right - points[:, None, :]) ** 2, axis=2)
    d2 = np.where(np.isnan(d2), np.inf, d2)
    src_r = np.arange(n)
    dst_r = src_r + 1 + np.argmin(d2, axis=1)
    ok_r = np.isfinite(d2.min(axis=1))
    # Left: for each i, argmin over d of d2[i - d, d - 1].
    idx = np.arange(n)[:, None] - np.arange(1, k + 1)[None, :]
    dl = np.where(idx >= 0, d2[np.clip(idx, 0, n - 1), np.arange(k)[None, :]], np.inf)
    dst_l = np.arange(n) - 1 - np.argmin(dl, axis=1)
    ok_l = np.isfinite(dl.min(axis=1))
    src = np.concatenate([src_r[ok_r], src_r[ok_l]])
    dst = np.concatenate([dst_r[ok_r], dst_l[ok_l]])
    has, link, steep = _cross_links(points, prev_points, prev_traversable, rule)
    z = points[:, 2]
    keep = (np.abs(z[src] - z[dst]) < rule.z_diff) & ~steep[src] & ~steep[dst]
    src, dst = src[keep], dst[keep]
    graph = coo_matrix((np.ones(len(src), dtype=np.int8), (src, dst)), shape=(n, n))
    ncomp, label = connected_components(graph, directed=False)
    seeded = np.bincount(label, weights=a, minlength=ncomp) > 0
    n_has = np.bincount(label, weights=has, minlength=ncomp)
    n_link = np.bincount(label, weights=link, minlength=ncomp)
    linked = (n_link > 0) & (n_link >= rule.vote * n_has)  # vote 0: any one link
    return valid & (a | ((seeded | linked)[label] & ~steep))


# --------------------------------------------------------------------- "paper" rule --


def _classify_paper(
    points: np.ndarray,
    prev_points: np.ndarray,
    prev_traversable: np.ndarray,
    a: np.ndarray,
    rule: AceRule,
) -> np.ndarray:
    n, k = len(points), rule.k
    valid = ~np.isnan(points).any(axis=1)
    cur_off = np.concatenate([np.arange(-k, 0), np.arange(1, k + 1)])
    prev_off = np.arange(-k, k + 1)
    cands = np.concatenate([_window(points, n, cur_off), _window(prev_points, n, prev_off)], axis=1)
    col, dist = _nearest(points, cands)
    found = np.isfinite(dist)
    in_prev = found & (col >= len(cur_off))
    i = np.arange(n)
    j_cur = np.clip(i + cur_off[np.minimum(col, len(cur_off) - 1)], 0, n - 1)
    j_prev = np.clip(i + prev_off[np.maximum(col - len(cur_off), 0)], 0, len(prev_points) - 1)
    z = points[:, 2]
    with np.errstate(invalid="ignore"):
        small_prev = np.abs(z - prev_points[j_prev, 2]) < rule.z_diff
        small_cur = np.abs(z - z[j_cur]) < rule.z_diff
    trav = a | (in_prev & small_prev & prev_traversable[j_prev])
    # Chains of not-yet-classified in-scan nearest neighbours: least fixed point.
    follow = found & ~in_prev & small_cur & ~trav
    ptr = np.where(follow, j_cur, i)
    for _ in range(max(1, math.ceil(math.log2(max(n, 2)))) + 1):
        trav = trav | trav[ptr]
        ptr = ptr[ptr]
    return valid & trav
