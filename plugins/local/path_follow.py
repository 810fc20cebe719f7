"""Path geometry shared by the local controllers: projection onto a polyline and lookahead.

What it is: plain numpy functions on waypoint arrays (no state, no plugin code). What it is
not: a planner or a controller; it never looks at obstacles.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Lookahead(NamedTuple):
    """Where the robot stands relative to a path, in the frame the waypoints were given in.

    Attributes:
        point: the point ``lookahead`` metres along the path past the projection (or the last
            waypoint).
        along: arc length of the robot's projection on the path.
        remaining: arc length from the projection to the last waypoint.
        cross_track: distance from the robot to its projection on the path.
        goal: the last waypoint.
    """

    point: np.ndarray
    along: float
    remaining: float
    cross_track: float
    goal: np.ndarray


def project(waypoints: np.ndarray, p: np.ndarray) -> tuple[int, float, float]:
    """Project ``p`` onto the polyline.

    Returns:
        (segment index, parameter t in [0, 1] along it, distance from p).
    """
    a = waypoints[:-1]
    d = waypoints[1:] - a
    len2 = np.einsum("ij,ij->i", d, d)
    t = np.einsum("ij,ij->i", p - a, d) / np.where(len2 > 0.0, len2, 1.0)
    t = np.clip(t, 0.0, 1.0)
    foot = a + t[:, None] * d
    dist = np.hypot(foot[:, 0] - p[0], foot[:, 1] - p[1])
    i = int(np.argmin(dist))
    return i, float(t[i]), float(dist[i])


def point_at(waypoints: np.ndarray, cum: np.ndarray, s: float) -> np.ndarray:
    """The point at arc length ``s`` (clamped to the ends) of a polyline with cumulative
    lengths ``cum``."""
    if s >= cum[-1]:
        return waypoints[-1].copy()
    if s <= 0.0:
        return waypoints[0].copy()
    i = int(np.searchsorted(cum, s, side="right")) - 1
    seg = cum[i + 1] - cum[i]
    t = (s - cum[i]) / seg if seg > 0.0 else 0.0
    return waypoints[i] + t * (waypoints[i + 1] - waypoints[i])


def lookahead(waypoints: np.ndarray, p: np.ndarray, distance: float) -> Lookahead:
    """Project ``p`` (same frame as the waypoints) onto the path and look ``distance`` ahead.

    Args:
        waypoints: (N, 2), N >= 1; start first.
        p: (2,) the robot's position.
        distance: lookahead along the path, metres.
    """
    wp = np.asarray(waypoints, dtype=float)
    goal = wp[-1].copy()
    if len(wp) == 1:
        d = float(np.hypot(*(goal - p)))
        return Lookahead(goal, 0.0, d, d, goal)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(wp, axis=0).T))])
    i, t, dist = project(wp, p)
    along = float(cum[i] + t * (cum[i + 1] - cum[i]))
    return Lookahead(point_at(wp, cum, along + distance), along, float(cum[-1] - along), dist, goal)


def resample(waypoints: np.ndarray, start: float, length: float, step: float) -> np.ndarray:
    """Points every ``step`` metres along the path from arc length ``start`` for ``length``
    metres (clamped to the path's ends); (K, 2)."""
    wp = np.asarray(waypoints, dtype=float)
    if len(wp) == 1:
        return wp.copy()
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(wp, axis=0).T))])
    s = np.clip(start + np.arange(0.0, length + 1e-9, step), 0.0, cum[-1])
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(wp) - 2)
    seg = cum[i + 1] - cum[i]
    t = np.where(seg > 0.0, (s - cum[i]) / np.where(seg > 0.0, seg, 1.0), 0.0)
    return wp[i] + t[:, None] * (wp[i + 1] - wp[i])
