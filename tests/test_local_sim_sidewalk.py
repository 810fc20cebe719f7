"""dynamic_window in the real simulator (slow): a sidewalk with people crossing the robot's
way and walking towards it; the whole default perception pipeline, the course tree."""

from __future__ import annotations

import pytest

SIDEWALK = {
    "world": "sidewalk",
    "bounds": [0, 0, 40, 14],
    "areas": [
        {"kind": "street", "height": 0.0, "polygon": [[0, 0], [40, 0], [40, 14], [0, 14]]},
        {"kind": "sidewalk", "height": 0.12, "polygon": [[0, 2], [40, 2], [40, 10], [0, 10]]},
    ],
    "obstacles": [
        {"kind": "building", "polygon": [[0, 10], [40, 10], [40, 14], [0, 14]], "z": [0, 10]},
        {"kind": "pole", "circle": [12, 2.6, 0.08], "z": [0, 4]},
    ],
    "intersections": {"W": [1, 1], "E": [39, 1]},
    "streets": [["W", "E"]],
    "places": {"Cafe": [36, 6]},
    "robot": {"start": [3, 6, 0], "goal": "Cafe"},
    "course": [[3, 6], [36, 6]],
    "pedestrians": [
        # across the robot's way, to and fro (a shop door at the facade, the curb)
        {
            "id": "c1",
            "at": [12, 9.3],
            "walk": {"path": [[12, 9.3], [12, 2.8]], "speed": 1.0, "loop": True},
            "knows": False,
        },
        {
            "id": "c2",
            "at": [22, 2.8],
            "walk": {"path": [[22, 2.8], [22, 9.3]], "speed": 1.2, "loop": True},
            "knows": False,
        },
        # towards the robot, keeping to their right
        {
            "id": "t1",
            "at": [34, 4.2],
            "walk": {"path": [[34, 4.2], [4, 4.2]], "speed": 1.1},
            "knows": False,
        },
        {
            "id": "t2",
            "at": [38, 8.0],
            "walk": {"path": [[38, 8.0], [4, 8.0]], "speed": 1.3},
            "knows": False,
        },
    ],
}


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2, 7])
def test_sidewalk_course_in_the_simulator(seed: int) -> None:
    """Arrives without collisions. The margins are looser than in the harness test: people
    come in from the side outside the camera's field of view, so for a while they are laser
    points (0.2 m margin) and not tracks (0.5 m); the simulated people wait for a robot in
    their way only once they are within 0.6 m of it.

    Issue 5: people crossing the robot's way left trails of occupied cells in the fused grid
    that walled the stopped robot in (seed 0 ended 'stuck' after 45 s). Now g^b refreshes
    while the robot stands (rbpf_grid) and g^t forgets (plugins/traversability/
    counting_grid.py: bounded evidence, and rays passing where a person was hit clear it).
    Measured, seeds 0-9: all arrive in 38-60 s, 0.23 m or more from people; with g^b's
    refresh alone (g^t counting for ever) they take 55-92 s, seed 7 ends 'stuck', seeds 6
    and 8 come within 0.2 m of a person, seed 9 takes 92 s (hence seed 7 here).
    """
    from ace_bt.testing import run_test_episode

    res = run_test_episode(
        SIDEWALK, course=True, stages={"local": "dynamic_window"}, time_limit_s=120.0, seed=seed
    )
    s = res.summary
    assert s["success"] and s["reason"] == "goal_reached"
    assert s["sim_time_s"] < 90.0
    assert s["collisions"] == 0
    assert s["min_clearance_m"] >= 0.1
    assert s["min_person_distance_m"] >= 0.2
    assert s["min_person_distance_m"] < 3.0  # people did come near


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 7])
def test_sidewalk_course_in_the_simulator_cost_to_go(seed: int) -> None:
    """The same course with dynamic_window's cost_to_go design (issue 14): arrives without
    collisions, keeping a gap to people (graded there, hard only within 0.1 m)."""
    from ace_bt.testing import run_test_episode

    res = run_test_episode(
        SIDEWALK,
        course=True,
        stages={"local": "dynamic_window"},
        params={"dynamic_window": {"design": "cost_to_go"}},
        time_limit_s=120.0,
        seed=seed,
    )
    s = res.summary
    assert s["success"] and s["reason"] == "goal_reached"
    assert s["sim_time_s"] < 90.0
    assert s["collisions"] == 0
    assert s["min_clearance_m"] >= 0.1
    assert s["min_person_distance_m"] >= 0.1
