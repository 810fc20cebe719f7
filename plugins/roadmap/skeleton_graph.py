"""A graph over a one-pixel-wide skeleton, kept in step with the skeleton window by window.

What it is: :class:`SkeletonGraph` holds a skeleton raster and its decomposition into nodes
(8-connected clusters of pixels whose skeleton degree is not 2: end points and junctions) and
edges (chains of degree-2 pixels from node to node). ``replace(window, pixels)`` swaps the
skeleton inside a window and re-derives only the nodes and edges near it; the result is the
same graph a fresh build on the final skeleton gives (ids aside). What it is not: thinning
or pruning (:mod:`skeleton`), nor anything about obstacles.

Closed chains need a node to be edges: a chain that returns to its own node, or a cycle with
no node at all, gets *loop nodes* — a cycle's pixel with the smallest linear index, and the
chain's middle pixel — which depend on the whole loop, so removing any edge of a loop node
removes the loop node and all its edges (they are re-derived together).

A node's position is its pixel with the largest clearance (ties: smallest linear index). An
edge's polyline runs from one node's position through that node's pixels, along the chain and
through the other node's pixels to its position: 8-connected skeleton pixels all the way
(a straight jump from a junction cluster's position to where the chain leaves the cluster
could cross a cell off the skeleton, unobserved at a frontier). Its clearance is the least
clearance over those pixels.

Chords: a consumer that draws or plans on the graph as nodes joined by straight segments sees
only the chord between an edge's two nodes, and a chain can be any curve (an L of 190 m along
the two outer walls of a block, whose chord crosses the buildings). So each chain is cut at
pixels chosen by :func:`chord_cuts` until every piece's chord stays near its pixels and over
observed cells, and the roadmap lists the pieces as edges, the cut pixels as nodes of degree 2
(never junctions). A piece's chord passes within ``allow(k) = min(tolerance, clearance(k) -
keep)`` of each of its pixels k; the clearance is 1-Lipschitz and the polyline's steps are at
most ``s = √2`` cells long, so every chord point keeps a clearance of at least ``keep - s`` —
with ``keep`` the graph's minimum clearance less half a cell, the chord lies in free cells
with about the robot radius less two cells to spare. The cuts depend on the chain's pixels,
their clearances and the observed cells within ``tolerance`` of the chain only, computed in
integer cell geometry with ties broken by linear index (the
chain reversed gives the same cuts), so windowed updates still equal a rebuild.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from ace_bt.messages import Roadmap


@dataclass
class _Node:
    pixels: np.ndarray  # linear indices in the padded raster
    rep: int
    loop: bool = False
    edges: set[int] = field(default_factory=set)


@dataclass
class _Edge:
    a: int
    b: int
    chain: np.ndarray
    clearance: float
    polyline: np.ndarray  # node pixel, chain pixels, node pixel (metric)
    pieces: tuple[np.ndarray, ...]  # the polyline cut by chord_cuts (each shares its ends)
    via: np.ndarray  # (len(pieces) - 1, 2) where the pieces meet (metric)
    piece_clearance: np.ndarray  # (len(pieces),) least clearance over each piece


def chord_cuts(
    rc: np.ndarray, allow: np.ndarray, key: np.ndarray, known: np.ndarray | None = None
) -> np.ndarray:
    """Where to cut a pixel chain so that each piece's chord passes near all its pixels.

    Recursive subdivision (Douglas-Peucker with a per-pixel tolerance): a piece whose chord
    passes farther than ``allow[k]`` from one of its pixels k, or crosses a cell that is not
    ``known``, is cut at its pixel farthest from the chord (ties: the smallest ``key``). All
    tests are exact on integer cell coordinates, so the chain reversed gives the same cuts.

    Args:
        rc: (K, 2) integer cell coordinates along the chain, ends included.
        allow: (K,) the largest distance (cells) the chord may keep from each pixel.
        key: (K,) distinct integers that order ties.
        known: cells a chord may cross (indexed like ``rc``); None: any.

    Returns:
        The sorted cut indices, 0 and K - 1 included.
    """
    k_all = len(rc)
    if k_all <= 2:
        return np.arange(k_all, dtype=np.int64)
    rc = rc.astype(np.int64)
    allow2 = np.square(np.maximum(allow.astype(np.float64), 0.0))
    cuts = [0, k_all - 1]
    stack = [(0, k_all - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        d = rc[j] - rc[i]
        p = rc[i + 1 : j] - rc[i]
        length2 = int(d @ d)
        if length2 == 0:  # a closed piece: the distance to its end
            num, den = (p * p).sum(axis=1), 1
        else:  # squared distance to the chord times its squared length
            num, den = np.square(d[0] * p[:, 1] - d[1] * p[:, 0]), length2
        near = not (num > allow2[i + 1 : j] * den).any()
        if near and (known is None or _chord_known(known, rc[i], d)):
            continue
        far = np.flatnonzero(num == num.max())
        k = i + 1 + int(far[np.argmin(key[i + 1 : j][far])])
        cuts.append(k)
        stack += [(i, k), (k, j)]
    return np.array(sorted(cuts), dtype=np.int64)


def _chord_known(known: np.ndarray, a: np.ndarray, d: np.ndarray) -> bool:
    """Whether every cell whose interior the segment a -> a + d crosses is known (cell
    centres at integer coordinates; a segment through a cell corner does not cross the two
    cells that only touch it). Exact in integers, so the segment reversed gives the same."""
    r0, r1 = sorted((int(a[0]), int(a[0] + d[0])))
    c0, c1 = sorted((int(a[1]), int(a[1] + d[1])))
    if known[r0 : r1 + 1, c0 : c1 + 1].all():  # the common case: all known around
        return True
    if abs(d[0]) > abs(d[1]):  # walk along the major axis: columns here
        return _chord_known(known.T, a[::-1], d[::-1])
    m = int(abs(d[1]))
    if m == 0:
        return bool(known[a[0], a[1]])
    sign = 1 if d[1] > 0 else -1
    c = a[1] + sign * np.arange(m + 1, dtype=np.int64)
    # twice the column offset from a at the near and far edge of each column, clipped to the
    # segment; the row there, times 2m, is 2m a_r + sign d_r (2x - 2a_c)
    x2 = 2 * (c - a[1]) * sign
    lo = np.clip(x2 - 1, 0, 2 * m)
    hi = np.clip(x2 + 1, 0, 2 * m)
    r_a = 2 * m * a[0] + d[0] * lo
    r_b = 2 * m * a[0] + d[0] * hi
    r_lo, r_hi = np.minimum(r_a, r_b), np.maximum(r_a, r_b)
    # rows q with q - 1/2 < r_hi and q + 1/2 > r_lo (at most two per column: slope <= 1)
    q_min = (r_lo - m) // (2 * m) + 1
    q_max = -((-(r_hi + m)) // (2 * m)) - 1
    return bool(known[q_min, c].all() and known[q_max, c].all())


class SkeletonGraph:
    """Nodes and edges of a skeleton raster, with window-local updates.

    Args:
        shape: (rows, cols) of the grid.
        origin: metric position of cell (0, 0)'s lower left corner.
        resolution: cell size (m).
        chord_tolerance_m: the farthest a piece's chord may pass from its pixels.
        chord_keep_m: the clearance a chord keeps from its pixels' clearance (see the module
            docstring; 0 cuts only where the chord would leave the pixels' free discs).
    """

    def __init__(
        self,
        shape: tuple[int, int],
        origin: tuple[float, float],
        resolution: float,
        chord_tolerance_m: float = float("inf"),
        chord_keep_m: float = 0.0,
    ) -> None:
        self.shape = shape
        self.origin = origin
        self.resolution = resolution
        self.chord_tolerance_m = chord_tolerance_m
        self.chord_keep_m = chord_keep_m
        self.width = shape[1] + 2
        size = (shape[0] + 2) * self.width
        self.skel = np.zeros(size, dtype=bool)
        self.clear = np.zeros(size, dtype=np.float32)
        self.known = np.zeros(size, dtype=bool)  # observed cells, for the chords
        self.node_of = np.full(size, -1, dtype=np.int64)
        self.edge_of = np.full(size, -1, dtype=np.int64)
        w = self.width
        self.offsets = np.array([-w, -w + 1, 1, w + 1, w, w - 1, -1, -w - 1], dtype=np.int64)
        self.nodes: dict[int, _Node] = {}
        self.edges: dict[int, _Edge] = {}
        self._next_node = 0
        self._next_edge = 0
        self._cache: Roadmap | None = None

    def regrid(
        self, shape: tuple[int, int], shift: tuple[int, int], origin: tuple[float, float]
    ) -> SkeletonGraph:
        """The same graph on a grown grid whose old cells moved by ``shift`` (rows, cols)."""
        new = SkeletonGraph(
            shape, origin, self.resolution, self.chord_tolerance_m, self.chord_keep_m
        )
        old_w = self.width

        def move(lin: np.ndarray) -> np.ndarray:
            r, c = lin // old_w + shift[0], lin % old_w + shift[1]
            return r * new.width + c

        lin = np.flatnonzero(self.skel)
        to = move(lin)
        new.skel[to] = True
        new.clear[to] = self.clear[lin]
        ny, nx = self.shape
        r0, c0 = 1 + shift[0], 1 + shift[1]
        new._2d(new.known)[r0 : r0 + ny, c0 : c0 + nx] = self._2d(self.known)[1:-1, 1:-1]
        new.node_of[to] = self.node_of[lin]
        new.edge_of[to] = self.edge_of[lin]
        for n, node in self.nodes.items():
            new.nodes[n] = _Node(move(node.pixels), int(move(np.array([node.rep]))[0]), node.loop)
            new.nodes[n].edges = set(node.edges)
        for e, edge in self.edges.items():
            new.edges[e] = _Edge(
                edge.a,
                edge.b,
                move(edge.chain),
                edge.clearance,
                edge.polyline,
                edge.pieces,
                edge.via,
                edge.piece_clearance,
            )
        new._next_node, new._next_edge = self._next_node, self._next_edge
        return new

    # ------------------------------------------------------------------ windows --
    def _grow(self, window: tuple[int, int, int, int], m: int) -> tuple[int, int, int, int]:
        r0, r1, c0, c1 = window
        return (
            max(0, r0 - m),
            min(self.shape[0], r1 + m),
            max(0, c0 - m),
            min(self.shape[1], c1 + m),
        )

    def set_known(self, window: tuple[int, int, int, int], observed: np.ndarray) -> None:
        """Put the observed cells of a window (the cells chords may cross). Call it for every
        window where they changed before :meth:`replace`: a chord stays within the extension
        distance plus two cells of its chain, well inside the windows ``replace`` re-derives."""
        self._2d(self.known)[self._view(window)] = observed

    def replace(
        self, window: tuple[int, int, int, int], skel: np.ndarray, clear: np.ndarray
    ) -> None:
        """Put ``skel`` (and the clearance raster ``clear``) into the window
        ``(row0, row1, col0, col1)`` and bring the graph up to date."""
        self._cache = None
        outer = self._view(self._grow(window, 3))
        e_out = self._2d(self.edge_of)[outer]
        n_out = self._2d(self.node_of)[outer]
        gone_e = set(np.unique(e_out[e_out >= 0]).tolist())
        gone_n = set(np.unique(n_out[n_out >= 0]).tolist())
        freed = self._remove(gone_n, gone_e)
        inner = self._view(window)
        self._2d(self.skel)[inner] = skel
        self._2d(self.clear)[inner] = clear
        free_mask = (
            self._2d(self.skel)[outer]
            & (self._2d(self.node_of)[outer] < 0)
            & (self._2d(self.edge_of)[outer] < 0)
        )
        r, c = np.nonzero(free_mask)
        lin = (r + outer[0].start) * self.width + (c + outer[1].start)
        todo = np.unique(np.concatenate([lin.astype(np.int64), self._unowned(freed)]))
        self._assign(todo)

    def _2d(self, flat: np.ndarray) -> np.ndarray:
        return flat.reshape(self.shape[0] + 2, self.width)

    @staticmethod
    def _view(w: tuple[int, int, int, int]) -> tuple[slice, slice]:
        return (slice(w[0] + 1, w[1] + 1), slice(w[2] + 1, w[3] + 1))

    def _unowned(self, lin: np.ndarray) -> np.ndarray:
        return lin[self.skel[lin] & (self.node_of[lin] < 0) & (self.edge_of[lin] < 0)]

    def _remove(self, nodes: set[int], edges: set[int]) -> np.ndarray:
        nodes, edges = set(nodes), set(edges)
        stack_n, stack_e = list(nodes), list(edges)
        while stack_n or stack_e:
            while stack_n:
                for e in self.nodes[stack_n.pop()].edges:
                    if e not in edges:
                        edges.add(e)
                        stack_e.append(e)
            while stack_e:
                edge = self.edges[stack_e.pop()]
                for n in (edge.a, edge.b):
                    if n not in nodes and self.nodes[n].loop:
                        nodes.add(n)
                        stack_n.append(n)
        freed = []
        for e in edges:
            edge = self.edges.pop(e)
            self.edge_of[edge.chain] = -1
            freed.append(edge.chain)
            for n in (edge.a, edge.b):
                if n in self.nodes:
                    self.nodes[n].edges.discard(e)
        for n in nodes:
            node = self.nodes.pop(n)
            self.node_of[node.pixels] = -1
            freed.append(node.pixels)
        return np.concatenate(freed) if freed else np.zeros(0, dtype=np.int64)

    # --------------------------------------------------------------- derivation --
    def _assign(self, todo: np.ndarray) -> None:
        if todo.size == 0:
            return
        nb = todo[:, None] + self.offsets[None, :]
        on = self.skel[nb]
        deg = on.sum(axis=1)
        node_pix = todo[(deg != 2) & (deg > 0)]
        self._make_nodes(node_pix)
        chain_mask = deg == 2
        chain = todo[chain_mask]
        pair = nb[chain_mask][on[chain_mask]].reshape(-1, 2)
        ends = zip(pair[:, 0].tolist(), pair[:, 1].tolist(), strict=True)
        nbmap = dict(zip(chain.tolist(), ends, strict=True))
        starts = []
        for p, (a, b) in nbmap.items():
            for q in (a, b):
                if self.node_of[q] >= 0:
                    starts.append((q, p))
        for q, p in sorted(starts):
            if self.edge_of[p] < 0 and p in nbmap:
                self._walk(int(self.node_of[q]), q, p, nbmap)
        for p in sorted(nbmap):
            if p in nbmap and self.edge_of[p] < 0 and self.node_of[p] < 0:
                a, b = nbmap.pop(p)
                n = self._new_node(np.array([p], dtype=np.int64), loop=True)
                self._walk(n, p, min(a, b), nbmap)

    def _make_nodes(self, pix: np.ndarray) -> None:
        index = {int(p): i for i, p in enumerate(pix)}
        parent = list(range(len(pix)))

        def find(i: int) -> int:
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i

        for p, i in index.items():
            for off in self.offsets[:4]:
                j = index.get(p + int(off))
                if j is not None:
                    parent[find(i)] = find(j)
        groups: dict[int, list[int]] = {}
        for p, i in index.items():
            groups.setdefault(find(i), []).append(p)
        for members in sorted(groups.values(), key=min):
            self._new_node(np.array(sorted(members), dtype=np.int64))

    def _new_node(self, pixels: np.ndarray, loop: bool = False) -> int:
        c = self.clear[pixels]
        rep = int(pixels[np.flatnonzero(c == c.max())[0]])
        n = self._next_node
        self._next_node += 1
        self.nodes[n] = _Node(pixels=pixels, rep=rep, loop=loop)
        self.node_of[pixels] = n
        return n

    def _walk(self, start: int, prev: int, cur: int, nbmap: dict[int, tuple[int, int]]) -> None:
        path = []
        end = -1
        while True:
            if cur not in nbmap:
                end = int(self.node_of[cur])
                break
            path.append(cur)
            a, b = nbmap.pop(cur)
            prev, cur = cur, (b if a == prev else a)
        if end < 0:  # inconsistent skeleton: end the chain at its last pixel
            if not path:
                return
            last = path.pop()
            end = self._new_node(np.array([last], dtype=np.int64))
        if end == start and len(path) >= 3:
            if path[0] > path[-1]:
                path.reverse()
            h = len(path) // 2
            mid = self._new_node(np.array([path[h]], dtype=np.int64), loop=True)
            self._new_edge(start, mid, path[:h])
            self._new_edge(mid, start, path[h + 1 :])
        else:
            self._new_edge(start, end, path)

    def _new_edge(self, a: int, b: int, chain: list[int]) -> None:
        arr = np.array(chain, dtype=np.int64)
        if chain:  # from each node's position through its pixels to the chain
            head = self._cluster_path(a, chain[0])
            tail = self._cluster_path(b, chain[-1])[::-1]
        else:
            head, tail = [self.nodes[a].rep], [self.nodes[b].rep]
        lin = np.array(head + chain + tail, dtype=np.int64)
        clear = self.clear[lin].astype(np.float64)
        res = self.resolution
        allow = np.minimum(self.chord_tolerance_m, clear - self.chord_keep_m) / res
        rc = np.stack([lin // self.width, lin % self.width], axis=1)
        cuts = chord_cuts(rc, allow, lin, self._2d(self.known))
        # reduceat takes each piece from its cut up to the next one: add the shared end pixel
        pieces = np.minimum(np.minimum.reduceat(clear, cuts[:-1]), clear[cuts[1:]])
        poly = self._xy(lin)
        e = self._next_edge
        self._next_edge += 1
        self.edges[e] = _Edge(
            a=a,
            b=b,
            chain=arr,
            clearance=float(clear.min()),
            polyline=poly,
            pieces=tuple(poly[i : j + 1] for i, j in itertools.pairwise(cuts.tolist())),
            via=poly[cuts[1:-1]],
            piece_clearance=pieces,
        )
        self.edge_of[arr] = e
        self.nodes[a].edges.add(e)
        self.nodes[b].edges.add(e)

    def _cluster_path(self, n: int, towards: int) -> list[int]:
        """8-connected pixels of node ``n`` from its position to the (smallest) one next to
        pixel ``towards``: breadth first from the position, neighbours in ring order, so the
        same node and chain pixel give the same path whichever way the chain was walked."""
        node = self.nodes[n]
        if node.pixels.size == 1:
            return [node.rep]
        members = set(node.pixels.tolist())
        near = [q for q in (towards + int(o) for o in self.offsets) if q in members]
        goal = min(near) if near else node.rep
        parent = {node.rep: node.rep}
        queue = [node.rep]
        for q in queue:  # the list grows while it is read: a FIFO queue
            if q == goal:
                break
            for o in self.offsets.tolist():
                r = q + o
                if r in members and r not in parent:
                    parent[r] = q
                    queue.append(r)
        if goal not in parent:  # not reachable (cannot happen for an 8-connected cluster)
            return [node.rep]
        path = [goal]
        while path[-1] != node.rep:
            path.append(parent[path[-1]])
        return path[::-1]

    def _xy(self, lin: np.ndarray) -> np.ndarray:
        r = lin // self.width - 1
        c = lin % self.width - 1
        res = self.resolution
        return np.stack(
            [self.origin[0] + (c + 0.5) * res, self.origin[1] + (r + 0.5) * res], axis=1
        )

    # ------------------------------------------------------------------- output --
    def skeleton(self) -> np.ndarray:
        """The skeleton raster (rows, cols)."""
        return self.skel.reshape(self.shape[0] + 2, self.width)[1:-1, 1:-1].copy()

    def roadmap(self, stamp: float) -> Roadmap:
        """The graph as a :class:`Roadmap`: each edge's chain cut into pieces whose chords stay
        near it (see the module docstring), the cut pixels as extra nodes after the graph's
        own; nodes without edges are left out."""
        if self._cache is not None:
            return Roadmap(
                stamp=stamp,
                nodes=self._cache.nodes,
                edges=self._cache.edges,
                clearance=self._cache.clearance,
                polylines=self._cache.polylines,
                junction=self._cache.junction,
            )
        ids = sorted(n for n, node in self.nodes.items() if node.edges)
        index = {n: i for i, n in enumerate(ids)}
        reps = np.array([self.nodes[n].rep for n in ids], dtype=np.int64)
        graph_edges = [self.edges[e] for e in sorted(self.edges)]
        # piece p of edge i runs from node (a_i, or its cut p - 1) to node (its cut p, or b_i);
        # the cuts are numbered after the graph's nodes, edge by edge
        meta = [(index[g.a], index[g.b], len(g.pieces)) for g in graph_edges]
        meta_arr = np.array(meta, dtype=np.int64).reshape(-1, 3)
        ab, k = meta_arr[:, :2], meta_arr[:, 2]
        first_cut = len(ids) + np.cumsum(k - 1) - (k - 1)
        of = np.repeat(np.arange(len(k)), k)
        p = np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
        start = np.where(p == 0, ab[of, 0], first_cut[of] + p - 1)
        end = np.where(p == k[of] - 1, ab[of, 1], first_cut[of] + p)
        edge_arr = np.stack([start, end], axis=1).reshape(-1, 2)
        nodes = [self._xy(reps) if ids else np.zeros((0, 2))] + [g.via for g in graph_edges]
        polylines = tuple(itertools.chain.from_iterable(g.pieces for g in graph_edges))
        clearance = [g.piece_clearance for g in graph_edges]
        n_nodes = len(ids) + int((k - 1).sum())
        degree = np.zeros(n_nodes, dtype=np.int64)
        np.add.at(degree, edge_arr.ravel(), 1)
        self._cache = Roadmap(
            stamp=stamp,
            nodes=np.concatenate(nodes).reshape(-1, 2),
            edges=edge_arr,
            clearance=np.concatenate(clearance) if clearance else np.zeros(0),
            polylines=polylines,
            junction=degree >= 3,
        )
        return self._cache
