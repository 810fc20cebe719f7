"""The navigator plans around people who stand, and leaves walkers to the local stage."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from ace_bt_plugins.planner.grid_astar import GridAstar, GridAstarParams

from ace_bt.geometry import Pose2D
from ace_bt.grid import P_OCC, OccupancyGrid
from ace_bt.messages import FusedGrid, NavGoal, Path, Track
from ace_bt.runner.navigation import Navigator, NavigatorParams
from ace_bt.stages import StageContext


class Recording:
    """Plans a straight line and keeps the grids it was given."""

    def __init__(self) -> None:
        self.seen: list[FusedGrid] = []

    def plan(self, fused, roadmap, start, goal):
        self.seen.append(fused)
        return Path(0.0, np.array([start, goal], dtype=float))

    def local(self, pose, velocity, path, scan, tracks, t):
        return 0.5, 0.0


class AStar(Recording):
    """grid_astar behind the recorder."""

    def __init__(self) -> None:
        super().__init__()
        self.planner = GridAstar(GridAstarParams(), StageContext(rng=np.random.default_rng(0)))

    def plan(self, fused, roadmap, start, goal):
        self.seen.append(fused)
        return self.planner.plan(fused, roadmap, start, goal)


def street() -> FusedGrid:
    """A free, observed 20 m × 6 m street with walls along both long sides."""
    g = OccupancyGrid.empty(-5, -3, 15, 3, 0.1)
    g.prob[:] = 0.1
    g.prob[:3, :] = g.prob[-3:, :] = 1.0
    g.observed[:] = True
    return FusedGrid(0.0, g, None)


def person(x, y, speed=0.0, pid=1, seen=0.0) -> Track:
    return Track(pid, x, y, speed, 0.0, seen)


def occupied_at(fused: FusedGrid, x: float, y: float) -> bool:
    rc = fused.grid.world_to_cell(np.array([[x, y]]))[0]
    return bool(fused.grid.prob[rc[0], rc[1]] >= P_OCC)


def test_a_standing_person_is_stamped_into_the_planners_grid_only():
    st, fused = Recording(), street()
    Navigator(st).step(0.0, Pose2D(0, 0, 0), (0, 0), NavGoal(10, 0), fused, None, None,
                       (person(5.0, 0.0),))  # fmt: skip
    seen = st.seen[0]
    keep = NavigatorParams().person_keepout_m
    assert occupied_at(seen, 5.0, 0.0) and occupied_at(seen, 5.0 + keep - 0.05, 0.0)
    assert not occupied_at(seen, 5.0 + keep + 0.1, 0.0)
    assert not occupied_at(fused, 5.0, 0.0), "the fused grid itself is left alone"


@pytest.mark.parametrize(
    "track",
    [
        person(5.0, 0.0, speed=1.2),  # walking: the local stage's
        person(5.0, 0.0, seen=-5.0),  # stale
        person(9.5, 0.0),  # on the goal
    ],
    ids=["walking", "stale", "on-goal"],
)
def test_walkers_stale_tracks_and_people_on_the_goal_are_not_stamped(track):
    st = Recording()
    Navigator(st).step(0.0, Pose2D(0, 0, 0), (0, 0), NavGoal(10, 0), street(), None, None,
                       (track,))  # fmt: skip
    assert not occupied_at(st.seen[0], track.x, track.y)


def test_the_robots_own_position_stays_free_beside_a_person():
    st = Recording()
    Navigator(st).step(0.0, Pose2D(0, 0, 0), (0, 0), NavGoal(10, 0), street(), None, None,
                       (person(0.0, 0.9),))  # fmt: skip
    seen = st.seen[0]
    assert occupied_at(seen, 0.0, 0.9)
    radius = 0.4  # RobotSpec's: the planner's inflation of the start must stay free
    for x, y in [(0.0, radius), (radius, 0.0), (-radius, 0.0), (0.0, 0.0)]:
        assert not occupied_at(seen, x, y)


def test_grid_astar_passes_a_standing_person_with_the_local_stages_gap():
    st = AStar()
    nav = Navigator(st)
    res = nav.step(0.0, Pose2D(0, 0, 0), (0, 0), NavGoal(10, 0), street(), None, None,
                   (person(5.0, 0.3),))  # fmt: skip
    wp = res.path.waypoints
    dense = np.concatenate([np.linspace(a, b, 50) for a, b in itertools.pairwise(wp)])
    gap = np.min(np.hypot(dense[:, 0] - 5.0, dense[:, 1] - 0.3))
    # centre to centre: robot 0.4 + person 0.25 + dynamic_window's 0.5, less a cell
    assert gap >= 1.15 - 0.1


def test_a_person_who_stops_on_the_path_makes_it_replan_once():
    st, fused, goal = Recording(), street(), NavGoal(10, 0)
    nav = Navigator(st)
    nav.step(0.0, Pose2D(0, 0, 0), (0, 0), goal, fused, None, None, ())
    walker = (person(5.0, 0.0, speed=1.2),)
    res = nav.step(1.0, Pose2D(0.5, 0, 0), (0, 0), goal, fused, None, None, walker)
    assert len(st.seen) == 1 and not res.events, "a walker does not invalidate the path"
    stopped = (person(5.0, 0.0, seen=2.0),)
    res = nav.step(2.0, Pose2D(1.0, 0, 0), (0, 0), goal, fused, None, None, stopped)
    assert [e.get("why") for e in res.events if e["event"] == "path_invalid"] == ["person"]
    assert len(st.seen) == 2
    # the new path was planned around them: checking again does not replan
    for k in range(3, 8):
        nav.step(float(k), Pose2D(1.0, 0, 0), (0, 0), goal, fused, None, None,
                 (person(5.0, 0.0, seen=float(k)),))  # fmt: skip
    assert len(st.seen) == 2


def test_a_person_standing_on_the_goal_does_not_make_it_replan_again_and_again():
    """People on the goal are left to the local stage (not stamped); they count as planned
    with, so the path check does not replace the path every half second."""
    st, fused, goal = Recording(), street(), NavGoal(10, 0)
    nav = Navigator(st)
    for k in range(10):
        nav.step(0.5 * k, Pose2D(0.1 * k, 0, 0), (0, 0), goal, fused, None, None,
                 (person(9.6, 0.0, seen=0.5 * k),))  # fmt: skip
    assert len(st.seen) == 1 and not occupied_at(st.seen[0], 9.6, 0.0)


def sidewalk(width: float) -> FusedGrid:
    """A free, observed 20 m sidewalk of ``width`` (y from 0) with walls along both sides
    (the building's facade, the curb as the traversability stage marks it)."""
    g = OccupancyGrid.empty(-5, -1, 15, width + 1, 0.1)
    g.prob[:] = 0.1
    ys = g.cell_to_world(np.stack([np.arange(g.shape[0]), np.zeros(g.shape[0], int)], 1))[:, 1]
    g.prob[(ys < 0.0) | (ys > width), :] = 1.0
    g.observed[:] = True
    return FusedGrid(0.0, g, None)


def test_a_person_mid_3m_sidewalk_is_passed_closer_not_the_long_way_round():
    """Issue 14: with a 0.75 m disc for everyone standing there was no way past a person in
    the middle of a 3 m sidewalk; the disc now shrinks with the room beside them."""
    st = AStar()
    nav = Navigator(st)
    res = nav.step(0.0, Pose2D(0, 1.5, 0), (0, 0), NavGoal(10, 1.5), sidewalk(3.0), None, None,
                   (person(5.0, 1.5),))  # fmt: skip
    assert res.path is not None, res.status
    wp = res.path.waypoints
    dense = np.concatenate([np.linspace(a, b, 50) for a, b in itertools.pairwise(wp)])
    gap = np.min(np.hypot(dense[:, 0] - 5.0, dense[:, 1] - 1.5)) - 0.4 - 0.25
    assert 0.15 - 0.1 <= gap < 0.5, "closer than the comfortable gap, never to contact"
    assert res.path.length < 12.0
    assert occupied_at(st.seen[0], 5.0, 1.5 + 0.4) and not occupied_at(st.seen[0], 5.0, 1.5 + 0.6)
    # on a wide sidewalk the comfortable disc stays
    st = AStar()
    Navigator(st).step(0.0, Pose2D(0, 3, 0), (0, 0), NavGoal(10, 3), sidewalk(6.0), None, None,
                       (person(5.0, 3.0),))  # fmt: skip
    assert occupied_at(st.seen[0], 5.0, 3.0 + NavigatorParams().person_keepout_m - 0.05)


def test_a_replaced_path_says_where_the_person_stood():
    st, fused, goal = Recording(), street(), NavGoal(10, 0)
    nav = Navigator(st)
    nav.step(0.0, Pose2D(0, 0, 0), (0, 0), goal, fused, None, None, ())
    res = nav.step(1.0, Pose2D(1.0, 0, 0), (0, 0), goal, fused, None, None, (person(5, 0.1),))
    (ev,) = [e for e in res.events if e["event"] == "path_invalid"]
    assert ev["why"] == "person" and ev["at"] == [5.0, 0.1]


def test_a_person_out_of_sight_is_remembered_so_the_path_does_not_swing_back_through_them():
    """Issue 14's back and forth: the robot turned away, the track went stale, the next path
    went through the person again. A person seen standing is planned around out of sight
    until the robot looks at the spot and nobody is there."""
    st, fused, goal = Recording(), street(), NavGoal(10, 0)
    nav = Navigator(st)
    nav.step(0.0, Pose2D(0, 0, 0), (0, 0), goal, fused, None, None, (person(5.0, 0.0, seen=0.0),))
    assert occupied_at(st.seen[-1], 5.0, 0.0)
    # turned away (the track is stale), a new goal: still planned around
    nav.step(10.0, Pose2D(0, 0, math.pi), (0, 0), NavGoal(10, 0.5), fused, None, None,
             (person(5.0, 0.0, seen=0.0),))  # fmt: skip
    assert occupied_at(st.seen[-1], 5.0, 0.0)
    # facing the spot from 4 m with nobody tracked there: forgotten
    nav.step(11.0, Pose2D(1, 0, 0), (0, 0), NavGoal(10, 0.0), fused, None, None, ())
    assert not occupied_at(st.seen[-1], 5.0, 0.0)
    # and forgotten when they walk off
    nav = Navigator(st)
    nav.step(0.0, Pose2D(0, 0, 0), (0, 0), goal, fused, None, None, (person(5.0, 0.0),))
    nav.step(1.0, Pose2D(0, 0, 0), (0, 0), NavGoal(10, 0.5), fused, None, None,
             (person(5.3, 0.0, speed=1.2, seen=1.0),))  # fmt: skip
    nav.step(20.0, Pose2D(0, 0, math.pi), (0, 0), goal, fused, None, None, ())
    assert not occupied_at(st.seen[-1], 5.0, 0.0)
