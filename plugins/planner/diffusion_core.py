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

The steady state solves (M + γ(1 + M))·u_r − Σ_m u_m = 0 on the free cells with the goal
fixed at 1, as x = A⁻¹ e_goal, u = x / x_goal with the goal-independent matrix A of all free
cells (so one factorisation serves every goal on an unchanged window:
:class:`SteadyStateSolver`). Cells off the goal's component get x = 0 exactly (−inf). Two exact
direct solvers: "fronts" (default), nested dissection with batched dense fronts
(:mod:`ace_bt_plugins.planner.diffusion_nd`), and "superlu", SuperLU in a geometric
nested-dissection order (:func:`nested_dissection`) without pivoting. Both exploit that A is a
symmetric, diagonally dominant M-matrix: the inverses of its pivot blocks are non-negative and
the right-hand side is too, so the solves add terms of one sign and the far field is accurate
relative to its own size, not just to 1e-16 of the goal's value (a 1-D corridor matches its
closed form sinh(κ(N − r)) to 1e-9 in log u down to u ≈ e^-260; on the 400 × 400 bench window
the two solvers and the previous minimum-degree Dirichlet solve agree to ~1e-13 in log u).
Below float64's range (u < ~e^-745) u underflows to 0: the ascent then stalls and the plugin
falls back to the unsteady mode. Costs: ``bench/bench_planner.py`` (steady-state section).
"""

from __future__ import annotations

import numpy as np
from ace_bt_plugins.planner.diffusion_nd import NestedDissection
from scipy import ndimage, sparse
from scipy.sparse.linalg import splu

from ace_bt.gridops import line_of_sight, segment_min, simplify_indices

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


_BIG = np.iinfo(np.int64).max // 4
_ND_LEAF = 4  # runs of at most this many rows/columns are not cut further


def _cut_depths(n: int) -> tuple[np.ndarray, int]:
    """Recursive bisection of 0..n-1: the depth at which each index becomes a separator
    (_BIG for indices left in the leaves) and the number of depths."""
    depth = np.full(n, _BIG, np.int64)
    segs, k = [(0, n)], 0
    while segs:
        nxt = []
        for lo, hi in segs:
            if hi - lo > _ND_LEAF:
                mid = lo + (hi - lo - 1) // 2
                depth[mid] = k
                nxt += [(lo, mid), (mid + 1, hi)]
        segs, k = nxt, k + 1
    return depth, k


def nested_dissection(rows: int, cols: int) -> np.ndarray:
    """A geometric nested-dissection elimination order of a rows × cols raster (flat indices).

    The raster is cut by one-cell-wide lines across its longer side, recursively (one line
    separates 8-neighbours too); cells are ordered leaves first, then separators from the
    deepest cut to the first. Fill-in of a 2-D grid is then O(n log n) and work O(n^1.5).
    """
    dr, kr = _cut_depths(rows)
    dc, kc = _cut_depths(cols)
    lr, lc = np.full(kr + 1, _BIG), np.full(kc + 1, _BIG)
    h, w, i, j, level = rows, cols, 0, 0, 0
    while i < kr or j < kc:
        if j >= kc or (i < kr and h >= w):
            lr[i], i, h = level, i + 1, (h - 1) // 2
        else:
            lc[j], j, w = level, j + 1, (w - 1) // 2
        level += 1
    row_level = np.where(dr < _BIG, lr[np.minimum(dr, kr)], _BIG)
    col_level = np.where(dc < _BIG, lc[np.minimum(dc, kc)], _BIG)
    cell_level = np.minimum(row_level[:, None], col_level[None, :]).ravel()
    return np.argsort(-cell_level, kind="stable")


class _SuperLUField:
    """SuperLU factorisation of A (see :class:`SteadyStateSolver`)."""

    def __init__(self, free: np.ndarray, gamma: float, neighbours: int = 8) -> None:
        self.free = free
        rows, cols = free.shape
        order = nested_dissection(rows, cols)
        order = order[free.ravel()[order]]
        n = len(order)
        pos = np.full((rows + 2, cols + 2), -1, np.int64)
        inner = np.full(rows * cols, -1, np.int64)
        inner[order] = np.arange(n)
        pos[1:-1, 1:-1] = inner.reshape(rows, cols)
        if neighbours == 8:
            offs = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if (dr, dc) != (0, 0)]
        else:
            offs = [(-1, 0), (1, 0), (0, -1), (0, 1)]
        here = pos[1:-1, 1:-1]
        ii, jj = [np.arange(n)], [np.arange(n)]
        for dr, dc in offs:
            there = pos[1 + dr : rows + 1 + dr, 1 + dc : cols + 1 + dc]
            link = (here >= 0) & (there >= 0)
            ii.append(here[link])
            jj.append(there[link])
        i, j = np.concatenate(ii), np.concatenate(jj)
        v = np.full(len(i), -1.0)
        v[:n] = neighbours + gamma * (1 + neighbours)
        a = sparse.csc_matrix((v, (i, j)), shape=(n, n))
        self._pos = inner
        self._n = n
        self._lu = (
            splu(a, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
            if n
            else None
        )

    def solve(self, goal: tuple[int, int]) -> np.ndarray:
        """x = A⁻¹ e_goal on the raster."""
        rows, cols = self.free.shape
        k = self._pos[goal[0] * cols + goal[1]]
        b = np.zeros(self._n)
        b[k] = 1.0
        x = self._lu.solve(b)
        u = np.zeros(rows * cols)
        u[self._pos >= 0] = x[self._pos[self._pos >= 0]]
        return u.reshape(rows, cols)


class SteadyStateSolver:
    """The factorised steady-state matrix of one free mask, reusable for any goal in it.

    The matrix A over all free cells (diagonal M + γ(1 + M), −1 between free M-neighbours)
    does not depend on the goal: the Dirichlet problem (u = 1 at the goal, every other row
    (M + γ(1 + M))·u_r − Σ_m u_m = 0) is solved by x = A⁻¹ e_goal, u = x / x_goal. A is
    factorised once, so a new goal on the same window costs a forward and a back pass.

    Args:
        free: (rows, cols) True where the robot may be.
        gamma: decay γ (see :func:`check_gamma`).
        neighbours: M, 8 (default) or 4.
        method: "fronts" (default: nested dissection with dense fronts,
            :mod:`ace_bt_plugins.planner.diffusion_nd`) or "superlu" (SuperLU in the
            nested-dissection order of :func:`nested_dissection`, no pivoting). Both are
            exact direct solves; they agree to ~1e-13 in log u.
    """

    def __init__(
        self, free: np.ndarray, gamma: float, neighbours: int = 8, method: str = "fronts"
    ) -> None:
        check_gamma(gamma, neighbours)
        if method not in ("fronts", "superlu"):
            raise ValueError(f"method must be 'fronts' or 'superlu', not {method!r}")
        self.free = np.array(free, dtype=bool)
        self.gamma, self.neighbours, self.method = float(gamma), int(neighbours), method
        if method == "fronts":
            self._impl = NestedDissection(self.free, self.gamma, self.neighbours)
        else:
            self._impl = _SuperLUField(self.free, self.gamma, self.neighbours)

    def matches(self, free: np.ndarray, gamma: float, neighbours: int) -> bool:
        """True if this factorisation belongs to the same mask, γ and M."""
        return (
            gamma == self.gamma
            and neighbours == self.neighbours
            and free.shape == self.free.shape
            and np.array_equal(free, self.free)
        )

    def log_field(self, goal: tuple[int, int]) -> np.ndarray:
        """log u with u = 1 at ``goal`` (a free cell); −inf off the goal's component."""
        if not self.free[goal]:
            raise ValueError(f"goal {goal} is not a free cell")
        x = self._impl.solve(goal)
        with np.errstate(divide="ignore"):
            out = np.log(np.maximum(x, 0.0) / x[goal])
        out[goal] = 0.0
        return out


