"""Test doubles for the runner tests: a kinematic stand-in simulator and tiny stage plugins.

The runner's logic (step order, rates, errors, end conditions, outputs) is tested against
these so the tests are fast and independent of the real world; the real simulator and the
built-in plugins are exercised by test_runner_course.py and test_wall_course.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import ace_bt.behaviours
from ace_bt import StagePlugin, hookimpl
from ace_bt.errors import NoPathFound
from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import (
    FusedGrid,
    HriReply,
    LaserScan,
    Odometry,
    Path,
    PoseEstimate,
    ReplyKind,
    SensorFrame,
)
from ace_bt.plugins import Registry, Selection, make_plugin_manager
from ace_bt.robot import RobotSpec

COURSE = ((3.0, 0.0), (6.0, 0.0), (6.0, 3.0))


class FakeOracle:
    def __init__(self, sim: FakeSim) -> None:
        self.sim = sim

    def true_pose(self) -> Pose2D:
        return self.sim.true_pose_map()

    def truth_grid(self, resolution: float) -> OccupancyGrid:
        return self.sim.truth_raster(resolution)

    def points_traversable(self, points: np.ndarray) -> np.ndarray:
        return np.ones(len(points), dtype=bool)


class FakeSim:
    """A unicycle robot in an empty square with one occupied box at (0..1, 4..5)."""

    dt = 0.05

    def __init__(self, world, seed, *, shaking=False, robot=None) -> None:
        self.world = world if isinstance(world, dict) else {}
        self.robot = robot or RobotSpec()
        self.x = self.y = self.th = 0.0
        self.time = 0.0
        self.oracle = FakeOracle(self)
        self.collisions: list[dict] = []
        self.said: list = []
        self._pending: list[tuple[float, HriReply]] = []
        self._events: list[dict] = []
        self._n = 0
        self.rng = np.random.default_rng(seed)

    def step(self, cmd) -> SensorFrame:
        v = max(-self.robot.v_max, min(self.robot.v_max, cmd.v))
        w = max(-self.robot.omega_max, min(self.robot.omega_max, cmd.omega))
        self.th += w * self.dt
        self.x += v * math.cos(self.th) * self.dt
        self.y += v * math.sin(self.th) * self.dt
        self._n += 1
        self.time = self._n * self.dt
        odom = Odometry(self.time, Pose2D(self.x, self.y, self.th), v, w)
        scan = None
        if self._n % 2 == 0:
            ranges = np.full(181, 30.0) - self.rng.random(181) * 0.01
            scan = LaserScan(
                self.time, -math.pi / 2, math.pi / 180, ranges, 30.0, Pose2D(0, 0, 0), 0.12
            )
        replies = tuple(r for at, r in self._pending if at <= self.time)
        self._pending = [(at, r) for at, r in self._pending if at > self.time]
        if self._n == 10:
            self._events.append({"type": "pedestrian_started", "id": "anna"})
        return SensorFrame(self.time, odom, scan=scan, replies=replies)

    def say(self, utterance) -> None:
        self.said.append(utterance)
        self._pending.append(
            (self.time + 0.2, HriReply(self.time + 0.2, utterance.question, ReplyKind.DONT_KNOW))
        )

    def true_pose_map(self) -> Pose2D:
        return Pose2D(self.x, self.y, self.th)

    def true_pose_world(self) -> Pose2D:
        return Pose2D(self.x + 100.0, self.y + 50.0, self.th)

    def course_in_map_frame(self):
        return self.world.get("course", COURSE)

    def goal_distance(self, course: bool) -> float | None:
        """To the course's last waypoint, or to the world's ``goal`` (map frame, default the
        start) for a mission."""
        goal = self.course_in_map_frame()[-1] if course else self.world.get("goal", (0.0, 0.0))
        return math.hypot(goal[0] - self.x, goal[1] - self.y)

    def truth_raster(self, resolution: float) -> OccupancyGrid:
        g = OccupancyGrid.empty(-10, -10, 10, 10, resolution)
        g.prob[:] = 0.0
        g.observed[:] = True
        rc = g.world_to_cell(np.array([[0.0, 4.0], [1.0, 5.0]]))
        g.prob[rc[0, 0] : rc[1, 0], rc[0, 1] : rc[1, 1]] = 1.0
        return g

    def clearance(self) -> float:
        return 5.0 - 0.01 * self._n % 1.0

    def person_distance(self) -> float | None:
        return None

    def stats(self) -> dict:
        return {
            "interactions": len(self.said),
            "wrong_answers": 0,
            "crossings": 0,
            "crossings_led": 0,
        }

    def drain_events(self) -> list[dict]:
        out, self._events = self._events, []
        return out


# ----------------------------------------------------------------- stage plugins --


@dataclass(frozen=True)
class FakeSlamParams:
    resolution: float = 0.2


class FakeSlam:
    """Odometry as the estimate; a grid that marks the robot's surroundings free."""

    def __init__(self, params, ctx) -> None:
        self.grid = OccupancyGrid.empty(-10, -10, 10, 10, params.resolution)
        self.oracle = ctx.oracle
        self.calls = 0

    def update(self, odom, scan):
        self.calls += 1
        updated = scan is not None
        if updated:
            rc = self.grid.world_to_cell(np.array([[odom.pose.x, odom.pose.y]]))[0]
            r0, c0 = max(rc[0] - 5, 0), max(rc[1] - 5, 0)
            self.grid.prob[r0 : rc[0] + 5, c0 : rc[1] + 5] = 0.1
            self.grid.observed[r0 : rc[0] + 5, c0 : rc[1] + 5] = True
        pose = self.oracle.true_pose() if self.oracle is not None else odom.pose
        return PoseEstimate(odom.stamp, pose, self.grid, updated)


