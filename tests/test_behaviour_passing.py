"""excuse_me and person_guard on the blackboard (issue 14, item 4), ticked standalone with their
default keys: when excuse_me acts, what it overlays on /nav/goal and gives back, and the guard
excepting the person it engages."""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest

from ace_bt.behaviours.navigation import PersonGuard, PersonGuardParams
from ace_bt.behaviours.passing import ExcuseMe, ExcuseMeParams
from ace_bt.geometry import Pose2D
from ace_bt.messages import NavGoal, Path, Question, Track

BB = py_trees.blackboard.Blackboard
COURSE_GOAL = NavGoal(20.0, 0.0, tolerance=1.0, allow_carriageway=True)


@pytest.fixture(autouse=True)
def _clean(ace_blackboard):
    yield ace_blackboard


def node(cls, params):
    n = cls(cls.NAME, params)
    n.setup_ports(port_remappings=dict(cls.DEFAULT_KEYS))
    return n


def scene(t, pose, tracks, path_y=-0.9, v=(0.0, 0.0)):
    """The robot on a sidewalk along +x, a path passing the person at (5, 0) at ``path_y``."""
    BB.set("/time", t)
    BB.set("/pose", pose)
    BB.set("/velocity", v)
    BB.set("/tracks", tuple(tracks))
    wp = np.array([[pose.x, pose.y], [4.0, path_y], [6.0, path_y], [20.0, 0.0]])
    BB.set("/path", Path(0.0, wp))


def standing(t, x=5.0, y=0.0, pid=7):
    return Track(pid, x, y, 0.0, 0.0, t)


def tick(n, t, pose, tracks, **kw):
    scene(t, pose, tracks, **kw)
    n.tick_once()
    return n


def test_excuse_me_overlays_a_talking_spot_then_speaks_waits_and_gives_the_goal_back():
    BB.set("/nav/goal", COURSE_GOAL)
    n = node(ExcuseMe, ExcuseMeParams())
    pose = Pose2D(1.5, 0.0, 0.0)
    for k in range(10):  # the person stands for 1.5 s before they count
        tick(n, 0.2 * k, pose, [standing(0.2 * k)])
    t = 2.0
    goal = BB.get("/nav/goal")
    assert goal != COURSE_GOAL and BB.get("/mission/engaged_track") == 7
    assert math.isclose(math.hypot(5.0 - goal.x, 0.0 - goal.y), 0.7 + 0.65)
    assert goal.heading is not None and abs(goal.heading) < 1e-9  # facing them
    # arrived and stopped, facing them: "excuse me"
    spot = Pose2D(goal.x, goal.y, 0.0)
    tick(n, t, spot, [standing(t)])
    said = BB.get("/hri/say")
    assert said.question is Question.EXCUSE_ME
    for k in range(1, 40):  # waits 3.5 s, still on its spot
        tick(n, t + 0.1 * k, spot, [standing(t + 0.1 * k)])
        if BB.get("/nav/goal") == COURSE_GOAL:
            break
    assert 3.4 <= 0.1 * k <= 3.6, "the goal is given back after the wait"
    assert BB.get("/mission/engaged_track") == 7, "still excepted from the guards, passing"
    # past them: the encounter ends, and nobody is excused twice
    tick(n, t + 6.0, Pose2D(6.0, -0.9, 0.0), [standing(t + 6.0)])
    assert not BB.exists("/mission/engaged_track") or BB.get("/mission/engaged_track") is None
    BB.unset("/hri/say")
    for k in range(30):
        tick(n, t + 7.0 + 0.2 * k, Pose2D(1.5, 0.0, 0.0), [standing(t + 7.0 + 0.2 * k)])
    assert not BB.exists("/hri/say") and BB.get("/nav/goal") == COURSE_GOAL


@pytest.mark.parametrize(
    ("path_y", "track", "why"),
    [
        (-1.2, standing, "the path keeps the comfortable gap: nothing to excuse"),
        (-0.9, lambda t: Track(7, 5.0, 0.0, 1.2, 0.0, t), "a walker"),
        (-0.9, lambda t: standing(t, x=5.0, y=-6.0), "not ahead"),
        (-0.9, lambda t: standing(t, x=12.0), "too far ahead"),
    ],
)
def test_excuse_me_leaves_alone(path_y, track, why):
    BB.set("/nav/goal", COURSE_GOAL)
    n = node(ExcuseMe, ExcuseMeParams())
    for k in range(20):
        tick(n, 0.2 * k, Pose2D(1.5, 0.0, 0.0), [track(0.2 * k)], path_y=path_y)
    assert BB.get("/nav/goal") == COURSE_GOAL, why
    assert not BB.exists("/hri/say"), why


def test_excuse_me_when_the_path_goes_the_long_way_round():
    BB.set("/nav/goal", COURSE_GOAL)
    n = node(ExcuseMe, ExcuseMeParams())
    for k in range(10):
        t = 0.2 * k
        scene(t, Pose2D(1.5, 0.0, 0.0), [standing(t)])
        # back, round the block and on: 3x the straight way
        BB.set("/path", Path(0.0, np.array([[1.5, 0.0], [1.5, -20.0], [20.0, -20.0], [20.0, 0.0]])))
        n.tick_once()
    assert BB.get("/nav/goal") != COURSE_GOAL and BB.get("/mission/engaged_track") == 7


def test_person_guard_excepts_the_engaged_person_and_rearms_only_after_a_clear_second():
    g = node(PersonGuard, PersonGuardParams(max_wait_s=2.0))
    pose = Pose2D(0.0, 0.0, 0.0)

    def at(t, d, engaged=None):
        BB.set("/time", t)
        BB.set("/pose", pose)
        BB.set("/tracks", (Track(3, d, 0.0, 0.0, 0.0, t),))
        BB.set("/mission/engaged_track", engaged)
        g.tick_once()
        return bool(BB.get("/stop"))

    assert at(0.0, 1.5) and at(1.0, 1.5)
    assert not at(1.5, 1.9), "out of reach a moment (a noisy track)"
    assert at(1.6, 1.5), "back: the same encounter ..."
    assert not at(2.1, 1.5), "... which has waited its 2 s"
    for k in range(12):
        at(2.2 + 0.1 * k, 1.9)  # clear for over a second: the next encounter waits again
    assert at(3.5, 1.5)
    assert not at(3.6, 1.5, engaged=3), "the person excuse_me is passing is excepted"