def steady_state(
    free: np.ndarray,
    goal: tuple[int, int],
    gamma: float,
    neighbours: int = 8,
    method: str = "fronts",
) -> np.ndarray:
    """The converged field of the same update, solved directly; returns log u.

    One-off form of :class:`SteadyStateSolver` (factorise, then solve for ``goal``).
    """
    return SteadyStateSolver(free, gamma, neighbours, method).log_field(goal)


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
    cells: np.ndarray,
    blocked: np.ndarray,
    tol: float,
    min_len: float,
    mode: str,
    dist: np.ndarray | None = None,
    cap: float = 0.0,
    slack: float = 0.0,
) -> np.ndarray:
    """Straight-segment approximation of a cell path (units: cells, except ``dist``).

    ``mode`` "deviation" (minimal deviation): recursive split at the point farthest from the
    chord until every dropped point is within ``tol`` (pieces shorter than ``min_len`` stay
    whole). "shortest" (shortest way): start from the single chord start→goal and split only
    where a segment would enter ``blocked``. In both modes every segment is then checked
    and split again (at its farthest dropped point) until none fails, so the result is as safe
    as the cell path: a segment fails if it enters ``blocked``, or, given ``dist`` (each cell's
    distance to the nearest raw obstacle, any unit), if its least ``dist`` is below the least
    ``dist`` of the cells it replaces, capped at ``cap``, less ``slack`` (the corner-cutting
    check: a chord may not pass a corner nearer than the path it replaces did, up to ``cap``).
    """
    pts = np.asarray(cells, dtype=float)
    if mode == "shortest":
        keep = [0, len(pts) - 1] if len(pts) > 1 else [0]
    elif mode == "deviation":
        keep = [int(i) for i in simplify_indices(pts, tol, min_len)]
    else:
        raise ValueError(f"segment mode must be 'deviation' or 'shortest', not {mode!r}")
    if dist is not None:
        idx = np.clip(np.rint(pts).astype(np.int64), 0, np.array(dist.shape) - 1)
        own = np.minimum(dist[idx[:, 0], idx[:, 1]], cap)
    while len(keep) > 1:
        a, b = pts[keep[:-1]], pts[keep[1:]]
        ok = line_of_sight(blocked, a, b)
        if dist is not None:
            # least own clearance over cells keep[s]..keep[s + 1], both ends included
            need = np.minimum(np.minimum.reduceat(own, keep[:-1]), own[keep[1:]])
            ok &= segment_min(dist, a, b) >= need - slack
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
