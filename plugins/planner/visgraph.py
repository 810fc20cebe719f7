"""The combined bounding-box visibility + Voronoi graph of ALGORITHMS §4, on one window.

What it is: plain numpy/scipy functions that build the graph on a crop window's rasters
(``raw`` blocked cells, ``inflated`` by the robot radius plus a margin) and update it
incrementally when some cells change, and a query that links start and goal into it and runs
a shortest-path search. What it is not: the plugin (window choice, caching, errors:
:mod:`ace_bt_plugins.planner.visibility_voronoi`).

Nodes (integer window cells):

* **box vertices** — the four cells just outside the bounding box of each 8-connected
  component of the inflated obstacles (``ndimage.label`` + ``find_objects``), kept when free.
  Each remembers which corner it is (``signs``), for the bitangent test: an edge at a corner
  with row/col signs (sr, sc) is kept only if its direction (dr, dc) has
  ``sr·sc·dr·dc <= 0`` (the box's two sides at that corner lie on one side of the line).
* **Voronoi samples** — of the roadmap stage's graph when one is given (its junction nodes,
  and its polylines' cells), else of one computed here: a cell is on the generalized Voronoi
  graph when its nearest raw obstacle cell (EDT feature transform) and a 4-neighbour's are
  farther apart than ``ratio`` times the sum of their clearances (this drops the spurious
  branches that small bumps and concave corners cause; of the pair, the cell of larger
  clearance is kept, so the line is about one cell thick), and its clearance exceeds the
  inflation. Samples: in each tile, and for each Voronoi component crossing it, the cell of
  largest clearance (junctions, open places) and of least clearance (bottlenecks, so a gap
  between two pieces of furniture gets its node); tiles are ``spacing`` wide, or
  ``narrow_spacing`` where the clearance is under ``narrow_clearance``. Tiles are anchored to
  the window, so samples are stable under local changes.

Edges: visibility (the segment's cells all outside the inflated obstacles, sampled every half cell,
all candidate segments tested at once): every bitangent box–box pair, and pairs with a Voronoi
sample closer than ``max_edge``; an edge between two Voronoi samples must keep ``voronoi_keep`` of
its ends' clearance (it follows the Voronoi graph). Each edge stores its length and its clearance
(least obstacle distance along it). Edge cost is the line integral of ``1 + w·φ``, with the
penalty φ = clip(1 − clear' / c_ref, 0, 1) and ``clear'`` a cell's clearance beyond the
inflation (sampled along the edge); ``w = 0`` is the paper's plain Euclidean cost. Because the
penalty is integrated, an edge that passes one corner briefly costs little more than its
length, while one that hugs a wall along its length costs up to ``1 + w`` times it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.planner.common import clearance_penalty
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from ace_bt.gridops import inflate, line_of_sight, resample_polyline, segment_mean, segment_min
from ace_bt.messages import Roadmap

BOX = 0
VORONOI = 1
_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class GraphParams:
    """Graph construction parameters (lengths in metres)."""

    inflation: float = 0.45
    spacing: float = 2.0
    ratio: float = 0.75
    max_edge: float = 15.0
    clearance_weight: float = 0.0
    clearance_ref: float = 0.3
    voronoi_keep: float = 0.9
    narrow_clearance: float = 1.0
    narrow_spacing: float = 0.4
    local_pad: float = 6.0


@dataclass
class VisGraph:
    """One window's graph. Nodes are integer window cells; edges (i < j) index them."""

    raw: np.ndarray
    inflated: np.ndarray
    dist: np.ndarray
    resolution: float
    nodes: np.ndarray
    kind: np.ndarray
    signs: np.ndarray
    edges: np.ndarray
    length: np.ndarray
    clear: np.ndarray
    cost: np.ndarray
    penalty: np.ndarray | None = None
    vor: np.ndarray | None = None

    def keys(self) -> np.ndarray:
        """One integer per node: kind and cell."""
        return node_keys(self.nodes, self.kind, self.raw.shape)


