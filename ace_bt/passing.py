"""Passing a person who stands in the robot's way: the room beside them, and the gap to keep.

What it is: :func:`side_room`, the free width either side of a person across the robot's way,
measured from obstacle points (any frame: laser points, occupied cell centres),
:func:`person_gap`, the edge-to-edge gap to keep from them — the comfortable gap where the
roomier side leaves space for the robot and for it, else what that side leaves, down to a
contact-free minimum — and :func:`passable`, whether even that minimum fits. People pass each
other on a 3 m sidewalk every day: closer, and slower, than on a square. The runner's
navigator sizes the discs it stamps for standing people with it, and dynamic_window its person
margin; the navigator does not plan past a person where it is not passable (they may step
aside when asked). What it is not: a planner, nor the decision to say "excuse me"
(:mod:`ace_bt.behaviours.passing`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PassParams:
    """How close the robot passes a standing person (edge-to-edge gaps, metres)."""

    robot_radius: float = 0.4
    person_radius: float = 0.25
    comfort_gap: float = 0.5
    """The gap kept where there is room for it."""
    min_gap: float = 0.15
    """Never closer: the tracked centre is good to a few centimetres, and the robot brakes."""
    side_margin: float = 0.25
    """The robot's edge keeps this from obstacle points on the side it passes ..."""
    squeeze_margin: float = 0.1
    """... or, where that leaves less than ``min_gap``, at least this (:func:`passable`)."""
    band: float = 0.65
    """Obstacle points count when this near the person's line across the way, along it (the
    robot's and the person's radius: what lies beside the robot at its closest)."""
    inner: float = 0.45
    """Points this near the person's centre are their own legs (m)."""
    probe: float = 3.0
    """Room beyond this counts as this (m)."""


def side_room(
    points: np.ndarray, person: np.ndarray, toward: np.ndarray, params: PassParams
) -> tuple[float, float]:
    """(left, right) distances from the person's centre to the nearest obstacle point on the
    left and on the right of ``toward`` (the robot's direction of travel past them), among
    points within ``band`` of the line across; ``probe`` where there is none. Distances, not
    offsets across: a facade's nearest point is as far as the facade whichever way ``toward``
    is tilted against it (a robot coming at the person from the side of the sidewalk).
    ``points`` (N, 2) and ``person`` (2,) in one frame."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    norm = float(np.hypot(*toward))
    if pts.shape[0] == 0 or norm < 1e-9:
        return params.probe, params.probe
    u = np.asarray(toward, dtype=float) / norm
    d = pts - np.asarray(person, dtype=float)[None, :]
    along = d @ u
    across = d[:, 1] * u[0] - d[:, 0] * u[1]  # > 0: left of the way
    dist = np.hypot(along, across)
    keep = (np.abs(along) <= params.band) & (dist > params.inner)
    left = dist[keep & (across > 0.0)]
    right = dist[keep & (across < 0.0)]
    return (
        min(params.probe, float(left.min())) if left.size else params.probe,
        min(params.probe, float(right.min())) if right.size else params.probe,
    )


def spare_room(
    points: np.ndarray,
    person: np.ndarray,
    toward: np.ndarray,
    params: PassParams,
    side_margin: float | None = None,
) -> float:
    """What the roomier side (:func:`side_room`) leaves between the person and the robot
    passing there with ``side_margin`` (default ``params.side_margin``) on its other side
    (m; negative: it does not fit)."""
    room = max(side_room(points, person, toward, params))
    margin = params.side_margin if side_margin is None else side_margin
    return room - params.person_radius - 2.0 * params.robot_radius - margin


def person_gap(
    points: np.ndarray, person: np.ndarray, toward: np.ndarray, params: PassParams
) -> float:
    """The edge-to-edge gap to keep from a standing person: ``comfort_gap`` where the roomier
    side has space for the robot, ``side_margin`` and that gap; else what it leaves
    (:func:`spare_room`), never below ``min_gap``. Where even ``min_gap`` does not fit
    (:func:`passable` is False) the robot cannot pass them without touching something:
    keeping ``min_gap`` then only makes it wait beside them."""
    gap = min(params.comfort_gap, spare_room(points, person, toward, params))
    return max(params.min_gap, gap) if math.isfinite(gap) else params.comfort_gap


def passable(
    points: np.ndarray, person: np.ndarray, toward: np.ndarray, params: PassParams
) -> bool:
    """True when the robot fits past the person with ``min_gap`` and ``squeeze_margin``."""
    return spare_room(points, person, toward, params, params.squeeze_margin) >= params.min_gap
