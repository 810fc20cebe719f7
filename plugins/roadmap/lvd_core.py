"""Local Voronoi diagram of the traversable region (Castejón et al. §6.4; ALGORITHMS §7).

What it is: plain functions for one local model — the binary workspace image at a chosen
cell size, generator clusters, per-cluster distances, and the region / edge / node labelling
with the discretisation error — and :class:`CentreOfMassModel`, the incremental global model
(§6.5). What it is not: the stage plugin (:mod:`lvd`).

Steps, as implemented:

1. **Image**: the fused grid's window is resampled to ``cell_m`` cells by max pooling of the
   obstacle mask (a coarse cell is blocked if any fine cell in it is; the pooling factor is
   ``round(cell_m / resolution)``, at least 1, so the effective cell is a multiple of the
   grid's). Generator (border) points are blocked cells with a free 8-neighbour.
2. **Clustering**: two border points with a free gap narrower than ``robot_size_m``
   between them (centre distance less one cell) belong to the same generator — the paper's
   circular kernel of the robot's size, done exactly with ``cKDTree.query_pairs`` and
   connected components rather than a raster dilation, so that the rule does not depend on
   the cell size.
3. **Distances**: one Euclidean distance transform per cluster, restricted to the cluster's
   bounding box grown by ``max_distance_m``; each free cell keeps its three nearest clusters
   with their distances and nearest generator points.
4. **Labelling** with the discretisation error: for a cell and a generator point at offsets
   (|Δx|, |Δy|) with cell size R, ``d_max = sqrt((|Δx|+R)² + (|Δy|+R)²)`` and
   ``E = d_max - d``; for the nearest clusters A, B, C (distances d1 <= d2 <= d3) with E the
   largest error of the pairs involved: **node** if ``d3 - d1 <= 2E``, else **edge** if
   ``d2 - d1 <= 2E``, else **region** of A. Only observed free cells within
   ``max_distance_m`` of a generator and with a clearance (distance to the nearest
   generator cell's edge, i.e. the centre distance less half a cell) of at least
   ``min_clearance_m`` are labelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ace_bt.grid import P_OCC

REGION, EDGE, NODE = 1, 2, 3
"""Cell labels of :func:`label_lvd` (0: blocked, unobserved or out of reach)."""


@dataclass(frozen=True)
class LvdParams:
    """Parameters of the LVD roadmap."""

    cell_m: float = 0.2
    """LVD cell size (the paper compares 0.2 and 0.5 m)."""
    p_occ: float = P_OCC
    """Cells with p >= p_occ are obstacles."""
    robot_size_m: float = 0.8
    """Border points closer than this (the robot's diameter) belong to one generator."""
    max_distance_m: float = 10.0
    """Cells farther than this from every generator are not labelled."""
    min_clearance_m: float = 0.4
    """Cells closer than this to a generator are not labelled (the robot radius)."""
    window_m: float = 30.0
    """Side of the square local window, centred where the grid last changed."""
    r_max_m: float = 1.0
    """Centre-of-mass radius of the incremental global model (eq 6.30), at least..."""
    r_max_cells: float = 3.0
    """...this many LVD cells (r_max depends on the cell size: a coarser diagram has wider
    edge bands, which one centre of mass should span)."""
    node_fraction: float = 0.25
    """A centre of mass is a junction if at least this fraction of its points were nodes."""
    period_s: float = 1.0
    """The runner calls the roadmap at most this often (seconds of simulated time)."""

    def r_max(self, cell: float) -> float:
        """The centre-of-mass radius for LVD cells of size ``cell``."""
        return max(self.r_max_m, self.r_max_cells * cell)


@dataclass
class LocalLvd:
    """One local diagram: labels on the coarse image and its geometry."""

    labels: np.ndarray  # (rows, cols) uint8: 0, REGION, EDGE, NODE
    clearance: np.ndarray  # (rows, cols) clearance (m) of labelled cells, inf elsewhere
    cluster_count: int
    origin: tuple[float, float]  # metric lower-left corner of cell (0, 0)
    cell: float

    def points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Edge and node cells: (rc (K, 2), xy (K, 2), is_node (K,), clearance (K,)),
        in row-major order."""
        rc = np.argwhere(self.labels >= EDGE)
        xy = np.stack(
            [
                self.origin[0] + (rc[:, 1] + 0.5) * self.cell,
                self.origin[1] + (rc[:, 0] + 0.5) * self.cell,
            ],
            axis=1,
        )
        lab = self.labels[rc[:, 0], rc[:, 1]]
        return rc, xy, lab == NODE, self.clearance[rc[:, 0], rc[:, 1]]


def pool(mask: np.ndarray, factor: int, fill: bool = False) -> np.ndarray:
    """Block-reduce a boolean raster by ``factor``: the logical OR over each block (cells
    missing at the far edges count as ``fill``)."""
    if factor == 1:
        return mask.copy()
    ny, nx = mask.shape
    py, px = (-ny) % factor, (-nx) % factor
    m = np.pad(mask, ((0, py), (0, px)), constant_values=fill)
    return m.reshape(m.shape[0] // factor, factor, m.shape[1] // factor, factor).any(axis=(1, 3))


def cluster_borders(occupied: np.ndarray, cell: float, size_m: float) -> np.ndarray:
    """Border points and their generator labels.

    Returns:
        An int32 raster: -1 off the border, else the cluster index (0..K-1).
    """
    free = ~occupied
    near_free = ndimage.binary_dilation(free, structure=np.ones((3, 3), dtype=bool))
    border = occupied & near_free
    rc = np.argwhere(border)
    out = np.full(occupied.shape, -1, dtype=np.int32)
    if rc.shape[0] == 0:
        return out
    # the free gap between two border cells is their centre distance less one cell
    pairs = cKDTree(rc * cell).query_pairs(size_m + cell * (1 - 1e-9), output_type="ndarray")
    n = rc.shape[0]
    adj = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), (n, n))
    _, lab = connected_components(adj, directed=False)
    out[rc[:, 0], rc[:, 1]] = lab
    return out


def label_lvd(
    occupied: np.ndarray,
    observed: np.ndarray,
    cell: float,
    params: LvdParams,
    origin: tuple[float, float] = (0.0, 0.0),
) -> LocalLvd:
    """Label every cell of a local image as region / Voronoi edge / Voronoi node.

    Args:
        occupied: blocked cells of the local image (at cell size ``cell``).
        observed: observed cells of the same image.
        cell: cell size R (m).
        params: the LVD's parameters.
        origin: metric lower-left corner of the image.

    Returns:
        The local diagram.
    """
    clusters = cluster_borders(occupied, cell, params.robot_size_m)
    k = int(clusters.max()) + 1
    shape = occupied.shape
    d = np.full((3, *shape), np.inf, dtype=np.float64)
    gr = np.zeros((3, *shape), dtype=np.int32)
    gc = np.zeros((3, *shape), dtype=np.int32)
    reach = int(np.ceil(params.max_distance_m / cell))
    rows, cols = np.nonzero(clusters >= 0)
    lab_at = clusters[rows, cols]
    order = np.argsort(lab_at, kind="stable")
    splits = np.searchsorted(lab_at[order], np.arange(k + 1))
    for c in range(k):
        idx = order[splits[c] : splits[c + 1]]
        _merge_cluster(d, gr, gc, rows[idx], cols[idx], reach, shape)
    rr, cc = np.indices(shape)
    err = [_error(rr, cc, gr[i], gc[i], cell) for i in range(3)]
    dm = d * cell
    e12 = np.maximum(err[0], err[1])
    e123 = np.maximum(e12, err[2])
    with np.errstate(invalid="ignore"):  # inf - inf where fewer than three clusters reach
        node = dm[2] - dm[0] <= 2.0 * e123
        edge = (dm[1] - dm[0] <= 2.0 * e12) & ~node
    clear = dm[0] - 0.5 * cell  # to the generator cell's edge, as extended_voronoi reports
    ok = ~occupied & observed & (dm[0] <= params.max_distance_m)
    ok &= clear >= params.min_clearance_m
    labels = np.zeros(shape, dtype=np.uint8)
    labels[ok] = REGION
    labels[ok & edge] = EDGE
    labels[ok & node] = NODE
    return LocalLvd(labels, np.where(ok, clear, np.inf), k, origin, cell)


def _merge_cluster(d, gr, gc, rows, cols, reach, shape) -> None:
    r0, r1 = max(0, rows.min() - reach), min(shape[0], rows.max() + reach + 1)
    c0, c1 = max(0, cols.min() - reach), min(shape[1], cols.max() + reach + 1)
    gen = np.ones((r1 - r0, c1 - c0), dtype=bool)
    gen[rows - r0, cols - c0] = False
    dk, (fr, fc) = ndimage.distance_transform_edt(gen, return_indices=True)
    fr = fr + r0
    fc = fc + c0
    win = (slice(None), slice(r0, r1), slice(c0, c1))
    dw, grw, gcw = d[win], gr[win], gc[win]  # views
    c1m = dk < dw[0]
    c2m = ~c1m & (dk < dw[1])
    c3m = ~c1m & ~c2m & (dk < dw[2])
    for arr, new in ((dw, dk), (grw, fr), (gcw, fc)):
        arr[2] = np.where(c1m | c2m, arr[1], np.where(c3m, new, arr[2]))
        arr[1] = np.where(c1m, arr[0], np.where(c2m, new, arr[1]))
        arr[0] = np.where(c1m, new, arr[0])


def _error(rr, cc, gr, gc, cell) -> np.ndarray:
    dy = np.abs(rr - gr) * cell
    dx = np.abs(cc - gc) * cell
    return np.hypot(dx + cell, dy + cell) - np.hypot(dx, dy)


class CentreOfMassModel:
    """The incremental global model: LVD points clustered into centres of mass (eq 6.29,
    6.30), connected where points of two centres were 8-adjacent cells of one local diagram.

    Each point joins the nearest centre within ``r_max`` (which then moves to the mean of its
    points), or starts a new one. Points are taken in row-major order of their local image,
    so the model is deterministic.

    Args:
        r_max: the joining radius (m).
    """

    def __init__(self, r_max: float) -> None:
        self.r_max = r_max
        self._sx: list[float] = []
        self._sy: list[float] = []
        self._n: list[int] = []
        self._nodes: list[int] = []
        self._clear: list[float] = []
        self.links: dict[tuple[int, int], int] = {}
        self._buckets: dict[tuple[int, int], list[int]] = {}
        self._bucket_of: list[tuple[int, int]] = []

    def __len__(self) -> int:
        return len(self._n)

    @property
    def centres(self) -> np.ndarray:
        """(K, 2) centres of mass (eq 6.29)."""
        n = np.maximum(np.array(self._n, dtype=float), 1.0)
        return np.stack([np.array(self._sx) / n, np.array(self._sy) / n], axis=1).reshape(-1, 2)

    @property
    def count(self) -> np.ndarray:
        """(K,) points per centre."""
        return np.array(self._n, dtype=np.int64)

    @property
    def nodes(self) -> np.ndarray:
        """(K,) Voronoi-node points per centre."""
        return np.array(self._nodes, dtype=np.int64)

    @property
    def clear_sum(self) -> np.ndarray:
        """(K,) summed clearance of each centre's points (m)."""
        return np.array(self._clear, dtype=float)

    def add(self, local: LocalLvd) -> None:
        """Merge one local diagram (its points already in the map frame)."""
        rc, xy, is_node, clear = local.points()
        if len(xy) == 0:
            return
        assign = np.empty(len(xy), dtype=np.int64)
        sx, sy, n = self._sx, self._sy, self._n
        for i, (x, y, nd, c) in enumerate(
            zip(xy[:, 0].tolist(), xy[:, 1].tolist(), is_node.tolist(), clear.tolist(), strict=True)
        ):
            j = self._nearest(x, y)
            if j < 0:
                j = len(n)
                sx.append(0.0)
                sy.append(0.0)
                n.append(0)
                self._nodes.append(0)
                self._clear.append(0.0)
                self._bucket_of.append(self._key(x, y))
                self._buckets.setdefault(self._bucket_of[j], []).append(j)
            sx[j] += x
            sy[j] += y
            n[j] += 1
            self._nodes[j] += nd
            self._clear[j] += c
            self._rebucket(j)
            assign[i] = j
        self._link(rc, assign, local.labels.shape)

    def _key(self, x: float, y: float) -> tuple[int, int]:
        return (math.floor(x / self.r_max), math.floor(y / self.r_max))

    def _nearest(self, x: float, y: float) -> int:
        """The nearest centre within r_max (eq 6.30), -1 if none (ties: the older one)."""
        kx, ky = self._key(x, y)
        best, best_d = -1, self.r_max
        sx, sy, n = self._sx, self._sy, self._n
        for bx in (kx - 1, kx, kx + 1):
            for by in (ky - 1, ky, ky + 1):
                for j in self._buckets.get((bx, by), ()):
                    dist = math.hypot(x - sx[j] / n[j], y - sy[j] / n[j])
                    if dist < best_d or (dist == best_d and j < best):
                        best, best_d = j, dist
        return best

    def _rebucket(self, j: int) -> None:
        key = self._key(self._sx[j] / self._n[j], self._sy[j] / self._n[j])
        old = self._bucket_of[j]
        if key != old:
            self._buckets[old].remove(j)
            self._buckets.setdefault(key, []).append(j)
            self._bucket_of[j] = key

    def _link(self, rc: np.ndarray, assign: np.ndarray, shape: tuple[int, int]) -> None:
        owner = np.full(shape, -1, dtype=np.int64)
        owner[rc[:, 0], rc[:, 1]] = assign
        pad = np.pad(owner, 1, constant_values=-1)
        for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
            other = pad[rc[:, 0] + 1 + dr, rc[:, 1] + 1 + dc]
            ok = (other >= 0) & (other != assign)
            a = np.minimum(assign[ok], other[ok])
            b = np.maximum(assign[ok], other[ok])
            for pair in zip(a.tolist(), b.tolist(), strict=True):
                self.links[pair] = self.links.get(pair, 0) + 1
