"""Roadmap plugin ``lvd``: Castejón's local Voronoi diagram with its incremental global model
(ALGORITHMS §7).

What it is: the stage layer over :mod:`~.lvd_core`. Each call where the grid changed in the
local window builds one local diagram there and merges its edge and node points into the
centre-of-mass model; the roadmap is that model. What it is not: a maximum-clearance graph
with exact geometry (that is ``extended_voronoi``): nodes are centres of mass, edges straight
segments between them.

Choices where the paper is open, or differs from our setting:

- **Local window**: the roadmap stage gets no pose, so the local model is the square of side
  ``window_m`` centred on the middle of the fused grid's newest changed window (where the
  sensors are looking, i.e. around the robot); before any change, on the observed cells'
  bounding box. It is snapped to multiples of the pooling factor so that coarse cells keep
  their place from one call to the next. The window is rebuilt only when its obstacle or
  observed cells differ from the last build.
- **Global coordinates**: the paper maps LVD points to global ones with GPS; here the fused
  grid already is in the map frame (the SLAM estimate), so LVD points are placed with the
  grid's origin.
- **Connecting the centres of mass**: two centres are joined by an edge when, in some local
  diagram, an edge or node cell of one is 8-adjacent to an edge or node cell of the other
  (the diagram's own connectivity, carried over to the merged model). An edge's clearance is
  the smaller of its two centres' mean clearances; a centre is a junction when at least
  ``node_fraction`` of its points were Voronoi nodes. Centres without edges are left out.
- **Edges in free space**: a centre of mass is a mean, and the straight segment between two
  linked centres can cut a corner or run over an obstacle seen since (on a noisy fused grid it
  does). The roadmap keeps a link only where every cell its segment crosses is free in the
  grid of the call (observed, below ``p_occ``); the model keeps all its links, so a link
  returns when its segment is free again.
"""

from __future__ import annotations

import numpy as np

from ace_bt import StagePlugin, hookimpl
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import FusedGrid, Roadmap
from ace_bt.stages import StageContext

from .lvd_core import CentreOfMassModel, LocalLvd, LvdParams, label_lvd, pool

__all__ = ["Lvd", "LvdParams"]


