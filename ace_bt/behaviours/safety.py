"""The mission's safety guard (SPEC "The mission tree"): ``safety_guard``.

What it is: :class:`SafetyGuard`, a behaviour meant to be the first child of a priority
selector (``memory: false``). Each tick it sweeps the robot's footprint — the robot disc
(radius 0.4 m, :class:`ace_bt.robot.RobotSpec`) along its current arc (v, ω from odometry,
``/velocity``) over its stopping distance v²/(2a) + 0.1 m, a = 0.5 m/s² — and returns

- RUNNING, with ``/stop`` True, while a tracked person (``/tracks``, predicted at constant
  velocity while the robot brakes) or an occupied cell of the fused grid g^f (``/grid``,
  p ≥ P_OCC) lies in that footprint: the selector then pre-empts whatever branch was running
  (py_trees stops it: its status becomes INVALID and its ``terminate`` is called);
- FAILURE, with ``/stop`` False, otherwise, so the selector moves on to the next branch
  (a hold that has begun lasts until the robot stands, ``standstill_speed``).

The person whose track id is on ``/mission/engaged_track`` — the one being approached,
addressed or leading, which the mission behaviours set — is excepted, together with the grid
cells their body occupies or occupied in the last ``engaged_trail_s`` (the laser-built grid
lags behind a person who walks on): talking needs the robot within 1.0 m edge to edge, closer
than its stopping distance from walking speed.

A hold lasts at most ``hold_s`` (8 s) per encounter: then the guard writes ``/mission/error``
= ``stuck`` (SPEC "Error codes": the robot cannot make progress; not ``dead_end``, which
would delete a route connection for what may be a person standing still), stops pre-empting
and lets the rest of the tree run, so a recovery keyed on ``stuck`` takes over. It re-arms
once the footprint has been clear for ``rearm_s``; until then it does not hold the robot, so
the recovery must take it away from what blocked it (backing off or turning away does: the
footprint lies only in the direction of motion). An encounter ends only after that clear
time too, so a robot that creeps towards an obstacle (stop, clear, start, stop, ...) is held
for 8 s in all, not 8 s after every stop.

The footprint, exactly (:func:`in_footprint`). The robot brakes at ``decel`` from now, so at
time τ ∈ [0, T], T = |v|/a, it has covered d(τ) = |v|τ − aτ²/2 of its arc (straight when
v = 0). Between two prediction samples τ_k < τ_k+1 it occupies its disc swept from d(τ_k) to
d(τ_k+1) + ``margin``; a point (a person's predicted centre at τ_k, a cell centre) is in the
way when it lies within the clearance (robot radius, plus the person's radius for a person)
of that stretch of arc — except in the robot's rear half-disc at τ_k: what lies behind the
robot's axle it drives away from (a person walking up behind it, its own mapping
artefacts), and counting it would hold the robot with the obstacle at its back; a walker
predicted to reach that rear half is not followed further (it would walk round). For a point
that stands still the union over τ is the disc swept over the stopping distance
v²/(2a) + margin, minus the current rear half-disc: the SPEC rule as geometry. Reversing
(v < 0) sweeps backwards. Cells count by their centre.

What it is not: obstacle avoidance or planning (the runner's navigator steers around what
the map shows; this guard only holds the robot when that has not kept the way clear), and
not the course tree's :class:`ace_bt.behaviours.navigation.PersonGuard` (always RUNNING, in a
parallel, people only), which trees/course.yaml keeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import py_trees
from py_trees.common import Status

from ace_bt.errors import ErrorCode
from ace_bt.geometry import Pose2D
from ace_bt.grid import P_OCC
from ace_bt.messages import FusedGrid
from ace_bt.robot import RobotSpec
from ace_bt.tree.behaviour import AceBehaviour, PortInformation

_ROBOT = RobotSpec()
_CODES = tuple(c.value for c in ErrorCode)
_STRAIGHT = 1e-6
"""|κ| below this (1/m) is a straight line (a 1000 km turning radius)."""
_STANDING = 1e-3
"""|v| below this (m/s) counts as standing: the footprint lies along the heading."""


@dataclass(frozen=True)
class SafetyGuardParams:
    """Parameters of :class:`SafetyGuard` (defaults: SPEC's numbers)."""

    decel: float = _ROBOT.acc_max
    """a in the stopping distance v²/(2a): the robot's acceleration limit, 0.5 m/s²."""
    margin: float = 0.1
    """Added to the stopping distance (SPEC "v²/2a + 0.1 m"), m."""
    hold_s: float = 8.0
    """Hold the robot at most this long per encounter (SPEC "holding at most 8 s"), s."""
    rearm_s: float = 0.5
    """The footprint must stay clear this long to end an encounter or re-arm after one, s."""
    standstill_speed: float = 0.05
    """A hold, once begun, lasts until the robot is this slow, m/s (the footprint shrinks as
    the robot slows: without this it would clear before the robot stands whenever the
    robot brakes harder than ``decel``, and the tree would restart its branch mid-stop)."""
    robot_radius: float = _ROBOT.radius
    """The robot disc (RobotSpec: 0.4 m)."""
    person_radius: float = 0.25
    """A person's radius (SPEC: pedestrians are 0.25 m discs), m."""
    p_occ: float = P_OCC
    """A cell of g^f with p ≥ p_occ is not traversable (ALGORITHMS §3: 0.65)."""
    track_fresh_s: float = 2.0
    """Tracks unseen for longer are ignored: their coasted position is a guess by then (the
    laser-built grid still shows a person who stands), s."""
    engaged_keepout: float = 0.5
    """Grid cells within this of the engaged person's centre are that person's body, m."""
    engaged_trail_s: float = 10.0
    """... and within it of where the engaged person's track was in this last while, s: the
    laser-built grid keeps a person's cells occupied after they walked on (a leader setting
    off from beside the robot leaves them in its way)."""
    step_s: float = 0.05
    """Time step of the prediction while braking (one control period), s."""
    error_code: str = ErrorCode.STUCK.value
    """What ``/mission/error`` says when a hold times out (an ErrorCode value)."""

    def __post_init__(self) -> None:
        for name in ("decel", "step_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be positive")
        for name in (
            "margin",
            "hold_s",
            "rearm_s",
            "standstill_speed",
            "robot_radius",
            "person_radius",
            "track_fresh_s",
            "engaged_keepout",
            "engaged_trail_s",
        ):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name} must not be negative")
        if not 0.0 < self.p_occ <= 1.0:
            raise ValueError("p_occ must lie in (0, 1]")
        if self.error_code not in _CODES:
            raise ValueError(f"unknown error code {self.error_code!r} (one of {', '.join(_CODES)})")


