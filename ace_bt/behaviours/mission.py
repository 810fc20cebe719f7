"""The mission's behaviours and conditions (SPEC "The mission tree", ALGORITHMS §5 and §6),
apart from talking to people (:mod:`ace_bt.behaviours.dialogue`).

What it is: ``update_route`` (keeps the route graph, ``/route``, and the mission's memory,
``/mission/state``: feeds intersection detections to the matcher, the odometry to the edge
being driven, the goal place's recognitions to the graph), the conditions ``goal_reached``,
``route_known``, ``at_intersection``, ``street_crossing_ahead``, ``person_visible``,
``person_leading`` and ``place_seen``, and the actions ``follow_sidewalk``, ``go_to_place``,
``explore``, ``return_to_sidewalk``, ``next_person`` and ``delete_connection`` (the recoveries
of the SPEC error codes on ``/mission/error``). They read only the blackboard: the pose
estimate, the fused grid, tracks, detections and HRI replies. What it is not: navigation (the
runner pursues ``/nav/goal``) or the route graph's rules (:mod:`ace_bt.mission`).

Every action writes ``/mission/error`` (an ErrorCode value) when it fails for a reason a
recovery branch handles; conditions never write.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import py_trees
from py_trees.common import Status

from ace_bt.errors import ErrorCode
from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.messages import (
    CarriagewayMap,
    ExplorationGoal,
    FusedGrid,
    IntersectionDetection,
    NavGoal,
    NavState,
    NavStatus,
    PlaceRecognition,
    Track,
)
from ace_bt.mission.matching import IntersectionMatcher
from ace_bt.mission.memory import MissionEvents, MissionMemory, PlaceEstimate
from ace_bt.mission.perception import crossing_bearing, free_ray, nearest_free, way_ahead
from ace_bt.mission.route_graph import GOAL, START, RouteGraph
from ace_bt.tree.behaviour import AceBehaviour, PortInformation

P = PortInformation
CORNER_SIDE_M = 1.0
"""A robot this near the line through an intersection along the way across has no corner:
whom it may ask is judged only by the way across (m)."""


def _opt(tp: Any, doc: str) -> PortInformation:
    return PortInformation(tp, required=False, description=doc)


# Ports most mission behaviours share (each class picks what it uses).
_IN: dict[str, PortInformation] = {
    "pose": P(Pose2D, description="pose estimate (map frame)"),
    "time": P(float, description="simulated time"),
    "route": P(RouteGraph, description="the route graph"),
    "memory": P(MissionMemory, description="the mission's memory"),
    "tracks": _opt(tuple, "tracked people (map frame)"),
    "grid": _opt(FusedGrid, "fused grid g^f"),
    "nav_status": _opt(NavStatus, "navigation's report"),
    "error": _opt(object, "the mission's error code, if any"),
    "velocity": _opt(tuple, "measured (v, omega)"),
    "carriageway": _opt(CarriagewayMap, "the perceived carriageway (kept out of)"),
}
_OUT: dict[str, PortInformation] = {
    "goal": P(NavGoal, description="where navigation should go"),
    "head_pan": P(float, description="camera pan (rad, robot frame)"),
    "set_error": P(str, description="the mission's error code for the recoveries"),
    "engaged": P(int, description="track id of the person approached, addressed or leading"),
    "leader": P(int, description="track id of the person leading across"),
}
_KEYS: dict[str, str] = {
    "pose": "/pose",
    "time": "/time",
    "route": "/route",
    "memory": "/mission/state",
    "tracks": "/tracks",
    "grid": "/grid",
    "nav_status": "/nav/status",
    "error": "/mission/error",
    "velocity": "/velocity",
    "carriageway": "/carriageway",
    "goal": "/nav/goal",
    "head_pan": "/head_pan",
    "set_error": "/mission/error",
    "engaged": "/mission/engaged_track",
    "leader": "/mission/leader",
}


def ports(
    inputs: tuple[str, ...], outputs: tuple[str, ...] = ()
) -> tuple[dict[str, PortInformation], dict[str, PortInformation], dict[str, str]]:
    """(INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS) of a behaviour using the shared ports named."""
    return (
        {k: _IN[k] for k in inputs},
        {k: _OUT[k] for k in outputs},
        {k: _KEYS[k] for k in (*inputs, *outputs)},
    )


class MissionBehaviour(AceBehaviour):
    """Helpers shared by the mission's behaviours (not registered itself)."""

    def value(self, port: str) -> Any:
        """The port's value, or None (never raises)."""
        try:
            return self.read(port)
        except (KeyError, py_trees.ports.NoDataAvailable):
            return None

    def pose(self) -> Pose2D | None:
        return self.value("pose")

    def now(self) -> float:
        return float(self.value("time") or 0.0)

    def route(self) -> RouteGraph | None:
        return self.value("route")

    def memory(self) -> MissionMemory | None:
        return self.value("memory")

    def events(self) -> MissionEvents | None:
        mem = self.memory()
        return getattr(mem, "events", None)

    def log_event(self, event: str, **fields: Any) -> None:
        """A ``mission`` event in events.jsonl (through ``/mission/events``)."""
        mem = self.memory()
        if mem is not None and mem.events is not None:
            mem.events.emit(self.now(), "mission", event=event, by=self.name, **fields)

    def fail(self, code: ErrorCode, why: str) -> Status:
        """Write ``code`` to ``/mission/error`` and FAILURE. An error already waiting for its
        recovery is kept: the first failure of a tick is the one recovered from (a dead end
        must not become "nobody in sight" because the next branch found no one either)."""
        pending = self.value("error") if "error" in self.INPUT_PORTS else None
        if pending is not None and pending != code.value:
            self.feedback_message = why
            return Status.FAILURE
        self._set_output("set_error", code.value)
        self.feedback_message = why
        self.log_event("error", code=code.value, why=why)
        return Status.FAILURE

    def clear_error(self) -> None:
        self.reset_port("set_error")

    def set_goal(self, goal: NavGoal | None) -> None:
        """Ask navigation for ``goal`` (None: stand still); unchanged goals are not rewritten
        (navigation replans when the goal changes)."""
        if goal is None:
            self.reset_port("goal")
        elif getattr(self, "_last_goal", None) != goal:
            self._set_output("goal", goal)
        self._last_goal = goal

    def engage(self, track: int | None) -> None:
        if track is None:
            self.reset_port("engaged")
        else:
            self._set_output("engaged", int(track))

    def fresh_tracks(self, max_age: float = 1.0) -> list[Track]:
        t = self.now()
        return [tr for tr in (self.value("tracks") or ()) if t - tr.last_seen <= max_age]

    def grid(self) -> Any:
        fused = self.value("grid")
        return fused.grid if fused is not None else None

    def crossing_here(self, pose: Pose2D) -> tuple[float, tuple[float, float]] | None:
        """(direction across, the intersection's position) when a street must be crossed
        at the route node the robot stands at before the next action: the person asked
        there will be asked to lead (reads ``route``)."""
        g = self.route()
        across = crossing_bearing(g, pose) if g is not None else None
        if across is None or g is None:
            return None
        return across, g.nodes[g.current].xy  # type: ignore[return-value]

    def askable(
        self, pose: Pose2D, mem: MissionMemory, max_age: float, max_range: float
    ) -> list[Track]:
        """The people the robot may ask now, nearest first (:func:`candidates`, tracked
        within ``max_age`` s). With a street to cross here, also those who told the way and
        were not asked to lead yet, and only those on the robot's corner (not beyond the
        intersection along the direction across, nor across the street that runs that way):
        someone across either street is not reached unled.
        The one rule for every behaviour that looks for someone to ask (explore,
        person_visible, approach_pedestrian): were they to judge differently, one would
        report a person that the next cannot approach, tick after tick."""
        crossing = self.crossing_here(pose)
        found = candidates(
            self.fresh_tracks(max_age), pose, mem, max_range, lead=crossing is not None
        )
        if crossing is None:
            return found
        across, (nx, ny) = crossing
        ux, uy = math.cos(across), math.sin(across)

        def along(x: float, y: float) -> float:  # past the intersection, the way across
            return (x - nx) * ux + (y - ny) * uy

        def left(x: float, y: float) -> float:  # left of the line through it, that way
            return (y - ny) * ux - (x - nx) * uy

        # the robot's corner: behind the intersection along the way across, and on the
        # robot's side of the street it is to walk along after (the line through the
        # intersection along ``across``); a robot on that line (no corner) keeps the first rule
        side = left(pose.x, pose.y)
        return [
            tr
            for tr in found
            if along(tr.x, tr.y) < 0.0
            and (abs(side) < CORNER_SIDE_M or left(tr.x, tr.y) * side > 0.0)
        ]


