"""The world's data types: what a world file and a dialogue script describe, after validation.

What it is: immutable value types (areas, prisms, pedestrians, dialogue answers) and
:class:`WorldSpec`, whose world-knowledge fields are guarded by the information wall
(:mod:`ace_bt.sim.wall`). Coordinates are metres in the world frame; angles are radians here
(the YAML files use degrees). What it is not: the parser (:mod:`ace_bt.sim.parse`) or the
simulation (:mod:`ace_bt.sim.simulator`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ace_bt.sim import wall

AREA_KINDS = ("street", "sidewalk", "ramp", "crosswalk")
CARRIAGEWAY_KINDS = ("street", "crosswalk")
ASK_VALUES = ("help", "direction", "route", "confirm", "cross_street", "any")
REPLY_VALUES = ("answer", "yes", "no", "dont_know", "refuse", "walk_away", "ignore")
TURN_VALUES = ("left", "right", "straight")


@dataclass(frozen=True)
class Area:
    """One ground area. ``height`` is a constant, or for a ramp the heights at the two ends of
    ``axis`` (linear in between, clamped beyond)."""

    kind: str
    polygon: np.ndarray  # (N, 2)
    height: float | tuple[float, float]
    axis: tuple[tuple[float, float], tuple[float, float]] | None = None

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """Height of this area's surface at (N, 2) points (inside or not)."""
        xy = np.asarray(xy, dtype=float)
        if self.axis is None:
            return np.full(xy.shape[0], float(self.height))  # type: ignore[arg-type]
        (x0, y0), (x1, y1) = self.axis
        h0, h1 = self.height  # type: ignore[misc]
        dx, dy = x1 - x0, y1 - y0
        s = ((xy[:, 0] - x0) * dx + (xy[:, 1] - y0) * dy) / (dx * dx + dy * dy)
        return h0 + (h1 - h0) * np.clip(s, 0.0, 1.0)

    @property
    def height_range(self) -> tuple[float, float]:
        """(lowest, highest) surface height."""
        if self.axis is None:
            return (float(self.height), float(self.height))  # type: ignore[arg-type]
        h0, h1 = self.height  # type: ignore[misc]
        return (min(h0, h1), max(h0, h1))


@dataclass(frozen=True)
class Prism:
    """An obstacle: a vertical prism over a footprint, from ``bottom`` to ``top`` (absolute z).

    ``polygon`` is always set (a circle is kept exactly in ``circle`` and approximated by a
    polygon for rasters and drawing)."""

    kind: str
    polygon: np.ndarray  # (N, 2) counter-clockwise
    bottom: float
    top: float
    circle: tuple[float, float, float] | None = None  # (cx, cy, r)

    def bbox(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the footprint."""
        p = self.polygon
        return (
            float(p[:, 0].min()),
            float(p[:, 1].min()),
            float(p[:, 0].max()),
            float(p[:, 1].max()),
        )


@dataclass(frozen=True)
class Walk:
    """A walking pedestrian's path."""

    path: tuple[tuple[float, float], ...]
    speed: float = 1.2
    loop: bool = True


@dataclass(frozen=True)
class Answer:
    """One entry of a dialogue script (SPEC "Dialogue script format").

    ``point_to`` is an intersection id, or a world-frame bearing in radians (a float);
    ``reply`` is one of :data:`REPLY_VALUES` (None for a direction entry with point_to);
    ``route`` the turns, None when the entry has no ``route`` key (a ``direction`` entry
    without one leaves the buttons to a ``route`` entry or to the person's knowledge)."""

    ask: str
    reply: str | None = None
    point_to: str | float | None = None
    route: tuple[str, ...] | None = None
    line: int | None = None


@dataclass(frozen=True)
class Dialogue:
    """A pedestrian's script: answers consumed in order by the matching rule."""

    answers: tuple[Answer, ...] = ()
    source: str | None = None


@dataclass(frozen=True)
class PedestrianSpec:
    """A pedestrian as the world file describes them.

    ``knows`` False: "I don't know"; True: answers from the street graph, the whole route, or
    only its next ``legs`` legs (``knows: {legs: N}``: the pointed leg and N - 1 turns).
    ``misleads``: every directions answer has one wrong leg or turn. ``steps_aside``: the
    probability that the person, standing, steps aside for "excuse me" (1.0 always, 0.0
    never; None: the simulator's default, below 1)."""

    id: str
    at: tuple[float, float]
    walk: Walk | None = None
    knows: bool = True
    dialogue: Dialogue | None = None
    legs: int | None = None
    misleads: bool = False
    steps_aside: float | None = None


def _guarded(name: str) -> property:
    def getter(self: WorldSpec) -> Any:
        wall.check(name)
        return self._data[name]

    return property(getter, doc=f"World field ``{name}`` (guarded by the information wall).")


@dataclass(frozen=True, eq=False)
class WorldSpec:
    """A validated world. ``name``, ``bounds``, ``goal_name`` and ``source`` are public; the
    world-knowledge fields are guarded by the information wall (see :mod:`ace_bt.sim.wall`).

    Fields (guarded): ``areas`` (tuple of :class:`Area`), ``obstacles`` (tuple of
    :class:`Prism`), ``intersections`` (dict id → (x, y)), ``streets`` (tuple of id pairs),
    ``places`` (dict name → (x, y)), ``place_approaches`` (dict name → (x, y), for places
    given as ``{at, approach}``), ``robot_start`` ((x, y, yaw) radians, world frame),
    ``course`` (tuple of (x, y), maybe empty), ``pedestrians`` (tuple of PedestrianSpec).
    """

    name: str
    bounds: tuple[float, float, float, float]
    goal_name: str
    source: str | None = None
    _data: dict[str, Any] = field(default_factory=dict, repr=False)

    areas = _guarded("areas")
    obstacles = _guarded("obstacles")
    intersections = _guarded("intersections")
    streets = _guarded("streets")
    places = _guarded("places")
    place_approaches = _guarded("place_approaches")
    robot_start = _guarded("robot_start")
    course = _guarded("course")
    pedestrians = _guarded("pedestrians")


def box_polygon(cx: float, cy: float, length: float, width: float, yaw: float) -> np.ndarray:
    """Corners (4, 2) counter-clockwise of a box centred at (cx, cy), ``length`` along yaw."""
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = length / 2.0, width / 2.0
    local = np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([cx, cy])


def circle_polygon(cx: float, cy: float, r: float, n: int = 16) -> np.ndarray:
    """A regular n-gon inscribed in the circle, (n, 2), counter-clockwise."""
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1)


def ccw(poly: np.ndarray) -> np.ndarray:
    """The polygon with counter-clockwise vertex order."""
    x, y = poly[:, 0], poly[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    return poly if area2 >= 0 else poly[::-1].copy()
