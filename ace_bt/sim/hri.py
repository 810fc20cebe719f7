"""The HRI channel: who hears the robot, what they answer, and when the reply arrives.

What it is: :class:`Hri`. A pedestrian hears an utterance only when the robot has stopped
within ``hear_distance`` (edge to edge) and faces them. The answer comes from the pedestrian's
dialogue script (the first unused entry whose ``ask`` matches the question or is ``any``) or,
when the script is missing or used up, from their ``knows`` behaviour (the street graph's
shortest route). Pointing becomes a coarse and a fine noisy bearing in the robot frame at the
time of the reply, which arrives ``reply_delay`` later. What it is not: the pedestrians' motion
(it only tells :mod:`ace_bt.sim.pedestrians` to stop, walk away or lead).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ace_bt.geometry import wrap_angle
from ace_bt.messages import HriReply, Question, ReplyKind, Turn, Utterance
from ace_bt.sim.pedestrians import LEADING, LEAVING, TALKING, WAITING, Crowd, Pedestrian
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


@dataclass
class _Pending:
    due: float
    ped: Pedestrian
    question: Question
    kind: ReplyKind
    target: tuple[float, float] | None = None  # world point pointed at
    bearing_world: float | None = None
    route: tuple[str, ...] = ()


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
        walkable: Callable[[np.ndarray], np.ndarray] | None = None,
        places: dict[str, tuple[float, float]] | None = None,
    ) -> None:
        self.p = params
        self.walkable = walkable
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
        self.interactions = 0
        self.wrong_answers = 0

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
        if not ped.speaking:
            self.interactions += 1
            ped.speaking = True
        if ped.state != WAITING:
            ped.set_state(TALKING, t)
        ped.last_heard = t
        ped.face(np.array(pose[:2]))
        ped.body.velocity = (0.0, 0.0)
        # "How do I get to <goal>?": the place asked for; people know every place of the world
        self.place_xy = self.places.get(utt.goal, None) if utt.goal else self.goal_xy
        if utt.goal and not self.places:
            self.place_xy = self.goal_xy
        entry = self._script_entry(ped, q)
        pend = (
            self._from_entry(t, ped, q, entry, pose)
            if entry
            else self._from_knowledge(t, ped, q, pose)
        )
        self.events.append(
            {
                "t": t,
                "event": "pedestrian_heard",
                "pedestrian": ped.id,
                "question": q.value,
                "scripted": entry is not None,
            }
        )
        if pend is None:
            self.events.append({"t": t, "event": "pedestrian_ignored", "pedestrian": ped.id})
            return
        self.pending.append(pend)

    def _script_entry(self, ped: Pedestrian, q: Question) -> Answer | None:
        if ped.spec.dialogue is None:
            return None
        for i, a in enumerate(ped.spec.dialogue.answers):
            if not ped.used[i] and a.ask in (q.value, "any"):
                ped.used[i] = True
                return a
        return None

    def _from_entry(
        self, t: float, ped: Pedestrian, q: Question, a: Answer, pose
    ) -> _Pending | None:
        due = t + self.p.reply_delay
        reply = a.reply or "answer"
        if reply == "ignore":
            return None
        if reply == "answer" and q == Question.DIRECTION:
            if self.place_xy is None:  # a scripted answer for a place nobody knows
                self.place_xy = self.goal_xy
            if a.point_to is None:
                return self._generated(due, ped, q, pose)
            if isinstance(a.point_to, str):
                target = tuple(self.graph.xy[self.graph.index[a.point_to]])
                pend = _Pending(due, ped, q, ReplyKind.ANSWER, target=target, route=a.route)
                gen = self.graph.answer(pose[:2], self.place_xy)
                if gen.target_id != a.point_to or tuple(gen.route) != tuple(a.route):
                    self.wrong_answers += 1
                return pend
            gen = self.graph.answer(pose[:2], self.place_xy)
            gb = math.atan2(gen.target[1] - pose[1], gen.target[0] - pose[0])
            if abs(float(wrap_angle(gb - a.point_to))) > math.radians(45.0) or tuple(
                gen.route
            ) != tuple(a.route):
                self.wrong_answers += 1
            return _Pending(
                due, ped, q, ReplyKind.ANSWER, bearing_world=float(a.point_to), route=a.route
            )
        if reply == "answer":
            reply = "yes"
        kind = ReplyKind(reply)
        return _Pending(due, ped, q, kind)

    def _from_knowledge(self, t: float, ped: Pedestrian, q: Question, pose) -> _Pending:
        due = t + self.p.reply_delay
        if q == Question.DIRECTION:
            if not ped.spec.knows or self.place_xy is None:
                return _Pending(due, ped, q, ReplyKind.DONT_KNOW)
            return self._generated(due, ped, q, pose)
        if q == Question.CONFIRM:
            return _Pending(due, ped, q, ReplyKind.YES if ped.spec.knows else ReplyKind.DONT_KNOW)
        return _Pending(due, ped, q, ReplyKind.YES)

    def _generated(self, due: float, ped: Pedestrian, q: Question, pose) -> _Pending:
        gen: GeneratedAnswer = self.graph.answer(pose[:2], self.place_xy)
        return _Pending(due, ped, q, ReplyKind.ANSWER, target=gen.target, route=gen.route)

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
            out.append(self._reply(t, p, pose))
            self.events.append(
                {
                    "t": t,
                    "event": "pedestrian_replied",
                    "pedestrian": p.ped.id,
                    "question": p.question.value,
                    "reply": p.kind.value,
                    "route": list(p.route),
                }
            )
            if p.kind == ReplyKind.WALK_AWAY:
                self._walk_away(t, p.ped, robot_xy)
            elif p.question == Question.CROSS_STREET and p.kind == ReplyKind.YES:
                self._lead(t, p.ped, robot_xy)
        return tuple(out)

    def _reply(self, t: float, p: _Pending, pose) -> HriReply:
        if p.kind != ReplyKind.ANSWER:
            return HriReply(t, p.question, p.kind)
        if p.target is not None:
            bw = math.atan2(p.target[1] - pose[1], p.target[0] - pose[0])
        else:
            bw = float(p.bearing_world)  # type: ignore[arg-type]
        b = bw - pose[2]
        coarse = float(
            wrap_angle(b + math.radians(self.p.coarse_sigma_deg) * self.rng.standard_normal())
        )
        fine = float(
            wrap_angle(b + math.radians(self.p.fine_sigma_deg) * self.rng.standard_normal())
        )
        return HriReply(
            t, p.question, ReplyKind.ANSWER, coarse, fine, tuple(Turn(r) for r in p.route)
        )

    def _walk_away(self, t: float, ped: Pedestrian, robot_xy: np.ndarray) -> None:
        """Walk off, away from the robot, along whichever direction stays walkable (off the
        carriageway and clear of obstacles), trying the straight-away direction first."""
        d = ped.xy - robot_xy
        away = math.atan2(d[1], d[0])
        dist = self.crowd.p.walk_away_distance
        target = ped.xy + dist * np.array([math.cos(away), math.sin(away)])
        if self.walkable is not None:
            tries = [(f, turn) for f in (1.0, 0.6, 0.35) for turn in range(0, 136, 15)]
            for f, turn in [(f, s * t) for f, t in tries for s in ((1, -1) if t else (1,))]:
                a = away + math.radians(turn)
                u = np.array([math.cos(a), math.sin(a)])
                pts = ped.xy + np.linspace(0.5, f * dist, 12)[:, None] * u
                clear = (
                    np.hypot(*(pts - robot_xy).T) > self.robot_radius + self.crowd.p.radius + 0.2
                )
                if clear.all() and self.walkable(pts).all():
                    target = pts[-1]
                    break
        ped.targets = [(float(target[0]), float(target[1]))]
        ped.set_state(LEAVING, t)
        ped.speaking = False
        self.events.append({"t": t, "event": "pedestrian_walked_away", "pedestrian": ped.id})

    def _lead(self, t: float, ped: Pedestrian, robot_xy: np.ndarray) -> None:
        if not self.crossings:
            self.events.append({"t": t, "event": "no_crossing_nearby", "pedestrian": ped.id})
            return
        best, best_d, flip = None, math.inf, False
        for c in self.crossings:
            for f, near in ((False, c.a_top), (True, c.b_top)):
                d = float(np.hypot(near[0] - robot_xy[0], near[1] - robot_xy[1]))
                if d < best_d:
                    best, best_d, flip = c, d, f
        assert best is not None
        pts = [best.a_top, best.a_low, best.b_low, best.b_top]
        if flip:
            pts = pts[::-1]
        far_top, far_low = np.array(pts[3]), np.array(pts[2])
        beyond = (
            far_top + (far_top - far_low) / max(float(np.hypot(*(far_top - far_low))), 1e-6) * 1.5
        )
        ped.targets = [tuple(map(float, q)) for q in pts] + [tuple(map(float, beyond))]
        ped.set_state(LEADING, t)
        self.events.append({"t": t, "event": "crossing_started", "pedestrian": ped.id})

    def leading(self) -> bool:
        """True while some pedestrian leads the robot."""
        return any(p.state == LEADING for p in self.crowd.peds)
