"""The simulator: one episode's world, stepped at the control rate, returning sensor frames.

What it is: :class:`Simulator`, gluing the ground, the pymunk physics, the sensors, the crowd
and the HRI channel; every random draw comes from generators spawned from the episode seed
(one per sensor and per subsystem, in a fixed order). ``step(cmd)`` applies SPEC's limits,
advances ``dt``, and returns the :class:`~ace_bt.messages.SensorFrame` of that step. It also
offers the truth the runner needs for metrics (clearance, collisions, truth raster) and an
:class:`~ace_bt.stages.Oracle` for ``ground_truth`` plugins, all in the map frame (the robot's
true start pose); those methods are marked :func:`ace_bt.sim.wall.truth`, so while the wall is
enforced they raise unless called from the simulator, the runner's metrics or the oracle.
What it is not: the episode loop (the runner owns time and the stages).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ace_bt.geometry import Pose2D, wrap_angle
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import SensorFrame, Utterance, VelocityCommand
from ace_bt.robot import RobotSpec
from ace_bt.sim.detectors import Vision, VisionParams
from ace_bt.sim.geom import contains, segment_distance
from ace_bt.sim.ground import ground_of
from ace_bt.sim.hri import Hri, HriParams
from ace_bt.sim.lasers import LaserScene, Lms200, Lms200Params, Lms400, Lms400Params
from ace_bt.sim.odometry import OdometryParams, OdometrySensor
from ace_bt.sim.pedestrians import Crowd, CrowdParams, Pedestrian
from ace_bt.sim.physics import Physics
from ace_bt.sim.spec import WorldSpec
from ace_bt.sim.streets import Crossing, StreetGraph, find_crossings
from ace_bt.sim.wall import inside, truth

_ROBOT = RobotSpec()
STREAMS = ("odometry", "lms200", "lms400", "vision", "hri", "crowd", "aside")
"""One generator each, spawned from the episode seed in this order (a stream added at the end
leaves the earlier ones' draws as they were)."""


@dataclass(frozen=True)
class SimParams:
    """Sensor rates and models (SPEC defaults)."""

    lms200_every: int = 2  # steps: 10 Hz at 20 Hz control
    lms400_every: int = 1
    vision_every: int = 2
    odometry: OdometryParams = field(default_factory=OdometryParams)
    lms200: Lms200Params = field(default_factory=Lms200Params)
    lms400: Lms400Params = field(default_factory=Lms400Params)
    vision: VisionParams = field(default_factory=VisionParams)
    hri: HriParams = field(default_factory=HriParams)
    crowd: CrowdParams = field(default_factory=CrowdParams)
    head_pan_max: float = math.pi / 2


class Simulator:
    """One episode's world (see the module docstring).

    Args:
        spec: the world.
        seed: the episode seed; every random draw derives from it.
        shaking: shake the LMS400 (SPEC: pitch 1°·sin(2π·1 Hz·t) + σ 0.05° per scan).
        robot: the robot's limits.
        params: sensor rates and models.
    """

    @inside
    def __init__(
        self,
        spec: WorldSpec,
        seed: int,
        *,
        shaking: bool = False,
        robot: RobotSpec = _ROBOT,
        params: SimParams | None = None,
    ) -> None:
        params = params or SimParams()
        self.spec = spec
        self.robot = robot
        self.params = params
        self.dt = robot.dt
        self.time = 0.0
        self.steps = 0
        rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(len(STREAMS))]
        self._rng = dict(zip(STREAMS, rngs, strict=True))
        self.ground = ground_of(spec)
        self.physics = Physics(self.ground, spec.obstacles, spec.robot_start, robot, spec.bounds)
        self.scene = LaserScene(self.ground, spec.obstacles)
        self.odometry = OdometrySensor(params.odometry, self._rng["odometry"])
        self.lms200 = Lms200(params.lms200, self.scene, self._rng["lms200"])
        self.lms400 = Lms400(params.lms400, self.scene, self._rng["lms400"], shaking)
        goal_xy = spec.places[spec.goal_name]
        self.vision = Vision(
            params.vision,
            self.ground,
            self.scene,
            spec.intersections,
            (spec.goal_name, goal_xy),
            self._rng["vision"],
        )
        peds = [Pedestrian(p, self.physics.add_pedestrian(p.id, *p.at)) for p in spec.pedestrians]
        self.crowd = Crowd(peds, params.crowd, robot.radius, self._walkable)
        # who steps aside for "excuse me": one draw per person, whatever the world forces
        draws = self._rng["aside"].random(len(peds))
        for ped, u in zip(peds, draws, strict=True):
            p_aside = ped.spec.steps_aside
            ped.steps_aside = bool(u < (params.crowd.step_aside_p if p_aside is None else p_aside))
        self.graph = StreetGraph(spec.intersections, spec.streets)
        self.crossings_geom = find_crossings(spec.areas)
        self.hri = Hri(
            params.hri,
            self.crowd,
            self.graph,
            goal_xy,
            self.crossings_geom,
            robot.radius,
            self._rng["hri"],
            dict(spec.places),
            self._standable,
        )
        self.start = Pose2D(*spec.robot_start)
        self._collisions: list[dict] = []
        self._events: list[dict] = []
        self._v = 0.0
        self._w = 0.0
        self._speed = (0.0, 0.0)
        self._head_pan = 0.0
        self._crossings = 0
        self._crossings_led = 0
        self._last_sidewalk = self._sidewalk_here()
        self._in_street = False
        self._unled_s = 0.0  # on the carriageway without a leader ahead, whole episode
        self._unled_here = 0.0  # ... since the robot last left a sidewalk
        self._was_unled = False
        self._oracle = None

    # -- stepping -------------------------------------------------------------------
    @inside
    def step(self, cmd: VelocityCommand) -> SensorFrame:
        """Apply ``cmd`` within the robot's limits, advance one control period, and return
        what the sensors delivered in it."""
        r = self.robot
        v_cmd = float(np.clip(cmd.v, -r.v_max, r.v_max))
        w_cmd = float(np.clip(cmd.omega, -r.omega_max, r.omega_max))
        self._v += float(np.clip(v_cmd - self._v, -r.acc_max * self.dt, r.acc_max * self.dt))
        self._w += float(
            np.clip(w_cmd - self._w, -r.omega_acc_max * self.dt, r.omega_acc_max * self.dt)
        )
        self._head_pan = float(
            np.clip(cmd.head_pan, -self.params.head_pan_max, self.params.head_pan_max)
        )
        x0, y0, th0 = self.physics.pose
        self.crowd.step(self.time, self.dt, np.array([x0, y0]))
        self.physics.drive(self._v, self._w)
        hits = self.physics.step(self.dt)
        self.steps += 1
        self.time = self.steps * self.dt
        t = self.time
        for h in hits:
            self._collisions.append({"t": t, "with": h.label, **h.event_fields()})
            self._events.append({"t": t, "event": "collision", "with": h.label, **h.event_fields()})
        pose = self.physics.pose
        c, s = math.cos(th0), math.sin(th0)
        dxw, dyw = pose[0] - x0, pose[1] - y0
        dth = float(wrap_angle(pose[2] - th0))
        dx, dy = c * dxw + s * dyw, -s * dxw + c * dyw
        self._speed = (math.hypot(dx, dy) / self.dt, dth / self.dt)
        odom = self.odometry.measure(t, dx, dy, dth, self.dt)
        self.crowd.refresh()
        peds = self.crowd.states()
        gz, top = self.ground.point(pose[0], pose[1])
        p = self.params
        scan = self.lms200.scan(t, pose, gz, peds) if self.steps % p.lms200_every == 0 else None
        cloud = self.lms400.scan(t, pose, gz, peds) if self.steps % p.lms400_every == 0 else None
        inter = persons = place = None
        if self.steps % p.vision_every == 0:
            inter = self.vision.intersection(t, pose, self._head_pan)
            persons = self.vision.persons(t, pose, self._head_pan, peds, gz)
            place = self.vision.place(t, pose)
        replies = self.hri.deliver(t, pose, np.array(pose[:2]))
        self._track_crossings(t, top)
        return SensorFrame(t, odom, scan, cloud, inter, persons, place, replies)

    @inside
    def say(self, utterance: Utterance) -> None:
        """The robot speaks over the HRI channel (SPEC: heard only when the robot has stopped
        within 1.0 m, edge to edge, of a pedestrian and faces them); replies arrive in a later
        frame's ``replies``."""
        self.hri.say(self.time, utterance, self.physics.pose, self._speed)

    # -- bookkeeping ------------------------------------------------------------------
    def _walkable(self, pts: np.ndarray) -> np.ndarray:
        """Where a pedestrian may walk: off the carriageway, 0.35 m clear of what blocks."""
        ok = ~self.ground.is_carriageway(pts)
        for k in np.nonzero(ok)[0]:
            ok[k] = _nearest_block(self, float(pts[k, 0]), float(pts[k, 1])) > 0.35
        return ok

    def _standable(self, pts: np.ndarray) -> np.ndarray:
        """Where a person may step aside to: on a sidewalk (the top area), 0.35 m clear of
        what blocks (a person's 0.25 m and 0.1 m)."""
        _, top = self.ground.compose(pts)
        kinds = np.array([a.kind == "sidewalk" for a in self.ground.areas] + [False])
        ok = kinds[top]
        for k in np.nonzero(ok)[0]:
            ok[k] = _nearest_block(self, float(pts[k, 0]), float(pts[k, 1])) > 0.35
        return ok

    def _sidewalk_here(self) -> int | None:
        _, i = self.ground.point(*self.physics.pose[:2])
        return i if i >= 0 and self.ground.areas[i].kind == "sidewalk" else None

    def _track_crossings(self, t: float, i: int) -> None:
        """SPEC "The mission tree": every step on the carriageway (street or crosswalk under
        the robot's centre; ramps are not) is led only while a person leading the robot over
        the crossing it is on stands within :data:`~ace_bt.sim.hri.LED_GAP_M` ahead of it;
        other steps add to ``carriageway_unled_s``. A crossing (from one sidewalk to another
        over the carriageway) is led when none of its steps was unled."""
        kind = self.ground.areas[i].kind if i >= 0 else "street"
        if kind in ("street", "crosswalk"):
            if not self._in_street:
                self._in_street = True
                self._unled_here = 0.0
            xy = np.array(self.physics.pose[:2])
            crossing = _crossing_at(self.crossings_geom, xy)
            led = crossing is not None and self.hri.leader_ahead(xy, crossing) is not None
            if not led:
                self._unled_s += self.dt
                self._unled_here += self.dt
                if not self._was_unled:
                    self._events.append({"t": t, "event": "carriageway_unled"})
            self._was_unled = not led
            return
        self._was_unled = False
        if kind == "sidewalk":
            if self._in_street and self._last_sidewalk is not None and i != self._last_sidewalk:
                led = self._unled_here == 0.0
                self._crossings += 1
                self._crossings_led += int(led)
                self._events.append(
                    {
                        "t": t,
                        "event": "crossing_completed",
                        "led": led,
                        "unled_s": round(self._unled_here, 3),
                    }
                )
            self._in_street = False
            self._last_sidewalk = i

    @property
    @truth
    def collisions(self) -> list[dict]:
        """Every collision so far: ``{"t": time, "with": what, "x", "y", "heading": the robot's
        true pose then, "contact": [x, y] on what was hit when pymunk gives it}`` (the list
        itself; world frame)."""
        return self._collisions

    @truth
    def drain_events(self) -> list[dict]:
        """World-side events since the last call (pedestrians heard/replied/walked away,
        crossings, collisions), stamped with simulated time."""
        out = self._events + self.crowd.events + self.hri.events
        self._events, self.crowd.events, self.hri.events = [], [], []
        out.sort(key=lambda e: e["t"])
        return out

    @truth
    def stats(self) -> dict:
        """Episode counters for summary.json."""
        return {
            "interactions": self.hri.interactions,
            "wrong_answers": self.hri.wrong_answers,
            "crossings": self._crossings,
            "crossings_led": self._crossings_led,
            "carriageway_unled_s": self._unled_s,
        }

    # -- truth (metrics and the oracle; guarded by the wall) ----------------------------
    @truth
    def true_pose_world(self) -> Pose2D:
        """The robot's true pose, world frame."""
        return Pose2D(*self.physics.pose)

    @truth
    def true_pose_map(self) -> Pose2D:
        """The robot's true pose in the map frame (= its true start pose)."""
        return self.true_pose_world().relative_to(self.start)

    @inside
    def course_in_map_frame(self) -> list[tuple[float, float]]:
        """The world's course (maybe empty), transformed into the map frame. Not guarded:
        it is course mode's instruction to the robot (``/course``), not a measurement."""
        course = self.spec.course
        if not course:
            return []
        pts = self.start.inverse_transform_points(np.array(course, dtype=float))
        return [(float(x), float(y)) for x, y in pts]

    @truth
    def goal_point_world(self, course: bool) -> tuple[float, float] | None:
        """Where the episode's goal is, world frame (SPEC "Outcome"): the course's last
        waypoint for a course run; for the mission, the goal place's approach point — the
        world's ``approach`` when it gives one, else the place itself when it lies on a
        sidewalk, else the nearest open sidewalk point to it (within 20 m). None when there
        is no such point (a course run on a world without a course)."""
        if course:
            return tuple(map(float, self.spec.course[-1])) if self.spec.course else None
        name = self.spec.goal_name
        given = self.spec.place_approaches.get(name)
        if given is not None:
            return (float(given[0]), float(given[1]))
        return _nearest_sidewalk_point(self, self.spec.places[name])

    @truth
    def goal_distance(self, course: bool) -> float | None:
        """True distance (m) from the robot's centre to :meth:`goal_point_world`."""
        goal = self.goal_point_world(course)
        if goal is None:
            return None
        x, y, _ = self.physics.pose
        return math.hypot(goal[0] - x, goal[1] - y)

    @truth
    def clearance(self) -> float:
        """Edge-to-edge distance from the robot to the nearest blocking prism or curb."""
        x, y, _ = self.physics.pose
        return max(0.0, _nearest_block(self, x, y) - self.robot.radius)

    @truth
    def person_distance(self) -> float:
        """Edge-to-edge distance from the robot to the nearest pedestrian (inf if none)."""
        peds = self.crowd.states()
        if peds.shape[0] == 0:
            return math.inf
        x, y, _ = self.physics.pose
        d = np.hypot(peds[:, 0] - x, peds[:, 1] - y).min()
        return max(0.0, float(d) - self.robot.radius - self.params.crowd.radius)

    @truth
    def truth_raster(self, resolution: float) -> OccupancyGrid:
        """Map-frame raster: blocking prisms and curbs 1, else 0; every cell observed."""
        from ace_bt.sim.oracle import truth_raster

        return truth_raster(self, resolution)

    @property
    @truth
    def oracle(self):
        """Ground truth for ``ground_truth`` plugins (ace_bt.stages.Oracle), map frame."""
        if self._oracle is None:
            from ace_bt.sim.oracle import SimOracle

            self._oracle = SimOracle(self)
        return self._oracle

    @truth
    def pedestrian_near(self, xy_map: tuple[float, float], within: float) -> str | None:
        """The id of the pedestrian whose centre lies nearest a map-frame point, within
        ``within`` (m), or None (the runner's metrics: whose body invalidated a path)."""
        if not self.crowd.peds:
            return None
        w = self.start.transform_points(np.array([xy_map], dtype=float))[0]
        peds = self.crowd.states()
        d = np.hypot(peds[:, 0] - w[0], peds[:, 1] - w[1])
        k = int(np.argmin(d))
        return self.crowd.peds[k].id if d[k] <= within else None

    @truth
    def pedestrian_poses_world(self) -> dict[str, tuple[float, float, float]]:
        """Every pedestrian's (x, y, heading), world frame (for drawing and tests)."""
        return {p.id: (float(p.xy[0]), float(p.xy[1]), p.heading) for p in self.crowd.peds}


