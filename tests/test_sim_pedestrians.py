"""Pedestrians as bodies: contacts are collisions, walkers give way, the oracle's truth."""

from __future__ import annotations

import numpy as np
import pytest

from ace_bt.messages import VelocityCommand
from ace_bt.paths import default_file
from ace_bt.sim import Simulator, load_world
from ace_bt.yamlio import load_yaml

TINY = default_file("worlds", "tiny.yaml")


def tiny_with(start, pedestrians):
    doc = load_yaml(TINY)
    doc["robot"]["start"] = list(start)
    doc["pedestrians"] = pedestrians
    return load_world(doc, source=str(TINY))


def test_driving_into_a_pedestrian_is_a_collision_with_her_name():
    sim = Simulator(tiny_with((14, 9, 90), [{"id": "anna", "at": [14, 12]}]), 0)
    for _ in range(120):
        sim.step(VelocityCommand(0.6, 0.0))
    assert [c["with"] for c in sim.collisions][:1] == ["pedestrian:anna"]
    assert sim.person_distance() < 0.05
    assert sim.true_pose_world().y < 12 - 0.25 - 0.4 + 0.1  # she does not let it through


def test_walker_waits_for_the_robot_in_her_way_and_walks_on_after():
    walker = {
        "id": "wim",
        "at": [14, 4],
        "walk": {"path": [[14, 4], [14, 13]], "speed": 1.0, "loop": False},
    }
    sim = Simulator(tiny_with((14, 9, 90), [walker]), 0)
    gaps = []
    for _ in range(100):  # the robot stands in the middle of her path for 5 s
        sim.step(VelocityCommand(0.0, 0.0))
        gaps.append(sim.person_distance())
    assert min(gaps) >= 0.5  # she keeps clear (gap 0.6 m, looking ahead)
    y_waiting = sim.crowd.peds[0].xy[1]
    assert y_waiting < 9 - 1.0
    assert sim.collisions == []


def test_two_walkers_do_not_walk_into_each_other():
    # head on along the same line: both bear right and pass
    a = {"id": "a", "at": [13, 2], "walk": {"path": [[13, 2], [13, 11]], "loop": False}}
    b = {"id": "b", "at": [13, 11], "walk": {"path": [[13, 11], [13, 2]], "loop": False}}
    sim = Simulator(tiny_with((4, 14, 0), [a, b]), 0)
    closest = np.inf
    for _ in range(300):
        sim.step(VelocityCommand(0.0, 0.0))
        p = sim.crowd.states()
        closest = min(closest, float(np.hypot(*(p[0, :2] - p[1, :2]))) - 0.5)
    assert closest >= 0.25  # edge to edge
    assert p[0, :2] == pytest.approx([13, 11]) and p[1, :2] == pytest.approx([13, 2])


def test_oracle_points_traversable_in_the_map_frame():
    sim = Simulator(load_world(TINY), 0)  # start (4, 14, 0): map = world - (4, 14)
    pts = np.array(
        [
            [0.0, 0.0, 0.0],  # the start
            [0.0, -9.0, 0.0],  # inside the building at (4, 5)
            [4.0, -1.4, 0.0],  # on the bench at (8, 12.6)
            [0.0, 6.0, 0.0],  # the street at (4, 20), reachable over the ramps
            [2.0, 3.2, 0.0],  # inside the car at (6, 17.2)
        ]
    )
    assert sim.oracle.points_traversable(pts).tolist() == [True, False, False, True, False]
