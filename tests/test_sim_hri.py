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
    # interactions count the people who heard a request for help, not other questions
    assert sim.stats()["interactions"] == 0
    assert len(ask(sim, Question.HELP)) == 1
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


# -- the dialogue protocol's steps (SPEC "Dialogue protocol") ---------------------------------


def person(**keys):
    """tiny.yaml with the robot facing one pedestrian, ``keys`` her world-file keys."""
    doc = load_yaml(TINY)
    doc["robot"]["start"] = [15.2, 13.7, 90.0]
    doc["pedestrians"] = [{"id": "kim", "at": [15.2, 15.0], **keys}]
    return load_world(doc, source=str(TINY))


def step(sim, utterance, seconds=0.8):
    """Say ``utterance`` and collect the replies of the next ``seconds``."""
    sim.say(utterance)
    return [r for _ in range(int(seconds / sim.dt)) for r in sim.step(STOP).replies]


def bearing_to(xy, robot=(15.2, 13.7), yaw=math.pi / 2):
    """Robot-frame bearing of a world point from the test pose."""
    return math.remainder(math.atan2(xy[1] - robot[1], xy[0] - robot[0]) - yaw, 2 * math.pi)


C_BEARING = bearing_to((20, 20))
W_BEARING = bearing_to((2, 20))


def test_each_step_replies_with_what_it_asks_and_names_the_utterance_it_answers():
    sim = Simulator(person(), 1)
    said = {}
    help_ = Utterance(sim.time, Question.HELP, "Cafe")
    (r,) = step(sim, help_)
    assert (r.kind, r.in_reply_to, r.question) == (ReplyKind.YES, help_, Question.HELP)
    assert r.answers(help_) and r.coarse_bearing is None and r.route == ()
    for q in (Question.DIRECTION, Question.PICK, Question.ROUTE):
        said[q] = Utterance(sim.time, q, "Cafe")
        (r,) = step(sim, said[q])
        assert r.in_reply_to == said[q] and r.kind == ReplyKind.ANSWER
        said[q] = r
    point, pick, buttons = said[Question.DIRECTION], said[Question.PICK], said[Question.ROUTE]
    # pointing: both bearings (and the route, for trees that ask once), at C
    assert abs(point.coarse_bearing - C_BEARING) < math.radians(50)
    assert abs(point.fine_bearing - C_BEARING) < math.radians(10)
    assert point.route == (Turn.STRAIGHT, Turn.RIGHT)
    # picking: the fine bearing alone, the same intersection; the buttons: the route alone
    assert pick.coarse_bearing is None and pick.route == ()
    assert abs(pick.fine_bearing - C_BEARING) < math.radians(10)
    assert buttons.route == point.route
    assert buttons.coarse_bearing is None and buttons.fine_bearing is None
    # thanks: no reply, the conversation is over and kim goes on
    assert step(sim, Utterance(sim.time, Question.THANKS)) == []
    assert sim.crowd.peds[0].state == "idle"
    events = sim.drain_events()
    assert [e["event"] for e in events][-1] == "pedestrian_thanked"
    assert sim.stats()["interactions"] == 1


def test_pointing_noise_is_coarse_15_and_fine_3_degrees():
    sim = Simulator(person(), 5)
    coarse, fine, pick = [], [], []
    for _ in range(60):
        (r,) = step(sim, Utterance(sim.time, Question.DIRECTION, "Cafe"), 0.6)
        coarse.append(r.coarse_bearing - C_BEARING)
        fine.append(r.fine_bearing - C_BEARING)
        (r,) = step(sim, Utterance(sim.time, Question.PICK, "Cafe"), 0.6)
        pick.append(r.fine_bearing - C_BEARING)
    assert 10 < math.degrees(np.std(coarse)) < 20
    assert 2 < math.degrees(np.std(fine)) < 4
    assert 2 < math.degrees(np.std(pick)) < 4


def test_a_direction_entry_answers_pointing_picking_and_the_buttons():
    script = {
        "answers": [
            {"ask": "help", "reply": "yes"},
            {"ask": "direction", "point_to": "W", "route": ["left", "straight"]},
            {"ask": "route", "route": ["right"]},
        ]
    }
    sim = Simulator(person(dialogue=script), 2)
    (r,) = step(sim, Utterance(sim.time, Question.HELP, "Cafe"))
    assert r.kind == ReplyKind.YES
    (r,) = step(sim, Utterance(sim.time, Question.DIRECTION, "Cafe"))
    assert abs(r.fine_bearing - W_BEARING) < math.radians(10)
    (r,) = step(sim, Utterance(sim.time, Question.PICK, "Cafe"))
    assert abs(r.fine_bearing - W_BEARING) < math.radians(10)  # the same entry, not knowledge
    (r,) = step(sim, Utterance(sim.time, Question.ROUTE, "Cafe"))
    assert r.route == (Turn.LEFT, Turn.STRAIGHT)  # the direction entry's, not the route entry's
    assert sim.stats()["wrong_answers"] == 1  # W is the wrong way, counted once
    # asked again, kim has no direction entry left: knowledge points at C; now the unused
    # route entry answers the buttons
    (r,) = step(sim, Utterance(sim.time, Question.DIRECTION, "Cafe"))
    assert abs(r.fine_bearing - C_BEARING) < math.radians(10)
    (r,) = step(sim, Utterance(sim.time, Question.ROUTE, "Cafe"))
    assert r.route == (Turn.RIGHT,)
    heard = [e for e in sim.drain_events() if e["event"] == "pedestrian_heard"]
    assert [(e["question"], e["scripted"]) for e in heard] == [
        ("help", True),
        ("direction", True),
        ("pick", True),
        ("route", True),
        ("direction", False),
        ("route", True),
    ]
    assert sim.stats()["wrong_answers"] == 2  # [right] is not the way from C either