# ======================================================================= update_route ==


class UpdateRoute(MissionBehaviour):
    """Keeps the route graph and the mission's memory up to date; always SUCCESS.

    On its first tick it creates the route graph (``/route``), the memory
    (``/mission/state``) and the event queue (``/mission/events``). Every tick it gives the
    tracks to the memory (a new track where someone asked has walked on to is that person,
    asked already: a ``same_person`` event; :func:`ace_bt.mission.memory.same_person`), each
    new intersection detection to the matcher (nodes become metric), the pose to the edge
    being driven (its odometry), and each new recognition of the goal place to the graph (the
    goal node becomes metric) and to the memory (a running mean).

    Ports: in ``pose``, ``time``, ``tracks``, ``intersection`` (``/intersection``), ``place``
    (``/place``); out ``route``, ``memory``, ``events``.
    """

    NAME = "update_route"
    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "pose": _IN["pose"],
        "time": _IN["time"],
        "tracks": _IN["tracks"],
        "intersection": _opt(IntersectionDetection, "newest intersection detection"),
        "place": _opt(PlaceRecognition, "newest goal-place recognition"),
    }
    OUTPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "route": P(RouteGraph, description="the route graph"),
        "memory": P(MissionMemory, description="the mission's memory"),
        "events": P(MissionEvents, description="events for events.jsonl"),
    }
    DEFAULT_KEYS: ClassVar[dict[str, str]] = {
        "pose": "/pose",
        "time": "/time",
        "tracks": "/tracks",
        "intersection": "/intersection",
        "place": "/place",
        "route": "/route",
        "memory": "/mission/state",
        "events": "/mission/events",
    }

    def setup(self, **kwargs: Any) -> None:
        self._graph: RouteGraph | None = None
        self._memory: MissionMemory | None = None
        self._last_match: tuple[str, str | None] | None = None

    def update(self) -> Status:
        pose, t = self.pose(), self.now()
        if getattr(self, "_graph", None) is None:
            events = MissionEvents()
            self._graph = RouteGraph(sink=events, stamp=t)
            self._memory = MissionMemory(matcher=IntersectionMatcher(self._graph), events=events)
            self._set_output("route", self._graph)
            self._set_output("memory", self._memory)
            self._set_output("events", events)
        graph, mem = self._graph, self._memory
        assert graph is not None and mem is not None
        for new, old in mem.observe(tuple(self.value("tracks") or ()), t):
            self.log_event("same_person", track=new, was=old)
        if pose is None:
            return Status.SUCCESS
        det = self.value("intersection")
        if det is not None and det is not mem.last_detection:
            mem.last_detection = det
            result = mem.matcher.update(det, pose, t)
            seen = (result.reason, result.node or result.candidate)
            if seen != self._last_match:  # each change of verdict, not every detection
                self._last_match = seen
                self.log_event(
                    "detection",
                    verdict=result.reason,
                    node=result.node or result.candidate,
                    xy=[round(result.xy[0], 2), round(result.xy[1], 2)],
                )
        graph.record_odometry(pose)
        mem.drove(pose.x, pose.y)
        place = self.value("place")
        if place is not None and place.stamp > mem.last_place_stamp:
            mem.last_place_stamp = place.stamp
            xy = pose.transform_points([place.position])[0]
            first = mem.place is None
            if first:
                mem.place = PlaceEstimate()
            mem.place.add((float(xy[0]), float(xy[1])), t)  # type: ignore[union-attr]
            if first:
                graph.place_recognised(mem.place.xy, t)  # type: ignore[union-attr]
                self.log_event("place_recognised", name=place.name, xy=list(mem.place.xy))  # type: ignore[union-attr]
        return Status.SUCCESS

    def log_event(self, event: str, **fields: Any) -> None:
        if self._memory is not None and self._memory.events is not None:
            self._memory.events.emit(self.now(), "mission", event=event, by=self.name, **fields)


# ========================================================================= conditions ==


