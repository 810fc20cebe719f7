"""Generated cities in the SPEC world format (``ace-bt world generate [--blocks NxM] --seed N``).

What it is: :func:`generate_world`, building a YAML-ready mapping of a city that varies as
real ones do, every draw from the seed: a street grid (default 3 x 3 blocks) with irregular
block sizes and carriageway widths, raised sidewalks with curbs whose width varies per block
side (2.5–4 m), an outer sidewalk ring and boundary walls, a pair of ramps and a crosswalk at
both ends of every street, buildings in rows with gaps or round courtyards, sidewalk
furniture of several kinds (poles, bins, trees, bike stands, benches, kiosks) by one city
rule (one item per 3 m of a side, each leaving a 1.5 m walkway), parked cars on the
carriageway, construction fences that close a sidewalk, standing people (at least one in the
walkway of a sidewalk the course uses), people waiting beside ramps to cross (``waiting``, none by
default) and walkers, a start and a goal place (its name from a
list), and a course that loops round one block, revisits part of it and loops round a
neighbour, routed over the sidewalks and crossings round any fence.

The city is drawn by its own rules and then checked (:mod:`ace_bt.sim.reach`): every course
waypoint pair and the goal joined for the robot's disc over sidewalks and crossings only, with
1.0 m free beside every standing person. A failed check redraws the city (bounded, each try
seeded from the seed); options that cannot be met are a :class:`GenerationError` naming the
option. What it is not: a loader (pass the mapping to :func:`ace_bt.sim.load_world`).
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass, field, fields

import numpy as np

from ace_bt.errors import InputError
from ace_bt.robot import RobotSpec
from ace_bt.sim.geom import polygon_distance, segment_distance
from ace_bt.sim.knowledge import KnowledgeRates, draw_knowledge
from ace_bt.sim.spec import box_polygon, circle_polygon

DEFAULT_BLOCKS = (3, 3)
WAITING_BESIDE_RAMP = 0.6
"""A waiting person's centre this far beside a ramp's side edge (m): their body clear of it."""
PLACE_NAMES = (
    "Marienplatz",
    "Odeonsplatz",
    "Karlsplatz",
    "Sendlinger Tor",
    "Isartor",
    "Viktualienmarkt",
    "Koenigsplatz",
    "Gaertnerplatz",
    "Rotkreuzplatz",
    "Josephsplatz",
    "Elisabethmarkt",
    "Wiener Platz",
    "Goetheplatz",
    "Hofgarten",
    "Max-Weber-Platz",
    "Harras",
    "Kurfuerstenplatz",
    "Weissenburger Platz",
    "Promenadeplatz",
    "Lenbachplatz",
)
FURNITURE_KINDS = ("pole", "bin", "tree", "bike_stand", "bench", "kiosk")
ROBOT = RobotSpec()
WALKWAY = 1.5
"""The city's rule: furniture leaves at least this clear walkway across a sidewalk (m)."""
ITEM_SPACING = 3.0
"""The city's rule: one furniture item per this length of a sidewalk side (m)."""


class GenerationError(InputError, ValueError):
    """A generator option that cannot be met (an :class:`InputError`; also a ValueError)."""


@dataclass(frozen=True)
class GenParams:
    """What a generated city may look like (metres; ranges are drawn uniformly)."""

    block_w: tuple[float, float] = (30.0, 54.0)  # raised block, curb to curb, east-west
    block_h: tuple[float, float] = (24.0, 40.0)  # north-south
    carriageway: tuple[float, float] = (6.5, 13.0)  # per street
    sidewalk: tuple[float, float] = (2.5, 4.0)  # per block side
    curb_height: float = 0.12
    ramp_length: float = 1.2
    ramp_width: float = 2.4
    crossing_offset: float = 2.5  # from the junction's carriageway square to a crossing's centre
    wall: float = 1.0
    ramps: bool = True
    cars: bool = True
    walkers: bool = True
    furniture: tuple[str, ...] = FURNITURE_KINDS
    furniture_per_side: tuple[int, int] = (1, 5)
    fences: tuple[int, int] = (0, 2)  # construction sites per city
    standing: tuple[int, int] = (6, 12)  # standing people besides the one on the course
    # The share of crossing ends where someone stands beside the ramp, waiting to cross
    # (0: nobody; the course cities were drawn so). People to be led across stand there.
    waiting: float = 0.0
    course_length: tuple[float, float] = (200.0, 400.0)  # the loop-and-revisit is cut to this
    tries: int = 12  # redraws before giving up
    # People's knowledge and manners (ace_bt.sim.knowledge, issue 15's rates): None keeps
    # the plain rule (80% know the whole way); given, every person's knows / misleads /
    # dialogue is drawn from its own stream of the seed, after every other draw.
    knowledge: KnowledgeRates | None = None
    # The goal place this many intersections from the start (streets walked between the
    # nearest intersections, inclusive range); None: anywhere far from the start.
    goal_hops: tuple[int, int] | None = None


def _r(v: float) -> float:
    return round(float(v), 3)


def _rect(x0: float, y0: float, x1: float, y1: float) -> list[list[float]]:
    return [[_r(x0), _r(y0)], [_r(x1), _r(y0)], [_r(x1), _r(y1)], [_r(x0), _r(y1)]]


def _u(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


SIDE_U = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))  # along each side, counter-clockwise
SIDE_N = ((0.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, 0.0))  # inward normal of a block side


