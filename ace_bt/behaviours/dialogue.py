"""The mission's behaviours that deal with people: approach one, ask the way (SPEC "Dialogue
protocol"), make sure of a doubtful answer, be led across a street.

What it is: ``approach_pedestrian`` (pick a tracked person not asked yet, reach talking
distance — SPEC hearing: stopped within 1.0 m edge to edge, facing them — and face them),
``ask_directions`` (help → direction (coarse, the head pans that way) → pick (fine) → route
buttons → "would you lead me across?" when a street lies ahead, naming it by bearing → thank
you; an answer in conflict with the route graph leaves ``route_conflict`` for
``confirm_answer``, which asks "are you sure?"), and ``follow_person_across_street`` (follow
the leader at a safe distance over the ramps and across; the only behaviour whose navigation
goals allow the carriageway). Each question waits for the reply that answers it on
``/hri/replies``; none within :data:`~ace_bt.messages.HRI_REPLY_TIMEOUT_S` is
``person_ignored``. What it is not: the HRI channel (the simulator's) or the route graph's
rules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from py_trees.common import Status

from ace_bt.behaviours.mission import _IN, _KEYS, MissionBehaviour, ports
from ace_bt.errors import ErrorCode
from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.messages import (
    HRI_REPLY_TIMEOUT_S,
    HriReply,
    NavGoal,
    NavState,
    Question,
    ReplyKind,
    Track,
    Turn,
    Utterance,
)
from ace_bt.mission.perception import crossing_bearing, nearest_free
from ace_bt.mission.route_graph import GOAL, START, TURN_ANGLE, Answer
from ace_bt.robot import RobotSpec
from ace_bt.tree.behaviour import PortInformation

PERSON_RADIUS = 0.25
"""A pedestrian's radius (SPEC), for edge-to-edge distances from track centres."""
ROBOT_RADIUS = RobotSpec().radius
"""The robot disc's radius (SPEC), for the same edge-to-edge distances."""
HEAD_PAN_MAX = 1.55
"""The camera pans this far either side (rad; the robot's head reaches about 90°)."""

_TALK_IN = ("pose", "time", "route", "memory", "tracks", "velocity", "error", "grid")
_TALK_OUT = ("goal", "head_pan", "set_error", "engaged", "leader")


def _talk_ports() -> tuple[dict[str, PortInformation], dict[str, PortInformation], dict[str, str]]:
    ins, outs, keys = ports(_TALK_IN, _TALK_OUT)
    ins = {
        **ins,
        "replies": PortInformation(tuple, required=False, description="this tick's HRI replies"),
        "goal_name": PortInformation(str, required=False, description="the place to reach"),
        "engaged_in": PortInformation(int, required=False, description="the person engaged"),
        "carriageway": _IN["carriageway"],
    }
    outs = {**outs, "say": PortInformation(Utterance, description="what to say")}
    keys = {
        **keys,
        "replies": "/hri/replies",
        "goal_name": "/goal_name",
        "engaged_in": "/mission/engaged_track",
        "carriageway": "/carriageway",
        "say": "/hri/say",
    }
    return ins, outs, keys


class TalkingBehaviour(MissionBehaviour):
    """Helpers for the behaviours that speak (not registered itself)."""

    def track(self, track_id: int | None, max_age: float = 3.0) -> Track | None:
        if track_id is None:
            return None
        for tr in self.fresh_tracks(max_age):
            if tr.id == track_id:
                return tr
        return None

    def say(self, question: Question, bearing: float | None = None) -> Utterance:
        utt = Utterance(self.now(), question, str(self.value("goal_name") or ""), bearing)
        self._set_output("say", utt)
        self._asked = utt
        return utt

    def reply(self) -> HriReply | None:
        """The reply to the last utterance, if it arrived this tick."""
        asked = getattr(self, "_asked", None)
        if asked is None:
            return None
        for r in self.value("replies") or ():
            if r.answers(asked):
                return r
        return None

    def ignored(self) -> bool:
        asked = getattr(self, "_asked", None)
        return asked is not None and self.now() - asked.stamp >= HRI_REPLY_TIMEOUT_S

    def done_with(self, track_id: int | None, where: Track | None) -> None:
        """The person is not asked again: by id, by where they stand, and, tracked again
        under a new id after they walked on, by where they walk (``where``: their track now;
        :meth:`ace_bt.mission.memory.MissionMemory.addressed`)."""
        mem = self.memory()
        if mem is None or track_id is None:
            return
        mem.addressed(int(track_id), where)


# ================================================================ approach_pedestrian ==


