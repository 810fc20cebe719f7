"""SPEC "Outcome": success is judged on the truth, never on the robot's belief alone.

goal_distance_m is the simulator's true distance to the goal (the course's last waypoint; for
the mission, the goal place's approach point); goal_reached from the tree with the robot
farther than the bound (1 m course, 3 m mission) is ``wrong_place`` and exits 1.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from py_trees.blackboard import Blackboard
from py_trees.common import Status
from test_runner_episode import course_config
from test_runner_fakes import fake_registry

from ace_bt.runner.episode import COURSE_GOAL_RADIUS_M, MISSION_GOAL_RADIUS_M, run_episode
from ace_bt.sim import Simulator
from ace_bt.testing import make_world
from ace_bt.tree.behaviour import AceBehaviour


@pytest.fixture
def registry():
    return fake_registry()[1]


class ClaimGoal(AceBehaviour):
    """Believes it has arrived at once: writes /done = goal_reached."""

    NAME = "claim_goal"

    def update(self) -> Status:
        Blackboard.storage["/done"] = "goal_reached"
        return Status.SUCCESS


def test_a_course_claimed_far_from_its_end_is_wrong_place(registry, tmp_path):
    res = run_episode(course_config(registry, tmp_path, tree=ClaimGoal("claim")))
    s = res.summary
    # the fake course ends at (6, 3); the robot never moved from the origin
    assert s["goal_distance_m"] == pytest.approx(math.hypot(6, 3), abs=1e-3)
    assert s["success"] is False and s["reason"] == "wrong_place" and res.exit_code == 1
    assert res.events.of("end")[-1]["reason"] == "wrong_place"


def test_a_course_driven_to_its_end_succeeds_with_the_true_distance(registry, tmp_path):
    res = run_episode(course_config(registry, tmp_path))
    s = res.summary
    assert s["success"] is True and s["reason"] == "goal_reached"
    assert s["goal_distance_m"] <= COURSE_GOAL_RADIUS_M


def test_a_mission_claimed_within_its_bound_succeeds_and_outside_it_does_not(registry):
    near = course_config(registry, tree=ClaimGoal("c"), course=False, world={"goal": (2.9, 0.0)})
    assert run_episode(near).summary["success"] is True
    far = course_config(registry, tree=ClaimGoal("c"), course=False, world={"goal": (3.1, 0.0)})
    s = run_episode(far).summary
    assert s["reason"] == "wrong_place" and s["goal_distance_m"] > MISSION_GOAL_RADIUS_M


def test_failed_episodes_still_report_the_true_distance(registry):
    class Fail(AceBehaviour):
        NAME = "fail"

        def update(self) -> Status:
            return Status.FAILURE

    s = run_episode(course_config(registry, tree=Fail("f"))).summary
    assert s["reason"] == "tree_failure"
    assert s["goal_distance_m"] == pytest.approx(math.hypot(6, 3), abs=1e-3)


# ----------------------------------------------------------- the goal point of a world --


def _tiny(**replace):
    from ace_bt.paths import data_dir

    return make_world(data_dir("worlds") / "tiny.yaml", **replace)


def test_mission_goal_on_a_sidewalk_is_the_place_itself():
    sim = Simulator(_tiny(), 0)
    assert sim.goal_point_world(course=False) == pytest.approx((26.0, 30.0))


def test_mission_goal_inside_a_building_is_the_nearest_open_sidewalk_point():
    # a place inside the north-east building (28..40 x 28..40): the nearest open sidewalk
    # point lies on its west or south face, 28 - 0.1 lattice
    sim = Simulator(_tiny(places={"Cafe": [29.0, 34.0]}), 0)
    x, y = sim.goal_point_world(course=False)
    assert x < 28.0 and x == pytest.approx(27.9, abs=0.11) and y == pytest.approx(34.0, abs=0.11)


def test_mission_goal_with_an_approach_uses_it():
    sim = Simulator(_tiny(places={"Cafe": {"at": [34, 34], "approach": [26, 33]}}), 0)
    assert sim.goal_point_world(course=False) == (26.0, 33.0)
    assert sim.spec.places["Cafe"] == (34.0, 34.0)


def test_course_goal_is_the_last_waypoint_and_none_without_a_course():
    sim = Simulator(_tiny(), 0)
    assert sim.goal_point_world(course=True) == (14.0, 4.0)
    assert sim.goal_distance(course=True) == pytest.approx(math.hypot(10.0, 10.0), abs=1e-6)
    assert Simulator(_tiny(course=None), 0).goal_distance(course=True) is None


def test_a_place_mapping_needs_at_and_names_a_bad_key():
    from ace_bt.errors import InputError

    with pytest.raises(InputError, match="at"):
        _tiny(places={"Cafe": {"approach": [26, 33]}})
    with pytest.raises(InputError, match="aproach"):
        _tiny(places={"Cafe": {"at": [26, 30], "aproach": [26, 33]}})


# ---------------------------------------------------- names from files name folders --


@pytest.mark.parametrize("name", ["../../etc", "a/b", "..", "/abs", "x\\y", "", "ok-name_1.2"])
def test_folder_names_never_leave_their_parent(tmp_path, name):
    from ace_bt.paths import folder_name

    safe = folder_name(name)
    assert safe and "/" not in safe and "\\" not in safe and not safe.startswith(".")
    assert (tmp_path / safe).resolve().parent == tmp_path.resolve()
    if name == "ok-name_1.2":
        assert safe == name


def test_a_sweep_with_hostile_names_plans_folders_under_out(tmp_path):
    from ace_bt.paths import data_dir
    from ace_bt.sweep import plan_jobs

    exp = tmp_path / "e.yaml"
    world = data_dir("worlds") / "tiny.yaml"
    exp.write_text(
        f"experiment: ../../escape\nworld: {world}\nseeds: [1]\n"
        "variants:\n  - {name: ../../../x}\n  - {name: a/b}\n"
    )
    out = tmp_path / "out"
    for job in plan_jobs(exp, out):
        assert out.resolve() in Path(job.out_dir).resolve().parents
