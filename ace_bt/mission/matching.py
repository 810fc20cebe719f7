"""Matching anonymous intersection detections to the nodes of the route graph.

What it is: :class:`IntersectionMatcher`. Each :class:`~ace_bt.messages.IntersectionDetection`
(a noisy position and the bearings of the streets leaving it, robot frame) is taken into the
map frame with the robot's pose estimate and tested against the nodes the robot can be seeing:

- a metric node at either end of the edge being driven (or the node the robot stands at):
  within a gate of its position, the detection is the same intersection again and refines
  the node's averaged position (the detector reports while within 8 m, with fresh noise);
- the topological head of the edge being driven: the detection must lie ahead on the edge's
  ray (origin and bearing of the action) with a lateral error inside a gate that grows with
  the distance along the ray (the bearing's σ) and with the distance driven (the pose
  estimate's drift); the street the robot arrives by (the edge's direction, reversed) must be
  among the detection's bearings, and the turn asked at that node must have a street.
  Detections passing the gate are grouped into clusters of mutually consistent positions; the
  first cluster of ``min_detections`` makes the node metric (certainty 1) at its mean, and the
  streets seen in most of its detections become the node's bearings;
- the topological tail the robot just reached at its corner without a match (the approach's
  detections missed, or shadowed by a nearer junction: the detector reports the nearest one,
  counting its range from each junction's carriageway square): a detection that falls short
  of the head's gate (``behind``), within the gate of the tail's estimate (where the robot
  reached it) and with a street the way the robot leaves, is clustered for the tail the same
  way. The head must lie beyond ``min_leg`` by the detection's 3σ, so that the junction just
  turned at, seen from beside its square a few metres along the new edge, is not taken for
  the head;
- driving a leg into the goal (whose position is unknown), a gated cluster is an intersection
  the described route did not mention: the route ran out there
  (:meth:`~ace_bt.mission.route_graph.RouteGraph.insert_on_goal_leg`).

A whole missed pass (the detector misses with p 0.1) simply leaves the node topological; the
gate keeps junctions off the route (a side street, the next block) from being taken for the
node. What it is not: the detector, the decision that the robot is *at* an intersection (a
behaviour's), or the route graph's rules (:mod:`ace_bt.mission.route_graph`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.messages import IntersectionDetection
from ace_bt.mission.route_graph import GOAL, START, TURN_ANGLE, RouteEdge, RouteGraph, angle_diff


@dataclass(frozen=True)
class MatchParams:
    """The detector's datasheet (SPEC: σ 0.5 m, street bearings σ 5°, range 8 m) and the
    gates built on it."""

    detection_sigma: float = 0.5
    bearing_sigma_deg: float = 5.0
    detector_range: float = 8.0
    gate: float = 3.0  # gates are this many σ wide
    pose_sigma: float = 0.2  # σ (m) of the pose estimate itself
    drift: float = 0.02  # σ of the pose estimate per metre driven along the edge
    arrival_min_deg: float = 15.0  # the arrival street's tolerance, clipped to this range
    arrival_max_deg: float = 45.0
    # People point at a junction's centre; asked near its corner, their bearing is off the
    # street the robot arrives by (along its sidewalk) by up to atan(corner_offset / along):
    # half a carriageway and a sidewalk (m). It widens the arrival tolerance of short legs.
    corner_offset: float = 8.0
    turn_tolerance_deg: float = 45.0  # a button's turn against the street taken
    # A node lies at least this far (m) along its edge from where the edge starts: the tail, or
    # where the person pointed (asked within a few metres of an intersection, people describe
    # the way from that one).
    min_leg: float = 5.0
    min_detections: int = 5  # a cluster this large makes a node metric
    stale_s: float = 5.0  # a candidate cluster unseen this long is dropped
    report_move: float = 0.1  # a refined node moving this far (m) is reported again
    bearing_cluster_deg: float = 20.0  # detected bearings this close are one street


@dataclass(frozen=True)
class MatchResult:
    """What became of one detection. ``node`` is the node it was attributed to (None when
    rejected or only a candidate so far); ``reason`` one of ``merged`` (same intersection
    again), ``metric`` (it made the node metric), ``candidate`` (held in a cluster for
    ``candidate``: the edge's head, or its topological tail), or the rejection: ``no_edge``,
    ``no_origin``, ``behind``, ``position``, ``arrival_bearing``, ``turn_bearing``.
    ``xy`` and ``bearings`` are in the map frame."""

    node: str | None
    reason: str
    xy: tuple[float, float]
    bearings: tuple[float, ...]
    candidate: str | None = None

    @property
    def matched(self) -> bool:
        """True when the detection was attributed to a node."""
        return self.node is not None


@dataclass
class _Cluster:
    """Detections taken for one intersection."""

    points: list[tuple[float, float]] = field(default_factory=list)
    bearings: list[tuple[float, ...]] = field(default_factory=list)
    last: float = -math.inf

    def add(self, xy: tuple[float, float], bearings: tuple[float, ...], stamp: float) -> None:
        self.points.append(xy)
        self.bearings.append(bearings)
        self.last = stamp

    @property
    def n(self) -> int:
        return len(self.points)

    @property
    def mean(self) -> tuple[float, float]:
        m = np.mean(np.asarray(self.points), axis=0)
        return (float(m[0]), float(m[1]))


def merge_bearings(
    detections: list[tuple[float, ...]], tolerance: float, support: float = 0.5
) -> tuple[float, ...]:
    """The streets seen in at least ``support`` of the detections: bearings closer than
    ``tolerance`` (radians) are grouped greedily, each group's circular mean is a street."""
    flat = sorted(float(wrap_angle(b)) for d in detections for b in d)
    groups: list[list[float]] = []  # [sum of sines, sum of cosines, count]
    for b in flat:
        s, c = math.sin(b), math.cos(b)
        for g in groups:
            if angle_diff(math.atan2(g[0], g[1]), b) <= tolerance:
                g[0], g[1], g[2] = g[0] + s, g[1] + c, g[2] + 1
                break
        else:
            groups.append([s, c, 1])
    need = support * max(len(detections), 1)
    return tuple(sorted(math.atan2(g[0], g[1]) for g in groups if g[2] >= need))


class IntersectionMatcher:
    """Attributes detections to the route graph's nodes (see the module docstring).

    Args:
        graph: the route graph it makes nodes metric in.
        params: detector model and gates.
    """

    def __init__(self, graph: RouteGraph, params: MatchParams | None = None) -> None:
        self.graph = graph
        self.params = params or MatchParams()
        self._metric: dict[str, _Cluster] = {}
        self._candidates: dict[str, list[_Cluster]] = {}

    def update(
        self, detection: IntersectionDetection, pose: Pose2D, stamp: float | None = None
    ) -> MatchResult:
        """Take one detection, seen from the map-frame pose estimate ``pose``."""
        t = detection.stamp if stamp is None else stamp
        xy_arr = Pose2D(*pose).transform_points(np.array([detection.position], dtype=float))[0]
        xy = (float(xy_arr[0]), float(xy_arr[1]))
        bearings = tuple(float(wrap_angle(b + pose.theta)) for b in detection.bearings)
        known = self._same_as_metric(xy)
        if known is not None:
            return self._merge(known, xy, bearings, t)
        g = self.graph
        if g.following is None:
            return MatchResult(None, "no_edge", xy, bearings)
        edge = g.edges[g.following]
        reason = self._gate(edge, xy, bearings)
        if reason == "behind" and self._is_tail(edge, xy, bearings):
            return self._take(edge, xy, bearings, t, node=edge.tail)
        if reason is not None:
            return MatchResult(None, reason, xy, bearings)
        return self._take(edge, xy, bearings, t)

    # -- same intersection again --------------------------------------------------------
    def _nearby_metric(self) -> list[str]:
        g = self.graph
        ends = [g.current, *(g.following or ())]
        return [n for n in dict.fromkeys(ends) if n not in (START, GOAL) and g.nodes[n].metric]

    def _same_as_metric(self, xy: tuple[float, float]) -> str | None:
        p = self.params
        best, best_m = None, math.inf
        for node in self._nearby_metric():
            n = self.graph.nodes[node]
            assert n.xy is not None
            sigma = math.sqrt(n.sigma**2 + p.detection_sigma**2 + p.pose_sigma**2)
            m = math.dist(xy, n.xy) / sigma
            if m <= p.gate and m < best_m:
                best, best_m = node, m
        return best

    def _merge(
        self, node: str, xy: tuple[float, float], bearings: tuple[float, ...], stamp: float
    ) -> MatchResult:
        cluster = self._metric.setdefault(node, _Cluster())
        cluster.add(xy, bearings, stamp)
        n = self.graph.nodes[node]
        assert n.xy is not None
        if cluster.n >= self.params.min_detections and (
            math.dist(cluster.mean, n.xy) >= self.params.report_move
        ):
            node = self._commit(node, cluster, stamp)
        return MatchResult(node, "merged", xy, bearings)

    # -- the head of the edge being driven ----------------------------------------------
    def _gate(
        self, edge: RouteEdge, xy: tuple[float, float], bearings: tuple[float, ...]
    ) -> str | None:
        """None when the detection can be ``edge``'s head, else why not."""
        p, g = self.params, self.graph
        origin = g.origin_of(edge)
        if origin is None:
            return "no_origin"
        u = (math.cos(edge.bearing), math.sin(edge.bearing))
        v = (xy[0] - origin[0], xy[1] - origin[1])
        along = v[0] * u[0] + v[1] * u[1]
        lateral = v[1] * u[0] - v[0] * u[1]
        from_tail = edge.origin is None
        sigma_origin = g.nodes[edge.tail].sigma if from_tail else p.pose_sigma
        # The bearing's σ spreads the head sideways only ahead of the origin; behind it a
        # detection is judged at the origin's own uncertainty.
        sigma = math.sqrt(
            min(sigma_origin, 10.0) ** 2
            + p.detection_sigma**2
            + p.pose_sigma**2
            + (p.drift * g.driven) ** 2
            + (max(along, 0.0) * math.tan(min(edge.sigma, 1.0))) ** 2
        )
        if abs(lateral) > p.gate * sigma:
            return "position"
        # The head lies beyond min_leg (the tail, or the corner the person was asked at) with
        # the detection's own noise: the detector now reports an intersection from beside its
        # carriageway square, so the one just turned at is seen a few metres along the edge.
        if along <= p.min_leg + p.gate * math.hypot(p.detection_sigma, p.pose_sigma):
            return "behind"
        if not self._has_street(
            bearings, edge.bearing + math.pi, self._arrival_tolerance(edge, along)
        ):
            return "arrival_bearing"
        if not self._turn_has_street(edge, bearings):
            return "turn_bearing"
        return None

    def _arrival_tolerance(self, edge: RouteEdge, along: float | None = None) -> float:
        """How far off the edge's reversed bearing the arrival street may be: the bearings'
        noise, and for a leg of length ``along`` pointed at from beside a corner, the
        corner's offset (MatchParams.corner_offset)."""
        p = self.params
        tol = p.gate * math.hypot(math.radians(p.bearing_sigma_deg), edge.sigma)
        if along is not None and edge.origin is not None and along > 0.0:
            tol = math.hypot(tol, math.atan2(p.corner_offset, along))
        return float(np.clip(tol, math.radians(p.arrival_min_deg), math.radians(p.arrival_max_deg)))

    @staticmethod
    def _has_street(bearings: tuple[float, ...], direction: float, tolerance: float) -> bool:
        return any(angle_diff(b, direction) <= tolerance for b in bearings)

    def _turn_has_street(self, edge: RouteEdge, bearings: tuple[float, ...]) -> bool:
        """The head's onward actions (if any are known) need a street their way."""
        onward = [e for e in self.graph.outgoing(edge.head, driven=False) if e.turn is not None]
        if not onward:
            return True
        tol = math.radians(self.params.turn_tolerance_deg)
        return any(
            self._has_street(bearings, edge.bearing + TURN_ANGLE[e.turn], tol)  # type: ignore[index]
            for e in onward
        )

    # -- the tail just reached without a detection ---------------------------------------
    def _is_tail(
        self, edge: RouteEdge, xy: tuple[float, float], bearings: tuple[float, ...]
    ) -> bool:
        """A detection behind the head's gate is the topological tail the robot stands at
        (reached at its corner, its whole approach hidden by a nearer junction or missed) when
        it lies within the tail's estimate's gate and has the street the robot leaves by."""
        p, g = self.params, self.graph
        tail = g.nodes[edge.tail]
        if edge.tail in (START, GOAL) or tail.metric or tail.xy is None:
            return False
        if g.current != edge.tail:
            return False
        sigma = math.sqrt(tail.sigma**2 + p.detection_sigma**2 + p.pose_sigma**2)
        if math.dist(xy, tail.xy) > p.gate * sigma:
            return False
        return self._has_street(bearings, edge.bearing, self._arrival_tolerance(edge))

    def _take(
        self,
        edge: RouteEdge,
        xy: tuple[float, float],
        bearings: tuple[float, ...],
        t: float,
        node: str | None = None,
    ) -> MatchResult:
        """Add a gated detection to the most consistent cluster of ``node`` (default: the
        edge's head); promote the first cluster large enough."""
        p = self.params
        target = edge.head if node is None else node
        clusters = [c for c in self._candidates.get(target, []) if t - c.last <= p.stale_s]
        best, best_d = None, math.inf
        for c in clusters:
            tol = p.gate * math.hypot(p.detection_sigma * math.sqrt(1.0 + 1.0 / c.n), p.pose_sigma)
            d = math.dist(c.mean, xy)
            if d <= tol and d < best_d:
                best, best_d = c, d
        if best is None:
            best = _Cluster()
            clusters.append(best)
        best.add(xy, bearings, t)
        self._candidates[target] = clusters
        if best.n < p.min_detections:
            return MatchResult(None, "candidate", xy, bearings, candidate=target)
        del self._candidates[target]
        if target == GOAL:
            kept = self.graph.insert_on_goal_leg(
                best.mean, self._sigma(best), self._bearings(best), best.n, t
            )
            self._metric[kept] = best
        else:
            kept = self._commit(target, best, t)
        return MatchResult(kept, "metric", xy, bearings, candidate=target)

    # -- committing -------------------------------------------------------------------
    def _sigma(self, cluster: _Cluster) -> float:
        p = self.params
        return math.hypot(p.detection_sigma / math.sqrt(cluster.n), p.pose_sigma)

    def _bearings(self, cluster: _Cluster) -> tuple[float, ...]:
        return merge_bearings(cluster.bearings, math.radians(self.params.bearing_cluster_deg))

    def _commit(self, node: str, cluster: _Cluster, stamp: float) -> str:
        kept = self.graph.make_metric(
            node, cluster.mean, self._sigma(cluster), self._bearings(cluster), cluster.n, stamp
        )
        self._metric.pop(node, None)
        if kept in self._metric and kept != node:  # merged into a known node: pool them
            old = self._metric[kept]
            old.points += cluster.points
            old.bearings += cluster.bearings
            old.last = max(old.last, cluster.last)
        else:
            self._metric[kept] = cluster
        return kept