@dataclass(frozen=True)
class ApproachParams:
    """Parameters of :class:`ApproachPedestrian`."""

    max_range: float = 15.0
    """Only people tracked within this distance (m) are approached."""
    gap: float = 0.7
    """Stop this far from them, edge to edge (m; SPEC hearing: at most 1.0): clear of the
    disc navigation plans round a standing person (0.75 m and the robot's radius)."""
    timeout_s: float = 60.0
    """Give up on a person not reached in this long (s) and try another."""
    max_age: float = 8.0
    """People tracked this recently count (s): a person passed a moment ago, now out of the
    camera's view, is still there (the tracker coasts them this long)."""


class ApproachPedestrian(TalkingBehaviour):
    """Approach a person not asked yet (by track id), nearest first: drive to talking
    distance on the robot's side of them and turn to face them (``NavGoal.heading``);
    SUCCESS once stopped within hearing distance facing them. The person is
    ``/mission/engaged_track`` from the choice on. FAILURE with ``no_person_found`` when
    nobody is in sight; FAILURE (the person marked asked) when they are lost or not reached in
    ``timeout_s``.

    Ports: in ``pose``, ``time``, ``route``, ``memory``, ``tracks``, ``velocity``,
    ``nav_status``; out ``goal``, ``head_pan``, ``set_error``, ``engaged``.
    """

    NAME = "approach_pedestrian"
    Params = ApproachParams
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = _talk_ports()
    INPUT_PORTS = {**INPUT_PORTS, "nav_status": _IN["nav_status"]}  # noqa: RUF012
    DEFAULT_KEYS = {**DEFAULT_KEYS, "nav_status": _KEYS["nav_status"]}  # noqa: RUF012

    def initialise(self) -> None:
        self._target: int | None = None
        self._since = self.now()
        self._last_goal = None
        self._aim: tuple[float, float] | None = None

    def update(self) -> Status:
        pose, mem, t = self.pose(), self.memory(), self.now()
        if pose is None or mem is None:
            return Status.FAILURE
        person = self.track(self._target, self.params.max_age)
        if person is None:
            if self._target is not None:  # lost from sight: someone else
                self.log_event("person_lost", track=self._target)
                self.done_with(self._target, None)
                return self._give_up()
            found = self.askable(pose, mem, self.params.max_age, self.params.max_range)
            if not found:
                return self.fail(ErrorCode.NO_PERSON_FOUND, "nobody in sight")
            person = found[0]
            self._target, self._since = person.id, t
            self.engage(person.id)
            self.log_event("approach", track=person.id, at=[person.x, person.y])
        if t - self._since > self.params.timeout_s:
            self.done_with(person.id, person)
            self.log_event("approach_timeout", track=person.id)
            return self._give_up()
        dx, dy = person.x - pose.x, person.y - pose.y
        dist = math.hypot(dx, dy)
        facing = abs(float(wrap_angle(math.atan2(dy, dx) - pose.theta)))
        v, w = self.value("velocity") or (0.0, 0.0)
        gap = dist - ROBOT_RADIUS - PERSON_RADIUS
        if gap <= 0.9 and facing <= math.radians(20.0) and abs(v) < 0.03 and abs(w) < 0.03:
            self.set_goal(None)
            self.feedback_message = f"in front of person {person.id}"
            return Status.SUCCESS
        self._head_for(person, pose)
        return Status.RUNNING

    def _spot(self, person: Track, pose: Pose2D, stand: float) -> tuple[float, float]:
        """Where to stand to talk: on the robot's side of the person; but when they will be
        asked to lead across, beside them, off their way: they walk the direction across (to
        the ramp, then over the street), so the robot stands to one side of that line (the
        side nearer the robot, of those it fits in, in the fused grid and off the perceived
        carriageway): they then walk past the robot, not through it."""
        crossing = self.crossing_here(pose)
        if crossing is not None:
            ux, uy = math.cos(crossing[0]), math.sin(crossing[0])
            cw = self.value("carriageway")
            spots = []
            for sign in (1.0, -1.0):  # either side of the person's way across
                bx, by = person.x - sign * stand * uy, person.y + sign * stand * ux
                fx, fy = nearest_free(self.grid(), bx, by)
                on_road = cw is not None and bool(cw.at(np.array([[bx, by]]))[0])
                if math.hypot(fx - bx, fy - by) < 0.2 and not on_road:
                    spots.append((math.hypot(bx - pose.x, by - pose.y), (bx, by)))
            if spots:
                return min(spots)[1]
        dx, dy = pose.x - person.x, pose.y - person.y
        d = max(math.hypot(dx, dy), 1e-6)
        if d < stand:  # already closer than the spot: stay, only turn
            return pose.x, pose.y
        return person.x + stand * dx / d, person.y + stand * dy / d

    def _head_for(self, person: Track, pose: Pose2D) -> None:
        """Talking distance from the person (see :meth:`_spot`), facing them; the spot is
        kept while they stand (re-aimed when they moved, or when navigation reached it and
        the robot is still out of hearing: the spot was chosen from afar, where the track's
        position and the pose estimate are less sure)."""
        stand = self.params.gap + ROBOT_RADIUS + PERSON_RADIUS
        nav = self.value("nav_status")
        there = nav is not None and nav.state is NavState.REACHED and nav.goal == self._last_goal
        if (
            self._aim is None
            or math.hypot(person.x - self._aim[0], person.y - self._aim[1]) > 0.4
            or there
        ):
            self._aim = (person.x, person.y)
            gx, gy = self._spot(person, pose, stand)
            heading = math.atan2(person.y - gy, person.x - gx)
            self.set_goal(NavGoal(gx, gy, 0.2, heading=heading, heading_tolerance=0.12))
        bearing = float(wrap_angle(math.atan2(person.y - pose.y, person.x - pose.x) - pose.theta))
        self._set_output("head_pan", max(-HEAD_PAN_MAX, min(HEAD_PAN_MAX, bearing)))
        self.feedback_message = f"approaching person {person.id}"

    def _give_up(self) -> Status:
        self.engage(None)
        self.set_goal(None)
        self._target = None
        return Status.FAILURE


