"""What the mission remembers between ticks, and the events its behaviours log.

What it is: :class:`MissionMemory` (on ``/mission/state``): the people already asked (by
track id, so that "another person" is a different pedestrian), the leader of a crossing and
where the crossing started, the goal place as recognised (map frame, averaged over
recognitions), and the matcher of intersection detections; :class:`MissionEvents` (on
``/mission/events``), a queue of event dicts the runner drains into events.jsonl after every
tick (the route graph's ``route`` events go there through its sink, the behaviours' own
``mission`` events beside them). What it is not: the route graph
(:mod:`ace_bt.mission.route_graph`) or the behaviours that use them
(:mod:`ace_bt.behaviours.mission`, :mod:`ace_bt.behaviours.dialogue`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ace_bt.mission.matching import IntersectionMatcher


class MissionEvents:
    """A queue of events (dicts with ``t`` and ``type``); callable, so it can be a route
    graph's sink."""

    def __init__(self) -> None:
        self._queue: list[dict[str, Any]] = []

    def __call__(self, event: dict[str, Any]) -> None:
        self._queue.append(dict(event))

    def emit(self, t: float, type_: str, **fields: Any) -> None:
        """Queue one event of ``type_`` at simulated time ``t``."""
        self._queue.append({"t": float(t), "type": type_, **fields})

    def drain(self) -> list[dict[str, Any]]:
        """Every queued event, oldest first; the queue is empty afterwards."""
        out, self._queue = self._queue, []
        return out

    def __len__(self) -> int:
        return len(self._queue)


@dataclass
class PlaceEstimate:
    """The goal place as recognised: the running mean of its map-frame positions."""

    x: float = 0.0
    y: float = 0.0
    count: int = 0
    stamp: float = -math.inf

    def add(self, xy: tuple[float, float], stamp: float) -> None:
        """One more recognition (map frame)."""
        self.count += 1
        w = 1.0 / self.count
        self.x += w * (xy[0] - self.x)
        self.y += w * (xy[1] - self.y)
        self.stamp = stamp

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x, self.y)


@dataclass
class MissionMemory:
    """The mission's state between ticks (see the module docstring)."""

    matcher: IntersectionMatcher
    events: MissionEvents | None = None
    """Where the behaviours' ``mission`` events go (the route graph's sink too)."""
    asked: set[int] = field(default_factory=set)
    """Track ids of the people already addressed (never approached again)."""
    asked_at: list[tuple[float, float]] = field(default_factory=list)
    """Where they stood when asked (a person standing there again under a new track id is
    the same person)."""
    told: set[int] = field(default_factory=set)
    """Track ids of the people who told the way: still asked to lead across, once, when the
    robot reached the street they sent it over (they stand near; SPEC: one lead each)."""
    lead_asked: set[int] = field(default_factory=set)
    """Track ids of the people already asked to lead across."""
    leader: int | None = None
    """Track id of the person who agreed to lead the robot across, while they do."""
    cross_from: tuple[float, float] | None = None
    """Where the robot stood (map frame) when the crossing began: the sidewalk to go back to."""
    cross_bearing: float | None = None
    """The direction across (map frame) the leader agreed to take."""
    place: PlaceEstimate | None = None
    """The goal place, once recognised."""
    last_detection: Any = None
    """The newest intersection detection taken (its stamp tells a new one apart)."""
    last_place_stamp: float = -math.inf
