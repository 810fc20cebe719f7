"""ace_max fusion (ALGORITHMS §3): eq. 6, resolutions, origins, growth, changed windows."""

from __future__ import annotations

import numpy as np
from ace_bt_plugins.fusion.ace_max import AceMax, AceMaxParams
from ace_bt_plugins.fusion.resample import pt_max_window
from ace_bt_plugins.traversability.counting_grid import CountingGrid
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ace_bt.grid import OccupancyGrid
from ace_bt.stages import StageContext


def _fusion() -> AceMax:
    return AceMax(AceMaxParams(), StageContext(np.random.default_rng(0)))


def _grid(res, nx, ny, origin=(0.0, 0.0), p=None, observed=True) -> OccupancyGrid:
    prob = np.full((ny, nx), 0.5) if p is None else p
    return OccupancyGrid(origin, res, prob, np.full((ny, nx), observed))


def test_threshold_rule_same_resolution() -> None:
    gb = _grid(0.1, 3, 1, p=np.array([[0.2, 0.2, 0.9]]))
    gt = _grid(0.1, 3, 1, p=np.array([[0.7, 0.6, 0.7]]))
    out = _fusion().update(gb, gt, 1.0).grid
    # 0.7 >= p_occ replaces 0.2; 0.6 < p_occ leaves p^b; max keeps 0.9.
    np.testing.assert_allclose(out.prob[0], [0.7, 0.2, 0.9], atol=1e-6)


def test_finer_gt_takes_the_maximum_of_its_cells() -> None:
    gb = _grid(0.1, 2, 2, p=np.full((2, 2), 0.1))
    p = np.zeros((4, 4))
    p[0, 1] = 0.9  # one fine cell in g^b cell (0, 0)
    p[3, 3] = 0.66  # one fine cell in g^b cell (1, 1)
    gt = _grid(0.05, 4, 4, p=p)
    out = _fusion().update(gb, gt, 0.0).grid
    np.testing.assert_allclose(out.prob, [[0.9, 0.1], [0.1, 0.66]], atol=1e-6)


def test_coarser_gt_is_sampled_at_the_cell_centre_and_origins_differ() -> None:
    gb = _grid(0.1, 4, 1, origin=(0.0, 0.0), p=np.full((1, 4), 0.2))
    # g^t cells 0.2 wide from x = 0.05: [0.05, 0.25) holds the g^b centres 0.05 and 0.15;
    # [0.25, 0.45) holds 0.25 and 0.35.
    gt = _grid(0.2, 2, 1, origin=(0.05, -0.05), p=np.array([[0.8, 0.1]]))
    out = _fusion().update(gb, gt, 0.0).grid
    np.testing.assert_allclose(out.prob[0], [0.8, 0.8, 0.2, 0.2], atol=1e-6)


def test_observed_is_the_union_and_unobserved_gt_never_counts() -> None:
    gb = _grid(0.1, 2, 1, p=np.array([[0.5, 0.5]]), observed=False)
    gt = _grid(0.1, 2, 1, p=np.array([[0.9, 0.9]]))
    gt.observed[0, 1] = False
    out = _fusion().update(gb, gt, 0.0).grid
    assert out.observed.tolist() == [[True, False]]
    np.testing.assert_allclose(out.prob[0], [0.9, 0.5])


def test_no_gt_is_gb() -> None:
    gb = _grid(0.1, 3, 2, p=np.random.default_rng(0).random((2, 3)))
    out = _fusion().update(gb, None, 0.0)
    np.testing.assert_array_equal(out.grid.prob, gb.prob)


def test_only_changed_window_is_reported_and_growth_shifts() -> None:
    gb = OccupancyGrid.empty(0, 0, 20, 20, 0.1)
    counts = CountingGrid(0.05)
    counts.add(np.array([[5.0, 5.0]]), np.array([False]))
    f = _fusion()
    first = f.update(gb, counts.grid, 0.0)
    assert first.changed == (0, 200, 0, 200)
    assert f.update(gb, counts.grid, 0.1).changed is None
    counts.add(np.array([[12.02, 7.01]]), np.array([False]))
    out = f.update(gb, counts.grid, 0.2)
    r0, r1, c0, c1 = out.changed
    assert r0 <= 70 < r1 and c0 <= 120 < c1 and (r1 - r0) * (c1 - c0) <= 9
    assert out.grid.prob[70, 120] == 1.0
    gb.prob[3, 4] = 0.9
    gb.observed[3, 4] = True
    assert f.update(gb, counts.grid, 0.3).changed == (3, 4, 4, 5)
    shift = gb.ensure_contains(-1.0, 0.0, 20.0, 20.0)
    out = f.update(gb, counts.grid, 0.4)
    assert out.shift == shift
    assert out.grid.prob[70 + shift[0], 120 + shift[1]] == 1.0
    assert out.grid.shape == gb.shape