# ===================================================================== ask_directions ==


_FAILURES = {
    ReplyKind.REFUSE: ErrorCode.PERSON_REFUSED,
    ReplyKind.DONT_KNOW: ErrorCode.PERSON_DONT_KNOW,
    ReplyKind.WALK_AWAY: ErrorCode.PERSON_WALKED_AWAY,
}


@dataclass(frozen=True)
class AskParams:
    """Parameters of :class:`AskDirections`."""

    walk_away_m: float = 2.5
    """The person counts as walked away when their track is this far (m, edge to edge)."""
    ask_crossing: bool = True
    """Ask "would you lead me across?" when a street lies ahead."""


class AskDirections(TalkingBehaviour):
    """The dialogue protocol with the engaged person (SPEC), one question and one reply at a
    time: HELP → DIRECTION (coarse pointing; the head pans that way) → PICK (the exact
    direction) → ROUTE (the buttons) → the answer laid over the route graph → CROSS_STREET
    when a street must be crossed before the next action (the utterance names it by bearing,
    robot frame) → THANKS (after a crossing, follow_person_across_street thanks).

    SUCCESS once the answer is applied (and, with a crossing ahead, the person agreed to
    lead: ``/mission/leader``). FAILURE with ``person_refused`` / ``person_dont_know`` /
    ``person_walked_away`` (a reply, or their track leaving) / ``person_ignored`` (no reply
    within HRI_REPLY_TIMEOUT_S) — the person is not asked again; with ``route_conflict`` when
    the answer is implausible (held in the graph, the person still engaged: confirm_answer
    asks "are you sure?"). A refusal to lead ends the talk with thanks (SUCCESS: the way is
    known; someone else is asked to lead).

    Ports: in ``pose``, ``time``, ``route``, ``memory``, ``tracks``, ``velocity``,
    ``replies`` (``/hri/replies``), ``goal_name``, ``engaged_in``; out ``say``, ``goal``,
    ``head_pan``, ``set_error``, ``engaged``, ``leader``.
    """

    NAME = "ask_directions"
    Params = AskParams
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = _talk_ports()

    def initialise(self) -> None:
        self._step: Question | None = None
        self._asked = None
        self._coarse: float | None = None
        self._fine: float | None = None
        self._pose_asked: Pose2D | None = None
        self._person: int | None = self.value("engaged_in")
        self._where: Track | None = None
        mem, g, pose = self.memory(), self.route(), self.pose()
        # someone who told the way before, met again where the street must be crossed, is
        # only asked to lead
        self._lead_only = (
            mem is not None
            and self._person in mem.told
            and g is not None
            and pose is not None
            and crossing_bearing(g, pose) is not None
        )

    def update(self) -> Status:
        pose = self.pose()
        if pose is None or self._person is None:
            return Status.FAILURE
        self.set_goal(None)  # stand still: people hear a robot that has stopped
        person = self.track(self._person)
        if person is not None:
            self._where = person
            gap = math.hypot(person.x - pose.x, person.y - pose.y) - ROBOT_RADIUS - PERSON_RADIUS
            if gap > self.params.walk_away_m:
                return self._end(ErrorCode.PERSON_WALKED_AWAY, "they walked away", thank=False)
        if self._step is None:
            self._step = Question.HELP
            self.say(Question.HELP)
            self.log_event("ask", track=self._person)
            return Status.RUNNING
        reply = self.reply()
        if reply is None:
            if self.ignored():
                return self._end(ErrorCode.PERSON_IGNORED, "no reply", thank=False)
            return Status.RUNNING
        return self._next(reply, pose)

    def _next(self, reply: HriReply, pose: Pose2D) -> Status:
        kind = ReplyKind(reply.kind)
        step = self._step
        if kind in _FAILURES:
            return self._end(_FAILURES[kind], f"{kind.value} to {step.value}", thank=True)
        if step == Question.HELP:
            if self._lead_only:
                self.log_event("ask_to_lead", track=self._person)
                return self.after_answer(pose)
            return self._ask(Question.DIRECTION)
        if step == Question.DIRECTION:
            if reply.coarse_bearing is None:
                return self._end(ErrorCode.PERSON_DONT_KNOW, "no pointing", thank=True)
            self._coarse = reply.coarse_bearing
            self._pose_asked = pose
            self._set_output("head_pan", max(-1.5, min(1.5, float(self._coarse))))
            return self._ask(Question.PICK)
        if step == Question.PICK:
            self._fine = reply.fine_bearing if reply.fine_bearing is not None else self._coarse
            return self._ask(Question.ROUTE)
        if step == Question.ROUTE:
            return self._answer(reply, pose)
        if step == Question.CROSS_STREET:
            if kind is ReplyKind.YES:
                mem = self.memory()
                assert mem is not None
                mem.leader = self._person
                mem.crossing += 1
                mem.cross_from, mem.cross_to = (pose.x, pose.y), None
                g = self.route()
                mem.cross_bearing = crossing_bearing(g, pose) if g is not None else None
                self._set_output("leader", int(self._person))  # type: ignore[arg-type]
                self.log_event("leader", track=self._person)
                self._set_output("head_pan", 0.0)
                return Status.SUCCESS
            self.log_event("no_lead", track=self._person)
            return self._thank_and_succeed()
        return Status.RUNNING

    def _ask(self, question: Question, bearing: float | None = None) -> Status:
        self._step = question
        self.say(question, bearing)
        return Status.RUNNING

    def _answer(self, reply: HriReply, pose: Pose2D) -> Status:
        g, mem = self.route(), self.memory()
        assert g is not None and mem is not None
        at = self._pose_asked or pose
        answer = self._here_first(
            Answer(
                at,
                float(wrap_angle(at.theta + float(self._fine))),  # type: ignore[arg-type]
                tuple(reply.route),
                self.now(),
                self._person,
            )
        )
        result = g.add_answer(answer)
        self.log_event(
            "answer",
            track=self._person,
            applied=result.applied,
            bearing_deg=math.degrees(answer.bearing),
            route=[t.value for t in answer.turns],
            conflict=result.conflict.kind.value if result.conflict else None,
        )
        self._set_output("head_pan", 0.0)
        if not result.applied:
            self._set_output("set_error", ErrorCode.ROUTE_CONFLICT.value)
            self.feedback_message = "the answer conflicts with the route graph"
            return Status.FAILURE
        mem.told.add(int(self._person))  # type: ignore[arg-type]
        return self.after_answer(pose)

    def _here_first(self, answer: Answer) -> Answer:
        """An answer that points at the intersection the robot stands at (people a few
        metres from it point at it, then turn there) starts from that node: its first leg
        leaves the node in the direction of the first turn, snapped to the street seen
        there, and the turns after it follow."""
        g = self.route()
        if g is None or g.following is not None or not answer.turns:
            return answer
        node = g.nodes[g.current]
        if g.current in (START, GOAL) or not node.metric or node.xy is None:
            return answer
        dx, dy = node.xy[0] - answer.pose.x, node.xy[1] - answer.pose.y
        to_node = math.atan2(dy, dx)
        if math.hypot(dx, dy) > 15.0 or abs(wrap_angle(answer.bearing - to_node)) > math.radians(
            20.0
        ):
            return answer
        bearing = float(wrap_angle(to_node + TURN_ANGLE[Turn(answer.turns[0])]))
        if node.bearings:
            bearing = min(node.bearings, key=lambda b: abs(float(wrap_angle(b - bearing))))
        self.log_event("pointed_here", node=g.current, bearing_deg=math.degrees(bearing))
        here = Pose2D(node.xy[0], node.xy[1], bearing)
        return Answer(here, bearing, answer.turns[1:], answer.stamp, answer.person)

    def after_answer(self, pose: Pose2D) -> Status:
        """Ask to be led across when a street lies ahead, else thank."""
        g = self.route()
        across = crossing_bearing(g, pose) if g is not None else None
        if across is not None and self.params.ask_crossing:
            mem = self.memory()
            if mem is not None and self._person is not None:
                mem.lead_asked.add(int(self._person))
            return self._ask(Question.CROSS_STREET, float(wrap_angle(across - pose.theta)))
        return self._thank_and_succeed()

    def _thank_and_succeed(self) -> Status:
        self.say(Question.THANKS)
        self.done_with(self._person, self._where)
        self.engage(None)
        self._set_output("head_pan", 0.0)
        return Status.SUCCESS

    def _end(self, code: ErrorCode, why: str, thank: bool) -> Status:
        if thank:
            self.say(Question.THANKS)
        self.done_with(self._person, self._where)
        self._set_output("head_pan", 0.0)
        self.log_event("person_done", track=self._person, why=code.value)
        return self.fail(code, why)


