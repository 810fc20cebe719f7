"""Plugin ``ace_max``: grid fusion by ACE eq. 6 (ALGORITHMS §3), the default fusion.

What it is: g^f takes g^b's geometry (origin, size, resolution) and
``p^f = max(p^b, p^t_max)`` where ``p^t_max >= p_occ``, else ``p^b`` (p^t_max as in
:mod:`.resample`: the maximum over finer g^t cells, or g^t at the cell centre when g^t is as
coarse or coarser); a cell of g^f is observed when it is observed in g^b or in g^t.

Incremental: g^f is kept between calls and updated in place, only in the window where either
input changed since the last call (``FusedGrid.changed``); consumers must not modify it. A
grid that reports its changes (``revision`` and ``changes_since(revision) -> metric box``,
as :class:`ace_bt_plugins.traversability.counting_grid.TrackedGrid` does) is asked; any
other grid is compared against a private copy (a full-raster comparison, then copying only
the changed window). When g^b grows or changes resolution, g^f is rebuilt whole, and
``FusedGrid.shift`` says how far old cell indices moved. What it is not: a mapper.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.fusion.resample import Window, box_to_window, pt_max_window, union

from ace_bt import StagePlugin, hookimpl
from ace_bt.grid import P_OCC, OccupancyGrid
from ace_bt.messages import FusedGrid
from ace_bt.stages import StageContext


@dataclass(frozen=True)
class AceMaxParams:
    """Parameters.

    Attributes:
        p_occ: g^t evidence counts only where p^t_max >= p_occ (ACE eq. 6).
    """

    p_occ: float = P_OCC


def fuse_window(
    out: OccupancyGrid, gb: OccupancyGrid, gt: OccupancyGrid | None, win: Window, p_occ: float
) -> None:
    """Write ACE eq. 6 into ``out`` (g^b's geometry) over one window of cells."""
    r0, r1, c0, c1 = win
    pb = gb.prob[r0:r1, c0:c1]
    ob = gb.observed[r0:r1, c0:c1]
    if gt is None:
        out.prob[r0:r1, c0:c1] = pb
        out.observed[r0:r1, c0:c1] = ob
        return
    pt, ot = pt_max_window(gb, gt, win)
    out.prob[r0:r1, c0:c1] = np.where(pt >= p_occ, np.maximum(pb, pt), pb)
    out.observed[r0:r1, c0:c1] = ob | ot


class _Watch:
    """Where one input grid changed since the last look (in its own cells or metric)."""

    def __init__(self) -> None:
        self.grid: OccupancyGrid | None = None
        self.revision = -1
        self.prob: np.ndarray | None = None
        self.observed: np.ndarray | None = None
        self.geometry: tuple | None = None

    def changed_box(self, grid: OccupancyGrid) -> tuple[float, float, float, float] | None:
        """The metric box that changed (the whole extent when unknown), or None."""
        geometry = (grid.origin, grid.resolution, grid.shape)
        same_geometry = geometry == self.geometry
        self.geometry = geometry
        if hasattr(grid, "changes_since") and hasattr(grid, "revision"):
            same = grid is self.grid and same_geometry
            box = grid.extent if not same else grid.changes_since(self.revision)
            self.grid, self.revision = grid, grid.revision
            self.prob = self.observed = None
            return box
        # A new grid object of the same geometry (e.g. another particle's map) is diffed too.
        self.grid = grid
        if not same_geometry or self.prob is None:
            self.prob, self.observed = grid.prob.copy(), grid.observed.copy()
            return grid.extent
        diff = (grid.prob != self.prob) | (grid.observed != self.observed)
        rows = np.flatnonzero(diff.any(axis=1))
        if len(rows) == 0:
            return None
        cols = np.flatnonzero(diff[rows[0] : rows[-1] + 1].any(axis=0))
        r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        self.prob[r0:r1, c0:c1] = grid.prob[r0:r1, c0:c1]
        self.observed[r0:r1, c0:c1] = grid.observed[r0:r1, c0:c1]
        x0, y0 = grid.origin
        w = grid.resolution
        return (x0 + c0 * w, y0 + r0 * w, x0 + c1 * w, y0 + r1 * w)


class AceMax:
    """Follows :class:`ace_bt.stages.FusionStage`."""

    def __init__(self, params: AceMaxParams, ctx: StageContext) -> None:
        self.params = params
        self.out: OccupancyGrid | None = None
        self._b = _Watch()
        self._t = _Watch()
        self._had_gt = False

    def update(self, gb: OccupancyGrid, gt: OccupancyGrid | None, stamp: float) -> FusedGrid:
        """Fuse where g^b or g^t changed since the last call."""
        shift = (0, 0)
        full = False
        out = self.out
        if out is None or out.resolution != gb.resolution:
            full = True
        elif out.origin != gb.origin or out.shape != gb.shape:
            full = True
            shift = (
                round((out.origin[1] - gb.origin[1]) / gb.resolution),
                round((out.origin[0] - gb.origin[0]) / gb.resolution),
            )
        if full:
            out = OccupancyGrid(gb.origin, gb.resolution, np.empty(gb.shape, np.float32))
            self.out = out
        box_b = self._b.changed_box(gb)
        window = None if box_b is None else box_to_window(out, box_b)
        if gt is not None:
            box_t = self._t.changed_box(gt)
            if box_t is not None:
                window = union(window, box_to_window(out, box_t))
        elif self._had_gt:
            full = True
        self._had_gt = gt is not None
        if full:
            window = (0, out.shape[0], 0, out.shape[1])
        if window is not None:
            fuse_window(out, gb, gt, window, self.params.p_occ)
        out.stamp = stamp
        return FusedGrid(stamp, out, window, shift)


@hookimpl
def ace_fusion_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="ace_max",
            stage="fusion",
            factory=AceMax,
            params=AceMaxParams,
            summary="ACE eq. 6: max(p^b, p^t_max) where p^t_max >= p_occ; any resolutions; "
            "updated only where g^b or g^t changed",
        )
    ]
