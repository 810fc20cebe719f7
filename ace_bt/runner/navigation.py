"""Navigation as the runner does it after each tick: goal → planner → local stage → command.

What it is: :class:`Navigator`. It calls the planner stage when ``/nav/goal`` changed, when the
path it follows became invalid (a cell on the remaining path turned occupied in the fused grid,
farther than ``near_m`` from the robot, or the robot strayed far from it), and again a little
later after a planning failure (the map grows); it hands the local stage each new fused grid
(its optional ``observe_map``, see :class:`ace_bt.stages.LocalStage`) and then calls it every
step; it reports a :class:`NavStatus`. It never sees the world: only the pose estimate, the
fused grid, the roadmap, the newest scan and the tracks.

People who stand are planned around: the planner gets a copy of the fused grid with every
fresh track slower than ``standing_speed`` stamped as an occupied disc of
``person_keepout_m`` (a person's body and the local stage's gap to people; the planner adds
the robot's radius), shrunk so the robot's own position stays free and left out near the
goal (a person standing on the goal is the local stage's to handle). Where the way beside a
person is narrow (a 3 m sidewalk with someone in its middle) the disc shrinks with the room
the fused grid leaves beside them, down to the person and ``person_pass.min_gap``
(:func:`ace_bt.passing.person_gap`): people pass each other there closer than on a square,
and the long way round the block is no way past a person. Where even that minimum does not
fit (:func:`ace_bt.passing.passable`) the disc stays whole: the robot does not squeeze past
with its body against the curb (a person who steps aside when asked makes room). A path that
passes that close to a standing person it was not planned around is replaced ("person").
Without this a person standing at a corner, whose legs the map shows only as a few cells,
left the planner's path within the local stage's margin of them, and the robot turned on the
spot until the stuck detector ended the run (munich_mini, seed 1, diffusion). Walking people
are the local stage's alone: their stamp would be stale by the time the path gets there.
The carriageway (SPEC "The mission tree") is kept out of unless the goal allows it: without
``NavGoal.allow_carriageway`` the planner's grid also gets the perceived carriageway
(:class:`ace_bt.messages.CarriagewayMap`, a layer of its own, not cells of g^f) stamped as
occupied; a goal on it is refused (``goal_occupied``), and so is planning from it (the robot
standing on the carriageway: ``start_occupied``; leaving it needs a goal that allows it, e.g.
the crossing behaviour's own way back to a sidewalk); a path whose part ahead comes within
``body_m`` of carriageway that appeared since it was planned is replaced ("carriageway").
With ``allow_carriageway`` (follow_course's goals: a course is an instruction; the crossing
behaviour's ramp-to-ramp goals) the layer is ignored.
What it is not: a behaviour (behaviours choose goals; this only pursues the current one) or a
planner (that is the planner stage).

Failures: a :class:`ace_bt.errors.PlanningError` makes the status FAILED with its code (the
runner writes it to ``/error`` and ``/nav/status`` before the next tick) and planning is
retried after ``retry_s``; a :class:`ace_bt.plugins.PluginFailure` of a stage navigation needs
makes the status FAILED with ``plugin_error`` for good and the robot stops.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ace_bt.errors import ErrorCode, GoalOccupied, StageError, StartOccupied
from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.grid import P_FREE, P_OCC
from ace_bt.messages import (
    CarriagewayMap,
    FusedGrid,
    LaserScan,
    NavGoal,
    NavState,
    NavStatus,
    Path,
    Track,
)
from ace_bt.passing import PassParams, passable, person_gap, side_room
from ace_bt.plugins import PluginFailure, Stages
from ace_bt.robot import RobotSpec


@dataclass(frozen=True)
class NavigatorParams:
    """Tuning of the runner's navigation loop."""

    retry_s: float = 1.0  # replan this long after a planning failure (same goal)
    check_period_s: float = 0.5  # how often the remaining path is checked against the grid
    stray_m: float = 2.0  # replan when the robot is farther than this from its path
    check_ahead_m: float = 8.0  # only this much of the remaining path is checked
    body_m: float = 0.35  # an occupied cell this close to the path blocks it (robot radius
    # less a margin, so a path the planner inflated by the radius never blocks itself)
    near_m: float = 0.8  # ... except cells this close to the robot: the local stage's to
    # avoid (a path from a pose near an obstacle was otherwise blocked at once, for ever)
    person_keepout_m: float = 0.75  # standing people are planned around as discs this big:
    # a person's 0.25 m and dynamic_window's 0.5 m gap (the planner adds the robot's radius)
    standing_speed: float = 0.3  # a track slower than this stands (m/s; walkers: 1-1.4)
    track_fresh_s: float = 1.0  # only tracks seen this recently are planned around (s)
    moved_m: float = 0.5  # a person planned around who moved this far counts as new (m)
    person_memory_s: float = 60.0  # a person seen standing is planned around this long out of
    # sight (s) ...
    person_forget_m: float = 6.0  # ... unless the robot faces the spot from this near and
    # nobody is tracked there (m)
    walked_m: float = 0.75  # a goal's ``walked`` points (where a tracked person walked) free
    # the fused grid's cells this close to them (m): the local stage keeps the robot's radius
    # + 0.3 m from map cells (dynamic_window: 0.4 + obstacle_margin 0.2 + map_margin 0.1), so
    # with less it crept or stood still on the line the person walked. The traversability
    # stage counts the ground round a person as blocked (lines of "lips" along either side of
    # a walker; the scan line's ground beyond a person standing near a ramp's foot, which the
    # rule no longer reaches from the robot's level): munich_mini seed 0's leader left such
    # cells all along the crosswalk, the planner went round them 1-2 m off it and the robot
    # fell behind, beside the far ramp, where it lost them; with the leader waiting nearer
    # (CrowdParams.lead_max_gap) it stood at the near ramp's foot. The cost: a curb within
    # this of where the person walked is freed too (the leader walks the middle of ramps,
    # 1.2 m from their side edges, and crosswalks; not a rule for people walking along curbs)
    person_pass: PassParams = field(
        default_factory=lambda: PassParams(side_margin=0.2, squeeze_margin=0.2)
    )  # how the stamp shrinks where the way beside a person is narrow (ace_bt.passing); its
    # comfort gap is person_keepout_m's, less the person; passable with 0.2 m to the side:
    # the traversability stage marks the cells below a curb, up to 0.15 m beyond its edge
    # (a 2.4 m sidewalk read 1.37 m from a person in its middle to the curb cells)