# ===================================================================== confirm_answer ==


class ConfirmAnswer(AskDirections):
    """Recovery of route_conflict: ask the engaged person "are you sure?". "Yes": the held
    answer is applied and the connections it contradicts lowered (ALGORITHMS §6), then the
    talk goes on as after any answer (lead me across, thanks); "no" (or anything else): the
    answer is discarded, the person thanked and not asked again, and the error cleared: the
    mission asks another person. SUCCESS when done.

    Ports: as ask_directions.
    """

    NAME = "confirm_answer"

    def update(self) -> Status:
        pose, g = self.pose(), self.route()
        if pose is None or g is None or self._person is None:
            return Status.FAILURE
        if g.pending is None:
            self.clear_error()
            return Status.FAILURE
        self.set_goal(None)
        if self._step is None:
            self._step = Question.CONFIRM
            self.say(Question.CONFIRM)
            return Status.RUNNING
        if self._step != Question.CONFIRM:
            return super().update()
        reply = self.reply()
        if reply is None:
            if self.ignored():
                g.discard()
                return self._end(ErrorCode.PERSON_IGNORED, "no reply", thank=False)
            return Status.RUNNING
        if ReplyKind(reply.kind) is ReplyKind.YES:
            result = g.confirm(self.now())
            mem = self.memory()
            if mem is not None:
                mem.told.add(int(self._person))
            self.log_event(
                "confirmed", track=self._person, lowered=[list(e) for e in result.lowered]
            )
            self.clear_error()
            return self.after_answer(pose)
        g.discard()
        self.log_event("discarded", track=self._person)
        self.clear_error()
        self.say(Question.THANKS)
        self.done_with(self._person, self._where)
        self.engage(None)
        return Status.SUCCESS


