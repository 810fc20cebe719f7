"""Pedestrians' motion: standing, walking their path, stopping to talk, walking away, leading,
stepping aside.

What it is: :class:`Pedestrian`, one person's state machine and kinematics (a kinematic pymunk
disc moved by its velocity), keeping clear of the robot and of each other by waiting; and
:class:`Crowd`, stepping them all. Leading walks the robot across at a crossing: to the near
ramp's top, down, across, up the far ramp, at a pace the robot can follow (waiting when it falls
behind), then waiting on the far side, facing the robot, until it comes near (then 5 s more),
is thanked (:mod:`ace_bt.sim.hri`) or ``wait_timeout`` passes, and then walking off
(:func:`walk_away_target`) — not standing on where the lead ended, 1.5 m beyond the far ramp's
top, in the middle of the robot's way off it (munich_mini's mission, seed 3, before: the
robot on the ramp's top, its leader standing 1.4 m ahead for good, the carriageway either
side — "no direction to set off in", back off, again, then a dead end that deleted the right
connection). Stepping aside (a standing person who heard "excuse
me" and is willing): after ``step_aside_delay`` they walk at most ``step_aside_m`` across the
robot's way, to the side with more room (:func:`step_aside_target`), and stand there. What it
is not: the dialogue (:mod:`ace_bt.sim.hri`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pymunk

from ace_bt.sim.spec import PedestrianSpec

IDLE, TALKING, LEAVING, LEADING, WAITING = "idle", "talking", "leaving", "leading", "waiting"
ASIDE = "stepping_aside"
LOOK_AHEAD = 6.0  # steps
SWERVE = math.radians(50.0)  # how far people bear right to pass each other


@dataclass(frozen=True)
class CrowdParams:
    """How pedestrians move and wait."""

    radius: float = 0.25
    robot_gap: float = 0.6  # edge-to-edge gap they keep from the robot when walking
    person_gap: float = 0.3
    talk_timeout: float = 20.0  # resume walking this long after the last utterance
    lead_speed: float = 0.6
    lead_max_gap: float = 2.5  # wait when the robot is farther behind than this (m, edge to
    # edge): a person leading looks back and waits with a margin inside the led limit
    # (hri.LED_GAP_M, 3 m): waiting only beyond 3.0 m itself, a robot a step slower (down a
    # ramp, turning) hovered at 3.0-3.03 m behind and every other step it took was unled
    # (munich_mini seed 0: 38 s of carriageway_unled_s on the first crossing)
    wait_timeout: float = 60.0
    walk_away_distance: float = 8.0
    walk_away_speed: float = 1.3
    step_aside_p: float = 0.7  # a standing person steps aside for "excuse me" with this
    # probability (drawn once per person from the seed; a world's ``steps_aside`` overrides)
    step_aside_m: float = 0.6  # at most this far (m)
    step_aside_speed: float = 0.5  # m/s: 0.6 m within 3 s of hearing, delay included
    step_aside_delay: float = 0.5  # s: they react on a later tick, as replies arrive


class Pedestrian:
    """One person (see the module docstring)."""

    def __init__(self, spec: PedestrianSpec, body: pymunk.Body) -> None:
        self.spec = spec
        self.id = spec.id
        self.body = body
        self.heading = 0.0
        self.state = IDLE
        self.state_since = 0.0
        self.last_heard = -math.inf
        self.path: list[tuple[float, float]] = list(spec.walk.path) if spec.walk else []
        self.path_i = 0
        self.targets: list[tuple[float, float]] = []  # leading / leaving waypoints
        self.used = [False] * (len(spec.dialogue.answers) if spec.dialogue else 0)
        self.speaking = False  # in a conversation right now
        self.crossing = None  # (Crossing, from side B) while leading across, and after
        self.steps_aside = False  # willing to step aside for "excuse me" (drawn per episode)
        self.stepped_aside = False  # did so once already (a person steps aside once)

    @property
    def xy(self) -> np.ndarray:
        p = self.body.position
        return np.array([p.x, p.y])

    def set_state(self, state: str, t: float) -> None:
        self.state = state
        self.state_since = t

    def face(self, xy: np.ndarray) -> None:
        d = xy - self.xy
        if np.hypot(*d) > 1e-6:
            self.heading = math.atan2(d[1], d[0])

    @property
    def standing(self) -> bool:
        """Idle with no walk to go on with (a person standing on the sidewalk)."""
        return self.state == IDLE and not self.speaking and not self.path


def step_aside_target(
    xy: np.ndarray,
    robot_xy: np.ndarray,
    standable: Callable[[np.ndarray], np.ndarray],
    max_step: float = 0.6,
    probe: float = 2.0,
    resolution: float = 0.05,
    min_step: float = 0.1,
) -> tuple[float, float] | None:
    """Where a person at ``xy`` steps aside for a robot at ``robot_xy``, or None.

    Across the robot's way (perpendicular to robot → person), towards the side with more room:
    a side's room is how far, in ``resolution`` steps up to ``probe``, every point along it is
    ``standable`` (e.g. on the sidewalk and clear of obstacles); the step is the lesser of
    ``max_step`` and that room, so the whole way there is standable too (to ``resolution``).
    Ties go to the robot's left. None when neither side has ``min_step`` of room, or the
    robot stands on the person's spot.
    """
    xy = np.asarray(xy, dtype=float)
    u = xy - np.asarray(robot_xy, dtype=float)
    norm = float(np.hypot(*u))
    if norm < 1e-9:
        return None
    left = np.array([-u[1], u[0]]) / norm
    s = np.arange(1, math.floor(probe / resolution + 1e-9) + 1) * resolution
    best_room, best_side = 0.0, 0.0
    for side in (1.0, -1.0):
        ok = np.asarray(standable(xy[None, :] + side * s[:, None] * left[None, :]), dtype=bool)
        bad = np.nonzero(~ok)[0]
        room = float(s[bad[0] - 1]) if len(bad) and bad[0] > 0 else (0.0 if len(bad) else probe)
        if room > best_room:
            best_room, best_side = room, side
    step = min(max_step, best_room)
    if step < min_step:
        return None
    to = xy + best_side * step * left
    return float(to[0]), float(to[1])


def walk_away_target(
    xy: np.ndarray,
    robot_xy: np.ndarray,
    walkable: Callable[[np.ndarray], np.ndarray] | None,
    distance: float,
    clear: float,
) -> tuple[float, float]:
    """Where a person at ``xy`` walks off to, away from a robot at ``robot_xy``: ``distance``
    straight away, or the first direction turned by up to 135° either side (and then 0.6 and
    0.35 of the distance) whose whole way is ``walkable`` and keeps ``clear`` (centre to
    centre) of the robot; straight away if none (or with no ``walkable``)."""
    xy, robot_xy = np.asarray(xy, dtype=float), np.asarray(robot_xy, dtype=float)
    d = xy - robot_xy
    away = math.atan2(d[1], d[0])
    target = xy + distance * np.array([math.cos(away), math.sin(away)])
    if walkable is not None:
        tries = [(f, turn) for f in (1.0, 0.6, 0.35) for turn in range(0, 136, 15)]
        for f, turn in [(f, s * t) for f, t in tries for s in ((1, -1) if t else (1,))]:
            a = away + math.radians(turn)
            u = np.array([math.cos(a), math.sin(a)])
            pts = xy + np.linspace(0.5, f * distance, 12)[:, None] * u
            if (np.hypot(*(pts - robot_xy).T) > clear).all() and walkable(pts).all():
                target = pts[-1]
                break
    return float(target[0]), float(target[1])


class Crowd:
    """Every pedestrian of the world, moved once per step. ``walkable`` (map points -> bool:
    off the carriageway and clear of obstacles) is where people walk off to
    (:func:`walk_away_target`; None: straight away)."""

    def __init__(
        self,
        peds: list[Pedestrian],
        params: CrowdParams,
        robot_radius: float,
        walkable: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.peds = peds
        self.p = params
        self.robot_radius = robot_radius
        self.walkable = walkable
        self.events: list[dict] = []
        self._states: np.ndarray | None = None
        self._vel = np.full((len(peds), 2), np.nan)  # last velocities set on the bodies

    def refresh(self) -> None:
        """Read every body's position once (after each physics step)."""
        if self.peds:
            self._states = np.array([(*p.body.position, p.heading) for p in self.peds])

    def states(self) -> np.ndarray:
        """(P, 3) rows (x, y, heading) as of the last :meth:`refresh`."""
        if not self.peds:
            return np.zeros((0, 3))
        if self._states is None:
            self.refresh()
        return self._states

    def step(self, t: float, dt: float, robot_xy: np.ndarray) -> None:
        """Choose every pedestrian's velocity for the next physics step."""
        n = len(self.peds)
        if n == 0:
            return
        vel = np.zeros((n, 2))
        free = np.zeros(n, dtype=bool)  # exempt from giving way (leading)
        for k, ped in enumerate(self.peds):
            goal, speed = self._goal(ped, t, robot_xy)
            if goal is None:
                continue
            p = ped.body.position
            dx, dy = goal[0] - p.x, goal[1] - p.y
            dist = math.hypot(dx, dy)
            if dist > 1e-6:
                v = min(speed * dt, dist) / dt
                vel[k] = (dx / dist * v, dy / dist * v)
                ped.heading = math.atan2(dy, dx)
                free[k] = ped.state in (LEADING, LEAVING, ASIDE)  # their way keeps clear already
            else:
                self._arrived(ped, t)
        moving = np.any(vel != 0.0, axis=1) & ~free
        if moving.any():
            # people heading for each other both bear right; whoever still conflicts waits
            # (the later index gives way); everyone waits for the robot in their way
            swerve = moving & self._conflicts(vel, dt).any(axis=1)
            if swerve.any():
                c, s = math.cos(-SWERVE), math.sin(-SWERVE)
                vx, vy = vel[swerve, 0].copy(), vel[swerve, 1].copy()
                vel[swerve, 0], vel[swerve, 1] = c * vx - s * vy, s * vx + c * vy
            lower = np.tri(n, k=-1, dtype=bool)
            wait = (self._conflicts(vel, dt) & lower).any(axis=1) | self._robot_ahead(
                vel, dt, robot_xy
            )
            vel[moving & wait] = 0.0
        for k in np.nonzero(np.any(vel != self._vel, axis=1))[0]:
            self.peds[k].body.velocity = (float(vel[k, 0]), float(vel[k, 1]))
        self._vel = vel

    def _goal(
        self, ped: Pedestrian, t: float, robot_xy: np.ndarray
    ) -> tuple[tuple[float, float] | None, float]:
        p = self.p
        if ped.state == TALKING:
            ped.face(robot_xy)
            if t - ped.last_heard > p.talk_timeout:
                ped.set_state(IDLE, t)
                ped.speaking = False
            return None, 0.0
        if ped.state == LEADING:
            gap = float(np.hypot(*(ped.xy - robot_xy))) - self.robot_radius - p.radius
            if gap > p.lead_max_gap or not ped.targets:
                if not ped.targets:
                    ped.set_state(WAITING, t)
                    self.events.append(
                        {"t": t, "event": "pedestrian_waiting", "pedestrian": ped.id}
                    )
                else:
                    ped.face(robot_xy)
                return None, 0.0
            return ped.targets[0], p.lead_speed
        if ped.state == WAITING:
            ped.face(robot_xy)
            near = float(np.hypot(*(ped.xy - robot_xy))) < 2.0
            if t - ped.state_since > p.wait_timeout or (near and t - ped.state_since > 5.0):
                self.walk_off(ped, t, robot_xy)
            return None, 0.0
        if ped.state == LEAVING:
            if not ped.targets:
                ped.set_state(IDLE, t)
                return None, 0.0
            return ped.targets[0], p.walk_away_speed
        if ped.state == ASIDE:
            if not ped.targets:
                ped.set_state(IDLE, t)
                return None, 0.0
            if t - ped.state_since < p.step_aside_delay:  # heard it; reacts a moment later
                return None, 0.0
            return ped.targets[0], p.step_aside_speed
        if ped.path and ped.spec.walk is not None:
            return ped.path[ped.path_i], ped.spec.walk.speed
        return None, 0.0

    def away_from(self, ped: Pedestrian, robot_xy: np.ndarray) -> tuple[float, float]:
        """Where ``ped`` walks off to, away from the robot (:func:`walk_away_target`:
        ``walk_away_distance``, on walkable ground, 0.2 m clear of the robot's disc): one
        rule for a person who refused and for a leader whose lead is over."""
        clear = self.robot_radius + self.p.radius + 0.2
        return walk_away_target(ped.xy, robot_xy, self.walkable, self.p.walk_away_distance, clear)

    def walk_off(self, ped: Pedestrian, t: float, robot_xy: np.ndarray) -> None:
        """The lead is over: walk off (:meth:`away_from`), staying on this side from now on
        (no path to resume)."""
        ped.targets = [self.away_from(ped, robot_xy)]
        ped.set_state(LEAVING, t)
        ped.speaking = False
        ped.path = []
        self.events.append({"t": t, "event": "pedestrian_walked_on", "pedestrian": ped.id})

    def _arrived(self, ped: Pedestrian, t: float) -> None:
        if ped.state in (LEADING, LEAVING, ASIDE) and ped.targets:
            ped.targets.pop(0)
            if not ped.targets and ped.state in (LEAVING, ASIDE):
                if ped.state == ASIDE:
                    self.events.append(
                        {"t": t, "event": "pedestrian_stood_aside", "pedestrian": ped.id}
                    )
                ped.set_state(IDLE, t)
            return
        if ped.path and ped.spec.walk is not None:
            if ped.path_i + 1 < len(ped.path):
                ped.path_i += 1
            elif ped.spec.walk.loop:
                ped.path_i = 0
            else:
                ped.path = []

    def _robot_ahead(self, vel: np.ndarray, dt: float, robot_xy: np.ndarray) -> np.ndarray:
        """(P,) True where walking on would come within robot_gap of the robot, heading for it."""
        pos = self.states()[:, :2]
        nxt = pos + vel * dt * LOOK_AHEAD
        gap = np.hypot(*(nxt - robot_xy[None, :]).T) - self.robot_radius - self.p.radius
        return (gap < self.p.robot_gap) & ((vel * (robot_xy[None, :] - pos)).sum(axis=1) > 0.0)

    def _conflicts(self, vel: np.ndarray, dt: float) -> np.ndarray:
        """(P, P) [k, j]: k heads for j and would come within person_gap of them."""
        pos = self.states()[:, :2]
        n = pos.shape[0]
        if n < 2:
            return np.zeros((n, n), dtype=bool)
        nxt = pos + vel * dt * LOOK_AHEAD
        d = pos[None, :, :] - pos[:, None, :]  # [k, j] = pos_j - pos_k
        gap = np.linalg.norm(pos[None, :, :] - nxt[:, None, :], axis=2) - 2 * self.p.radius
        towards = (vel[:, None, :] * d).sum(axis=2) > 0.0
        return (gap < self.p.person_gap) & towards & ~np.eye(n, dtype=bool)
