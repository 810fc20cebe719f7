"""The HRI channel: who hears the robot, what they answer, and when the reply arrives.

What it is: :class:`Hri`. A pedestrian hears an utterance only when the robot has stopped
within ``hear_distance`` (edge to edge) and faces them. Each question is one step of the
dialogue protocol (:class:`~ace_bt.messages.Question`): help, direction (pointing), pick (the
exact direction), route (the buttons), cross_street, confirm, thanks. The answer comes from the
pedestrian's dialogue script (the first unused entry whose ``ask`` matches the step's name in
:data:`ASK_OF` or is ``any``) or, when the script has none left, from their knowledge: the
street graph's shortest route, only its next ``legs`` legs for ``knows: {legs: N}``, with one
leg or turn wrong for ``misleads: true``. One conversation has one directions answer: the
``direction`` step fixes it (from a script entry or knowledge), ``pick`` points the same way,
and ``route`` shows its turns (a ``route`` entry, if the pointing came from knowledge or from
a ``direction`` entry without ``route``). Pointing becomes a coarse and a fine noisy bearing in
the robot frame at the time of the reply, which arrives ``reply_delay`` later carrying the
utterance it answers (``in_reply_to``). An ignored question gets no reply at all (the robot
times out, :data:`~ace_bt.messages.HRI_REPLY_TIMEOUT_S`); "thank you" needs none and ends the
conversation. A person leads the robot across at most once per episode: a second
``cross_street`` request to someone who led already is refused. ``interactions`` counts the
distinct people who heard a request for help (:attr:`~ace_bt.messages.Question.HELP`; other
questions, or hearing the same person again, add nothing). "Excuse me"
(:attr:`~ace_bt.messages.Question.EXCUSE_ME`) is heard under the same rule but is no step of
the protocol: no reply, no conversation, not counted in ``interactions``; a standing person
who hears it and is willing (drawn once per person from the seed, or the world's
``steps_aside``) steps aside (:func:`~ace_bt.sim.pedestrians.step_aside_target`, where
``standable`` allows), once per episode. What it is not: the pedestrians'
motion (it only tells :mod:`ace_bt.sim.pedestrians` to stop, walk away or lead), nor the
robot's side of the protocol (the mission's behaviours).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ace_bt.geometry import wrap_angle
from ace_bt.messages import HriReply, Question, ReplyKind, Turn, Utterance
from ace_bt.sim.pedestrians import (
    ASIDE,
    IDLE,
    LEADING,
    LEAVING,
    TALKING,
    WAITING,
    Crowd,
    Pedestrian,
    step_aside_target,
)
from ace_bt.sim.spec import Answer
from ace_bt.sim.streets import Crossing, GeneratedAnswer, StreetGraph


@dataclass(frozen=True)
class HriParams:
    """The hearing rule and the gesture noise (SPEC defaults)."""

    hear_distance: float = 1.0  # edge to edge
    facing_deg: float = 30.0  # |bearing of the person in the robot frame| at most this
    stopped_speed: float = 0.05  # m/s and rad/s
    reply_delay: float = 0.5
    coarse_sigma_deg: float = 15.0
    fine_sigma_deg: float = 3.0


ASK_OF: dict[Question, str] = {
    Question.HELP: "help",
    Question.DIRECTION: "direction",
    Question.PICK: "direction",
    Question.ROUTE: "route",
    Question.CONFIRM: "confirm",
    Question.CROSS_STREET: "cross_street",
}
"""The script ``ask`` name each question matches (THANKS takes no entry: it needs no reply)."""

LEAD_RANGE = 15.0
"""A person leads across a crossing whose near ramp lies within this distance (m) of the robot
when the robot names the street by bearing."""

_DIRECTIONS = (Question.DIRECTION, Question.PICK, Question.ROUTE)

LED_GAP_M = 3.0
"""A crossing is led while its leader is within this (m, edge to edge) ahead of the robot
(SPEC "The mission tree"; the leader waits for the robot beyond ``CrowdParams.lead_max_gap``,
2.5 m: a margin inside this)."""


@dataclass
class _Directions:
    """The directions answer of a conversation: what the pointing, the picking and the
    buttons describe."""

    target: tuple[float, float] | None = None  # world point pointed at
    bearing_world: float | None = None  # or a world-frame bearing (a script's {bearing: θ})
    route: tuple[str, ...] | None = None  # None: the buttons are left to later steps
    scripted: bool = False
    wrong: bool = False  # counted in wrong_answers already


@dataclass
class _Pending:
    due: float
    ped: Pedestrian
    utterance: Utterance
    kind: ReplyKind
    directions: _Directions | None = None
    crossing: tuple[Crossing, bool] | None = None  # (crossing, from side B) to lead across

    @property
    def question(self) -> Question:
        return self.utterance.question


def _prefix(told: tuple[str, ...], truth: tuple[str, ...]) -> bool:
    """True when ``told`` is the start of ``truth`` (a partial route is not a wrong one)."""
    return tuple(told) == tuple(truth[: len(told)])


class Hri:
    """The conversations of one episode (see the module docstring)."""

    def __init__(
        self,
        params: HriParams,
        crowd: Crowd,
        graph: StreetGraph,
        place_xy: tuple[float, float],
        crossings: list[Crossing],
        robot_radius: float,
        rng: np.random.Generator,
        places: dict[str, tuple[float, float]] | None = None,
        standable: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.p = params
        self.standable = standable  # where a person may step aside to (None: nowhere)
        self.crowd = crowd
        self.graph = graph
        self.goal_xy = place_xy
        self.place_xy: tuple[float, float] | None = place_xy  # of the question being answered
        self.places = places or {}
        self.crossings = crossings
        self.robot_radius = robot_radius
        self.rng = rng
        self.pending: list[_Pending] = []
        self.events: list[dict] = []
        self.helped: set[str] = set()  # who heard a request for help
        self.led: set[str] = set()  # who led (or is leading) the robot across
        self.wrong_answers = 0
        self._talks: dict[str, _Directions] = {}  # pedestrian id -> this conversation's answer

    @property
    def interactions(self) -> int:
        """Distinct people who heard a request for help (SPEC summary.json)."""
        return len(self.helped)

    # -- hearing ----------------------------------------------------------------------
    def listener(
        self, pose: tuple[float, float, float], speed: tuple[float, float]
    ) -> Pedestrian | None:
        """The pedestrian who hears the robot now, or None."""
        if abs(speed[0]) > self.p.stopped_speed or abs(speed[1]) > self.p.stopped_speed:
            return None
        best, best_d = None, math.inf
        for ped in self.crowd.peds:
            if ped.state in (LEAVING, LEADING):
                continue
            d = ped.xy - np.array(pose[:2])
            gap = float(np.hypot(*d)) - self.robot_radius - self.crowd.p.radius
            bearing = float(wrap_angle(math.atan2(d[1], d[0]) - pose[2]))
            if (
                gap <= self.p.hear_distance
                and abs(bearing) <= math.radians(self.p.facing_deg)
                and gap < best_d
            ):
                best, best_d = ped, gap
        return best

    def say(
        self, t: float, utt: Utterance, pose: tuple[float, float, float], speed: tuple[float, float]
    ) -> None:
        """The robot speaks; whoever hears it will reply (or not) ``reply_delay`` later."""
        ped = self.listener(pose, speed)
        q = Question(utt.question)
        if ped is None:
            self.events.append({"t": t, "event": "utterance_unheard", "question": q.value})
            return
        if q == Question.THANKS:
            self._thank(t, ped, np.array(pose[:2]))
            return
        if q == Question.EXCUSE_ME:
            self._excused(t, ped, np.array(pose[:2]))
            return
        if not ped.speaking:  # a new conversation: nothing said before it counts
            ped.speaking = True
            self._talks.pop(ped.id, None)
        if q == Question.HELP:
            self.helped.add(ped.id)
        if ped.state != WAITING:
            ped.set_state(TALKING, t)
        ped.last_heard = t
        ped.face(np.array(pose[:2]))
        ped.body.velocity = (0.0, 0.0)
        # "How do I get to <goal>?": the place asked for; people know every place of the world
        self.place_xy = self.places.get(utt.goal, None) if utt.goal else self.goal_xy
        if utt.goal and not self.places:
            self.place_xy = self.goal_xy
        pend, scripted = self._respond(t, ped, utt, pose)
        self.events.append(
            {
                "t": t,
                "event": "pedestrian_heard",
                "pedestrian": ped.id,
                "question": q.value,
                "scripted": scripted,
            }
        )
        if pend is None:
            self.events.append({"t": t, "event": "pedestrian_ignored", "pedestrian": ped.id})
            return
        self.pending.append(pend)

    def _respond(
        self, t: float, ped: Pedestrian, utt: Utterance, pose
    ) -> tuple[_Pending | None, bool]:
        """The reply to one question (None: ignored) and whether a script decided it.

        PICK takes the pointing of this conversation's answer; ROUTE the buttons of a scripted
        ``direction`` entry that had a ``route``, else the first unused ``route`` / ``any``
        entry, else the buttons of this conversation's answer, else the person's knowledge."""
        q = Question(utt.question)
        due = t + self.p.reply_delay
        if q == Question.CROSS_STREET and ped.id in self.led:  # leads at most once, script or not
            return _Pending(due, ped, utt, ReplyKind.REFUSE), False
        talk = self._talks.get(ped.id)
        if q == Question.PICK and talk is not None:
            return _Pending(due, ped, utt, ReplyKind.ANSWER, talk), talk.scripted
        if q == Question.ROUTE and talk is not None and talk.scripted and talk.route is not None:
            return _Pending(due, ped, utt, ReplyKind.ANSWER, talk), True
        entry = self._script_entry(ped, ASK_OF[q])
        if entry is not None:
            return self._from_entry(due, ped, utt, entry, pose), True
        if q == Question.ROUTE and talk is not None and talk.route is not None:
            return _Pending(due, ped, utt, ReplyKind.ANSWER, talk), False
        return self._from_knowledge(due, ped, utt, pose), False

    def _script_entry(self, ped: Pedestrian, ask: str) -> Answer | None:
        if ped.spec.dialogue is None:
            return None
        for i, a in enumerate(ped.spec.dialogue.answers):
            if not ped.used[i] and a.ask in (ask, "any"):
                ped.used[i] = True
                return a
        return None

    def _from_entry(
        self, due: float, ped: Pedestrian, utt: Utterance, a: Answer, pose
    ) -> _Pending | None:
        q = Question(utt.question)
        reply = a.reply or "answer"
        if reply == "ignore":
            return None
        if reply == "answer" and q in _DIRECTIONS:
            if self.place_xy is None:  # a scripted answer for a place nobody knows
                self.place_xy = self.goal_xy
            if q == Question.ROUTE:
                return _Pending(due, ped, utt, ReplyKind.ANSWER, self._scripted_route(ped, a, pose))
            if a.point_to is None:
                d = self._knowledge(ped, pose)
            else:
                d = self._scripted_pointing(a, pose)
            self._count(d, None)
            self._talks[ped.id] = d
            return _Pending(due, ped, utt, ReplyKind.ANSWER, d)
        if reply == "answer":
            reply = "yes"
        kind = ReplyKind(reply)
        if q == Question.CROSS_STREET and kind == ReplyKind.YES:
            return _Pending(due, ped, utt, kind, crossing=self._crossing_for(pose, utt.bearing))
        return _Pending(due, ped, utt, kind)

    def _scripted_pointing(self, a: Answer, pose) -> _Directions:
        """A ``direction`` entry with ``point_to``; counted wrong when it is not what a
        knowing person would say (another first intersection, a bearing off by more than
        45°, or other turns)."""
        gen = self.graph.answer(pose[:2], self.place_xy)
        route_wrong = a.route is not None and not _prefix(a.route, gen.route)
        if isinstance(a.point_to, str):
            target = tuple(self.graph.xy[self.graph.index[a.point_to]])
            d = _Directions(target=target, route=a.route, scripted=True)
            d.wrong = gen.target_id != a.point_to or route_wrong
        else:
            gb = math.atan2(gen.target[1] - pose[1], gen.target[0] - pose[0])
            off = abs(float(wrap_angle(gb - a.point_to))) > math.radians(45.0)
            d = _Directions(bearing_world=float(a.point_to), route=a.route, scripted=True)
            d.wrong = off or route_wrong
        return d

    def _scripted_route(self, ped: Pedestrian, a: Answer, pose) -> _Directions:
        """A ``route`` (or ``any``) entry answering the buttons; wrong when its turns are not
        the start of a knowing person's (counted once per conversation's answer)."""
        talk = self._talks.get(ped.id)
        if a.route is None:  # reply: answer without turns: the person's knowledge
            d = self._knowledge(ped, pose) if ped.spec.knows else _Directions(route=())
        else:
            gen = self.graph.answer(pose[:2], self.place_xy)
            d = _Directions(route=a.route, wrong=not _prefix(a.route, gen.route))
        self._count(d, talk)
        if talk is not None:
            talk.route = d.route
        return _Directions(route=d.route, scripted=True)

    def _from_knowledge(self, due: float, ped: Pedestrian, utt: Utterance, pose) -> _Pending:
        q = Question(utt.question)
        if q in _DIRECTIONS:
            if not ped.spec.knows or self.place_xy is None:
                return _Pending(due, ped, utt, ReplyKind.DONT_KNOW)
            talk = self._talks.get(ped.id) if q == Question.ROUTE else None
            d = self._knowledge(ped, pose)
            self._count(d, talk)
            if talk is not None:  # the buttons for a scripted pointing without route
                talk.route = d.route
            else:
                self._talks[ped.id] = d
            return _Pending(due, ped, utt, ReplyKind.ANSWER, d)
        if q == Question.CONFIRM:
            kind = ReplyKind.YES if ped.spec.knows else ReplyKind.DONT_KNOW
            return _Pending(due, ped, utt, kind)
        if q == Question.CROSS_STREET:
            crossing = self._crossing_for(pose, utt.bearing)
            if crossing is None:  # no crossing of that street nearby: "no, not here"
                return _Pending(due, ped, utt, ReplyKind.NO)
            return _Pending(due, ped, utt, ReplyKind.YES, crossing=crossing)
        return _Pending(due, ped, utt, ReplyKind.YES)  # HELP: touches the screen

    def _knowledge(self, ped: Pedestrian, pose) -> _Directions:
        """What this person knows of the way from here: the street graph's answer, only its
        next ``legs`` legs (``knows: {legs: N}``), with one leg or turn wrong when they
        mislead (drawn from the channel's seeded generator; ``wrong`` then)."""
        gen: GeneratedAnswer = self.graph.answer(pose[:2], self.place_xy)
        if ped.spec.legs is not None:
            gen = gen.truncated(ped.spec.legs)
        wrong = False
        if ped.spec.misleads:
            told = self.graph.mislead(gen, self.rng)
            wrong = told != gen
            gen = told
        return _Directions(target=gen.target, route=gen.route, wrong=wrong)

    def _count(self, d: _Directions, talk: _Directions | None) -> None:
        """Count a wrong answer in ``wrong_answers``, once per conversation's answer: not when
        it only completes ``talk``, an answer already counted."""
        if d.wrong and not (talk is not None and talk.wrong):
            self.wrong_answers += 1
            if talk is not None:
                talk.wrong = True

    def _excused(self, t: float, ped: Pedestrian, robot_xy: np.ndarray) -> None:
        """ "Excuse me": a standing, willing person who has not stepped aside yet steps aside
        if there is room; nobody replies (module docstring)."""
        self.events.append(
            {"t": t, "event": "pedestrian_heard", "pedestrian": ped.id, "question": "excuse_me"}
        )
        why, to = None, None
        if not ped.standing:
            why = "busy"
        elif ped.stepped_aside:
            why = "stepped_aside_already"
        elif not ped.steps_aside:
            why = "unwilling"
        elif self.standable is not None:
            cp = self.crowd.p
            to = step_aside_target(ped.xy, robot_xy, self._standable_for(ped), cp.step_aside_m)
            why = None if to is not None else "no_room"
        else:
            why = "no_room"
        if to is None:
            self.events.append(
                {"t": t, "event": "pedestrian_stayed", "pedestrian": ped.id, "why": why}
            )
            return
        ped.targets = [to]
        ped.stepped_aside = True
        ped.set_state(ASIDE, t)
        self.events.append(
            {
                "t": t,
                "event": "pedestrian_stepping_aside",
                "pedestrian": ped.id,
                "to": [round(to[0], 3), round(to[1], 3)],
            }
        )

    def _standable_for(self, ped: Pedestrian) -> Callable[[np.ndarray], np.ndarray]:
        """``standable`` and clear of the other people (a gap of 0.1 m)."""
        others = np.array([p.xy for p in self.crowd.peds if p is not ped]).reshape(-1, 2)
        reach = 2.0 * self.crowd.p.radius + 0.1
        assert self.standable is not None
        standable = self.standable

        def ok(pts: np.ndarray) -> np.ndarray:
            free = np.asarray(standable(pts), dtype=bool)
            if others.shape[0]:
                d = np.hypot(*(pts[:, None, :] - others[None, :, :]).transpose(2, 0, 1))
                free &= d.min(axis=1) > reach
            return free

        return ok

    def _thank(self, t: float, ped: Pedestrian, robot_xy: np.ndarray) -> None:
        """ "Thank you": no reply; the conversation ends and the person goes on (a person who
        led the robot across walks off, staying on this side: :meth:`Crowd.walk_off`)."""
        self._talks.pop(ped.id, None)
        ped.speaking = False
        self.events.append({"t": t, "event": "pedestrian_thanked", "pedestrian": ped.id})
        if ped.state == WAITING:
            self.crowd.walk_off(ped, t, robot_xy)
        elif ped.state == TALKING:
            ped.set_state(IDLE, t)

    # -- delivery -----------------------------------------------------------------------
    def deliver(
        self, t: float, pose: tuple[float, float, float], robot_xy: np.ndarray
    ) -> tuple[HriReply, ...]:
        """Replies due by ``t`` (gesture bearings in the robot frame now)."""
        due = [p for p in self.pending if p.due <= t + 1e-9]
        if not due:
            return ()
        self.pending = [p for p in self.pending if p.due > t + 1e-9]
        out = []
        for p in due:
            reply = self._reply(t, p, pose)
            out.append(reply)
            self.events.append(
                {
                    "t": t,
                    "event": "pedestrian_replied",
                    "pedestrian": p.ped.id,
                    "question": p.question.value,
                    "reply": p.kind.value,
                    "route": [r.value for r in reply.route],
                }
            )
            if p.kind == ReplyKind.WALK_AWAY:
                self._walk_away(t, p.ped, robot_xy)
            elif p.question == Question.CROSS_STREET and p.kind == ReplyKind.YES:
                self._lead(t, p.ped, p.crossing)
        return tuple(out)

    def _reply(self, t: float, p: _Pending, pose) -> HriReply:
        """The message: a DIRECTION answer carries both bearings and the route, PICK the fine
        bearing, ROUTE the route (the noise drawn now, in the robot frame now)."""
        utt, q = p.utterance, p.question
        d = p.directions
        if p.kind != ReplyKind.ANSWER or d is None:
            return HriReply(t, q, p.kind, in_reply_to=utt)
        route = tuple(Turn(r) for r in (d.route or ()))
        if q == Question.ROUTE:
            return HriReply(t, q, ReplyKind.ANSWER, route=route, in_reply_to=utt)
        if d.target is not None:
            bw = math.atan2(d.target[1] - pose[1], d.target[0] - pose[0])
        else:
            bw = float(d.bearing_world)  # type: ignore[arg-type]
        b = bw - pose[2]
        if q == Question.PICK:
            fine = self._noisy(b, self.p.fine_sigma_deg)
            return HriReply(t, q, ReplyKind.ANSWER, fine_bearing=fine, in_reply_to=utt)
        coarse = self._noisy(b, self.p.coarse_sigma_deg)
        fine = self._noisy(b, self.p.fine_sigma_deg)
        return HriReply(t, q, ReplyKind.ANSWER, coarse, fine, route, utt)

    def _noisy(self, bearing: float, sigma_deg: float) -> float:
        return float(wrap_angle(bearing + math.radians(sigma_deg) * self.rng.standard_normal()))

    def _walk_away(self, t: float, ped: Pedestrian, robot_xy: np.ndarray) -> None:
        """Walk off, away from the robot, along whichever direction stays walkable (off the
        carriageway and clear of obstacles), trying the straight-away direction first."""
        ped.targets = [self.crowd.away_from(ped, robot_xy)]
        ped.set_state(LEAVING, t)
        ped.speaking = False
        self._talks.pop(ped.id, None)
        self.events.append({"t": t, "event": "pedestrian_walked_away", "pedestrian": ped.id})

    def _crossing_for(self, pose, bearing: float | None) -> tuple[Crossing, bool] | None:
        """The crossing to lead across, and whether from its side B: the nearest one when
        ``bearing`` is None, else the nearest within :data:`LEAD_RANGE` whose direction
        across lies within 45° of ``bearing`` (robot frame)."""
        best, best_d = None, math.inf
        for c in self.crossings:
            for flip, near, far in ((False, c.a_top, c.b_top), (True, c.b_top, c.a_top)):
                d = float(np.hypot(near[0] - pose[0], near[1] - pose[1]))
                if bearing is not None:
                    across = math.atan2(far[1] - near[1], far[0] - near[0])
                    off = abs(float(wrap_angle(across - pose[2] - bearing)))
                    if d > LEAD_RANGE or off > math.radians(45.0):
                        continue
                if d < best_d:
                    best, best_d = (c, flip), d
        return best

    def _lead(self, t: float, ped: Pedestrian, crossing: tuple[Crossing, bool] | None) -> None:
        if crossing is None:
            self.events.append({"t": t, "event": "no_crossing_nearby", "pedestrian": ped.id})
            return
        best, flip = crossing
        pts = [best.a_top, best.a_low, best.b_low, best.b_top]
        if flip:
            pts = pts[::-1]
        far_top, far_low = np.array(pts[3]), np.array(pts[2])
        beyond = (
            far_top + (far_top - far_low) / max(float(np.hypot(*(far_top - far_low))), 1e-6) * 1.5
        )
        ped.targets = [tuple(map(float, q)) for q in pts] + [tuple(map(float, beyond))]
        ped.set_state(LEADING, t)
        ped.crossing = crossing
        self.led.add(ped.id)
        self._talks.pop(ped.id, None)
        self.events.append({"t": t, "event": "crossing_started", "pedestrian": ped.id})

    def leading(self) -> bool:
        """True while some pedestrian leads the robot."""
        return any(p.state == LEADING for p in self.crowd.peds)

    def leader_ahead(
        self, robot_xy: np.ndarray, crossing: Crossing, max_gap: float = LED_GAP_M
    ) -> Pedestrian | None:
        """The person leading the robot over ``crossing`` (still leading, or waiting on its far
        side) within ``max_gap`` (edge to edge) ahead of the robot in the direction they lead
        across, or None."""
        for ped in self.crowd.peds:
            if ped.state not in (LEADING, WAITING) or ped.crossing is None:
                continue
            c, flip = ped.crossing
            if c != crossing:
                continue
            near, far = (np.array(c.b_low), np.array(c.a_low)) if flip else (
                np.array(c.a_low), np.array(c.b_low))  # fmt: skip
            d = ped.xy - robot_xy
            gap = float(np.hypot(*d)) - self.robot_radius - self.crowd.p.radius
            if gap <= max_gap and float(d @ (far - near)) > 0.0:
                return ped
        return None