@dataclass(frozen=True)
class GoalReachedParams:
    """Parameters of :class:`GoalReached`."""

    radius: float = 1.5
    """Within this distance (m) of the recognised place, or of the nearest free cell to it."""


class GoalReached(MissionBehaviour):
    """Condition: the goal place has been recognised (``/place``) and the pose estimate lies
    within ``radius`` of its recognised position, or of the nearest cell the robot fits in.

    Ports: in ``pose``, ``memory``, ``grid``.
    """

    NAME = "goal_reached"
    IS_CONDITION = True
    Params = GoalReachedParams
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(("pose", "memory", "grid"))

    def update(self) -> Status:
        pose, mem = self.pose(), self.memory()
        if pose is None or mem is None or mem.place is None:
            return Status.FAILURE
        x, y = mem.place.xy
        r = self.params.radius
        if math.hypot(pose.x - x, pose.y - y) <= r:
            return Status.SUCCESS
        fx, fy = nearest_free(self.grid(), x, y)
        return Status.SUCCESS if math.hypot(pose.x - fx, pose.y - fy) <= r else Status.FAILURE


class PlaceSeen(MissionBehaviour):
    """Condition: the goal place has been recognised. Ports: in ``memory``."""

    NAME = "place_seen"
    IS_CONDITION = True
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(("memory",))

    def update(self) -> Status:
        mem = self.memory()
        return Status.SUCCESS if mem is not None and mem.place is not None else Status.FAILURE


class RouteKnown(MissionBehaviour):
    """Condition: an edge is being driven, or the route graph plans a way from the node the
    robot reached to the goal. Ports: in ``route``."""

    NAME = "route_known"
    IS_CONDITION = True
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(("route",))

    def update(self) -> Status:
        g = self.route()
        if g is None:
            return Status.FAILURE
        return Status.SUCCESS if g.following is not None or not g.exhausted else Status.FAILURE


@dataclass(frozen=True)
class AtIntersectionParams:
    """Parameters of :class:`AtIntersection`."""

    radius: float = 20.0
    """Within this distance (m) of the node's metric position (the robot stands at a corner,
    or beside someone there it went to talk to)."""


class AtIntersection(MissionBehaviour):
    """Condition: the robot stands at the intersection it reached last — no edge is being
    driven, the node is metric (matched to detections) and within ``radius``.
    Ports: in ``pose``, ``route``."""

    NAME = "at_intersection"
    IS_CONDITION = True
    Params = AtIntersectionParams
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(("pose", "route"))

    def update(self) -> Status:
        g, pose = self.route(), self.pose()
        if g is None or pose is None or g.following is not None or g.current in (START, GOAL):
            return Status.FAILURE
        node = g.nodes[g.current]
        if not node.metric or node.xy is None:
            return Status.FAILURE
        near = math.hypot(pose.x - node.xy[0], pose.y - node.xy[1]) <= self.params.radius
        return Status.SUCCESS if near else Status.FAILURE


class StreetCrossingAhead(MissionBehaviour):
    """Condition: a street must be crossed before the plan's next action (the robot stands
    behind the intersection along that action's bearing; see
    :func:`ace_bt.mission.perception.crossing_bearing`). Ports: in ``pose``, ``route``."""

    NAME = "street_crossing_ahead"
    IS_CONDITION = True
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(("pose", "route"))

    def update(self) -> Status:
        g, pose = self.route(), self.pose()
        if g is None or pose is None:
            return Status.FAILURE
        return Status.SUCCESS if crossing_bearing(g, pose) is not None else Status.FAILURE


@dataclass(frozen=True)
class PersonVisibleParams:
    """Parameters of :class:`PersonVisible` (and of the choice in approach_pedestrian)."""

    max_range: float = 15.0
    """Only people tracked within this distance (m) count."""
    max_age: float = 6.0
    """... and seen this recently (s; the tracker coasts people out of view)."""


def candidates(
    tracks: list[Track], pose: Pose2D, mem: MissionMemory, max_range: float, lead: bool = False
) -> list[Track]:
    """The tracked people the robot may still ask, nearest first: within ``max_range``, not
    asked before (by track id — a new track taken for someone asked who walked on is asked
    too, :meth:`MissionMemory.observe` — nor standing where someone was asked), not the
    leader. With ``lead`` (a street to cross here) also those who told the way and were not
    yet asked to lead (:attr:`MissionMemory.told`)."""
    out = []
    for tr in tracks:
        if tr.id == mem.leader or tr.id in mem.lead_asked:
            continue
        may_lead = lead and tr.id in mem.told
        if tr.id in mem.asked and not may_lead:
            continue
        if (
            not may_lead
            and math.hypot(tr.vx, tr.vy) < 0.3
            and any(math.hypot(tr.x - ax, tr.y - ay) < 1.2 for ax, ay in mem.asked_at)
        ):
            continue
        d = math.hypot(tr.x - pose.x, tr.y - pose.y)
        if d <= max_range:
            out.append((d, tr.id, tr))
    return [tr for _, _, tr in sorted(out)]


class PersonVisible(MissionBehaviour):
    """Condition: a person the robot may ask is tracked nearby
    (:meth:`MissionBehaviour.askable`).
    Ports: in ``pose``, ``time``, ``tracks``, ``memory``, ``route``."""

    NAME = "person_visible"
    IS_CONDITION = True
    Params = PersonVisibleParams
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(("pose", "time", "tracks", "memory", "route"))

    def update(self) -> Status:
        pose, mem = self.pose(), self.memory()
        if pose is None or mem is None:
            return Status.FAILURE
        found = self.askable(pose, mem, self.params.max_age, self.params.max_range)
        return Status.SUCCESS if found else Status.FAILURE


class PersonLeading(MissionBehaviour):
    """Condition: someone agreed to lead the robot across a street and is doing so.
    Ports: in ``memory``."""

    NAME = "person_leading"
    IS_CONDITION = True
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(("memory",))

    def update(self) -> Status:
        mem = self.memory()
        return Status.SUCCESS if mem is not None and mem.leader is not None else Status.FAILURE


# ===================================================================== follow_sidewalk ==


