"""Roadmap edges lie in free space of the grid they were built from (issue 14, item 6), for
both roadmap plugins, on generated cities, a synthetic city and a fused grid of a real run.

The criterion: every edge is checked twice, as its polyline and as the straight chord between
its two nodes (what ``roadmap.png`` draws and what a graph consumer sees). Each is sampled at
a quarter cell; a sample's cell must be *free*: below the plugin's ``p_occ`` and observed,
where an unobserved speck that extended_voronoi fills before thinning (a 4-connected hole of
at most ``max_hole_cells`` in the observed cells, :func:`~ace_bt_plugins.roadmap.skeleton.
fill_small_holes`) counts as observed. A sample on a cell boundary lies in every cell it
touches and passes if one of them is free (a segment through a cell corner does not enter the
cells that only touch it). extended_voronoi also promises clearance: its chords keep at least
``min_clearance_m`` less two cells (see :mod:`ace_bt_plugins.roadmap.skeleton_graph`),
measured as elsewhere (centre distance to the nearest occupied cell less half a cell).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from ace_bt_plugins.roadmap.extended_voronoi import ExtendedVoronoi, ExtendedVoronoiParams
from ace_bt_plugins.roadmap.lvd import Lvd
from ace_bt_plugins.roadmap.lvd_core import LvdParams
from ace_bt_plugins.roadmap.skeleton import fill_small_holes
from ace_bt_plugins.roadmap.skeleton_graph import chord_cuts
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from ace_bt.grid import OccupancyGrid
from ace_bt.messages import FusedGrid, Roadmap
from ace_bt.stages import StageContext
from ace_bt.testing.roadmap_grids import city, to_grid

DATA = Path(__file__).parent / "data" / "roadmap"


def _ctx() -> StageContext:
    return StageContext(np.random.default_rng(0))


def _samples(points: np.ndarray, resolution: float) -> np.ndarray:
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / (0.25 * resolution))))
        out.append(a + np.arange(1, n + 1)[:, None] / n * (b - a))
    return np.concatenate(out)


def _free_at(grid: OccupancyGrid, free: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Whether each point lies in a free cell (on a boundary: in one of the cells it
    touches)."""
    u = (xy - np.asarray(grid.origin)) / grid.resolution
    ok = np.zeros(len(xy), dtype=bool)
    for dx in (-1e-6, 1e-6):
        for dy in (-1e-6, 1e-6):
            c = np.floor(u[:, 0] + dx).astype(np.int64)
            r = np.floor(u[:, 1] + dy).astype(np.int64)
            inside = (r >= 0) & (r < free.shape[0]) & (c >= 0) & (c < free.shape[1])
            hit = np.zeros(len(xy), dtype=bool)
            hit[inside] = free[r[inside], c[inside]]
            ok |= hit
    return ok


def off_free_space(
    grid: OccupancyGrid, rm: Roadmap, p_occ: float, min_chord_clearance: float | None = None
) -> list[str]:
    """The edges that leave free space, described (empty: every edge is in free space)."""
    observed = fill_small_holes(grid.observed, ExtendedVoronoiParams().max_hole_cells)
    free = observed & ~grid.occupied(p_occ)
    clear = None
    if min_chord_clearance is not None:
        clear = (ndimage.distance_transform_edt(~grid.occupied(p_occ)) - 0.5) * grid.resolution
    bad = []
    for e, ((a, b), line) in enumerate(zip(rm.edges, rm.polylines, strict=True)):
        for kind, pts in (("chord", rm.nodes[[a, b]]), ("polyline", np.asarray(line))):
            s = _samples(pts, grid.resolution)
            ok = _free_at(grid, free, s)
            if not ok.all():
                bad.append(
                    f"{kind} of edge {e} {pts[0]} -> {pts[-1]} leaves free space at {s[~ok][0]}"
                )
            if clear is not None and kind == "chord":
                rc = grid.world_to_cell(s)
                least = clear[rc[:, 0], rc[:, 1]].min()
                if least < min_chord_clearance:
                    bad.append(f"chord of edge {e} {pts[0]} -> {pts[-1]} clearance {least:.2f}")
    return bad


