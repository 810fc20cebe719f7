"""Person tracking by gated nearest-neighbour association (the default ``tracking`` plugin).

What it is: one constant-velocity Kalman filter per person in the map frame (state x, y, vx,
vy; white-acceleration process noise); each image's anonymous robot-frame detections are
moved into the map frame with the pose estimate and assigned to the predicted tracks by a
globally optimal assignment (Hungarian, ``scipy.optimize.linear_sum_assignment``) on squared
Mahalanobis distances inside a chi-square gate. A track is born tentative and reported once it
has ``confirm_hits`` hits; it dies when it has not been seen for ``timeout_s`` of time *in
which it should have been seen* (predicted inside the camera's field of view and range), or
after ``coast_s`` without a hit wherever it is. Ids are never reused.

What it is not: a people detector, or a multi-hypothesis tracker (one assignment per image,
no track splitting); it does not model occlusion beyond the field of view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ace_bt import StagePlugin, hookimpl
from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.messages import PersonDetections, Track
from ace_bt.stages import StageContext

_FAR = 1e9


@dataclass(frozen=True)
class NearestNeighbourParams:
    """Parameters of :class:`NearestNeighbour`."""

    meas_sigma: float = 0.15  # detection noise incl. pose error (m)
    accel_sigma: float = 1.0  # white-acceleration process noise (m/s²)
    init_speed_sigma: float = 1.0  # velocity uncertainty of a new track (m/s)
    gate: float = 9.21  # chi-square gate on the squared Mahalanobis distance (2 dof, 99%)
    gate_radius: float = 1.5  # and never farther than this from the prediction (m)
    confirm_hits: int = 3  # hits before a track is reported
    tentative_misses: int = 2  # a tentative track dies after this many in-view misses
    tentative_s: float = 1.0  # ... or after this long without a hit anywhere (s)
    timeout_s: float = 1.5  # a confirmed track dies after this long unseen while in view (s)
    coast_s: float = 8.0  # any track dies after this long without a hit (s)
    max_range: float = 15.0  # the detector's range (m)
    fov_margin: float = 0.1  # a prediction this close to the FOV edge counts as outside (rad)


@dataclass
class _Filter:
    """One track's Kalman state and bookkeeping."""

    x: np.ndarray  # (4,)
    P: np.ndarray  # (4, 4)
    stamp: float
    last_seen: float
    hits: int = 1
    misses: int = 0
    unseen_in_view: float = 0.0
    id: int | None = None  # set at confirmation


