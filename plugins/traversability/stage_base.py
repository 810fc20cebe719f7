"""What the three traversability plugins share: frames, the counting grid, the output.

What it is: :class:`PointClassifierStage`, which turns each LMS400 cloud into map-frame
points with the pose estimate, asks a ``classify(points) -> bool array`` function for their
classes, counts them into g^t (the plugin's :class:`.counting_grid.CountingGrid`; its rays then
clear the tall evidence they pass through when the grid carves; a plugin may name points
beside an impassable edge, whose cells it counts blocked whatever their class) and returns the
:class:`ace_bt.messages.TraversabilityEstimate`.
g^t is one :class:`.counting_grid.TrackedGrid` updated in place (the same object every call;
consumers must not modify it; it reports where it changed, for fusion). What it is not: a
classification rule (each plugin brings its own).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from ace_bt_plugins.traversability.counting_grid import CountingGrid, cloud_to_map, sensor_in_map

from ace_bt.geometry import Pose2D
from ace_bt.messages import PointCloud, TraversabilityEstimate

Classifier = Callable[[np.ndarray], np.ndarray]
Edges = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


class PointClassifierStage:
    """Follows :class:`ace_bt.stages.TraversabilityStage` for a given point classifier.

    Args:
        classify: (N, 3) map-frame points (NaN rows possible) -> (N,) bool traversable.
        counts: g^t's counter (its resolution, evidence bound and carving).
        edges: optional (points, classes) -> ((N,) bool, (M, 2) xy): points beside an
            impassable edge (the lip of a step: the ground there is ground, the step beside
            it is not), of this cloud and (xy) of earlier ones (a step between two scans
            whose upper side the previous scan saw); g^t counts every point of their
            cells as blocked, whatever its class (for earlier ones, every hit counted there
            so far: :meth:`.CountingGrid.mark_edges`) ...
        edge_weight: ... and each edge point as this many further blocked hits (a scan
            line that crosses the edge's cell beside its lip counts its ground there).
    """

    def __init__(
        self,
        classify: Classifier,
        counts: CountingGrid,
        edges: Edges | None = None,
        edge_weight: float = 0.0,
    ) -> None:
        self._classify = classify
        self.counts = counts
        self._edges = edges
        self._edge_weight = round(edge_weight)

    def update(self, cloud: PointCloud, pose: Pose2D) -> TraversabilityEstimate:
        """Classify one cloud with the pose estimate and count it into g^t."""
        points = cloud_to_map(cloud, pose)
        trav = np.asarray(self._classify(points), dtype=bool)
        trav &= ~np.isnan(points).any(axis=1)
        here = np.array([pose.x, pose.y])
        self.counts.cover(here, here)
        counted = trav
        edges, earlier = None, np.zeros((0, 2))
        if self._edges is not None:
            edges, earlier = self._edges(points, trav)
            counted = trav & ~self.counts.in_cells_of(points[:, :2], edges)
        self.counts.add(points[:, :2], counted, cloud.stamp, z=points[:, 2], edge=edges)
        if edges is not None and self._edge_weight > 0 and edges.any():
            extra = np.repeat(points[edges, :2], self._edge_weight, axis=0)
            self.counts.add(extra, np.zeros(len(extra), dtype=bool), cloud.stamp)
        if len(earlier):
            self.counts.mark_edges(earlier, self._edge_weight, cloud.stamp)
        self.counts.carve(sensor_in_map(cloud, pose), points, trav, cloud.stamp)
        assert self.counts.grid is not None
        return TraversabilityEstimate(cloud.stamp, points, trav, self.counts.grid)