class FakeFusion:
    def __init__(self, params, ctx) -> None:
        self.calls = 0

    def update(self, gb, gt, stamp):
        self.calls += 1
        return FusedGrid(stamp, gb, (0, 1, 0, 1))


@dataclass(frozen=True)
class LinePlannerParams:
    fail_calls: int = 0  # the first N calls raise NoPathFound


class LinePlanner:
    def __init__(self, params, ctx) -> None:
        self.params, self.calls = params, 0

    def plan(self, fused, roadmap, start, goal):
        self.calls += 1
        if self.calls <= self.params.fail_calls:
            raise NoPathFound("no path (test)")
        return Path(fused.stamp, np.array([start, goal], dtype=float))


class Chase:
    """Turn towards the last waypoint and drive."""

    def __init__(self, params, ctx) -> None:
        pass

    def command(self, pose, velocity, path, scan, tracks, stamp):
        gx, gy = path.waypoints[-1]
        err = math.atan2(gy - pose.y, gx - pose.x) - pose.theta
        err = (err + math.pi) % (2 * math.pi) - math.pi
        return (0.8 if abs(err) < 0.5 else 0.1), 2.0 * err


class Frozen:
    def __init__(self, params, ctx) -> None:
        pass

    def command(self, pose, velocity, path, scan, tracks, stamp):
        return 0.0, 0.0


@dataclass(frozen=True)
class BoomParams:
    after: int = 20
    in_setup: bool = False


class Boom:
    """A tracking plugin that raises after ``after`` calls (or in its constructor)."""

    def __init__(self, params, ctx) -> None:
        if params.in_setup:
            raise RuntimeError("cannot start (test)")
        self.params, self.calls = params, 0

    def update(self, detections, pose, stamp):
        self.calls += 1
        if self.calls > self.params.after:
            raise ValueError("exploded (test)")
        return ()


class BoomLocal(Boom):
    def command(self, pose, velocity, path, scan, tracks, stamp):
        self.calls += 1
        if self.calls > self.params.after:
            raise ValueError("exploded (test)")
        return 0.5, 0.0


class SlowTracker:
    period_s = 0.5

    def __init__(self, params, ctx) -> None:
        self.calls = 0

    def update(self, detections, pose, stamp):
        self.calls += 1
        return ()


class CountGoals:
    def __init__(self, params, ctx) -> None:
        self.calls = 0

    def goals(self, fused, pose, stamp):
        self.calls += 1
        return ()


class Ghost:
    """A person 1 m ahead of the robot between 1 s and 3 s."""

    def __init__(self, params, ctx) -> None:
        pass

    def update(self, detections, pose, stamp):
        from ace_bt.messages import Track

        if 1.0 <= stamp <= 3.0:
            x, y = pose.x + math.cos(pose.theta), pose.y + math.sin(pose.theta)
            return (Track(1, x, y, 0.0, 0.0, stamp),)
        return ()


class TestPlugins:
    """Registers every fake stage (pluggy plugin object)."""

    __test__ = False

    @hookimpl
    def ace_slam_plugins(self):
        return [StagePlugin("fake_slam", "slam", FakeSlam, FakeSlamParams, "odometry as estimate")]

    @hookimpl
    def ace_fusion_plugins(self):
        return [StagePlugin("fake_fusion", "fusion", FakeFusion, summary="g^b as g^f")]

    @hookimpl
    def ace_planner_plugins(self):
        return [StagePlugin("line", "planner", LinePlanner, LinePlannerParams, "a line")]

    @hookimpl
    def ace_local_plugins(self):
        return [
            StagePlugin("chase", "local", Chase, summary="turn and drive"),
            StagePlugin("frozen", "local", Frozen, summary="never moves"),
            StagePlugin("boom_local", "local", BoomLocal, BoomParams, "raises"),
        ]

    @hookimpl
    def ace_exploration_plugins(self):
        return [StagePlugin("count_goals", "exploration", CountGoals, summary="no goals")]

    @hookimpl
    def ace_tracking_plugins(self):
        return [
            StagePlugin("boom", "tracking", Boom, BoomParams, "raises"),
            StagePlugin("slow", "tracking", SlowTracker, summary="2 Hz"),
            StagePlugin("ghost", "tracking", Ghost, summary="a person ahead, 1-3 s"),
        ]


class FakeGroundTruth:
    """A slam plugin named ground_truth (gets the oracle); only in :func:`fake_registry`."""

    __test__ = False

    @hookimpl
    def ace_slam_plugins(self):
        return [StagePlugin("ground_truth", "slam", FakeSlam, FakeSlamParams, "oracle pose")]


def fake_registry() -> tuple[object, Registry]:
    pm = make_plugin_manager(autoload=False)
    pm.register(ace_bt.behaviours, name="behaviours")
    pm.register(TestPlugins(), name="test-plugins")
    pm.register(FakeGroundTruth(), name="test-ground-truth")
    return pm, Registry.collect(pm)


def selections(registry: Registry, **chosen) -> dict[str, Selection]:
    base = {"slam": "fake_slam", "fusion": "fake_fusion", "planner": "line", "local": "chase"}
    base.update(chosen)
    out = {}
    for stage, spec in base.items():
        if spec is None:
            continue
        name, params = spec if isinstance(spec, tuple) else (spec, None)
        out[stage] = Selection.build(registry, stage, name, params)
    return out


def test_fake_registry_has_every_fake() -> None:
    _, reg = fake_registry()
    assert set(reg.stages["local"]) == {"chase", "frozen", "boom_local"}
    assert "follow_course" in reg.behaviours
