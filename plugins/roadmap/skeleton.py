"""Binary skeleton operations for the roadmaps: thinning, spur pruning, small-hole filling.

What it is: plain numpy/scipy functions on boolean rasters, written so that running them on a
window of a larger raster gives the same pixels as running them on the whole raster, away
from the window's border (every step looks at a 3x3 neighbourhood only, and the thinning
subfields are chosen by *global* row/column parity, passed in as ``offset``). The extended
Voronoi roadmap relies on that to update its skeleton window by window.

What it is not: a general morphology library, nor graph extraction (see
:mod:`skeleton_graph`).

Thinning: parallel removal of *simple* pixels (their removal keeps the number of 8-connected
foreground and 4-connected background components) that are not end points, in four subfields
(row parity, column parity) so that no two pixels removed together are 8-adjacent; repeated
until nothing changes. The result is one pixel wide with no redundant corner pixels.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

OFFSETS = ((-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1))
"""The 8 neighbours in ring order; bit k of a neighbourhood code is ``OFFSETS[k]``."""

_SUBFIELDS = ((0, 0), (1, 1), (0, 1), (1, 0))


def _count_components(members: list[int], adjacent: list[tuple[int, int]]) -> list[set[int]]:
    parent = {m: m for m in members}

    def find(a: int) -> int:
        while parent[a] != a:
            a = parent[a]
        return a

    for a, b in adjacent:
        if a in parent and b in parent:
            parent[find(a)] = find(b)
    groups: dict[int, set[int]] = {}
    for m in members:
        groups.setdefault(find(m), set()).add(m)
    return list(groups.values())


def _is_simple(code: int) -> bool:
    fg = [k for k in range(8) if code >> k & 1]
    bg = [k for k in range(8) if not code >> k & 1]
    ring = [(k, (k + 1) % 8) for k in range(8)]
    edge_diag = [(k, (k + 2) % 8) for k in range(0, 8, 2)]  # N-E, E-S, ...: 8-adjacent
    n_fg = len(_count_components(fg, ring + edge_diag))
    bg_groups = _count_components(bg, ring)
    n_bg = sum(1 for g in bg_groups if any(k % 2 == 0 for k in g))
    return n_fg == 1 and n_bg == 1


REMOVABLE = np.array([_is_simple(c) and bin(c).count("1") >= 2 for c in range(256)], dtype=bool)
"""Thinning look-up table: a pixel with neighbourhood code c may go iff REMOVABLE[c]."""


def _codes(padded: np.ndarray, rr: np.ndarray, cc: np.ndarray) -> np.ndarray:
    code = np.zeros(rr.shape[0], dtype=np.int32)
    for k, (dr, dc) in enumerate(OFFSETS):
        code |= padded[rr + dr, cc + dc].astype(np.int32) << k
    return code


def _counts(padded: np.ndarray, rr: np.ndarray, cc: np.ndarray) -> np.ndarray:
    n = np.zeros(rr.shape[0], dtype=np.int32)
    for dr, dc in OFFSETS:
        n += padded[rr + dr, cc + dc]
    return n


def thin(mask: np.ndarray, offset: tuple[int, int] = (0, 0)) -> tuple[np.ndarray, int]:
    """Thin a boolean raster to one-pixel-wide, topology-preserving lines.

    Args:
        mask: the foreground.
        offset: global (row, col) of ``mask[0, 0]``; subfields use global parity.

    Returns:
        The thinned raster and the number of sub-iterations that removed something (the
        distance over which the result depends on the input).
    """
    padded = np.pad(mask, 1).astype(np.uint8)
    rr, cc = np.nonzero(padded)
    grow = (rr + offset[0] - 1) % 2
    gcol = (cc + offset[1] - 1) % 2
    active = 0
    changed = True
    while changed and rr.size:
        changed = False
        for pr, pc in _SUBFIELDS:
            sel = np.flatnonzero((grow == pr) & (gcol == pc))
            if sel.size == 0:
                continue
            rem = sel[REMOVABLE[_codes(padded, rr[sel], cc[sel])]]
            if rem.size:
                padded[rr[rem], cc[rem]] = 0
                keep = np.ones(rr.shape[0], dtype=bool)
                keep[rem] = False
                rr, cc, grow, gcol = rr[keep], cc[keep], grow[keep], gcol[keep]
                changed = True
                active += 1
    return padded[1:-1, 1:-1].astype(bool), active


def prune_spurs(skel: np.ndarray, protect: np.ndarray, length: int) -> np.ndarray:
    """Remove end branches up to ``length`` pixels long (morphological pruning).

    End points are peeled ``length`` times (protected pixels never go); then the tips of the
    surviving branches regrow along the peeled pixels for ``length`` steps, so that only the
    short spurs stay removed. Isolated short pieces disappear unless protected.

    Args:
        skel: a thinned skeleton.
        protect: pixels that are never peeled (e.g. frontier cells).
        length: the spur length in pixels.

    Returns:
        The pruned skeleton (a subset of ``skel``).
    """
    if length <= 0 or not skel.any():
        return skel.copy()
    padded = np.pad(skel, 1).astype(np.uint8)
    prot = np.pad(protect & skel, 1)
    rr, cc = np.nonzero(padded)
    removed_r: list[np.ndarray] = []
    removed_c: list[np.ndarray] = []
    for _ in range(length):
        ends = (_counts(padded, rr, cc) <= 1) & ~prot[rr, cc]
        if not ends.any():
            break
        padded[rr[ends], cc[ends]] = 0
        removed_r.append(rr[ends])
        removed_c.append(cc[ends])
        rr, cc = rr[~ends], cc[~ends]
    if not removed_r:
        return skel.copy()
    # regrow from the tips of what survived, through peeled pixels only
    grown = np.zeros_like(padded)
    tips = _counts(padded, rr, cc) == 1
    grown[rr[tips], cc[tips]] = 1
    cand_r = np.concatenate(removed_r)
    cand_c = np.concatenate(removed_c)
    for _ in range(length):
        touch = _counts(grown, cand_r, cand_c) > 0
        if not touch.any():
            break
        grown[cand_r[touch], cand_c[touch]] = 1
        cand_r, cand_c = cand_r[~touch], cand_c[~touch]
    return (padded | grown)[1:-1, 1:-1].astype(bool)


def hole_extent(max_area: int) -> int:
    """The largest bounding-box side of a hole that :func:`fill_small_holes` fills."""
    return math.isqrt(max(0, max_area)) + 1


def fill_small_holes(mask: np.ndarray, max_area: int) -> np.ndarray:
    """Fill background components (4-connected) of at most ``max_area`` pixels whose bounding
    box fits in :func:`hole_extent` pixels and which do not touch the border, so that
    thinning leaves no tiny loops. (The extent bound keeps the operation local.)"""
    if max_area <= 0:
        return mask.copy()
    labels, n = ndimage.label(~mask)
    if n == 0:
        return mask.copy()
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    small = sizes <= max_area
    small[0] = False
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    small[border] = False
    ext = hole_extent(max_area)
    boxes = ndimage.find_objects(labels)
    for k in np.flatnonzero(small):
        rs, cs = boxes[k - 1]
        if rs.stop - rs.start > ext or cs.stop - cs.start > ext:
            small[k] = False
    return mask | small[labels]


def frontier_cells(observed_ring: np.ndarray) -> np.ndarray:
    """Observed cells with an unobserved cell among their 8 neighbours.

    Args:
        observed_ring: the observed mask with one extra ring of cells on every side (False
            where the ring lies outside the grid: outside is unknown).

    Returns:
        The frontier mask of the inner cells (the ring dropped).
    """
    u = ~observed_ring
    rows = u[:-2] | u[1:-1] | u[2:]
    near = rows[:, :-2] | rows[:, 1:-1] | rows[:, 2:]
    return observed_ring[1:-1, 1:-1] & near