def _evg(grid: OccupancyGrid, **kw) -> tuple[Roadmap, ExtendedVoronoiParams]:
    params = ExtendedVoronoiParams(**kw)
    return ExtendedVoronoi(params, _ctx()).update(FusedGrid(0.0, grid, None)), params


def _check_evg(grid: OccupancyGrid, **kw) -> Roadmap:
    rm, p = _evg(grid, **kw)
    assert len(rm.edges) > 0
    bad = off_free_space(grid, rm, p.p_occ, p.min_clearance_m - 2 * grid.resolution)
    assert not bad, "\n".join(bad[:5])
    return rm


def _check_lvd(grid: OccupancyGrid, centres: np.ndarray, cell: float = 0.2) -> Roadmap:
    """The LVD fed one local window after the other (as the robot would move)."""
    params = LvdParams(cell_m=cell)
    plugin = Lvd(params, _ctx())
    rm = None
    for i, (r, c) in enumerate(grid.world_to_cell(centres)):
        rm = plugin.update(FusedGrid(float(i), grid, (int(r), int(r) + 1, int(c), int(c) + 1)))
    assert rm is not None and len(rm.edges) > 0
    bad = off_free_space(grid, rm, params.p_occ)
    assert not bad, "\n".join(bad[:5])
    return rm


def _seen(grid: OccupancyGrid, rng: np.random.Generator, n: int = 3, radius_m: float = 22.0):
    """The grid as a robot would have it: only discs around a few positions observed."""
    out = grid.copy()
    rows, cols = np.indices(grid.shape)
    xy = grid.cell_to_world(np.stack([rows.ravel(), cols.ravel()], axis=1))
    seen = np.zeros(len(xy), dtype=bool)
    lo, hi = np.array(grid.extent[:2]), np.array(grid.extent[2:])
    for p in rng.uniform(lo, hi, (n, 2)):
        seen |= np.hypot(*(xy - p).T) <= radius_m
    seen = seen.reshape(grid.shape)
    out.observed &= seen
    out.prob[~out.observed] = 0.5
    return out


# ---------------------------------------------------------------- regressions --
def test_a_curved_chain_is_not_one_chord_across_the_bend():
    """A corridor bending round a quarter circle (free between 5 and 8 m from the grid's
    corner): its centre line is one chain, and the chord between its ends cuts through the
    inner obstacle (the diagonal edge of issue 14, in small)."""
    rows, cols = np.indices((100, 100))
    r = np.hypot(rows + 0.5, cols + 0.5) * 0.1
    occ = (r < 5.0) | (r > 8.0)
    rm = _check_evg(to_grid(occ, 0.1))
    assert not rm.junction.any()
    assert len(rm.edges) >= 4  # cut where the arc leaves its chord by 0.3 m
    pts = np.concatenate(rm.polylines)
    assert np.abs(np.hypot(*pts.T) - 6.5).max() < 0.2  # the pieces still follow the arc


def _run_grid() -> OccupancyGrid:
    """The fused grid at the end of ``ace-bt run --course`` on ``ace-bt world generate
    --blocks 2x2 --seed 3`` (thresholded: occupied and observed masks), where the issue saw a
    roadmap edge from (-35, 50) to (83, -12) across both blocks."""
    z = np.load(DATA / "grid-2x2-s3-final.npz")
    shape = tuple(int(v) for v in z["shape"])
    n = shape[0] * shape[1]
    occ = np.unpackbits(z["occupied"])[:n].reshape(shape).astype(bool)
    obs = np.unpackbits(z["observed"])[:n].reshape(shape).astype(bool)
    origin = (float(z["origin"][0]), float(z["origin"][1]))
    return to_grid(occ, float(z["resolution"]), obs, origin)


def test_real_fused_grid_has_no_edge_across_the_blocks():
    grid = _run_grid()
    rm = _check_evg(grid)
    # the outer chain from (-35.6, 49.2) round (-36, -12) to (95.8, -12.0) is still there
    pts = np.concatenate(rm.polylines)
    for x, y in ((-35.6, 49.2), (-36.0, 0.0), (-20.0, -12.0), (95.8, -12.0)):
        assert np.hypot(pts[:, 0] - x, pts[:, 1] - y).min() < 0.5, (x, y)
    chords = np.linalg.norm(rm.nodes[rm.edges[:, 0]] - rm.nodes[rm.edges[:, 1]], axis=1)
    assert chords.max() < 135.0  # the straight 131.6 m line along x = -35.7 is the longest