@dataclass
class NavResult:
    """What one navigation step gives the runner."""

    v: float
    omega: float
    status: NavStatus
    path: Path | None
    error: StageError | None = None
    events: tuple[dict[str, Any], ...] = ()


class Navigator:
    """Pursues the current :class:`NavGoal` through the planner and local stages."""

    def __init__(
        self, stages: Stages, params: NavigatorParams | None = None, robot: RobotSpec | None = None
    ) -> None:
        self.stages = stages
        self.params = params or NavigatorParams()
        self.robot = robot or RobotSpec()
        self.goal: NavGoal | None = None
        self.path: Path | None = None
        self.state = NavState.IDLE
        self.error: str | None = None
        self.broken: PluginFailure | None = None
        self._retry_at = -math.inf
        self._next_check = 0.0
        self._progress = 0  # index of the waypoint the robot is heading for
        self._observed: FusedGrid | None = None  # the fused grid last handed to the local stage
        # track id -> (x, y, disc radius) of the people the current path was planned with
        self._planned_around: dict[int, tuple[float, float, float]] = {}
        self._cause: tuple[float, float] | None = None  # where the path was found invalid
        self._memory: dict[int, tuple[float, float, float]] = {}  # id -> x, y, last seen
        # where people stood whom there was no contact-free way past (their track's noise
        # would otherwise flip the judgement, and the plan, back and forth)
        self._impassable: list[tuple[float, float]] = []
        self._walked_cache: tuple[FusedGrid, tuple, FusedGrid] | None = None

    # ------------------------------------------------------------------------------
    def fail_for_good(self, failure: PluginFailure) -> None:
        """A stage navigation depends on failed: stop and report plugin_error from now on."""
        self.broken = failure
        self.state, self.error, self.path = NavState.FAILED, ErrorCode.PLUGIN_ERROR.value, None

    def step(
        self,
        t: float,
        pose: Pose2D,
        velocity: tuple[float, float],
        goal: NavGoal | None,
        fused: FusedGrid | None,
        roadmap: Any,
        scan: LaserScan | None,
        tracks: Sequence[Track],
        carriageway: CarriagewayMap | None = None,
    ) -> NavResult:
        """One control step: maybe plan, then command. Errors never escape. ``carriageway``:
        the perceived carriageway, kept out of unless ``goal.allow_carriageway``."""
        events: list[dict[str, Any]] = []
        raised: StageError | None = None
        if self.broken is not None:
            return self._result(0.0, 0.0, t, None, ())
        if goal != self.goal:
            self.goal, self.path, self._retry_at, self._progress = goal, None, -math.inf, 0
            self.state, self.error = (
                (NavState.IDLE, None) if goal is None else (NavState.ACTIVE, None)
            )
            if goal is not None:
                events.append({"event": "goal", "x": goal.x, "y": goal.y})
        if goal is None:
            return self._result(0.0, 0.0, t, None, events)
        if math.hypot(goal.x - pose.x, goal.y - pose.y) <= goal.tolerance:
            turn = self._turn_to(goal, pose)
            if turn is not None:  # there, not yet facing the goal's heading: turn on the spot
                self.state, self.error = NavState.ACTIVE, None
                return self._result(0.0, turn, t, None, events)
            if self.state is not NavState.REACHED:
                events.append({"event": "reached", "x": goal.x, "y": goal.y})
            self.state, self.error = NavState.REACHED, None
            return self._result(0.0, 0.0, t, None, events)
        fused = self._walked(fused, goal)
        standing = self._standing(t, tracks, pose)
        if self.path is not None and t >= self._next_check:
            self._next_check = t + self.params.check_period_s
            self._cause = None
            why = (
                self._invalid(pose, fused)
                or self._person_on_path(pose, standing, fused)
                or self._on_carriageway(pose, goal, carriageway)
            )
            if why:
                at = {} if self._cause is None else {"at": [*map(float, self._cause)]}
                events.append({"event": "path_invalid", "why": why, **at})
                self.path = None
                self._retry_at = -math.inf
        if self.path is None and fused is not None and t >= self._retry_at:
            try:
                seen = self._with_people(fused, pose, goal, standing)
                seen = self._keep_off_carriageway(seen, pose, goal, carriageway)
                self.path = self.stages.plan(seen, roadmap, (pose.x, pose.y), (goal.x, goal.y))
                self._progress = 0
                self.state, self.error = NavState.ACTIVE, None
                events.append(
                    {
                        "event": "planned",
                        "waypoints": len(self.path.waypoints),
                        "length_m": self.path.length,
                    }
                )
            except PluginFailure as exc:
                self.fail_for_good(exc)
                return self._result(0.0, 0.0, t, exc, events)
            except StageError as exc:
                raised = exc
                self.path, self._retry_at = None, t + self.params.retry_s
                code = exc.code.value
                if self.error != code or self.state is not NavState.FAILED:
                    events.append({"event": "failed", "error": code, "message": str(exc)})
                self.state, self.error = NavState.FAILED, code
        if self.path is None:
            return self._result(0.0, 0.0, t, raised, events)
        try:
            if fused is not None and fused is not self._observed:
                self._observed = fused
                notify = getattr(self.stages, "notify", None)  # stand-ins may lack it
                if notify is not None:
                    notify("local", "observe_map", fused)
            v, omega = self.stages.local(pose, velocity, self.path, scan, tuple(tracks), t)
        except PluginFailure as exc:
            self.fail_for_good(exc)
            return self._result(0.0, 0.0, t, exc, events)
        except StageError as exc:
            self.state, self.error = NavState.FAILED, exc.code.value
            return self._result(0.0, 0.0, t, exc, events)
        return self._result(float(v), float(omega), t, raised, events)

    # ------------------------------------------------------------------------------
    def _walked(self, fused: FusedGrid | None, goal: NavGoal) -> FusedGrid | None:
        """``fused``, or (the goal having ``walked`` points) a copy with the cells within
        ``walked_m`` of them free; kept while neither changes (the local stage is handed a new
        grid only then)."""
        if fused is None or not goal.walked:
            return fused
        cached = self._walked_cache
        if cached is not None and cached[0] is fused and cached[1] == goal.walked:
            return cached[2]
        grid = fused.grid.copy()
        res = grid.resolution
        pts = _resample(np.asarray(goal.walked, dtype=float), res, math.inf)
        rc = grid.world_to_cell(pts)
        rc = (rc[:, None, :] + _disc(self.params.walked_m, res)[None, :, :]).reshape(-1, 2)
        rc = rc[grid.in_bounds(rc)]
        grid.prob[rc[:, 0], rc[:, 1]] = np.minimum(grid.prob[rc[:, 0], rc[:, 1]], P_FREE)
        out = FusedGrid(fused.stamp, grid, None, fused.shift)
        self._walked_cache = (fused, goal.walked, out)
        return out

    def _turn_to(self, goal: NavGoal, pose: Pose2D) -> float | None:
        """The turn rate that brings the robot to ``goal.heading`` on the spot, or None when
        the goal has no heading or the robot faces it (twice the tolerance once reached, so
        that heading noise does not start the turn again)."""
        if goal.heading is None:
            return None
        err = math.atan2(math.sin(goal.heading - pose.theta), math.cos(goal.heading - pose.theta))
        slack = 2.0 if self.state is NavState.REACHED else 1.0
        if abs(err) <= slack * goal.heading_tolerance:
            return None
        return float(np.clip(1.5 * err, -0.6, 0.6))

    def _result(
        self, v: float, omega: float, t: float, error: StageError | None, events: Sequence
    ) -> NavResult:
        status = NavStatus(t, self.state, self.goal, self.error)
        return NavResult(v, omega, status, self.path, error, tuple(events))

    def _standing(self, t: float, tracks: Sequence[Track], pose: Pose2D) -> list[Track]:
        """The fresh tracks of people standing (or nearly), and the people remembered standing
        out of sight (see :meth:`_remember`)."""
        p = self.params
        fresh = [tr for tr in tracks if t - tr.last_seen <= p.track_fresh_s]
        standing = [tr for tr in fresh if math.hypot(tr.vx, tr.vy) < p.standing_speed]
        standing += self._remember(t, fresh, standing, pose)
        here = [(tr.x, tr.y) for tr in standing]  # a spot nobody stands on is passable again
        self._impassable = [
            q for q in self._impassable if any(math.dist(q, h) < p.moved_m for h in here)
        ]
        return standing

    def _remember(
        self, t: float, fresh: list[Track], standing: list[Track], pose: Pose2D
    ) -> list[Track]:
        """People seen standing who are out of sight now, for ``person_memory_s``: a person
        standing in the way does not vanish when the robot turns away, so the path does not
        swing back through them (then the long way again: issue 14's back and forth). A
        memory ends when a fresh track near it walks, when the robot looks at the spot from
        within ``person_forget_m`` and sees nobody there, or when it is old."""
        p = self.params
        memory = self._memory
        for tr in standing:
            for k in [k for k, m in memory.items() if math.dist(m[:2], (tr.x, tr.y)) < p.moved_m]:
                del memory[k]
            memory[tr.id] = (tr.x, tr.y, t)
        out = []
        for k, (x, y, seen) in list(memory.items()):
            near = [tr for tr in fresh if math.hypot(tr.x - x, tr.y - y) < 1.0]
            if any(tr in standing for tr in near):
                continue  # seen standing now: the fresh track stands for them
            bearing = abs(float(wrap_angle(math.atan2(y - pose.y, x - pose.x) - pose.theta)))
            looked = (
                math.hypot(x - pose.x, y - pose.y) < p.person_forget_m
                and bearing < math.radians(20.0)
                and not near
            )
            if near or looked or t - seen > p.person_memory_s:
                del memory[k]
                continue
            out.append(Track(k, x, y, 0.0, 0.0, seen))
        return out

    def _with_people(
        self, fused: FusedGrid, pose: Pose2D, goal: NavGoal, standing: Sequence[Track]
    ) -> FusedGrid:
        """The grid the planner gets: ``fused``, or a copy with the standing people stamped
        (see the module docstring); remembers whom the new path was planned with, stamped or
        deliberately not (on the goal, or too close to the robot for a disc)."""
        res = fused.grid.resolution
        keepout = {tr.id: self._keepout(tr, pose, fused) for tr in standing}
        self._planned_around = {tr.id: (tr.x, tr.y, keepout[tr.id]) for tr in standing}
        discs = []
        for tr in standing:
            if math.hypot(tr.x - goal.x, tr.y - goal.y) < keepout[tr.id] + self.robot.radius:
                continue  # on the goal: the local stage's
            gap = math.hypot(tr.x - pose.x, tr.y - pose.y) - self.robot.radius - 2.0 * res
            radius = min(keepout[tr.id], gap)
            if radius > res:
                discs.append((tr.x, tr.y, radius))
        if not discs:
            return fused
        grid = fused.grid.copy()
        for x, y, radius in discs:
            rc = grid.world_to_cell(np.array([[x, y]]))[0] + _disc(radius, res)
            rc = rc[grid.in_bounds(rc)]
            grid.prob[rc[:, 0], rc[:, 1]] = 1.0
            grid.observed[rc[:, 0], rc[:, 1]] = True
        return FusedGrid(fused.stamp, grid, None, fused.shift)

    def _keepout(self, tr: Track, pose: Pose2D, fused: FusedGrid | None) -> float:
        """The disc a standing person is planned around: ``person_keepout_m``, shrunk where
        the fused grid leaves little room beside them across the robot's way (module
        docstring)."""
        p = self.params
        if fused is None:
            return p.person_keepout_m
        pp = p.person_pass
        pts = _occupied_near(fused.grid, tr.x, tr.y, pp.probe + pp.band)
        toward = np.array([tr.x - pose.x, tr.y - pose.y])
        xy = np.array([tr.x, tr.y])
        if any(math.dist(q, (tr.x, tr.y)) < p.moved_m for q in self._impassable):
            return p.person_keepout_m  # judged so once where they stand: no flip-flop
        if not passable(pts, xy, toward, pp):  # no contact-free way past: plan round them
            if max(side_room(pts, xy, toward, pp)) < pp.probe:  # both sides seen: for good
                self._impassable.append((tr.x, tr.y))
            return p.person_keepout_m
        return min(p.person_keepout_m, pp.person_radius + person_gap(pts, xy, toward, pp))

    def _keep_off_carriageway(
        self, seen: FusedGrid, pose: Pose2D, goal: NavGoal, carriageway: CarriagewayMap | None
    ) -> FusedGrid:
        """The planner's grid with the carriageway stamped occupied, unless the goal allows
        it (module docstring).

        Raises:
            GoalOccupied: the goal lies on the carriageway.
            StartOccupied: the robot stands on it.
        """
        if carriageway is None or goal.allow_carriageway or not carriageway.mask.any():
            return seen
        if carriageway.at(np.array([[goal.x, goal.y]]))[0]:
            raise GoalOccupied(
                f"goal ({goal.x:.2f}, {goal.y:.2f}) lies on the carriageway "
                "(NavGoal.allow_carriageway is not set)"
            )
        if carriageway.at(np.array([[pose.x, pose.y]]))[0]:
            raise StartOccupied(
                "the robot stands on the carriageway; leaving it needs a goal with "
                "allow_carriageway"
            )
        stamp = carriageway.on_grid(seen.grid)
        if not stamp.any():
            return seen
        grid = seen.grid.copy()  # g^f itself is the fusion stage's
        grid.prob[stamp] = 1.0
        grid.observed[stamp] = True
        return FusedGrid(seen.stamp, grid, None, seen.shift)

    def _on_carriageway(
        self, pose: Pose2D, goal: NavGoal | None, carriageway: CarriagewayMap | None
    ) -> str | None:
        """ "carriageway" when the path ahead (beyond ``near_m``) comes within ``body_m`` of
        the carriageway and the goal does not allow it."""
        if carriageway is None or goal is None or goal.allow_carriageway or self.path is None:
            return None
        wp = self.path.waypoints
        if len(wp) < 2 or not carriageway.mask.any():
            return None
        seg, _, foot = _nearest_segment(wp, self._progress, (pose.x, pose.y))
        ahead = self._ahead(seg, foot, carriageway.resolution)
        ahead = ahead[np.hypot(ahead[:, 0] - pose.x, ahead[:, 1] - pose.y) > self.params.near_m]
        if len(ahead) == 0:
            return None
        res = carriageway.resolution
        pts = (ahead[:, None, :] + _disc(self.params.body_m, res)[None, :, ::-1] * res).reshape(
            -1, 2
        )
        return "carriageway" if carriageway.at(pts).any() else None

    def _person_on_path(
        self, pose: Pose2D, standing: Sequence[Track], fused: FusedGrid | None = None
    ) -> str | None:
        """ "person" when the path ahead passes within the keep-out of a standing person it
        was not planned around (or who has moved since)."""
        p = self.params
        new = [
            tr
            for tr in standing
            if tr.id not in self._planned_around
            or math.dist(self._planned_around[tr.id][:2], (tr.x, tr.y)) > p.moved_m
        ]
        if not new or self.path is None or len(self.path.waypoints) < 2:
            return None
        seg, _, foot = _nearest_segment(self.path.waypoints, self._progress, (pose.x, pose.y))
        ahead = self._ahead(seg, foot, 0.1)
        if len(ahead) == 0:
            return None
        for tr in new:
            reach = self._keepout(tr, pose, fused) + self.robot.radius - 0.1  # less a cell
            if np.min(np.hypot(ahead[:, 0] - tr.x, ahead[:, 1] - tr.y)) < reach:
                self._cause = (tr.x, tr.y)
                return "person"
        return None

    def _ahead(self, seg: int, foot: np.ndarray, step: float) -> np.ndarray:
        """Points every ``step`` along the path from ``foot`` (on segment ``seg``) on, up to
        ``check_ahead_m``: the part of the path whose validity is checked."""
        assert self.path is not None
        rest = np.vstack([foot[None, :], self.path.waypoints[seg + 1 :]])
        return _resample(rest, step, self.params.check_ahead_m)

    def _invalid(self, pose: Pose2D, fused: FusedGrid | None) -> str | None:
        """Why the current path should be replaced, or None."""
        assert self.path is not None
        wp = self.path.waypoints
        if len(wp) == 0:
            return "empty"
        if len(wp) == 1:  # a bare goal point: the local stage heads straight for it
            return None
        seg, dist, foot = _nearest_segment(wp, self._progress, (pose.x, pose.y))
        self._progress = seg
        if dist > self.params.stray_m:
            return "strayed"
        if fused is None:
            return None
        ahead = self._ahead(seg, foot, fused.grid.resolution)
        if len(ahead) == 0:
            return None
        grid = fused.grid
        rc = grid.world_to_cell(ahead)
        rc = (rc[:, None, :] + _disc(self.params.body_m, grid.resolution)[None, :, :]).reshape(
            -1, 2
        )
        rc = rc[grid.in_bounds(rc)]
        hit = rc[grid.prob[rc[:, 0], rc[:, 1]] >= P_OCC]
        if len(hit) == 0:
            return None
        xy = grid.cell_to_world(hit)  # what lies near the robot is the local stage's
        dist = np.hypot(xy[:, 0] - pose.x, xy[:, 1] - pose.y)
        away = dist > self.params.near_m
        if not np.any(away):
            return None
        k = int(np.argmin(np.where(away, dist, np.inf)))  # the nearest blocking cell
        self._cause = (float(xy[k, 0]), float(xy[k, 1]))
        return "blocked"