CROSSING_HALF_WIDTH_M = 2.0
"""The robot is on a crossing within this of the line joining its ramps' low ends (a ramp is
2.4 m wide: the robot's body beside its edge still counts), between those ends (plus this)."""


def _crossing_at(crossings: list[Crossing], xy: np.ndarray) -> Crossing | None:
    """The crossing whose corridor (ramp foot to ramp foot) contains ``xy``, or None."""
    for c in crossings:
        a, b = np.array(c.a_low), np.array(c.b_low)
        u = b - a
        length = float(np.hypot(*u))
        if length < 1e-9:
            continue
        u /= length
        d = xy - a
        along = float(d @ u)
        lateral = abs(float(u[0] * d[1] - u[1] * d[0]))
        slack = CROSSING_HALF_WIDTH_M
        if -slack <= along <= length + slack and lateral <= CROSSING_HALF_WIDTH_M:
            return c
    return None


REUSE = 1.0  # m: clearance queries reuse their candidate edges within this distance


class _Blockers:
    """Every blocking edge (prism sides and curbs) and circle as arrays, for fast clearance."""

    def __init__(self, sim: Simulator) -> None:
        g = sim.ground
        a, b, cc, cr = [], [], [], []
        for ob in sim.spec.obstacles:
            if not g.blocks(ob):
                continue
            if ob.circle is not None:
                cc.append(ob.circle[:2])
                cr.append(ob.circle[2])
            else:
                a.extend(ob.polygon)
                b.extend(np.roll(ob.polygon, -1, axis=0))
        ca, cb = g.curb_arrays()
        self.a = np.concatenate([np.array(a).reshape(-1, 2), ca])
        self.b = np.concatenate([np.array(b).reshape(-1, 2), cb])
        self.mid = (self.a + self.b) / 2.0
        self.half = np.linalg.norm(self.b - self.a, axis=1) / 2.0
        self.cc = np.array(cc, dtype=float).reshape(-1, 2)
        self.cr = np.array(cr, dtype=float)
        self._centre: np.ndarray | None = None
        self._near = np.zeros(0, dtype=np.int64)

    def distance(self, x: float, y: float) -> float:
        """Centre distance from (x, y) to the nearest blocking edge or circle (inf if none)."""
        p = np.array([x, y])
        best = math.inf
        if self.cc.shape[0]:
            best = float(np.maximum(np.hypot(*(self.cc - p).T) - self.cr, 0.0).min())
        if self.a.shape[0]:
            if self._centre is None or np.hypot(*(p - self._centre)) > REUSE:
                self._refresh(p)
            idx = self._near
            best = min(best, float(segment_distance(p[None], self.a[idx], self.b[idx]).min()))
        return best

    def _refresh(self, c: np.ndarray) -> None:
        # edges that can be nearest anywhere within REUSE of c: within best(c) + 2 REUSE
        lower = np.linalg.norm(self.mid - c, axis=1) - self.half
        near = lower < float(lower.min()) + 2.0 * float(self.half.max()) + 1e-9
        best = float(segment_distance(c[None], self.a[near], self.b[near]).min())
        self._near = np.nonzero(lower <= best + 2.0 * REUSE)[0]
        self._centre = c