@dataclass
class Ring:
    """A closed sidewalk: a block (``outer`` False) or the outer ring. ``raised`` is the
    raised rectangle (a block's curbs; for the outer ring, its inner curbs), ``widths`` the
    sidewalk width of each side (south, east, north, west)."""

    key: tuple
    raised: tuple[float, float, float, float]
    widths: list[float]
    outer: bool = False
    nodes: list[tuple[float, int]] = field(default_factory=list)  # (perimeter t, node id)
    cuts: list[float] = field(default_factory=list)  # perimeter t of fences

    def line(self) -> tuple[float, float, float, float]:
        """The course line: the middle of each side's sidewalk."""
        x0, y0, x1, y1 = self.raised
        w = self.widths
        if self.outer:  # the walkway lies outside the raised rectangle's curbs
            return (x0 - w[3] / 2, y0 - w[0] / 2, x1 + w[1] / 2, y1 + w[2] / 2)
        return (x0 + w[3] / 2, y0 + w[0] / 2, x1 - w[1] / 2, y1 - w[2] / 2)

    def perimeter(self) -> float:
        x0, y0, x1, y1 = self.line()
        return 2.0 * ((x1 - x0) + (y1 - y0))

    def corner_t(self, k: int) -> float:
        """Perimeter position of the corner starting side k (0: south-west)."""
        x0, y0, x1, y1 = self.line()
        w, h = x1 - x0, y1 - y0
        return (0.0, w, w + h, 2 * w + h)[k]

    def point(self, t: float) -> np.ndarray:
        x0, y0, x1, y1 = self.line()
        w, h = x1 - x0, y1 - y0
        t = t % (2 * (w + h))
        if t <= w:
            return np.array([x0 + t, y0])
        if t <= w + h:
            return np.array([x1, y0 + t - w])
        if t <= 2 * w + h:
            return np.array([x1 - (t - w - h), y1])
        return np.array([x0, y1 - (t - 2 * w - h)])

    def t_of(self, side: int, xy: np.ndarray) -> float:
        """Perimeter position of the point of side ``side`` nearest ``xy``."""
        x0, y0, x1, y1 = self.line()
        base = self.corner_t(side)
        if side == 0:
            return base + float(np.clip(xy[0] - x0, 0, x1 - x0))
        if side == 1:
            return base + float(np.clip(xy[1] - y0, 0, y1 - y0))
        if side == 2:
            return base + float(np.clip(x1 - xy[0], 0, x1 - x0))
        return base + float(np.clip(y1 - xy[1], 0, y1 - y0))


