"""The driven route graph relaxed as a mass-spring system (ALGORITHMS §8)."""

from __future__ import annotations

import math

import numpy as np

from ace_bt.geometry import Pose2D
from ace_bt.messages import Turn
from ace_bt.mission import Answer, RouteGraph
from ace_bt.mission.relax import relax

TRUTH = {"N1": (40.0, 0.0), "N2": (40.0, 50.0), "N3": (90.0, 50.0)}
CROSS = (0.0, math.pi / 2, math.pi, -math.pi / 2)


def driven_graph(odometry_frame: Pose2D) -> RouteGraph:
    """S → N1 → N2 → N3 driven with exact odometry expressed in ``odometry_frame`` (its pose
    in the map frame); N1 and N3 matched to detections, N2 reached unseen and estimated 5 m
    off."""
    g = RouteGraph()
    res = g.add_answer(Answer(Pose2D(0, 0, 0), 0.0, (Turn.LEFT, Turn.RIGHT, Turn.LEFT), 0.0))
    to_odom = odometry_frame.inverse()
    corners = [(0.0, 0.0), TRUTH["N1"], TRUTH["N2"], TRUTH["N3"]]
    for k, edge in enumerate(res.edges[:3]):
        a, b = np.array(corners[k]), np.array(corners[k + 1])
        th = math.atan2(*(b - a)[::-1])
        odo = [to_odom.compose(Pose2D(*(a + (b - a) * s), th)) for s in np.linspace(0, 1, 11)]
        g.begin_edge(edge, odo[0], 10.0 * k)
        for pose in odo[1:]:
            g.record_odometry(pose)
        if edge[1] != "N2":
            g.make_metric(edge[1], TRUTH[edge[1]], 0.2, CROSS, 20, 10.0 * k + 5)
        estimate = (44.0, 47.0) if edge[1] == "N2" else TRUTH[edge[1]]
        g.mark_traversed(10.0 * k + 6, Pose2D(*estimate, th))
    return g


def test_relaxation_places_an_unseen_node_between_the_matched_ones():
    for frame in (Pose2D(0, 0, 0), Pose2D(-3.0, 7.0, math.radians(25))):
        g = driven_graph(frame)
        assert not g.nodes["N2"].metric and math.dist(g.position("N2"), TRUTH["N2"]) == 5.0
        r = relax(g)
        assert set(r.positions) == {"S", "N1", "N2", "N3"}
        assert math.dist(r.positions["N2"], TRUTH["N2"]) < 0.3
        for node in ("S", "N1", "N3"):
            assert math.dist(r.positions[node], g.position(node)) < 0.2
        assert r.energy_after < 0.01 * r.energy_before
        assert math.dist(g.position("N2"), TRUTH["N2"]) == 5.0  # the graph is unchanged


def test_nothing_driven_nothing_to_relax():
    r = relax(RouteGraph())
    assert r.positions == {} and r.energy_after == 0.0