# ======================================================== follow_person_across_street ==


@dataclass(frozen=True)
class FollowPersonParams:
    """Parameters of :class:`FollowPersonAcrossStreet`."""

    distance: float = 1.6
    """Keep this far behind the leader (m, centre to centre) along the way they walked, while
    they walk: 0.95 m edge to edge, well inside SPEC's "led" (the leader within 3 m ahead)."""
    close_distance: float = 1.2
    """... and this far once they stand (m, centre to centre; 0.55 m edge to edge, outside
    the local stage's 0.5 m from people): a leader who stopped on the far side stands ~1.5 m
    past the top of its ramp, so the robot closes in far enough to stand on the sidewalk, not
    on the ramp (and a leader waiting mid-street sees it come up to them). With 1.3 (and
    crossed within 1.5 m) munich_mini seed 4 declared crossed 4 cm short of the ramp's top,
    and the sidewalk behaviours found no way on from there."""
    enter_gap: float = 2.5
    """The robot drives onto the carriageway (as it perceives it, ``/carriageway``) only while
    the leader is at most this far ahead of it (m, edge to edge, along the direction across)
    or stands waiting for it: a leader who walks on farther ahead is waited for where the robot
    is (on the sidewalk or the ramp), 0.5 m inside SPEC's 3 m for the robot's lag (it is
    slower than a person down a ramp and turning)."""
    clear_ahead: float = 1.5
    """The robot is off the carriageway when no perceived carriageway cell lies under its disc
    nor within this (m) ahead of it (the half disc towards the direction across): the layer
    has holes where the leader's body hid the ground, along the very line the robot follows,
    and a leader who stops mid-street still has carriageway beside and ahead of them."""
    face_turn: float = 1.2
    """The leader more than this far off the robot's heading (rad; or where they were last
    seen, while they are out of sight), the robot first turns on the spot to face them, until
    within 0.5 rad: the head's pan and the camera's field of view keep them in sight then,
    whichever way they walk (given a goal behind it, the local stage may swing round the
    long way)."""
    lost_s: float = 3.0
    """The leader unseen this long (s) is lost (``lost_person``)."""
    timeout_s: float = 120.0
    """A crossing not finished in this long (s) counts as the leader lost."""
    min_travel: float = 5.0
    """The leader has crossed once they walked this far (m) from the start and stopped."""
    still_s: float = 2.0
    """... stood (slower than 0.15 m/s) this long (s), the robot off the carriageway within
    ``close_distance`` + 0.2 m of them (centre to centre: it has closed in, to 0.15 m of the
    point ``close_distance`` behind them on their trail)."""


