"""Copy-on-write tile store of the SLAM particle maps."""

from __future__ import annotations

import numpy as np
from ace_bt_plugins.slam.tiles import TILE, TileStore
from hypothesis import given, settings
from hypothesis import strategies as st


def _write(store: TileStore, grid_rows: np.ndarray, rows, cols, value: float) -> None:
    r = np.broadcast_to(np.asarray(rows, dtype=np.int32), grid_rows.shape)
    c = np.broadcast_to(np.asarray(cols, dtype=np.int32), grid_rows.shape)
    store.ensure_cells(int(r.min()), int(r.max()), int(c.min()), int(c.max()))
    tiles = store.tile_index(r, c)
    store.make_writable(tiles)
    flat = store.flat_index(store.slots(tiles), r, c)
    store.pool.reshape(-1)[flat.ravel()] = value


def test_writes_to_one_grid_leave_its_sharers_untouched():
    store = TileStore(3)
    _write(store, np.zeros((3, 1)), [[5]], [[7]], 1.0)
    store.resample(np.array([0, 0, 0]))  # all three now share grid 0's tile
    assert store.tiles_in_use == 1
    # grid 1 writes into the shared tile, grids 0 and 2 write far away
    rows = np.array([[5], [5], [900]], dtype=np.int32)
    cols = np.array([[900], [8], [900]], dtype=np.int32)
    _write(store, rows, rows, cols, 2.0)
    assert store.window(1, 5, 5, 7, 8).tolist() == [[1.0, 2.0]]
    assert store.window(0, 5, 5, 7, 8).tolist() == [[1.0, 0.0]]
    assert store.window(2, 5, 5, 7, 8).tolist() == [[1.0, 0.0]]
    # grids 0 and 2 still share the tile; grid 1 has its own copy
    t = store.tile_index(np.full((3, 1), 5, np.int32), np.full((3, 1), 7, np.int32))
    s0, s1, s2 = store.slots(t).ravel()
    assert s0 == s2 != s1


def test_copy_on_write_is_per_grid():
    store = TileStore(2)
    store.ensure_cells(0, 0, 0, 0)
    r = np.array([[3], [3]], dtype=np.int32)
    c = np.array([[4], [4]], dtype=np.int32)
    tiles = store.tile_index(r, c)
    store.make_writable(tiles)
    flat = store.flat_index(store.slots(tiles), r, c)
    store.pool.reshape(-1)[flat[0]] = 2.0
    store.pool.reshape(-1)[flat[1]] = -1.0
    assert store.window(0, 3, 3, 4, 4)[0, 0] == 2.0
    assert store.window(1, 3, 3, 4, 4)[0, 0] == -1.0
    store.resample(np.array([1, 1]))
    assert store.tiles_in_use == 1
    assert store.window(0, 3, 3, 4, 4)[0, 0] == -1.0


def test_unwritten_cells_read_as_unknown_and_the_pool_recycles_freed_tiles():
    store = TileStore(4, capacity=4)
    for k in range(3):
        r = np.full((4, 1), 100 * k, dtype=np.int32)
        store.ensure_cells(int(r.min()), int(r.max()), 0, 0)
        tiles = store.tile_index(r, r * 0)
        store.make_writable(tiles)
        store.resample(np.zeros(4, dtype=int))
    assert store.window(0, -50, -40, -50, -40).max() == 0.0
    # 3 tile positions were written; after each resample only one copy of each survives
    assert store.tiles_in_use == 3


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(-400, 400), st.integers(-400, 400), st.floats(-3, 3)),
        min_size=1,
        max_size=30,
    )
)
def test_growth_keeps_what_was_written(cells):
    store = TileStore(1)
    truth: dict[tuple[int, int], float] = {}
    for r, c, v in cells:
        rr = np.array([[r]], dtype=np.int32)
        cc = np.array([[c]], dtype=np.int32)
        store.ensure_cells(r, r, c, c)
        tiles = store.tile_index(rr, cc)
        store.make_writable(tiles)
        store.pool.reshape(-1)[store.flat_index(store.slots(tiles), rr, cc).ravel()] = v
        truth[(r, c)] = v
    for (r, c), v in truth.items():
        assert store.window(0, r, r, c, c)[0, 0] == np.float32(v)
    assert store.tile_origin[0] * TILE <= min(r for r, _, _ in cells)