def test_a_route_entry_answers_only_the_buttons():
    script = {"answers": [{"ask": "route", "route": ["left"]}, {"ask": "direction", "reply": "no"}]}
    sim = Simulator(person(dialogue=script), 2)
    (r,) = step(sim, Utterance(sim.time, Question.DIRECTION, "Cafe"))  # skips the route entry
    assert r.kind == ReplyKind.NO
    (r,) = step(sim, Utterance(sim.time, Question.PICK, "Cafe"))  # no answer yet: knowledge
    assert abs(r.fine_bearing - C_BEARING) < math.radians(10)
    (r,) = step(sim, Utterance(sim.time, Question.ROUTE, "Cafe"))
    assert r.route == (Turn.LEFT,) and r.fine_bearing is None
    # a direction entry without route leaves the buttons to knowledge when no route entry is left
    script = {"answers": [{"ask": "direction", "point_to": "C"}]}
    sim = Simulator(person(dialogue=script), 2)
    (r,) = step(sim, Utterance(sim.time, Question.DIRECTION, "Cafe"))
    assert r.route == () and abs(r.fine_bearing - C_BEARING) < math.radians(10)
    (r,) = step(sim, Utterance(sim.time, Question.ROUTE, "Cafe"))
    assert r.route == (Turn.STRAIGHT, Turn.RIGHT)
    assert sim.stats()["wrong_answers"] == 0
    # a route that stops short is partial, not wrong; one that turns elsewhere is wrong
    for turns, wrong in ((["straight"], 0), (["left"], 1)):
        sim = Simulator(person(dialogue={"answers": [{"ask": "route", "route": turns}]}), 2)
        step(sim, Utterance(sim.time, Question.DIRECTION, "Cafe"))
        (r,) = step(sim, Utterance(sim.time, Question.ROUTE, "Cafe"))
        assert [t.value for t in r.route] == turns
        assert sim.stats()["wrong_answers"] == wrong


def test_ignore_gets_no_reply_and_the_robot_times_out():
    from ace_bt.messages import HRI_REPLY_TIMEOUT_S

    sim = Simulator(person(dialogue={"answers": [{"ask": "help", "reply": "ignore"}]}), 1)
    help_ = Utterance(sim.time, Question.HELP, "Cafe")
    sim.say(help_)
    replies = [r for _ in range(int(11.0 / sim.dt)) for r in sim.step(STOP).replies]
    assert replies == []
    assert HRI_REPLY_TIMEOUT_S == 10.0
    assert help_.unanswered(sim.time, tuple(replies))  # 11 s later, nothing: person_ignored
    assert not help_.unanswered(help_.stamp + 9.9)
    assert any(e["event"] == "pedestrian_ignored" for e in sim.drain_events())
    where = Utterance(sim.time, Question.DIRECTION, "Cafe")
    (r,) = step(sim, where)  # she still knows the way
    assert r.kind == ReplyKind.ANSWER
    assert help_.unanswered(sim.time, (r,))  # that reply answers the other utterance
    assert not where.unanswered(where.stamp + 12.0, (r,))


@pytest.mark.parametrize("refusal", ["refuse", "walk_away"])
def test_help_refused_or_walked_away_from(refusal):
    sim = Simulator(person(dialogue={"answers": [{"ask": "help", "reply": refusal}]}), 1)
    (r,) = step(sim, Utterance(sim.time, Question.HELP, "Cafe"))
    assert r.kind == ReplyKind(refusal)


def test_walk_away_mid_dialogue():
    sim = Simulator(person(dialogue={"answers": [{"ask": "route", "reply": "walk_away"}]}), 1)
    kinds = []
    for q in (Question.HELP, Question.DIRECTION, Question.PICK, Question.ROUTE):
        (r,) = step(sim, Utterance(sim.time, q, "Cafe"))
        kinds.append(r.kind)
    assert kinds == [ReplyKind.YES, ReplyKind.ANSWER, ReplyKind.ANSWER, ReplyKind.WALK_AWAY]
    for _ in range(160):
        sim.step(STOP)
    assert sim.person_distance() > 3.0
    assert step(sim, Utterance(sim.time, Question.THANKS)) == []  # nobody left to thank
    assert any(e["event"] == "utterance_unheard" for e in sim.drain_events())


