"""Pedestrians on the HRI channel: hearing, scripted and generated answers, leading across."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ace_bt.messages import Question, ReplyKind, Turn, Utterance, VelocityCommand
from ace_bt.paths import default_file
from ace_bt.sim import Simulator, load_world
from ace_bt.yamlio import load_yaml

TINY = default_file("worlds", "tiny.yaml")
STOP = VelocityCommand(0.0, 0.0)


def tiny(start=(15.2, 13.7, 90.0), anna_dialogue=None, **changes):
    """tiny.yaml with the robot at ``start`` (anna stands at (15.2, 15), 0.65 m ahead)."""
    doc = load_yaml(TINY)
    doc["robot"]["start"] = list(start)
    if anna_dialogue is not None:
        doc["pedestrians"][0]["dialogue"] = anna_dialogue
    doc.update(changes)
    return load_world(doc, source=str(TINY))


def ask(sim, question, seconds=2.0, goal="Cafe"):
    sim.say(Utterance(sim.time, question, goal))
    replies = []
    for _ in range(int(seconds / sim.dt)):
        replies += sim.step(STOP).replies
    return replies


def test_heard_when_stopped_close_and_facing():
    sim = Simulator(tiny(), 1)
    replies = ask(sim, Question.DIRECTION)
    assert len(replies) == 1
    assert replies[0].stamp >= 0.5  # on a later tick
    assert sim.stats()["interactions"] == 1


@pytest.mark.parametrize(
    ("start", "why"),
    [((15.2, 12.4, 90.0), "too far: 1.95 m edge to edge"), ((15.2, 13.7, -90.0), "facing away")],
)
def test_not_heard_too_far_or_not_facing(start, why):
    sim = Simulator(tiny(start), 1)
    assert ask(sim, Question.DIRECTION, seconds=3.0) == [], why
    assert sim.stats()["interactions"] == 0
    assert any(e["event"] == "utterance_unheard" for e in sim.drain_events())


def test_not_heard_while_moving():
    sim = Simulator(tiny(), 1)
    sim = Simulator(tiny((15.2, 13.4, 90.0)), 1)
    for _ in range(8):  # 0.2 m/s after 8 steps at 0.5 m/s²: < 1 m edge to edge, moving
        sim.step(VelocityCommand(0.2, 0.0))
    sim.say(Utterance(sim.time, Question.DIRECTION, "Cafe"))
    assert [r for _ in range(40) for r in sim.step(STOP).replies] == []


def test_script_matching_rule_then_fallback_to_knows():
    sim = Simulator(tiny(), 3)
    # anna's script: [direction -> W, left], [confirm -> yes], [cross_street -> yes]
    (r,) = ask(sim, Question.CONFIRM)  # skips the unused direction entry: first *matching*
    assert r.kind == ReplyKind.YES
    (r,) = ask(sim, Question.DIRECTION)
    assert r.kind == ReplyKind.ANSWER and r.route == (Turn.LEFT,)
    w = math.atan2(20 - 13.7, 2 - 15.2) - math.pi / 2  # to W, robot frame (yaw 90°)
    assert abs(r.fine_bearing - w) < math.radians(12)
    assert sim.stats()["wrong_answers"] == 1  # W is not on the way to the Cafe
    # the script has no more direction entries: anna answers from the street graph
    (r,) = ask(sim, Question.DIRECTION)
    assert r.kind == ReplyKind.ANSWER
    assert r.route == (Turn.STRAIGHT, Turn.RIGHT)  # via C, then N, then right to the Cafe
    c = math.atan2(20 - 13.7, 20 - 15.2) - math.pi / 2
    assert abs(r.fine_bearing - c) < math.radians(12)
    assert sim.stats()["wrong_answers"] == 1
    events = [e for e in sim.drain_events() if e["event"] == "pedestrian_heard"]
    assert [e["scripted"] for e in events] == [True, True, False]


def test_any_entries_ignore_refuse_walk_away():
    script = {
        "answers": [
            {"ask": "any", "reply": "ignore"},
            {"ask": "direction", "reply": "refuse"},
            {"ask": "any", "reply": "walk_away"},
        ]
    }
    sim = Simulator(tiny(anna_dialogue=script), 1)
    assert ask(sim, Question.DIRECTION) == []  # ignore: no reply at all
    (r,) = ask(sim, Question.DIRECTION)
    assert r.kind == ReplyKind.REFUSE
    (r,) = ask(sim, Question.CONFIRM)
    assert r.kind == ReplyKind.WALK_AWAY
    for _ in range(160):
        sim.step(STOP)
    assert sim.person_distance() > 3.0  # she walked away (along the sidewalk)
    assert ask(sim, Question.DIRECTION) == []  # nobody there any more


def test_dont_know_when_knows_false():
    doc = load_yaml(TINY)
    doc["robot"]["start"] = [15.2, 13.7, 90.0]
    doc["pedestrians"] = [{"id": "zed", "at": [15.2, 15.0], "knows": False}]
    sim = Simulator(load_world(doc, source=str(TINY)), 1)
    (r,) = ask(sim, Question.DIRECTION)
    assert r.kind == ReplyKind.DONT_KNOW


def test_generated_answer_leads_to_the_goal_along_the_street_graph():
    spec = load_world(default_file("worlds", "munich_mini.yaml"))
    sim = Simulator(spec, 1)
    g = sim.graph
    place = spec.places[spec.goal_name]
    goal = g.nearest(place)
    for xy in [spec.robot_start[:2], (100.0, 53.0), (20.0, 120.0), (150.0, 70.0)]:
        ans = g.answer(xy, place)
        first = g.index[ans.target_id]
        # the last turn (at the goal's intersection) points along the street to the place
        visited = g.follow(xy, first, ans.route[:-1])
        assert visited[-1] == goal, (xy, ans)
        last_in = g.xy[goal] - (g.xy[visited[-2]] if len(visited) > 1 else np.array(xy))
        to_place = np.array(place) - g.xy[goal]
        change = math.degrees(
            math.atan2(to_place[1], to_place[0]) - math.atan2(last_in[1], last_in[0])
        )
        change = (change + 180) % 360 - 180
        want = "straight" if abs(change) < 45 else ("left" if change > 0 else "right")
        assert ans.route[-1] == want
        length = sum(np.hypot(*(g.xy[a] - g.xy[b])) for a, b in itertools.pairwise(visited))
        dist, _ = g.dijkstra(goal)
        assert length == pytest.approx(dist[first])  # the shortest route from the pointed node
    # already there: point straight at the place, empty route
    near = (place[0] + 3.0, place[1])
    ans = g.answer(near, place)
    assert ans.target_id is None and ans.route == ()


def test_default_world_goal_is_three_intersections_and_two_crossings_away():
    spec = load_world(default_file("worlds", "munich_mini.yaml"))
    sim = Simulator(spec, 1)
    g = sim.graph
    start = g.nearest(spec.robot_start[:2])
    goal = g.nearest(spec.places[spec.goal_name])
    assert len(g.path_to(start, goal)) - 1 >= 3
    # the start block and the goal block differ in both grid directions: >= 2 street crossings
    sx, sy = spec.robot_start[:2]
    gx, gy = spec.places[spec.goal_name]
    assert abs(gx - sx) > 100 and abs(gy - sy) > 100


def test_leads_across_the_street_and_waits_on_the_far_side():
    sim = Simulator(tiny(), 2)
    (r,) = ask(sim, Question.CROSS_STREET, seconds=1.0)
    assert r.kind == ReplyKind.YES  # anna's script entry 3 (the first matching one)
    anna = sim.crowd.peds[0]
    assert anna.state == "leading"
    for _ in range(1200):  # follow her: head for her, stop 1.2 m short
        pose = sim.true_pose_world()
        d = anna.xy - np.array([pose.x, pose.y])
        dist = float(np.hypot(*d))
        err = math.atan2(d[1], d[0]) - pose.theta
        err = (err + math.pi) % (2 * math.pi) - math.pi
        v = 0.0 if dist < 1.2 or abs(err) > 0.6 else min(0.8, dist - 1.2)
        sim.step(VelocityCommand(v, max(-1.0, min(1.0, 2.0 * err))))
        if anna.state != "leading" and sim.true_pose_world().y > 26.0:
            break
    assert anna.xy[1] > 25.5  # far side, beyond the ramp's top
    assert sim.true_pose_world().y > 24.5
    assert sim.stats()["crossings"] == 1 and sim.stats()["crossings_led"] == 1
    assert sim.collisions == []
    kinds = [e["event"] for e in sim.drain_events()]
    assert "crossing_started" in kinds and "crossing_completed" in kinds


def test_asking_for_an_unknown_place_gets_dont_know():
    doc = load_yaml(TINY)
    doc["robot"]["start"] = [15.2, 13.7, 90.0]
    doc["pedestrians"] = [{"id": "kim", "at": [15.2, 15.0]}]
    doc["places"]["Museum"] = [3, 30]  # nearest intersection: W
    sim = Simulator(load_world(doc, source=str(TINY)), 1)
    (r,) = ask(sim, Question.DIRECTION, goal="Atlantis")
    assert r.kind == ReplyKind.DONT_KNOW
    (r,) = ask(sim, Question.DIRECTION, goal="Museum")  # another place of the world: via C, W
    assert r.kind == ReplyKind.ANSWER and r.route[0] == Turn.LEFT