def _naive(gb: OccupancyGrid, gt: OccupancyGrid) -> np.ndarray:
    ny, nx = gb.shape
    out = np.zeros((ny, nx))
    if gt.resolution < gb.resolution:
        ty, tx = gt.shape
        for r in range(ty):
            for c in range(tx):
                if not gt.observed[r, c]:
                    continue
                x, y = gt.cell_to_world(np.array([r, c]))
                # A centre exactly on a g^b edge belongs to the cell above it (the
                # implementation's tie rule); nudge so float rounding cannot flip the tie.
                tie = 1e-9 * gt.resolution
                rc = gb.world_to_cell(np.array([x + tie, y + tie]))
                if gb.in_bounds(rc):
                    out[rc[0], rc[1]] = max(out[rc[0], rc[1]], gt.prob[r, c])
        return out
    for r in range(ny):
        for c in range(nx):
            xy = gb.cell_to_world(np.array([r, c]))
            rc = gt.world_to_cell(xy)
            if gt.in_bounds(rc) and gt.observed[rc[0], rc[1]]:
                out[r, c] = gt.prob[rc[0], rc[1]]
    return out


@settings(max_examples=60, deadline=None)
@example(res_b=0.2, ratio=0.5, ox=0.0, oy=0.75, seed=0)  # g^t centres exactly on g^b edges
@given(
    res_b=st.sampled_from([0.1, 0.2, 0.25]),
    ratio=st.sampled_from([0.25, 0.5, 1.0, 2.0]),
    ox=st.floats(-1.0, 1.0),
    oy=st.floats(-1.0, 1.0),
    seed=st.integers(0, 1000),
)
def test_resampling_matches_a_naive_reference(res_b, ratio, ox, oy, seed) -> None:
    rng = np.random.default_rng(seed)
    gb = _grid(res_b, 9, 7, origin=(0.0, 0.0))
    res_t = res_b * ratio
    nt = (int(9 * res_b / res_t) + 3, int(7 * res_b / res_t) + 3)
    gt = OccupancyGrid(
        (ox, oy), res_t, rng.random((nt[1], nt[0])), rng.random((nt[1], nt[0])) < 0.7
    )
    p, _ = pt_max_window(gb, gt, (0, 7, 0, 9))
    np.testing.assert_allclose(p, _naive(gb, gt), atol=1e-6)
    # A sub-window agrees with the whole.
    sub, _ = pt_max_window(gb, gt, (2, 5, 3, 8))
    np.testing.assert_allclose(sub, p[2:5, 3:8], atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_incremental_equals_full_recompute(seed) -> None:
    rng = np.random.default_rng(seed)
    gb = OccupancyGrid.empty(0, 0, 6, 5, 0.1)
    counts = CountingGrid(0.05, margin=1.0)
    f = _fusion()
    for step in range(6):
        if rng.random() < 0.5:
            r, c = rng.integers(0, gb.shape[0]), rng.integers(0, gb.shape[1])
            gb.prob[r : r + 3, c : c + 3] = rng.random()
            gb.observed[r : r + 3, c : c + 3] = True
        xy = rng.uniform(0.5, 5.5, (20, 2))
        counts.add(xy, rng.random(20) < 0.5)
        out = f.update(gb, counts.grid, float(step)).grid
        ref = _fusion().update(gb, counts.grid, float(step)).grid
        np.testing.assert_array_equal(out.prob, ref.prob)
        np.testing.assert_array_equal(out.observed, ref.observed)


def test_a_new_gb_object_of_the_same_geometry_is_diffed_not_rebuilt() -> None:
    gb = OccupancyGrid.empty(0, 0, 10, 10, 0.1)
    f = _fusion()
    f.update(gb, None, 0.0)
    other = gb.copy()
    other.prob[5, 6] = 0.9
    other.observed[5, 6] = True
    out = f.update(other, None, 0.1)
    assert out.changed == (5, 6, 6, 7)
    assert out.grid.prob[5, 6] == np.float32(0.9)
