"""A person standing in the middle of a 3 m sidewalk (buildings on one side, the curb on the
other) on the course (issue 14, item 4), written the way a user would (ace_bt.testing).

Before: the navigator planned round every standing person with a 0.75 m disc, which leaves no
way past on a 3 m sidewalk: `path_invalid: person`, the long way round, lost sight of the
person, back again (this world, the code before, seeds 1 and 2: time_limit at 60 s with 10
and 11 paths replaced, never nearer the person than 2.3 m). Now the robot stops at talking
distance facing them, says "excuse me", waits, and passes: with the comfortable gap when they
stepped aside, else slower and closer (the gap shrinks with the room beside them, never to
contact). A person is never the cause of more than two replaced paths (no back and forth).

The course tree and the default plugins, except SLAM (ground_truth: this is about people,
not the map), with the traversability stage finding the curb.
"""

from __future__ import annotations

import itertools
import math

import pytest

STAGES = {"slam": "ground_truth"}
PERSON = (13.0, 3.5)  # the middle of the sidewalk (y 2-5)
COURSE_END = 25.0


def narrow_sidewalk(steps_aside: bool, width: float = 3.0) -> dict:
    top = 2.0 + width
    mid = 2.0 + width / 2.0
    return {
        "world": "narrow-sidewalk",
        "bounds": [0, 0, 30, 10],
        "areas": [
            {"kind": "street", "height": 0.0, "polygon": [[0, 0], [30, 0], [30, 10], [0, 10]]},
            {"kind": "sidewalk", "height": 0.12, "polygon": [[0, 2], [30, 2], [30, top], [0, top]]},
        ],
        "obstacles": [
            {"kind": "building", "polygon": [[0, top], [30, top], [30, 9], [0, 9]], "z": [0, 10]},
        ],
        "intersections": {"W": [1, 1], "E": [29, 1]},
        "streets": [["W", "E"]],
        "places": {"Cafe": [COURSE_END, mid]},
        "robot": {"start": [3, mid, 0], "goal": "Cafe"},
        "course": [[3, mid], [COURSE_END, mid]],
        "pedestrians": [
            {"id": "p", "at": [PERSON[0], mid], "knows": False, "steps_aside": steps_aside}
        ],
    }


def run(ace_world, ace_episode, steps_aside: bool, seed: int):
    world = ace_world(narrow_sidewalk(steps_aside))
    return ace_episode(world, course=True, stages=STAGES, time_limit_s=60.0, seed=seed)


def passed_cleanly(res) -> None:
    s = res.summary
    assert s["success"] and s["reason"] == "goal_reached", s["reason"]
    assert s["sim_time_s"] <= 60.0
    assert s["collisions"] == 0
    assert s["min_person_distance_m"] > 0.1, "no contact with the person"
    assert s["replans_per_person_max"] <= 2, s["replans_per_person"]
    assert s["interactions"] == 0, '"excuse me" is no request for help'
    res.events.assert_order(
        lambda e: e["type"] == "dialogue" and e.get("question") == "excuse_me",
        lambda e: e["type"] == "sim" and e.get("event") == "pedestrian_heard",
    )


def speeds_on_the_way_past(res, xy: tuple[float, float], within: float) -> list[float]:
    """True speeds (m/s, from the 1 Hz ticks) while the robot's centre was within ``within``
    of ``xy`` and not yet past it along the sidewalk (+x; the map frame is the world frame
    shifted by the start)."""
    ticks = res.events.of("tick")
    px, py = xy[0] - 3.0, xy[1] - 3.5
    out = []
    for a, b in itertools.pairwise(ticks):
        (xa, ya), (xb, yb) = a["true"][:2], b["true"][:2]
        if math.hypot(xa - px, ya - py) < within and xb < px:
            out.append(math.hypot(xb - xa, yb - ya) / (b["t"] - a["t"]))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_a_person_who_steps_aside_is_passed_with_the_comfortable_gap(ace_world, ace_episode, seed):
    res = run(ace_world, ace_episode, True, seed)
    passed_cleanly(res)
    res.events.assert_order(
        lambda e: e["type"] == "sim" and e.get("event") == "pedestrian_stepping_aside",
        lambda e: e["type"] == "sim" and e.get("event") == "pedestrian_stood_aside",
    )
    assert res.summary["min_person_distance_m"] > 0.45


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_a_person_who_does_not_step_aside_is_passed_slower_and_closer(ace_world, ace_episode, seed):
    res = run(ace_world, ace_episode, False, seed)
    passed_cleanly(res)
    assert res.events.of("sim", event="pedestrian_stayed")
    assert res.summary["min_person_distance_m"] < 0.45, "closer than where there is room"
    beside = speeds_on_the_way_past(res, PERSON, 1.5)
    assert beside and max(beside) <= 0.45, beside


@pytest.mark.slow
def test_no_way_past_a_person_who_stays_on_a_2_4m_sidewalk_and_no_squeezing(ace_world, ace_episode):
    """The documented outcome where passing is impossible: 2.4 m leave 0.95 m beside a person
    in the middle, less than the robot's 0.8 m with the least gap to them and to the curb. It
    asks, they stay; navigation keeps planning round them (this world has no other way: the
    robot tries the way back, finds the sidewalk's end and stops; in a city, the long way round
    the block). It never squeezes past against the curb (before this rule: a curb contact), and
    they cause at most two replaced paths."""
    world = ace_world(narrow_sidewalk(False, width=2.4))
    res = ace_episode(world, course=True, stages=STAGES, time_limit_s=45.0, seed=1)
    s = res.summary
    assert not s["success"] and s["reason"] in ("time_limit", "stuck")
    assert s["collisions"] == 0
    assert s["min_person_distance_m"] > 0.5
    assert s["replans_per_person_max"] <= 2, s["replans_per_person"]
    assert res.events.of("sim", event="pedestrian_stayed")
