"""What the mission remembers between ticks, and the events its behaviours log.

What it is: :class:`MissionMemory` (on ``/mission/state``): the people already asked (by
track id, so that "another person" is a different pedestrian; by where they stood; and, for
one who walks on and is tracked again under a new id, by where their motion takes them:
:func:`same_person`), the leader of a crossing and where the crossing started, the goal
place as recognised (map frame, averaged over recognitions), the edges whose intersection
follow_sidewalk went back to look for again, the trail it drove, and the matcher of
intersection detections; :class:`MissionEvents` (on ``/mission/events``), a queue of event
dicts the runner drains into events.jsonl after every tick (the route graph's ``route``
events go there through its sink, the behaviours' own ``mission`` events beside them). What
it is not: the route graph (:mod:`ace_bt.mission.route_graph`) or the behaviours that use
them (:mod:`ace_bt.behaviours.mission`, :mod:`ace_bt.behaviours.dialogue`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ace_bt.messages import Track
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


@dataclass(frozen=True)
class Sighting:
    """Where an addressed person was last detected (map frame), and how they moved then: their
    track's state at its newest detection (``Track.last_seen``)."""

    x: float
    y: float
    vx: float
    vy: float
    stamp: float

    @classmethod
    def of(cls, track: Track) -> Sighting:
        return cls(track.x, track.y, track.vx, track.vy, track.last_seen)


@dataclass(frozen=True)
class SamePersonGate:
    """How far from where their motion predicts a new track may appear and still be taken for
    a person lost from sight (:func:`same_person` says why these values)."""

    radius: float = 0.5
    """At the moment they were lost (m)."""
    growth: float = 0.5
    """... growing by this much per second since (m/s)."""
    max_radius: float = 3.0
    """... up to this (m)."""
    expiry_s: float = 20.0
    """A person lost longer ago than this (s) is not looked for any more."""


SAME_PERSON_GATE = SamePersonGate()
"""The gate :class:`MissionMemory` uses."""


def same_person(
    seen: Sighting, track: Track, born: float, now: float, gate: SamePersonGate = SAME_PERSON_GATE
) -> bool:
    """Whether ``track`` (first reported at ``born``) is the person last detected as ``seen``,
    tracked again under a new id: it appeared after their own track's last detection (two
    tracks seen at once are two people), within ``expiry_s``, and at ``now`` it lies within
    ``min(radius + growth·dt, max_radius)`` of the way they were walking, ``dt = now -
    seen.stamp`` after: of the stretch from where they were last detected to where their
    velocity would have taken them by now (people slow down and stop on the way, at the end
    of their walk or to wait for someone; they seldom turn back).

    The gate's values (:data:`SAME_PERSON_GATE`) come from the tracking stage and from how
    people move in the simulator (the errors quoted were measured with the default tracker on
    a straight walk seen at 10 Hz):

    - ``radius`` 0.5 m: both positions are filtered detections, with 0.1 m of noise
      (``VisionParams.person_sigma``) plus the pose estimate's error; the tracker assumes
      0.15 m for the two (``NearestNeighbourParams.meas_sigma``). At 0.1 m a walker's
      filtered position is off by 0.12 m and a track three hits old (a new one) by 0.19 m
      (95th percentiles): at 0.15 m that is 0.45 m for the two together. It stays below the
      0.8 m two people's centres come to (``CrowdParams``: 0.25 m radius, 0.3 m gap).
    - ``growth`` 0.5 m/s: the end of the stretch drifts from where they are by the track's
      velocity error: 0.19 m/s at 0.1 m (95th percentile) for a walker tracked 2 s or more,
      0.26 m/s one second after they set off from standing; about 0.3 m/s at 0.15 m. The
      rest leaves room for a 50° swerve round someone (as the simulated people do). It stays
      under walking speeds (0.8-1.3 m/s in generated cities, 1.2 by default, 1.3 walking
      away): the gate grows more slowly than a walker walks on.
    - ``max_radius`` 3 m: about a sidewalk's width (2.5-4 m in generated cities), reached
      5 s after; a wider gate would take in everyone on that stretch of sidewalk.
    - ``expiry_s`` 20 s: an unseen track coasts 8 s before the tracker drops it
      (``NearestNeighbourParams.coast_s``), so a person who left the camera's view gets a new
      id only after that; 20 s leaves 12 s to see them again. By then the stretch is 16-26 m
      long and the velocity error alone has moved its end 4-6 m, more than the gate.

    What it cannot tell: someone last detected standing (a walker waiting for the robot in
    their way, say) who set off unseen: their velocity says nothing of where they went.
    """
    dt = now - seen.stamp
    if born <= seen.stamp or dt > gate.expiry_s:
        return False
    radius = min(gate.radius + gate.growth * max(dt, 0.0), gate.max_radius)
    wx, wy = seen.vx * max(dt, 0.0), seen.vy * max(dt, 0.0)  # the way walked, if walked on
    qx, qy = track.x - seen.x, track.y - seen.y
    way = wx * wx + wy * wy
    f = min(max((qx * wx + qy * wy) / way, 0.0), 1.0) if way > 0.0 else 0.0
    return math.hypot(qx - f * wx, qy - f * wy) <= radius


