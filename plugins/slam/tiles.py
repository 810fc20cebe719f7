"""Copy-on-write tiled log-odds maps shared by many particles.

What it is: :class:`TileStore`, N log-odds grids (one per particle) that live in one shared
pool of 64 x 64-cell tiles. Each particle has a small table mapping tile positions to pool
slots; particles that descend from the same ancestor point at the same slots, and a tile is
copied only when a particle writes to a slot that others still hold (reference counts are
recomputed from the tables, so resampling is just an index into the tables). Cells are
addressed globally in the map frame: cell ``(r, c)`` covers
``[c*res, (c+1)*res) x [r*res, (r+1)*res)``; the tables grow in whole chunks of tiles as the
explored area widens. Slot 0 is a permanent all-zero tile: unknown (log-odds 0) everywhere.
A store made ``stamped`` keeps a second pool of the same layout, a per-cell stamp (rbpf_grid
writes the distance travelled when a cell was first hit), copied on write with its tile, so
every lineage knows how old each part of its map is (``inf``: never hit).

What it is not: a mapping algorithm (log-odds increments and ray tracing are in
:mod:`mapping`), nor an :class:`ace_bt.grid.OccupancyGrid` (:meth:`TileStore.render` fills
one).
"""

from __future__ import annotations

import numpy as np

from ace_bt.grid import OccupancyGrid, TrackedGrid

TILE_BITS = 6
TILE = 1 << TILE_BITS
"""Tile edge in cells (64)."""
TILE_MASK = TILE - 1
GROW_TILES = 4
"""Tables grow by at least this many tiles on the side that needs room."""