@dataclass(frozen=True)
class FollowSidewalkParams:
    """Parameters of :class:`FollowSidewalk`."""

    lookahead: float = 4.0
    """The navigation goal lies this far (m) ahead along the edge's direction, or short of
    the first obstacle."""
    arrive_along: float = 6.5
    """The head is reached when its metric position lies at most this far (m) ahead along
    the edge (the robot stands at the corner of the intersection's carriageway square)."""
    arrive_radius: float = 10.0
    """... and at most this far away (m)."""
    arrive_blocked: float = 1.5
    """Or, however far along, when the sidewalk ends within this distance (m) towards the
    head (the robot stands at its corner of a wide junction: the detector reports the
    junction's centre, diagonally across); or, up to ``arrive_reach`` away, when it ends
    this near at a street (the perceived carriageway) along the edge."""
    arrive_reach: float = 15.0
    """See ``arrive_blocked`` (m). A corner of the junction of two 13 m streets lies 10.5 m
    from its centre (generated city 11: with ``arrive_radius`` alone, the robot stood at the
    corner, the head metric, and backed off and came again until the episode ended)."""
    head_pan_deg: float = 40.0
    """Pan towards the street side by this much (degrees) to see the next intersection."""
    stall_s: float = 4.0
    """No way forward for this long (s) starts the dead-end test; with the way ahead open
    the robot is too close to something to set off (``stuck``: the recovery backs off)."""
    swerve_deg: tuple[float, ...] = (0.0, 15.0, -15.0, 30.0, -30.0)
    """Directions tried (degrees off the edge's) when the way straight on is blocked."""
    look_again_m: float = 10.0
    """The sidewalk ends at a street (the perceived carriageway stops the way on) and the
    head's intersection has not been detected: the detector missed it (it misses a whole
    pass, SPEC's 10%), so drive back this far (m) along the edge and come again, once per
    edge. Farther than the detector's 8 m range: coming back is a new pass."""


