"""The route graph of ALGORITHMS §6: growth, certainty updates, plausibility conflicts, dead
ends, the plan, odometry on edges, route events and route_graph.png."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from ace_bt.geometry import Pose2D
from ace_bt.messages import HriReply, Question, ReplyKind, Turn
from ace_bt.mission import GOAL, START, Answer, ConflictKind, EdgeOdometry, RouteGraph
from ace_bt.mission.draw import save_route_graph_png
from ace_bt.runner.events import Events

L, R, S = Turn.LEFT, Turn.RIGHT, Turn.STRAIGHT
CROSS = (0.0, math.pi / 2, math.pi, -math.pi / 2)
HERE = Pose2D(0.0, 0.0, 0.0)


def answer(bearing_deg: float, turns=(), pose: Pose2D = HERE, t: float = 1.0) -> Answer:
    return Answer(pose, math.radians(bearing_deg), tuple(turns), t)


def drive_to(g: RouteGraph, edge, end: tuple[float, float], t: float, metric: bool = True):
    """Drive ``edge`` in a straight line from the robot's position to ``end`` (odometry equal
    to the map frame here), making the head metric on the way when ``metric``."""
    start = g.position(g.current)
    th = math.atan2(end[1] - start[1], end[0] - start[0])
    g.begin_edge(edge, Pose2D(*start, th), t)
    for k in np.linspace(0.1, 1.0, 10):
        xy = np.asarray(start) + k * (np.asarray(end) - np.asarray(start))
        g.record_odometry(Pose2D(float(xy[0]), float(xy[1]), th))
    if metric:
        g.make_metric(edge[1], end, 0.1, CROSS, 20, t + 1.0)
    return g.mark_traversed(t + 2.0, Pose2D(*end, th))


def test_a_new_graph_is_start_and_goal_not_adjacent():
    g = RouteGraph()
    assert g.ids == [START, GOAL]
    assert g.matrix.shape == (2, 2) and not g.matrix.any()
    s = g.nodes[START]
    assert (s.xy, g.node_certainty(START), s.metric) == ((0.0, 0.0), 1.0, True)
    assert g.nodes[GOAL].xy is None and g.node_certainty(GOAL) == 0.0
    assert g.exhausted and g.next_edge() is None


@settings(max_examples=60, deadline=None)
@given(st.lists(st.sampled_from([L, R, S]), max_size=6))
def test_matrix_grows_by_one_row_and_column_per_intersection(turns):
    g = RouteGraph()
    res = g.add_answer(answer(10.0, turns))
    assert res.applied and res.conflict is None
    assert g.matrix.shape == (2 + len(turns), 2 + len(turns))
    assert len(res.nodes) == len(turns)
    assert len(res.edges) == len(turns) + 1  # one action per leg, the last into the goal
    assert all(g.certainty(e) == 0.5 for e in res.edges)  # a new connection is worth 0.5
    assert [e.key for e in g.plan()] == list(res.edges)
    assert all(g.node_certainty(n) == 0.5 for n in res.nodes)


def test_an_agreeing_answer_raises_and_adds_nothing():
    g = RouteGraph()
    first = g.add_answer(answer(0.0, (L, R)))
    size = g.matrix.shape
    second = g.add_answer(answer(20.0, (L, R), t=2.0))  # within 45°: the same street
    assert second.applied and second.nodes == () and second.edges == ()
    assert second.raised == first.edges
    assert g.matrix.shape == size
    assert all(g.certainty(e) == 0.75 for e in first.edges)
    g.add_answer(answer(-10.0, (L,), t=3.0))  # a partial answer agrees with the first two legs
    assert g.certainty(first.edges[0]) == 0.875 and g.certainty(first.edges[1]) == 0.875
    assert g.certainty(first.edges[2]) == 0.75


def test_a_confirmed_contradiction_lowers_and_a_discarded_one_changes_nothing():
    g = RouteGraph()
    first = g.add_answer(answer(0.0, (L,)))
    before, edges_before = g.matrix.copy(), dict(g.edges)
    res = g.add_answer(answer(90.0, (R,), t=2.0))  # north, where the graph says east
    assert not res.applied
    assert res.conflict.kind is ConflictKind.CONTRADICTS_EDGE
    assert res.conflict.edge == first.edges[0] and res.conflict.certainty == 0.5
    assert res.conflict.angle_deg == pytest.approx(90.0)
    assert np.array_equal(g.matrix, before)  # held, not applied
    g.discard()
    assert np.array_equal(g.matrix, before) and g.edges == edges_before
    with pytest.raises(ValueError, match="no answer"):
        g.confirm(3.0)
    g.add_answer(answer(90.0, (R,), t=4.0))
    done = g.confirm(5.0)
    assert done.applied and done.lowered == (first.edges[0],)
    assert g.certainty(first.edges[0]) == 0.25
    assert g.matrix.shape == (4, 4)
    assert g.next_edge().key == done.edges[0]  # the doubted way is no longer the plan


def test_dead_end_deletes_the_connection_and_the_plan_avoids_it():
    g = RouteGraph()
    east = g.add_answer(answer(0.0, (L,)))
    g.add_answer(answer(90.0, (R,), t=2.0))
    north = g.confirm(2.5)
    assert g.next_edge().key == north.edges[0]
    g.begin_edge(north.edges[0], HERE, 3.0)
    g.record_odometry(Pose2D(0.0, 8.0, math.pi / 2))
    assert g.dead_end(10.0) == north.edges[0]  # a fence across the sidewalk
    assert north.edges[0] not in g.edges and g.certainty(north.edges[0]) == 0.0
    assert g.following is None and g.current == START
    assert [e.key for e in g.plan()] == list(east.edges)  # doubted, but the only way left
    g.dead_end(11.0, east.edges[0])
    assert g.exhausted


def driven_east() -> RouteGraph:
    """S → N1 driven 40 m east, N1 metric; nothing known beyond N1 (the way on deleted)."""
    g = RouteGraph()
    res = g.add_answer(answer(0.0, (L,)))
    drive_to(g, res.edges[0], (40.0, 0.0), 2.0)
    g.dead_end(5.0, res.edges[1])
    return g


@settings(max_examples=60, deadline=None)
@given(st.floats(-180.0, 180.0).filter(lambda d: abs(abs(d) - 45.0) > 1e-6))
@example(44.9)
@example(-44.9)
@example(45.1)
@example(-45.1)
@example(0.0)
@example(180.0)
def test_an_answer_pointing_back_along_a_driven_edge_is_a_conflict(delta):
    g = driven_east()
    at_n1 = Pose2D(40.0, 0.0, 0.0)
    conflict = g.check(answer(180.0 + delta, (L,), pose=at_n1))
    if abs(delta) <= 45.0:
        assert conflict is not None and conflict.kind is ConflictKind.BACK_ALONG_TRAVERSED
        assert conflict.edge == (START, g.current)
        assert conflict.angle_deg == pytest.approx(abs(delta), abs=1e-6)
    else:
        assert conflict is None


def test_pointing_back_along_the_stretch_being_driven_is_a_conflict():
    g = RouteGraph()
    res = g.add_answer(answer(0.0, (L,)))
    g.begin_edge(res.edges[0], HERE, 1.0)
    g.record_odometry(Pose2D(15.0, 0.0, 0.0))
    mid = Pose2D(15.0, 0.0, 0.0)
    back = g.check(answer(170.0, (), pose=mid))
    assert back.kind is ConflictKind.BACK_ALONG_TRAVERSED and back.edge == res.edges[0]
    assert back.lowered[0] == res.edges[0]
    assert g.check(answer(5.0, (L,), pose=mid)) is None  # onwards: agreement


def test_confirmed_go_back_answer_merges_with_the_known_intersection():
    events: list[dict] = []
    g = RouteGraph(sink=events.append)
    res = g.add_answer(answer(0.0, (L, L)))  # east to N1, north to N2, west to the goal
    drive_to(g, res.edges[0], (40.0, 0.0), 2.0)
    drive_to(g, res.edges[1], (40.0, 50.0), 10.0)
    at_n2 = Pose2D(40.0, 50.0, math.pi / 2)
    back = g.add_answer(answer(-90.0, (L,), pose=at_n2, t=30.0))  # "back south, then left"
    assert back.conflict.kind is ConflictKind.BACK_ALONG_TRAVERSED
    assert back.conflict.edge == res.edges[1]
    assert set(back.conflict.lowered) == {res.edges[1], res.edges[2]}  # driven, and way on
    done = g.confirm(31.0)
    assert g.certainty(res.edges[1]) == 0.25 and g.certainty(res.edges[2]) == 0.25
    size = g.matrix.shape[0]
    g.begin_edge(done.edges[0], at_n2, 32.0)
    kept = g.make_metric(done.nodes[0], (40.3, 0.2), 0.15, CROSS, 12, 80.0)
    assert kept == "N1" and done.nodes[0] not in g.nodes  # it was N1 all along
    assert g.matrix.shape == (size - 1, size - 1)
    assert g.following == ("N2", "N1")
    assert ("N1", GOAL) in g.edges and g.certainty(("N1", GOAL)) == 0.5
    merged = Events(events).of("route", change="nodes_merged")
    assert merged == [
        {"t": 80.0, "type": "route", "change": "nodes_merged", "kept": "N1"}
        | {"removed": done.nodes[0], "size": size - 1}
    ]


def test_plan_prefers_fewer_actions_then_certainty_and_avoids_doubted_connections():
    g = RouteGraph()
    long_way = g.add_answer(answer(0.0, (L, R, L)))  # 4 actions
    g.add_answer(answer(90.0, (R,), t=2.0))  # 2 actions, contradicts the first leg
    short = g.confirm(2.5)
    assert g.certainty(long_way.edges[0]) == 0.25
    assert [e.key for e in g.plan()] == list(short.edges)
    g.add_answer(answer(-90.0, (L,), t=3.0))  # a third way, south, 2 actions
    south = g.confirm(3.5)
    assert g.certainty(short.edges[0]) == 0.25  # the plan's way was contradicted
    assert [e.key for e in g.plan()] == list(south.edges)
    g.add_answer(answer(-80.0, (L,), t=4.0))  # agrees with the south way
    assert g.certainty(south.edges[0]) == 0.75
    g.dead_end(5.0, south.edges[1])
    # Only doubted ways remain: the fewest doubted connections, then the fewest actions.
    assert [e.key for e in g.plan()] == list(short.edges)


def test_a_longer_answer_refines_a_leg_into_the_goal():
    g = RouteGraph()
    partial = g.add_answer(answer(0.0, ()))  # "the place is that way"
    assert partial.edges == ((START, GOAL),)
    res = g.add_answer(answer(10.0, (L,), t=2.0))  # ...to the next corner, then left
    assert res.applied and res.conflict is None
    assert (START, GOAL) not in g.edges
    assert g.certainty(res.edges[0]) == 0.75  # the agreeing first leg keeps its support
    assert g.certainty(res.edges[1]) == 0.5
    assert g.edges[res.edges[0]].bearing == 0.0  # both pointed: the first, as good, is kept


def test_refining_the_goal_leg_being_driven_keeps_driving_it():
    g = RouteGraph()
    g.add_answer(answer(0.0, ()))
    g.begin_edge((START, GOAL), HERE, 1.0)
    g.record_odometry(Pose2D(12.0, 0.0, 0.0))
    res = g.add_answer(answer(0.0, (R,), pose=Pose2D(12.0, 0.0, 0.0), t=5.0))
    assert g.following == res.edges[0] and g.driven == 12.0


def test_route_exhausted_where_the_described_route_runs_out():
    g = RouteGraph()
    res = g.add_answer(answer(0.0, (L,)))
    assert not g.exhausted
    drive_to(g, res.edges[0], (40.0, 0.0), 1.0)
    g.begin_edge(g.next_edge().key, Pose2D(40.0, 0.0, math.pi / 2), 5.0)
    g.record_odometry(Pose2D(40.0, 45.0, math.pi / 2))
    node = g.insert_on_goal_leg((40.0, 50.0), 0.1, CROSS, 15, 50.0)  # no place in sight
    assert g.nodes[node].metric and g.following == (res.nodes[0], node)
    assert (res.nodes[0], GOAL) not in g.edges
    g.mark_traversed(52.0, Pose2D(40.0, 46.0, math.pi / 2))
    assert g.current == node and g.exhausted and g.next_edge() is None


def test_edges_keep_the_odometry_driven_along_them():
    g = RouteGraph()
    res = g.add_answer(answer(0.0, (L,)))
    g.begin_edge(res.edges[0], Pose2D(1.0, 2.0, 0.0), 0.0)
    for k in range(1, 21):
        th = math.radians(4.5 * k)  # a quarter circle of radius 10
        g.record_odometry(Pose2D(1.0 + 10.0 * math.sin(th), 12.0 - 10.0 * math.cos(th), th))
    assert g.driven == pytest.approx(10.0 * math.pi / 2, rel=1e-2)
    e = g.mark_traversed(30.0, Pose2D(40.0, 0.0, math.pi / 2))
    odo = e.odometry
    assert odo.start == Pose2D(1.0, 2.0, 0.0)
    assert odo.end == pytest.approx(Pose2D(11.0, 12.0, math.pi / 2))
    assert odo.distance == pytest.approx(10.0 * math.pi / 2, rel=1e-2)
    assert odo.heading_change == pytest.approx(math.pi / 2)
    # Not matched to a detection: only an estimate, not metric.
    head = g.nodes[res.nodes[0]]
    assert not head.metric and head.xy == (40.0, 0.0) and g.node_certainty(head.id) == 0.5
    assert EdgeOdometry.from_poses([Pose2D(0, 0, 0), Pose2D(3, 4, 0)]).distance == 5.0


def test_driving_errors_are_clear():
    g = RouteGraph()
    with pytest.raises(ValueError, match="does not leave"):
        g.begin_edge((START, GOAL), HERE, 0.0)
    with pytest.raises(ValueError, match="no edge is being driven"):
        g.mark_traversed(0.0, HERE)
    with pytest.raises(ValueError, match="no such edge"):
        g.dead_end(0.0)


def test_route_events_in_order_for_a_scripted_mission():
    events: list[dict] = []
    g = RouteGraph(sink=events.append)
    first = g.add_answer(answer(0.0, (L,), t=3.0))
    g.add_answer(answer(5.0, (L,), t=9.0))
    drive_to(g, first.edges[0], (40.0, 0.0), 10.0)
    g.add_answer(answer(0.0, (), pose=Pose2D(40, 0, 0), t=20.0))
    g.confirm(21.0)
    g.begin_edge(g.next_edge().key, Pose2D(40, 0, 0), 22.0)
    g.dead_end(30.0)
    log = Events(events)
    changes = [(e["t"], e["change"]) for e in log]
    assert changes == [
        (3.0, "node_added"),
        (3.0, "connection_added"),
        (3.0, "connection_added"),
        (9.0, "raised"),
        (9.0, "raised"),
        (11.0, "node_metric"),
        (12.0, "traversed"),
        (21.0, "node_added"),  # a second way to the goal from N1 goes via a node of its own
        (21.0, "connection_added"),
        (21.0, "connection_added"),
        (21.0, "lowered"),
        (30.0, "deleted"),
    ]
    assert all(e["type"] == "route" for e in log)
    log.assert_order(
        lambda e: e["change"] == "node_added" and e["node"] == "N1" and e["size"] == 3,
        lambda e: e["change"] == "connection_added" and e["edge"] == [START, "N1"],
        lambda e: e["change"] == "raised" and e["value"] == 0.75,
        lambda e: e["change"] == "node_metric" and e["node"] == "N1",
        lambda e: e["change"] == "connection_added" and e["edge"] == ["N1", "N2"],
        lambda e: e["change"] == "lowered" and e["value"] == 0.375,
        lambda e: e["change"] == "deleted" and e["reason"] == "dead_end",
    )


def test_route_graph_png_is_written(tmp_path):
    g = RouteGraph()
    res = g.add_answer(answer(7.0, (L, R, L)))
    drive_to(g, res.edges[0], (40.0, 5.0), 2.0)
    g.add_answer(answer(90.0, (R,), pose=Pose2D(40, 5, 0), t=10.0))
    path = save_route_graph_png(tmp_path / "route_graph.png", g, [(0, 0), (36, 0), (36, 4)])
    from PIL import Image

    img = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    assert img.shape[0] >= 500 and img.shape[1] >= 1000
    assert path.stat().st_size > 20_000
    assert (img.std(axis=2) > 30).mean() > 0.01  # coloured edges and matrix cells drawn


def test_an_answer_from_a_reply_is_in_the_map_frame():
    reply = HriReply(4.0, Question.DIRECTION, ReplyKind.ANSWER, 0.3, math.radians(30), (L, S))
    a = Answer.from_reply(reply, Pose2D(5.0, 1.0, math.radians(80)), person=7)
    assert a.bearing == pytest.approx(math.radians(110))
    assert (a.turns, a.stamp, a.person, a.pose) == (
        (L, S),
        4.0,
        7,
        Pose2D(5.0, 1.0, math.radians(80)),
    )
    coarse = HriReply(4.0, Question.DIRECTION, ReplyKind.ANSWER, math.radians(-20), None, ())
    assert Answer.from_reply(coarse, HERE).bearing == pytest.approx(math.radians(-20))
    with pytest.raises(ValueError, match="refuse"):
        Answer.from_reply(HriReply(4.0, Question.DIRECTION, ReplyKind.REFUSE), HERE)


@settings(max_examples=60, deadline=None)
@given(st.floats(-180, 180), st.lists(st.sampled_from([L, R, S]), max_size=3))
def test_the_plausibility_check_changes_nothing(bearing, turns):
    g = driven_east()
    g.add_answer(answer(90.0, (R,), pose=Pose2D(40, 0, 0), t=6.0))
    matrix, edges, ids = (
        g.matrix.copy(),
        {k: (e.bearing, e.head) for k, e in g.edges.items()},
        list(g.ids),
    )
    g.check(answer(bearing, turns, pose=Pose2D(40, 0, 0), t=7.0))
    assert np.array_equal(g.matrix, matrix) and g.ids == ids
    assert {k: (e.bearing, e.head) for k, e in g.edges.items()} == edges
