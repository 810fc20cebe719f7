"""Passing a person who stands in the robot's way on a narrow sidewalk: ``excuse_me``.

What it is: :class:`ExcuseMe`. When a tracked person has stood for a while ahead and the path
navigation follows passes them closer than ``narrow_gap`` (edge to edge: the navigator has
shrunk their disc because the sidewalk leaves no room for the comfortable gap), or they stand
on the straight way to the goal while there is no path or the path takes a long way round
(``detour``: even the smallest gap does not fit beside them), the robot
drives to talking distance on its side of them, stops facing them, says "excuse me"
(:attr:`~ace_bt.messages.Question.EXCUSE_ME`, which gets no reply), waits ``wait_s`` — a
person who steps aside does so within 3 s — and then lets navigation pass them, with the
disc and the local stage's margin the room beside them leaves (:mod:`ace_bt.passing`). From
the approach until they are behind the robot the person is ``/mission/engaged_track``, so the
guards (``person_guard``, ``safety_guard``) do not hold the robot for them. Each person is
excused once (by track id, and by where they stood). It replans nothing itself: navigation
replaces its path only when the goal changes or a person moved, so there is no back and
forth.

It works as an overlay: while it approaches and waits it writes its own goal on ``/nav/goal``
(over whatever goal another behaviour wrote that tick, which it keeps and puts back after);
run it in a parallel after the behaviours that set goals (trees/course.yaml does). It reads
only the blackboard. Always RUNNING. What it is not: the narrow passing itself (the
navigator's and the local stage's), nor a dialogue (no reply is awaited; nobody is asked for
help).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from py_trees.common import Status

from ace_bt.behaviours.dialogue import PERSON_RADIUS, ROBOT_RADIUS
from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.messages import NavGoal, Path, Question, Track, Utterance
from ace_bt.tree.behaviour import AceBehaviour, PortInformation

WATCH, APPROACH, WAIT, PASS = "watch", "approach", "wait", "pass"


@dataclass(frozen=True)
class ExcuseMeParams:
    """Parameters of :class:`ExcuseMe`."""

    trigger_m: float = 5.0
    """A standing person counts this near (centre distance, m) ..."""
    ahead_deg: float = 60.0
    """... and within this bearing of the robot's heading (either side, degrees) ..."""
    narrow_gap: float = 0.35
    """... when the path passes them closer than this, edge to edge (m): below the
    comfortable 0.5 the navigator keeps where there is room, less a cell or so of slack;
    or the straight way to the goal does, while the path ... """
    detour: float = 1.5
    """... is longer than this times that straight way plus ``detour_m`` (or missing)."""
    detour_m: float = 3.0
    """m."""
    standing_s: float = 1.5
    """Tracked slower than ``standing_speed`` this long (s): a walker who waits a moment for
    the robot is not excused."""
    standing_speed: float = 0.3
    """m/s (the navigator's)."""
    track_fresh_s: float = 1.0
    """Only tracks seen this recently count (s)."""
    talk_gap: float = 0.7
    """Stop this far from them, edge to edge (m; SPEC hearing: within 1.0)."""
    heading_tolerance: float = 0.12
    """Face them this well (rad) before speaking."""
    wait_s: float = 3.5
    """Wait this long after "excuse me" (s): a person who steps aside does so within 3 s."""
    timeout_s: float = 20.0
    """Give up reaching talking distance after this long (s), and pass."""
    pass_timeout_s: float = 60.0
    """Stop excepting the person from the guards after this long passing (s)."""
    lost_s: float = 3.0
    """A person not seen for this long is lost (s): the encounter ends."""
    forget_m: float = 1.0
    """A person excused once is not excused again while they stand within this of where
    they stood (m), whatever their track id."""