class FollowSidewalk(MissionBehaviour):
    """Drive the plan's next action, "follow the road in direction θ until the next
    intersection", along the sidewalk; RUNNING while driving.

    It begins the edge in the route graph (its odometry from here), hands navigation a goal
    ``lookahead`` ahead along the edge's direction, short of what the fused grid shows
    occupied (the carriageway is entered only inside follow_person_across_street:
    ``allow_carriageway`` stays False), pans the head towards the street to see the next
    intersection, and marks the edge traversed once its head is metric and near (the
    intersection matcher made it so). FAILURE without an error when a street must be crossed
    first (the crossing branch's); with ``route_exhausted`` when no plan is left; with
    ``dead_end`` when the way ahead is blocked and the fused grid, with its observed blocking
    cells, has no path along the edge's direction to a frontier or far enough ahead; with
    ``stuck`` when it has found no direction to drive in for ``stall_s`` while the way ahead
    is open (it stands too close to something to set off). When what stops it is the
    perceived carriageway (the sidewalk ends at a street) and the head is not metric yet, the
    intersection detector missed the intersection: it drives back ``look_again_m`` along the
    edge and comes again (once per edge, :attr:`MissionMemory.looked_again`) before it
    reports ``stuck``; before, the robot backed off 1.4 m and drove up to the corner again
    until the stuck detector ended the episode (generated cities 11 and 15, the first
    edge). It does not begin an edge while
    another mission error waits for its recovery (FAILURE). Its goals keep off the perceived
    carriageway (``/carriageway``).

    Ports: in ``pose``, ``time``, ``route``, ``grid``, ``nav_status``, ``memory``,
    ``carriageway``, ``tracks``; out ``goal``, ``head_pan``, ``set_error``.
    """

    NAME = "follow_sidewalk"
    Params = FollowSidewalkParams
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(
        ("pose", "time", "route", "grid", "nav_status", "memory", "error", "carriageway", "tracks"),
        ("goal", "head_pan", "set_error"),
    )

    def initialise(self) -> None:
        self._stalled_since: float | None = None
        self._last_goal = None
        self._off: float | None = None  # the direction chosen (degrees off the edge's)

    def update(self) -> Status:
        g, pose, t = self.route(), self.pose(), self.now()
        if g is None or pose is None:
            return Status.FAILURE
        if g.following is None and self.value("error") is not None:
            # an error written earlier this tick (the leader lost on the carriageway) waits
            # for its recovery: setting off on the next edge first would drive away from it
            self.feedback_message = "a mission error waits for its recovery"
            return Status.FAILURE
        if g.following is None:
            edge = g.next_edge()
            if edge is None:
                return self.fail(ErrorCode.ROUTE_EXHAUSTED, "no way to the goal is known")
            if crossing_bearing(g, pose, edge) is not None:
                self.feedback_message = "a street must be crossed first"
                return Status.FAILURE
            g.begin_edge(edge.key, pose, t)
            self._stalled_since = None
            self.log_event("edge_begun", edge=list(edge.key))
        edge = g.edges.get(g.following) if g.following is not None else None
        if edge is None:  # deleted while driving (refined away or a dead end elsewhere)
            return Status.RUNNING
        head = g.nodes[edge.head]
        if edge.head != GOAL and head.metric and head.xy is not None:
            dx, dy = head.xy[0] - pose.x, head.xy[1] - pose.y
            if self._arrived(pose, dx, dy, edge.bearing):
                g.mark_traversed(t, pose)
                self.set_goal(None)
                self._set_output("head_pan", 0.0)
                self.log_event("arrived", node=edge.head)
                return Status.RUNNING
        mem = self.memory()
        back = mem.looked_again.get(edge.key) if mem is not None else None
        if back is not None:
            return self._look_again(edge, head.metric, pose, back)
        self._pan(g, edge, pose)
        return self._drive(g, edge, pose, t)

    def _look_again(
        self, edge: Any, found: bool, pose: Pose2D, back: tuple[float, float]
    ) -> Status:
        """Drive back to ``back`` along the edge, looking ahead; done there, when navigation
        ends there or fails, or once the head is metric (detected on the way)."""
        mem = self.memory()
        assert mem is not None
        nav = self.value("nav_status")
        ended = nav is not None and nav.state in (NavState.REACHED, NavState.FAILED)
        there = math.hypot(back[0] - pose.x, back[1] - pose.y) < 1.0
        if found or there or (ended and self._last_goal is not None):
            mem.looked_again[edge.key] = None
            self._last_goal = None
            self.set_goal(None)
            self.log_event("looked_again", edge=list(edge.key), found=found)
            return Status.RUNNING
        if self._last_goal is None:
            self.set_goal(NavGoal(back[0], back[1], 0.6))
        self._set_output("head_pan", 0.0)
        self.feedback_message = f"looking again for {edge.head}"
        return Status.RUNNING

    def _street_ahead(self, pose: Pose2D, bearing: float, within: float) -> bool:
        """Whether the sidewalk ends at a street within ``within`` (m) along ``bearing``: the
        perceived carriageway, not g^f, is what ends the way on there."""
        grid, cw, p = self.grid(), self._cw(), self.params
        if cw is None:
            return False
        with_cw = free_ray(grid, pose.x, pose.y, bearing, p.lookahead, carriageway=cw)
        if with_cw >= within:
            return False
        return free_ray(grid, pose.x, pose.y, bearing, p.lookahead) >= with_cw + 0.5

    def _start_looking_again(self, edge: Any, pose: Pose2D) -> bool:
        """Begin a second look for the head's intersection when the sidewalk ends at a
        street before it was detected (see the class docstring); False when that does not
        apply or was done on this edge."""
        mem, g = self.memory(), self.route()
        if mem is None or g is None or edge.head == GOAL or edge.key in mem.looked_again:
            return False
        if g.nodes[edge.head].metric or not self._street_ahead(pose, edge.bearing, 0.8):
            return False
        # back the way it came (towards where it began the edge), not against the edge's
        # bearing: a pointed bearing runs off the sidewalk's line by up to tens of degrees
        start = g.following_start
        back = edge.bearing + math.pi
        if start is not None and math.hypot(start.x - pose.x, start.y - pose.y) > 1.0:
            back = math.atan2(start.y - pose.y, start.x - pose.x)
        d = free_ray(
            self.grid(), pose.x, pose.y, back, self.params.look_again_m, carriageway=self._cw()
        )
        mem.looked_again[edge.key] = (pose.x + d * math.cos(back), pose.y + d * math.sin(back))
        self._last_goal = None
        self.log_event("look_again", edge=list(edge.key), back_m=round(d, 2))
        return True

    def _arrived(self, pose: Pose2D, dx: float, dy: float, bearing: float) -> bool:
        """At the metric head (``dx``, ``dy`` from the robot): near enough along the edge,
        or at the end of the sidewalk towards it, or at a street ending the sidewalk."""
        p, dist = self.params, math.hypot(dx, dy)
        along = dx * math.cos(bearing) + dy * math.sin(bearing)
        if dist <= p.arrive_radius:
            if along <= p.arrive_along:
                return True
            toward, cw = math.atan2(dy, dx), self._cw()
            free = free_ray(self.grid(), pose.x, pose.y, toward, p.arrive_blocked, carriageway=cw)
            if free < p.arrive_blocked:
                return True
        return dist <= p.arrive_reach and self._street_ahead(pose, bearing, p.arrive_blocked)

    def _people(self) -> np.ndarray:
        """(K, 2): where the people tracked this past second stand. The dead-end test looks
        past them (:data:`ace_bt.mission.perception.PERSON_CLEAR`): a person standing in the
        way is no reason to delete the street. The goals do not (navigation would be handed
        a goal through them, and a local stage that does not avoid people drives into
        them): the robot swerves round them, or, with no way past, backs off and tries
        again (``stuck``)."""
        return np.array([(tr.x, tr.y) for tr in self.fresh_tracks()], dtype=float).reshape(-1, 2)

    def _cw(self) -> CarriagewayMap | None:
        return self.value("carriageway")

    def _pan(self, g: RouteGraph, edge: Any, pose: Pose2D) -> None:
        """Look where the next intersection will appear: towards the street the edge runs
        along (the side of the tail's intersection), or along a pointed bearing."""
        pan = 0.0
        tail = g.nodes[edge.tail]
        if edge.origin is not None:  # pointed at: look that way
            pan = float(wrap_angle(edge.bearing - pose.theta))
        elif tail.xy is not None:
            ux, uy = math.cos(edge.bearing), math.sin(edge.bearing)
            side = ux * (tail.xy[1] - pose.y) - uy * (tail.xy[0] - pose.x)
            pan = math.copysign(math.radians(self.params.head_pan_deg), side)
        lim = math.radians(70.0)
        self._set_output("head_pan", float(max(-lim, min(lim, pan))))

    def _drive(self, g: RouteGraph, edge: Any, pose: Pose2D, t: float) -> Status:
        grid, cw = self.grid(), self._cw()
        p = self.params
        best, best_gain, best_off = None, 0.0, None
        kept = None
        for off in p.swerve_deg:
            phi = edge.bearing + math.radians(off)
            free = free_ray(grid, pose.x, pose.y, phi, p.lookahead, carriageway=cw)
            gain = free * math.cos(math.radians(off))
            if off == self._off:
                kept = (phi, free, gain)
            if gain > best_gain + 0.3:
                best, best_gain, best_off = (phi, free), gain, off
        # keep the direction chosen before unless another is clearly better: two about as
        # good would otherwise alternate, and navigation replan every tick
        if kept is not None and kept[2] >= 0.8 and kept[2] >= best_gain - 0.75:
            best, best_gain, best_off = (kept[0], kept[1]), kept[2], self._off
        self._off = best_off
        nav = self.value("nav_status")
        failed = nav is not None and nav.state is NavState.FAILED
        if best is None or best_gain < 0.8 or failed:
            if self._stalled_since is None:
                self._stalled_since = t
            if t - self._stalled_since >= p.stall_s:
                self._stalled_since = t
                self.set_goal(None)
                if not way_ahead(grid, pose, edge.bearing, people=self._people()):
                    return self.fail(ErrorCode.DEAD_END, "no way on along the edge")
                if self._start_looking_again(edge, pose):
                    return Status.RUNNING
                return self.fail(ErrorCode.STUCK, "no direction to set off in")
        else:
            self._stalled_since = None
        if best is None:
            self.set_goal(None)
            return Status.RUNNING
        phi, free = best
        goal = NavGoal(pose.x + free * math.cos(phi), pose.y + free * math.sin(phi), 0.6)
        last = getattr(self, "_last_goal", None)
        if (
            last is None
            or math.hypot(goal.x - last.x, goal.y - last.y) > 1.5
            or (math.hypot(last.x - pose.x, last.y - pose.y) < 2.0)
        ):
            self.set_goal(goal)
        self.feedback_message = f"following {edge.tail}->{edge.head}"
        return Status.RUNNING


# ========================================================================= go_to_place ==


