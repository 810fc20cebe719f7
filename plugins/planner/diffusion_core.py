"""Unsteady-diffusion path planning on a raster (ALGORITHMS §10), as plain numpy/scipy.

What it is: the non-oscillating update of Burschka & Färber (after Schmidt & Azarm)

    ũ_{k+1,r} = (Σ_{m=1..M} u_{k,m} + u_{k,r}) / (1 + M) − γ·u_{k,r},

with obstacle cells held at 0 and the goal cell at 1 (cells beyond the window count as
obstacles: an absorbing border); the steady-state field of the same equation solved directly
(a sparse linear system); steepest-ascent path extraction; and the recursive-split segment
approximation with a collision check. What it is not: the plugin (windows, errors) — see
:mod:`ace_bt_plugins.planner.diffusion`.

Underflow: far from the goal the concentration is tiny (the field is plotted on a log scale).
Every reached cell at 8-connected distance d holds at least 9^-d (induction on the update,
since γ ≤ 1/(2(1+M))), so plain float64 is exact up to ~300 cells from the goal. The fast
kernel runs in float64 and checks every 10 iterations whether any positive value fell below
1e-200; if so it converts the field to natural-log space and finishes there with a
log-sum-exp update (slower, but no value can underflow). Fields are returned as ``log u``
(−inf where u = 0), and the path follows the steepest ascent of log u, which is the
steepest ascent of u.

The steady state solves (M + γ(1 + M))·u_r − Σ_m u_m = 0 on the goal's free component with
the goal fixed at 1 (SuperLU, minimum-degree ordering). Its precision is absolute (about
1e-16 of the goal's value): in very long narrow corridors the far field may drown in
rounding, the ascent then stalls, and the plugin falls back to the unsteady mode.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage, sparse
from scipy.sparse.linalg import spsolve

from ace_bt.gridops import line_of_sight, simplify_indices

_EIGHT = np.ones((3, 3), dtype=bool)
_FOUR = ndimage.generate_binary_structure(2, 1)
_TINY = 1e-200
_CHECK_EVERY = 10


def check_gamma(gamma: float, neighbours: int) -> None:
    """Raise ValueError unless 0 ≤ γ ≤ 1/(2(1+M)) (the non-oscillating, underflow-safe range)."""
    if neighbours not in (4, 8):
        raise ValueError(f"neighbours must be 4 or 8, not {neighbours}")
    hi = 0.5 / (1 + neighbours)
    if not 0.0 <= gamma <= hi:
        raise ValueError(f"gamma must lie in [0, {hi:.4f}] for M = {neighbours}, not {gamma}")


def _sum_neighbourhood(up: np.ndarray, tmp: np.ndarray, acc: np.ndarray, neighbours: int):
    """acc = Σ over the cell and its M neighbours, from the zero-padded array ``up``."""
    if neighbours == 8:
        np.add(up[:-2], up[1:-1], out=tmp)
        tmp += up[2:]
        np.add(tmp[:, :-2], tmp[:, 1:-1], out=acc)
        acc += tmp[:, 2:]
    else:
        np.add(up[:-2, 1:-1], up[2:, 1:-1], out=acc)
        acc += up[1:-1, :-2]
        acc += up[1:-1, 2:]
        acc += up[1:-1, 1:-1]


def diffuse(
    free: np.ndarray,
    goal: tuple[int, int],
    iterations: int,
    gamma: float,
    neighbours: int = 8,
    log_u0: np.ndarray | None = None,
) -> np.ndarray:
    """Run ``iterations`` unsteady-diffusion updates and return log u (−inf where u = 0).

    Args:
        free: (rows, cols) True where the robot may be (inflated obstacles False).
        goal: the goal cell (held at u = 1).
        iterations: number of updates k.
        gamma: decay γ (see :func:`check_gamma`).
        neighbours: M, 8 (default) or 4.
        log_u0: optional start field (log u) to continue from; zeros elsewhere by default.
    """
    check_gamma(gamma, neighbours)
    rows, cols = free.shape
    fm = free.astype(np.float64)
    a = fm / (1 + neighbours)
    b = gamma * fm
    up = np.zeros((rows + 2, cols + 2))
    u = up[1:-1, 1:-1]
    if log_u0 is not None:
        with np.errstate(under="ignore"):
            u[...] = np.exp(log_u0)
        if np.any((u > 0) & (u < _TINY)):
            return _diffuse_log(free, goal, iterations, gamma, neighbours, log_u0)
    u[goal] = 1.0
    tmp = np.empty((rows, cols + 2))
    acc = np.empty((rows, cols))
    dec = np.empty((rows, cols))
    for k in range(iterations):
        _sum_neighbourhood(up, tmp, acc, neighbours)
        acc *= a
        np.multiply(b, u, out=dec)
        np.subtract(acc, dec, out=u)
        u[goal] = 1.0
        if (k + 1) % _CHECK_EVERY == 0 and k + 1 < iterations:
            pos = u[u > 0]
            if pos.size and pos.min() < _TINY:
                with np.errstate(divide="ignore"):
                    lu = np.log(u)
                return _diffuse_log(free, goal, iterations - k - 1, gamma, neighbours, lu)
    with np.errstate(divide="ignore"):
        return np.log(u)


def _diffuse_log(free, goal, iterations, gamma, neighbours, log_u) -> np.ndarray:
    """The same update in natural-log space (log-sum-exp over the neighbourhood)."""
    rows, cols = free.shape
    lp = np.full((rows + 2, cols + 2), -np.inf)
    lp[1:-1, 1:-1] = log_u
    lp[1:-1, 1:-1][~free] = -np.inf
    if neighbours == 8:
        offs = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)]
    else:
        offs = [(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)]
    log_norm = np.log(1 + neighbours)
    for _ in range(iterations):
        views = [lp[1 + dr : rows + 1 + dr, 1 + dc : cols + 1 + dc] for dr, dc in offs]
        m = views[0].copy()
        for v in views[1:]:
            np.maximum(m, v, out=m)
        ok = np.isfinite(m)
        s = np.zeros((rows, cols))
        mm = np.where(ok, m, 0.0)
        for v in views:
            s += np.exp(v - mm)
        with np.errstate(divide="ignore", invalid="ignore"):
            big = np.where(ok, mm + np.log(s), -np.inf) - log_norm
            centre = lp[1:-1, 1:-1]
            ratio = np.where(ok, np.exp(centre - big), 0.0)
            new = big + np.log1p(-gamma * ratio)
        new[~free | ~ok] = -np.inf
        new[goal] = 0.0
        lp[1:-1, 1:-1] = new
    return lp[1:-1, 1:-1].copy()


def steady_state(
    free: np.ndarray, goal: tuple[int, int], gamma: float, neighbours: int = 8
) -> np.ndarray:
    """The converged field of the same update, solved directly; returns log u."""
    check_gamma(gamma, neighbours)
    lab, _ = ndimage.label(free, structure=_EIGHT if neighbours == 8 else _FOUR)
    comp = lab == lab[goal]
    unknown = comp.copy()
    unknown[goal] = False
    rows, cols = free.shape
    idx = -np.ones((rows, cols), np.int64)
    n = int(unknown.sum())
    out = np.full((rows, cols), -np.inf)
    out[goal] = 0.0
    if n == 0:
        return out
    idx[unknown] = np.arange(n)
    if neighbours == 8:
        offs = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]
    else:
        offs = [(-1, 0), (1, 0), (0, -1), (0, 1)]
    ur, uc = np.nonzero(unknown)
    rows_i, cols_j, rhs = [], [], np.zeros(n)
    for dr, dc in offs:
        vr, vc = ur + dr, uc + dc
        inside = (vr >= 0) & (vr < rows) & (vc >= 0) & (vc < cols)
        vr, vc, src = vr[inside], vc[inside], idx[ur[inside], uc[inside]]
        j = idx[vr, vc]
        link = j >= 0
        rows_i.append(src[link])
        cols_j.append(j[link])
        at_goal = (vr == goal[0]) & (vc == goal[1])
        np.add.at(rhs, src[at_goal], 1.0)
    diag = neighbours + gamma * (1 + neighbours)
    i = np.concatenate([*rows_i, np.arange(n)])
    j = np.concatenate([*cols_j, np.arange(n)])
    v = np.concatenate([-np.ones(len(i) - n), np.full(n, diag)])
    a = sparse.csc_matrix((v, (i, j)), shape=(n, n))
    u = spsolve(a, rhs, permc_spec="MMD_AT_PLUS_A")
    with np.errstate(divide="ignore", invalid="ignore"):
        out[unknown] = np.log(np.maximum(u, 0.0))
    return out


def ascend(
    log_u: np.ndarray, start: tuple[int, int], goal: tuple[int, int], free: np.ndarray
) -> np.ndarray | None:
    """Steepest ascent of log u from ``start`` (slope per unit length over the 8 neighbours;
    like the 8-neighbour update, a diagonal step may pass between two blocked cells' corners,
    which stays inside the inflation margin). Returns the (K, 2) cell path, or None if
    the start is unreached or the ascent stalls before the goal."""
    rows, cols = log_u.shape
    r, c = start
    if not np.isfinite(log_u[r, c]):
        return None
    path = [(r, c)]
    moves = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]
    for _ in range(rows * cols):
        if (r, c) == tuple(goal):
            return np.array(path, dtype=np.int64)
        best, best_slope = None, 0.0
        here = log_u[r, c]
        for dr, dc in moves:
            vr, vc = r + dr, c + dc
            if not (0 <= vr < rows and 0 <= vc < cols) or not free[vr, vc]:
                continue
            slope = (log_u[vr, vc] - here) / (1.4142135623730951 if dr and dc else 1.0)
            if slope > best_slope:
                best, best_slope = (vr, vc), slope
        if best is None:
            return None
        r, c = best
        path.append(best)
    return None


def segments(
    cells: np.ndarray, blocked: np.ndarray, tol: float, min_len: float, mode: str
) -> np.ndarray:
    """Straight-segment approximation of a cell path (units: cells).

    ``mode`` "deviation" (minimal deviation): recursive split at the point farthest from the
    chord until every dropped point is within ``tol`` (pieces shorter than ``min_len`` stay
    whole). "shortest" (shortest way): start from the single chord start→goal and split only
    where a segment would enter ``blocked``. In both modes every segment is then checked
    against ``blocked`` and split again (at its farthest dropped point) until none collides,
    so the result is as safe as the cell path.
    """
    pts = np.asarray(cells, dtype=float)
    if mode == "shortest":
        keep = [0, len(pts) - 1] if len(pts) > 1 else [0]
    elif mode == "deviation":
        keep = [int(i) for i in simplify_indices(pts, tol, min_len)]
    else:
        raise ValueError(f"segment mode must be 'deviation' or 'shortest', not {mode!r}")
    while len(keep) > 1:
        ok = line_of_sight(blocked, pts[keep[:-1]], pts[keep[1:]])
        if ok.all():
            break
        new = list(keep)
        for s in np.nonzero(~ok)[0][::-1]:
            i, j = keep[s], keep[s + 1]
            if j - i < 2:
                continue
            chord = pts[j] - pts[i]
            inner = pts[i + 1 : j] - pts[i]
            dev = np.abs(chord[0] * inner[:, 1] - chord[1] * inner[:, 0])
            new.insert(s + 1, i + 1 + int(np.argmax(dev)))
        if new == keep:
            break
        keep = new
    return pts[keep]
