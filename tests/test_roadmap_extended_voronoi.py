"""extended_voronoi roadmap: geometry on synthetic grids, frontiers, pruning, incremental
updates equal to full rebuilds, and graph invariants (hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from ace_bt_plugins.roadmap.evg import ExtendedVoronoiGraph, change_windows
from ace_bt_plugins.roadmap.extended_voronoi import ExtendedVoronoi, ExtendedVoronoiParams
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from ace_bt.messages import FusedGrid
from ace_bt.plugins import Registry, make_plugin_manager
from ace_bt.stages import RoadmapStage, StageContext
from ace_bt.testing.roadmap_grids import corridor, to_grid

RES = 0.1


def _plugin(**kw) -> ExtendedVoronoi:
    return ExtendedVoronoi(ExtendedVoronoiParams(**kw), StageContext(np.random.default_rng(0)))


def _roadmap(occ, observed=None, **kw):
    return _plugin(**kw).update(FusedGrid(0.0, to_grid(occ, RES, observed), None))


def _canon(rm) -> tuple[set, set]:
    edges = set()
    for p in rm.polylines:
        t = tuple(map(tuple, np.round(p, 4)))
        edges.add(min(t, t[::-1]))
    return edges, set(map(tuple, np.round(rm.nodes, 4)))


def test_registered_through_entry_points():
    reg = Registry.collect(make_plugin_manager())
    plugin = reg.plugin("roadmap", "extended_voronoi")
    assert plugin.params is ExtendedVoronoiParams
    obj = plugin.factory(ExtendedVoronoiParams(), StageContext(np.random.default_rng(0)))
    assert isinstance(obj, RoadmapStage)
    assert obj.period_s == 1.0


def test_corridor_centre_line_with_half_width_clearance():
    occ, (lo, hi) = corridor(20.0, 3.0, RES)
    rm = _roadmap(occ)
    assert len(rm.edges) == 1 and not rm.junction.any()
    line = rm.polylines[0]
    centre_y = ((lo + hi) / 2 + 0.5) * RES
    assert np.abs(line[:, 1] - centre_y).max() <= RES
    assert np.ptp(line[:, 0]) > 19.5  # runs the whole length (ends at the grid's edge)
    assert rm.clearance[0] == pytest.approx(1.5, abs=RES)


def test_narrow_sidewalk_between_wall_and_curb():
    occ = np.zeros((80, 300), dtype=bool)
    occ[:30, :] = True  # building
    occ[50, :] = True  # curb line, 1.9 m of sidewalk between
    rm = _roadmap(occ)
    sidewalk = [i for i, p in enumerate(rm.polylines) if (p[:, 1] < 5.0).all()]
    assert len(sidewalk) == 1
    p = rm.polylines[sidewalk[0]]
    assert np.abs(p[:, 1] - 4.05).max() <= RES  # midway between rows 29 and 50
    assert rm.clearance[sidewalk[0]] == pytest.approx(0.95, abs=RES)


def test_noise_spurs_are_pruned():
    rng = np.random.default_rng(3)
    occ, (lo, hi) = corridor(20.0, 3.0, RES)
    noisy = occ.copy()
    for row, step in ((lo + 1, 1), (hi - 1, -1)):
        bumps = rng.random(occ.shape[1]) < 0.15
        noisy[row, bumps] = True
        deep = bumps & (rng.random(occ.shape[1]) < 0.3)
        noisy[row + step, deep] = True
    clean = _roadmap(occ)
    rm = _roadmap(noisy)
    assert len(clean.edges) == 1
    assert len(rm.edges) == 1, "a noise spur survived"
    centre_y = ((lo + hi) / 2 + 0.5) * RES
    assert np.abs(rm.polylines[0][:, 1] - centre_y).max() <= 3 * RES


def test_unknown_space_is_not_an_obstacle_and_the_graph_ends_at_frontiers():
    occ, _ = corridor(20.0, 3.0, RES)
    observed = np.ones_like(occ)
    observed[:, 120:] = False  # the far half is unknown (walls not seen there)
    occ[:, 120:] = False
    grid = to_grid(occ, RES, observed)
    rm = _plugin().update(FusedGrid(0.0, grid, None))
    assert len(rm.edges) >= 1
    pts = np.concatenate(rm.polylines)
    rc = grid.world_to_cell(pts)
    assert observed[rc[:, 0], rc[:, 1]].all(), "graph cells in unknown space"
    # the end node toward the unknown half lies on a frontier cell
    ends = rm.nodes[np.argmax(rm.nodes[:, 0])]
    r, c = grid.world_to_cell(ends[None])[0]
    assert c == 119
    assert (~observed[r - 1 : r + 2, c - 1 : c + 2]).any()


def test_open_intersection_lines_follow_obstacles_at_the_extension_distance():
    occ = np.zeros((400, 400), dtype=bool)
    for r0, c0 in ((0, 0), (0, 250), (250, 0), (250, 250)):
        occ[r0 : r0 + 150, c0 : c0 + 150] = True  # blocks; 10 m streets between
    rm = _roadmap(occ)
    assert len(rm.edges) >= 4
    ext = ExtendedVoronoiParams().extension_m
    assert (rm.clearance >= ext - 2 * RES).all()
    # the lines run along the block faces at the extension distance
    pts = np.concatenate(rm.polylines)
    on_face = pts[(pts[:, 0] > 2) & (pts[:, 0] < 13) & (pts[:, 1] > 15) & (pts[:, 1] < 20)]
    assert on_face.size and np.abs(on_face[:, 1] - (15.0 + ext)).max() <= 2 * RES


def test_gap_between_curb_ends_connects_sidewalk_and_street():
    occ = np.zeros((120, 300), dtype=bool)
    occ[:30, :] = True  # building
    occ[60, :130] = True  # curb with a 2 m ramp gap
    occ[60, 150:] = True
    rm = _roadmap(occ)
    pts = np.concatenate(rm.polylines)
    through = pts[(np.abs(pts[:, 1] - 6.05) < 0.3) & (pts[:, 0] > 13) & (pts[:, 0] < 15)]
    assert len(through) > 0, "no graph line through the ramp gap"
    assert rm.junction.sum() >= 2


def _random_scene(rng, shape=(200, 260)):
    occ = np.zeros(shape, dtype=bool)
    for _ in range(18):
        r, c = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        h, w = rng.integers(2, 40, 2)
        occ[r : r + h, c : c + w] = True
    occ |= rng.random(shape) < 0.002
    observed = np.ones(shape, dtype=bool)
    observed[:, int(shape[1] * 0.8) :] = False
    observed[int(shape[0] * 0.8) :, : shape[1] // 4] = False
    return occ, observed


def _equal(a: ExtendedVoronoiGraph, b: ExtendedVoronoiGraph) -> None:
    assert (a.skeleton() == b.skeleton()).all()
    assert (a.cand == b.cand).all()
    assert _canon(a.graph.roadmap(0)) == _canon(b.graph.roadmap(0))


@pytest.mark.parametrize("seed", range(6))
def test_incremental_equals_full_rebuild(seed):
    rng = np.random.default_rng(seed)
    occ, observed = _random_scene(rng)
    inc = ExtendedVoronoiGraph(ExtendedVoronoiParams(rebuild_fraction=10.0))
    inc.build(occ, observed, (0.0, 0.0), RES)
    for _ in range(3):
        occ, observed = occ.copy(), observed.copy()
        r, c = rng.integers(0, 170), rng.integers(0, 230)
        occ[r : r + 30, c : c + 30] = rng.random(occ[r : r + 30, c : c + 30].shape) < 0.05
        occ[r + 5 : r + 9, c : c + 25] = rng.random() < 0.5
        observed[r : r + 30, c : c + 30] = True
        assert inc.update(occ, observed) >= 1
    full = ExtendedVoronoiGraph(ExtendedVoronoiParams())
    full.build(occ, observed, (0.0, 0.0), RES)
    _equal(inc, full)
    assert inc.full_builds == 1


def test_plugin_updates_incrementally_and_caches():
    rng = np.random.default_rng(7)
    occ, observed = _random_scene(rng)
    plugin = _plugin(rebuild_fraction=10.0)
    grid = to_grid(occ, RES, observed)
    first = plugin.update(FusedGrid(0.0, grid, None))
    again = plugin.update(FusedGrid(1.0, grid, None))
    assert again.stamp == 1.0 and again.nodes is first.nodes
    grid2 = grid.copy()
    grid2.prob[50:60, 50:60] = 1.0
    grid2.observed[50:60, 50:60] = True
    out = plugin.update(FusedGrid(2.0, grid2, (50, 60, 50, 60)))
    assert plugin.evg.full_builds == 1 and plugin.evg.window_updates == 1
    fresh = _plugin().update(FusedGrid(2.0, grid2, None))
    assert _canon(out) == _canon(fresh)
    # growth moves every index: the caches are padded and the graph moved, not rebuilt
    grid3 = grid2.copy()
    grid3.ensure_contains(-5.0, -5.0, 5.0, 5.0)
    grown = plugin.update(FusedGrid(3.0, grid3, None))
    assert plugin.evg.full_builds == 1
    assert _canon(grown) == _canon(fresh)
    grid4 = grid3.copy()
    grid4.prob[:40, :40] = 0.0  # the new area observed free, with an obstacle at its edge
    grid4.observed[:40, :40] = True
    grid4.prob[5:9, 30:60] = 1.0
    grid4.observed[5:9, 30:60] = True
    after = plugin.update(FusedGrid(4.0, grid4, None))
    assert plugin.evg.full_builds == 1
    ref = _plugin()
    assert _canon(after) == _canon(ref.update(FusedGrid(4.0, grid4, None)))
    assert (plugin.evg.skeleton() == ref.evg.skeleton()).all()


def test_large_changes_rebuild_instead():
    rng = np.random.default_rng(8)
    occ, observed = _random_scene(rng)
    g = ExtendedVoronoiGraph(ExtendedVoronoiParams())
    g.build(occ, observed, (0.0, 0.0), RES)
    occ = occ.copy()
    occ[100:104, 100:104] = True
    g.update(occ, observed)
    assert g.full_builds == 2 and g.window_updates == 0
    ref = ExtendedVoronoiGraph(ExtendedVoronoiParams())
    ref.build(occ, observed, (0.0, 0.0), RES)
    _equal(g, ref)


def test_change_windows_split_distant_changes():
    diff = np.zeros((300, 300), dtype=bool)
    diff[10:12, 10:12] = True
    diff[250:260, 200:203] = True
    assert change_windows(diff) == [(10, 12, 10, 12), (250, 260, 200, 203)]
    assert change_windows(np.zeros((5, 5), dtype=bool)) == []


boxes = st.lists(
    st.tuples(st.integers(0, 79), st.integers(0, 99), st.integers(1, 25), st.integers(1, 25)),
    min_size=1,
    max_size=12,
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(boxes=boxes, unknown_cols=st.integers(40, 100), clearance=st.sampled_from([0.3, 0.5]))
def test_graph_invariants(boxes, unknown_cols, clearance):
    occ = np.zeros((80, 100), dtype=bool)
    for r, c, h, w in boxes:
        occ[r : r + h, c : c + w] = True
    observed = np.ones_like(occ)
    observed[:, unknown_cols:] = False
    grid = to_grid(occ, RES, observed)
    occ = grid.occupied()  # what is blocked in unknown space is not known to be
    rm = _plugin(min_clearance_m=clearance).update(FusedGrid(0.0, grid, None))
    n = len(rm.nodes)
    assert rm.edges.shape == (len(rm.clearance), 2) and len(rm.polylines) == len(rm.edges)
    assert rm.junction.shape == (n,)
    if n == 0:
        return
    assert rm.edges.min() >= 0 and rm.edges.max() < n
    rc = grid.world_to_cell(rm.nodes)
    assert not occ[rc[:, 0], rc[:, 1]].any() and observed[rc[:, 0], rc[:, 1]].all()
    degree = np.bincount(rm.edges.ravel(), minlength=n)
    assert (degree >= 1).all()
    assert (rm.junction == (degree >= 3)).all()
    dist = ndimage.distance_transform_edt(~occ) * RES - RES / 2
    assert (dist[rc[:, 0], rc[:, 1]] >= clearance - 1e-6).all()
    for (a, b), line, c in zip(rm.edges, rm.polylines, rm.clearance, strict=True):
        assert np.allclose(line[0], rm.nodes[a]) and np.allclose(line[-1], rm.nodes[b])
        cells = grid.world_to_cell(line)
        assert observed[cells[:, 0], cells[:, 1]].all()
        assert c >= clearance - 1e-6
        assert c == pytest.approx(dist[cells[:, 0], cells[:, 1]].min(), abs=1e-4)


@pytest.mark.slow
def test_incremental_equals_full_on_a_growing_city():
    """Exploration-like sequence on a city: cells become observed strip by strip, clutter
    appears, the grid grows; the windowed graph equals a rebuild at every step."""
    from ace_bt.testing.roadmap_grids import city

    rng = np.random.default_rng(11)
    truth = city(60.0, 50.0, RES, rng)
    grid = to_grid(truth, RES, np.zeros_like(truth))
    plugin = _plugin()
    plugin.update(FusedGrid(0.0, grid, None))
    for step in range(8):
        grid = grid.copy()
        if step == 4:
            grid.ensure_contains(-3.0, -3.0, 61.0, 51.0)
        r0, c0 = grid.world_to_cell(np.array([5.0 + 6 * step, 10.0]))
        seen = np.zeros(grid.shape, dtype=bool)
        seen[r0 : r0 + 150, c0 : c0 + 60] = True
        tr0, tc0 = grid.world_to_cell(np.array([0.05, 0.05]))
        truth_in = np.zeros(grid.shape, dtype=bool)
        truth_in[tr0 : tr0 + truth.shape[0], tc0 : tc0 + truth.shape[1]] = truth
        grid.observed |= seen
        grid.prob[seen] = np.where(truth_in[seen], 1.0, 0.0)
        out = plugin.update(FusedGrid(float(step + 1), grid, None))
        ref = _plugin()
        expect = ref.update(FusedGrid(float(step + 1), grid, None))
        assert (plugin.evg.skeleton() == ref.evg.skeleton()).all()
        assert _canon(out) == _canon(expect)
    assert plugin.evg.full_builds == 1 and plugin.evg.window_updates >= 8