def _nearest_block(sim: Simulator, x: float, y: float) -> float:
    """Centre distance from (x, y) to the nearest blocking prism or curb."""
    cache = sim.spec._data.setdefault("_cache", {})
    if "blockers" not in cache:
        cache["blockers"] = _Blockers(sim)
    return cache["blockers"].distance(x, y)


def _nearest_sidewalk_point(
    sim: Simulator, place: tuple[float, float], reach: float = 20.0, res: float = 0.1
) -> tuple[float, float]:
    """The place itself when it stands on open sidewalk, else the nearest sidewalk point
    outside every blocking prism on a ``res`` lattice within ``reach`` (the place itself when
    there is none)."""
    px, py = float(place[0]), float(place[1])
    offsets = np.arange(-reach, reach + res / 2, res)
    gx, gy = np.meshgrid(px + offsets, py + offsets)
    xy = np.concatenate([[[px, py]], np.stack([gx.ravel(), gy.ravel()], axis=1)])
    ground = sim.ground
    _, tops = ground.compose(xy)
    kinds = np.array([a.kind == "sidewalk" for a in ground.areas] + [False])
    open_ = kinds[tops]
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    for ob in sim.spec.obstacles:
        box_lo, box_hi = ob.polygon.min(axis=0), ob.polygon.max(axis=0)
        if not ground.blocks(ob) or (box_hi < lo).any() or (box_lo > hi).any():
            continue
        open_[open_] &= ~contains(ob.polygon, xy[open_])
    if not open_.any():
        return (px, py)
    d2 = np.sum((xy[open_] - (px, py)) ** 2, axis=1)
    best = xy[open_][int(np.argmin(d2))]
    return (float(best[0]), float(best[1]))
