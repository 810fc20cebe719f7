"""The runner's navigation loop: when it plans, replans, reports and stops."""

from __future__ import annotations

import numpy as np
import pytest

from ace_bt.errors import ErrorCode, GoalOccupied
from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import FusedGrid, NavGoal, NavState, Path
from ace_bt.plugins import PluginFailure
from ace_bt.runner.navigation import Navigator


class FakeStages:
    def __init__(self, fail=None):
        self.plans, self.fail = 0, fail

    def plan(self, fused, roadmap, start, goal):
        self.plans += 1
        if self.fail is not None:
            raise self.fail
        return Path(0.0, np.array([start, goal], dtype=float))

    def local(self, pose, velocity, path, scan, tracks, t):
        return 0.5, 0.0


def grid() -> FusedGrid:
    g = OccupancyGrid.empty(-5, -5, 15, 5, 0.1)
    g.prob[:] = 0.1
    g.observed[:] = True
    return FusedGrid(0.0, g, None)


def test_plans_once_per_goal_and_reports_reached():
    st = FakeStages()
    nav = Navigator(st)
    fused, goal = grid(), NavGoal(10.0, 0.0)
    for i in range(10):
        res = nav.step(0.05 * i, Pose2D(0.05 * i, 0, 0), (0.5, 0), goal, fused, None, None, ())
    assert st.plans == 1 and res.status.state is NavState.ACTIVE and res.v == 0.5
    res = nav.step(1.0, Pose2D(9.8, 0, 0), (0.5, 0), goal, fused, None, None, ())
    assert res.status.state is NavState.REACHED and res.v == 0.0
    nav.step(1.05, Pose2D(9.8, 0, 0), (0, 0), NavGoal(0.0, 0.0), fused, None, None, ())
    assert st.plans == 2


def test_replans_when_an_obstacle_appears_on_the_path():
    st = FakeStages()
    nav = Navigator(st)
    fused, goal = grid(), NavGoal(10.0, 0.0)
    nav.step(0.0, Pose2D(0, 0, 0), (0, 0), goal, fused, None, None, ())
    rc = fused.grid.world_to_cell(np.array([[5.0, 0.0]]))[0]
    fused.grid.prob[rc[0], rc[1]] = 0.9
    res = nav.step(1.0, Pose2D(1, 0, 0), (0, 0), goal, fused, None, None, ())
    assert [e["event"] for e in res.events] == ["path_invalid", "planned"]
    assert res.events[0]["why"] == "blocked" and st.plans == 2


def test_replans_when_the_robot_strays():
    st = FakeStages()
    nav = Navigator(st)
    goal = NavGoal(10.0, 0.0)
    nav.step(0.0, Pose2D(0, 0, 0), (0, 0), goal, grid(), None, None, ())
    res = nav.step(1.0, Pose2D(5, 1.5, 0), (0, 0), goal, grid(), None, None, ())
    assert st.plans == 1 and not res.events  # 1.5 m off: still fine
    res = nav.step(2.0, Pose2D(5, 2.5, 0), (0, 0), goal, grid(), None, None, ())
    assert res.events[0]["why"] == "strayed" and st.plans == 2


def test_planning_error_is_reported_and_retried_later():
    st = FakeStages(fail=GoalOccupied("occupied (test)"))
    nav = Navigator(st)
    goal = NavGoal(10.0, 0.0)
    res = nav.step(0.0, Pose2D(0, 0, 0), (0, 0), goal, grid(), None, None, ())
    assert res.status.state is NavState.FAILED and res.status.error == ErrorCode.GOAL_OCCUPIED.value
    assert res.error is not None and res.v == 0.0
    nav.step(0.5, Pose2D(0, 0, 0), (0, 0), goal, grid(), None, None, ())
    assert st.plans == 1  # not before retry_s
    nav.step(1.0, Pose2D(0, 0, 0), (0, 0), goal, grid(), None, None, ())
    assert st.plans == 2


def test_plugin_failure_stops_navigation_for_good():
    st = FakeStages(fail=PluginFailure("planner", "x", ValueError("boom")))
    nav = Navigator(st)
    res = nav.step(0.0, Pose2D(0, 0, 0), (0, 0), NavGoal(3, 0), grid(), None, None, ())
    assert res.status.error == "plugin_error" and nav.broken is not None
    st.fail = None
    res = nav.step(1.0, Pose2D(0, 0, 0), (0, 0), NavGoal(4, 0), grid(), None, None, ())
    assert res.status.state is NavState.FAILED and res.v == 0.0 and st.plans == 1


