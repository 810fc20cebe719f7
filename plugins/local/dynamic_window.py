"""Dynamic-window local avoidance (the default ``local`` plugin), in two designs.

Both sample target velocities (v, ω) in the window reachable from the current velocity within
``window_s`` at the robot's acceleration limits, roll each out for ``horizon_s`` (ramping to
the target at the limits, then braking to a stop at the limits along the same curvature), and
send the first control step of the best roll-out, so that the command always lies within one
step's acceleration of the current velocity. Both keep what is physics: that window, the
braking tails, slowing to ``corner_speed`` for a corner of the path ahead (braking for it in
time), capping the speed so as to stop at the goal, and stopping within ``goal_tolerance``.
Obstacles are the scan's points (plus the last second's now behind the scanner) and, when a
runner hands it the fused grid (:meth:`DynamicWindow.observe_map`), the grid's occupied cells,
which cover what the LMS200's plane misses (curbs, bench seats, car bodies). Vectorised over
samples × time steps × points.

``design = "cost_to_go"`` (issue 14: one design; Brock & Khatib's global dynamic window). Its
progress term is a navigation function over a 12 m × 12 m window at 0.2 m
(:mod:`ace_bt_plugins.local.cost_to_go`, aligned with the map's axes): each cell costs 1 per
metre, plus up to ``clearance_cost`` = 4 as the gap to an obstacle falls from ``clearance_m`` =
0.5 m to contact, plus up to ``person_cost`` = 8 as the gap to a person (where they stand now)
falls from ``person_clearance_m`` = 1 m, plus ``path_cost`` = 4 per metre beyond
``path_slack_m`` = 0.2 m from the path (the path keeps clear of what the grid may not yet show;
it is no guide within 1.65 m of a person standing on it); a cell is impassable only where the
robot disc would touch (gap below ``contact_m`` = 0.05 m, map cells 0.05 m nearer as cell
centres, people 0.1 m). Dijkstra from the path's sub-goal (where the path leaves the window, or
its end) gives the cost to go, which has no local minimum but the sub-goal. Each roll-out
scores: the cost to go at the horizon's end; ``w_turn`` = 1 × (1 − cos e)/2 for the heading
error e there against the field's descent (its slope smoothed over a cell), and ``w_align`` = 8
× the same per metre driven (so that it turns on the spot while the way lies far off, and rolls
off as the turn completes); what people's predicted motion adds to the person cost along it;
the distance driven faster than an allowance (``creep_speed`` = 0.3 m/s at contact, full speed
at 0.3 m from obstacles and 1 m from people) at ``w_fast`` = 3 × the cells' cost; and
``w_smooth`` = 0.02 per rad/s. A roll-out that touches anything (robot disc against points,
cells and predicted people, over horizon and tail) scores worse than any that does not, and
among touching ones the shallowest wins. So turning in place, leaving a pocket, creeping along
a facade, passing a person slowly and close on a narrow sidewalk, and standing still when
nothing is better all come out of the one argmin: no timers, no latched modes. Its parameters
are ``window_m`` … ``w_smooth`` below, plus the shared ones (``horizon_s``, ``sim_dt``,
``window_s``, ``n_v``, ``n_omega``, ``person_radius``, ``person_horizon_s``, ``map_p_occ``,
``memory_s``, ``goal_tolerance``, ``velocity_trust``, ``corner_angle``, ``corner_speed``).
Cost: about 3× the legacy design per step (bench/bench_local.py: 104 vs 33 ms on a loaded
2-core machine, the field alone 39 ms). Measured (course, seed 1; legacy in brackets):
generated city 3x3 seed 11 goal, 0 collisions, least clearance 0.067 m (0.121), 362 s (368);
narrow goal, 0, 0.125 m (0.124), 218 s (331); munich_mini goal, 0, 0.166 m (0.057), 363 s
(388), least person distance 0.35 m (0.65).

``design = "legacy"`` (the default until the held-out check decides): rejects roll-outs that
come closer than ``radius + obstacle_margin`` to a laser point (map cells ``map_margin``
farther) or ``radius + person_radius + person_margin`` to a tracked person predicted at
constant velocity, and scores the rest on progress and heading towards a lookahead point on
the path, the largest distance from the path over the horizon, clearance and speed (the
person margin shrinks where the way beside a person is narrow, :func:`ace_bt.passing.
person_gap` over the points and cells either side of them, down to ``person_margin_min``, and
such a person is passed at most ``narrow_speed`` fast); with
eight special cases grown round its local minima: rotate-in-place hysteresis
(``rotate_threshold``), an escape turn on the spot when every forward arc is blocked (latched
until done; also from standstill), a squeeze/creep through gaps narrower than the margins
(``squeeze_margin``, ``squeeze_speed``), "safe progress beats standing", a stall timer
(``wriggle_after_s``) followed by a wriggle turn towards a direction a creep keeps or a
wriggle creep along an arc that narrows no gap (narrow world, seed 1), and a fallback that
keeps as far as it can from a person closing in.

What it is not: a planner of the whole route (cost_to_go refines the path it is given inside
its window; legacy follows it); it does not reverse (the LMS200 sees the front half-plane
only).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.local.cost_to_go import (
    CostField,
    FieldSpec,
    cost_to_go,
    graded,
    obstacle_gaps,
)
from ace_bt_plugins.local.path_follow import Lookahead, lookahead, resample
from ace_bt_plugins.local.velocity import planned_from
from scipy.spatial import cKDTree

from ace_bt import StagePlugin, hookimpl
from ace_bt.errors import InputError
from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.grid import P_OCC, OccupancyGrid
from ace_bt.messages import FusedGrid, LaserScan, Path, Track
from ace_bt.passing import PassParams, person_gap
from ace_bt.robot import RobotSpec
from ace_bt.stages import StageContext

_SLACK = 1e-4
"""Inside a margin already, a roll-out may not come closer than this (m)."""


@dataclass(frozen=True)
class DynamicWindowParams:
    """Parameters of :class:`DynamicWindow`."""

    horizon_s: float = 1.5  # roll-out time before the braking tail (s)
    sim_dt: float = 0.15  # roll-out time step (s)
    window_s: float = 0.5  # targets are reachable within this time at the limits (s)
    n_v: int = 6  # speed samples
    n_omega: int = 11  # turn-rate samples
    lookahead: float = 1.8  # lookahead along the path (m)
    obstacle_margin: float = 0.2  # least gap to any laser point (m, edge of the robot)
    person_radius: float = 0.25  # a tracked person's disc (m)
    person_margin: float = 0.5  # least gap to a person, edge to edge (m) ...
    person_margin_min: float = 0.15  # ... shrinking to this where the way beside them is
    # narrow (legacy; ace_bt.passing.person_gap over the obstacles either side of them) (m)
    narrow_speed: float = 0.4  # a person within 2.5 m with a shrunk margin is passed at most
    # this fast (legacy; m/s)
    buffer: float = 0.01  # added to both margins for roll-out and scan discretisation (m)
    person_horizon_s: float = 3.5  # constant-velocity prediction is held after this (s)
    clearance_cap: float = 0.3  # obstacle gaps beyond this score no better (m)
    person_clearance_cap: float = 1.5  # person gaps beyond this score no better (m)
    w_progress: float = 1.0  # weight: approach to the lookahead point
    w_heading: float = 0.4  # weight: heading towards the lookahead point at the horizon
    w_clearance: float = 0.3  # weight: obstacle clearance
    w_person: float = 0.5  # weight: person clearance
    w_speed: float = 0.2  # weight: speed at the horizon
    w_path: float = 2.0  # weight: the horizon's largest distance from the path (capped at 1 m)
    rotate_threshold: float = 1.2  # turn in place above this bearing to the path (rad)
    rotate_speed: float = 0.15  # ... once slower than this (m/s)
    squeeze_margin: float = 0.1  # ... except in a gap too narrow for it, crept through (m)
    squeeze_speed: float = 0.3  # ... at most this fast (m/s)
    escape_m: float = 1.0  # a blocked robot turns towards a direction clear this far (m)
    escape_stale_s: float = 1.0  # an escape turn still latched when the stage was not called
    # for this long (s: navigation had no path, stood at its goal or turned on the spot in
    # between) is dropped: what blocked the arcs then says nothing about the new path.
    # munich_mini seed 2: latched on approaching a person (83 s), it turned the robot away
    # from its leader when following began 20 s later, and the leader was lost
    wriggle_after_s: float = 3.0  # stalled this long (no roomy progress for the obstacles),
    # turn towards a direction that keeps the squeeze margin (s); people usually clear first
    map_radius: float = 3.0  # with observe_map(): occupied cells this near count (m)
    map_p_occ: float = P_OCC  # ... at this occupancy or above
    map_margin: float = 0.1  # ... kept this much farther than laser points (m): a cell centre
    # lies up to half a cell from the edge it stands for, and the map is only as good as the
    # pose it was drawn at
    memory_s: float = 1.0  # keep older scan points this long for the blind rear half (s)
    goal_tolerance: float = 0.2  # stop within this distance of the last waypoint (m)
    velocity_trust: float = 0.15  # the last command stands for the current speed while the
    # odometry's (noisy) speed lies this near it (m/s; rad/s for the turn rate times 2): a
    # window around the noisy value makes braking a random walk
    corner_angle: float = 0.5  # the path turning more than this ahead is a corner (rad)
    corner_speed: float = 0.3  # ... taken at most this fast, braking for it in time (m/s)
    # -- design = "cost_to_go" (see the module docstring); the legacy parameters above from
    # lookahead to map_margin are not used by it
    design: str = "legacy"  # "legacy" (sampled scores and special cases) or "cost_to_go"
    window_m: float = 12.0  # the cost-to-go window's side, centred on the robot (m)
    window_resolution: float = 0.2  # ... its cells (m)
    contact_m: float = 0.05  # an obstacle gap below this is contact: the only hard limit (m)
    map_contact_m: float = 0.05  # map cells count this much nearer (a cell centre is not the
    # edge it stands for; the map is drawn at estimated poses) (m)
    clearance_m: float = 0.5  # obstacle gaps below this cost extra per metre, linearly ...
    clearance_cost: float = 4.0  # ... up to this at contact (per metre travelled)
    person_contact_m: float = 0.1  # a person gap below this is contact (edge to edge, m)
    person_clearance_m: float = 1.0  # person gaps below this cost extra per metre ...
    person_cost: float = 8.0  # ... up to this at contact
    path_slack_m: float = 0.2  # distance from the path that costs nothing (m) ...
    path_cost: float = 4.0  # ... beyond it, this per metre off the path per metre travelled
    w_turn: float = 1.0  # cost (m) of ending the horizon facing away from the field's descent
    w_align: float = 8.0  # cost per metre driven facing away from it (1 - cos of the error)/2:
    # turning on the spot beats an arc while the error exceeds about 50 degrees
    creep_speed: float = 0.3  # the speed allowed at contact; full speed at a gap of ...
    slow_gap_m: float = 0.3  # ... this to obstacles (m) and ...
    person_slow_gap_m: float = 1.0  # ... this to people (m)
    w_fast: float = 3.0  # cost per metre driven faster than that allowance
    w_smooth: float = 0.02  # cost per rad/s of turn rate (breaks ties towards straight)


@dataclass(frozen=True)
class Rollouts:
    """Sampled trajectories in the robot frame: (S, K) arrays; the first ``k_h`` steps are
    the horizon, the rest the braking tail. ``t`` (K,) is the end time of each step."""

    vt: np.ndarray
    wt: np.ndarray
    x: np.ndarray
    y: np.ndarray
    th: np.ndarray
    v_h: np.ndarray
    t: np.ndarray
    k_h: int


def rollout(
    v0: float,
    w0: float,
    vt: np.ndarray,
    wt: np.ndarray,
    robot: RobotSpec,
    dt: float,
    k_h: int,
    k_tail: int,
) -> Rollouts:
    """Roll out targets (vt, wt) from (v0, w0): ramp at the limits for ``k_h`` steps, then
    brake at the speed limit along the reached curvature for ``k_tail`` steps."""
    acc, wacc = robot.acc_max, robot.omega_acc_max
    tm = ((np.arange(k_h) + 0.5) * dt)[None, :]
    v = v0 + np.clip((vt - v0)[:, None], -acc * tm, acc * tm)
    w = w0 + np.clip((wt - w0)[:, None], -wacc * tm, wacc * tm)
    th_h = k_h * dt
    v_h = v0 + np.clip(vt - v0, -acc * th_h, acc * th_h)
    w_h = w0 + np.clip(wt - w0, -wacc * th_h, wacc * th_h)
    tt = ((np.arange(k_tail) + 0.5) * dt)[None, :]
    v_tail = np.maximum(0.0, v_h[:, None] - acc * tt)
    kappa = np.where(np.abs(v_h) > 1e-6, w_h / np.where(np.abs(v_h) > 1e-6, v_h, 1.0), 0.0)
    w_tail = kappa[:, None] * v_tail
    v = np.concatenate([v, v_tail], axis=1)
    w = np.concatenate([w, w_tail], axis=1)
    th = np.cumsum(w * dt, axis=1)
    th_mid = th - 0.5 * w * dt
    x = np.cumsum(v * dt * np.cos(th_mid), axis=1)
    y = np.cumsum(v * dt * np.sin(th_mid), axis=1)
    t = (np.arange(k_h + k_tail) + 1.0) * dt
    return Rollouts(vt, wt, x, y, th, v_h, t, k_h)


def people_in_robot_frame(tracks: Sequence[Track], pose: Pose2D) -> tuple[np.ndarray, np.ndarray]:
    """Tracks (map frame) → (J, 2) positions and (J, 2) velocities in the robot frame."""
    if not tracks:
        return np.zeros((0, 2)), np.zeros((0, 2))
    pos = np.array([[t.x, t.y] for t in tracks], dtype=float)
    vel = np.array([[t.vx, t.vy] for t in tracks], dtype=float)
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    rot = np.array([[c, s], [-s, c]])  # map → robot rotation
    return pose.inverse_transform_points(pos), vel @ rot.T


class DynamicWindow:
    """Follows :class:`ace_bt.stages.LocalStage`."""

    def __init__(self, params: DynamicWindowParams, ctx: StageContext) -> None:
        self.params = params
        self.robot = ctx.robot
        p = params
        self._k_h = max(1, math.ceil(p.horizon_s / p.sim_dt - 1e-9))
        self._k_tail = math.ceil(self.robot.v_max / self.robot.acc_max / p.sim_dt) + 1
        self._rotating = False
        self._grid: OccupancyGrid | None = None  # set by observe_map()
        self._memory: list[tuple[float, np.ndarray]] = []
        self._dmin: tuple[np.ndarray, float] = (np.zeros(0), np.inf)  # set by _obstacles
        self._escape: float | None = None  # set by choose(): turn this far (robot frame)
        self._escape_to: float | None = None  # the heading (map frame) being turned to
        self._last: tuple[float, float] | None = None  # the last command sent
        self._called: float | None = None  # when command() was last called
        self._stalled = False  # set by choose(): standing, obstacles leave no roomy progress
        self._stalled_since: float | None = None
        if p.design not in ("legacy", "cost_to_go"):
            raise InputError(f"dynamic_window.design: legacy or cost_to_go, not {p.design!r}")
        self._spec = FieldSpec(
            p.window_m, p.window_resolution, self.robot.radius, p.contact_m, p.clearance_m,
            p.clearance_cost, p.person_radius, p.person_contact_m, p.person_clearance_m,
            p.person_cost, p.path_slack_m, p.path_cost,
        )  # fmt: skip
        self.last_field: CostField | None = None  # the newest cost-to-go field (cost_to_go)

    # -- the stage ----------------------------------------------------------------------
    def command(
        self,
        pose: Pose2D,
        velocity: tuple[float, float],
        path: Path,
        scan: LaserScan | None,
        tracks: Sequence[Track],
        stamp: float,
    ) -> tuple[float, float]:
        """The next (v, ω); see the module docstring."""
        called = self._called
        if called is not None and stamp - called > self.params.escape_stale_s:
            self._escape_to = None  # a stale latch (see escape_stale_s)
        self._called = stamp
        cmd = self._command(pose, self._current(velocity), path, scan, tracks, stamp)
        self._last = cmd
        return cmd

    def _current(self, velocity: tuple[float, float]) -> tuple[float, float]:
        """The velocity to plan from: the last command while the odometry agrees with it."""
        return planned_from(velocity, self._last, self.robot, self.params.velocity_trust)

    def _command(
        self,
        pose: Pose2D,
        velocity: tuple[float, float],
        path: Path,
        scan: LaserScan | None,
        tracks: Sequence[Track],
        stamp: float,
    ) -> tuple[float, float]:
        v0, w0 = velocity
        wp = np.asarray(path.waypoints, dtype=float).reshape(-1, 2)
        if len(wp) == 0:
            return self._step_towards(v0, w0, 0.0, 0.0)
        local = pose.inverse_transform_points(wp)
        la = lookahead(local, np.zeros(2), self.params.lookahead)
        if math.hypot(*la.goal) < self.params.goal_tolerance:
            self._rotating = False
            self._escape_to = None
            return self._step_towards(v0, w0, 0.0, 0.0)
        if self.params.design == "cost_to_go":
            return self._command_cost_to_go(pose, v0, w0, local, la, scan, tracks, stamp)
        if self._escape_to is not None:  # finish turning towards the clear direction
            err = float(wrap_angle(self._escape_to - pose.theta))
            if abs(err) > math.radians(2.0):
                return self._rotate(v0, w0, err)
            self._escape_to = None
        bearing = math.atan2(la.point[1], la.point[0])
        if abs(bearing) > self.params.rotate_threshold and abs(v0) < self.params.rotate_speed:
            self._rotating = True
        elif abs(bearing) < self.params.rotate_threshold / 3.0:
            self._rotating = False
        if self._rotating:
            return self._rotate(v0, w0, bearing)
        points = self._remember(pose, scan, stamp)
        mapped = self._map_points(pose) if self._grid is not None else None
        ppos, pvel = people_in_robot_frame(tracks, pose)
        remaining = max(la.remaining, math.hypot(*la.goal))
        span = self.params.lookahead + self.robot.v_max * self.params.horizon_s
        near_path = resample(local, max(0.0, la.along - 0.5), span + 0.5, 0.1)
        self._escape = None
        v_limit = self.corner_limit(local, la.along)
        since = self._stalled_since
        wriggle = since is not None and stamp - since >= self.params.wriggle_after_s
        margins = self.person_margins(ppos, points, mapped)
        near = np.hypot(ppos[:, 0], ppos[:, 1]) < 2.5
        if (near & (margins < self.params.person_margin - 1e-9)).any():
            v_limit = min(v_limit, self.params.narrow_speed)
        cmd = self.choose(
            v0, w0, la.point, remaining, points, ppos, pvel, near_path, mapped, v_limit, wriggle,
            margins,
        )  # fmt: skip
        if not self._stalled or wriggle:
            self._stalled_since = None
        elif since is None:
            self._stalled_since = stamp
        if self._escape is not None:
            self._escape_to = float(wrap_angle(pose.theta + self._escape))
        return cmd

    def _command_cost_to_go(
        self,
        pose: Pose2D,
        v0: float,
        w0: float,
        local: np.ndarray,
        la: Lookahead,
        scan: LaserScan | None,
        tracks: Sequence[Track],
        stamp: float,
    ) -> tuple[float, float]:
        """design = "cost_to_go": gather the robot-frame inputs of :meth:`plan`."""
        p = self.params
        points = self._remember(pose, scan, stamp)
        reach = 0.75 * p.window_m + p.clearance_m + self.robot.radius
        mapped = self._map_points(pose, reach) if self._grid is not None else np.zeros((0, 2))
        ppos, pvel = people_in_robot_frame(tracks, pose)
        ahead = resample(local, la.along, 1.5 * p.window_m, 0.1)
        remaining = max(la.remaining, math.hypot(*la.goal))
        v_limit = self.corner_limit(local, la.along)
        return self.plan(v0, w0, ahead, remaining, points, mapped, ppos, pvel, v_limit, pose)

    def plan(
        self,
        v0: float,
        w0: float,
        ahead: np.ndarray,
        remaining: float,
        points: np.ndarray,
        mapped: np.ndarray,
        ppos: np.ndarray,
        pvel: np.ndarray,
        v_limit: float = math.inf,
        pose: Pose2D | None = None,
    ) -> tuple[float, float]:
        """design = "cost_to_go": one argmin over the window (all inputs robot frame: ``ahead``
        the path from the robot's projection on, 0.1 m apart; ``points`` laser points;
        ``mapped`` occupied map cells; ``ppos``/``pvel`` people; ``pose`` the robot's, which
        only aligns the field's window with the map's axes). See the module docstring."""
        p, r = self.params, self.robot
        pose = pose or Pose2D(0.0, 0.0, 0.0)
        res = p.window_resolution
        centre = np.round(np.array([pose.x, pose.y]) / res) * res
        frame = (pose.theta, pose.x - float(centre[0]), pose.y - float(centre[1]))
        field = cost_to_go(self._spec, points, mapped, p.map_contact_m, ppos, ahead, frame)
        self.last_field = field
        vt, wt = self.window(v0, w0, remaining, v_limit)
        ro = rollout(v0, w0, vt, wt, r, p.sim_dt, self._k_h, self._k_tail)
        gap_o = self._obstacle_gaps_along(ro, points, mapped)
        gap_p = self._person_gaps_along(ro, ppos, pvel)
        gap_now = self._person_gaps_along(ro, ppos, np.zeros_like(pvel))[:, : ro.k_h]
        touch = np.maximum(0.0, p.contact_m - gap_o).max(axis=1)
        touch += np.maximum(0.0, p.person_contact_m - gap_p).max(axis=1)
        h = ro.k_h
        x0 = np.concatenate([np.zeros((len(vt), 1)), ro.x[:, : h - 1]], axis=1)
        y0 = np.concatenate([np.zeros((len(vt), 1)), ro.y[:, : h - 1]], axis=1)
        ds = np.hypot(ro.x[:, :h] - x0, ro.y[:, :h] - y0)  # (S, k_h) step lengths
        go, gp = gap_o[:, :h], gap_p[:, :h]
        # the field prices people where they stand; a roll-out pays what their motion adds
        moved = graded(gp, p.person_clearance_m, p.person_cost)
        moved -= graded(gap_now, p.person_clearance_m, p.person_cost)
        allowed = p.creep_speed + (r.v_max - p.creep_speed) * np.clip(
            np.minimum(go / p.slow_gap_m, gp / p.person_slow_gap_m), 0.0, 1.0
        )
        # in units of the field: faster than allowed gains cell cost per metre, pays more
        cells = field.cell_cost(ro.x[:, :h], ro.y[:, :h])
        fast = (np.maximum(0.0, ds - allowed * p.sim_dt) * cells).sum(axis=1)
        f, gx, gy = field.lookup(ro.x[:, :h], ro.y[:, :h])
        # 0 driving down the field's slope, 1 driving up it; free at the sub-goal (f ~ 0)
        off = 0.5 * (1.0 - np.cos(np.arctan2(-gy, -gx) - ro.th[:, :h]))
        off = np.where(np.hypot(gx, gy) > 1e-6, off, 0.0) * np.clip(f / 0.5, 0.0, 1.0)
        score = f[:, -1] + ((np.maximum(moved, 0.0) + p.w_align * off) * ds).sum(axis=1)
        score += p.w_turn * off[:, -1] + p.w_fast * fast
        score += p.w_smooth * np.abs(wt)
        # contact: worse than any roll-out without it; among touching ones the shallowest
        score = np.where(touch > 0.0, 1e6 * (1.0 + touch), score)
        best = int(np.argmin(score))
        self.last_scores = (vt, wt, score, touch)
        return self._step_towards(v0, w0, float(vt[best]), float(wt[best]))

    def _obstacle_gaps_along(
        self, ro: Rollouts, points: np.ndarray, mapped: np.ndarray
    ) -> np.ndarray:
        """(S, K) gaps of the robot disc to obstacle points and map cells along each roll-out,
        edge to edge (capped at ``clearance_m`` or ``slow_gap_m``)."""
        p, r = self.params, self.robot
        xy = np.stack([ro.x.ravel(), ro.y.ravel()], axis=1)
        reach = float(np.max(np.hypot(ro.x, ro.y))) + r.radius + 1.0
        near = [q[np.hypot(q[:, 0], q[:, 1]) < reach] for q in (points, mapped)]
        upper = max(p.clearance_m, p.slow_gap_m)
        gap_o = obstacle_gaps(xy, near[0], near[1], p.map_contact_m, r.radius, upper)
        return gap_o.reshape(ro.x.shape)

    def _person_gaps_along(self, ro: Rollouts, ppos: np.ndarray, pvel: np.ndarray) -> np.ndarray:
        """(S, K) gaps of the robot disc to people predicted at constant velocity (held after
        ``person_horizon_s``) along each roll-out, edge to edge."""
        p, r = self.params, self.robot
        if len(ppos) == 0:
            return np.full(ro.x.shape, np.inf)
        tp = np.minimum(ro.t, p.person_horizon_s)
        pred = ppos[None, :, :] + tp[:, None, None] * pvel[None, :, :]  # (K, J, 2)
        dx = ro.x[:, :, None] - pred[None, :, :, 0]
        dy = ro.y[:, :, None] - pred[None, :, :, 1]
        return np.sqrt(dx * dx + dy * dy).min(axis=2) - r.radius - p.person_radius

    def observe_map(self, fused: FusedGrid | None) -> None:
        """Optional: the newest fused grid. Its occupied cells near the robot then count as
        obstacle points too, covering what the LMS200's plane misses (curbs, bench seats, car
        bodies). A runner that never calls this gets scan-only avoidance."""
        self._grid = None if fused is None else fused.grid

    def _map_points(self, pose: Pose2D, radius: float | None = None) -> np.ndarray:
        """Centres of occupied cells within ``radius`` (default ``map_radius``) of the pose
        (a square), robot frame."""
        g = self._grid
        rad = self.params.map_radius if radius is None else radius
        assert g is not None
        lo = g.world_to_cell(np.array([pose.x - rad, pose.y - rad]))
        hi = g.world_to_cell(np.array([pose.x + rad, pose.y + rad])) + 1
        ny, nx = g.shape
        r0, c0 = max(0, int(lo[0])), max(0, int(lo[1]))
        r1, c1 = min(ny, int(hi[0])), min(nx, int(hi[1]))
        if r0 >= r1 or c0 >= c1:
            return np.zeros((0, 2))
        rr, cc = np.nonzero(g.prob[r0:r1, c0:c1] >= self.params.map_p_occ)
        if len(rr) == 0:
            return np.zeros((0, 2))
        xy = g.cell_to_world(np.stack([rr + r0, cc + c0], axis=1))
        return pose.inverse_transform_points(xy)

    def _remember(self, pose: Pose2D, scan: LaserScan | None, stamp: float) -> np.ndarray:
        """The scan's points plus remembered ones now behind the scanner (robot frame)."""
        current = scan.points() if scan is not None else np.zeros((0, 2))
        p = self.params
        if p.memory_s <= 0.0:
            return current
        reach = 3.0 * self.robot.radius + p.obstacle_margin + p.clearance_cap
        self._memory = [(t, m) for t, m in self._memory if stamp - p.memory_s <= t <= stamp]
        points = current
        if self._memory:
            old = pose.inverse_transform_points(np.concatenate([m for _, m in self._memory]))
            behind = scan.mount.x if scan is not None else np.inf
            keep = (old[:, 0] < behind) & (np.hypot(old[:, 0], old[:, 1]) < reach)
            points = np.concatenate([current, old[keep]])
        near = current[np.hypot(current[:, 0], current[:, 1]) < reach]
        if len(near):
            self._memory.append((stamp, pose.transform_points(near)))
        return points

    # -- the window ---------------------------------------------------------------------
    def corner_limit(self, local: np.ndarray, along: float) -> float:
        """The speed from which the robot can still brake to ``corner_speed`` before the path
        (robot frame, ``along`` = arc length of the robot's projection) turns by more than
        ``corner_angle`` from the robot's heading; inf when it does not within braking reach."""
        p, r = self.params, self.robot
        if len(local) < 3:
            return math.inf
        step = 0.1
        reach = r.v_max**2 / (2.0 * r.acc_max) + 0.5
        ahead = resample(local, along, reach, step)
        d = np.diff(ahead, axis=0)
        moving = np.hypot(d[:, 0], d[:, 1]) > 1e-6
        if moving.sum() < 2:
            return math.inf
        heading = np.arctan2(d[moving, 1], d[moving, 0])
        s = (np.nonzero(moving)[0]) * step
        turn = np.abs(heading)  # from the robot's heading (robot frame)
        sharp = turn > p.corner_angle
        if not sharp.any():
            return math.inf
        # at corner_speed by the time the turn must begin (its radius before the corner)
        dist = max(0.0, float(s[int(np.argmax(sharp))]) - p.corner_speed / r.omega_max)
        return math.sqrt(p.corner_speed**2 + 2.0 * r.acc_max * dist)

    def window(
        self, v0: float, w0: float, remaining: float, v_limit: float = math.inf
    ) -> tuple[np.ndarray, np.ndarray]:
        """The sampled targets: (S,) speeds and (S,) turn rates (speeds at most ``v_limit``
        and low enough to stop at the goal)."""
        r, p = self.robot, self.params
        v_cap = math.sqrt(2.0 * r.acc_max * max(0.0, remaining - p.goal_tolerance))
        v_cap = min(v_cap, v_limit)
        v_lo = max(0.0, v0 - r.acc_max * p.window_s)
        v_hi = max(v_lo, min(r.v_max, v0 + r.acc_max * p.window_s, v_cap))
        w_lo = max(-r.omega_max, w0 - r.omega_acc_max * p.window_s)
        w_hi = min(r.omega_max, w0 + r.omega_acc_max * p.window_s)
        vs = np.linspace(v_lo, v_hi, p.n_v)
        ws = np.linspace(w_lo, w_hi, p.n_omega)
        if w_lo < 0.0 < w_hi:
            ws = np.append(ws, 0.0)
        vv, ww = np.meshgrid(vs, ws, indexing="ij")
        return vv.ravel(), ww.ravel()

    def choose(
        self,
        v0: float,
        w0: float,
        target: np.ndarray,
        remaining: float,
        points: np.ndarray,
        ppos: np.ndarray,
        pvel: np.ndarray,
        near_path: np.ndarray | None = None,
        mapped: np.ndarray | None = None,
        v_limit: float = math.inf,
        wriggle: bool = False,
        person_margins: np.ndarray | None = None,
    ) -> tuple[float, float]:
        """Score the window against scan points and people (all robot frame); return the
        first step of the best admissible roll-out (or of the least bad one). ``near_path``
        are points of the path ahead (robot frame), for the path-distance term; ``mapped``
        are occupied map cells (robot frame), kept ``map_margin`` farther than scan points;
        ``v_limit`` caps the sampled speeds (a corner ahead); ``wriggle`` (the caller has
        been stalled for ``wriggle_after_s``) lets a robot that the obstacles leave no roomy
        progress turn on the spot towards a direction a creep with ``squeeze_margin`` keeps;
        ``person_margins`` (J,) each person's margin (default ``person_margin``).
        Sets ``_stalled`` when standing with no roomy progress for the obstacles."""
        p, r = self.params, self.robot
        self._stalled = False
        vt, wt = self.window(v0, w0, remaining, v_limit)
        ro = rollout(v0, w0, vt, wt, r, p.sim_dt, self._k_h, self._k_tail)
        obs_ok, obs_score = self._obstacles(ro, points, mapped)
        if mapped is not None and len(mapped):
            points = np.concatenate([points, mapped])  # the escape turn regards both alike
        per_ok, per_score, per_gap = self._people(ro, ppos, pvel, person_margins)
        score = self._progress(ro, target) + p.w_clearance * obs_score + p.w_person * per_score
        if near_path is not None and len(near_path) and p.w_path > 0.0:
            score -= p.w_path * self._path_deviation(ro, near_path)
        moving = vt > 0.05
        if not (obs_ok & moving).any():
            if abs(v0) < 0.05:
                # obstacles block every forward arc from standstill: turn on the spot towards
                # the clear direction nearest the target (a local minimum of plain DWA)
                heading = self.escape_heading(points, math.atan2(target[1], target[0]))
                if heading is not None:
                    self._escape = heading
                    return self._rotate(v0, w0, heading)
            if abs(v0) <= p.squeeze_speed + 1e-9:
                # no way round: a gap narrower than the margin, crept through with a smaller one
                dmin, d_now = self._dmin
                need = r.radius + p.squeeze_margin + p.buffer
                squeeze = (dmin >= min(need, d_now) - _SLACK) & (vt <= p.squeeze_speed)
                if (squeeze & moving & per_ok).any():
                    obs_ok = squeeze
        ok = obs_ok & per_ok
        h = ro.k_h - 1
        closer = np.hypot(target[0] - ro.x[:, h], target[1] - ro.y[:, h]) < math.hypot(*target)
        roomy = obs_score * p.clearance_cap > p.buffer  # not creeping along the margin
        progress = ok & moving & closer
        safe_progress = progress & roomy
        if safe_progress.any():  # standing still is never better than safe progress (it
            ok = safe_progress  # would win on clearance in front of a narrow passage)
        elif abs(v0) < 0.05 and not (obs_ok & moving & closer & roomy).any():
            self._stalled = True
            if wriggle:
                # in a pocket whose way out lies off the heading every arc from standstill
                # swings the body into what is beside it: face the way a creep would keep
                bearing = math.atan2(target[1], target[0])
                heading = self.escape_heading(points, bearing, p.squeeze_margin)
                if heading is not None:
                    self._escape = heading
                    return self._rotate(v0, w0, heading)
                # the way out lies ahead: creep along an arc that narrows no gap (already
                # inside a margin, none is roomy, and standing wins on clearance for ever;
                # narrow world, seed 1: 0.70 m from a facade, heading 1.3° into it, a pole
                # ahead on the other side)
                if progress.any():
                    ok = progress
        if ok.any():
            best = int(np.argmax(np.where(ok, score, -np.inf)))
        elif obs_ok.any():  # a person closes in whatever we do: keep as far as we can
            best = int(np.argmax(np.where(obs_ok, per_gap - 1e-3 * vt, -np.inf)))
        else:
            return self._step_towards(v0, w0, 0.0, 0.0)
        return self._step_towards(v0, w0, float(vt[best]), float(wt[best]))

    def _path_deviation(self, ro: Rollouts, near_path: np.ndarray) -> np.ndarray:
        """(S,) the largest distance of a horizon step from the path, capped at 1 m: the
        path keeps clear of what the scan cannot see (curbs, bench seats, car bodies)."""
        h = ro.k_h
        dx = ro.x[:, :h, None] - near_path[None, None, :, 0]
        dy = ro.y[:, :h, None] - near_path[None, None, :, 1]
        dev = np.sqrt((dx * dx + dy * dy).min(axis=2)).max(axis=1)
        return np.minimum(dev, 1.0)

    def escape_heading(
        self, points: np.ndarray, bearing: float, margin: float | None = None
    ) -> float | None:
        """The direction (robot frame) nearest ``bearing``, and within 90° of it, along which
        a straight move of ``escape_m`` keeps ``margin`` (default: the obstacle margin and a
        little extra room, so that arcs close to the chosen direction are clear too) or does
        not reduce the current gap; None if no direction does, or the best one needs less
        than 2°."""
        p, r = self.params, self.robot
        if len(points) == 0:
            return None
        margin = p.obstacle_margin + 0.05 if margin is None else margin
        need = r.radius + margin + p.buffer
        d_now = float(np.min(np.hypot(points[:, 0], points[:, 1])))
        phi = np.linspace(-math.pi, math.pi, 72, endpoint=False)
        steps = np.linspace(0.1, p.escape_m, 8)
        ray = np.stack(
            [np.cos(phi)[:, None] * steps[None, :], np.sin(phi)[:, None] * steps[None, :]], -1
        ).reshape(-1, 2)
        d, _ = cKDTree(points).query(ray, distance_upper_bound=need + 1.0)
        clear = d.reshape(len(phi), len(steps)).min(axis=1) >= min(need, d_now)
        if not clear.any():
            return None
        err = (phi - bearing + math.pi) % (2.0 * math.pi) - math.pi
        clear &= np.abs(err) <= math.pi / 2.0  # never away from the target
        if not clear.any():
            return None
        best = int(np.argmin(np.where(clear, np.abs(err), np.inf)))
        return None if abs(phi[best]) < math.radians(2.0) else float(phi[best])

    def _progress(self, ro: Rollouts, target: np.ndarray) -> np.ndarray:
        p, h = self.params, ro.k_h - 1
        ex, ey, eth = ro.x[:, h], ro.y[:, h], ro.th[:, h]
        d0 = math.hypot(*target)
        d_end = np.hypot(target[0] - ex, target[1] - ey)
        progress = (d0 - d_end) / (self.robot.v_max * p.horizon_s)
        err = np.arctan2(target[1] - ey, target[0] - ex) - eth
        err = (err + np.pi) % (2.0 * np.pi) - np.pi
        heading = np.where(d_end > 0.3, 1.0 - np.abs(err) / np.pi, 1.0)
        speed = ro.v_h / self.robot.v_max
        return p.w_progress * progress + p.w_heading * heading + p.w_speed * speed

    def _obstacles(
        self, ro: Rollouts, points: np.ndarray, mapped: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        p, r = self.params, self.robot
        s = ro.x.shape[0]
        self._dmin = (np.full(s, np.inf), np.inf)
        need = r.radius + p.obstacle_margin + p.buffer
        reach = float(np.max(np.hypot(ro.x, ro.y))) + need + p.clearance_cap
        dmin, d_now = self._gaps(ro, points, reach, need + p.clearance_cap)
        squeeze = dmin, d_now
        if mapped is not None and len(mapped):  # map cells count map_margin nearer
            m = p.map_margin
            dm, dm_now = self._gaps(ro, mapped, reach + m, need + p.clearance_cap + m)
            squeeze = np.minimum(dmin, dm), min(d_now, dm_now)  # squeezing drops map_margin
            dmin, d_now = np.minimum(dmin, dm - m), min(d_now, dm_now - m)
        if not np.isfinite(d_now):
            return np.ones(s, dtype=bool), np.ones(s)
        dmin = np.minimum(dmin, d_now)
        self._dmin = (np.minimum(squeeze[0], squeeze[1]), squeeze[1])
        ok = dmin >= min(need, d_now) - _SLACK
        return ok, np.clip(dmin - need, 0.0, p.clearance_cap) / p.clearance_cap

    @staticmethod
    def _gaps(
        ro: Rollouts, points: np.ndarray, reach: float, upper: float
    ) -> tuple[np.ndarray, float]:
        """(S,) least distance of each roll-out to ``points`` (inf beyond ``upper``), and the
        distance from the robot now."""
        s = ro.x.shape[0]
        if len(points) == 0:
            return np.full(s, np.inf), np.inf
        dist = np.hypot(points[:, 0], points[:, 1])
        d_now = float(np.min(dist))
        near = points[dist <= reach]
        if len(near) == 0:
            return np.full(s, np.inf), d_now
        traj = np.stack([ro.x.ravel(), ro.y.ravel()], axis=1)
        d, _ = cKDTree(near).query(traj, distance_upper_bound=upper)
        return d.reshape(ro.x.shape).min(axis=1), d_now

    def person_margins(
        self, ppos: np.ndarray, points: np.ndarray, mapped: np.ndarray | None
    ) -> np.ndarray:
        """(J,) the margin kept from each person (robot frame): ``person_margin``, shrunk
        with the room beside them across the robot's heading (both sides' points and cells;
        the robot keeps its obstacle and map margins on the side it passes)."""
        p = self.params
        if len(ppos) == 0 or p.person_margin_min >= p.person_margin:
            return np.full(len(ppos), p.person_margin)
        obstacles = points if mapped is None or not len(mapped) else np.vstack([points, mapped])
        side = p.obstacle_margin + p.buffer + (p.map_margin if mapped is not None else 0.0)
        pp = PassParams(
            self.robot.radius, p.person_radius, p.person_margin, p.person_margin_min, side
        )
        heading = np.array([1.0, 0.0])
        return np.array([person_gap(obstacles, q, heading, pp) for q in ppos])

    def _people(
        self,
        ro: Rollouts,
        ppos: np.ndarray,
        pvel: np.ndarray,
        margins: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p, r = self.params, self.robot
        s = ro.x.shape[0]
        if len(ppos) == 0:
            return np.ones(s, dtype=bool), np.ones(s), np.full(s, np.inf)
        margin = p.person_margin if margins is None else np.asarray(margins, dtype=float)
        need = r.radius + p.person_radius + margin + p.buffer
        tp = np.minimum(ro.t, p.person_horizon_s)
        pred = ppos[None, :, :] + tp[:, None, None] * pvel[None, :, :]  # (K, J, 2)
        dx = ro.x[:, :, None] - pred[None, :, :, 0]
        dy = ro.y[:, :, None] - pred[None, :, :, 1]
        d = np.sqrt(dx * dx + dy * dy).min(axis=1)  # (S, J)
        d_now = np.hypot(ppos[:, 0], ppos[:, 1])
        d = np.minimum(d, d_now[None, :])
        thr = np.minimum(need, d_now) - _SLACK
        ok = (d >= thr[None, :]).all(axis=1)
        gap = (d - need).min(axis=1)
        # inside the margin (when nothing keeps it) a bigger gap still scores better, steeply
        score = np.where(gap >= 0.0, np.minimum(gap, p.person_clearance_cap), 4.0 * gap)
        return ok, score / p.person_clearance_cap, gap

    # -- simple manoeuvres --------------------------------------------------------------
    def _step_towards(self, v0: float, w0: float, vt: float, wt: float) -> tuple[float, float]:
        """One control step from (v0, w0) towards (vt, wt) at the acceleration limits."""
        r = self.robot
        dv, dw = r.acc_max * r.dt, r.omega_acc_max * r.dt
        v = v0 + float(np.clip(vt - v0, -dv, dv))
        w = w0 + float(np.clip(wt - w0, -dw, dw))
        return (
            float(np.clip(v, -r.v_max, r.v_max)),
            float(np.clip(w, -r.omega_max, r.omega_max)),
        )

    def _rotate(self, v0: float, w0: float, bearing: float) -> tuple[float, float]:
        """Brake and turn towards ``bearing``, slowing so as not to overshoot."""
        r = self.robot
        w_des = math.copysign(
            min(r.omega_max, math.sqrt(2.0 * r.omega_acc_max * abs(bearing)) * 0.8), bearing
        )
        return self._step_towards(v0, w0, 0.0, w_des)


@hookimpl
def ace_local_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="dynamic_window",
            stage="local",
            factory=DynamicWindow,
            params=DynamicWindowParams,
            summary="dynamic window: sampled (v, ω) roll-outs scored on path, scan and tracks",
        )
    ]