def _occupied_near(grid: Any, x: float, y: float, radius: float) -> np.ndarray:
    """(N, 2) centres of the occupied cells (p >= P_OCC) within a square of ``radius``."""
    lo = grid.world_to_cell(np.array([x - radius, y - radius]))
    hi = grid.world_to_cell(np.array([x + radius, y + radius])) + 1
    ny, nx = grid.shape
    r0, c0 = max(0, int(lo[0])), max(0, int(lo[1]))
    r1, c1 = min(ny, int(hi[0])), min(nx, int(hi[1]))
    if r0 >= r1 or c0 >= c1:
        return np.zeros((0, 2))
    rr, cc = np.nonzero(grid.prob[r0:r1, c0:c1] >= P_OCC)
    if len(rr) == 0:
        return np.zeros((0, 2))
    return grid.cell_to_world(np.stack([rr + r0, cc + c0], axis=1))


@functools.lru_cache(maxsize=8)
def _disc(radius: float, resolution: float) -> np.ndarray:
    """(K, 2) cell offsets within ``radius`` of a cell centre."""
    n = int(np.ceil(radius / resolution))
    r, c = np.mgrid[-n : n + 1, -n : n + 1]
    keep = (r * r + c * c) * resolution**2 <= radius * radius
    return np.stack([r[keep], c[keep]], axis=1)


