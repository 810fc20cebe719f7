"""The route graph of ALGORITHMS §6: what the robot has learned about its way to the goal.

What it is: :class:`RouteGraph`, nodes N_i = (x_i, y_i, c_i) joined by connections whose value
in a growing adjacency matrix is their certainty. The start (0, 0, 1) is metric in the map
frame; the goal has no position and certainty 0. Each intersection a person describes adds one
row and one column; a new connection is worth 0.5, an agreeing answer raises it, a confirmed
contradiction lowers it, a dead end deletes it. A connection is an *action*, "follow the road
in direction θ until the next intersection" (cost 1): nodes ahead are topological (a bearing
from where it was learned, no distance), and a node becomes metric (certainty 1) when an
anonymous intersection detection is matched to it (:mod:`ace_bt.mission.matching`). Each
driven connection keeps the odometry driven along it (distance, heading change, the odometry
poses at its ends) for a later mass-spring relaxation (ALGORITHMS §8). Every change is a
``route`` event given to the ``sink`` callback, stamped with the simulated time the caller
passes in.

Events (``{"t", "type": "route", "change", ...}``, nodes named "S", "G", "N1", ...):
``node_added`` (node, source: answer | detection, size: the matrix's new order),
``connection_added`` (edge [tail, head], value, bearing_deg, turn), ``raised`` / ``lowered``
(edge, before, value, reason: agreement | contradiction), ``deleted`` (edge, before, reason:
dead_end | exhausted | refined — a goal leg replaced by a longer answer that agrees with it),
``node_metric`` (node, xy, sigma, detections, bearings_deg, snapped: the onward bearings
snapped to the streets seen, refined: True when an already metric node moved),
``nodes_merged`` (kept, removed, size), and ``traversed`` (edge, value, distance,
heading_change_deg, odometry_start, odometry_end, head_metric).

The matrix is directed: ``matrix[i, j]`` is the certainty of the action "from N_i follow the
road to N_j" (a person's directions are one-way instructions; driving back is a new action).

The plan (:meth:`RouteGraph.plan`) is a shortest path over the connections not yet driven,
from the node the robot last reached to the goal, with edge cost ``1 + (1 - c) / n`` (n the
number of nodes) plus ``n`` when ``c`` is below the conflict threshold (a doubted connection):
so a route avoiding doubted connections wins, then the one with the fewest actions, and only
then the more certain one (the certainty terms of a path sum to less than one action).

What it is not: the behaviours that drive along it or ask people, the dialogue, the matching
of detections (it only offers :meth:`RouteGraph.make_metric` and
:meth:`RouteGraph.insert_on_goal_leg` to the matcher), the relaxation itself, or drawing
(:mod:`ace_bt.mission.draw`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.messages import HriReply, ReplyKind, Turn

START = "S"
"""Id of the start node (the map frame's origin)."""
GOAL = "G"
"""Id of the goal node (position unknown until the place is recognised)."""

TURN_ANGLE = {Turn.LEFT: math.pi / 2, Turn.RIGHT: -math.pi / 2, Turn.STRAIGHT: 0.0}
"""The nominal heading change of each route button (radians, counter-clockwise)."""

Edge = tuple[str, str]
Sink = Callable[[dict[str, Any]], Any]


def angle_diff(a: float, b: float) -> float:
    """|a - b| wrapped to [0, π]."""
    return abs(float(wrap_angle(a - b)))


@dataclass(frozen=True)
class RouteParams:
    """The update rules' constants (ALGORITHMS §6 and its "Made concrete here")."""

    new_connection: float = 0.5
    agree_gain: float = 0.5  # an agreeing answer: c += gain * (1 - c)  (0.5 → 0.75 → 0.875)
    contradict_factor: float = 0.5  # a confirmed contradiction: c *= factor  (0.5 → 0.25)
    agree_deg: float = 45.0  # a leg within this of an edge's direction is that edge
    back_deg: float = 45.0  # a first leg within this of a driven edge, reversed, sends back
    conflict_certainty: float = 0.5  # contradicting an edge at least this certain is a conflict
    pointing_sigma_deg: float = 3.0  # the fine bearing picked on the screen (SPEC σ 3°)
    turn_sigma_deg: float = 20.0  # a nominal ±90° turn against the street really taken
    street_sigma_deg: float = 3.0  # a street bearing averaged over a pass, and the heading error
    min_back_distance: float = 2.0  # a stretch shorter than this (m) gives no back direction
    estimate_sigma: float = 5.0  # σ (m) of a node reached without a matched detection


@dataclass
class RouteNode:
    """An intersection (or the start, or the goal). ``xy`` is the metric position in the map
    frame when ``metric``; for a node reached without a matched detection it is only where the
    robot stood on arrival (``sigma`` large); None when nothing is known. ``bearings`` are the
    streets leaving it as measured (map frame, radians)."""

    id: str
    stamp: float
    metric: bool = False
    xy: tuple[float, float] | None = None
    sigma: float = math.inf
    bearings: tuple[float, ...] = ()
    detections: int = 0


@dataclass(frozen=True)
class EdgeOdometry:
    """The odometry driven along one connection: its odometry-frame poses at both ends, the
    path length and the integrated (unwrapped) heading change — a linear and a torsional
    spring of Rybski's mass-spring graph (ALGORITHMS §8)."""

    start: Pose2D
    end: Pose2D
    distance: float
    heading_change: float

    @classmethod
    def from_poses(cls, poses: Sequence[Pose2D]) -> EdgeOdometry:
        """Integrate a sequence of odometry poses (at least one)."""
        if not poses:
            raise ValueError("EdgeOdometry needs at least one pose")
        track = OdometryTrack(poses[0])
        for p in poses[1:]:
            track.add(p)
        return track.record()


class OdometryTrack:
    """Accumulates the odometry of the connection being driven."""

    def __init__(self, start: Pose2D) -> None:
        self.start = Pose2D(*start)
        self.last = self.start
        self.distance = 0.0
        self.heading_change = 0.0

    def add(self, pose: Pose2D) -> None:
        """One more odometry pose (any rate; the path length is the sum of the steps)."""
        pose = Pose2D(*pose)
        self.distance += math.hypot(pose.x - self.last.x, pose.y - self.last.y)
        self.heading_change += float(wrap_angle(pose.theta - self.last.theta))
        self.last = pose

    def record(self) -> EdgeOdometry:
        """What was driven so far."""
        return EdgeOdometry(self.start, self.last, self.distance, self.heading_change)


@dataclass
class RouteEdge:
    """A connection: the action "follow the road in direction ``bearing`` (map frame) from
    ``origin`` (the point the bearing was measured from; None: from the tail's position) until
    the next intersection". ``sigma`` is the bearing's uncertainty (radians), ``turn`` the
    button that asked for it at the tail (None for a pointed first leg)."""

    tail: str
    head: str
    bearing: float
    origin: tuple[float, float] | None
    sigma: float
    turn: Turn | None
    stamp: float
    traversed: bool = False
    odometry: EdgeOdometry | None = None

    @property
    def key(self) -> Edge:
        """(tail, head)."""
        return (self.tail, self.head)


@dataclass(frozen=True)
class Answer:
    """A person's directions: the first leg as a bearing in the map frame from the robot's
    pose when asked, then one turn per intersection (the turn at the pointed intersection, and
    at each one after; the last turn heads for the goal)."""

    pose: Pose2D
    bearing: float
    turns: tuple[Turn, ...]
    stamp: float
    person: int | None = None

    @classmethod
    def from_reply(cls, reply: HriReply, pose: Pose2D, person: int | None = None) -> Answer:
        """A directions reply (bearings in the robot frame) seen from the map-frame ``pose``:
        the fine bearing picked on the screen, or the coarse gesture when there is none.

        Raises:
            ValueError: for a reply that is not an answer or carries no bearing.
        """
        bearing = reply.fine_bearing if reply.fine_bearing is not None else reply.coarse_bearing
        if reply.kind is not ReplyKind.ANSWER or bearing is None:
            raise ValueError(f"a {reply.kind.value!r} reply without a bearing is no directions")
        return cls(
            Pose2D(*pose),
            float(wrap_angle(pose.theta + bearing)),
            tuple(Turn(t) for t in reply.route),
            reply.stamp,
            person,
        )


class ConflictKind(str, Enum):
    """The two plausibility conflicts of ALGORITHMS §6 "Made concrete here"."""

    BACK_ALONG_TRAVERSED = "back_along_traversed"
    CONTRADICTS_EDGE = "contradicts_edge"


@dataclass(frozen=True)
class Conflict:
    """Why an answer is implausible: ``edge`` is the driven edge it sends the robot back along
    or the certain edge it contradicts (``certainty`` its value), ``angle_deg`` the angle
    between the answer's leg and the edge (reversed for a driven one), ``leg`` which leg of the
    answer (0 the pointed one), ``lowered`` the edges a confirmation lowers."""

    kind: ConflictKind
    edge: Edge
    certainty: float
    angle_deg: float
    leg: int
    lowered: tuple[Edge, ...]


@dataclass(frozen=True)
class AnswerResult:
    """What an answer did: ``applied`` False while it waits for confirm/discard because of
    ``conflict``; the nodes and edges added and the edges raised (empty until applied)."""

    applied: bool
    conflict: Conflict | None
    nodes: tuple[str, ...] = ()
    edges: tuple[Edge, ...] = ()
    raised: tuple[Edge, ...] = ()
    lowered: tuple[Edge, ...] = ()


@dataclass(frozen=True)
class _Leg:
    """A connection an answer will add; ``tail``/``head`` are node ids or ``"?k"`` for the
    answer's k-th new node."""

    tail: str
    head: str
    bearing: float
    origin: tuple[float, float] | None
    sigma: float
    turn: Turn | None
    value: float


@dataclass
class _Walk:
    """An answer laid over the graph, before anything changes."""

    raised: list[Edge] = field(default_factory=list)
    superseded: list[Edge] = field(default_factory=list)
    legs: list[_Leg] = field(default_factory=list)
    new_nodes: int = 0
    contradiction: Conflict | None = None


@dataclass(frozen=True)
class _Pending:
    answer: Answer
    walk: _Walk
    conflict: Conflict


class RouteGraph:
    """The route graph (see the module docstring).

    Args:
        sink: receives every ``route`` event (a dict with ``t``, ``type`` and ``change``).
        params: the update rules.
        stamp: simulated time of creation (the start and goal nodes).
    """

    def __init__(
        self, sink: Sink | None = None, params: RouteParams | None = None, stamp: float = 0.0
    ) -> None:
        self.params = params or RouteParams()
        self._sink = sink
        self.nodes: dict[str, RouteNode] = {
            START: RouteNode(START, stamp, metric=True, xy=(0.0, 0.0), sigma=0.0),
            GOAL: RouteNode(GOAL, stamp),
        }
        self.ids: list[str] = [START, GOAL]
        self.matrix = np.zeros((2, 2))
        self.edges: dict[Edge, RouteEdge] = {}
        self.current = START
        self.following: Edge | None = None
        self.pending: _Pending | None = None
        self._track: OdometryTrack | None = None
        self._counter = 0

    # -- reading ----------------------------------------------------------------------
    def index(self, node: str) -> int:
        """The node's row/column in :attr:`matrix`."""
        return self.ids.index(node)

    def certainty(self, edge: Edge) -> float:
        """The connection's value (0: none)."""
        return float(self.matrix[self.index(edge[0]), self.index(edge[1])])

    def node_certainty(self, node: str) -> float:
        """c_i: 1 for a metric node (the start is), the best incoming connection otherwise
        (the goal: 0 until recognised)."""
        n = self.nodes[node]
        if n.metric:
            return 1.0
        if node == GOAL:
            return 0.0
        return float(self.matrix[:, self.index(node)].max(initial=0.0))

    def outgoing(self, node: str, driven: bool | None = None) -> list[RouteEdge]:
        """Connections leaving ``node`` (only driven / only not driven when given)."""
        return [
            e
            for e in self.edges.values()
            if e.tail == node and (driven is None or e.traversed == driven)
        ]

    def incoming(self, node: str) -> list[RouteEdge]:
        """Connections arriving at ``node``."""
        return [e for e in self.edges.values() if e.head == node]

    def position(self, node: str) -> tuple[float, float] | None:
        """The node's metric or estimated position, or None."""
        return self.nodes[node].xy

    def origin_of(self, edge: RouteEdge) -> tuple[float, float] | None:
        """The point ``edge.bearing`` is measured from."""
        return edge.origin if edge.origin is not None else self.position(edge.tail)

    @property
    def following_start(self) -> Pose2D | None:
        """The pose given to :meth:`begin_edge` for the edge being driven (None when none)."""
        return self._track.start if self._track is not None else None

    @property
    def driven(self) -> float:
        """Odometry distance driven along :attr:`following` so far (0 when none)."""
        return self._track.distance if self._track is not None else 0.0

    # -- events -----------------------------------------------------------------------
    def _emit(self, stamp: float, change: str, **fields: Any) -> None:
        if self._sink is not None:
            self._sink({"t": float(stamp), "type": "route", "change": change, **fields})

    # -- primitive changes ------------------------------------------------------------
    def _add_node(self, stamp: float, source: str) -> str:
        self._counter += 1
        node = f"N{self._counter}"
        self.nodes[node] = RouteNode(node, stamp)
        self.ids.append(node)
        self.matrix = np.pad(self.matrix, ((0, 1), (0, 1)))
        self._emit(stamp, "node_added", node=node, source=source, size=len(self.ids))
        return node

    def _set(self, edge: Edge, value: float) -> None:
        self.matrix[self.index(edge[0]), self.index(edge[1])] = value

    def _add_edge(self, stamp: float, leg: _Leg) -> RouteEdge:
        bearing, sigma = leg.bearing, leg.sigma
        if leg.origin is None:
            bearing, sigma = self._snap(leg.tail, bearing, sigma)
        e = RouteEdge(leg.tail, leg.head, bearing, leg.origin, sigma, leg.turn, stamp)
        self.edges[e.key] = e
        self._set(e.key, leg.value)
        self._emit(
            stamp,
            "connection_added",
            edge=list(e.key),
            value=leg.value,
            bearing_deg=math.degrees(bearing),
            turn=leg.turn.value if leg.turn else None,
        )
        return e

    def _raise(self, stamp: float, edge: Edge, reason: str) -> None:
        before = self.certainty(edge)
        value = before + self.params.agree_gain * (1.0 - before)
        self._set(edge, value)
        self._emit(stamp, "raised", edge=list(edge), before=before, value=value, reason=reason)

    def _lower(self, stamp: float, edge: Edge, reason: str) -> None:
        before = self.certainty(edge)
        value = before * self.params.contradict_factor
        self._set(edge, value)
        self._emit(stamp, "lowered", edge=list(edge), before=before, value=value, reason=reason)

    def _delete(self, stamp: float, edge: Edge, reason: str) -> None:
        before = self.certainty(edge)
        self._set(edge, 0.0)
        del self.edges[edge]
        if self.following == edge:
            self.following = None
            self._track = None
        self._emit(stamp, "deleted", edge=list(edge), before=before, reason=reason)

    def _snap(self, node: str, bearing: float, sigma: float) -> tuple[float, float]:
        """A direction leaving a metric node, snapped to the measured street nearest to it
        (within a turn's tolerance): "follow the road" means that road."""
        n = self.nodes[node]
        if not n.bearings:
            return bearing, sigma
        diffs = [angle_diff(b, bearing) for b in n.bearings]
        k = int(np.argmin(diffs))
        if diffs[k] > math.radians(self.params.agree_deg):
            return bearing, sigma
        return n.bearings[k], math.radians(self.params.street_sigma_deg)

    # -- answers ----------------------------------------------------------------------
    def check(self, answer: Answer) -> Conflict | None:
        """The plausibility check of ALGORITHMS §6 "Made concrete here", changing nothing: a
        first leg within ``back_deg`` of the way back along a driven edge that ends where the
        robot is (an edge driven into the current node, or the stretch driven so far of the
        edge being driven), or a leg contradicting — leaving a node more than ``agree_deg``
        away from every edge there — an edge of certainty at least ``conflict_certainty``."""
        return self._conflict(answer, self._walk(answer))

    def add_answer(self, answer: Answer) -> AnswerResult:
        """Lay a person's answer over the graph. Without a conflict it is applied at once;
        with one it is held (replacing any answer already held) until :meth:`confirm` or
        :meth:`discard`, and the result says why."""
        walk = self._walk(answer)
        conflict = self._conflict(answer, walk)
        if conflict is not None:
            self.pending = _Pending(answer, walk, conflict)
            return AnswerResult(False, conflict)
        self.pending = None
        return self._apply(answer, walk, None)

    def confirm(self, stamp: float) -> AnswerResult:
        """The person is sure: apply the held answer and lower the edges it contradicts."""
        pending = self._take_pending()
        self._walk_still_valid(pending)
        return self._apply(replace(pending.answer, stamp=stamp), pending.walk, pending.conflict)

    def discard(self) -> Answer:
        """The person is not sure: drop the held answer (the graph does not change)."""
        return self._take_pending().answer

    def _take_pending(self) -> _Pending:
        if self.pending is None:
            raise ValueError("no answer is waiting for confirmation")
        pending, self.pending = self.pending, None
        return pending

    def _walk_still_valid(self, pending: _Pending) -> None:
        known = set(self.edges)
        for e in pending.walk.raised + pending.walk.superseded:
            if e not in known:
                raise ValueError(f"the held answer refers to edge {e}, which no longer exists")

    def _walk(self, answer: Answer) -> _Walk:
        """Follow the answer along agreeing edges while it agrees; from the first disagreement
        on, each leg is a new connection to a new node (the last leg to the goal)."""
        p = self.params
        walk = _Walk()
        node = self.current
        bearing = float(wrap_angle(answer.bearing))
        origin: tuple[float, float] | None = (answer.pose.x, answer.pose.y)
        sigma, turn = math.radians(p.pointing_sigma_deg), None
        value = p.new_connection
        legs = len(answer.turns) + 1
        diverged = False
        for k in range(legs):
            final = k == legs - 1
            if not diverged:
                agree = self._agreeing(node, bearing)
                if agree is not None and not (agree.head == GOAL and not final):
                    walk.raised.append(agree.key)
                    if final:
                        return walk
                    node = agree.head
                    bearing = float(wrap_angle(agree.bearing + TURN_ANGLE[answer.turns[k]]))
                    origin, sigma, turn = None, math.radians(p.turn_sigma_deg), answer.turns[k]
                    continue
                if agree is not None:  # agrees with a goal leg, and knows more: refine it
                    walk.superseded.append(agree.key)
                    value = self._raised_value(self.certainty(agree.key))
                    if agree.sigma <= sigma:  # keep the better-known direction
                        bearing, origin, sigma = agree.bearing, agree.origin, agree.sigma
                elif walk.contradiction is None:
                    walk.contradiction = self._contradiction(node, bearing, k)
                diverged = True
            head = GOAL if final else f"?{walk.new_nodes}"
            if final and (node, GOAL) in self.edges and (node, GOAL) not in walk.superseded:
                # A second, different way to the goal from one node: the matrix holds one value
                # per pair, so the new way goes to the intersection it leads to first.
                extra = f"?{walk.new_nodes}"
                walk.new_nodes += 1
                walk.legs.append(_Leg(node, extra, bearing, origin, sigma, turn, value))
                node, origin, turn, value = extra, None, Turn.STRAIGHT, p.new_connection
            elif not final:
                walk.new_nodes += 1
            walk.legs.append(_Leg(node, head, bearing, origin, sigma, turn, value))
            value = p.new_connection
            if not final:
                node = head
                bearing = float(wrap_angle(bearing + TURN_ANGLE[answer.turns[k]]))
                origin, sigma, turn = None, math.radians(p.turn_sigma_deg), answer.turns[k]
        return walk

    def _raised_value(self, c: float) -> float:
        return c + self.params.agree_gain * (1.0 - c)

    def _agreeing(self, node: str, bearing: float) -> RouteEdge | None:
        best, best_d = None, math.radians(self.params.agree_deg)
        for e in self.outgoing(node, driven=False):
            d = angle_diff(e.bearing, bearing)
            if d <= best_d:
                best, best_d = e, d
        return best

    def _contradiction(self, node: str, bearing: float, leg: int) -> Conflict | None:
        strong = [
            e
            for e in self.outgoing(node, driven=False)
            if self.certainty(e.key) >= self.params.conflict_certainty
        ]
        if not strong:
            return None
        e = max(strong, key=lambda s: (self.certainty(s.key), s.stamp))
        return Conflict(
            ConflictKind.CONTRADICTS_EDGE,
            e.key,
            self.certainty(e.key),
            math.degrees(angle_diff(e.bearing, bearing)),
            leg,
            (e.key,),
        )

    def _back_conflict(self, answer: Answer) -> Conflict | None:
        """The first leg against each driven stretch ending where the robot is: the edges
        driven into the current node, and the stretch of the edge being driven."""
        p = self.params
        here = (answer.pose.x, answer.pose.y)
        stretches: list[tuple[RouteEdge, str]] = [
            (e, e.tail) for e in self.incoming(self.current) if e.traversed
        ]
        if self.following is not None and self.driven >= p.min_back_distance:
            stretches.append((self.edges[self.following], self.current))
        best: tuple[float, RouteEdge] | None = None
        for e, far_node in stretches:
            far = self.position(far_node)
            if far is None or math.hypot(far[0] - here[0], far[1] - here[1]) < p.min_back_distance:
                continue
            back = math.atan2(far[1] - here[1], far[0] - here[0])
            d = angle_diff(answer.bearing, back)
            if d <= math.radians(p.back_deg) and (best is None or d < best[0]):
                best = (d, e)
        if best is None:
            return None
        d, e = best
        return Conflict(
            ConflictKind.BACK_ALONG_TRAVERSED,
            e.key,
            self.certainty(e.key),
            math.degrees(d),
            0,
            (e.key,),
        )

    def _conflict(self, answer: Answer, walk: _Walk) -> Conflict | None:
        back = self._back_conflict(answer)
        if back is None:
            return walk.contradiction
        if walk.contradiction is not None:  # going back also abandons the planned way on
            lowered = back.lowered + walk.contradiction.lowered
            return Conflict(back.kind, back.edge, back.certainty, back.angle_deg, 0, lowered)
        return back

    def _apply(self, answer: Answer, walk: _Walk, conflict: Conflict | None) -> AnswerResult:
        t = answer.stamp
        for e in walk.raised:
            self._raise(t, e, "agreement")
        names = {f"?{k}": self._add_node(t, "answer") for k in range(walk.new_nodes)}
        driving = (self.following, self._track) if self.following in walk.superseded else None
        for e in walk.superseded:
            self._delete(t, e, "refined")
        added = []
        for leg in walk.legs:
            tail, head = names.get(leg.tail, leg.tail), names.get(leg.head, leg.head)
            added.append(self._add_edge(t, _Leg(tail, head, *_leg_rest(leg))).key)
        if driving is not None:  # the leg being driven was refined: drive its replacement
            self.following = next(k for k in added if k[0] == driving[0][0])  # type: ignore[index]
            self._track = driving[1]
        lowered = conflict.lowered if conflict is not None else ()
        for e in lowered:
            if e in self.edges:
                self._lower(t, e, "contradiction")
        return AnswerResult(
            True, conflict, tuple(names.values()), tuple(added), tuple(walk.raised), lowered
        )

    # -- driving ----------------------------------------------------------------------
    def begin_edge(self, edge: Edge, odometry: Pose2D, stamp: float) -> RouteEdge:
        """The robot starts to drive ``edge`` (leaving the current node) at this odometry
        pose. Raises ValueError for an edge that does not leave the current node."""
        e = self.edges.get(edge)
        if e is None or e.tail != self.current:
            raise ValueError(f"edge {edge} does not leave the current node {self.current!r}")
        self.following = edge
        self._track = OdometryTrack(odometry)
        return e

    def record_odometry(self, odometry: Pose2D) -> None:
        """One more odometry pose while driving :attr:`following` (ignored when not)."""
        if self._track is not None:
            self._track.add(odometry)

    def mark_traversed(self, stamp: float, pose: Pose2D) -> RouteEdge:
        """The robot reached the head of :attr:`following` (map-frame ``pose``): the edge
        keeps its odometry, the head becomes the current node. A head no detection was matched
        to keeps its certainty and gets ``pose`` as an estimate only."""
        if self.following is None or self._track is None:
            raise ValueError("no edge is being driven")
        e = self.edges[self.following]
        e.traversed = True
        e.odometry = self._track.record()
        head = self.nodes[e.head]
        if not head.metric:
            head.xy, head.sigma = (pose.x, pose.y), self.params.estimate_sigma
        self.current, self.following, self._track = e.head, None, None
        self._emit(
            stamp,
            "traversed",
            edge=list(e.key),
            value=self.certainty(e.key),
            distance=e.odometry.distance,
            heading_change_deg=math.degrees(e.odometry.heading_change),
            odometry_start=list(e.odometry.start),
            odometry_end=list(e.odometry.end),
            head_metric=head.metric,
        )
        return e

    def dead_end(self, stamp: float, edge: Edge | None = None) -> Edge:
        """The environment contradicts ``edge`` (default: the one being driven): delete it.
        The stretch driven along it no longer counts for the plausibility check: being sent
        back out of a dead end is no conflict."""
        edge = edge if edge is not None else self.following
        if edge is None or edge not in self.edges:
            raise ValueError(f"no such edge to delete: {edge}")
        self._delete(stamp, edge, "dead_end")
        return edge

    # -- perception -------------------------------------------------------------------
    def make_metric(
        self,
        node: str,
        xy: tuple[float, float],
        sigma: float,
        bearings: tuple[float, ...],
        detections: int,
        stamp: float,
    ) -> str:
        """A detection cluster matched to ``node``: it gets metric coordinates and c = 1 (or,
        already metric, a refined position), its streets' bearings, and the directions leaving
        it snap to those streets. A node that turns out to be a metric node already known (a
        revisit) is merged into it. Returns the node's id after any merge."""
        n = self.nodes[node]
        refined = n.metric
        n.metric, n.xy, n.sigma = True, (float(xy[0]), float(xy[1])), float(sigma)
        n.bearings, n.detections = tuple(bearings), int(detections)
        snapped = {}
        for e in self.outgoing(node, driven=False):
            e.bearing, e.sigma = self._snap(node, e.bearing, e.sigma)
            e.origin = None
            snapped[e.head] = math.degrees(e.bearing)
        self._emit(
            stamp,
            "node_metric",
            node=node,
            xy=list(n.xy),
            sigma=n.sigma,
            detections=n.detections,
            bearings_deg=[math.degrees(b) for b in n.bearings],
            snapped=snapped,
            refined=refined,
        )
        return self._merge_if_revisit(node, stamp)

    def insert_on_goal_leg(
        self,
        xy: tuple[float, float],
        sigma: float,
        bearings: tuple[float, ...],
        detections: int,
        stamp: float,
    ) -> str:
        """An intersection met while driving a leg into the goal before the place was
        recognised: the described route ran out here. The leg now ends at this new metric
        node; the connection to the goal is deleted (the plan is exhausted: ask again)."""
        if self.following is None or self.following[1] != GOAL:
            raise ValueError("not driving a leg into the goal")
        old = self.edges[self.following]
        value, track = self.certainty(old.key), self._track
        node = self._add_node(stamp, "detection")
        self._delete(stamp, old.key, "exhausted")
        leg = _Leg(old.tail, node, old.bearing, old.origin, old.sigma, old.turn, value)
        self._add_edge(stamp, leg)
        self.following, self._track = (old.tail, node), track
        return self.make_metric(node, xy, sigma, bearings, detections, stamp)

    def place_recognised(self, xy: tuple[float, float], stamp: float) -> None:
        """The goal place seen at ``xy`` (map frame): the goal node becomes metric."""
        self.make_metric(GOAL, xy, 0.0, (), 1, stamp)

    def _merge_if_revisit(self, node: str, stamp: float) -> str:
        n = self.nodes[node]
        if node in (START, GOAL) or n.xy is None:
            return node
        for other in self.ids:
            o = self.nodes[other]
            if other in (node, GOAL) or not o.metric or o.xy is None:
                continue
            gate = max(3.0 * math.hypot(n.sigma, o.sigma), 2.0)
            if math.hypot(n.xy[0] - o.xy[0], n.xy[1] - o.xy[1]) <= gate:
                self._merge(other, node, stamp)
                return other
        return node

    def _merge(self, kept: str, removed: str, stamp: float) -> None:
        """Fold ``removed`` into ``kept`` (Rybski: matching places are one node)."""
        for key in [k for k in self.edges if removed in k]:
            e = self.edges.pop(key)
            value = self.certainty(key)
            tail = kept if e.tail == removed else e.tail
            head = kept if e.head == removed else e.head
            if tail == head:
                continue
            if (tail, head) in self.edges:
                self._set((tail, head), max(value, self.certainty((tail, head))))
                continue
            e.tail, e.head = tail, head
            self.edges[(tail, head)] = e
            self._set((tail, head), value)
        i = self.index(removed)
        self.matrix = np.delete(np.delete(self.matrix, i, axis=0), i, axis=1)
        self.ids.remove(removed)
        del self.nodes[removed]
        if self.current == removed:
            self.current = kept
        if self.following is not None and removed in self.following:
            f = self.following
            self.following = (kept if f[0] == removed else f[0], kept if f[1] == removed else f[1])
        self._emit(stamp, "nodes_merged", kept=kept, removed=removed, size=len(self.ids))

    # -- the plan ---------------------------------------------------------------------
    def plan(self, source: str | None = None) -> list[RouteEdge] | None:
        """The best route from ``source`` (default: the current node) to the goal over the
        connections not yet driven, or None when there is none (see the module docstring
        for the cost)."""
        src = self.index(source if source is not None else self.current)
        n = len(self.ids)
        cost = np.zeros((n, n))
        for key, e in self.edges.items():
            c = self.certainty(key)
            if e.traversed or c <= 0.0:
                continue
            doubted = c < self.params.conflict_certainty
            cost[self.index(key[0]), self.index(key[1])] = 1.0 + (1.0 - c) / n + n * doubted
        goal = self.index(GOAL)
        _, pred = dijkstra(csr_matrix(cost), directed=True, indices=src, return_predecessors=True)
        if src == goal or pred[goal] < 0:
            return None
        path = [goal]
        while path[-1] != src:
            path.append(int(pred[path[-1]]))
        path.reverse()
        return [self.edges[(self.ids[a], self.ids[b])] for a, b in itertools.pairwise(path)]

    def next_edge(self) -> RouteEdge | None:
        """The first action of the plan, or None when the route is exhausted."""
        route = self.plan()
        return route[0] if route else None

    @property
    def exhausted(self) -> bool:
        """True when no connection not yet driven leads from the current node to the goal."""
        return self.plan() is None

    # -- layout -----------------------------------------------------------------------
    def layout(self, leg_length: float | None = None) -> dict[str, tuple[float, float]]:
        """A position for every node that has one or can be laid out: metric and estimated
        positions as they are, nodes ahead one ``leg_length`` along their edge's bearing
        (default: the mean driven leg, 30 m before any)."""
        if leg_length is None:
            driven = [e.odometry.distance for e in self.edges.values() if e.odometry]
            leg_length = float(np.mean(driven)) if driven else 30.0
        pos = {k: n.xy for k, n in self.nodes.items() if n.xy is not None}
        changed = True
        while changed:
            changed = False
            for e in sorted(self.edges.values(), key=lambda s: s.stamp):
                if e.head in pos:
                    continue
                o = e.origin if e.origin is not None else pos.get(e.tail)
                if o is None:
                    continue
                d = leg_length
                if e.origin is not None and e.tail in pos:  # pointed from beside the tail
                    d = max(leg_length - math.dist(e.origin, pos[e.tail]), 0.3 * leg_length)
                pos[e.head] = (o[0] + d * math.cos(e.bearing), o[1] + d * math.sin(e.bearing))
                changed = True
        return pos  # type: ignore[return-value]


def _leg_rest(leg: _Leg) -> tuple:
    return (leg.bearing, leg.origin, leg.sigma, leg.turn, leg.value)
