"""Roadmap plugin ``extended_voronoi`` (the default): the extended Generalized Voronoi Graph of
the fused grid (ALGORITHMS §4 step 2), updated incrementally.

What it is: the thin stage layer over :class:`~.evg.ExtendedVoronoiGraph`. The first call
builds the graph from scratch (as does a change of resolution); when the grid grew, the
caches are padded and the graph moved to the new indices (exact: the new cells are unknown);
then each call compares the thresholded grid with the one it last saw and recomputes only
windows around the changed cells (exact: equal to a rebuild). The comparison, not
``FusedGrid.changed``, decides what to recompute, because the runner may call this stage less
often than the fusion stage runs (``period_s``) and ``changed`` only covers the last fusion
step; an unchanged grid returns the cached roadmap.

What it is not: a planner. Graph semantics (ridges, the extension along obstacles, frontier
ends, clearance) are documented in :mod:`~.gvd`; pruning and thinning in :mod:`~.skeleton`;
why a skeleton chain becomes several roadmap edges (each edge's straight chord between its
nodes stays within ``chord_tolerance_m`` of the chain, over observed cells, with about the
robot radius of clearance) in :mod:`~.skeleton_graph`.
"""

from __future__ import annotations

from ace_bt import StagePlugin, hookimpl
from ace_bt.messages import FusedGrid, Roadmap
from ace_bt.stages import StageContext

from .evg import ExtendedVoronoiGraph
from .gvd import ExtendedVoronoiParams

__all__ = ["ExtendedVoronoi", "ExtendedVoronoiParams"]


class ExtendedVoronoi:
    """Follows :class:`ace_bt.stages.RoadmapStage`."""

    def __init__(self, params: ExtendedVoronoiParams, ctx: StageContext) -> None:
        self.params = params
        self.period_s = params.period_s
        self.evg = ExtendedVoronoiGraph(params)

    def update(self, fused: FusedGrid) -> Roadmap:
        """The roadmap of ``fused.grid`` (built or updated)."""
        grid = fused.grid
        occupied = grid.occupied(self.params.p_occ)
        same = self.evg.matches(grid.shape, grid.origin, grid.resolution)
        if same or (
            self.evg.resolution == grid.resolution and self.evg.regrid(grid.shape, grid.origin)
        ):
            self.evg.update(occupied, grid.observed)
        else:
            self.evg.build(occupied, grid.observed, grid.origin, grid.resolution)
        assert self.evg.graph is not None
        return self.evg.graph.roadmap(fused.stamp)


@hookimpl
def ace_roadmap_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="extended_voronoi",
            stage="roadmap",
            factory=ExtendedVoronoi,
            params=ExtendedVoronoiParams,
            summary="extended GVD of the fused grid (EDT ridges + obstacle offset lines), "
            "pruned, ending at frontiers; incremental by windows",
        )
    ]
