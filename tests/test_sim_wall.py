"""The information wall: world data and the simulator's truth raise outside their sides
(the simulator, the runner's measurement side, the ground_truth oracle) while enforced."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from ace_bt.messages import Question, Utterance, VelocityCommand
from ace_bt.paths import default_file
from ace_bt.sim import Simulator, WallViolation, draw_world, enforce, load_world, wall
from ace_bt.sim.oracle import SimOracle

GUARDED = (
    "areas",
    "obstacles",
    "intersections",
    "streets",
    "places",
    "pedestrians",
    "course",
    "robot_start",
)

TRUTH = {
    "true_pose_world": (),
    "true_pose_map": (),
    "clearance": (),
    "person_distance": (),
    "truth_raster": (0.5,),
    "goal_point_world": (True,),
    "goal_distance": (False,),
    "pedestrian_poses_world": (),
    "pedestrian_near": ((0.0, 0.0), 0.6),
    "stats": (),
    "drain_events": (),
    "collisions": None,  # properties
    "oracle": None,
}
"""Every Simulator member returning world truth, with the arguments of a call."""

NOT_TRUTH = {"step", "say", "course_in_map_frame"}
"""Public Simulator members that are not truth: the robot's actuators and course mode's
instruction (``/course``)."""


def _read(sim: Simulator, name: str):
    args = TRUTH[name]
    member = getattr(sim, name)
    return member if args is None else member(*args)


@pytest.fixture(scope="module")
def sim() -> Simulator:
    sim = Simulator(load_world(default_file("worlds", "tiny.yaml")), 1)
    for _ in range(5):
        sim.step(VelocityCommand(0.5, 0.1))
    return sim


@pytest.mark.parametrize("field", GUARDED)
def test_guarded_fields_raise_outside_the_simulator(field):
    spec = load_world(default_file("worlds", "tiny.yaml"))
    getattr(spec, field)  # fine without the wall
    with enforce(), pytest.raises(WallViolation, match=field):
        getattr(spec, field)


def test_every_public_simulator_member_is_truth_or_listed_as_not():
    public = {
        name
        for name, attr in inspect.getmembers(Simulator)
        if not name.startswith("_") and (callable(attr) or isinstance(attr, property))
    }
    guarded = {name for name in public if wall.is_truth(getattr(Simulator, name))}
    assert guarded == set(TRUTH), "mark truth with @wall.truth and list it in TRUTH"
    assert public - guarded == NOT_TRUTH


@pytest.mark.parametrize("name", sorted(TRUTH))
def test_truth_raises_outside_and_works_on_the_measurement_side(sim, name):
    _read(sim, name)  # fine without the wall
    with enforce():
        with pytest.raises(WallViolation, match=name):
            _read(sim, name)
        with wall.measuring():
            _read(sim, name)
        with pytest.raises(WallViolation):  # the side ends with its block
            _read(sim, name)


def test_measuring_as_a_decorator_and_after_an_exception(sim):
    @wall.measuring()
    def metric() -> float:
        return sim.clearance()

    with enforce():
        assert metric() > 0.0
        with pytest.raises(KeyError), wall.measuring():
            raise KeyError("a metric failed")
        with pytest.raises(WallViolation):
            sim.clearance()


def test_the_simulator_reads_its_own_truth_behind_the_wall():
    spec = load_world(default_file("worlds", "tiny.yaml"))
    with enforce():
        sim = Simulator(spec, 1)
        for _ in range(10):
            frame = sim.step(VelocityCommand(0.5, 0.1))  # steps use the true pose inside
        sim.say(Utterance(sim.time, Question.DIRECTION, spec.goal_name))
        assert frame.scan is not None and frame.cloud is not None
        assert spec.name == "tiny" and spec.goal_name == "Cafe"  # public fields stay readable
        assert sim.course_in_map_frame()[0] == pytest.approx((0.0, 0.0))  # the instruction
        with pytest.raises(WallViolation):
            sim.spec.obstacles  # noqa: B018 - the spec reached through the simulator too
        with wall.measuring():
            assert sim.true_pose_map().x > 0.03  # true_pose_map calls true_pose_world inside
    assert len(spec.obstacles) == 7


def test_the_oracle_is_the_permission(sim):
    with enforce():
        with pytest.raises(WallViolation, match="oracle"):
            sim.oracle  # noqa: B018
        with pytest.raises(WallViolation, match="SimOracle"):
            SimOracle(sim)  # not made around Simulator.oracle either
        with wall.measuring():
            oracle = sim.oracle
            true = sim.true_pose_map()
        # a ground_truth plugin holds it and calls it from the robot's side
        assert oracle.true_pose().x == pytest.approx(true.x)
        assert oracle.truth_grid(0.2).prob.max() == 1.0
        assert oracle.points_traversable(np.array([[0.0, 0.0, 0.0]])).tolist() == [True]
        with pytest.raises(WallViolation):
            sim.true_pose_map()  # holding the oracle does not open the simulator


def test_worlds_load_and_draw_while_the_wall_is_enforced(tmp_path):
    with enforce():
        spec = load_world(default_file("worlds", "tiny.yaml"))
        draw_world(spec, tmp_path / "w.png")
        with pytest.raises(WallViolation):
            spec.areas  # noqa: B018