class FollowPersonAcrossStreet(TalkingBehaviour):
    """Follow the person who agreed to lead (``/mission/leader``) over the ramps and across
    the street, ``distance`` behind them in their footsteps (``close_distance`` once they
    stand); the only behaviour whose navigation goals allow the carriageway
    (``NavGoal.allow_carriageway``). It drives onto the carriageway it perceives only while
    the leader is within ``enter_gap`` ahead or waits for it, and before they have walked
    ``distance`` it waits where it stands (beside their way, where it talked to them) facing
    them rather than driving round them. SUCCESS (with thanks) once they stopped on the far
    side with the robot close behind them and, by its own perception, off the carriageway —
    or once the robot, having been on the carriageway, is off it again while a leader who
    crossed walks on or is out of sight (people who led someone across go their way; they
    are not lost then: the lead is over); FAILURE with ``lost_person`` when the leader is lost
    from sight otherwise (the recovery drives back to the sidewalk).

    Ports: in ``pose``, ``time``, ``memory``, ``tracks``, ``carriageway``, ...; out ``goal``,
    ``head_pan``, ``say``, ``set_error``, ``engaged``, ``leader``.
    """

    NAME = "follow_person_across_street"
    Params = FollowPersonParams
    INPUT_PORTS, OUTPUT_PORTS, DEFAULT_KEYS = _talk_ports()

    _crossing: int | None = None  # the MissionMemory.crossing that _begin's state is for

    def initialise(self) -> None:
        # Re-entered after a pre-emption (a back-off, the safety guard) the crossing goes on:
        # what was seen of it stays (the leader's start and trail, the robot's start, whether
        # it has been on the carriageway); only the goal is set afresh and the leader given
        # lost_s to be seen again. (Starting afresh, a robot backed off on the far ramp lost
        # its leader with no record that they had crossed, and its recovery drove back over
        # the street unled: munich_mini mission seed 0.)
        self._seen = self.now()
        self._still_since: float | None = None
        self._last_goal = None

    def _begin(self, crossing: int) -> None:
        """A new crossing: forget the last one."""
        self._crossing = crossing
        self._start: tuple[float, float] | None = None
        self._since = self.now()
        self._seen = self.now()
        self._seen_at: tuple[float, float] | None = None  # where the leader was last seen
        self._trail: list[tuple[float, float]] = []  # where the leader walked
        self._last: Track | None = None  # the leader as last seen
        self._was_on = False  # the robot has stood on the carriageway during this crossing
        self._robot_start: tuple[float, float] | None = None  # where it was when they set off

    def update(self) -> Status:
        pose, mem, t = self.pose(), self.memory(), self.now()
        if pose is None or mem is None or mem.leader is None:
            return Status.FAILURE
        if mem.crossing != self._crossing:
            self._begin(mem.crossing)
        self._was_on = self._was_on or self._on_carriageway(np.array([[pose.x, pose.y]]))
        leader = self.track(mem.leader, max_age=0.5)
        if leader is None:
            if t - self._seen >= self.params.lost_s:
                if self._last is not None and self._across(pose, mem, self._last):
                    return self._crossed(mem, self._last)
                return self._lost(mem, "the leader is out of sight")
            going = self._last_goal is not None and self._last_goal.heading is None
            if going and t - self._seen < 1.0:
                return Status.RUNNING  # a moment out of sight: on along their trail
            if self._seen_at is not None:  # look for them where they were last seen
                self._wait_facing(self._seen_at[0], self._seen_at[1], pose)
            else:
                self.set_goal(None)
            return Status.RUNNING
        self._seen, self._seen_at, self._last = t, (leader.x, leader.y), leader
        if self.read("engaged_in") != leader.id:  # tracked again under a new id (UpdateRoute)
            self.engage(leader.id)
            self._set_output("leader", int(leader.id))
        if self._start is None:
            self._start, self._robot_start = (leader.x, leader.y), (pose.x, pose.y)
            self.log_event("crossing_begun", track=leader.id)
        trail = self._trail
        if not trail or math.hypot(leader.x - trail[-1][0], leader.y - trail[-1][1]) >= 0.2:
            trail.append((leader.x, leader.y))
        if t - self._since > self.params.timeout_s:
            return self._lost(mem, "the crossing takes too long")
        travelled = self._walked(leader)
        still = math.hypot(leader.vx, leader.vy) < 0.15
        self._still_since = (self._still_since or t) if still else None
        stood = t - (self._still_since or t) >= self.params.still_s
        d = math.hypot(leader.x - pose.x, leader.y - pose.y)
        near = d <= self.params.close_distance + 0.2
        off = self.off_carriageway(pose, mem.cross_bearing, leader)
        if travelled >= self.params.min_travel and near and stood and off:
            return self._crossed(mem, leader)
        walking_on = not still and d > self.params.close_distance + 0.5
        if walking_on and self._across(pose, mem, leader):
            return self._crossed(mem, leader)
        self._follow(leader, pose, stood)
        return Status.RUNNING

    def _walked(self, leader: Track) -> float:
        """How far (m) the leader is from where they set off (0 before they have)."""
        if self._start is None:
            return 0.0
        return math.hypot(leader.x - self._start[0], leader.y - self._start[1])

    def _across(self, pose: Pose2D, mem: Any, leader: Track) -> bool:
        """The robot has been on the carriageway, has itself come ``min_travel`` along the
        direction across from where it was when the leader set off, and is off the
        carriageway again (by its perception, towards the direction across); the leader
        walked ``min_travel`` too: what is left of the lead is theirs to end. (Without the
        robot's own travel, a robot that had touched the perceived carriageway at the near
        curb and waited there while its leader walked on declared the far side reached:
        munich_mini mission, seed 1.)"""
        if not self._was_on or self._start is None or self._robot_start is None:
            return False
        dx, dy = pose.x - self._robot_start[0], pose.y - self._robot_start[1]
        across = mem.cross_bearing
        came = (
            math.hypot(dx, dy) if across is None else dx * math.cos(across) + dy * math.sin(across)
        )
        travelled = self._walked(leader)
        return (
            came >= self.params.min_travel
            and travelled >= self.params.min_travel
            and self.off_carriageway(pose, across, leader)
        )

    def off_carriageway(
        self, pose: Pose2D, across: float | None = None, leader: Track | None = None
    ) -> bool:
        """By the robot's own perception (``/carriageway``): no carriageway cell under its
        disc nor within ``clear_ahead`` ahead of it (towards ``across``, else towards the
        leader). True when no carriageway was perceived at all (nothing tells otherwise)."""
        cw = self.value("carriageway")
        if cw is None or not cw.mask.any():
            return True
        if across is None and leader is not None:
            across = math.atan2(leader.y - pose.y, leader.x - pose.x)
        rings = [(r, np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)) for r in (0.2, 0.4)]
        if across is not None:
            half = across + np.linspace(-math.pi / 2, math.pi / 2, 13)
            rings += [(r, half) for r in np.arange(0.6, self.params.clear_ahead + 1e-9, 0.3)]
        pts = [[pose.x, pose.y]] + [
            [pose.x + r * math.cos(a), pose.y + r * math.sin(a)] for r, ang in rings for a in ang
        ]
        return not bool(cw.at(np.array(pts)).any())

    def _on_carriageway(self, pts: np.ndarray) -> bool:
        cw = self.value("carriageway")
        return cw is not None and bool(cw.at(pts).any())

    def _follow(self, leader: Track, pose: Pose2D, stood: bool = False) -> None:
        """``distance`` behind the leader along the way they walked (in their footsteps: over
        the middle of the ramps, not across a ramp's side curb; ``close_distance`` once they
        stand; the goal's ``walked`` is their trail, which navigation then counts free: what
        the traversability stage marked round their legs does not turn the robot off it), or
        along the direction across while they have hardly set off, when that point
        lies ahead of the robot (else it waits, facing them: they walk past it); stepping aside
        when they walk at the robot; waiting off the carriageway while they walk on more than
        ``enter_gap`` ahead."""
        p = self.params
        dx, dy = leader.x - pose.x, leader.y - pose.y
        d = max(math.hypot(dx, dy), 1e-6)
        bearing = float(wrap_angle(math.atan2(dy, dx) - pose.theta))
        self._set_output("head_pan", max(-HEAD_PAN_MAX, min(HEAD_PAN_MAX, bearing)))
        mem = self.memory()
        across = mem.cross_bearing if mem is not None else None
        coming = (leader.vx * -dx + leader.vy * -dy) / d > 0.2
        back = p.close_distance if stood else p.distance
        behind = self._behind_on_trail(back)
        last = self._last_goal
        turning = last is not None and last.heading is not None
        if not (d < 1.5 and coming) and abs(bearing) > (0.5 if turning else p.face_turn):
            # far off the robot's heading: face them first, on the spot (the local stage,
            # given a goal behind the robot, may swing round the long way and lose them)
            self._wait_facing(leader.x, leader.y, pose, force=True)
            return
        reach = 0.15 if stood else 0.3  # standing, they are closed in on precisely
        if d < 1.5 and coming:  # they walk at the robot: out of their way
            gx, gy = pose.x - 1.2 * dx / d, pose.y - 1.2 * dy / d
        elif behind is not None:
            if math.hypot(behind[0] - pose.x, behind[1] - pose.y) < reach and d <= back + 0.9:
                self.set_goal(None)  # in their footsteps, close enough: wait
                return
            gx, gy = behind
        elif across is not None:
            gx = leader.x - back * math.cos(across)
            gy = leader.y - back * math.sin(across)
            if (gx - pose.x) * math.cos(across) + (gy - pose.y) * math.sin(across) < 0.0:
                # behind the robot: driving there would turn it away from them; they set off
                # past the robot (it stands beside their way), so wait for their trail
                self._wait_facing(leader.x, leader.y, pose)
                return
        elif d <= back:  # close enough: wait for them to walk on
            self.set_goal(None)
            return
        else:
            gx = leader.x - back * dx / d
            gy = leader.y - back * dy / d
        on_trail = behind is not None and (gx, gy) == behind
        if not on_trail:
            # a point behind the leader off their trail may lie on a ramp's side curb
            # (occupied in g^f): the nearest cell the robot fits in instead (the leader
            # waits there for the robot). Their trail is free to navigation (``walked``).
            gx, gy = nearest_free(self.grid(), gx, gy, search=1.5)
        if self._held_back(leader, pose, (gx, gy), across, still=stood):
            self._wait_facing(leader.x, leader.y, pose)
            self.feedback_message = f"waiting for person {leader.id} off the carriageway"
            return
        if (
            last is None
            or last.heading is not None
            or last.tolerance != reach
            or math.hypot(last.x - gx, last.y - gy) > 0.4
            or (
                not on_trail
                and nearest_free(self.grid(), last.x, last.y, search=1.5) != (last.x, last.y)
            )
        ):  # moved on, or what was free when chosen is seen occupied now
            walked = tuple((round(x, 3), round(y, 3)) for x, y in self._trail)
            self.set_goal(NavGoal(gx, gy, reach, allow_carriageway=True, walked=walked))
        self.feedback_message = f"following person {leader.id} across"

    def _held_back(
        self,
        leader: Track,
        pose: Pose2D,
        goal: tuple[float, float],
        across: float | None,
        still: bool,
    ) -> bool:
        """True when the robot, off the perceived carriageway, would drive onto it while the
        leader is not ahead of it along the direction across, or walks on more than
        ``enter_gap`` (edge to edge) away: it waits for them."""
        if self._on_carriageway(np.array([[pose.x, pose.y]])):
            return False  # on it already: keep up with them
        n = max(2, math.ceil(math.hypot(goal[0] - pose.x, goal[1] - pose.y) / 0.1) + 1)
        way = np.stack([np.linspace(pose.x, goal[0], n), np.linspace(pose.y, goal[1], n)], 1)
        if not self._on_carriageway(way):
            return False
        dx, dy = leader.x - pose.x, leader.y - pose.y
        if across is not None and dx * math.cos(across) + dy * math.sin(across) <= 0.0:
            return True  # not ahead of the robot: it would pass them
        gap = math.hypot(dx, dy) - ROBOT_RADIUS - PERSON_RADIUS
        return gap > self.params.enter_gap and not still

    def _wait_facing(self, x: float, y: float, pose: Pose2D, force: bool = False) -> None:
        """Stand where the robot is, turning on the spot to face (x, y) when that lies more
        than ``face_turn`` off its heading (``force``: at all; the head pans towards it
        meanwhile)."""
        phi = math.atan2(y - pose.y, x - pose.x)
        off = float(wrap_angle(phi - pose.theta))
        self._set_output("head_pan", max(-HEAD_PAN_MAX, min(HEAD_PAN_MAX, off)))
        last = self._last_goal
        turning = last is not None and last.heading is not None
        if turning and abs(float(wrap_angle(last.heading - phi))) < 0.3:
            return  # turning that way already
        if abs(off) <= self.params.face_turn and not force:
            self.set_goal(None)
            return
        self.set_goal(
            NavGoal(pose.x, pose.y, 0.3, allow_carriageway=True, heading=phi, heading_tolerance=0.3)
        )

    def _behind_on_trail(self, back: float) -> tuple[float, float] | None:
        """The point of the leader's trail ``back`` metres (walked) behind them, or None
        while they have walked less than that."""
        trail = self._trail
        left = back
        for (x1, y1), (x0, y0) in zip(reversed(trail), list(reversed(trail))[1:], strict=False):
            seg = math.hypot(x1 - x0, y1 - y0)
            if seg >= left:
                f = left / seg
                return (x1 + f * (x0 - x1), y1 + f * (y0 - y1))
            left -= seg
        return None

    def _crossed(self, mem: Any, leader: Track) -> Status:
        self.say(Question.THANKS)
        self.log_event("crossed", track=leader.id)
        self.done_with(leader.id, leader)
        self._release(mem)
        mem.cross_from = mem.cross_to = None
        return Status.SUCCESS

    def _lost(self, mem: Any, why: str) -> Status:
        last = self._last
        if last is not None and self._walked(last) >= self.params.min_travel:
            mem.cross_to = (last.x, last.y)  # they got across: the far sidewalk is there
        self.done_with(mem.leader, None)
        self._release(mem)
        return self.fail(ErrorCode.LOST_PERSON, why)

    def _release(self, mem: Any) -> None:
        mem.leader, mem.cross_bearing = None, None
        self.reset_port("leader")
        self.engage(None)
        self.set_goal(None)
        self._set_output("head_pan", 0.0)


BEHAVIOURS: list[type] = [
    ApproachPedestrian,
    AskDirections,
    ConfirmAnswer,
    FollowPersonAcrossStreet,
]
"""Collected by :mod:`ace_bt.behaviours`."""
