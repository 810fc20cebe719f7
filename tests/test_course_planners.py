"""Issue 5's mission-free check: `ace-bt run --course` with each planner and dynamic_window on
the default perception stages (rbpf_grid, ace_neighbours, ace_max, nearest_neighbour), plus
the plumbing that hands the fused grid to the local stage (fast tests).

The slow runs are the default planner on both worlds (see COMBINATIONS) and grid_astar on
the narrow world with the SLAM oracle (the planner and local stage through 1.2 m gaps without
SLAM deciding); each records its least clearance (``min_clearance_m``) and simulated time as
test properties. A full course takes about 45 s of wall time on a quiet 2-core machine (up to
5 minutes loaded), so the other combinations are left to
`ace-bt run --course --experiment experiments/course_check.yaml --world W --variant V`.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ace_bt.errors import NoPathFound
from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import FusedGrid, NavGoal
from ace_bt.messages import Path as WaypointPath
from ace_bt.paths import data_dir
from ace_bt.plugins import PluginFailure, Stages
from ace_bt.runner.navigation import Navigator

ACE_BT = Path(sys.executable).with_name("ace-bt")


# -- the fused grid reaches the local stage ----------------------------------------------
class _Local:
    def __init__(self, fail: bool = False) -> None:
        self.calls: list[str] = []
        self.fail = fail

    def observe_map(self, fused: FusedGrid) -> None:
        self.calls.append(f"map@{fused.stamp}")
        if self.fail:
            raise ValueError("broken map handling")

    def command(self, pose, velocity, path, scan, tracks, stamp):
        self.calls.append("command")
        return 0.3, 0.0


class _Planner:
    def plan(self, fused, roadmap, start, goal):
        return WaypointPath(0.0, np.array([start, goal], dtype=float))


def _fused(stamp: float) -> FusedGrid:
    g = OccupancyGrid.empty(-5, -5, 15, 5, 0.1)
    g.prob[:] = 0.1
    g.observed[:] = True
    return FusedGrid(stamp, g, None)


def _stages(local: object) -> Stages:
    objects = {"planner": _Planner(), "local": local}
    return Stages(objects, {"planner": "fake_planner", "local": "fake_local"})


def test_each_new_fused_grid_reaches_the_local_stage_once_before_command():
    local = _Local()
    nav = Navigator(_stages(local))
    goal, a, b = NavGoal(10.0, 0.0), _fused(0.0), _fused(1.0)
    for i, fused in enumerate([a, a, b, b]):
        res = nav.step(0.05 * i, Pose2D(0.05 * i, 0, 0), (0.3, 0), goal, fused, None, None, ())
        assert res.v == pytest.approx(0.3)
    assert local.calls == ["map@0.0", "command", "command", "map@1.0", "command", "command"]


def test_a_local_stage_without_observe_map_is_left_alone():
    class ScanOnly:
        def command(self, pose, velocity, path, scan, tracks, stamp):
            return 0.2, 0.1

    stages = _stages(ScanOnly())
    assert stages.notify("local", "observe_map", _fused(0.0)) is None
    assert stages.notify("exploration", "observe_map", _fused(0.0)) is None  # not chosen
    res = Navigator(stages).step(
        0.0, Pose2D(0, 0, 0), (0, 0), NavGoal(5, 0), _fused(0), None, None, ()
    )
    assert (res.v, res.omega) == (0.2, 0.1)


def test_observe_map_raising_is_a_plugin_failure_of_the_local_stage():
    stages = _stages(_Local(fail=True))
    with pytest.raises(PluginFailure) as info:
        stages.notify("local", "observe_map", _fused(0.0))
    assert info.value.stage == "local"
    nav = Navigator(_stages(_Local(fail=True)))
    res = nav.step(0.0, Pose2D(0, 0, 0), (0, 0), NavGoal(5, 0), _fused(0), None, None, ())
    assert (res.v, res.omega) == (0.0, 0.0)
    assert res.status.error == "plugin_error" and nav.broken is not None


def test_notify_lets_typed_stage_errors_through():
    class Refuses:
        def observe_map(self, fused):
            raise NoPathFound("not a map I can use")

    with pytest.raises(NoPathFound):
        _stages(Refuses()).notify("local", "observe_map", _fused(0.0))


def test_dynamic_window_keeps_map_cells_farther_than_scan_points():
    from ace_bt_plugins.local.dynamic_window import DynamicWindow, DynamicWindowParams

    from ace_bt.robot import RobotSpec
    from ace_bt.stages import StageContext

    ctx = StageContext(rng=np.random.default_rng(0), robot=RobotSpec())
    dw = DynamicWindow(DynamicWindowParams(), ctx)
    wall = np.stack([np.linspace(-1, 4, 60), np.full(60, 0.68)], axis=1)  # 0.68 m to the left
    target = np.array([1.8, 0.0])
    straight = dw.choose(0.5, 0.0, target, 10.0, wall, np.zeros((0, 2)), np.zeros((0, 2)))
    assert straight[0] > 0.4  # a laser wall at 0.68 m: clear by the 0.2 m margin
    v, _ = dw.choose(
        0.1, 0.0, target, 10.0, np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)), None, wall
    )
    assert v < 0.3  # the same wall from the map is 0.1 m nearer: inside the margin, crawl


# -- the mission-free check ----------------------------------------------------------------
COMBINATIONS = [("munich_mini", "vis-vor"), ("narrow", "vis-vor")]
"""(world, variant of experiments/course_check.yaml) pairs run here: the default planner on
both worlds (about 45 s of wall time each on a quiet 2-core machine). Measured on 2026-12-14
with rbpf_grid's present defaults, all 36 runs of {munich_mini, narrow} x {vis-vor,
diffusion, grid-astar} x seeds 1-6 reached the goal (by the robot's belief; judged on the
truth since 2026-12-21, the vis-vor runs on munich_mini 1-6 and narrow 1-3 all still do,
goal_distance_m 0.29-0.61 m) without collisions; least clearance
0.024-0.32 m (munich_mini vis-vor seed 3 the least), ATE 0.10-0.47 m (mean 0.175). What it
took (earlier trees failed 4 of the 6 seed-1 runs): the navigator plans around people who
stand (munich diffusion stalled facing one at the first corner), dynamic_window wriggles out
of a pocket once stalled (narrow vis-vor at the bench gap), ace_neighbours no longer takes a
curb down met head-on for a pitch change (narrow vis-vor then hit the street's curb at the SW
corner), and rbpf_grid does not let the first updates overrule the odometry (narrow
grid-astar started 0.3 m off along-track and stuck at the bench gap 0.9 m off); with 0.3 m
SLAM updates, dynamic_window creeps on when stalled inside a margin with the way straight
ahead (narrow vis-vor seed 1 and grid-astar seed 5 stood beside a facade at the poles)."""


@pytest.mark.slow
@pytest.mark.parametrize(("world", "variant"), COMBINATIONS)
def test_course_succeeds_without_collisions(world, variant, tmp_path, record_property):
    summary = _course_succeeds(
        [
            "--world", str(data_dir("worlds") / f"{world}.yaml"),
            "--experiment", str(data_dir("experiments") / "course_check.yaml"),
            "--variant", variant,
        ],
        tmp_path, record_property,
    )  # fmt: skip
    assert summary["stages"]["slam"] == "rbpf_grid"


def _course_succeeds(args: list[str], tmp_path, record_property) -> dict:
    """Run ``ace-bt run --course ARGS``; assert it reached the goal without collisions and
    return its summary."""
    out = tmp_path / "out"
    cmd = [str(ACE_BT), "run", "--course", *args, "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    summary = json.loads((out / "summary.json").read_text())
    record_property("min_clearance_m", summary["min_clearance_m"])
    record_property("sim_time_s", summary["sim_time_s"])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert summary["success"] and summary["reason"] == "goal_reached"
    assert summary["collisions"] == 0
    assert summary["min_clearance_m"] > 0.0
    return summary


def test_dynamic_window_brakes_for_a_corner_in_time():
    from ace_bt_plugins.local.dynamic_window import DynamicWindow, DynamicWindowParams

    from ace_bt.robot import RobotSpec
    from ace_bt.stages import StageContext

    robot = RobotSpec()
    dw = DynamicWindow(DynamicWindowParams(), StageContext(np.random.default_rng(0), robot))
    ell = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 5.0]])  # a left turn 1 m ahead
    lim = dw.corner_limit(ell, 0.0)
    assert lim == pytest.approx(math.sqrt(0.3**2 + 2 * robot.acc_max * 0.7), abs=0.1)
    assert dw.corner_limit(np.array([[0.0, 0.0], [5.0, 0.0], [9.0, 0.2]]), 0.0) == math.inf
    far = np.array([[0.0, 0.0], [8.0, 0.0], [8.0, 5.0]])
    assert dw.corner_limit(far, 0.0) == math.inf  # beyond braking reach
    assert dw.corner_limit(far, 7.5) == pytest.approx(math.sqrt(0.3**2 + 0.2), abs=0.1)


NARROW_ORACLE = """experiment: narrow-planner-check
world: {world}
seeds: [1]
course: true
stages: {{slam: ground_truth, local: dynamic_window, planner: grid_astar, roadmap: null}}
params:
  grid_astar: {{clearance_weight: 1.0}}
"""


@pytest.mark.slow
def test_narrow_course_with_the_slam_oracle_succeeds_without_collisions(tmp_path, record_property):
    """The narrow world's 1.2 m gaps for the planner and dynamic_window alone: grid_astar with
    the clearance cost (as experiments/course_check.yaml sets it), default traversability and
    fusion, SLAM replaced by the oracle so that SLAM does not decide the outcome (it did:
    0.4-0.9 m along-track error on the straight sidewalks before rbpf_grid's fault_after).
    About 1-2 minutes of wall time."""
    exp = tmp_path / "narrow.yaml"
    exp.write_text(NARROW_ORACLE.format(world=data_dir("worlds") / "narrow.yaml"))
    summary = _course_succeeds(["--experiment", str(exp)], tmp_path, record_property)
    assert summary["oracles"] == ["slam:ground_truth"]
    assert summary["stages"]["planner"] == "grid_astar"
    assert summary["stages"]["traversability"] == "ace_neighbours"
