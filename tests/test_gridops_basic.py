"""ace_bt.gridops: masks, inflation, windows, line of sight, simplification, clearance."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ace_bt.grid import OccupancyGrid
from ace_bt.gridops import (
    blocked_in_window,
    blocked_mask,
    crop,
    inflate,
    line_of_sight,
    path_clearance,
    polyline_collides,
    resample_polyline,
    segment_min,
    shortcut_path,
    simplify_polyline,
    window_around,
    window_slices,
)


def test_unknown_is_free_and_threshold_applies():
    g = OccupancyGrid.empty(0, 0, 1, 1, 0.1)
    g.prob[2, 3] = 0.65
    g.prob[4, 4] = 0.64
    m = blocked_mask(g)
    assert m.sum() == 1 and m[2, 3]


def test_inflate_is_a_disc_of_the_radius():
    m = np.zeros((41, 41), bool)
    m[20, 20] = True
    inf = inflate(m, 0.5, 0.1)
    rr, cc = np.nonzero(inf)
    d = np.hypot(rr - 20, cc - 20) * 0.1
    assert d.max() <= 0.5 + 1e-9
    assert inf[20, 25] and not inf[20, 26] and not inf[24, 24]
    assert inf.sum() == np.count_nonzero(np.hypot(*np.mgrid[-20:21, -20:21]) <= 5)


def test_window_crop_pads_beyond_the_grid_with_unknown():
    g = OccupancyGrid.empty(0, 0, 10, 10, 0.1)
    g.prob[:] = 1.0
    win = window_around(g, np.array([[9.0, 9.0]]), margin_m=2.0)
    x0, y0, x1, y1 = win.extent
    assert x0 <= 7.0 and y0 <= 7.0 and x1 >= 11.0 and y1 >= 11.0
    part = crop(g, win)
    assert part.shape == win.shape
    inside = win.to_cell(np.array([[9.5, 9.5]]))[0]
    outside = win.to_cell(np.array([[10.5, 10.5]]))[0]
    assert part[tuple(inside)] == 1.0 and part[tuple(outside)] == 0.5
    assert not blocked_in_window(g, win)[tuple(outside)]
    gs, ws = window_slices(g, win)
    assert np.array_equal(part[ws], g.prob[gs])
    far = window_around(g, np.array([[50.0, 50.0]]), margin_m=1.0)
    assert (crop(g, far) == 0.5).all()
    xy = win.to_xy(win.to_rc(np.array([[8.25, 9.75]])))
    assert np.allclose(xy, [[8.25, 9.75]])


def test_window_snaps_so_nearby_queries_share_it():
    g = OccupancyGrid.empty(0, 0, 100, 100, 0.1)
    a = window_around(g, np.array([[31.0, 40.0], [52.0, 44.0]]), 10, 60, snap_m=10)
    b = window_around(g, np.array([[33.0, 41.0], [51.0, 45.0]]), 10, 60, snap_m=10)
    assert a == b
    assert a.extent[2] - a.extent[0] >= 60


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000))
def test_line_of_sight_agrees_with_dense_sampling_away_from_corners(seed):
    rng = np.random.default_rng(seed)
    mask = rng.random((40, 40)) < 0.05
    a = rng.uniform(0, 39, (50, 2))
    b = rng.uniform(0, 39, (50, 2))
    fast = line_of_sight(mask, a, b)
    # a blocked cell whose centre region (±0.25 cell) the segment crosses is never missed
    grown = inflate(mask, 0.0, 1.0)
    for k in range(50):
        if fast[k]:
            n = int(np.ceil(np.abs(b[k] - a[k]).max() / 0.05)) + 1
            t = np.linspace(0, 1, n)[:, None]
            p = a[k] + t * (b[k] - a[k])
            cell = np.rint(p).astype(int)
            near_centre = np.abs(p - cell).max(axis=1) <= 0.25
            assert not grown[cell[near_centre, 0], cell[near_centre, 1]].any()
        else:
            # some blocked cell's square (half-width 0.5, float32 slack) meets the segment
            n = int(np.ceil(np.abs(b[k] - a[k]).max() / 0.01)) + 1
            p = a[k] + np.linspace(0, 1, n)[:, None] * (b[k] - a[k])
            cells = np.argwhere(mask)
            cheb = np.abs(p[:, None, :] - cells[None, :, :]).max(axis=2)
            assert cheb.min() <= 0.5 + 1e-3
    assert fast.dtype == bool and fast.shape == (50,)


def test_line_of_sight_blocked_and_clear_and_outside():
    mask = np.zeros((20, 20), bool)
    mask[10, :8] = True
    a = np.array([[2.0, 2.0], [2.0, 2.0], [2.0, 2.0]])
    b = np.array([[18.0, 2.0], [18.0, 18.0], [2.0, 25.0]])
    assert line_of_sight(mask, a, b).tolist() == [False, True, False]


def test_segment_min_is_clearance():
    mask = np.zeros((30, 30), bool)
    mask[15, 15] = True
    d = np.hypot(*np.mgrid[-15:15, -15:15]).astype(np.float32)
    v = segment_min(d, np.array([[5.0, 0.0]]), np.array([[5.0, 29.0]]))
    assert v[0] == 10.0


def test_simplify_keeps_ends_and_tolerance():
    x = np.linspace(0, 10, 201)
    pts = np.c_[x, np.sin(x)]
    out = simplify_polyline(pts, 0.05)
    assert np.array_equal(out[0], pts[0]) and np.array_equal(out[-1], pts[-1])
    assert 5 < len(out) < 60
    dense = resample_polyline(out, 0.01)
    # every original point lies within tol of the simplified polyline
    d = np.min(
        np.hypot(pts[:, None, 0] - dense[None, :, 0], pts[:, None, 1] - dense[None, :, 1]), axis=1
    )
    assert d.max() <= 0.05 + 0.01
    assert len(simplify_polyline(pts, 0.05, min_len=20.0)) == 2


def test_shortcut_path_stays_free():
    mask = np.zeros((30, 30), bool)
    mask[5:25, 14:16] = True
    cells = np.array([[r, 10] for r in range(2, 28)] + [[27, c] for c in range(11, 28)])
    out = shortcut_path(mask, cells.astype(float))
    assert len(out) < len(cells)
    assert line_of_sight(mask, out[:-1], out[1:]).all()


def test_path_clearance_and_collision():
    blocked = np.zeros((50, 50), bool)
    blocked[25, :] = True
    wp = np.array([[0.5, 1.0], [4.5, 1.0]])  # y = 1.0 m; wall cells at y in [2.5, 2.6)
    cl = path_clearance(wp, blocked, (0.0, 0.0), 0.1)
    assert abs(cl.min() - 1.5) < 0.06
    assert not polyline_collides(wp, blocked, (0.0, 0.0), 0.1)
    assert polyline_collides(np.array([[1.0, 1.0], [1.0, 4.0]]), blocked, (0.0, 0.0), 0.1)