class _City:
    """One draw of a city (see the module docstring)."""

    def __init__(self, nx: int, ny: int, p: GenParams, rng: np.random.Generator) -> None:
        self.nx, self.ny, self.p, self.rng = nx, ny, p, rng
        self.bw = [_u(rng, p.block_w) for _ in range(nx)]
        self.bh = [_u(rng, p.block_h) for _ in range(ny)]
        self.cx = [_u(rng, p.carriageway) for _ in range(nx + 1)]  # north-south streets
        self.cy = [_u(rng, p.carriageway) for _ in range(ny + 1)]  # east-west streets
        self.outer_w = [_u(rng, p.sidewalk) for _ in range(4)]
        self.X = [p.wall + self.outer_w[3] + self.cx[0] / 2]
        for i in range(nx):
            self.X.append(self.X[-1] + self.cx[i] / 2 + self.bw[i] + self.cx[i + 1] / 2)
        self.Y = [p.wall + self.outer_w[0] + self.cy[0] / 2]
        for j in range(ny):
            self.Y.append(self.Y[-1] + self.cy[j] / 2 + self.bh[j] + self.cy[j + 1] / 2)
        self.xmax = self.X[-1] + self.cx[-1] / 2 + self.outer_w[1] + p.wall
        self.ymax = self.Y[-1] + self.cy[-1] / 2 + self.outer_w[2] + p.wall
        self.rings: dict[tuple, Ring] = {}
        for i in range(nx):
            for j in range(ny):
                self.rings[(i, j)] = Ring(
                    (i, j), self.block(i, j), [_u(rng, p.sidewalk) for _ in range(4)]
                )
        inner = (
            self.X[0] - self.cx[0] / 2,
            self.Y[0] - self.cy[0] / 2,
            self.X[-1] + self.cx[-1] / 2,
            self.Y[-1] + self.cy[-1] / 2,
        )
        self.rings[("outer",)] = Ring(("outer",), inner, list(self.outer_w), outer=True)
        self.areas: list[dict] = []
        self.obstacles: list[dict] = []
        self.buildings: dict[tuple, list[tuple[float, float, float, float]]] = {}
        self.keepout: list[tuple[float, float, float, float]] = []  # crossings' boxes
        self.crossing_ends: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # curb, in, n
        self.node_xy: list[np.ndarray] = []
        self.node_ring: list[tuple] = []
        self.edges: dict[int, list[tuple[int, float, list[np.ndarray]]]] = {}
        self.people: list[dict] = []
        self.no_stand: np.ndarray | None = None

    def block(self, i: int, j: int) -> tuple[float, float, float, float]:
        return (
            self.X[i] + self.cx[i] / 2,
            self.Y[j] + self.cy[j] / 2,
            self.X[i + 1] - self.cx[i + 1] / 2,
            self.Y[j + 1] - self.cy[j + 1] / 2,
        )

    def iid(self, i: int, j: int) -> str:
        return f"I{i}{j}" if max(self.nx, self.ny) < 10 else f"I{i}_{j}"

    def ring_across(self, key: tuple, side: int) -> tuple:
        """The ring across the street beside ``side`` of block ``key``."""
        i, j = key
        di, dj = ((0, -1), (1, 0), (0, 1), (-1, 0))[side]
        return (i + di, j + dj) if (i + di, j + dj) in self.rings else ("outer",)

    # -- ground -----------------------------------------------------------------------
    def ground(self) -> None:
        p, xm, ym = self.p, self.xmax, self.ymax
        self.areas.append({"kind": "street", "height": 0.0, "polygon": _rect(0, 0, xm, ym)})
        x0, y0, x1, y1 = self.rings[("outer",)].raised
        for r in (
            _rect(0, 0, xm, y0),
            _rect(0, y1, xm, ym),
            _rect(0, 0, x0, ym),
            _rect(x1, 0, xm, ym),
        ):
            self.areas.append({"kind": "sidewalk", "height": p.curb_height, "polygon": r})
        for i in range(self.nx):
            for j in range(self.ny):
                self.areas.append(
                    {
                        "kind": "sidewalk",
                        "height": p.curb_height,
                        "polygon": _rect(*self.block(i, j)),
                    }
                )
        if p.ramps:
            self.crossings()
        for r in (
            _rect(0, 0, xm, p.wall),
            _rect(0, ym - p.wall, xm, ym),
            _rect(0, 0, p.wall, ym),
            _rect(xm - p.wall, 0, xm, ym),
        ):
            self.obstacles.append({"kind": "wall", "polygon": r, "z": [0.0, 3.0]})

    def crossings(self) -> None:
        """Two crossings per street (one at each end), each a ramp pair and a crosswalk."""
        off = self.p.crossing_offset
        for j in range(self.ny + 1):  # east-west streets: crossings run north-south
            h = self.cy[j] / 2
            south = [(i, j - 1) if j > 0 else ("outer",) for i in range(self.nx)]
            for i in range(self.nx):
                north = (i, j) if j < self.ny else ("outer",)
                for xc in (
                    self.X[i] + self.cx[i] / 2 + off,
                    self.X[i + 1] - self.cx[i + 1] / 2 - off,
                ):
                    a, b = np.array([xc, self.Y[j] - h]), np.array([xc, self.Y[j] + h])
                    self._crossing(a, b, np.array([0.0, 1.0]), south[i], 2, north, 0)
        for i in range(self.nx + 1):  # north-south streets: crossings run east-west
            h = self.cx[i] / 2
            for j in range(self.ny):
                west = (i - 1, j) if i > 0 else ("outer",)
                east = (i, j) if i < self.nx else ("outer",)
                for yc in (
                    self.Y[j] + self.cy[j] / 2 + off,
                    self.Y[j + 1] - self.cy[j + 1] / 2 - off,
                ):
                    a, b = np.array([self.X[i] - h, yc]), np.array([self.X[i] + h, yc])
                    self._crossing(a, b, np.array([1.0, 0.0]), west, 1, east, 3)

    def _crossing(self, a, b, u, ring_a, side_a, ring_b, side_b) -> None:
        """Ramps cut into both sidewalks at the curb points a and b (u points from a to b),
        the crosswalk between, and the crossing as an edge of the sidewalk graph."""
        p = self.p
        hw, ln = p.ramp_width / 2, p.ramp_length
        n = np.array([-u[1], u[0]])
        for low, inward in ((a, -u), (b, u)):
            self.crossing_ends.append((low, inward, n))
            top = low + inward * ln
            c0, c1 = low + n * hw, top - n * hw
            self.areas.append(
                {
                    "kind": "ramp",
                    "polygon": _rect(
                        min(c0[0], c1[0]), min(c0[1], c1[1]), max(c0[0], c1[0]), max(c0[1], c1[1])
                    ),
                    "height": [0.0, p.curb_height],
                    "axis": [[_r(low[0]), _r(low[1])], [_r(top[0]), _r(top[1])]],
                }
            )
        c0, c1 = a + n * hw, b - n * hw
        self.areas.append(
            {
                "kind": "crosswalk",
                "height": 0.0,
                "polygon": _rect(
                    min(c0[0], c1[0]), min(c0[1], c1[1]), max(c0[0], c1[0]), max(c0[1], c1[1])
                ),
            }
        )
        e0, e1 = a - u * ln + n * hw, b + u * ln - n * hw
        self.keepout.append(
            (min(e0[0], e1[0]), min(e0[1], e1[1]), max(e0[0], e1[0]), max(e0[1], e1[1]))
        )
        ra, rb = self.rings[ring_a], self.rings[ring_b]
        # the outer ring faces an edge street with its own side on that edge
        side_a = (side_a + 2) % 4 if ra.outer else side_a
        side_b = (side_b + 2) % 4 if rb.outer else side_b
        na = self._node(ring_a, ra.t_of(side_a, a))
        nb = self._node(ring_b, rb.t_of(side_b, b))
        pa, pb = self.node_xy[na], self.node_xy[nb]
        length = float(np.hypot(*(pa - a)) + np.hypot(*(b - a)) + np.hypot(*(pb - b)))
        via = [np.array(a), np.array(b)]
        self._edge(na, nb, length + 8.0, via)  # a crossing costs more than a sidewalk

    # -- the sidewalk graph ------------------------------------------------------------
    def _node(self, key: tuple, t: float) -> int:
        ring = self.rings[key]
        k = len(self.node_xy)
        self.node_xy.append(ring.point(t))
        self.node_ring.append(key)
        ring.nodes.append((t, k))
        return k

    def _edge(self, a: int, b: int, w: float, via: list[np.ndarray]) -> None:
        self.edges.setdefault(a, []).append((b, w, via))
        self.edges.setdefault(b, []).append((a, w, via[::-1]))

    def link_rings(self) -> None:
        """Edges along each ring between consecutive nodes, except across a fence."""
        for ring in self.rings.values():
            per = ring.perimeter()
            for k in range(4):
                ring.nodes.append((ring.corner_t(k), -1))
            nodes = []
            for t, k in sorted(ring.nodes):
                if k < 0:
                    k = len(self.node_xy)
                    self.node_xy.append(ring.point(t))
                    self.node_ring.append(ring.key)
                nodes.append((t, k))
            ring.nodes = nodes
            for idx, (t, k) in enumerate(nodes):
                t2, k2 = nodes[(idx + 1) % len(nodes)]
                span = (t2 - t) % per
                if any((c - t) % per < span for c in ring.cuts):
                    continue
                self._edge(k, k2, span, [])

    def corner_node(self, key: tuple, k: int) -> int:
        ring = self.rings[key]
        t = ring.corner_t(k)
        return next(n for tt, n in ring.nodes if abs(tt - t) < 1e-9)

    def route(self, a: int, b: int) -> list[tuple[np.ndarray, tuple | None]] | None:
        """Waypoints after ``a`` up to and including ``b`` on the shortest graph path, each
        with the ring whose sidewalk leads to it (None for the legs of a crossing)."""
        dist = {a: 0.0}
        prev: dict[int, tuple[int, list[np.ndarray]]] = {}
        heap = [(0.0, a)]
        while heap:
            d, u = heapq.heappop(heap)
            if u == b:
                break
            if d > dist.get(u, math.inf):
                continue
            for v, w, via in self.edges.get(u, []):
                if d + w < dist.get(v, math.inf):
                    dist[v] = d + w
                    prev[v] = (u, via)
                    heapq.heappush(heap, (d + w, v))
        if b not in dist:
            return None
        out: list[tuple[np.ndarray, tuple | None]] = []
        k = b
        while k != a:
            u, via = prev[k]
            ring = self.node_ring[k] if not via else None
            out = [*((q, None) for q in via), (self.node_xy[k], ring), *out]
            k = u
        return out

    # -- buildings, fences, furniture ------------------------------------------------------
    def buildings_of(self, key: tuple) -> None:
        """Rows of buildings with gaps, or a perimeter block round a courtyard."""
        rng, ring = self.rng, self.rings[key]
        x0, y0, x1, y1 = ring.raised
        w = ring.widths
        fx0, fy0, fx1, fy1 = x0 + w[3], y0 + w[0], x1 - w[1], y1 - w[2]
        out: list[tuple[float, float, float, float]] = []
        if min(fx1 - fx0, fy1 - fy0) >= 18.0 and rng.random() < 0.5:
            d = float(rng.uniform(6.0, 9.0))
            out += [(fx0, fy0, fx1, fy0 + d), (fx0, fy1 - d, fx1, fy1)]
            out += [(fx0, fy0 + d, fx0 + d, fy1 - d), (fx1 - d, fy0 + d, fx1, fy1 - d)]
            if rng.random() < 0.6:  # a gateway into the courtyard through one wing
                k = int(rng.integers(0, 4))
                bx0, by0, bx1, by1 = out.pop(k)
                gw = float(rng.uniform(3.0, 4.5))
                if k < 2:
                    m = float(rng.uniform(bx0 + 4.0, bx1 - 4.0 - gw))
                    out += [(bx0, by0, m, by1), (m + gw, by0, bx1, by1)]
                else:
                    m = float(rng.uniform(by0 + 2.0, max(by0 + 2.0, by1 - 2.0 - gw)))
                    out += [(bx0, by0, bx1, m), (bx0, m + gw, bx1, by1)]
        else:
            along_x = (fx1 - fx0) >= (fy1 - fy0)
            lo, hi = (fx0, fx1) if along_x else (fy0, fy1)
            cuts = [lo]
            while True:
                nxt = cuts[-1] + float(rng.uniform(9.0, 22.0))
                if nxt + 6.0 > hi - 8.0:  # the last building keeps >= 8 m
                    break
                cuts += [nxt, nxt + float(rng.uniform(2.0, 6.0))]
            cuts.append(hi)
            for a, b in zip(cuts[::2], cuts[1::2], strict=True):
                if b - a < 3.0:
                    continue
                out.append((a, fy0, b, fy1) if along_x else (fx0, a, fx1, b))
        for b in out:
            self.obstacles.append(
                {"kind": "building", "polygon": _rect(*b), "z": [0.0, _r(rng.uniform(8.0, 24.0))]}
            )
        self.buildings[key] = out

    def _side_frame(self, key: tuple, side: int):
        """(curb start, along unit, inward normal, length, width) of one side's sidewalk,
        the normal pointing from the curb towards the facade (or the wall)."""
        ring = self.rings[key]
        x0, y0, x1, y1 = ring.raised
        u = np.array(SIDE_U[side])
        n = np.array(SIDE_N[side])
        start = (np.array([x0, y0]), np.array([x1, y0]), np.array([x1, y1]), np.array([x0, y1]))[
            side
        ]
        length = (x1 - x0) if side % 2 == 0 else (y1 - y0)
        if ring.outer:
            n = -n
        return start, u, n, float(length), ring.widths[side]

    def _facing_building(self, key: tuple, pt: np.ndarray) -> bool:
        return any(
            a <= pt[0] <= c and b <= pt[1] <= d for a, b, c, d in self.buildings.get(key, [])
        )

    def _clear_of_crossings(self, pt: np.ndarray, margin: float) -> bool:
        return all(
            not (a - margin <= pt[0] <= c + margin and b - margin <= pt[1] <= d + margin)
            for a, b, c, d in self.keepout
        )

    def clear_of_items(self, pt: np.ndarray, margin: float) -> bool:
        """True when no circle or box prism comes within ``margin`` of ``pt`` (roughly)."""
        for ob in self.obstacles:
            if "circle" in ob:
                cx, cy, r = ob["circle"]
            elif "box" in ob:
                cx, cy, ln, wd, _ = ob["box"]
                r = math.hypot(ln, wd) / 2
            else:
                continue
            if math.hypot(pt[0] - cx, pt[1] - cy) - r < margin:
                return False
        return True

    def fences(self) -> None:
        """Construction sites that close a whole sidewalk at one spot (curb to facade)."""
        rng, p = self.rng, self.p
        keys = [k for k in self.rings if k != ("outer",)]
        sides = [(k, s) for k in keys for s in range(4)]
        for _ in range(int(rng.integers(p.fences[0], p.fences[1] + 1))):
            key, side = sides[int(rng.integers(0, len(sides)))]
            start, u, n, length, w = self._side_frame(key, side)
            for _try in range(20):
                s = float(rng.uniform(5.0, length - 5.0))
                base = start + u * s
                if not self._facing_building(key, base + n * (w + 0.5)):
                    continue
                run = float(rng.uniform(2.0, 5.0))
                if not all(
                    self._clear_of_crossings(base + u * d + n * (w / 2), 1.0)
                    for d in (-run, 0, run)
                ):
                    continue
                c = base + n * ((w + 0.4) / 2)
                yaw = math.degrees(math.atan2(u[1], u[0]))
                self.obstacles.append(
                    {
                        "kind": "fence",
                        "box": [_r(c[0]), _r(c[1]), _r(run), _r(w + 0.4), _r(yaw)],
                        "z": [0.0, 2.0],
                    }
                )
                ring = self.rings[key]
                ring.cuts.append(ring.t_of(side, base + n * (w / 2)))
                break

    def furniture(self) -> None:
        for key in self.rings:
            for side in range(4):
                self._side_furniture(key, side)

    def _side_furniture(self, key: tuple, side: int) -> None:
        """Items along one side by the city's rule: spaced ITEM_SPACING apart, clear of the
        crossings and the corners, each leaving a WALKWAY-wide walkway."""
        p, rng = self.p, self.rng
        start, u, n, length, w = self._side_frame(key, side)
        outer = self.rings[key].outer
        kinds = [k for k in p.furniture if not (outer and k in ("bench", "kiosk"))]
        if not kinds or length < 10.0:
            return
        yaw = math.degrees(math.atan2(u[1], u[0]))
        placed: list[float] = []
        for _ in range(int(rng.integers(p.furniture_per_side[0], p.furniture_per_side[1] + 1))):
            kind = kinds[int(rng.integers(0, len(kinds)))]
            s = float(rng.uniform(4.0, length - 4.0))
            if any(abs(s - q) < ITEM_SPACING for q in placed):
                continue
            item = self._item(kind, start + u * s, u, n, w, yaw)
            if item is None or not self._clear_of_crossings(start + u * s + n * (w / 2), 1.5):
                continue
            placed.append(s)
            self.obstacles.append(item)
        if p.cars and not outer:
            self._cars(key, side, start, u, n, length, yaw)

    def _item(self, kind: str, base, u, n, w: float, yaw: float) -> dict | None:
        """One furniture prism at curb point ``base``, or None where the rule forbids it."""

        def at(d: float) -> list[float]:
            c = base + n * d
            return [_r(c[0]), _r(c[1])]

        if kind == "pole":
            return {"kind": "pole", "circle": [*at(0.4), 0.08], "z": [0.0, 4.0]}
        if kind == "bin":
            return {"kind": "bin", "circle": [*at(0.55), 0.3], "z": [0.0, 1.0]}
        if kind == "tree":
            return {"kind": "tree", "circle": [*at(0.6), 0.2], "z": [0.0, 7.0]}
        if kind == "bike_stand":
            depth = 0.6
            if w - (0.2 + depth) < WALKWAY:
                return None
            return {
                "kind": "bike_stand",
                "box": [*at(0.2 + depth / 2), 2.0, depth, _r(yaw)],
                "z": [0.0, 1.0],
            }
        if kind == "bench":
            depth = 0.5
            if w - depth - 0.1 < WALKWAY:
                return None
            return {
                "kind": "bench",
                "box": [*at(w - 0.1 - depth / 2), 1.8, depth, _r(yaw)],
                "z": [0.45, 0.9],
            }
        if kind == "kiosk":
            depth = 1.3
            if w - depth < WALKWAY:
                return None
            return {
                "kind": "kiosk",
                "box": [*at(w - depth / 2), 2.4, depth, _r(yaw)],
                "z": [0.0, 2.6],
            }
        raise GenerationError(
            f"unknown furniture kind {kind!r} (one of {', '.join(FURNITURE_KINDS)})",
            where="furniture",
        )

    def _cars(self, key, side, start, u, n, length, yaw) -> None:
        """Cars parked along the curb, on the carriageway, clear of the crossings."""
        i, j = key
        width = (self.cy[j], self.cx[i + 1], self.cy[j + 1], self.cx[i])[side]
        if width < 7.0:
            return
        taken: list[float] = []
        for _ in range(int(self.rng.integers(0, 3))):
            s = float(self.rng.uniform(6.0, length - 6.0))
            c = start + u * s - n * 1.1
            if any(abs(s - q) < 5.5 for q in taken) or not self._clear_of_crossings(c, 3.0):
                continue
            taken.append(s)
            self.obstacles.append(
                {"kind": "car", "box": [_r(c[0]), _r(c[1]), 4.3, 1.8, _r(yaw)], "z": [0.3, 1.5]}
            )

    # -- people ------------------------------------------------------------------------
    def person_at(self, key: tuple, side: int, s: float, frac: float) -> np.ndarray:
        """A point ``s`` along a side, ``frac`` of the sidewalk's width from the curb."""
        start, u, n, _length, w = self._side_frame(key, side)
        return start + u * s + n * (w * frac)

    def standing_people(self, course_side: tuple[tuple, int, float]) -> None:
        """One person in the walkway of a side the course uses, and others by the rule
        (anywhere along a side, anywhere across it)."""
        rng = self.rng
        key, side, s = course_side
        for _ in range(10):  # somewhere across the walkway with room for a body
            if self._stand(self.person_at(key, side, s, float(rng.uniform(0.35, 0.65)))):
                break
            s += float(rng.uniform(-2.0, 2.0))
        keys = list(self.rings)
        for _ in range(int(rng.integers(self.p.standing[0], self.p.standing[1] + 1))):
            key = keys[int(rng.integers(0, len(keys)))]
            side = int(rng.integers(0, 4))
            _start, _u, _n, length, _w = self._side_frame(key, side)
            self._stand(
                self.person_at(
                    key, side, float(rng.uniform(1.0, length - 1.0)), float(rng.uniform(0.2, 0.8))
                )
            )

    def waiting_people(self) -> None:
        """At a share ``waiting`` of the crossing ends, someone stands beside the ramp at the
        curb, as people waiting to cross do (either side of it, unless a prism is there)."""
        rng, hw = self.rng, self.p.ramp_width / 2
        for low, inward, n in self.crossing_ends:
            if rng.random() >= self.p.waiting:
                continue
            side = 1.0 if rng.random() < 0.5 else -1.0
            for sign in (side, -side):
                if self._stand(low + inward * 0.5 + n * sign * (hw + WAITING_BESIDE_RAMP)):
                    break

    def _stand(self, xy: np.ndarray) -> bool:
        """Someone stands at ``xy`` unless the robot is put down there or a prism is in the
        way of their body; True when they do."""
        if self.no_stand is not None and np.hypot(*(xy - self.no_stand)) < 1.5:
            return False
        if self._prism_distance(xy[None]) < 0.25 + 0.05:
            return False
        self.people.append({"at": [_r(xy[0]), _r(xy[1])], "knows": bool(self.rng.random() < 0.8)})
        return True

    def walkers(self) -> None:
        """People walking up and down the walkway of a side (beyond the curb-side furniture,
        short of the facade-side furniture), where no one stands and nothing is in the way
        (walkers are kinematic: they would pass through a prism)."""
        rng = self.rng
        for key in self.rings:
            if key == ("outer",) or rng.random() >= 0.6:
                continue
            for _try in range(4):
                side = int(rng.integers(0, 4))
                start, u, n, length, w = self._side_frame(key, side)
                lo, hi = 0.85 + 0.3, w - (1.3 if w - 1.3 >= WALKWAY else 0.6) - 0.3
                off = (lo + hi) / 2
                pa, pb = start + u * 6.0 + n * off, start + u * (length - 6.0) + n * off
                if self._lane_clear(pa, pb):
                    break
            else:
                continue
            self.people.append(
                {
                    "at": [_r(pa[0]), _r(pa[1])],
                    "walk": {
                        "path": [[_r(pa[0]), _r(pa[1])], [_r(pb[0]), _r(pb[1])]],
                        "speed": _r(rng.uniform(0.8, 1.3)),
                        "loop": True,
                    },
                    "knows": bool(rng.random() < 0.8),
                }
            )

    def _prism_distance(self, pts: np.ndarray) -> float:
        """Least distance from the points to any prism's footprint (near ones only)."""
        lo, hi = pts.min(axis=0) - 3.0, pts.max(axis=0) + 3.0
        best = math.inf
        for ob in self.obstacles:
            if "circle" in ob:
                cx, cy, r = ob["circle"]
                poly = circle_polygon(cx, cy, r)
            elif "box" in ob:
                cx, cy, ln, wd, yaw = ob["box"]
                poly = box_polygon(cx, cy, ln, wd, math.radians(yaw))
            else:
                poly = np.array(ob["polygon"], dtype=float)
            if (poly.max(axis=0) < lo).any() or (poly.min(axis=0) > hi).any():
                continue
            best = min(best, float(polygon_distance(poly, pts).min()))
        return best

    def _lane_clear(self, pa: np.ndarray, pb: np.ndarray) -> bool:
        """No prism within 0.05 m of a walker's body along pa-pb, nobody standing within
        0.6 m of it (they would stop there)."""
        pts = pa + np.linspace(0.0, 1.0, int(np.hypot(*(pb - pa)) / 0.25) + 2)[:, None] * (pb - pa)
        if self._prism_distance(pts) < 0.25 + 0.05:
            return False
        standing = [q["at"] for q in self.people if "walk" not in q]
        if standing:
            d = segment_distance(np.array(standing, dtype=float), pa[None], pb[None])
            if d.min() < 0.25 + 0.25 + 0.6:
                return False
        return True

    # -- the course ---------------------------------------------------------------------
    def course(self, a_key: tuple, k0: int, s_node: int):
        """Waypoints: from the start (node ``s_node`` on side ``k0`` of block A) round A back
        to the start and on to the next corner (the revisit), then round a neighbour B;
        routed round fences; cut to the course length. Returns (waypoints, the ring of the
        sidewalk each leg runs on or None on a crossing), or None when fences cut it off."""
        rng, p = self.rng, self.p
        targets = [self.corner_node(a_key, (k0 + d) % 4) for d in range(1, 5)]
        targets += [s_node, targets[0]]
        if p.ramps:
            nbrs = [self.ring_across(a_key, s) for s in range(4)]
            nbrs = [k for k in nbrs if k != ("outer",)] or [("outer",)]
            if nbrs:
                b_key = nbrs[int(rng.integers(0, len(nbrs)))]
                here = self.node_xy[targets[-1]]
                first = min(
                    range(4),
                    key=lambda c: float(
                        np.hypot(*(self.node_xy[self.corner_node(b_key, c)] - here))
                    ),
                )
                targets += [self.corner_node(b_key, (first + d) % 4) for d in range(5)]
        pts: list[np.ndarray] = [self.node_xy[s_node]]
        rings: list[tuple | None] = []
        node = s_node
        lo, hi = p.course_length
        for tgt in targets:
            leg = self.route(node, tgt)
            if leg is None:
                return None
            trial = pts + [q for q, _ in leg]
            if _length(trial) > hi and _length(pts) >= lo:
                break
            pts, node = trial, tgt
            rings += [r for _, r in leg]
        return pts, rings

    def walkway_spot(self, pts: list[np.ndarray], rings: list) -> tuple[tuple, int, float]:
        """(ring, side, s along it) of a point inside a long sidewalk leg of the course."""
        legs = []
        for k, key in enumerate(rings):
            a, b = pts[k], pts[k + 1]
            if key is not None and np.hypot(*(b - a)) >= 12.0 and k > 0:
                legs.append((key, a, b))
        if not legs:  # a tiny course: its first leg
            legs = [(rings[0], pts[0], pts[1])]
        key, a, b = legs[int(self.rng.integers(0, len(legs)))]
        mid = a + (b - a) * float(self.rng.uniform(0.3, 0.7))
        x0, y0, x1, y1 = self.rings[key].line()
        side = int(
            np.argmin([abs(mid[1] - y0), abs(mid[0] - x1), abs(mid[1] - y1), abs(mid[0] - x0)])
        )
        start, u = self._side_frame(key, side)[:2]
        return key, side, float((mid - start) @ u)

    def goal(self, a_far_from: np.ndarray, keys: list[tuple]) -> tuple[str, list[float]]:
        """A named place on the course line of a sidewalk of ``keys``, far from the start."""
        rng = self.rng
        name = PLACE_NAMES[int(rng.integers(0, len(PLACE_NAMES)))]
        cands = []
        for key in keys:
            ring = self.rings[key]
            for _ in range(3):
                t = float(rng.uniform(0.0, ring.perimeter()))
                pt = ring.point(t)
                if self._clear_of_crossings(pt, 1.0) and all(abs(t - c) > 4.0 for c in ring.cuts):
                    cands.append(pt)
        hops = self.p.goal_hops
        if hops is not None:
            cands = [q for q in cands if hops[0] <= self.hops(a_far_from, q) <= hops[1]]
            if not cands:  # drawn afresh, since the city's other draws are done
                for _ in range(200):
                    key = keys[int(rng.integers(0, len(keys)))]
                    ring = self.rings[key]
                    t = float(rng.uniform(0.0, ring.perimeter()))
                    pt = ring.point(t)
                    if (
                        hops[0] <= self.hops(a_far_from, pt) <= hops[1]
                        and self._clear_of_crossings(pt, 1.0)
                        and all(abs(t - c) > 4.0 for c in ring.cuts)
                    ):
                        cands.append(pt)
        if not cands:
            cands = [self.rings[keys[0]].point(0.0)]
        far = sorted(cands, key=lambda q: -float(np.hypot(*(q - a_far_from))))
        pick = far[int(rng.integers(0, max(1, len(far) // 4)))]
        return name, [_r(pick[0]), _r(pick[1])]

    def nearest_intersection(self, pt: np.ndarray) -> tuple[int, int]:
        """(i, j) of the intersection nearest ``pt``."""
        i = int(np.argmin([abs(pt[0] - x) for x in self.X]))
        j = int(np.argmin([abs(pt[1] - y) for y in self.Y]))
        return i, j

    def hops(self, a: np.ndarray, b: np.ndarray) -> int:
        """Streets walked between the intersections nearest ``a`` and ``b`` (the grid's
        Manhattan distance)."""
        (ia, ja), (ib, jb) = self.nearest_intersection(a), self.nearest_intersection(b)
        return abs(ia - ib) + abs(ja - jb)

    def knowledge(self) -> None:
        """Every person's knows / misleads / dialogue drawn by :func:`draw_knowledge` from a
        stream of its own (GenParams.knowledge), replacing the plain rule's ``knows``."""
        rates = self.p.knowledge
        if rates is None:
            return
        krng = np.random.default_rng(self.rng.integers(0, 2**63))
        for q in self.people:
            q.pop("knows", None)
            q.update(draw_knowledge(krng, rates))


def _length(pts: list[np.ndarray]) -> float:
    return float(sum(np.hypot(*(b - a)) for a, b in itertools.pairwise(pts)))


def _check_params(p: GenParams, nx: int, ny: int) -> None:
    """Options the generator cannot meet, named (GenerationError)."""

    def bad(name: str, why: str) -> GenerationError:
        return GenerationError(f"{why} (got {getattr(p, name)!r})", where=f"generate.{name}")

    for f in fields(p):
        v = getattr(p, f.name)
        is_range = isinstance(v, tuple) and len(v) == 2
        if is_range and all(isinstance(x, (int, float)) for x in v) and not 0 <= v[0] <= v[1]:
            raise bad(f.name, "a range needs 0 <= low <= high")
    beside = 2 * ROBOT.radius + 0.2
    need = 0.1 + 2 * 0.25 + beside  # a person in the walkway and the robot beside, 0.1 spare
    if p.sidewalk[0] < need:
        raise bad(
            "sidewalk",
            f"sidewalks narrower than {need:.2f} m leave no {beside:.1f} m beside a standing "
            "person",
        )
    if p.carriageway[0] < 3.0:
        raise bad("carriageway", "carriageways narrower than 3 m")
    if not 0.0 <= p.waiting <= 1.0:
        raise bad("waiting", "waiting is a share of the crossing ends, 0 to 1")
    if p.ramp_width < 2 * ROBOT.radius + 0.3:
        raise bad("ramp_width", "ramps narrower than the robot's diameter + 0.3 m")
    if (
        min(p.block_w[0], p.block_h[0])
        < 2 * p.sidewalk[1] + 2 * (p.crossing_offset + p.ramp_width) + 4.0
    ):
        raise bad(
            "block_w" if p.block_w[0] <= p.block_h[0] else "block_h",
            "blocks too small for their sidewalks and crossings",
        )
    if p.course_length[1] < 50.0:
        raise bad("course_length", "a course shorter than 50 m cannot loop round a block")
    if p.tries < 1:
        raise bad("tries", "at least one try")
    if p.goal_hops is not None:
        lo, hi = p.goal_hops
        if not (isinstance(lo, int) and isinstance(hi, int) and 0 <= lo <= hi):
            raise bad("goal_hops", "goal_hops is (low, high) intersections, 0 <= low <= high")
        if lo > nx + ny:
            raise bad("goal_hops", f"a {nx} x {ny} city has no two intersections {lo} apart")
    unknown = [k for k in p.furniture if k not in FURNITURE_KINDS]
    if unknown:
        raise bad(
            "furniture",
            f"unknown furniture kind {unknown[0]!r} (one of {', '.join(FURNITURE_KINDS)})",
        )


def _draw(nx: int, ny: int, p: GenParams, rng: np.random.Generator, name: str) -> dict | str:
    """One draw of the city as a document, or why it could not be drawn."""
    city = _City(nx, ny, p, rng)
    city.ground()
    for key in city.rings:
        if key != ("outer",):
            city.buildings_of(key)
    city.fences()
    city.furniture()
    got = _start(city)
    if got is None:
        return "no free start"
    a_key, k0, s_node = got
    city.link_rings()
    route = city.course(a_key, k0, s_node)
    if route is None:
        return "no course round the fences"
    pts, rings = route
    start = pts[0]
    city.no_stand = start
    city.standing_people(city.walkway_spot(pts, rings))
    if p.waiting > 0.0:
        city.waiting_people()
    if p.walkers:
        city.walkers()
    # without ramps no street can be crossed: the goal lies on the start's block
    goal, goal_xy = city.goal(start, list(city.rings) if p.ramps else [a_key])
    if p.goal_hops is not None and not (
        p.goal_hops[0] <= city.hops(start, np.asarray(goal_xy)) <= p.goal_hops[1]
    ):
        return f"no goal {p.goal_hops[0]}-{p.goal_hops[1]} intersections from the start"
    city.knowledge()
    yaw = math.degrees(math.atan2(pts[1][1] - start[1], pts[1][0] - start[0]))
    inters = {
        city.iid(i, j): [_r(city.X[i]), _r(city.Y[j])] for i in range(nx + 1) for j in range(ny + 1)
    }
    streets = [[city.iid(i, j), city.iid(i + 1, j)] for j in range(ny + 1) for i in range(nx)]
    streets += [[city.iid(i, j), city.iid(i, j + 1)] for i in range(nx + 1) for j in range(ny)]
    people = [{"id": f"p{k + 1}", **q} for k, q in enumerate(city.people)]
    return {
        "world": name,
        "bounds": [0.0, 0.0, _r(city.xmax), _r(city.ymax)],
        "areas": city.areas,
        "obstacles": city.obstacles,
        "intersections": inters,
        "streets": streets,
        "places": {goal: goal_xy},
        "robot": {"start": [_r(start[0]), _r(start[1]), _r(yaw)], "goal": goal},
        "course": [[_r(q[0]), _r(q[1])] for q in pts],
        "pedestrians": people,
    }


def _start(city: _City) -> tuple[tuple, int, int] | None:
    """(block A, side k0, start node): a spot on A's course line, 1.2 m clear of furniture;
    it becomes a graph node before the rings are linked."""
    rng = city.rng
    blocks = [k for k in city.rings if k != ("outer",)]
    a_key = blocks[int(rng.integers(0, len(blocks)))]
    k0 = int(rng.integers(0, 4))
    ring = city.rings[a_key]
    x0, y0, x1, y1 = ring.line()
    side_len = (x1 - x0) if k0 % 2 == 0 else (y1 - y0)
    for _ in range(20):
        t = ring.corner_t(k0) + float(rng.uniform(0.3, 0.7)) * side_len
        if city.clear_of_items(ring.point(t), 1.2) and all(abs(t - c) > 3.0 for c in ring.cuts):
            return a_key, k0, city._node(a_key, t)
    return None


def generate_world(
    blocks: tuple[int, int] | None = None,
    seed: int = 0,
    *,
    params: GenParams | None = None,
    name: str | None = None,
) -> dict:
    """A city of ``blocks`` = (columns, rows) as a YAML-ready mapping (SPEC world format).

    Args:
        blocks: number of blocks east-west and north-south (each >= 1; default 3 x 3).
        seed: seeds every draw (sizes, widths, buildings, furniture, fences, people, course,
            start and goal).
        params: what the city may look like (:class:`GenParams`).
        name: the world's name (default ``city-NxM-sS``).

    Returns:
        A mapping ready for ``yaml.safe_dump`` or :func:`ace_bt.sim.load_world`, whose course
        and goal the reachability check (:mod:`ace_bt.sim.reach`) accepted.

    Raises:
        GenerationError: bad blocks or options, or no accepted draw in ``params.tries``.
    """
    from ace_bt.sim.parse import load_world
    from ace_bt.sim.reach import reachability_problems

    nx, ny = (int(b) for b in (blocks or DEFAULT_BLOCKS))
    if nx < 1 or ny < 1:
        raise GenerationError(f"blocks must be at least 1 x 1 (got {nx} x {ny})", where="blocks")
    p = params or GenParams()
    _check_params(p, nx, ny)
    world = name or f"city-{nx}x{ny}-s{seed}"
    why: list[str] = []
    for attempt, ss in enumerate(np.random.SeedSequence(seed).spawn(p.tries)):
        doc = _draw(nx, ny, p, np.random.default_rng(ss), world)
        if isinstance(doc, str):
            why = [doc]
            continue
        why = reachability_problems(load_world(doc, source=f"{world} (draw {attempt})"))
        if not why:
            return doc
    raise GenerationError(
        f"no reachable city in {p.tries} draws (seed {seed}); the last: {why[0]}; options that "
        "block sidewalks: fences, furniture, furniture_per_side, standing, sidewalk",
        where="generate",
    )
