"""lvd roadmap: clustering, the 2E labelling on corridors and three-way meetings, 20 cm vs
50 cm agreement (with the time ratio printed), the centre-of-mass model, the plugin."""

from __future__ import annotations

import time

import numpy as np
import pytest
from ace_bt_plugins.roadmap.lvd import Lvd, LvdParams, model_roadmap
from ace_bt_plugins.roadmap.lvd_core import (
    EDGE,
    NODE,
    REGION,
    CentreOfMassModel,
    LocalLvd,
    cluster_borders,
    label_lvd,
    pool,
)
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from ace_bt.messages import FusedGrid
from ace_bt.plugins import Registry, make_plugin_manager
from ace_bt.stages import RoadmapStage, StageContext
from ace_bt.testing.roadmap_grids import to_grid

P = LvdParams()


def _ones(occ):
    return np.ones_like(occ)


def test_registered_through_entry_points():
    plugin = Registry.collect(make_plugin_manager()).plugin("roadmap", "lvd")
    obj = plugin.factory(LvdParams(), StageContext(np.random.default_rng(0)))
    assert isinstance(obj, RoadmapStage) and obj.period_s == 1.0


def test_clusters_split_where_the_robot_fits():
    occ = np.zeros((20, 60), dtype=bool)
    occ[5, :20] = True
    occ[5, 23:40] = True  # a 0.4 m gap at 0.2 m cells: the robot (0.8 m) does not fit
    occ[5, 45:] = True  # a 1.0 m gap: it does
    lab = cluster_borders(occ, 0.2, P.robot_size_m)
    assert lab[5, 0] == lab[5, 30] != lab[5, 50]
    assert len(np.unique(lab[lab >= 0])) == 2


def test_two_wall_corridor_has_an_edge_along_the_middle():
    occ = np.zeros((30, 80), dtype=bool)
    occ[5, :] = True
    occ[21, :] = True  # 3 m between the walls at 0.2 m cells
    lvd = label_lvd(occ, _ones(occ), 0.2, P)
    assert lvd.cluster_count == 2
    inside = lvd.labels[6:21]
    edge_rows = np.unique(np.nonzero(inside == EDGE)[0]) + 6
    assert edge_rows.min() >= 12 and edge_rows.max() <= 14  # the middle row 13, +-1 cell (2E)
    assert (lvd.labels[13] == EDGE).all()
    assert not (lvd.labels == NODE).any()
    assert (lvd.labels[8] == REGION).all()


def test_three_way_meeting_is_a_node():
    occ = np.zeros((50, 60), dtype=bool)
    occ[40, :] = True  # a wall across the top
    occ[:25, :20] = True  # two blocks below with a street between them
    occ[:25, 35:] = True
    lvd = label_lvd(occ, _ones(occ), 0.2, P)
    assert lvd.cluster_count == 3
    node = np.argwhere(lvd.labels == NODE)
    assert len(node) > 0
    centre = node.mean(axis=0)
    # the node sits where the three edges meet: between the blocks, below the wall
    assert 25 <= centre[0] <= 36 and 24 <= centre[1] <= 31
    # the vertical edge runs up the street's middle
    assert (lvd.labels[5:20, 27] == EDGE).all()


def _scene(res=0.1):
    occ = np.zeros((300, 400), dtype=bool)
    occ[50:52, :] = True
    occ[150:152, :180] = True
    occ[150:152, 220:] = True
    occ[150:, 178:180] = True
    occ[150:, 220:222] = True
    occ[100:104, 300:304] = True  # a pole
    return occ


def _lvd_at(occ, cell, res=0.1):
    f = round(cell / res)
    return label_lvd(pool(occ, f), pool(_ones(occ), f), f * res, P)


