"""Written the way a user would: a test-only behaviour asks a scripted pedestrian, and the
event log shows the question and the reply in order (ace_bt.testing fixtures)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import pytest
from py_trees.common import Status

from ace_bt import hookimpl
from ace_bt.messages import HriReply, Question, Utterance
from ace_bt.paths import data_dir
from ace_bt.plugins import Registry, make_plugin_manager
from ace_bt.testing import check_plugin
from ace_bt.tree import AceBehaviour, PortInformation
from ace_bt.yamlio import load_yaml


@dataclass(frozen=True)
class AskOnceParams:
    goal: str = "Cafe"  # the place to ask about


class AskOnce(AceBehaviour):
    """Ask "how do I get to <goal>?" once; SUCCESS when a reply came."""

    NAME = "ask_once"
    Params = AskOnceParams
    INPUT_PORTS: ClassVar = {
        "reply": PortInformation(HriReply, required=False),
        "time": PortInformation(float),
    }
    OUTPUT_PORTS: ClassVar = {"say": PortInformation(Utterance)}
    DEFAULT_KEYS: ClassVar = {"reply": "/hri/reply", "time": "/time", "say": "/hri/say"}

    def initialise(self) -> None:
        self.asked = False

    def update(self) -> Status:
        if not self.asked:
            t = self.get_input("time")
            self._set_output("say", Utterance(t, Question.DIRECTION, self.params.goal))
            self.asked = True
            return Status.RUNNING
        if self.blackboard_client.exists("reply"):
            return Status.SUCCESS
        return Status.RUNNING


class AskStepByStep(AceBehaviour):
    """The dialogue protocol's steps one at a time: say one, wait for the reply that names it
    in ``in_reply_to`` on ``/hri/replies``, then the next; "thank you" needs no reply. FAILURE
    on a silence of HRI_REPLY_TIMEOUT_S (person_ignored)."""

    NAME = "ask_step_by_step"
    Params = AskOnceParams
    STEPS = (Question.HELP, Question.DIRECTION, Question.PICK, Question.ROUTE, Question.THANKS)
    INPUT_PORTS: ClassVar = {
        "replies": PortInformation(tuple, required=False),
        "time": PortInformation(float),
    }
    OUTPUT_PORTS: ClassVar = {"say": PortInformation(Utterance)}
    DEFAULT_KEYS: ClassVar = {"replies": "/hri/replies", "time": "/time", "say": "/hri/say"}
    heard: ClassVar[list] = []  # (utterance, reply) pairs, for the test to look at

    def initialise(self) -> None:
        self.step = 0
        self.asked: Utterance | None = None

    def update(self) -> Status:
        t = self.get_input("time")
        if self.asked is not None:
            replies = self.read("replies", ())
            mine = [r for r in replies if r.answers(self.asked)]
            if not mine:
                return Status.FAILURE if self.asked.unanswered(t) else Status.RUNNING
            AskStepByStep.heard.append((self.asked, mine[0]))
            self.asked = None
            self.step += 1
        question = self.STEPS[self.step]
        self.asked = Utterance(t, question, self.params.goal)
        self._set_output("say", self.asked)
        if question == Question.THANKS:
            return Status.SUCCESS
        return Status.RUNNING


class MyBehaviours:
    @hookimpl
    def ace_behaviours(self):
        return [AskOnce, AskStepByStep]


@pytest.fixture
def registry():
    pm = make_plugin_manager()
    pm.register(MyBehaviours(), name="my-behaviours")
    return Registry.collect(pm)


STAGES = {
    "slam": "rbpf_grid",
    "traversability": None,
    "roadmap": None,
    "exploration": None,
    "planner": "grid_astar",
    "local": "pure_pursuit",
}


def test_scripted_pedestrian_answers_in_order(
    tmp_path, registry, ace_world, ace_dialogue, ace_episode
):
    base = dict(load_yaml(data_dir("worlds") / "tiny.yaml"))
    # anna stands 1.5 m in front of the robot's start (0.85 m edge to edge), facing it
    base["pedestrians"] = [{"id": "anna", "at": [5.5, 14.0], "knows": True}]
    doc = ace_dialogue(base, "anna", [{"ask": "direction", "reply": "dont_know"}])
    world = ace_world(doc)
    tree = tmp_path / "ask.yaml"
    tree.write_text("tree: ask\nroot: {type: ask_once, params: {goal: Cafe}}\n")
    result = ace_episode(world, tree=tree, stages=STAGES, registry=registry, time_limit_s=10)
    # the tree succeeds once anna has answered, with the robot still at its start, far from
    # the Cafe: judged on the truth (SPEC "Outcome") that is wrong_place, not a success
    assert result.summary["reason"] == "wrong_place", result.summary
    assert result.summary["goal_distance_m"] > 3.0
    assert result.summary["interactions"] == 0  # asked for directions, not for help
    said = result.events.of("dialogue", role="robot")
    heard = result.events.of("dialogue", role="person")
    assert [e["question"] for e in said] == ["direction"] and said[0]["goal"] == "Cafe"
    assert [e["kind"] for e in heard] == ["dont_know"]
    result.events.assert_order(
        lambda e: e["type"] == "dialogue" and e["role"] == "robot",
        lambda e: e["type"] == "dialogue" and e["role"] == "person",
        lambda e: e["type"] == "end",
    )
    assert heard[0]["t"] > said[0]["t"]  # replies arrive on a later tick


def test_each_protocol_step_gets_its_reply_on_hri_replies(
    tmp_path, registry, ace_world, ace_dialogue, ace_episode
):
    base = dict(load_yaml(data_dir("worlds") / "tiny.yaml"))
    base["pedestrians"] = [{"id": "anna", "at": [5.5, 14.0], "knows": True}]
    script = [
        {"ask": "help", "reply": "yes"},
        {"ask": "direction", "point_to": "C", "route": ["straight", "right"]},
    ]
    world = ace_world(ace_dialogue(base, "anna", script))
    tree = tmp_path / "steps.yaml"
    tree.write_text("tree: steps\nroot: {type: ask_step_by_step, params: {goal: Cafe}}\n")
    AskStepByStep.heard.clear()
    result = ace_episode(world, tree=tree, stages=STAGES, registry=registry, time_limit_s=20)
    # the tree ends after the last step, with the robot at its start: wrong_place on the truth
    assert result.summary["reason"] == "wrong_place", result.summary
    assert result.summary["interactions"] == 1
    heard = AskStepByStep.heard
    assert [u.question for u, _ in heard] == ["help", "direction", "pick", "route"]
    assert all(r.in_reply_to == u and r.question == u.question for u, r in heard)
    kinds = [r.kind for _, r in heard]
    assert kinds == ["yes", "answer", "answer", "answer"]
    (_, point), (_, pick), (_, buttons) = heard[1:]
    assert point.coarse_bearing is not None and point.fine_bearing is not None
    assert pick.coarse_bearing is None and abs(pick.fine_bearing - point.fine_bearing) < 0.3
    assert buttons.route == ("straight", "right")  # the direction entry answers the buttons
    # the event log pairs each reply with the utterance it answers
    said = result.events.of("dialogue", role="robot")
    replied = result.events.of("dialogue", role="person")
    assert [e["question"] for e in said] == ["help", "direction", "pick", "route", "thanks"]
    assert [(e["in_reply_to"], e["asked_t"]) for e in replied] == [
        (e["question"], e["t"]) for e in said[:4]
    ]
    result.events.assert_order(
        *(
            lambda e, q=q, role=role: (
                e["type"] == "dialogue" and e["role"] == role and e["question"] == q
            )
            for q in ("help", "direction", "pick", "route")
            for role in ("robot", "person")
        ),
        lambda e: e["type"] == "dialogue" and e["question"] == "thanks",
    )


def test_pedestrian_out_of_earshot_gives_no_reply(
    tmp_path, registry, ace_world, ace_dialogue, ace_episode
):
    base = dict(load_yaml(data_dir("worlds") / "tiny.yaml"))
    base["pedestrians"] = [{"id": "anna", "at": [7.5, 14.0], "knows": True}]  # 2.85 m apart
    world = ace_world(ace_dialogue(base, "anna", [{"ask": "any", "reply": "yes"}]))
    tree = tmp_path / "ask.yaml"
    tree.write_text("tree: ask\nroot: {type: ask_once}\n")
    result = ace_episode(world, tree=tree, stages=STAGES, registry=registry, time_limit_s=3)
    assert result.summary["reason"] == "time_limit"
    assert len(result.events.of("dialogue", role="robot")) == 1
    assert result.events.of("dialogue", role="person") == []


def test_check_plugin_accepts_my_behaviours():
    assert check_plugin(MyBehaviours()) == ["behaviour ask_once", "behaviour ask_step_by_step"]


def test_check_plugin_reports_a_nondeterministic_stage():
    import random

    from ace_bt import StagePlugin
    from ace_bt.messages import Path

    class Jittery:
        def __init__(self, params, ctx):
            pass

        def plan(self, fused, roadmap, start, goal):
            import numpy as np

            return Path(0.0, np.array([start, (goal[0] + random.random(), goal[1])]))

    class P:
        @hookimpl
        def ace_planner_plugins(self):
            return [StagePlugin("jittery", "planner", Jittery, summary="random")]

    with pytest.raises(AssertionError, match="jittery: not deterministic"):
        check_plugin(P())


def test_until_event_stops_at_the_reply(tmp_path, registry, ace_world, ace_dialogue, ace_episode):
    from ace_bt.testing import until_event

    base = dict(load_yaml(data_dir("worlds") / "tiny.yaml"))
    base["pedestrians"] = [{"id": "anna", "at": [5.5, 14.0], "knows": True}]
    world = ace_world(ace_dialogue(base, "anna", [{"ask": "any", "reply": "refuse"}]))
    tree = tmp_path / "ask.yaml"
    tree.write_text("tree: ask\nroot: {type: ask_once}\n")
    result = ace_episode(
        world,
        tree=tree,
        stages=STAGES,
        registry=registry,
        until=until_event("dialogue", role="person"),
    )
    # stopped at the reply ("until"), or the tree finished on the same tick: far from the
    # Cafe, which the truth calls wrong_place
    assert result.summary["reason"] in ("until", "wrong_place")
    assert result.events.of("dialogue", role="person")[0]["kind"] == "refuse"