# =============================================================== the footprint ==


@dataclass(frozen=True)
class Sweep:
    """The robot's braking motion along its current arc, sampled in time.

    Sample k is the stretch the robot sweeps from ``times[k]`` to the next sample: it starts
    at ``poses[k]`` (x, y, heading of motion), ``start[k]`` along the arc, and reaches
    ``reach[k]`` along it (the next sample's arc length, plus the margin). ``kappa`` is the
    arc's curvature in the direction of motion (1/m, positive turning left).
    """

    times: np.ndarray
    poses: np.ndarray
    start: np.ndarray
    reach: np.ndarray
    kappa: float

    @property
    def stopping_distance(self) -> float:
        """The arc length the footprint covers: v²/(2a) + margin."""
        return float(self.reach[-1])


def braking_sweep(
    pose: Pose2D, v: float, omega: float, decel: float, margin: float, step_s: float
) -> Sweep:
    """The robot's sweep while it brakes at ``decel`` from (v, ω) along its current arc."""
    speed = abs(v)
    heading = pose.theta + (math.pi if v < 0.0 else 0.0)
    kappa = omega / speed if speed > _STANDING else 0.0
    stop_t = speed / decel
    if stop_t <= 0.0:
        times = np.zeros(1)
        start = end = np.zeros(1)
    else:
        n = max(1, math.ceil(stop_t / step_s - 1e-9))
        grid = np.minimum(np.arange(n + 1) * step_s, stop_t)
        covered = speed * grid - 0.5 * decel * grid**2
        times, start, end = grid[:-1], covered[:-1], covered[1:]
    x, y, th = _along_arc(pose.x, pose.y, heading, kappa, start)
    return Sweep(times, np.stack([x, y, th], axis=1), start, end + margin, kappa)