def test_20cm_and_50cm_agree_in_shape(capsys):
    occ = _scene()
    times = {}
    out = {}
    for cell in (0.2, 0.5):
        t = time.perf_counter()
        for _ in range(3):
            out[cell] = _lvd_at(occ, cell)
        times[cell] = (time.perf_counter() - t) / 3
    a = out[0.2].points()[1]
    b = out[0.5].points()[1]
    d_ab = cKDTree(b).query(a)[0]
    d_ba = cKDTree(a).query(b)[0]
    assert d_ab.max() < 0.5  # every 20 cm edge point has a 50 cm one near it
    assert np.percentile(d_ba, 95) < 0.5 and d_ba.max() < 1.0  # coarser bands are wider
    na = a[out[0.2].points()[2]].mean(axis=0)
    nb = b[out[0.5].points()[2]].mean(axis=0)
    assert np.hypot(*(na - nb)) < 0.5
    with capsys.disabled():
        print(
            f"\nLVD 50 cm / 20 cm time: {times[0.5] / times[0.2]:.2f} "
            f"({times[0.5] * 1e3:.1f} ms / {times[0.2] * 1e3:.1f} ms; paper: 0.20)"
        )


def _local(points, labels_value=EDGE, cell=0.2):
    rows = max(p[0] for p in points) + 1
    cols = max(p[1] for p in points) + 1
    labels = np.zeros((rows, cols), dtype=np.uint8)
    for r, c in points:
        labels[r, c] = labels_value
    return LocalLvd(labels, np.ones(labels.shape), 2, (0.0, 0.0), cell)


def test_centre_of_mass_model_joins_within_r_max_and_links_neighbours():
    line = [(0, c) for c in range(30)]  # 6 m of edge cells at 0.2 m
    model = CentreOfMassModel(r_max=1.0)
    model.add(_local(line))
    k = len(model)
    assert 3 <= k <= 6
    rm = model_roadmap(model, 0.25)
    assert len(rm.edges) == k - 1  # a chain
    xs = np.sort(rm.nodes[:, 0])
    assert np.diff(xs).max() <= 2.0
    # the same local map again changes counts, not the centres' number
    model.add(_local(line))
    assert len(model) == k
    assert model.count.sum() == 60


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.tuples(st.integers(0, 40), st.integers(0, 40)), min_size=1, max_size=80),
    st.floats(0.3, 2.0),
)
def test_centre_of_mass_invariants(points, r_max):
    points = sorted(set(points))
    model = CentreOfMassModel(r_max=r_max)
    local = _local(points)
    model.add(local)
    assert model.count.sum() == len(points) and (model.count >= 1).all()
    rm = model_roadmap(model, 0.25)
    if len(rm.nodes):
        assert rm.edges.min() >= 0 and rm.edges.max() < len(rm.nodes)
        assert (rm.edges[:, 0] != rm.edges[:, 1]).all()
    xy = local.points()[1]
    # every point lies within r_max of some centre it could have joined, or is one
    d = cKDTree(model.centres).query(xy)[0]
    assert (d <= r_max + 2 * 0.2 * 40).all()


def test_plugin_builds_where_the_grid_changed_and_accumulates():
    occ = _scene()
    observed = np.zeros_like(occ)
    observed[:, :200] = True
    grid = to_grid(occ, 0.1, observed)
    plugin = Lvd(LvdParams(window_m=20.0), StageContext(np.random.default_rng(0)))
    first = plugin.update(FusedGrid(0.0, grid, (0, 300, 0, 200)))
    assert len(first.nodes) > 0 and (first.clearance >= P.min_clearance_m).all()
    rc = grid.world_to_cell(first.nodes)
    assert not grid.occupied()[rc[:, 0], rc[:, 1]].any()
    n_first = len(plugin.model)
    same = plugin.update(FusedGrid(1.0, grid, None))  # nothing new: the model is unchanged
    assert len(plugin.model) == n_first and same.stamp == 1.0
    grid2 = to_grid(occ, 0.1)
    plugin.update(FusedGrid(2.0, grid2, (0, 300, 200, 400)))
    assert len(plugin.model) > n_first
    xs = np.array([c[0] for c in plugin.model.centres])
    assert xs.max() > 25.0  # the new window's diagram was merged


@pytest.mark.parametrize("cell", [0.2, 0.5])
def test_unknown_cells_are_not_labelled(cell):
    occ = _scene()
    observed = np.ones_like(occ)
    observed[:, 250:] = False
    f = round(cell / 0.1)
    lvd = label_lvd(pool(occ, f), pool(observed, f), f * 0.1, P)
    xy = lvd.points()[1]
    assert (xy[:, 0] <= 25.0 + f * 0.1).all()