class GoToPlace(MissionBehaviour):
    """Drive to the recognised goal place (or the nearest free cell to it); RUNNING until
    goal_reached takes over, FAILURE while the place is not recognised.
    Ports: in ``pose``, ``memory``, ``grid``; out ``goal``, ``head_pan``."""

    NAME = "go_to_place"
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(
        ("pose", "memory", "grid"), ("goal", "head_pan")
    )

    def initialise(self) -> None:
        self._last_goal = None

    def update(self) -> Status:
        mem, pose = self.memory(), self.pose()
        if mem is None or mem.place is None or pose is None:
            return Status.FAILURE
        x, y = nearest_free(self.grid(), *mem.place.xy)
        last = self._last_goal
        if last is None or math.hypot(last.x - x, last.y - y) > 0.5:
            self.set_goal(NavGoal(x, y, 0.8))
        self._set_output("head_pan", 0.0)
        self.feedback_message = f"to the place at ({x:.1f}, {y:.1f})"
        return Status.RUNNING


# ============================================================================= explore ==


@dataclass(frozen=True)
class ExploreParams:
    """Parameters of :class:`Explore`."""

    look_s: float = 8.0
    """Stand and look around (the head sweeping) this long before driving anywhere (s)."""
    sweep_deg: float = 80.0
    """The head sweeps this far either side (degrees)."""
    sweep_period_s: float = 8.0
    """... once in this many simulated seconds."""
    goal_s: float = 25.0
    """Pick a new exploration goal after this long (s)."""
    max_range: float = 15.0
    """A person within this distance (m), not asked yet, ends the search."""
    patrol_m: float = 8.0
    """Waiting at a corner for someone to lead it across, after each turn round the robot
    drives this far (m) back the way it came (its own trail) and returns, looking: someone
    walking by is seen sooner, and a robot standing 30 s is stuck (SPEC)."""


class Explore(MissionBehaviour):
    """Search for people (and streets): sweep the head, standing, then turning round on
    the spot, then drive to the exploration stage's best goals (``/exploration/goals``) on
    this side of any street it perceives; SUCCESS once a person the robot may ask is
    tracked (:meth:`MissionBehaviour.askable`, the rule approach_pedestrian chooses by; the
    ``no_person_found`` error is cleared).
    Waiting at a corner for someone to lead it across, it never wanders off over the street
    (frontiers may lie across it): it turns round, then patrols between the corner where it
    arrived and ``patrol_m`` back the way it came, looking, and again (before, it only looked
    and turned round, and the stuck detector ended the episode 30 s after it arrived:
    generated cities 13 and 17). FAILURE while another mission error waits for its
    recovery.

    Ports: in ``pose``, ``time``, ``tracks``, ``memory``, ``nav_status``, ``route``,
    ``grid``, ``carriageway``, ``goals`` (``/exploration/goals``); out ``goal``,
    ``head_pan``, ``set_error``.
    """

    NAME = "explore"
    Params = ExploreParams
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(
        ("pose", "time", "tracks", "memory", "nav_status", "error", "route", "grid", "carriageway"),
        ("goal", "head_pan", "set_error"),
    )
    INPUT_PORTS = {**INPUT_PORTS, "goals": _opt(tuple, "rated exploration goals")}  # noqa: RUF012
    DEFAULT_KEYS = {**DEFAULT_KEYS, "goals": "/exploration/goals"}  # noqa: RUF012

    def initialise(self) -> None:
        self._since: float | None = None
        self._goal_at = -math.inf
        self._last_goal = None
        self._tried: list[tuple[float, float]] = []
        self._turned: NavGoal | None = None
        self._legs: tuple[NavGoal, ...] | None = None  # the patrol's ends (corner, out)
        self._leg: int | None = None  # the end it drives to (None: turning round)
        self._leg_since = -math.inf

    def update(self) -> Status:
        pose, mem, t = self.pose(), self.memory(), self.now()
        if pose is None or mem is None:
            return Status.RUNNING
        error = self.value("error")
        if error is not None and error != ErrorCode.NO_PERSON_FOUND.value:
            return Status.FAILURE  # another error: its recovery comes first
        if self._since is None:
            self._since = t
            self.log_event("explore")
        found = self.askable(pose, mem, 1.0, self.params.max_range)
        if found:
            if error is not None:
                self.clear_error()
            self._set_output("head_pan", 0.0)
            self.set_goal(None)
            self.log_event("person_found", track=found[0].id)
            return Status.SUCCESS
        p = self.params
        phase = 2.0 * math.pi * (t - self._since) / p.sweep_period_s
        self._set_output("head_pan", math.radians(p.sweep_deg) * math.sin(phase))
        if t - self._since < p.look_s:
            self.set_goal(None)
            self.feedback_message = "looking around"
            return Status.RUNNING
        g = self.route()
        if g is not None and crossing_bearing(g, pose) is not None:
            return self._wait_at_corner(g, pose, t)
        if t - self._since < 2.0 * p.look_s:  # then the other way, turning on the spot
            return self._turn_round(pose, "looking behind")
        nav = self.value("nav_status")
        done = nav is not None and nav.state in (NavState.REACHED, NavState.FAILED)
        if self._last_goal is None or done or t - self._goal_at >= p.goal_s:
            goal = self._pick(pose)
            self._goal_at = t
            if goal is not None:
                self._tried.append((goal.x, goal.y))
                self.set_goal(NavGoal(goal.x, goal.y, 1.0))
        self.feedback_message = "exploring"
        return Status.RUNNING

    def _turn_round(self, pose: Pose2D, doing: str) -> Status:
        """Turn on the spot to face the other way (once per look; RUNNING)."""
        if self._turned is None:
            self._turned = NavGoal(
                pose.x, pose.y, 1.0, heading=float(wrap_angle(pose.theta + math.pi))
            )
        self.set_goal(self._turned)
        self.feedback_message = doing
        return Status.RUNNING

    def _across_street(self, pose: Pose2D, goal: ExplorationGoal) -> bool:
        cw = self.value("carriageway")
        if cw is None or not cw.mask.any():
            return False
        n = int(math.hypot(goal.x - pose.x, goal.y - pose.y) / 0.2) + 2
        s = np.linspace(0.0, 1.0, n)[:, None]
        return bool(
            cw.at(np.array([pose.x, pose.y]) + s * [goal.x - pose.x, goal.y - pose.y]).any()
        )

    def _wait_at_corner(self, g: RouteGraph, pose: Pose2D, t: float) -> Status:
        """Turn round (``look_s``), then patrol: drive to the farther of the corner (where
        the robot arrived at the node) and the point ``patrol_m`` back the way it came,
        then to the corner (each leg at most ``goal_s``), and again."""
        p = self.params
        if self._legs is None:
            self._legs = self._patrol_legs(g)
            self._leg, self._leg_since, self._turned = None, t, None
        if self._leg is None and t - self._leg_since < p.look_s:
            return self._turn_round(pose, "waiting for someone to lead across")
        if not self._legs:  # no room to patrol: turn round again
            self._leg_since, self._turned = t, None
            return Status.RUNNING
        nav = self.value("nav_status")
        leg = self._legs[self._leg] if self._leg is not None else None
        ended = nav is not None and nav.goal == leg and nav.state is not NavState.ACTIVE
        if self._leg is None:  # set off to the farther end
            corner, out = self._legs
            near = math.hypot(pose.x - corner.x, pose.y - corner.y)
            self._leg = 1 if near < math.hypot(pose.x - out.x, pose.y - out.y) else 0
            self._leg_since = t
        elif ended or t - self._leg_since >= p.goal_s:
            if self._leg == 0:  # back at the corner: turn round again
                self._leg, self._leg_since, self._turned = None, t, None
                self.set_goal(None)
                return Status.RUNNING
            self._leg, self._leg_since = 0, t
        self.set_goal(self._legs[self._leg])
        self.feedback_message = "looking for someone to lead across"
        return Status.RUNNING

    def _patrol_legs(self, g: RouteGraph) -> tuple[NavGoal, ...]:
        """(corner, out): where the robot arrived at the current node along the edge that
        brought it there, and ``patrol_m`` of driving back from there along its own trail
        (:meth:`MissionMemory.trail_back`: ground it drove, not a straight line, which cut
        through a building where the edge bent); () without such an edge or trail."""
        came = [e for e in g.incoming(g.current) if e.traversed and e.odometry is not None]
        mem = self.memory()
        if not came or mem is None:
            return ()
        odo = came[-1].odometry
        assert odo is not None
        cx, cy = odo.end.x, odo.end.y
        out = mem.trail_back(cx, cy, self.params.patrol_m)
        if out is None or math.hypot(out[0] - cx, out[1] - cy) < 1.5:
            return ()
        return (NavGoal(cx, cy, 0.6), NavGoal(out[0], out[1], 0.6))

    def _pick(self, pose: Pose2D) -> ExplorationGoal | None:
        """The best-rated exploration goal not tried yet (or the best of all), among those the
        robot reaches without crossing a street: one whose straight way from the robot runs
        over the perceived carriageway is left out (crossings are led; before, the robot set
        off for frontiers across the street and ran into the curb: generated city 16)."""
        goals = [g for g in self.value("goals") or () if not self._across_street(pose, g)]
        fresh = [
            g for g in goals if all(math.hypot(g.x - x, g.y - y) > 3.0 for x, y in self._tried)
        ]
        pool = fresh or goals
        return max(pool, key=lambda g: g.rating) if pool else None