class ExcuseMe(AceBehaviour):
    """Say "excuse me" to a person standing in the robot's way on a narrow sidewalk, then
    pass them (module docstring). Always RUNNING."""

    NAME = "excuse_me"
    Params = ExcuseMeParams
    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "tracks": PortInformation(tuple, description="tracked people, map frame"),
        "pose": PortInformation(Pose2D, description="pose estimate"),
        "time": PortInformation(float, description="simulated time"),
        "velocity": PortInformation(tuple, required=False, description="measured (v, omega)"),
        "path": PortInformation(Path, required=False, description="the path navigation follows"),
        "goal_in": PortInformation(
            NavGoal, required=False, description="the goal other behaviours set"
        ),
    }
    OUTPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "goal": PortInformation(NavGoal, description="talking distance, facing the person"),
        "say": PortInformation(Utterance, description='"excuse me"'),
        "engaged": PortInformation(int, description="the person being passed (guards except)"),
    }
    DEFAULT_KEYS: ClassVar[dict[str, str]] = {
        "tracks": "/tracks",
        "pose": "/pose",
        "time": "/time",
        "velocity": "/velocity",
        "path": "/path",
        "goal_in": "/nav/goal",
        "goal": "/nav/goal",
        "say": "/hri/say",
        "engaged": "/mission/engaged_track",
    }

    def initialise(self) -> None:
        """Nobody excused yet."""
        self._state = WATCH
        self._person: int | None = None
        self._since = 0.0
        self._seen = 0.0
        self._standing: dict[int, float] = {}  # track id -> since when it stands
        self._excused: set[int] = set()
        self._excused_at: list[tuple[float, float]] = []
        self._saved: NavGoal | None = None  # the goal put back after the overlay
        self._mine: NavGoal | None = None  # the overlay goal, while written
        self._said_at: float | None = None

    def update(self) -> Status:
        """One tick of the encounter (never blocks)."""
        pose, t = self.read("pose"), float(self.read("time", 0.0))
        if pose is None:
            return Status.RUNNING
        tracks = [tr for tr in self.read("tracks", ()) or () if t - tr.last_seen <= self._fresh]
        self._note_standing(t, tracks)
        if self._state == WATCH:
            self._watch(t, pose, tracks)
        person = next((tr for tr in tracks if tr.id == self._person), None)
        if person is not None:
            self._seen = t
        elif self._state != WATCH and t - self._seen > self.params.lost_s:
            self._end("lost")
            return Status.RUNNING
        if self._state == APPROACH:
            self._approach(t, pose, person)
        elif self._state == WAIT:
            self._wait(t, pose, person)
        elif self._state == PASS:
            self._pass(t, pose, person)
        return Status.RUNNING

    @property
    def _fresh(self) -> float:
        return max(self.params.track_fresh_s, self.params.lost_s)

    # -- the states ---------------------------------------------------------------------
    def _watch(self, t: float, pose: Pose2D, tracks: list[Track]) -> None:
        path, goal = self.read("path"), self.read("goal_in")
        wp = None if path is None else np.asarray(path.waypoints, dtype=float).reshape(-1, 2)
        if wp is not None and len(wp) == 0:
            wp = None
        straight = None  # the straight way to the goal, while the path does not take it
        if goal is not None:
            line = np.array([[pose.x, pose.y], [goal.x, goal.y]])
            direct = math.hypot(goal.x - pose.x, goal.y - pose.y)
            if wp is None or _remaining(wp, (pose.x, pose.y)) > (
                self.params.detour * direct + self.params.detour_m
            ):
                straight = line
        for tr in sorted(tracks, key=lambda tr: math.hypot(tr.x - pose.x, tr.y - pose.y)):
            if self._blocks(t, pose, tr, wp, straight):
                self._person, self._since, self._seen = tr.id, t, t
                self._state = APPROACH
                self._set_output("engaged", int(tr.id))
                self._remember(tr)
                return
        self.feedback_message = "clear"

    def _approach(self, t: float, pose: Pose2D, person: Track | None) -> None:
        p = self.params
        if person is None:  # out of sight a moment: keep the goal
            self._overlay(self._mine)
            return
        if t - self._since > p.timeout_s:
            self._release(t, "not reached")
            return
        dx, dy = person.x - pose.x, person.y - pose.y
        dist = math.hypot(dx, dy)
        gap = dist - ROBOT_RADIUS - PERSON_RADIUS
        facing = abs(float(wrap_angle(math.atan2(dy, dx) - pose.theta)))
        v, w = self.read("velocity", (0.0, 0.0))
        self._head_for(pose, person, dx, dy, dist)
        if (
            gap <= p.talk_gap + 0.2
            and facing <= 2.0 * p.heading_tolerance
            and abs(v) < 0.03
            and abs(w) < 0.03
        ):
            self._set_output("say", Utterance(t, Question.EXCUSE_ME))
            self._said_at, self._state = t, WAIT
            self.feedback_message = f'"excuse me" to person {person.id}'
        else:
            self.feedback_message = f"approaching person {person.id} to say excuse me"

    def _head_for(self, pose: Pose2D, person: Track, dx: float, dy: float, dist: float) -> None:
        """Overlay the talking spot: on the robot's side of the person, facing them."""
        p = self.params
        stand = p.talk_gap + ROBOT_RADIUS + PERSON_RADIUS
        if dist > stand:  # on the robot's side of them, at talking distance
            gx, gy = person.x - stand * dx / dist, person.y - stand * dy / dist
        else:  # closer already: only turn
            gx, gy = pose.x, pose.y
        heading = math.atan2(person.y - gy, person.x - gx)
        mine = self._mine
        if mine is None or math.hypot(gx - mine.x, gy - mine.y) > 0.3:
            mine = NavGoal(gx, gy, 0.2, heading=heading, heading_tolerance=p.heading_tolerance)
        self._overlay(mine)

    def _wait(self, t: float, pose: Pose2D, person: Track | None) -> None:
        self._overlay(self._mine)
        gone = person is None or t - person.last_seen > self.params.track_fresh_s
        if gone:  # facing them, and nobody there: gone (the way is free)
            self._release(t, "gone")
        elif self._said_at is not None and t - self._said_at >= self.params.wait_s:
            self._release(t, "waited")
        else:
            self.feedback_message = "waiting for them to step aside"

    def _pass(self, t: float, pose: Pose2D, person: Track | None) -> None:
        if person is None:
            return
        behind = (person.x - pose.x) * math.cos(pose.theta) + (person.y - pose.y) * math.sin(
            pose.theta
        ) < -(ROBOT_RADIUS + PERSON_RADIUS)
        far = math.hypot(person.x - pose.x, person.y - pose.y) > self.params.trigger_m + 1.0
        if behind or far or t - self._since > self.params.pass_timeout_s:
            self._end("passed")
        else:
            self.feedback_message = f"passing person {person.id}"

    # -- helpers ------------------------------------------------------------------------
    def _note_standing(self, t: float, tracks: list[Track]) -> None:
        slow = {tr.id for tr in tracks if math.hypot(tr.vx, tr.vy) < self.params.standing_speed}
        self._standing = {k: v for k, v in self._standing.items() if k in slow}
        for k in slow:
            self._standing.setdefault(k, t)

    def _blocks(
        self, t: float, pose: Pose2D, tr: Track, wp: np.ndarray | None, straight: np.ndarray | None
    ) -> bool:
        """A person standing long enough, near and ahead, not excused yet, whom the path
        passes closer than ``narrow_gap`` (or the straight way, when the path detours)."""
        p = self.params
        since = self._standing.get(tr.id)
        if since is None or t - since < p.standing_s or t - tr.last_seen > p.track_fresh_s:
            return False
        dx, dy = tr.x - pose.x, tr.y - pose.y
        if math.hypot(dx, dy) > p.trigger_m:
            return False
        if abs(float(wrap_angle(math.atan2(dy, dx) - pose.theta))) > math.radians(p.ahead_deg):
            return False
        if tr.id in self._excused or any(
            math.hypot(tr.x - x, tr.y - y) < p.forget_m for x, y in self._excused_at
        ):
            return False
        reach = ROBOT_RADIUS + PERSON_RADIUS + p.narrow_gap
        return any(
            line is not None and _path_distance(line, (tr.x, tr.y)) < reach
            for line in (wp, straight)
        )

    def _remember(self, tr: Track) -> None:
        self._excused.add(tr.id)
        self._excused_at.append((tr.x, tr.y))

    def _overlay(self, mine: NavGoal | None) -> None:
        """Write ``mine`` on ``/nav/goal``, keeping whatever goal another behaviour wrote
        since (it is put back afterwards)."""
        current = self.read("goal_in")
        if current != self._mine:  # another behaviour wrote (or cleared) the goal
            self._saved = current
        if mine is not None and current != mine:
            self._set_output("goal", mine)
        self._mine = mine

    def _release(self, t: float, why: str) -> None:
        """Give the goal back and pass, the person still excepted from the guards."""
        if self.read("goal_in") == self._mine:  # nobody wrote another goal meanwhile
            if self._saved is not None:
                self._set_output("goal", self._saved)
            else:
                self.reset_port("goal")
        self._mine, self._saved = None, None
        self._state = PASS
        self.feedback_message = f"passing ({why})"

    def _end(self, why: str) -> None:
        if self._state in (APPROACH, WAIT):
            self._release(0.0, why)
        self._state, self._person = WATCH, None
        self.reset_port("engaged")
        self.feedback_message = f"clear ({why})"