class Lvd:
    """Follows :class:`ace_bt.stages.RoadmapStage`."""

    def __init__(self, params: LvdParams, ctx: StageContext) -> None:
        self.params = params
        self.period_s = params.period_s
        self.model: CentreOfMassModel | None = None
        self.centre: tuple[float, float] | None = None
        self.last: LocalLvd | None = None
        self._last_key: tuple | None = None
        self._roadmap: Roadmap | None = None
        self._free: np.ndarray | None = None
        self._geometry: tuple[tuple[float, float], float] = ((0.0, 0.0), 1.0)

    def update(self, fused: FusedGrid) -> Roadmap:
        """Build a local diagram where the grid changed, merge it, return the model."""
        grid = fused.grid
        if fused.changed is not None:
            r0, r1, c0, c1 = fused.changed
            self.centre = tuple(grid.cell_to_world(np.array([(r0 + r1) / 2, (c0 + c1) / 2])))
        elif self.centre is None:
            self.centre = _observed_centre(grid)
        if self.centre is not None:
            self._local(grid)
        self._free = grid.observed & ~grid.occupied(self.params.p_occ)
        self._geometry = (grid.origin, grid.resolution)
        self._roadmap = None  # the grid changed (the runner calls only then): check again
        return self.roadmap(fused.stamp)

    def _local(self, grid: OccupancyGrid) -> None:
        res = grid.resolution
        factor = max(1, round(self.params.cell_m / res))
        half = self.params.window_m / 2.0
        cx, cy = self.centre
        (r0, c0), (r1, c1) = grid.world_to_cell(
            np.array([[cx - half, cy - half], [cx + half, cy + half]])
        )
        ny, nx = grid.shape
        r0, c0 = max(0, r0 // factor * factor), max(0, c0 // factor * factor)
        r1, c1 = min(ny, r1 + 1), min(nx, c1 + 1)
        if r1 <= r0 or c1 <= c0:
            return
        occ = grid.occupied(self.params.p_occ)[r0:r1, c0:c1]
        obs = grid.observed[r0:r1, c0:c1]
        key = (r0, r1, c0, c1, grid.origin, res)
        last = self._last_key
        if last is not None and last[0] == key and _same(last[1], occ) and _same(last[2], obs):
            return
        self._last_key = (key, occ.copy(), obs.copy())
        origin = (grid.origin[0] + c0 * res, grid.origin[1] + r0 * res)
        if self.model is None:
            self.model = CentreOfMassModel(self.params.r_max(factor * res))
        self.last = label_lvd(
            pool(occ, factor), pool(obs, factor), factor * res, self.params, origin
        )
        self.model.add(self.last)
        self._roadmap = None

    def roadmap(self, stamp: float) -> Roadmap:
        """The centre-of-mass model as a roadmap."""
        if self._roadmap is None:
            model = self.model or CentreOfMassModel(self.params.r_max_m)
            origin, res = self._geometry
            self._roadmap = model_roadmap(
                model, self.params.node_fraction, free=self._free, origin=origin, resolution=res
            )
        r = self._roadmap
        return Roadmap(stamp, r.nodes, r.edges, r.clearance, r.polylines, r.junction)


def model_roadmap(
    model: CentreOfMassModel,
    node_fraction: float,
    stamp: float = 0.0,
    *,
    free: np.ndarray | None = None,
    origin: tuple[float, float] = (0.0, 0.0),
    resolution: float = 1.0,
) -> Roadmap:
    """The centres of mass joined by their links (see the module docstring).

    Args:
        model: the centre-of-mass model.
        node_fraction: the junction threshold.
        stamp: the roadmap's stamp.
        free: if given, the free cells of a grid (with its ``origin`` and ``resolution``):
            links whose segment crosses a cell that is not free (or lies outside) are left out.
    """
    pairs = sorted(model.links)
    if free is not None and pairs:
        c = model.centres
        pairs = [p for p in pairs if segment_free(free, c[p[0]], c[p[1]], origin, resolution)]
    used = sorted({n for p in pairs for n in p})
    index = {n: i for i, n in enumerate(used)}
    centres = model.centres[used] if used else np.zeros((0, 2))
    count = model.count[used]
    mean_clear = model.clear_sum[used] / np.maximum(count, 1)
    edges = np.array([(index[a], index[b]) for a, b in pairs], dtype=np.int64).reshape(-1, 2)
    return Roadmap(
        stamp=stamp,
        nodes=centres,
        edges=edges,
        clearance=np.minimum(mean_clear[edges[:, 0]], mean_clear[edges[:, 1]]),
        polylines=tuple(centres[[a, b]] for a, b in edges),
        junction=model.nodes[used] >= node_fraction * np.maximum(count, 1),
    )


def segment_free(
    free: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    origin: tuple[float, float],
    resolution: float,
) -> bool:
    """Whether every cell whose interior the segment a -> b (map frame) crosses is free.

    The segment is split where it crosses the grid lines; the midpoint of each piece lies
    inside one crossed cell, and every crossed cell holds such a piece.
    """
    ua = (np.asarray(a, float) - origin) / resolution
    ub = (np.asarray(b, float) - origin) / resolution
    ts = [np.array([0.0, 1.0])]
    for k in range(2):
        lo, hi = sorted((ua[k], ub[k]))
        lines = np.arange(np.floor(lo) + 1, np.ceil(hi))
        if lines.size:
            ts.append((lines - ua[k]) / (ub[k] - ua[k]))
    t = np.unique(np.concatenate(ts))
    mid = (t[:-1] + t[1:]) / 2 if len(t) > 1 else t
    pts = ua + mid[:, None] * (ub - ua)
    col = np.floor(pts[:, 0]).astype(np.int64)
    row = np.floor(pts[:, 1]).astype(np.int64)
    if (row < 0).any() or (col < 0).any() or (row >= free.shape[0]).any():
        return False
    if (col >= free.shape[1]).any():
        return False
    return bool(free[row, col].all())


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b))


def _observed_centre(grid: OccupancyGrid) -> tuple[float, float] | None:
    rows, cols = np.nonzero(grid.observed)
    if rows.size == 0:
        return None
    rc = np.array([(rows.min() + rows.max()) / 2, (cols.min() + cols.max()) / 2])
    x, y = grid.cell_to_world(rc)
    return (float(x), float(y))


@hookimpl
def ace_roadmap_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="lvd",
            stage="roadmap",
            factory=Lvd,
            params=LvdParams,
            summary="Castejon's local Voronoi diagram (generator clusters, 2E labelling) "
            "merged into a centre-of-mass global model",
        )
    ]
