"""Runner overhead: wall time per simulated second spent in the runner itself — everything but
the plugins and the physics (target: at most 2 ms per simulated second).

How: the episode runs with the real course tree on a stand-in world whose ``step`` returns
pre-built sensor frames (no physics) and with no-op stage plugins (no plugin work), so what is
timed is the runner: the perception pipeline's bookkeeping, blackboard writes, the tree tick,
status-change detection, navigation bookkeeping, events, metrics and end checks. For scale, the
same number of ticks of a bare py_trees tree with the same shape is printed, and the cost of
the real simulator alone (tiny world) for comparison.

    .venv/bin/python bench/bench_runner.py
"""

from __future__ import annotations

import math
import time

import numpy as np
import py_trees

from ace_bt import StagePlugin, hookimpl
from ace_bt.behaviours import generic, navigation
from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import FusedGrid, LaserScan, Odometry, Path, PoseEstimate, SensorFrame
from ace_bt.paths import data_dir
from ace_bt.plugins import Registry, Selection, make_plugin_manager
from ace_bt.runner.episode import EpisodeConfig, run_episode
from ace_bt.tree import load_tree

SIM_SECONDS = 120.0


class _Oracle:
    def true_pose(self):
        return Pose2D(0, 0, 0)


class FrameSim:
    """Replays pre-built frames along a straight line: no physics, no sensor models."""

    dt = 0.05

    def __init__(self, world, seed, *, shaking=False, robot=None) -> None:
        n = int(SIM_SECONDS / self.dt) + 2
        scan = LaserScan(
            0.0, -math.pi / 2, math.pi / 180, np.full(181, 30.0), 30.0, Pose2D(0, 0, 0), 0.12
        )
        self.frames = [
            SensorFrame(
                (i + 1) * self.dt,
                Odometry((i + 1) * self.dt, Pose2D(0.05 * i, 0.0, 0.0), 1.0, 0.0),
                scan=scan if i % 2 == 0 else None,
            )
            for i in range(n)
        ]
        self.i = 0
        self.oracle = _Oracle()
        self.collisions: list = []
        self.time = 0.0

    def step(self, cmd):
        f = self.frames[self.i]
        self.i += 1
        self.time = f.stamp
        return f

    def say(self, u):
        pass

    def true_pose_map(self):
        return self.frames[self.i - 1].odometry.pose

    def true_pose_world(self):
        return self.true_pose_map()

    def course_in_map_frame(self):
        return [(1e6, 0.0)]  # never reached: the episode runs to the time limit

    def truth_raster(self, resolution):
        return OccupancyGrid.empty(-1, -1, 1, 1, resolution)

    def clearance(self):
        return 1.0

    def person_distance(self):
        return 2.0

    def stats(self):
        return {}

    def drain_events(self):
        return []


GRID = OccupancyGrid.empty(-10, -10, 10, 10, 0.5)


class NoopSlam:
    def __init__(self, p, c):
        pass

    def update(self, odom, scan):
        return PoseEstimate(odom.stamp, odom.pose, GRID, scan is not None)


class NoopFusion:
    def __init__(self, p, c):
        self.f = None

    def update(self, gb, gt, stamp):
        return FusedGrid(stamp, gb, None)


class NoopPlanner:
    def __init__(self, p, c):
        pass

    def plan(self, fused, roadmap, start, goal):
        return Path(0.0, np.array([start, goal]))


class NoopLocal:
    def __init__(self, p, c):
        pass

    def command(self, pose, vel, path, scan, tracks, t):
        return 1.0, 0.0


class NoopTracking:
    def __init__(self, p, c):
        pass

    def update(self, det, pose, t):
        return ()


class Noops:
    @hookimpl
    def ace_slam_plugins(self):
        return [StagePlugin("noop", "slam", NoopSlam)]

    @hookimpl
    def ace_fusion_plugins(self):
        return [StagePlugin("noop", "fusion", NoopFusion)]

    @hookimpl
    def ace_planner_plugins(self):
        return [StagePlugin("noop", "planner", NoopPlanner)]

    @hookimpl
    def ace_local_plugins(self):
        return [StagePlugin("noop", "local", NoopLocal)]

    @hookimpl
    def ace_tracking_plugins(self):
        return [StagePlugin("noop", "tracking", NoopTracking)]


class _Behaviours:
    @hookimpl
    def ace_behaviours(self):
        return [*generic.BEHAVIOURS, *navigation.BEHAVIOURS]


class NoopRoot(py_trees.behaviour.Behaviour):
    def update(self):
        return py_trees.common.Status.RUNNING


def runner_overhead(repeats: int = 3, course_tree: bool = False) -> tuple[float, int]:
    pm = make_plugin_manager(autoload=False)
    pm.register(Noops())
    pm.register(_Behaviours())
    reg = Registry.collect(pm)
    sels = {
        s: Selection.build(reg, s, "noop")
        for s in ("slam", "fusion", "planner", "local", "tracking")
    }
    best, steps = math.inf, 0
    for _ in range(repeats):
        tree = (
            load_tree(data_dir("trees") / "course.yaml", reg.behaviours)
            if course_tree
            else NoopRoot("root")
        )
        cfg = EpisodeConfig(
            world=None,
            selections=sels,
            tree=tree,
            seed=0,
            course=True,
            time_limit_s=SIM_SECONDS,
            progress=False,
            simulator=FrameSim,
            stuck_window_s=1e9,
        )
        t0 = time.perf_counter()
        res = run_episode(cfg)
        best = min(best, time.perf_counter() - t0)
        steps = res.summary["steps"]
    return best, steps


def bare_py_trees(steps: int) -> float:
    class Noop(py_trees.behaviour.Behaviour):
        def update(self):
            return py_trees.common.Status.RUNNING

    tree = py_trees.trees.BehaviourTree(Noop("FollowCourse"))
    t0 = time.perf_counter()
    for _ in range(steps):
        tree.tick()
    return time.perf_counter() - t0


def real_simulator(seconds: float = 20.0) -> float:
    from ace_bt.messages import VelocityCommand
    from ace_bt.sim import Simulator, load_world

    sim = Simulator(load_world(data_dir("worlds") / "tiny.yaml"), 0)
    cmd = VelocityCommand(0.5, 0.0)
    t0 = time.perf_counter()
    for _ in range(int(seconds / sim.dt)):
        sim.step(cmd)
    return (time.perf_counter() - t0) / seconds


def main() -> None:
    wall, steps = runner_overhead()
    per_sim_s = wall / SIM_SECONDS * 1e3
    tick = bare_py_trees(steps) / SIM_SECONDS * 1e3
    print(
        f"runner overhead: {per_sim_s:.2f} ms per simulated second "
        f"({wall * 1e6 / steps:.0f} µs per 20 Hz step, {steps} steps; target <= 2 ms)"
    )
    print(f"  a bare py_trees tick of the same one-node tree: {tick:.2f} ms per simulated second")
    wall_c, _ = runner_overhead(course_tree=True)
    print(
        f"runner + the course tree (parallel: person_guard, follow_course; py_trees ports): "
        f"{wall_c / SIM_SECONDS * 1e3:.2f} ms per simulated second"
    )
    sim = real_simulator() * 1e3
    print(f"for scale, the real simulator alone (tiny world): {sim:.1f} ms per simulated second")
    print("(2 shared cores; numbers are noisy when other work runs)")


if __name__ == "__main__":
    main()
