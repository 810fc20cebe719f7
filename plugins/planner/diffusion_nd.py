"""A nested-dissection direct solver for the steady-state diffusion field (ALGORITHMS §10).

What it is: an exact (direct) solver for A x = e_goal, where A is the steady-state matrix of
the non-oscillating update over the whole window — diagonal M + γ(1 + M) on free cells, −1
between free M-neighbours, and an identity row for every blocked cell — factorised once per
free mask, so repeated queries on an unchanged window cost only a forward and a back pass.
The field with u = 1 at the goal is u = x / x_goal: every row but the goal's says
(M + γ(1 + M))·u_r − Σ_m u_m = 0, which is exactly the Dirichlet problem
:func:`~ace_bt_plugins.planner.diffusion_core.steady_state` states.

Method: the window is cut recursively by one-cell-wide lines (the separators; one cell
separates 8-neighbours too) across the longer side of each box, down to boxes of at most
2 × 2 cells. Every box's unknowns are eliminated onto the ring of cells around it (a dense
Schur complement, the "front" of a multifrontal factorisation), bottom-up. Boxes of one
level with the same shape and the same sides inside the window share one index pattern, so
a level is a few batched dense numpy operations rather than a loop over boxes; boxes whose
fronts are equal (same free cells, same children's factors — most boxes of open ground)
share one factorisation. Separators of at least 48 cells use a per-box Cholesky factor
(triangular solve, W^T·W through syrk), shorter ones a batched inverse. The back pass
recovers the separators top-down (the forward pass of the right-hand side e_goal touches
only the boxes that contain the goal). Cost with one BLAS thread (2 loaded cores): the 400 × 400
bench window (few obstacles) 0.25–0.4 s to factorise and solve, then ~50 ms per further goal;
a cluttered one (21 % blocked in blobs) ~0.65 s, where SuperLU takes ~0.7–1.1 s; ~20 MB of
stored factors against SuperLU's ~300 MB. Multi-threaded BLAS on an oversubscribed machine
(load 4–6 on 2 cores) slowed the factorisation down 4–25× (one query 1–7 s), so the solver
runs its dense blocks with one OpenBLAS thread by default (``threads``;
:mod:`~ace_bt_plugins.planner.blas_threads`), whatever the process has set.

Accuracy: A is a symmetric, diagonally dominant M-matrix and so is every Schur complement;
their inverses are non-negative, the couplings non-positive and the right-hand side
non-negative, so every product and sum in both passes adds terms of one sign and no
cancellation occurs outside the pivots. The far field is therefore accurate relative to its
own size (not merely to 1e-16 of the goal's value), like SuperLU's factorisation of the same
M-matrix: on the 400 × 400 bench window (u down to e^-82) the two agree to ~1e-13 in log u.
Values below float64's range (~e^-745) still underflow to 0. What it is not: a general sparse
solver (it knows only this stencil on a raster).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_triangular

from .blas_threads import blas_threads

_LEAF = 2  # boxes of at most 2 × 2 cells are eliminated whole
_CHOLESKY = 48  # separators at least this long: per-box Cholesky (triangular solves, syrk)


def _unique_rows(sig: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(first row of each distinct row, index of each row's distinct row) of an int array:
    rows are hashed to 64 bits, and the grouping is checked exactly (np.unique on a collision)."""
    weights = np.random.default_rng(0).integers(1, 2**63, sig.shape[1], dtype=np.uint64) | 1
    with np.errstate(over="ignore"):
        h = (sig.astype(np.uint64) * weights).sum(axis=1, dtype=np.uint64)
    _, rep, kind = np.unique(h, return_index=True, return_inverse=True)
    kind = kind.ravel()
    if not np.array_equal(sig, sig[rep[kind]]):
        _, rep, kind = np.unique(sig, axis=0, return_index=True, return_inverse=True)
        kind = kind.ravel()
    return rep, kind