class NearestNeighbour:
    """Follows :class:`ace_bt.stages.TrackingStage`."""

    def __init__(self, params: NearestNeighbourParams, ctx: StageContext) -> None:
        self.params = params
        self._tracks: list[_Filter] = []
        self._next_id = 1
        self._last_detection_stamp: float | None = None

    # -- the stage ----------------------------------------------------------------------
    def update(
        self, detections: PersonDetections | None, pose: Pose2D, stamp: float
    ) -> tuple[Track, ...]:
        """Predict every track to ``stamp``; with detections, associate, update, give birth
        and bury; return the confirmed tracks (map frame)."""
        t_meas = stamp if detections is None else detections.stamp
        for f in self._tracks:
            self._predict(f, t_meas)
        if detections is not None:
            self._integrate(detections, pose, t_meas)
        p = self.params
        self._tracks = [
            f
            for f in self._tracks
            if t_meas - f.last_seen <= (p.coast_s if f.id is not None else p.tentative_s)
        ]
        return tuple(
            Track(f.id, *map(float, f.x), f.last_seen) for f in self._tracks if f.id is not None
        )

    # -- Kalman filter ------------------------------------------------------------------
    def _predict(self, f: _Filter, stamp: float) -> None:
        dt = stamp - f.stamp
        if dt <= 0.0:
            return
        F = np.eye(4)
        F[0, 2] = F[1, 3] = dt
        q = self.params.accel_sigma**2
        g = np.array([0.5 * dt * dt, dt])
        Q1 = q * np.outer(g, g)  # per axis: [[dt⁴/4, dt³/2], [dt³/2, dt²]]
        Q = np.zeros((4, 4))
        Q[np.ix_([0, 2], [0, 2])] = Q1
        Q[np.ix_([1, 3], [1, 3])] = Q1
        f.x = F @ f.x
        f.P = F @ f.P @ F.T + Q
        f.stamp = stamp

    def _correct(self, f: _Filter, z: np.ndarray) -> None:
        R = self.params.meas_sigma**2 * np.eye(2)
        S = f.P[:2, :2] + R
        K = f.P[:, :2] @ np.linalg.inv(S)
        f.x = f.x + K @ (z - f.x[:2])
        f.P = (np.eye(4) - K[:, :2] @ np.eye(2, 4)) @ f.P
        f.P = 0.5 * (f.P + f.P.T)

    # -- one image ----------------------------------------------------------------------
    def _integrate(self, det: PersonDetections, pose: Pose2D, stamp: float) -> None:
        z = pose.transform_points(np.asarray(det.positions, dtype=float).reshape(-1, 2))
        pairs = self.associate(z)
        hit_tracks = {i for i, _ in pairs}
        used = {j for _, j in pairs}
        dt_img = 0.0
        if self._last_detection_stamp is not None:
            dt_img = max(0.0, stamp - self._last_detection_stamp)
        self._last_detection_stamp = stamp
        for i, j in pairs:
            f = self._tracks[i]
            self._correct(f, z[j])
            f.hits += 1
            f.misses = 0
            f.unseen_in_view = 0.0
            f.last_seen = stamp
            if f.id is None and f.hits >= self.params.confirm_hits:
                f.id = self._next_id
                self._next_id += 1
        keep = []
        for i, f in enumerate(self._tracks):
            if i not in hit_tracks and self.in_view(f.x[:2], pose, det):
                f.misses += 1
                f.unseen_in_view += dt_img
                if f.id is None and f.misses >= self.params.tentative_misses:
                    continue
                if f.id is not None and f.unseen_in_view > self.params.timeout_s:
                    continue
            keep.append(f)
        self._tracks = keep
        for j in range(len(z)):
            if j not in used:
                self._tracks.append(self._birth(z[j], stamp))

    def associate(self, z: np.ndarray) -> list[tuple[int, int]]:
        """Optimal assignment of map-frame detections ``z`` (M, 2) to the current tracks
        inside the gate; returns (track index, detection index) pairs."""
        if not self._tracks or len(z) == 0:
            return []
        p = self.params
        cost = np.full((len(self._tracks), len(z)), _FAR)
        R = p.meas_sigma**2 * np.eye(2)
        for i, f in enumerate(self._tracks):
            d = z - f.x[:2]
            S_inv = np.linalg.inv(f.P[:2, :2] + R)
            m2 = np.einsum("ij,jk,ik->i", d, S_inv, d)
            ok = (m2 <= p.gate) & (np.hypot(d[:, 0], d[:, 1]) <= p.gate_radius)
            # confirmed tracks win ties against tentative ones
            cost[i, ok] = m2[ok] + (0.0 if f.id is not None else 1e-3)
        rows, cols = linear_sum_assignment(cost)
        return [(int(i), int(j)) for i, j in zip(rows, cols, strict=True) if cost[i, j] < _FAR]

    def in_view(self, xy: np.ndarray, pose: Pose2D, det: PersonDetections) -> bool:
        """Whether a map-frame point lies inside the camera's field of view and range."""
        local = pose.inverse_transform_points(np.asarray(xy, dtype=float).reshape(1, 2))[0]
        bearing = float(wrap_angle(math.atan2(local[1], local[0]) - det.head_pan))
        half = 0.5 * det.fov - self.params.fov_margin
        return abs(bearing) <= half and math.hypot(*local) <= self.params.max_range

    def _birth(self, z: np.ndarray, stamp: float) -> _Filter:
        p = self.params
        P = np.diag([p.meas_sigma**2] * 2 + [p.init_speed_sigma**2] * 2)
        return _Filter(np.array([z[0], z[1], 0.0, 0.0]), P, stamp, stamp)


@hookimpl
def ace_tracking_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="nearest_neighbour",
            stage="tracking",
            factory=NearestNeighbour,
            params=NearestNeighbourParams,
            summary="constant-velocity Kalman per person, gated Hungarian association",
        )
    ]
