"""Matching anonymous intersection detections to route nodes, with the simulator's own detector
(its miss rate and noise on) on a synthetic route of four intersections and a side junction."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pytest

from ace_bt.geometry import Pose2D
from ace_bt.messages import IntersectionDetection, Turn
from ace_bt.mission import GOAL, START, Answer, IntersectionMatcher, MatchParams, RouteGraph
from ace_bt.mission.matching import merge_bearings
from ace_bt.sim.detectors import Vision, VisionParams
from ace_bt.sim.ground import Ground
from ace_bt.sim.spec import Area

HALF = 3.5  # carriageway half-width (m)
BIAS_STEP = 0.002  # random walk of the pose estimate per 0.1 s (m)

# The route: east to J1, left to J2, right to J3, left towards the goal, where the described
# route runs out at J4. X is a T-junction of a street network west of the J1–J2 street, seen
# from the sidewalk while driving north: on no street of the route.
JUNCTIONS = {
    "J1": (40.0, 5.0),
    "J2": (40.0, 55.0),
    "J3": (90.0, 55.0),
    "J4": (90.0, 100.0),
    "X": (31.0, 30.0),
}
STREETS = [  # (x0, y0, x1, y1) centre lines
    (-20.0, 5.0, 60.0, 5.0),
    (40.0, -20.0, 40.0, 80.0),
    (20.0, 55.0, 110.0, 55.0),
    (90.0, 30.0, 90.0, 110.0),
    (60.0, 100.0, 120.0, 100.0),
    (15.0, 30.0, 33.0, 30.0),  # X's street, ending short of the J1–J2 carriageway
    (31.0, 30.0, 31.0, 45.0),  # X's stem, north only
]
PATH = [(0.0, 0.0), (36.0, 0.0), (36.0, 51.0), (86.0, 51.0), (86.0, 96.0)]
ROUTE = ["J1", "J2", "J3"]


def street_area(x0: float, y0: float, x1: float, y1: float) -> Area:
    if y0 == y1:
        lo, hi = min(x0, x1), max(x0, x1)
        poly = [(lo, y0 - HALF), (hi, y0 - HALF), (hi, y0 + HALF), (lo, y0 + HALF)]
    else:
        lo, hi = min(y0, y1), max(y0, y1)
        poly = [(x0 - HALF, lo), (x0 + HALF, lo), (x0 + HALF, hi), (x0 - HALF, hi)]
    return Area("street", np.array(poly, dtype=float), 0.0)


def vision(seed: int) -> Vision:
    """The simulator's detector over a ground of street areas (no laser scene is needed for
    intersections)."""
    ground = Ground(tuple(street_area(*s) for s in STREETS))
    return Vision(
        VisionParams(),
        ground,
        None,
        JUNCTIONS,
        ("Cafe", (86.0, 130.0)),
        np.random.default_rng(seed),
    )  # type: ignore[arg-type]


def poses(step: float = 0.1):
    """The robot's true pose along PATH at 1 m/s (one pose per 0.1 s vision frame), with the
    index of the corner just reached (or None)."""
    for k in range(len(PATH) - 1):
        a, b = np.array(PATH[k]), np.array(PATH[k + 1])
        th = math.atan2(*(b - a)[::-1])
        n = int(np.hypot(*(b - a)) / step)
        for i in range(n):
            p = a + (b - a) * (i / n)
            yield Pose2D(float(p[0]), float(p[1]), th), (k if i == 0 and k > 0 else None)
    yield Pose2D(*PATH[-1], th), len(PATH) - 1


def truth_of(det: IntersectionDetection, pose: Pose2D) -> str:
    xy = pose.transform_points(np.array([det.position]))[0]
    return min(JUNCTIONS, key=lambda j: math.dist(JUNCTIONS[j], xy))


@dataclass
class Drive:
    graph: RouteGraph
    nodes: dict[str, str]  # junction -> route node
    attributed: list[tuple[str, str, str]]  # (truth, node or candidate, reason)
    seen: set[str]
    rejected_x: list[str]


@functools.cache
def drive(seed: int) -> Drive:
    rng = np.random.default_rng(1000 + seed)
    det = vision(seed)
    graph = RouteGraph()
    bearing = math.atan2(5.0, 40.0)  # a person at the start points at J1
    res = graph.add_answer(
        Answer(Pose2D(0.0, 0.0, 0.0), bearing, (Turn.LEFT, Turn.RIGHT, Turn.LEFT), 0.0)
    )
    nodes = dict(zip(ROUTE, res.nodes, strict=True))
    matcher = IntersectionMatcher(graph)
    heading_bias = rng.normal(0.0, math.radians(0.5))
    bias = np.zeros(2)
    out = Drive(graph, nodes, [], set(), [])
    t = 0.0
    graph.begin_edge(graph.next_edge().key, Pose2D(0, 0, 0), t)
    for truth, corner in poses():
        t += 0.1
        bias += rng.normal(0.0, BIAS_STEP, 2)
        est = Pose2D(truth.x + bias[0], truth.y + bias[1], truth.theta + heading_bias)
        if corner is not None:  # reached the corner of a route intersection: turn there
            graph.mark_traversed(t, est)
            nxt = graph.next_edge()
            if nxt is None:
                break
            graph.begin_edge(nxt.key, truth, t)
        graph.record_odometry(truth)
        d = det.intersection(t, tuple(truth), 0.0)
        if d is None:
            continue
        who = truth_of(d, truth)
        out.seen.add(who)
        r = matcher.update(d, est, t)
        if r.node is not None or r.candidate is not None:
            out.attributed.append((who, r.node or r.candidate, r.reason))
        if who == "X":
            out.rejected_x.append(r.reason)
    return out


def test_detector_parameters_match_the_datasheet():
    v, m = VisionParams(), MatchParams()
    assert (m.detection_sigma, m.bearing_sigma_deg, m.detector_range) == (
        v.intersection_sigma,
        v.bearing_sigma_deg,
        v.intersection_range,
    )


def test_route_nodes_become_metric_near_truth_with_misses_and_noise():
    errors, missed, exhausted = [], 0, 0
    for seed in range(12):
        run = drive(seed)
        g = run.graph
        for junction, node in run.nodes.items():
            n = g.nodes[node]
            if junction not in run.seen:  # the detector missed this whole pass
                missed += 1
                assert not n.metric
                continue
            assert n.metric, (seed, junction)
            assert g.node_certainty(node) == 1.0
            errors.append(math.dist(n.xy, JUNCTIONS[junction]))
        # J4 is where the described route ran out: a new metric node, nothing beyond it.
        if "J4" in run.seen:
            j4 = [k for k in g.ids if k not in (START, GOAL, *run.nodes.values())]
            assert len(j4) == 1 and math.dist(g.nodes[j4[0]].xy, JUNCTIONS["J4"]) < 0.5
            assert g.exhausted
            exhausted += 1
    assert max(errors) < 0.5, max(errors)
    assert np.mean(errors) < 0.25
    assert missed <= 6 and exhausted >= 8  # p 0.1 per pass: about 4 of 48 passes missed


def test_no_detection_is_given_to_the_wrong_node():
    x_seen = 0
    for seed in range(12):
        run = drive(seed)
        expected = dict(run.nodes)
        for truth, node, _reason in run.attributed:
            if node in run.graph.nodes and node not in run.nodes.values():
                continue  # J4, found on the goal leg
            if node == GOAL:
                assert truth == "J4"
                continue
            assert truth in expected and expected[truth] == node, (seed, truth, node)
        if run.rejected_x:
            x_seen += 1
            assert set(run.rejected_x) <= {"position", "arrival_bearing"}
    assert x_seen >= 8  # the side junction was in view on most drives


def test_merge_bearings_keeps_streets_seen_in_most_detections():
    rng = np.random.default_rng(3)
    streets = [0.0, math.pi / 2, math.pi]
    dets = [tuple(s + rng.normal(0, math.radians(5)) for s in streets) for _ in range(20)]
    dets.append((-math.pi / 2,))  # one spurious street
    merged = merge_bearings(dets, math.radians(20))
    assert len(merged) == 3
    for want in streets:
        assert min(abs(math.remainder(got - want, 2 * math.pi)) for got in merged) < 0.07


# -- the gates one at a time ---------------------------------------------------------------


def one_leg_graph() -> tuple[RouteGraph, IntersectionMatcher]:
    """From the start, a person points east at an intersection, then right."""
    g = RouteGraph()
    g.add_answer(Answer(Pose2D(0, 0, 0), 0.0, (Turn.RIGHT,), 0.0))
    g.begin_edge(("S", "N1"), Pose2D(0, 0, 0), 0.0)
    return g, IntersectionMatcher(g)


CROSS = (0.0, math.pi / 2, math.pi, -math.pi / 2)


def detections(g, m, xy, bearings, n=6, t0=1.0):
    """Feed ``n`` identical detections seen from a robot 6 m before ``xy``, heading east."""
    pose = Pose2D(xy[0] - 6.0, xy[1], 0.0)
    g.record_odometry(pose)
    local = pose.inverse_transform_points(np.array([xy]))[0]
    det = IntersectionDetection(0.0, (float(local[0]), float(local[1])), bearings)
    return [m.update(det, pose, t0 + 0.1 * k) for k in range(n)]


@pytest.mark.parametrize(
    ("xy", "bearings", "reason"),
    [
        ((30.0, 12.0), CROSS, "position"),  # far off the ray
        ((30.0, 0.5), (0.0, math.pi / 2), "arrival_bearing"),  # no street back west
        ((30.0, 0.5), (math.pi, math.pi / 2), "turn_bearing"),  # no street to the right
        ((-8.0, 0.0), CROSS, "behind"),
        ((3.0, 0.5), CROSS, "behind"),  # the intersection the person stood at, not the next
    ],
)
def test_each_gate_rejects(xy, bearings, reason):
    g, m = one_leg_graph()
    rs = detections(g, m, xy, bearings)
    assert {r.reason for r in rs} == {reason}
    assert not g.nodes["N1"].metric


def test_gated_detections_make_the_node_metric_and_snap_the_next_leg():
    g, m = one_leg_graph()
    rs = detections(g, m, (30.0, 0.5), CROSS, n=5)
    assert [r.reason for r in rs] == ["candidate"] * 4 + ["metric"]
    n = g.nodes["N1"]
    assert n.metric and math.dist(n.xy, (30.0, 0.5)) < 1e-6
    assert g.edges[("N1", "G")].bearing == pytest.approx(-math.pi / 2, abs=1e-9)
    more = detections(g, m, (30.0, 0.5), CROSS, n=3, t0=2.0)
    assert {r.reason for r in more} == {"merged"} and {r.node for r in more} == {"N1"}


def test_a_revisited_intersection_is_merged_with_its_node():
    """Sent back along a driven street (and sure of it), the robot sees N1 again: the new node
    the answer made is N1, and further detections refine N1."""
    rng = np.random.default_rng(5)
    g = RouteGraph()
    res = g.add_answer(Answer(Pose2D(0, 0, 0), 0.0, (Turn.LEFT, Turn.LEFT), 0.0))
    m = IntersectionMatcher(g)

    def see(junction, robot, t, n=8):
        out = []
        for k in range(n):
            pose = Pose2D(*robot)
            g.record_odometry(pose)
            noisy = np.asarray(junction) + rng.normal(0.0, 0.5, 2)
            local = pose.inverse_transform_points(noisy[None])[0]
            det = IntersectionDetection(t, (float(local[0]), float(local[1])), CROSS)
            out.append(m.update(det, pose, t + 0.1 * k))
        return out

    g.begin_edge(res.edges[0], Pose2D(0, 0, 0), 0.0)
    see((40.0, 0.0), (34.0, -4.0, 0.0), 30.0)
    g.mark_traversed(36.0, Pose2D(36.0, -4.0, math.pi / 2))
    g.begin_edge(res.edges[1], Pose2D(36.0, -4.0, math.pi / 2), 36.0)
    see((40.0, 50.0), (36.0, 44.0, math.pi / 2), 80.0)
    g.mark_traversed(85.0, Pose2D(36.0, 46.0, 0.0))
    back = g.add_answer(Answer(Pose2D(36, 46, 0), -math.pi / 2, (Turn.RIGHT,), 90.0))
    assert back.conflict is not None
    done = g.confirm(91.0)
    g.begin_edge(done.edges[0], Pose2D(36.0, 46.0, -math.pi / 2), 92.0)
    results = see((40.0, 0.0), (36.0, 6.0, -math.pi / 2), 130.0, n=10)
    assert [r.reason for r in results[:5]] == ["candidate"] * 4 + ["metric"]
    assert results[4].node == "N1" and done.nodes[0] not in g.nodes
    assert {r.node for r in results[5:]} == {"N1"} and {r.reason for r in results[5:]} == {"merged"}
    assert math.dist(g.nodes["N1"].xy, (40.0, 0.0)) < 0.4


def test_the_tail_just_turned_at_is_made_metric_not_the_head():
    """N1 reached at its corner with no detection (its approach missed or shadowed); after the
    right turn the detector reports N1 from beside its square, a few metres along the new edge:
    those detections make N1 metric, never a candidate for the head. Without a street the way
    the robot leaves, they are only ``behind``."""
    for bearings, want in ((CROSS, "N1"), ((0.0, math.pi / 2, math.pi), None)):  # map frame
        g, m = one_leg_graph()
        g.mark_traversed(10.0, Pose2D(26.5, -3.5, 0.0))
        g.begin_edge(("N1", "G"), Pose2D(26.5, -3.5, -math.pi / 2), 10.0)
        rng = np.random.default_rng(2)
        results = []
        for k in range(8):
            pose = Pose2D(26.5, -3.5 - 0.1 * k, -math.pi / 2)
            g.record_odometry(pose)
            noisy = np.array([30.0, 0.0]) + rng.normal(0.0, 0.5, 2)
            local = pose.inverse_transform_points(noisy[None])[0]
            seen = tuple(math.remainder(b - pose.theta, 2 * math.pi) for b in bearings)
            det = IntersectionDetection(0.0, (float(local[0]), float(local[1])), seen)
            results.append(m.update(det, pose, 10.1 + 0.1 * k))
        if want is None:
            assert {r.reason for r in results} == {"behind"} and not g.nodes["N1"].metric
            continue
        assert [r.reason for r in results[:5]] == ["candidate"] * 4 + ["metric"]
        assert {r.candidate for r in results[:5]} == {"N1"} and results[4].node == "N1"
        assert {r.reason for r in results[5:]} == {"merged"}
        assert g.nodes["N1"].metric and math.dist(g.nodes["N1"].xy, (30.0, 0.0)) < 0.6
        assert not g.nodes["G"].metric


@pytest.mark.parametrize(("leg", "accepted"), [(11.0, True), (50.0, False)])
def test_a_junction_pointed_at_diagonally_from_its_corner_is_accepted_on_a_short_leg(leg, accepted):
    """Asked beside a corner, people point at the junction's centre, 36 degrees off the
    street the robot will arrive by (munich_mini's first answer): on an 11 m leg that is
    the corner's geometry (MatchParams.corner_offset), on a 50 m leg a wrong junction."""
    off = math.radians(-36.0)
    g = RouteGraph()
    g.add_answer(Answer(Pose2D(0, 0, 0), off, (Turn.STRAIGHT,), 0.0))
    g.begin_edge(("S", "N1"), Pose2D(0, 0, 0), 0.0)
    m = IntersectionMatcher(g)
    xy = (leg * math.cos(off), leg * math.sin(off))
    rs = detections(g, m, xy, CROSS, n=5)
    assert g.nodes["N1"].metric is accepted
    if not accepted:
        assert {r.reason for r in rs} == {"arrival_bearing"}