def _tri(low: np.ndarray, b: np.ndarray, trans: int = 0) -> np.ndarray:
    return solve_triangular(low, b, lower=True, trans=trans, check_finite=False)


def _ring(h: int, w: int, sides: tuple[bool, bool, bool, bool]) -> np.ndarray:
    """Offsets of the cells around an h × w box on the sides (top, bottom, left, right)
    that lie inside the window, corners included where both sides do."""
    top, bottom, left, right = sides
    out = []
    if top:
        out += [(-1, c) for c in range(w)]
    if bottom:
        out += [(h, c) for c in range(w)]
    if left:
        out += [(r, -1) for r in range(h)]
    if right:
        out += [(r, w) for r in range(h)]
    for a, b, cell in (
        (top, left, (-1, -1)),
        (top, right, (-1, w)),
        (bottom, left, (h, -1)),
        (bottom, right, (h, w)),
    ):
        if a and b:
            out.append(cell)
    return np.array(out, dtype=np.int64).reshape(-1, 2)


@dataclass
class _Group:
    """Boxes of one level with one index pattern (same shape, same sides inside)."""

    boxes: np.ndarray  # (nb,) indices of the boxes in their level
    origins: np.ndarray  # (nb, 2) top-left cells
    hw: tuple[int, int]  # box shape
    offsets: np.ndarray  # (ms + mb, 2) front cells relative to the origin: separator first
    ms: int  # separator size
    axis: int | None  # the separator's direction (0: a row), None for a leaf
    child_maps: list = field(default_factory=list)  # per child k: (group, its rows, positions)
    inv: np.ndarray | None = None  # (nk, ms, ms) inverse of the separator block
    x: np.ndarray | list | None = None  # (nk, ms, mb) inv @ F_sB, or L⁻¹ F_sB with chol
    upd: np.ndarray | None = None  # (nk, mb, mb) Schur complement onto the ring
    rhs: np.ndarray | None = None  # (nb, mb) the right-hand side carried onto the ring
    a: np.ndarray | None = None  # (nb, ms) inv @ f_s
    chol: list | None = None  # per factor: Cholesky L of the separator block (large ones)
    kind: np.ndarray | None = None  # (nb,) which of the shared factorisations each box uses