def node_keys(nodes: np.ndarray, kind: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Integer identity of each node (kind, row, col)."""
    rows, cols = shape
    return kind.astype(np.int64) * rows * cols + nodes[:, 0].astype(np.int64) * cols + nodes[:, 1]


# ------------------------------------------------------------------------- nodes --


def box_vertices(inflated: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Free cells just outside each inflated component's bounding box, and their corner signs."""
    labels, n = ndimage.label(inflated, structure=_EIGHT)
    if n == 0:
        return np.zeros((0, 2), np.int64), np.zeros((0, 2), np.int8)
    sl = ndimage.find_objects(labels)
    b = np.array([[s[0].start, s[0].stop, s[1].start, s[1].stop] for s in sl], dtype=np.int64)
    r_lo, r_hi, c_lo, c_hi = b[:, 0] - 1, b[:, 1], b[:, 2] - 1, b[:, 3]
    rc = np.concatenate(
        [
            np.stack([r_lo, c_lo], 1),
            np.stack([r_lo, c_hi], 1),
            np.stack([r_hi, c_lo], 1),
            np.stack([r_hi, c_hi], 1),
        ]
    )
    m = len(b)
    signs = np.repeat(np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]], np.int8), m, axis=0)
    rows, cols = inflated.shape
    ok = (rc[:, 0] >= 0) & (rc[:, 0] < rows) & (rc[:, 1] >= 0) & (rc[:, 1] < cols)
    rc, signs = rc[ok], signs[ok]
    ok = ~inflated[rc[:, 0], rc[:, 1]]
    rc, signs = rc[ok], signs[ok]
    key = rc[:, 0] * cols + rc[:, 1]
    _, first, count = np.unique(key, return_index=True, return_counts=True)
    rc, signs = rc[first], signs[first].copy()
    signs[count > 1] = 0  # a shared corner of two boxes: no tangency constraint
    return rc, signs


def voronoi_mask(
    raw: np.ndarray, resolution: float, inflation: float, ratio: float
) -> tuple[np.ndarray, np.ndarray]:
    """Pruned generalized Voronoi cells (module docstring) and the distance map (m)."""
    if not raw.any():
        return np.zeros(raw.shape, bool), np.full(raw.shape, np.inf, np.float32)
    d, (fr, fc) = ndimage.distance_transform_edt(~raw, return_indices=True)
    d = d.astype(np.float32)
    vor = np.zeros(raw.shape, bool)
    for ax in (0, 1):
        p = (slice(None, -1), slice(None)) if ax == 0 else (slice(None), slice(None, -1))
        q = (slice(1, None), slice(None)) if ax == 0 else (slice(None), slice(1, None))
        sep2 = (fr[p] - fr[q]).astype(np.float32) ** 2 + (fc[p] - fc[q]).astype(np.float32) ** 2
        thr = np.maximum(ratio * (d[p] + d[q]), 2.0)
        hit = sep2 >= thr * thr
        p_ge = d[p] >= d[q]
        vor[p] |= hit & p_ge  # keep the ridge side of the pair: a line about one cell thick
        vor[q] |= hit & ~p_ge
    dist = d * np.float32(resolution)
    vor &= dist > inflation
    return vor, dist