class TileStore:
    """Per-particle tiled log-odds grids over one copy-on-write pool.

    Args:
        n: number of grids (particles).
        capacity: initial pool size in tiles (grows by doubling).
        stamped: keep the per-cell stamp pool ``stamps`` (float32, ``inf`` where never set).
    """

    def __init__(self, n: int, capacity: int = 64, stamped: bool = False) -> None:
        self.pool = np.zeros((max(2, capacity), TILE, TILE), dtype=np.float32)
        self.stamps = np.full(self.pool.shape, np.inf, np.float32) if stamped else None
        self.table = np.zeros((n, 0, 0), dtype=np.int32)
        self.tile_origin = (0, 0)  # global (tile_row, tile_col) of table[:, 0, 0]
        self.refcount = np.zeros(self.pool.shape[0], dtype=np.int64)
        self._free: list[int] = list(range(self.pool.shape[0] - 1, 0, -1))
        self.written: set[int] = set()  # slots written since the last clear

    # -- sizes ------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of grids."""
        return self.table.shape[0]

    @property
    def tiles_in_use(self) -> int:
        """Distinct pool tiles referenced by any grid (slot 0 excluded)."""
        return int(np.count_nonzero(self.refcount[1:]))

    def nbytes(self) -> int:
        """Bytes held by the pool and the tables."""
        return int(self.pool.nbytes + self.table.nbytes + self.refcount.nbytes)

    # -- growth -----------------------------------------------------------------------
    def ensure_cells(self, rmin: int, rmax: int, cmin: int, cmax: int) -> None:
        """Grow the tables so the global cell rectangle [rmin, rmax] x [cmin, cmax] fits."""
        tr0, tc0 = self.tile_origin
        _, nr, nc = self.table.shape
        lo_r, hi_r = rmin >> TILE_BITS, rmax >> TILE_BITS
        lo_c, hi_c = cmin >> TILE_BITS, cmax >> TILE_BITS
        if nr and lo_r >= tr0 and hi_r < tr0 + nr and lo_c >= tc0 and hi_c < tc0 + nc:
            return
        if not nr:
            tr0, tc0 = lo_r - GROW_TILES, lo_c - GROW_TILES
            nr = nc = 0
            add = ((0, hi_r - lo_r + 1 + 2 * GROW_TILES), (0, hi_c - lo_c + 1 + 2 * GROW_TILES))
        else:
            add = (
                (max(0, tr0 - lo_r + GROW_TILES) if lo_r < tr0 else 0,
                 max(0, hi_r - (tr0 + nr) + 1 + GROW_TILES) if hi_r >= tr0 + nr else 0),
                (max(0, tc0 - lo_c + GROW_TILES) if lo_c < tc0 else 0,
                 max(0, hi_c - (tc0 + nc) + 1 + GROW_TILES) if hi_c >= tc0 + nc else 0),
            )  # fmt: skip
            tr0 -= add[0][0]
            tc0 -= add[1][0]
        self.table = np.pad(self.table, ((0, 0), *add), constant_values=0)
        self.tile_origin = (tr0, tc0)

    def _grow_pool(self, need: int) -> None:
        cap = self.pool.shape[0]
        new_cap = max(2 * cap, cap + need)
        pool = np.zeros((new_cap, TILE, TILE), dtype=np.float32)
        pool[:cap] = self.pool
        self.pool = pool
        if self.stamps is not None:
            stamps = np.full(pool.shape, np.inf, np.float32)
            stamps[:cap] = self.stamps
            self.stamps = stamps
        self.refcount = np.concatenate([self.refcount, np.zeros(new_cap - cap, np.int64)])
        self._free.extend(range(new_cap - 1, cap - 1, -1))

    def _allocate(self, k: int) -> np.ndarray:
        if k > len(self._free):
            self._grow_pool(k - len(self._free))
        out = np.array(self._free[-k:][::-1], dtype=np.int32) if k else np.zeros(0, np.int32)
        del self._free[len(self._free) - k :]
        return out

    def recount(self) -> None:
        """Recompute reference counts from the tables and rebuild the free list."""
        counts = np.bincount(self.table.ravel(), minlength=self.pool.shape[0])
        counts[0] = 0
        self.refcount = counts.astype(np.int64)
        self._free = list(np.flatnonzero(counts == 0)[::-1][:-1].tolist())  # drop slot 0

    # -- addressing -------------------------------------------------------------------
    def tile_index(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Flat table index (within one particle's table) of global cells."""
        tr0, tc0 = self.tile_origin
        nc = self.table.shape[2]
        return ((rows >> TILE_BITS) - tr0) * nc + ((cols >> TILE_BITS) - tc0)

    def global_tiles(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Index into ``table.ravel()`` of cells (P, S) of grids 0..P-1 (row i: grid i)."""
        tr0, tc0 = self.tile_origin
        _, nr, nc = self.table.shape
        out = rows >> TILE_BITS
        out -= tr0
        out *= nc
        out += cols >> TILE_BITS
        out += (np.arange(rows.shape[0], dtype=out.dtype) * (nr * nc) - tc0)[:, None]
        return out

    def base_table(self) -> np.ndarray:
        """Per table entry, the offset that turns ``row * TILE + col`` of a global cell in that
        tile into its index in ``pool.ravel()`` (int32)."""
        tr0, tc0 = self.tile_origin
        _, nr, nc = self.table.shape
        if self.pool.shape[0] >= (1 << (31 - 2 * TILE_BITS)):
            raise MemoryError("tile pool too large for 32-bit cell indices")
        tr = (tr0 + np.arange(nr, dtype=np.int32))[:, None]
        tc = (tc0 + np.arange(nc, dtype=np.int32))[None, :]
        base = (self.table << (2 * TILE_BITS)) - (tr << (2 * TILE_BITS)) - (tc << TILE_BITS)
        return base.astype(np.int32)

    def flat_index(self, slots: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Index into ``pool.ravel()`` of cells in the given slots."""
        return (slots << (2 * TILE_BITS)) + ((rows & TILE_MASK) << TILE_BITS) + (cols & TILE_MASK)

    def slots(self, tiles: np.ndarray) -> np.ndarray:
        """Pool slots of flat tile indices ``tiles`` (shape (n, S), one row per grid)."""
        return np.take_along_axis(self.table.reshape(self.n, -1), tiles, axis=1)

    # -- copy on write ----------------------------------------------------------------
    def _copy(self, new: np.ndarray, old: np.ndarray) -> None:
        self.pool[new] = self.pool[old]
        if self.stamps is not None:
            self.stamps[new] = self.stamps[old]

    def make_writable(self, tiles: np.ndarray) -> None:
        """Give every grid its own copy of the tiles it is about to write.

        Args:
            tiles: (n, S) flat tile indices, row ``i`` the tiles grid ``i`` writes.
        """
        n = self.n
        flat_tab = self.table.reshape(n, -1)
        mark = np.zeros(flat_tab.shape, dtype=bool)
        np.put_along_axis(mark, tiles, True, axis=1)
        p, t = np.nonzero(mark)
        slots = flat_tab[p, t]
        shared = (slots == 0) | (self.refcount[slots] > 1)
        if np.any(shared):
            p, t, old = p[shared], t[shared], slots[shared]
            new = self._allocate(old.shape[0])
            self._copy(new, old)
            flat_tab[p, t] = new
            self.recount()
            self.written.update(new.tolist())
        self.written.update(flat_tab[mark].tolist())

    def broadcast(self, n: int) -> TileStore:
        """This store's grid 0, shared by ``n`` grids (self is reused)."""
        self.table = np.repeat(self.table[:1], n, axis=0)
        self.recount()
        return self

    def make_writable_global(self, tiles: np.ndarray) -> None:
        """:meth:`make_writable` for indices from :meth:`global_tiles`."""
        flat_tab = self.table.reshape(-1)
        mark = np.zeros(flat_tab.shape, dtype=bool)
        mark[tiles.ravel()] = True
        touched = np.flatnonzero(mark)
        slots = flat_tab[touched]
        shared = (slots == 0) | (self.refcount[slots] > 1)
        if np.any(shared):
            where, old = touched[shared], slots[shared]
            new = self._allocate(old.shape[0])
            self._copy(new, old)
            flat_tab[where] = new
            self.recount()
            self.written.update(new.tolist())
        self.written.update(flat_tab[touched].tolist())

    def resample(self, ancestors: np.ndarray) -> None:
        """Replace the grids by copies of ``ancestors`` (shared, not copied)."""
        self.table = self.table[np.asarray(ancestors)]
        self.recount()

    # -- reading ----------------------------------------------------------------------
    def _source(self, stamps: bool) -> np.ndarray:
        if stamps and self.stamps is None:
            raise ValueError("this TileStore keeps no stamps (make it stamped=True)")
        return self.stamps if stamps else self.pool

    def gather(self, rows: np.ndarray, cols: np.ndarray, stamps: bool = False) -> np.ndarray:
        """Log-odds (``stamps``: the stamps) of global cells (P, M) of grids 0..P-1 (row i:
        grid i), read only; cells outside the tables are unknown (0; stamps ``inf``)."""
        src = self._source(stamps)
        tr0, tc0 = self.tile_origin
        _, nr, nc = self.table.shape
        if not (nr and nc):
            return np.full(rows.shape, np.inf if stamps else 0.0, dtype=src.dtype)
        tr, tc = (rows >> TILE_BITS) - tr0, (cols >> TILE_BITS) - tc0
        inside = (tr >= 0) & (tr < nr) & (tc >= 0) & (tc < nc)
        tr, tc = np.where(inside, tr, 0), np.where(inside, tc, 0)
        grid = np.arange(rows.shape[0])[:, None]
        slots = self.table[grid, tr, tc]
        slots = np.where(inside, slots, 0)  # slot 0: the all-zero tile
        flat = self.flat_index(slots, rows, cols)
        return np.take(src.reshape(-1), flat)

    def window(
        self, i: int, rmin: int, rmax: int, cmin: int, cmax: int, stamps: bool = False
    ) -> np.ndarray:
        """Log-odds (``stamps``: the stamps) of grid ``i`` over global cells [rmin, rmax] x
        [cmin, cmax] (inclusive)."""
        src = self._source(stamps)
        rr = np.arange(rmin, rmax + 1)
        cc = np.arange(cmin, cmax + 1)
        out = np.full((rr.size, cc.size), np.inf if stamps else 0.0, dtype=np.float32)
        tr0, tc0 = self.tile_origin
        _, nr, nc = self.table.shape
        tr = (rr >> TILE_BITS) - tr0
        tc = (cc >> TILE_BITS) - tc0
        okr = (tr >= 0) & (tr < nr)
        okc = (tc >= 0) & (tc < nc)
        if not (okr.any() and okc.any()):
            return out
        sub = self.table[i][np.ix_(tr[okr], tc[okc])]
        vals = src[sub, (rr[okr] & TILE_MASK)[:, None], (cc[okc] & TILE_MASK)[None, :]]
        out[np.ix_(okr, okc)] = vals
        return out

    def render(self, i: int, grid: OccupancyGrid | None, shown: np.ndarray | None, res: float):
        """Bring ``grid`` up to date with grid ``i``: only tiles whose slot changed or was
        written since the last :meth:`clear_written` are converted. A new grid is a
        :class:`~ace_bt_plugins.traversability.counting_grid.TrackedGrid`: each render that
        converts tiles records the metric box of those tiles (``revision``,
        ``changes_since``), so fusion updates only there.

        Returns:
            (grid, shown): the (possibly re-allocated) grid and the table of shown slots.
        """
        tr0, tc0 = self.tile_origin
        _, nr, nc = self.table.shape
        origin = (tc0 * TILE * res, tr0 * TILE * res)
        if grid is None or grid.shape != (nr * TILE, nc * TILE) or grid.origin != origin:
            fresh = TrackedGrid(origin, res, np.full((nr * TILE, nc * TILE), 0.5, np.float32))
            fresh_shown = np.zeros((nr, nc), dtype=np.int32)
            if grid is not None and shown is not None:
                dr = round((grid.origin[1] - origin[1]) / (TILE * res))
                dc = round((grid.origin[0] - origin[0]) / (TILE * res))
                h, w = grid.shape
                fresh.prob[dr * TILE : dr * TILE + h, dc * TILE : dc * TILE + w] = grid.prob
                fresh.observed[dr * TILE : dr * TILE + h, dc * TILE : dc * TILE + w] = grid.observed
                fresh_shown[dr : dr + shown.shape[0], dc : dc + shown.shape[1]] = shown
                fresh.stamp = grid.stamp
            if grid is None:
                grid = fresh
            else:  # in place, like OccupancyGrid.ensure_contains
                grid.origin, grid.prob, grid.observed = fresh.origin, fresh.prob, fresh.observed
            shown = fresh_shown
        assert shown is not None
        cur = self.table[i]
        need = cur != shown
        if self.written:
            need |= np.isin(cur, np.fromiter(self.written, dtype=np.int32))
        rs, cs = np.nonzero(need)
        for r, c in zip(rs, cs, strict=True):
            lo = self.pool[cur[r, c]]
            sl = (slice(r * TILE, (r + 1) * TILE), slice(c * TILE, (c + 1) * TILE))
            grid.prob[sl] = 1.0 / (1.0 + np.exp(-lo))
            grid.observed[sl] = lo != 0.0
        shown[...] = cur
        if rs.size and isinstance(grid, TrackedGrid):
            edge = TILE * res
            x0, y0 = origin
            grid.record((x0 + cs.min() * edge, y0 + rs.min() * edge,
                         x0 + (cs.max() + 1) * edge, y0 + (rs.max() + 1) * edge))  # fmt: skip
        return grid, shown

    def clear_written(self) -> None:
        """Forget which slots were written (after every view is rendered)."""
        self.written.clear()