class NestedDissection:
    """The factorised steady-state matrix of one free mask (see the module docstring).

    Args:
        free: (rows, cols) True where the robot may be.
        gamma: decay γ.
        neighbours: M, 8 or 4.
        threads: OpenBLAS threads for the factorisation and the solves (None: as set
            outside; the default 1 is the fastest on a busy machine, see
            :mod:`~ace_bt_plugins.planner.blas_threads`).
    """

    def __init__(
        self, free: np.ndarray, gamma: float, neighbours: int = 8, threads: int | None = 1
    ) -> None:
        self.shape = free.shape
        fp = np.zeros((free.shape[0] + 2, free.shape[1] + 2), bool)
        fp[1:-1, 1:-1] = free
        self._fp = fp
        self._diag = neighbours + gamma * (1 + neighbours)
        self._nb = neighbours
        self.threads = threads
        self._levels = self._build()
        with blas_threads(threads):
            self._factor()

    def _build(self) -> list[list[_Group]]:
        """Top-down: the groups of every level, children linked to their parents' fronts."""
        rows, cols = self.shape
        boxes = np.array([[0, 0, rows, cols]], np.int64)  # r0, c0, h, w
        levels: list[list[_Group]] = []
        links: list = []  # (parent group, shift, child box indices) from the level above
        while len(boxes):
            groups, inverse, row = self._groups(boxes)
            for parent, shift, idx in links:
                child = groups[int(inverse[idx[0]])]
                h, w = parent.hw
                loc = np.full((h + 2, w + 2), -1, np.int64)
                loc[parent.offsets[:, 0] + 1, parent.offsets[:, 1] + 1] = np.arange(
                    len(parent.offsets)
                )
                ring = child.offsets[child.ms :] + np.array(shift) + 1
                parent.child_maps.append((child, row[idx], loc[ring[:, 0], ring[:, 1]]))
            levels.append(groups)
            links, parts, n = [], [], 0
            for g in groups:
                if g.axis is None:
                    continue
                h, w = g.hw
                m = (h - 1) // 2 if g.axis == 0 else (w - 1) // 2
                if g.axis == 0:
                    halves = [(0, 0, m, w), (m + 1, 0, h - 1 - m, w)]
                else:
                    halves = [(0, 0, h, m), (0, m + 1, h, w - 1 - m)]
                for sr, sc, ch, cw in halves:
                    part = np.empty((len(g.boxes), 4), np.int64)
                    part[:, 0] = g.origins[:, 0] + sr
                    part[:, 1] = g.origins[:, 1] + sc
                    part[:, 2], part[:, 3] = ch, cw
                    parts.append(part)
                    links.append((g, (sr, sc), np.arange(n, n + len(part))))
                    n += len(part)
            boxes = np.concatenate(parts) if parts else np.empty((0, 4), np.int64)
        return levels

    def _groups(self, boxes: np.ndarray) -> tuple[list[_Group], np.ndarray, np.ndarray]:
        """Group one level's boxes by (shape, sides inside the window)."""
        rows, cols = self.shape
        r0, c0, h, w = boxes.T
        sides = (r0 > 0) + 2 * (r0 + h < rows) + 4 * (c0 > 0) + 8 * (c0 + w < cols)
        code = (h * (cols + 1) + w) * 16 + sides
        ucode, inverse = np.unique(code, return_inverse=True)
        keys = [
            (
                int(k // 16 // (cols + 1)),
                int(k // 16 % (cols + 1)),
                *((int(k % 16) >> b) & 1 for b in range(4)),
            )
            for k in ucode
        ]
        row = np.zeros(len(boxes), np.int64)
        groups = []
        for g, (kh, kw, *sides) in enumerate(keys):
            members = np.nonzero(inverse == g)[0]
            row[members] = np.arange(len(members))
            if max(kh, kw) <= _LEAF:
                rr, cc = np.mgrid[0:kh, 0:kw]
                sep, axis = np.stack([rr.ravel(), cc.ravel()], axis=1), None
            elif kh >= kw:
                sep, axis = np.stack([np.full(kw, (kh - 1) // 2), np.arange(kw)], 1), 0
            else:
                sep, axis = np.stack([np.arange(kh), np.full(kh, (kw - 1) // 2)], 1), 1
            offs = np.concatenate([sep, _ring(kh, kw, tuple(bool(v) for v in sides))])
            groups.append(_Group(members, boxes[members, :2], (kh, kw), offs, len(sep), axis))
        return groups, inverse, row

    def _cells(self, g: _Group, part: slice) -> tuple[np.ndarray, np.ndarray]:
        """Padded-array coordinates (nb, m) of the group's front cells ``part``."""
        o = g.offsets[part]
        return g.origins[:, :1] + o[None, :, 0] + 1, g.origins[:, 1:] + o[None, :, 1] + 1

    def _factor(self) -> None:
        """Bottom-up elimination of every box onto its ring; boxes whose fronts are equal
        (same free cells, same children's factors) share one factorisation."""
        below: list[_Group] = []
        for groups in reversed(self._levels):
            for g in groups:
                self._factor_group(g)
            for child in below:
                child.upd = None
            below = groups

    def _factor_group(self, g: _Group) -> None:
        r, c = self._cells(g, slice(None))
        fr = self._fp[r, c]
        sig = [fr.astype(np.int64)]
        sig += [child.kind[rows][:, None] for child, rows, _ in g.child_maps]
        rep, kind = _unique_rows(np.concatenate(sig, axis=1))
        g.kind = kind
        fr = fr[rep]
        m, ms = len(g.offsets), g.ms
        f = np.zeros((len(rep), m, m))
        idx = np.arange(ms)
        f[:, idx, idx] = np.where(fr[:, :ms], self._diag, 1.0)
        dr = g.offsets[:ms, None, 0] - g.offsets[None, :, 0]
        dc = g.offsets[:ms, None, 1] - g.offsets[None, :, 1]
        if self._nb == 8:
            adj = np.maximum(np.abs(dr), np.abs(dc)) == 1
        else:
            adj = np.abs(dr) + np.abs(dc) == 1
        i, j = np.nonzero(adj)
        val = -(fr[:, i] & fr[:, j]).astype(float)
        f[:, i, j] = val
        f[:, j, i] = val
        flat = f.reshape(len(rep), m * m)
        for child, rows, fpos in g.child_maps:
            cu = child.upd[child.kind[rows[rep]]]
            flat[:, (fpos[:, None] * m + fpos[None, :]).ravel()] += cu.reshape(len(rep), -1)
        if ms >= _CHOLESKY:
            g.chol, g.x = [], []
            g.upd = np.ascontiguousarray(f[:, ms:, ms:])
            for k, fk in enumerate(f):
                low = np.linalg.cholesky(fk[:ms, :ms])
                w = solve_triangular(low, fk[:ms, ms:], lower=True, check_finite=False)
                g.upd[k] -= w.T @ w
                g.chol.append(low)
                g.x.append(w)
        else:
            g.inv = np.linalg.inv(f[:, :ms, :ms])
            g.x = g.inv @ np.ascontiguousarray(f[:, :ms, ms:])
            g.upd = f[:, ms:, ms:] - np.ascontiguousarray(f[:, ms:, :ms]) @ g.x

    def solve(self, goal: tuple[int, int]) -> np.ndarray:
        """x with A x = e_goal over the window (non-negative; 0 off the goal's component)."""
        with blas_threads(self.threads):
            return self._solve(goal)

    def _solve(self, goal: tuple[int, int]) -> np.ndarray:
        gr, gc = goal
        for groups in reversed(self._levels):  # forward: only the boxes around the goal
            for g in groups:
                ms, mb = g.ms, len(g.offsets) - g.ms
                g.a, g.rhs = np.zeros((len(g.boxes), ms)), np.zeros((len(g.boxes), mb))
                h, w = g.hw
                o = g.origins
                hit = np.nonzero(
                    (o[:, 0] <= gr) & (gr < o[:, 0] + h) & (o[:, 1] <= gc) & (gc < o[:, 1] + w)
                )[0]
                if not len(hit):
                    continue
                b = int(hit[0])
                f = np.zeros(ms + mb)
                f[:ms] = np.all(g.offsets[:ms] == (gr - o[b, 0], gc - o[b, 1]), axis=1)
                for child, rows, fpos in g.child_maps:
                    f[fpos] += child.rhs[rows[b]]
                k = g.kind[b]
                if g.chol is None:
                    g.a[b] = g.inv[k] @ f[:ms]
                    g.rhs[b] = f[ms:] - g.x[k].T @ f[:ms]
                else:  # a holds y = L⁻¹ f_s here
                    g.a[b] = _tri(g.chol[k], f[:ms])
                    g.rhs[b] = f[ms:] - g.x[k].T @ g.a[b]
        x = np.zeros(self._fp.shape)
        for groups in self._levels:
            for g in groups:
                rs, cs = self._cells(g, slice(0, g.ms))
                rb, cb = self._cells(g, slice(g.ms, None))
                xb = x[rb, cb]
                if g.chol is None:
                    x[rs, cs] = g.a - np.einsum("bij,bj->bi", g.x[g.kind], xb)
                else:
                    x[rs, cs] = [
                        _tri(g.chol[k], y - g.x[k] @ v, trans=1)
                        for k, y, v in zip(g.kind, g.a, xb, strict=True)
                    ]
                g.a = g.rhs = None
        return x[1 : self.shape[0] + 1, 1 : self.shape[1] + 1]