# ========================================================================== recoveries ==


class NextPerson(MissionBehaviour):
    """Recovery of person_refused / person_dont_know / person_walked_away / person_ignored /
    route_conflict answered "no": the person addressed is not asked again (by track id, by
    where they stand, and, tracked again under a new id after walking on, by where their
    motion takes them: :func:`ace_bt.mission.memory.same_person`); nobody is engaged; the
    error is cleared, so the mission asks someone else. RUNNING (one tick). Ports: in
    ``memory``; out ``set_error``, ``engaged``, ``head_pan``, ``goal``."""

    NAME = "next_person"
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(
        ("memory", "time"), ("set_error", "engaged", "head_pan", "goal")
    )

    def update(self) -> Status:
        self.clear_error()
        self.engage(None)
        self._set_output("head_pan", 0.0)
        self.log_event("next_person")
        return Status.RUNNING


class DeleteConnection(MissionBehaviour):
    """Recovery of dead_end: delete the connection being driven from the route graph
    (ALGORITHMS §6, a conflict with the environment) and clear the error, so that another
    person is asked. RUNNING (one tick). Ports: in ``route``, ``time``, ``memory``; out
    ``set_error``, ``goal``."""

    NAME = "delete_connection"
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(
        ("route", "time", "memory"), ("set_error", "goal")
    )

    def update(self) -> Status:
        g = self.route()
        if g is not None and g.following is not None:
            edge = g.dead_end(self.now())
            self.log_event("connection_deleted", edge=list(edge))
        self.clear_error()
        self.set_goal(None)
        return Status.RUNNING


class ReturnToSidewalk(MissionBehaviour):
    """Recovery of lost_person (the leader lost on the carriageway): drive to the nearer
    sidewalk — where the crossing began, or, when the leader had got across before they were
    lost, where they were last seen (:attr:`MissionMemory.cross_to`), or the nearest cell the
    robot fits in there — with the carriageway allowed on the way, then clear the error so
    that someone else is asked. RUNNING until there, or until navigation fails to get there:
    then the error is cleared where the robot stands (``return_failed``), since waiting on a
    goal nobody can reach only ends the episode as stuck. (Always back to the start, a robot
    that had followed its leader up the far ramp and lost them as they walked on drove back
    over the street unled: munich_mini missions with leaders who walk off, seeds 4 and 7.)
    Ports: in ``pose``, ``memory``, ``nav_status``, ``grid``; out ``goal``, ``set_error``,
    ``leader``."""

    NAME = "return_to_sidewalk"
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(
        ("pose", "memory", "nav_status", "time", "grid"), ("goal", "set_error", "leader")
    )

    def initialise(self) -> None:
        self._last_goal = None
        self._back: tuple[float, float] | None = None

    def update(self) -> Status:
        mem, pose = self.memory(), self.pose()
        if mem is None or pose is None:
            return Status.FAILURE
        mem.leader = None
        self.reset_port("leader")
        sides = [xy for xy in (mem.cross_from, mem.cross_to) if xy is not None]
        back = min(sides, key=lambda xy: math.hypot(pose.x - xy[0], pose.y - xy[1]), default=None)
        if back is None or math.hypot(pose.x - back[0], pose.y - back[1]) <= 0.8:
            return self._done(mem, "back_on_sidewalk")
        nav = self.value("nav_status")
        if (
            nav is not None
            and nav.state is NavState.FAILED
            and self._last_goal is not None
            and nav.goal == self._last_goal
        ):
            return self._done(mem, "return_failed", why=nav.error or "")
        if back != self._back:  # chosen once per side: a goal that moved would be replanned
            self._back = back
            gx, gy = nearest_free(self.grid(), back[0], back[1], search=1.5)
            self.set_goal(NavGoal(gx, gy, 0.6, allow_carriageway=True))
        self.feedback_message = "back to the sidewalk"
        return Status.RUNNING

    def _done(self, mem: MissionMemory, event: str, **fields: Any) -> Status:
        """Back (or as far back as navigation gets): the crossing is over; ask again."""
        mem.cross_from = mem.cross_to = None
        self.clear_error()
        self.set_goal(None)
        self.log_event(event, **fields)
        return Status.RUNNING