def test_no_goal_means_idle_and_still():
    nav = Navigator(FakeStages())
    res = nav.step(0.0, Pose2D(0, 0, 0), (0, 0), None, grid(), None, None, ())
    assert res.status.state is NavState.IDLE and (res.v, res.omega) == (0.0, 0.0)


@pytest.mark.parametrize("n", [1, 2, 5])
def test_single_and_multi_waypoint_paths(n):
    class Multi(FakeStages):
        def plan(self, fused, roadmap, start, goal):
            self.plans += 1
            return Path(0.0, np.linspace(start, goal, n) if n > 1 else np.array([goal]))

    nav = Navigator(Multi())
    for i in range(20):
        res = nav.step(
            0.5 * i, Pose2D(0.4 * i, 0, 0), (0, 0), NavGoal(10, 0), grid(), None, None, ()
        )
    assert nav.stages.plans == 1 and res.status.state is NavState.ACTIVE


def test_an_obstacle_beside_the_path_within_the_body_blocks_it():
    st = FakeStages()
    nav = Navigator(st)
    fused, goal = grid(), NavGoal(10.0, 0.0)
    nav.step(0.0, Pose2D(0, 0, 0), (0, 0), goal, fused, None, None, ())
    far = fused.grid.world_to_cell(np.array([[5.0, 0.6]]))[0]  # 0.6 m off: the robot passes
    fused.grid.prob[far[0], far[1]] = 0.9
    res = nav.step(1.0, Pose2D(1, 0, 0), (0, 0), goal, fused, None, None, ())
    assert not res.events and st.plans == 1
    near = fused.grid.world_to_cell(np.array([[5.0, 0.3]]))[0]  # 0.3 m off: it would hit it
    fused.grid.prob[near[0], near[1]] = 0.9
    res = nav.step(2.0, Pose2D(2, 0, 0), (0, 0), goal, fused, None, None, ())
    assert res.events[0]["why"] == "blocked" and st.plans == 2


def test_cells_where_a_person_walked_are_free_for_the_planner_check_and_local_stage():
    """A goal's ``walked`` points (the leader's trail): the cells the traversability stage
    blocked round the person are free to the planner, the path check and the local stage
    (observe_map), within walked_m of the trail only; the fused grid itself is untouched."""
    seen = {}

    class Stages(FakeStages):
        def plan(self, fused, roadmap, start, goal):
            seen["plan"] = fused
            return super().plan(fused, roadmap, start, goal)

        def notify(self, stage, hook, fused):
            seen["local"] = fused

    fused = grid()
    g = fused.grid
    ghost = g.world_to_cell(
        np.array([[x, y] for x in np.arange(3.0, 4.0, 0.1) for y in (0.2, -0.2)])
    )
    wall = g.world_to_cell(np.array([[3.5, 2.0]]))
    g.prob[ghost[:, 0], ghost[:, 1]] = 0.9  # the lines either side of a walker
    g.prob[wall[:, 0], wall[:, 1]] = 0.9  # something 2 m off their way
    trail = tuple((0.2 * k, 0.0) for k in range(31))
    st = Stages()
    nav = Navigator(st)
    goal = NavGoal(6.0, 0.0, walked=trail)
    for i in range(12):  # past the path check period: the path stays valid
        res = nav.step(0.1 * i, Pose2D(0.1 * i, 0, 0), (0.5, 0), goal, fused, None, None, ())
    assert st.plans == 1 and not any(e["event"] == "path_invalid" for e in res.events)
    for key in ("plan", "local"):
        q = seen[key].grid.prob
        assert (q[ghost[:, 0], ghost[:, 1]] < 0.5).all()
        assert q[wall[0, 0], wall[0, 1]] == 0.9
    assert (g.prob[ghost[:, 0], ghost[:, 1]] == 0.9).all()  # g^f itself is not modified
    # without the trail the same cells block the path
    nav = Navigator(FakeStages())
    nav.step(0.0, Pose2D(0, 0, 0), (0, 0), NavGoal(6.0, 0.0), fused, None, None, ())
    res = nav.step(1.0, Pose2D(1, 0, 0), (0, 0), NavGoal(6.0, 0.0), fused, None, None, ())
    assert res.events[0]["why"] == "blocked"