TRAIL_STEP = 0.5
"""Spacing of :attr:`MissionMemory.trail` (m)."""
TRAIL_POINTS = 120
"""Length of :attr:`MissionMemory.trail` (points: 60 m of driving)."""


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
    sightings: dict[int, Sighting] = field(default_factory=dict)
    """Track id → where each addressed person was last detected, kept up to date by
    :meth:`observe` while their track lives (a new track where their motion takes them is
    the same person: :func:`same_person`)."""
    born: dict[int, float] = field(default_factory=dict)
    """Track id → when each track in ``/tracks`` was first reported."""
    gate: SamePersonGate = SAME_PERSON_GATE
    """The gate of :func:`same_person`."""
    told: set[int] = field(default_factory=set)
    """Track ids of the people who told the way: still asked to lead across, once, when the
    robot reached the street they sent it over (they stand near; SPEC: one lead each)."""
    lead_asked: set[int] = field(default_factory=set)
    """Track ids of the people already asked to lead across."""
    leader: int | None = None
    """Track id of the person who agreed to lead the robot across, while they do."""
    crossing: int = 0
    """How many leads were agreed to: a crossing's follower keeps what it saw of the
    crossing while this is unchanged, across pre-emptions."""
    cross_from: tuple[float, float] | None = None
    """Where the robot stood (map frame) when the crossing began: the sidewalk to go back to."""
    cross_to: tuple[float, float] | None = None
    """Where a leader lost from sight was last seen, once they had walked ``min_travel``
    across (map frame): the far sidewalk, the other one the robot may go to."""
    cross_bearing: float | None = None
    """The direction across (map frame) the leader agreed to take."""
    place: PlaceEstimate | None = None
    """The goal place, once recognised."""
    trail: list[tuple[float, float]] = field(default_factory=list)
    """Where the robot drove, a point every :data:`TRAIL_STEP` m, the newest last, at most
    :data:`TRAIL_POINTS` (ground it has driven: the way back is free)."""
    looked_again: dict[tuple[str, str], tuple[float, float] | None] = field(default_factory=dict)
    """Route edges (tail, head) whose sidewalk ended at a street before the head's
    intersection was detected: where follow_sidewalk drives back to for a second look (map
    frame), None once it got there (one second look per edge)."""
    last_detection: Any = None
    """The newest intersection detection taken (its stamp tells a new one apart)."""
    last_place_stamp: float = -math.inf

    def drove(self, x: float, y: float) -> None:
        """The robot's pose estimate now: a new :attr:`trail` point once it is
        :data:`TRAIL_STEP` from the newest."""
        if self.trail and math.hypot(x - self.trail[-1][0], y - self.trail[-1][1]) < TRAIL_STEP:
            return
        self.trail.append((float(x), float(y)))
        del self.trail[:-TRAIL_POINTS]

    def trail_back(self, x: float, y: float, distance: float) -> tuple[float, float] | None:
        """The point of the trail ``distance`` m of driving back from the trail point nearest
        (x, y); None when the trail is shorter."""
        if not self.trail:
            return None
        pts = self.trail
        i = min(range(len(pts)), key=lambda k: math.hypot(pts[k][0] - x, pts[k][1] - y))
        run = 0.0
        for k in range(i, 0, -1):
            run += math.hypot(pts[k][0] - pts[k - 1][0], pts[k][1] - pts[k - 1][1])
            if run >= distance:
                return pts[k - 1]
        return None

    def addressed(self, track_id: int, where: Track | None = None) -> None:
        """The person on ``track_id`` is not asked again: by id, by where they stand
        (``where``, their track now), and by where they walk (:meth:`observe`)."""
        self.asked.add(int(track_id))
        if where is not None:
            self.asked_at.append((where.x, where.y))
            self.sightings[int(track_id)] = Sighting.of(where)

    def observe(self, tracks: tuple[Track, ...], now: float) -> list[tuple[int, int]]:
        """One tick's tracks: first the sightings of addressed people follow their tracks; then
        a track not asked that :func:`same_person` takes for one of them stands for that person
        from now on (asked; told or asked to lead if they were; their sighting moves to it).
        Sightings whose track is gone are dropped after the gate's ``expiry_s``. Returns
        the (new track id, old track id) pairs taken for the same person."""
        self.born = {tr.id: self.born.get(tr.id, now) for tr in tracks}
        expiry = self.gate.expiry_s
        self.sightings = {
            i: s for i, s in self.sightings.items() if i in self.born or now - s.stamp <= expiry
        }
        for tr in tracks:
            seen = self.sightings.get(tr.id)
            if seen is not None and tr.last_seen > seen.stamp:
                self.sightings[tr.id] = Sighting.of(tr)
        same = []
        for tr in tracks:
            if tr.id in self.asked:
                continue
            for old, seen in list(self.sightings.items()):
                if same_person(seen, tr, self.born[tr.id], now, self.gate):
                    self._same(old, tr)
                    same.append((tr.id, old))
                    break
        return same

    def _same(self, old: int, track: Track) -> None:
        for ids in (self.asked, self.told, self.lead_asked):
            if old in ids:
                ids.add(track.id)
        if self.leader == old:  # the leader tracked again: still the one to follow
            self.leader = track.id
        del self.sightings[old]
        self.sightings[track.id] = Sighting.of(track)