def _nearest_segment(
    wp: np.ndarray, start: int, p: tuple[float, float]
) -> tuple[int, float, np.ndarray]:
    """(segment index ≥ start, distance, foot point) of the polyline part nearest to p."""
    if len(wp) == 1:
        return 0, float(np.hypot(*(wp[0] - p))), wp[0]
    a, b = wp[start:-1], wp[start + 1 :]
    ab = b - a
    denom = np.maximum((ab**2).sum(axis=1), 1e-12)
    s = np.clip(((np.asarray(p) - a) * ab).sum(axis=1) / denom, 0.0, 1.0)
    feet = a + s[:, None] * ab
    d = np.hypot(feet[:, 0] - p[0], feet[:, 1] - p[1])
    i = int(np.argmin(d))
    return start + i, float(d[i]), feet[i]


def _resample(points: np.ndarray, step: float, limit: float) -> np.ndarray:
    """Points every ``step`` along a polyline, up to ``limit`` metres from its start."""
    if len(points) < 2:
        return points
    seg = np.diff(points, axis=0)
    lengths = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(lengths)])
    total = min(float(cum[-1]), limit)
    s = np.arange(0.0, total + 1e-9, step)
    x = np.interp(s, cum, points[:, 0])
    y = np.interp(s, cum, points[:, 1])
    return np.stack([x, y], axis=1)