def _along_arc(
    x0: float, y0: float, th0: float, kappa: float, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses at arc lengths ``s`` along the arc of curvature ``kappa`` from (x0, y0, th0)."""
    if abs(kappa) < _STRAIGHT:
        return x0 + s * math.cos(th0), y0 + s * math.sin(th0), np.full_like(s, th0)
    th = th0 + kappa * s
    x = x0 + (np.sin(th) - math.sin(th0)) / kappa
    y = y0 - (np.cos(th) - math.cos(th0)) / kappa
    return x, y, th


def arc_distance(
    points: np.ndarray, pose: np.ndarray, kappa: float, length: np.ndarray
) -> np.ndarray:
    """Distance from each point to the arc of curvature ``kappa`` leaving ``pose``.

    Args:
        points: (..., 2) metric points.
        pose: (..., 3) arc starts (x, y, heading), broadcast against ``points``.
        kappa: the curvature (1/m, positive turning left).
        length: (...) arc lengths (≥ 0), broadcast likewise.

    Returns:
        (...) distances (m).
    """
    dx = points[..., 0] - pose[..., 0]
    dy = points[..., 1] - pose[..., 1]
    c, s = np.cos(pose[..., 2]), np.sin(pose[..., 2])
    fwd, left = c * dx + s * dy, -s * dx + c * dy
    if abs(kappa) < _STRAIGHT:
        return np.hypot(fwd - np.clip(fwd, 0.0, length), left)
    rho = 1.0 / abs(kappa)
    side = math.copysign(1.0, kappa)  # the centre's side of the heading (left = +1)
    # In the arc's own frame the centre is at (0, side·rho) and the start at its angle
    # -side·pi/2; the angle travelled round the centre to the point's bearing:
    cx, cy = fwd, left - side * rho
    travelled = np.mod(np.arctan2(cx, -side * cy), 2.0 * math.pi)
    span = np.minimum(length / rho, 2.0 * math.pi)
    on_arc = travelled <= span
    end_fwd, end_left = rho * np.sin(span), side * rho * (1.0 - np.cos(span))
    to_ends = np.minimum(np.hypot(fwd, left), np.hypot(fwd - end_fwd, left - end_left))
    return np.where(on_arc, np.abs(np.hypot(cx, cy) - rho), to_ends)


def in_footprint(
    sweep: Sweep, points: np.ndarray, clearance: float, velocities: np.ndarray | None = None
) -> np.ndarray:
    """Which points lie in the swept footprint (see the module docstring).

    Args:
        sweep: the robot's braking sweep.
        points: (N, 2) positions now, map frame.
        clearance: how close to the arc counts (the robot radius, plus a person's radius).
        velocities: (N, 2) constant velocities to predict the points with (None: static).

    Returns:
        (N,) booleans.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if points.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    if velocities is None and len(sweep.times) > 1:
        # a static point must lie near the whole arc (the union of the stretches): one
        # distance per point first, the per-stretch test only for the few that do
        whole = np.asarray(sweep.reach[-1] - sweep.start[0])
        out = arc_distance(points, sweep.poses[0], sweep.kappa, whole) <= clearance + 1e-9
        if out.any():
            out[out] = _per_stretch(sweep, points[out], clearance, None)
        return out
    return _per_stretch(sweep, points, clearance, velocities)


def _per_stretch(
    sweep: Sweep, points: np.ndarray, clearance: float, velocities: np.ndarray | None
) -> np.ndarray:
    """:func:`in_footprint`, stretch by stretch."""
    pred = np.broadcast_to(points[None, :, :], (len(sweep.times), *points.shape))
    if velocities is not None:
        vel = np.asarray(velocities, dtype=float).reshape(-1, 2)
        pred = pred + sweep.times[:, None, None] * vel[None, :, :]
    poses = sweep.poses[:, None, :]
    length = (sweep.reach - sweep.start)[:, None]
    near = arc_distance(pred, poses, sweep.kappa, length) <= clearance
    dx, dy = pred[..., 0] - poses[..., 0], pred[..., 1] - poses[..., 1]
    behind = np.cos(poses[..., 2]) * dx + np.sin(poses[..., 2]) * dy < 0.0
    rear_half = behind & (np.hypot(dx, dy) <= clearance)
    # once a point reaches the rear half (a walker catching up) the prediction of it is void:
    # it would have to walk round the robot, which is its business
    reached_from_behind = np.logical_or.accumulate(rear_half, axis=0)
    return np.any(near & ~reached_from_behind, axis=0)


# ================================================================ the behaviour ==


class SafetyGuard(AceBehaviour):
    """Safety guard: RUNNING (and ``/stop``) while a person or an occupied cell lies in the
    robot's swept footprint over its stopping distance; FAILURE otherwise. First child of a
    priority selector (``memory: false``), it pre-empts every branch after it."""

    NAME = "safety_guard"
    Params = SafetyGuardParams
    INPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "pose": PortInformation(Pose2D, description="pose estimate, map frame"),
        "velocity": PortInformation(
            tuple, required=False, description="measured (v, ω) from odometry"
        ),
        "tracks": PortInformation(tuple, required=False, description="tracked people"),
        "grid": PortInformation(FusedGrid, required=False, description="fused grid g^f"),
        "time": PortInformation(float, description="simulated time"),
        "engaged_track": PortInformation(
            object, required=False, description="track id of the person engaged with (excepted)"
        ),
    }
    OUTPUT_PORTS: ClassVar[dict[str, PortInformation]] = {
        "stop": PortInformation(bool, description="hold the robot still"),
        "error": PortInformation(str, description="the error code when a hold times out"),
    }
    DEFAULT_KEYS: ClassVar[dict[str, str]] = {
        "pose": "/pose",
        "velocity": "/velocity",
        "tracks": "/tracks",
        "grid": "/grid",
        "time": "/time",
        "engaged_track": "/mission/engaged_track",
        "stop": "/stop",
        "error": "/mission/error",
    }

    def __init__(self, *args: object, **kwargs: object) -> None:
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self._forget()

    def setup(self, **kwargs: object) -> None:
        """A new episode (the runner sets the tree up again): no encounter yet."""
        super().setup(**kwargs)
        self._forget()

    def _forget(self) -> None:
        # The encounter outlives the behaviour's own status: a FAILURE tick (clear for a
        # moment) must not restart the 8 s, so this state is not reset in initialise().
        self._encounter_t: float | None = None
        self._clear_t: float | None = None
        self._released = False
        self._stopped: bool | None = None
        self._trail: list[tuple[float, float, float]] = []  # the engaged track's (t, x, y)
        self._trail_id: object = None

    def update(self) -> Status:
        """Judge the footprint, then hold (RUNNING), release or let the tree run (FAILURE)."""
        try:
            pose = self.get_input("pose")
            now = float(self.get_input("time"))
        except py_trees.ports.NoDataAvailable:
            self.feedback_message = "no pose yet"
            self._set_stop(False)
            return Status.FAILURE
        velocity = self._velocity()
        blocker = self.blocker(pose, velocity, now)
        if blocker is not None:
            self._clear_t = None
        elif self._clear_t is None:
            self._clear_t = now
        clear_long = self._clear_t is not None and now - self._clear_t >= self.params.rearm_s - 1e-9
        if self._released:
            if clear_long:  # re-armed: the next blocker is a new encounter
                self._encounter_t, self._released = None, False
            self.feedback_message = f"released (stuck): {blocker or 'waiting for a clear way'}"
            return Status.FAILURE
        stopping = bool(self._stopped) and abs(velocity[0]) > self.params.standstill_speed
        if blocker is None and not stopping:
            if clear_long:
                self._encounter_t = None
            self.feedback_message = "clear"
            self._set_stop(False)
            return Status.FAILURE
        if self._encounter_t is None:
            self._encounter_t = now
        if now - self._encounter_t >= self.params.hold_s - 1e-9:
            self._released = True
            self._set_output("error", self.params.error_code)
            self._set_stop(False)
            self.feedback_message = f"held {self.params.hold_s:g} s, releasing: {blocker}"
            return Status.FAILURE
        self._set_stop(True)
        self.feedback_message = f"holding: {blocker}" if blocker else "stopping"
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        """Interrupted from above: let the robot go and forget the encounter."""
        if new_status is Status.INVALID:
            if self._stopped:
                self._set_stop(False)
            self._encounter_t = self._clear_t = None
            self._released = False

    def blocker(self, pose: Pose2D, velocity: tuple[float, float], now: float) -> str | None:
        """What lies in the footprint of the robot at ``pose`` moving at ``velocity`` (v, ω)
        at time ``now`` (a short description), or None when it is clear."""
        p = self.params
        v, omega = velocity
        if abs(v) < p.standstill_speed:
            # standing, or turning on the spot: odometry's few mm/s either way must not flip
            # the footprint behind the robot
            v, omega = 0.0, 0.0
        sweep = braking_sweep(pose, v, omega, p.decel, p.margin, p.step_s)
        engaged = self.read("engaged_track")
        tracks = [
            tr
            for tr in self.read("tracks", ()) or ()
            if now - tr.last_seen <= p.track_fresh_s and tr.id != engaged
        ]
        if tracks:
            xy = np.array([(tr.x, tr.y) for tr in tracks])
            uv = np.array([(tr.vx, tr.vy) for tr in tracks])
            hit = in_footprint(sweep, xy, p.robot_radius + p.person_radius, uv)
            if hit.any():
                tr = tracks[int(np.argmax(hit))]
                return f"person {tr.id} within {sweep.stopping_distance:.2f} m of the path"
        cells = self._occupied_cells(pose, sweep, self._engaged_trail(engaged, now))
        if cells.shape[0]:
            hit = in_footprint(sweep, cells, p.robot_radius)
            if hit.any():
                x, y = cells[int(np.argmax(hit))]
                return f"occupied cell at ({x:.1f}, {y:.1f})"
        return None

    # -- inputs ------------------------------------------------------------------------
    def _velocity(self) -> tuple[float, float]:
        vel = self.read("velocity")
        if vel is None:
            return 0.0, 0.0
        return float(vel[0]), float(vel[1])

    def _engaged_trail(self, engaged: object, now: float) -> np.ndarray:
        """(K, 2) where the engaged person's track was over the last ``engaged_trail_s``
        (empty with nobody engaged)."""
        if engaged != self._trail_id:
            self._trail, self._trail_id = [], engaged
        if engaged is None:
            return np.zeros((0, 2))
        tr = next((tr for tr in self.read("tracks", ()) or () if tr.id == engaged), None)
        if tr is not None and (not self._trail or self._trail[-1][1:] != (tr.x, tr.y)):
            self._trail.append((now, tr.x, tr.y))
        keep = now - self.params.engaged_trail_s
        self._trail = [p for p in self._trail if p[0] >= keep] or self._trail[-1:]
        return np.array([(x, y) for _, x, y in self._trail]).reshape(-1, 2)

    def _occupied_cells(self, pose: Pose2D, sweep: Sweep, engaged: np.ndarray) -> np.ndarray:
        """Centres (N, 2) of occupied cells near enough to be in the footprint, less those
        within ``engaged_keepout`` of the engaged person's trail ``engaged``."""
        fused = self.read("grid")
        if fused is None:
            return np.zeros((0, 2))
        grid = fused.grid
        reach = sweep.stopping_distance + self.params.robot_radius + grid.resolution
        lo = grid.world_to_cell(np.array([[pose.x - reach, pose.y - reach]]))[0]
        hi = grid.world_to_cell(np.array([[pose.x + reach, pose.y + reach]]))[0]
        rows, cols = grid.shape
        r0, r1 = max(0, int(lo[0])), min(rows, int(hi[0]) + 1)
        c0, c1 = max(0, int(lo[1])), min(cols, int(hi[1]) + 1)
        if r0 >= r1 or c0 >= c1:
            return np.zeros((0, 2))
        rr, cc = np.nonzero(grid.prob[r0:r1, c0:c1] >= self.params.p_occ)
        centres = grid.cell_to_world(np.stack([rr + r0, cc + c0], axis=1))
        if engaged.shape[0] and centres.shape[0]:
            d = np.hypot(
                centres[:, None, 0] - engaged[None, :, 0], centres[:, None, 1] - engaged[None, :, 1]
            )
            centres = centres[d.min(axis=1) > self.params.engaged_keepout]
        return centres

    def _set_stop(self, stop: bool) -> None:
        if stop != self._stopped:
            self._set_output("stop", stop)
            self._stopped = stop


BEHAVIOURS: list[type] = [SafetyGuard]
"""Collected by :mod:`ace_bt.behaviours`."""