@dataclass(frozen=True)
class BackOffParams:
    """Parameters of :class:`BackOff`."""

    distance: float = 1.0
    """Drive this far (m) away from what blocked the robot."""
    step_deg: float = 15.0
    """Directions tried round the robot, this far apart (degrees)."""
    clearance: float = 0.42
    """A direction is open while nothing in g^f lies within this of its line (m): the robot's
    radius and a little, less than the planners' margin, since the robot stands close."""
    person_clearance: float = 0.9
    """... and no tracked person within this of it (m)."""
    timeout_s: float = 10.0
    """Give up backing off after this long (s) and let the branch try again."""


class BackOff(MissionBehaviour):
    """Recovery of stuck (the safety guard held the robot its 8 s, or follow_sidewalk found
    no direction to set off in): back away from what is in the way, then let the branch that
    was running plan again from there.

    What blocked lies ahead (the guard's footprint runs along the direction of motion), so
    it drives ``distance`` along the most open direction, preferring those pointing back:
    each direction every ``step_deg`` round the robot scores its free length in g^f (and
    clear of tracked people; off the perceived carriageway unless the robot stands on it or
    a person is leading it across) weighted from 0.25 (straight on) to 1 (straight back).
    With no open direction it turns on the spot to face away. It clears the error once there,
    when navigation fails, or after ``timeout_s``: the tree's branches run again and their
    goals are planned afresh (navigation plans round standing people and what the map
    shows). Why not "excuse me": the simulated pedestrians do not make way when asked, and a
    person who keeps standing is planned round after a step back. RUNNING throughout.

    Ports: in ``pose``, ``time``, ``grid``, ``tracks``, ``nav_status``, ``memory``,
    ``carriageway``; out ``goal``, ``set_error``, ``head_pan``.
    """

    NAME = "back_off"
    Params = BackOffParams
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = ports(
        ("pose", "time", "grid", "tracks", "nav_status", "memory", "carriageway"),
        ("goal", "set_error", "head_pan"),
    )

    def initialise(self) -> None:
        self._since: float | None = None
        self._last_goal = None
        self._target: NavGoal | None = None

    def update(self) -> Status:
        pose, t = self.pose(), self.now()
        if pose is None:
            return Status.RUNNING
        if self._since is None:
            self._since = t
            self._target = self.retreat(pose)
            self.set_goal(self._target)
            self._set_output("head_pan", 0.0)
            self.log_event(
                "back_off",
                to=[round(self._target.x, 2), round(self._target.y, 2)],
                heading=self._target.heading,
            )
        nav = self.value("nav_status")
        state = nav.state if nav is not None and nav.goal == self._target else None
        if state in (NavState.REACHED, NavState.FAILED) or t - self._since >= self.params.timeout_s:
            self.set_goal(None)
            self.clear_error()
            self.log_event("backed_off", how=state.value if state else "timeout")
            return Status.RUNNING
        self.feedback_message = "backing off"
        return Status.RUNNING

    def retreat(self, pose: Pose2D) -> NavGoal:
        """The goal to back off to (see the class docstring)."""
        p = self.params
        mem, cw = self.memory(), self.value("carriageway")
        on_road = cw is not None and bool(cw.at(np.array([[pose.x, pose.y]]))[0])
        allow = on_road or (mem is not None and mem.leader is not None)
        people = [(tr.x, tr.y) for tr in self.fresh_tracks()]
        best, best_score = None, 0.0
        for k in range(round(360.0 / p.step_deg)):
            phi = pose.theta + math.pi + math.radians(k * p.step_deg)
            free = free_ray(
                self.grid(), pose.x, pose.y, phi, p.distance, p.clearance, None if allow else cw
            )
            free = min(free, self._clear_of(people, pose, phi, free))
            back = 0.5 * (1.0 - math.cos(phi - pose.theta))
            score = free * (0.25 + 0.75 * back)
            if score > best_score + 1e-9:
                best, best_score = (phi, free), score
        if best is None or best[1] < 0.3:
            return NavGoal(
                pose.x, pose.y, 0.3, allow_carriageway=allow,
                heading=float(wrap_angle(pose.theta + math.pi)), heading_tolerance=0.3,
            )  # fmt: skip
        phi, free = best
        x, y = pose.x + free * math.cos(phi), pose.y + free * math.sin(phi)
        return NavGoal(x, y, 0.25, allow_carriageway=allow)

    def _clear_of(
        self, people: list[tuple[float, float]], pose: Pose2D, phi: float, length: float
    ) -> float:
        """How far along ``phi`` (up to ``length``) the line keeps ``person_clearance`` from
        every tracked person."""
        ux, uy = math.cos(phi), math.sin(phi)
        out = length
        for x, y in people:
            along = (x - pose.x) * ux + (y - pose.y) * uy
            side = abs(-(x - pose.x) * uy + (y - pose.y) * ux)
            if along <= 0.0 or side >= self.params.person_clearance:
                continue
            reach = along - math.sqrt(self.params.person_clearance**2 - side**2)
            out = min(out, max(reach, 0.0))
        return out


BEHAVIOURS: list[type] = [
    UpdateRoute,
    GoalReached,
    PlaceSeen,
    RouteKnown,
    AtIntersection,
    StreetCrossingAhead,
    PersonVisible,
    PersonLeading,
    FollowSidewalk,
    GoToPlace,
    Explore,
    NextPerson,
    DeleteConnection,
    ReturnToSidewalk,
    BackOff,
]
"""Collected by :mod:`ace_bt.behaviours`."""