def test_real_fused_grid_lvd_edges_in_free_space():
    grid = _run_grid()
    # the robot's loop round the two blocks (from the run's trajectory), every 12 m
    corners = np.array([[-22, 0], [23, 0], [84, 0], [84, 31], [37, 31], [23, 31], [-22, 31]])
    loop = np.concatenate(
        [
            np.linspace(a, b, max(2, int(np.hypot(*(b - a)) // 12)))
            for a, b in zip(corners, np.roll(corners, -1, 0), strict=True)
        ]
    )
    _check_lvd(grid, loop)


# ---------------------------------------------------------- generated cities --
def _generated(seed: int) -> OccupancyGrid:
    from ace_bt.sim import Simulator, generate_world, load_world

    return Simulator(load_world(generate_world((1, 1), seed)), 0).truth_raster(0.1)


@pytest.mark.parametrize("seed", [0, 3, 517])
def test_generated_city_edges_in_free_space(seed):
    truth = _generated(seed)
    _check_evg(truth)
    seen = _seen(truth, np.random.default_rng(seed))
    _check_evg(seen, min_clearance_m=0.3, chord_tolerance_m=1.0)
    x0, y0, x1, y1 = truth.extent
    centres = np.stack(np.meshgrid(np.arange(x0 + 8, x1, 20), np.arange(y0 + 8, y1, 20)), -1)
    _check_lvd(seen, centres.reshape(-1, 2), cell=0.5 if seed % 2 else 0.2)


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 999), tol=st.sampled_from([0.1, 0.3, 2.0]))
def test_synthetic_city_edges_in_free_space(seed, tol):
    rng = np.random.default_rng(seed)
    occ = city(40.0, 40.0, 0.1, rng, block_m=20.0, street_m=6.0)
    grid = _seen(to_grid(occ, 0.1), rng, n=2, radius_m=15.0)
    _check_evg(grid, chord_tolerance_m=tol)


# ------------------------------------------------------------------- chord_cuts --
def test_chord_cuts_is_the_same_both_ways_and_keeps_every_pixel_near():
    rng = np.random.default_rng(4)
    steps = np.array([(0, 1), (1, 1), (1, 0), (-1, 1)])  # never back to a pixel
    for _ in range(30):
        walk = np.cumsum(steps[rng.integers(0, 4, 200)], axis=0) + 300
        key = walk[:, 0] * 1000 + walk[:, 1]
        allow = rng.uniform(0.0, 4.0, len(walk))
        cuts = chord_cuts(walk, allow, key)
        back = chord_cuts(walk[::-1], allow[::-1], key[::-1])
        assert (np.sort(len(walk) - 1 - back) == cuts).all()
        assert cuts[0] == 0 and cuts[-1] == len(walk) - 1
        for i, j in itertools.pairwise(cuts):
            a, b = walk[i].astype(float), walk[j].astype(float)
            d = b - a
            p = walk[i : j + 1] - a
            dist = np.abs(d[0] * p[:, 1] - d[1] * p[:, 0]) / max(np.hypot(*d), 1e-12)
            if j - i >= 2:
                assert (dist <= allow[i : j + 1] + 1e-9).all()


def test_chord_cuts_cut_where_the_chord_would_cross_unknown_cells():
    known = np.ones((20, 20), dtype=bool)
    chain = np.array([(5, c) for c in range(5, 15)] + [(r, 14) for r in range(6, 15)])
    allow = np.full(len(chain), 100.0)
    key = chain[:, 0] * 20 + chain[:, 1]
    assert chord_cuts(chain, allow, key, known).tolist() == [0, len(chain) - 1]
    known[9, 9] = False  # on the chord from (5, 5) to (14, 14), off the chain
    cuts = chord_cuts(chain, allow, key, known)
    assert len(cuts) > 2
    assert known[chain[:, 0], chain[:, 1]].all()