def test_cross_street_names_the_street_by_bearing():
    # the tiny crossing runs north from kim's corner: bearing 0 in the robot frame (yaw 90°)
    sim = Simulator(person(), 1)
    (r,) = step(sim, Utterance(sim.time, Question.CROSS_STREET, bearing=math.pi / 2))
    assert r.kind == ReplyKind.NO  # no crossing westwards near here
    assert sim.crowd.peds[0].state == "talking"
    ask_ = Utterance(sim.time, Question.CROSS_STREET, bearing=0.1)
    (r,) = step(sim, ask_)
    assert (r.kind, r.in_reply_to) == (ReplyKind.YES, ask_)
    assert sim.crowd.peds[0].state == "leading"


def test_thanks_ends_the_conversation():
    sim = Simulator(person(), 1)
    step(sim, Utterance(sim.time, Question.HELP, "Cafe"))
    step(sim, Utterance(sim.time, Question.DIRECTION, "Cafe"))
    assert step(sim, Utterance(sim.time, Question.THANKS)) == []
    step(sim, Utterance(sim.time, Question.HELP, "Cafe"))  # a new conversation ...
    (r,) = step(sim, Utterance(sim.time, Question.PICK, "Cafe"))
    assert r.kind == ReplyKind.ANSWER
    assert sim.stats()["interactions"] == 1  # ... with the same person: one interaction


# -- people's knowledge: knows {legs: N}, misleads ----------------------------------------


@pytest.mark.parametrize(
    ("legs", "route"),
    [(1, ()), (2, (Turn.STRAIGHT,)), (3, (Turn.STRAIGHT, Turn.RIGHT)), (9, None)],
)
def test_knows_legs_describes_only_the_next_legs(legs, route):
    sim = Simulator(person(knows={"legs": legs}), 1)
    (r,) = step(sim, Utterance(sim.time, Question.DIRECTION, "Cafe"))
    full = (Turn.STRAIGHT, Turn.RIGHT)
    assert r.route == (full if route is None else route)
    assert abs(r.fine_bearing - C_BEARING) < math.radians(10)  # the first leg is always there
    (r,) = step(sim, Utterance(sim.time, Question.ROUTE, "Cafe"))
    assert r.route == (full if route is None else route)
    assert sim.stats()["wrong_answers"] == 0  # partial is not wrong


def _munich():
    spec = load_world(default_file("worlds", "munich_mini.yaml"))
    return spec, Simulator(spec, 1).graph


MUNICH_POINTS = [(100.0, 53.0), (20.0, 120.0), (150.0, 70.0), (61.7, 16.3), (136.3, 60.3)]


def test_truncated_answers_keep_the_first_legs_on_a_city_graph():
    spec, g = _munich()
    place = spec.places[spec.goal_name]
    for xy in MUNICH_POINTS:
        ans = g.answer(xy, place)
        for n in range(1, 6):
            cut = ans.truncated(n)
            assert cut.target_id == ans.target_id and cut.route == ans.route[: n - 1]


def _differences(ans, told):
    leg = int(told.target_id != ans.target_id)
    turns = sum(a != b for a, b in zip(ans.route, told.route, strict=True))
    return leg, turns


def test_misleads_changes_exactly_one_leg_or_turn_deterministically_per_seed():
    spec, g = _munich()
    place = spec.places[spec.goal_name]
    kinds = set()
    for xy in MUNICH_POINTS:
        ans = g.answer(xy, place)
        for seed in range(12):
            told = g.mislead(ans, np.random.default_rng(seed))
            again = g.mislead(ans, np.random.default_rng(seed))
            assert told == again  # the same draw, the same wrong answer
            leg, turns = _differences(ans, told)
            assert leg + turns == 1, (xy, seed, ans, told)
            assert len(told.route) == len(ans.route)
            kinds.add("leg" if leg else "turn")
            if leg:  # another street end the first leg could take
                assert g.index[told.target_id] in ans.first_options
    assert kinds == {"leg", "turn"}


def test_a_misleading_person_is_counted_and_repeatable_per_seed():
    answers = []
    for _ in range(2):
        sim = Simulator(person(misleads=True), 7)
        (r,) = step(sim, Utterance(sim.time, Question.DIRECTION, "Cafe"))
        (b,) = step(sim, Utterance(sim.time, Question.ROUTE, "Cafe"))
        assert b.route == r.route  # the buttons repeat the same (wrong) answer
        assert sim.stats()["wrong_answers"] == 1
        answers.append((r.route, round(r.fine_bearing, 9)))
    assert answers[0] == answers[1]
    route, fine = answers[0]
    wrong_leg = abs(fine - C_BEARING) > math.radians(15)
    wrong_turns = sum(a != b for a, b in zip(route, (Turn.STRAIGHT, Turn.RIGHT), strict=True))
    assert wrong_leg + wrong_turns == 1
    # over seeds, both kinds of mistake happen in tiny too
    kinds = set()
    for seed in range(20):
        sim = Simulator(person(misleads=True), seed)
        (r,) = step(sim, Utterance(sim.time, Question.DIRECTION, "Cafe"))
        kinds.add(abs(r.fine_bearing - C_BEARING) > math.radians(15))
    assert kinds == {True, False}
