"""The simulated pedestrians and "excuse me" (issue 14, item 4): heard only under SPEC's HRI
rule, a standing person steps aside at most 0.6 m within 3 s, to the roomier side, staying on
the sidewalk; with a seeded probability below 1 unless the world forces it; no reply, and not
an interaction."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ace_bt.messages import Question, Utterance, VelocityCommand
from ace_bt.sim import Simulator, load_world
from ace_bt.sim.pedestrians import CrowdParams

STOP = VelocityCommand(0.0, 0.0)


def narrow(person=(18.0, 3.5), robot=(16.7, 3.5, 0.0), steps_aside=True, others=()):
    """A 3 m sidewalk (y 2-5) between a building (north) and the curb (south)."""
    ped = {"id": "p", "at": list(person), "knows": False}
    if steps_aside is not None:
        ped["steps_aside"] = steps_aside
    return load_world(
        {
            "world": "narrow",
            "bounds": [0, 0, 40, 10],
            "areas": [
                {"kind": "street", "height": 0.0, "polygon": [[0, 0], [40, 0], [40, 10], [0, 10]]},
                {
                    "kind": "sidewalk",
                    "height": 0.12,
                    "polygon": [[0, 2], [40, 2], [40, 5], [0, 5]],
                },
            ],
            "obstacles": [
                {"kind": "building", "polygon": [[0, 5], [40, 5], [40, 9], [0, 9]], "z": [0, 10]}
            ],
            "intersections": {"W": [1, 1], "E": [39, 1]},
            "streets": [["W", "E"]],
            "places": {"Cafe": [36, 3.5]},
            "robot": {"start": list(robot), "goal": "Cafe"},
            "pedestrians": [ped, *others],
        },
        source="test world",
    )


def excuse(sim: Simulator, seconds: float = 3.0) -> list:
    sim.say(Utterance(sim.time, Question.EXCUSE_ME))
    replies = []
    for _ in range(round(seconds / sim.dt)):
        replies += sim.step(STOP).replies
    return replies


def where(sim: Simulator, pid: str = "p") -> np.ndarray:
    return np.array(sim.pedestrian_poses_world()[pid][:2])


def test_a_standing_person_steps_aside_within_3_s_and_no_more_than_0_6_m():
    sim = Simulator(narrow(), 1)
    before = where(sim)
    replies = excuse(sim, 3.0)
    after = where(sim)
    moved = float(np.hypot(*(after - before)))
    assert replies == [], "no reply: excuse me is no question"
    assert 0.5 <= moved <= 0.6 + 1e-9
    assert abs(after[0] - before[0]) < 1e-6, "across the robot's way"
    assert 2.0 + 0.35 <= after[1] <= 5.0 - 0.35, "on the sidewalk, clear of the building"
    events = [e["event"] for e in sim.drain_events()]
    assert events[:2] == ["pedestrian_heard", "pedestrian_stepping_aside"]
    assert "pedestrian_stood_aside" in events
    assert sim.stats()["interactions"] == 0, "not a request for help"
    for _ in range(100):  # and stays there
        sim.step(STOP)
    assert np.allclose(where(sim), after)


def test_the_roomier_side_wins():
    # 0.7 m from the building: the room lies towards the curb
    sim = Simulator(narrow(person=(18.0, 4.3), robot=(16.7, 4.3, 0.0)), 1)
    excuse(sim)
    assert where(sim)[1] == pytest.approx(4.3 - 0.6)


@pytest.mark.parametrize(
    ("robot", "why"),
    [((15.5, 3.5, 0.0), "1.85 m edge to edge"), ((16.7, 3.5, 180.0), "facing away")],
)
def test_heard_only_under_the_hri_rule(robot, why):
    sim = Simulator(narrow(robot=robot), 1)
    before = where(sim)
    excuse(sim)
    assert np.allclose(where(sim), before), why
    assert [e["event"] for e in sim.drain_events()] == ["utterance_unheard"]


def test_not_heard_while_moving():
    sim = Simulator(narrow(robot=(16.3, 3.5, 0.0)), 1)
    for _ in range(8):
        sim.step(VelocityCommand(0.2, 0.0))
    before = where(sim)
    sim.say(Utterance(sim.time, Question.EXCUSE_ME))
    for _ in range(40):
        sim.step(STOP)
    assert np.allclose(where(sim), before)


def test_an_unwilling_person_stays_and_a_willing_one_steps_aside_once():
    sim = Simulator(narrow(steps_aside=False), 1)
    before = where(sim)
    excuse(sim)
    assert np.allclose(where(sim), before)
    stayed = [e for e in sim.drain_events() if e["event"] == "pedestrian_stayed"]
    assert [e["why"] for e in stayed] == ["unwilling"]
    sim = Simulator(narrow(), 1)
    excuse(sim)
    once = where(sim)
    sim.drain_events()
    excuse(sim)
    assert np.allclose(where(sim), once)
    stayed = [e for e in sim.drain_events() if e["event"] == "pedestrian_stayed"]
    assert [e["why"] for e in stayed] == ["stepped_aside_already"]


def test_other_people_count_as_obstacles():
    # 0.7 m from the building, and another person 0.85 m towards the curb: 0.35 m of room
    # towards the building (then 0.35 m from its wall), 0.2 m towards the other person
    other = {"id": "q", "at": [18.0, 3.45], "knows": False, "steps_aside": False}
    sim = Simulator(narrow(person=(18.0, 4.3), robot=(16.7, 4.3, 0.0), others=[other]), 1)
    excuse(sim)
    x, y = where(sim)
    assert x == pytest.approx(18.0) and 4.6 - 1e-9 <= y <= 4.65 + 1e-9  # to the 5 cm lattice
    assert float(np.hypot(*(where(sim) - where(sim, "q")))) - 0.5 >= 0.1


def test_willingness_is_drawn_per_person_from_the_seed_with_probability_below_1():
    p = CrowdParams().step_aside_p
    assert 0.0 < p < 1.0

    def willing(seed: int) -> bool:
        return Simulator(narrow(steps_aside=None), seed).crowd.peds[0].steps_aside

    draws = [willing(s) for s in range(40)]
    assert draws == [willing(s) for s in range(40)], "the same seed, the same person"
    assert 0 < sum(draws) < 40, "some do, some do not"
    assert abs(sum(draws) / 40 - p) < 0.25
    assert all(Simulator(narrow(steps_aside=True), s).crowd.peds[0].steps_aside for s in range(5))


def test_asking_for_help_after_excuse_me_counts_one_interaction():
    sim = Simulator(narrow(steps_aside=False), 1)
    excuse(sim)
    assert sim.stats()["interactions"] == 0
    sim.say(Utterance(sim.time, Question.HELP))
    for _ in range(20):
        sim.step(STOP)
    assert sim.stats()["interactions"] == 1
    assert math.isfinite(sim.person_distance())