def _path_distance(wp: np.ndarray, xy: tuple[float, float]) -> float:
    """Distance from a point to a polyline (or to its only point)."""
    if len(wp) == 1:
        return float(math.hypot(wp[0, 0] - xy[0], wp[0, 1] - xy[1]))
    a, b = wp[:-1], wp[1:]
    ab = b - a
    denom = np.maximum((ab**2).sum(axis=1), 1e-12)
    s = np.clip(((np.asarray(xy) - a) * ab).sum(axis=1) / denom, 0.0, 1.0)
    feet = a + s[:, None] * ab
    return float(np.hypot(feet[:, 0] - xy[0], feet[:, 1] - xy[1]).min())


def _remaining(wp: np.ndarray, xy: tuple[float, float]) -> float:
    """Length of a polyline from the point on it nearest ``xy`` to its end."""
    if len(wp) < 2:
        return float(math.hypot(wp[0, 0] - xy[0], wp[0, 1] - xy[1])) if len(wp) else 0.0
    a, b = wp[:-1], wp[1:]
    ab = b - a
    seg = np.hypot(ab[:, 0], ab[:, 1])
    s = np.clip(((np.asarray(xy) - a) * ab).sum(axis=1) / np.maximum(seg**2, 1e-12), 0.0, 1.0)
    feet = a + s[:, None] * ab
    i = int(np.argmin(np.hypot(feet[:, 0] - xy[0], feet[:, 1] - xy[1])))
    return float((1.0 - s[i]) * seg[i] + seg[i + 1 :].sum())


BEHAVIOURS: list[type] = [ExcuseMe]
"""Collected by :mod:`ace_bt.behaviours`."""
