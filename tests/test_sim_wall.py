"""The information wall: world data raises outside the simulator while enforced."""

from __future__ import annotations

import pytest

from ace_bt.messages import Question, Utterance, VelocityCommand
from ace_bt.paths import default_file
from ace_bt.sim import Simulator, WallViolation, draw_world, enforce, load_world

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


@pytest.mark.parametrize("field", GUARDED)
def test_guarded_fields_raise_outside_the_simulator(field):
    spec = load_world(default_file("worlds", "tiny.yaml"))
    getattr(spec, field)  # fine without the wall
    with enforce(), pytest.raises(WallViolation, match=field):
        getattr(spec, field)


def test_the_simulator_and_its_oracle_work_behind_the_wall():
    spec = load_world(default_file("worlds", "tiny.yaml"))
    with enforce():
        sim = Simulator(spec, 1)
        for _ in range(10):
            frame = sim.step(VelocityCommand(0.5, 0.1))
        sim.say(Utterance(sim.time, Question.DIRECTION, spec.goal_name))
        assert frame.scan is not None and frame.cloud is not None
        assert spec.name == "tiny" and spec.goal_name == "Cafe"  # public fields stay readable
        assert sim.course_in_map_frame()[0] == pytest.approx((0.0, 0.0))
        assert sim.truth_raster(0.2).observed.all()
        assert sim.oracle.true_pose().x == pytest.approx(sim.true_pose_map().x)
        assert sim.oracle.truth_grid(0.2).prob.max() == 1.0
        assert sim.clearance() > 0 and sim.person_distance() > 0
        sim.stats()
        sim.drain_events()
        with pytest.raises(WallViolation):
            sim.spec.obstacles  # noqa: B018 - the spec reached through the simulator too
    assert len(spec.obstacles) == 7


def test_worlds_load_and_draw_while_the_wall_is_enforced(tmp_path):
    with enforce():
        spec = load_world(default_file("worlds", "tiny.yaml"))
        draw_world(spec, tmp_path / "w.png")
        with pytest.raises(WallViolation):
            spec.areas  # noqa: B018