def tile_samples(mask: np.ndarray, dist: np.ndarray, tile: int) -> np.ndarray:
    """Samples of the Voronoi cells: in each ``tile``×``tile`` block and for each 8-connected
    Voronoi component passing through it, the cell of largest ``dist`` (junctions, open
    places) and the cell of least ``dist`` (bottlenecks, so that narrow gaps get a node).

    Returns:
        (N, 2) cells.
    """
    r, c = np.nonzero(mask)
    if len(r) == 0:
        return np.zeros((0, 2), np.int64)
    lab, n = ndimage.label(mask, structure=_EIGHT)
    tid = (r // tile) * (mask.shape[1] // tile + 1) + c // tile
    key = tid * (n + 1) + lab[r, c]
    d = dist[r, c]
    picks = []
    for sign in (-1.0, 1.0):
        order = np.lexsort((sign * d, key))
        _, first = np.unique(key[order], return_index=True)
        picks.append(order[first])
    pick = np.unique(np.concatenate(picks))
    return np.stack([r[pick], c[pick]], axis=1).astype(np.int64)


def roadmap_samples(roadmap: Roadmap, to_rc, inflated: np.ndarray, resolution: float):
    """A roadmap as Voronoi cells: (mask of its polylines' free cells, its junction cells)."""
    rows, cols = inflated.shape
    nodes = np.asarray(roadmap.nodes, dtype=float).reshape(-1, 2)
    junction = np.asarray(roadmap.junction, dtype=bool)
    junc = nodes[junction] if len(junction) == len(nodes) else nodes
    lines = [
        resample_polyline(np.asarray(pl, float).reshape(-1, 2), resolution / 2)
        for pl in roadmap.polylines
    ]
    mask = np.zeros((rows, cols), bool)

    def cells(xy):
        rc = np.floor(to_rc(xy.reshape(-1, 2)) + 0.5).astype(np.int64)
        ok = (rc[:, 0] >= 0) & (rc[:, 0] < rows) & (rc[:, 1] >= 0) & (rc[:, 1] < cols)
        rc = rc[ok]
        return rc[~inflated[rc[:, 0], rc[:, 1]]]

    for line in lines:
        rc = cells(line)
        mask[rc[:, 0], rc[:, 1]] = True
    return mask, cells(junc)


def sample_voronoi(mask: np.ndarray, dist: np.ndarray, resolution: float, p: GraphParams):
    """Tile samples of Voronoi cells: every ``spacing`` in open places, every
    ``narrow_spacing`` where the clearance is below ``narrow_clearance`` (there the Voronoi
    graph bends round furniture and straight edges between far samples would cut corners)."""
    narrow = dist < p.narrow_clearance
    wide = tile_samples(mask & ~narrow, dist, max(1, round(p.spacing / resolution)))
    tight = tile_samples(mask & narrow, dist, max(1, round(p.narrow_spacing / resolution)))
    return np.concatenate([wide, tight])


# ------------------------------------------------------------------------- edges --


def candidate_pairs(nodes: np.ndarray, kind: np.ndarray, signs: np.ndarray, max_cells: float):
    """(P, 2) node pairs worth a visibility test (module docstring), i < j."""
    box = np.nonzero(kind == BOX)[0]
    i, j = np.triu_indices(len(box), 1)
    bb = np.stack([box[i], box[j]], axis=1)
    if len(nodes) > 1:
        near = cKDTree(nodes).query_pairs(max_cells, output_type="ndarray")
        near = near[(kind[near[:, 0]] == VORONOI) | (kind[near[:, 1]] == VORONOI)]
    else:
        near = np.zeros((0, 2), np.int64)
    pairs = np.concatenate([bb.reshape(-1, 2), near.reshape(-1, 2)]).astype(np.int64)
    return pairs[bitangent(nodes, signs, pairs[:, 0], pairs[:, 1])]


def bitangent(nodes, signs, i, j) -> np.ndarray:
    """Whether the edge i–j is tangent to the boxes at both ends (signs 0: no constraint)."""
    d = (nodes[j] - nodes[i]).astype(np.int64)
    prod = d[:, 0] * d[:, 1]
    si = signs[i, 0].astype(np.int64) * signs[i, 1]
    sj = signs[j, 0].astype(np.int64) * signs[j, 1]
    return (si * prod <= 0) & (sj * prod <= 0)


def test_pairs(g: VisGraph, pairs: np.ndarray, p: GraphParams):
    """Visible pairs with their lengths (m), clearances (m) and costs. A pair of two Voronoi
    samples must also keep ``voronoi_keep`` of its ends' clearance (so that it follows the
    Voronoi graph instead of cutting the corners of a narrow passage)."""
    a = g.nodes[pairs[:, 0]]
    b = g.nodes[pairs[:, 1]]
    clear = segment_min(g.dist, a, b)
    vis = clear > p.inflation + 1e-6
    vv = (g.kind[pairs[:, 0]] == VORONOI) & (g.kind[pairs[:, 1]] == VORONOI)
    ends = np.minimum(g.dist[a[:, 0], a[:, 1]], g.dist[b[:, 0], b[:, 1]])
    vis &= ~vv | (clear >= p.voronoi_keep * ends)
    a, b = a[vis], b[vis]
    length = np.linalg.norm((b - a).astype(float), axis=1) * g.resolution
    return pairs[vis], length, clear[vis], edge_cost(g, a, b, length, p)


def _hits(inflated: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return ~line_of_sight(inflated, a, b)


def penalty_map(dist: np.ndarray, p: GraphParams) -> np.ndarray | None:
    """Per-cell low-clearance penalty in [0, 1]: 1 at the inflation, 0 from ``clearance_ref``
    beyond it (None when ``clearance_weight`` is 0)."""
    if p.clearance_weight <= 0:
        return None
    return clearance_penalty(dist, p.inflation, p.clearance_ref)


def edge_cost(g: VisGraph, a: np.ndarray, b: np.ndarray, length: np.ndarray, p: GraphParams):
    """Cost of segments a→b (module docstring): length × (1 + w × mean penalty along)."""
    if p.clearance_weight <= 0 or g.penalty is None or len(a) == 0:
        return length.copy()
    return length * (1.0 + p.clearance_weight * segment_mean(g.penalty, a, b))


# ------------------------------------------------------------------- build/update --


def voronoi_nodes(
    inflated: np.ndarray,
    vor: np.ndarray,
    dist: np.ndarray,
    resolution: float,
    p: GraphParams,
    roadmap: Roadmap | None,
    to_rc,
) -> np.ndarray:
    """Voronoi samples: from the roadmap if it has any nodes, else from the raster's GVD."""
    if roadmap is not None and to_rc is not None and len(np.asarray(roadmap.nodes).reshape(-1, 2)):
        mask, junc = roadmap_samples(roadmap, to_rc, inflated, resolution)
        both = np.concatenate([junc, sample_voronoi(mask, dist, resolution, p)])
        _, first = np.unique(both[:, 0] * inflated.shape[1] + both[:, 1], return_index=True)
        return both[np.sort(first)]
    return sample_voronoi(vor, dist, resolution, p)


def _nodes(inflated, vor, dist, resolution, p, roadmap, to_rc):
    bv, bs = box_vertices(inflated)
    vv = voronoi_nodes(inflated, vor, dist, resolution, p, roadmap, to_rc)
    nodes = np.concatenate([bv, vv]).astype(np.int64)
    kind = np.concatenate([np.full(len(bv), BOX, np.int8), np.full(len(vv), VORONOI, np.int8)])
    signs = np.concatenate([bs, np.zeros((len(vv), 2), np.int8)])
    return nodes, kind, signs


def build_graph(
    raw: np.ndarray,
    inflated: np.ndarray,
    resolution: float,
    p: GraphParams,
    roadmap: Roadmap | None = None,
    to_rc=None,
) -> VisGraph:
    """The graph on one window's rasters (``to_rc`` maps metric points to window cells; needed
    only with a roadmap)."""
    vor, dist = voronoi_mask(raw, resolution, p.inflation, p.ratio)
    nodes, kind, signs = _nodes(inflated, vor, dist, resolution, p, roadmap, to_rc)
    g = VisGraph(raw, inflated, dist, resolution, nodes, kind, signs, *_empty_edges())
    g.penalty = penalty_map(dist, p)
    g.vor = vor
    pairs = candidate_pairs(nodes, kind, signs, p.max_edge / resolution)
    g.edges, g.length, g.clear, g.cost = test_pairs(g, pairs, p)
    return g


def update_graph(
    old: VisGraph,
    raw: np.ndarray,
    p: GraphParams,
    roadmap: Roadmap | None = None,
    to_rc=None,
    outside: np.ndarray | None = None,
) -> tuple[VisGraph, int]:
    """Update ``old`` to the new raw raster of the same window, re-testing only the pairs that
    involve a new node or cross the region whose inflation changed. ``outside``: cells
    inflated by obstacles beyond the window (unchanged since ``old``), kept inflated.

    The inflation is recomputed only in the changed cells' bounding box padded by the
    inflation radius; the distance map and the Voronoi cells only in that box padded by
    ``local_pad`` (exact wherever the clearance is below ``local_pad``; farther from every
    obstacle the distances are upper bounds until the next full build); boxes and samples
    are then taken over the window (vectorised), and nodes are matched to the old ones by
    (kind, cell). Returns the graph and the number of pairs re-tested (0: nothing changed).
    """
    diff = raw != old.raw
    if not diff.any():
        return old, 0
    res = old.resolution
    rows, cols = raw.shape
    rr, cc = np.nonzero(diff)
    pad = int(np.ceil(p.inflation / res)) + 1
    a0, a1 = max(rr.min() - pad, 0), min(rr.max() + 1 + pad, rows)
    b0, b1 = max(cc.min() - pad, 0), min(cc.max() + 1 + pad, cols)
    e0, e1 = max(a0 - pad, 0), min(a1 + pad, rows)
    f0, f1 = max(b0 - pad, 0), min(b1 + pad, cols)
    inflated = old.inflated.copy()
    sub = inflate(raw[e0:e1, f0:f1], p.inflation, res)
    inflated[a0:a1, b0:b1] = sub[a0 - e0 : a1 - e0, b0 - f0 : b1 - f0]
    if outside is not None:
        inflated[a0:a1, b0:b1] |= outside[a0:a1, b0:b1]
    vor, dist = _local_voronoi(old, raw, (rr.min(), rr.max() + 1, cc.min(), cc.max() + 1), p)
    nodes, kind, signs = _nodes(inflated, vor, dist, res, p, roadmap, to_rc)
    g = VisGraph(raw, inflated, dist, res, nodes, kind, signs, *_empty_edges())
    g.penalty = penalty_map(dist, p)
    g.vor = vor
    pairs = candidate_pairs(nodes, kind, signs, p.max_edge / res)
    keys = g.keys()
    okeys = old.keys()
    is_old = np.isin(keys, okeys)
    both_old = is_old[pairs[:, 0]] & is_old[pairs[:, 1]]
    crosses = segments_hit_rect(nodes[pairs[:, 0]], nodes[pairs[:, 1]], (a0, a1 - 1, b0, b1 - 1))
    retest = ~both_old | crosses
    # old pairs that were edges and need no re-test stay edges (with their old figures)
    big = np.int64(2 * rows * cols + 1)
    old_ek = _pair_keys(okeys, old.edges, big)
    pk = _pair_keys(keys, pairs, big)
    order = np.argsort(old_ek)
    found = np.zeros(len(pk), bool)
    pos = np.zeros(len(pk), np.int64)
    if len(order):
        pos = np.searchsorted(old_ek[order], pk).clip(max=len(order) - 1)
        found = old_ek[order][pos] == pk
    keep = ~retest & found
    kept_idx = order[pos[keep]] if len(order) else np.zeros(0, np.int64)
    e1_, l1, c1, w1 = pairs[keep], old.length[kept_idx], old.clear[kept_idx], old.cost[kept_idx]
    e2_, l2, c2, w2 = test_pairs(g, pairs[retest], p)
    g.edges = np.concatenate([e1_, e2_])
    g.length = np.concatenate([l1, l2])
    g.clear = np.concatenate([c1, c2]).astype(np.float32)
    g.cost = np.concatenate([w1, w2])
    return g, int(retest.sum())


def _local_voronoi(old: VisGraph, raw: np.ndarray, box, p: GraphParams):
    """Distance map and Voronoi cells after a change inside ``box`` (row0, row1, col0, col1),
    recomputed in the box padded by ``local_pad`` from the raw cells within twice that pad."""
    rows, cols = raw.shape
    k = int(np.ceil(p.local_pad / old.resolution))
    r0, r1 = max(box[0] - k, 0), min(box[1] + k, rows)
    c0, c1 = max(box[2] - k, 0), min(box[3] + k, cols)
    o0, o1 = max(r0 - k, 0), min(r1 + k, rows)
    q0, q1 = max(c0 - k, 0), min(c1 + k, cols)
    vsub, dsub = voronoi_mask(raw[o0:o1, q0:q1], old.resolution, p.inflation, p.ratio)
    dist = old.dist.copy()
    vor = old.vor.copy() if old.vor is not None else np.zeros(raw.shape, bool)
    dist[r0:r1, c0:c1] = dsub[r0 - o0 : r1 - o0, c0 - q0 : c1 - q0]
    vor[r0:r1, c0:c1] = vsub[r0 - o0 : r1 - o0, c0 - q0 : c1 - q0]
    return vor, dist


def _pair_keys(keys: np.ndarray, pairs: np.ndarray, big: np.int64) -> np.ndarray:
    lo = np.minimum(keys[pairs[:, 0]], keys[pairs[:, 1]])
    hi = np.maximum(keys[pairs[:, 0]], keys[pairs[:, 1]])
    return lo * big + hi


def _empty_edges():
    return np.zeros((0, 2), np.int64), np.zeros(0), np.zeros(0, np.float32), np.zeros(0)


def segments_hit_rect(a: np.ndarray, b: np.ndarray, rect: tuple[int, int, int, int]) -> np.ndarray:
    """Whether segments a→b (cells) meet the closed rectangle (r0, r1, c0, c1) (Liang–Barsky)."""
    r0, r1, c0, c1 = rect
    a = a.astype(float)
    d = b.astype(float) - a
    t0 = np.zeros(len(a))
    t1 = np.ones(len(a))
    ok = np.ones(len(a), bool)
    for k, lo, hi in ((0, r0 - 0.5, r1 + 0.5), (1, c0 - 0.5, c1 + 0.5)):
        dk = d[:, k]
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo - a[:, k]) / dk
            tb = (hi - a[:, k]) / dk
        par = dk == 0
        inside = (a[:, k] >= lo) & (a[:, k] <= hi)
        ok &= ~par | inside
        tmin = np.where(par, -np.inf, np.minimum(ta, tb))
        tmax = np.where(par, np.inf, np.maximum(ta, tb))
        t0 = np.maximum(t0, tmin)
        t1 = np.minimum(t1, tmax)
    return ok & (t0 <= t1)


# ------------------------------------------------------------------------- query --


def query(g: VisGraph, s: tuple[int, int], t: tuple[int, int], p: GraphParams) -> np.ndarray | None:
    """Shortest path (cells, (K, 2)) from cell s to cell t through the graph, or None.

    s and t are linked to every node they see (box vertices through bitangent segments only,
    Voronoi samples within ``max_edge``) and to each other; the search is Dijkstra in
    scipy's C implementation (on a graph of a few hundred nodes it returns the path A* would).
    """
    n = len(g.nodes)
    ends = np.array([s, t], dtype=np.int64)
    pts = np.concatenate([g.nodes, ends])
    idx = np.arange(n)
    max_c = p.max_edge / g.resolution
    pairs = [np.array([[n, n + 1]])]
    for e in (n, n + 1):
        d = np.linalg.norm((g.nodes - pts[e]).astype(float), axis=1)
        sel = idx[(g.kind == BOX) | (d <= max_c)]
        pr = np.stack([np.full(len(sel), e), sel], axis=1)
        sg = np.concatenate([g.signs, np.zeros((2, 2), np.int8)])
        pairs.append(pr[bitangent(pts, sg, pr[:, 0], pr[:, 1])])
    pairs = np.concatenate(pairs)
    a, b = pts[pairs[:, 0]], pts[pairs[:, 1]]
    vis = ~_hits(g.inflated, a, b)
    pairs, a, b = pairs[vis], a[vis], b[vis]
    length = np.linalg.norm((b - a).astype(float), axis=1) * g.resolution
    ei = np.concatenate([g.edges, pairs])
    w = np.concatenate([g.cost, edge_cost(g, a, b, length, p)])
    w = np.maximum(w, 1e-9)
    m = coo_matrix((w, (ei[:, 0], ei[:, 1])), shape=(n + 2, n + 2)).tocsr()
    dist, pred = dijkstra(m, directed=False, indices=n, return_predecessors=True)
    if not np.isfinite(dist[n + 1]):
        return None
    path = [n + 1]
    while path[-1] != n:
        path.append(int(pred[path[-1]]))
    order = np.array(path[::-1])
    return pts[order], order
