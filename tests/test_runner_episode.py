"""The episode runner on a stand-in simulator: step order, end conditions, errors, outputs."""

from __future__ import annotations

import json

import py_trees
import pytest
from py_trees.blackboard import Blackboard
from py_trees.common import Status
from test_runner_fakes import FakeSim, fake_registry, selections

from ace_bt.messages import NavState, Question, Utterance
from ace_bt.paths import data_dir
from ace_bt.plugins import PluginFailure
from ace_bt.runner.episode import SUMMARY_FIELDS, EpisodeConfig, run_episode
from ace_bt.runner.events import read_events
from ace_bt.tree import load_tree


@pytest.fixture
def registry():
    return fake_registry()[1]


def course_config(registry, tmp_path=None, **kw) -> EpisodeConfig:
    sels = kw.pop("sels", None) or selections(registry)
    tree = load_tree(data_dir("trees") / "course.yaml", registry.behaviours)
    defaults = dict(
        world={},
        selections=sels,
        tree=tree,
        seed=3,
        course=True,
        time_limit_s=60.0,
        out_dir=tmp_path,
        progress=False,
        simulator=FakeSim,
    )
    defaults.update(kw)
    return EpisodeConfig(**defaults)


def test_course_reaches_last_waypoint_and_writes_every_summary_field(registry, tmp_path):
    res = run_episode(course_config(registry, tmp_path))
    s = res.summary
    assert s["success"] is True and s["reason"] == "goal_reached"
    assert res.exit_code == 0
    assert set(SUMMARY_FIELDS) <= set(s)
    # course (3,0) → (6,0) → (6,3), corners cut by the 3 m lookahead: 6.7 m straight-line
    assert 6.5 < s["path_length_m"] < 12.0
    assert s["sim_time_s"] < 40.0
    assert s["slam_ate_m"] == pytest.approx(0.0, abs=1e-9)  # fake SLAM = perfect odometry
    assert s["oracles"] == []
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert set(SUMMARY_FIELDS) <= set(on_disk)
    assert (tmp_path / "map.png").stat().st_size > 1000
    events = read_events(tmp_path / "events.jsonl")
    assert events.types()[0] == "start" and events.types()[-1] == "end"
    assert events.first("behaviour", name="FollowCourse", status="RUNNING") is not None
    assert events.first("behaviour", name="FollowCourse", status="SUCCESS") is not None
    # (3, 0) lies within the 3 m lookahead of the start: one plan for each other waypoint
    assert len(events.of("nav", event="goal")) == 2
    assert len(events.of("nav", event="planned")) == 2
    assert events.of("nav", event="path_invalid") == []
    assert events.first("sim", event="pedestrian_started")["id"] == "anna"


def test_same_seed_gives_byte_identical_event_log(registry, tmp_path):
    run_episode(course_config(registry, tmp_path / "a"))
    run_episode(course_config(registry, tmp_path / "b"))
    a = (tmp_path / "a" / "events.jsonl").read_bytes()
    b = (tmp_path / "b" / "events.jsonl").read_bytes()
    assert a == b and len(a) > 500
    assert b"wall" not in a


def test_time_limit_ends_the_episode(registry):
    res = run_episode(course_config(registry, time_limit_s=2.0))
    assert res.summary["reason"] == "time_limit" and not res.summary["success"]
    assert res.summary["sim_time_s"] == pytest.approx(2.0, abs=0.051)
    assert res.exit_code == 1


def test_stuck_detector_fires_after_the_window(registry):
    cfg = course_config(registry, sels=selections(registry, local="frozen"), stuck_window_s=3.0)
    res = run_episode(cfg)
    assert res.summary["reason"] == "stuck"
    assert 3.0 <= res.summary["sim_time_s"] <= 3.2


def test_planning_error_reaches_error_and_nav_status_before_next_tick(registry):
    seen: list[tuple[object, object]] = []

    class Watch(py_trees.behaviour.Behaviour):
        def update(self):
            st = Blackboard.storage.get("/nav/status")
            seen.append((Blackboard.storage.get("/error"), st.error if st else None))
            return Status.RUNNING

    tree = load_tree(data_dir("trees") / "course.yaml", registry.behaviours)
    from ace_bt.tree import build_tree

    bt = build_tree(tree)
    root = py_trees.composites.Parallel(
        "Root", py_trees.common.ParallelPolicy.SuccessOnOne(), children=[Watch("watch"), bt.root]
    )
    sels = selections(registry, planner=("line", {"fail_calls": 2}))
    res = run_episode(course_config(registry, sels=sels, tree=root))
    assert res.summary["success"]
    assert ("no_path", "no_path") in seen
    first = seen.index(("no_path", "no_path"))
    assert all(e == (None, None) for e in seen[:first])
    assert res.events.first("nav", event="failed")["error"] == "no_path"


def test_plugin_error_mid_step_fails_the_behaviour_with_its_name_and_stage(registry, tmp_path):
    sels = selections(registry, local=("boom_local", {"after": 10}))
    res = run_episode(course_config(registry, tmp_path, sels=sels))
    s = res.summary
    assert s["reason"] == "plugin_error" and not s["success"]
    err = res.events.first("plugin_error")
    assert err["stage"] == "local" and err["plugin"] == "boom_local"
    assert "exploded" in err["message"]
    assert res.events.first("behaviour", name="FollowCourse", status="FAILURE") is not None
    assert s["plugin_errors"][0]["plugin"] == "boom_local"


def test_plugin_error_in_optional_stage_is_reported_and_the_episode_goes_on(registry):
    sels = selections(registry, tracking=("boom", {"after": 5}))
    res = run_episode(course_config(registry, sels=sels))
    assert res.summary["success"]
    assert [e["stage"] for e in res.events.of("plugin_error")] == ["tracking"]


def test_plugin_raising_in_setup_is_a_plugin_failure(registry):
    sels = selections(registry, tracking=("boom", {"in_setup": True}))
    with pytest.raises(PluginFailure, match=r"tracking plugin 'boom'.*cannot start"):
        run_episode(course_config(registry, sels=sels))


def test_stage_period_is_respected(registry):
    from ace_bt.runner.episode import Episode

    ep = Episode(
        course_config(registry, sels=selections(registry, tracking="slow"), time_limit_s=5)
    )
    ep.run()
    calls = ep.perception.stages.objects["tracking"].calls
    assert calls == pytest.approx(5.0 / 0.5, abs=1)
    assert ep.perception.stages.objects["slam"].calls == ep.steps


def test_only_ground_truth_gets_the_oracle(registry):
    from ace_bt.runner.episode import Episode

    ep = Episode(course_config(registry, sels=selections(registry, slam="ground_truth")))
    assert ep.perception.stages.objects["slam"].oracle is not None
    ep2 = Episode(course_config(registry))
    assert ep2.perception.stages.objects["slam"].oracle is None
    res = ep.run()
    assert res.summary["oracles"] == ["slam:ground_truth"]
    assert res.events.first("oracle")["stage"] == "slam"


def test_dialogue_utterances_and_replies_are_logged_in_order(registry):
    class Ask(py_trees.behaviour.Behaviour):
        def initialise(self):
            self.asked = False

        def update(self):
            if not self.asked:
                Blackboard.storage["/hri/say"] = Utterance(0.0, Question.DIRECTION, "Marienplatz")
                self.asked = True
                return Status.RUNNING
            reply = Blackboard.storage.get("/hri/reply")
            return Status.SUCCESS if reply is not None else Status.RUNNING

    res = run_episode(course_config(registry, tree=Ask("ask"), course=False))
    assert res.summary["success"] and res.summary["interactions"] == 1  # the fake's count
    assert res.summary["carriageway_unled_s"] == 0.0
    res.events.assert_order(
        lambda e: e["type"] == "dialogue" and e["role"] == "robot" and e["goal"] == "Marienplatz",
        lambda e: e["type"] == "dialogue" and e["role"] == "person" and e["kind"] == "dont_know",
    )


def test_until_predicate_and_nav_status(registry):
    res = run_episode(course_config(registry), until=lambda ep: ep.t >= 1.0)
    assert res.summary["reason"] == "until"
    assert Blackboard.storage["/nav/status"].state is NavState.ACTIVE


def test_episode_observer_hooks_are_called(registry):
    from ace_bt import hookimpl

    seen = {"start": 0, "event": 0, "end": 0}

    class Observer:
        @hookimpl
        def ace_episode_start(self, info):
            seen["start"] += 1

        @hookimpl
        def ace_episode_event(self, event):
            seen["event"] += 1

        @hookimpl
        def ace_episode_end(self, summary):
            seen["end"] += 1

    from ace_bt.plugins import make_observer_manager

    observers = make_observer_manager(autoload=False)
    observers.register(Observer())
    _, reg = fake_registry()
    res = run_episode(course_config(reg, observers=observers, time_limit_s=2.0))
    assert seen["start"] == 1 and seen["end"] == 1
    assert seen["event"] == len(res.events)
    with pytest.raises(ValueError, match="make_observer_manager"):
        run_episode(course_config(reg, observers=fake_registry()[0]))  # the stage manager


def test_exploration_is_skipped_when_no_behaviour_reads_it(registry):
    from ace_bt.runner.episode import Episode

    ep = Episode(course_config(registry, sels=selections(registry, exploration="count_goals")))
    res = ep.run()
    assert ep.perception.stages.objects["exploration"].calls == 0
    assert res.events.first("stage_skipped")["stage"] == "exploration"

    class ReadsGoals(py_trees.behaviour.Behaviour):
        def __init__(self):
            super().__init__("reads")
            self.bb = self.attach_blackboard_client()
            self.bb.register_key("/exploration/goals", access=py_trees.common.Access.READ)

        def update(self):
            return Status.RUNNING

    cfg = course_config(registry, sels=selections(registry, exploration="count_goals"))
    cfg.tree, cfg.time_limit_s = ReadsGoals(), 1.0
    ep = Episode(cfg)
    ep.run()
    assert ep.perception.stages.objects["exploration"].calls == ep.steps


def test_a_raising_behaviour_ends_the_episode_with_plugin_error(registry):
    class Broken(py_trees.behaviour.Behaviour):
        def update(self):
            if Blackboard.storage["/time"] > 0.5:
                raise KeyError("no such thing (test)")
            return Status.RUNNING

    root = py_trees.composites.Sequence("Seq", memory=False, children=[Broken("broken")])
    res = run_episode(course_config(registry, tree=root))
    assert res.summary["reason"] == "plugin_error"
    err = res.events.first("plugin_error")
    assert err["node"] == "broken" and err["stage"] == "behaviour"
    assert "KeyError" in err["message"]
    assert res.summary["sim_time_s"] == pytest.approx(0.55, abs=0.051)


def test_a_behaviour_raising_in_setup_is_a_plugin_failure(registry):
    class BadSetup(py_trees.behaviour.Behaviour):
        def setup(self, **kwargs):
            raise OSError("no camera (test)")

        def update(self):
            return Status.RUNNING

    with pytest.raises(PluginFailure, match=r"behaviour plugin 'bad'.*no camera"):
        run_episode(course_config(registry, tree=BadSetup("bad")))


def test_course_tree_gives_way_to_a_person_ahead(registry):
    from ace_bt.runner.episode import Episode

    ep = Episode(course_config(registry, sels=selections(registry, tracking="ghost")))
    ep.start()
    xs = {}
    while not ep.step():
        xs[round(ep.t, 2)] = ep.sim.x
    assert xs[1.5] == pytest.approx(xs[3.0], abs=1e-9)  # held still (FakeSim stops at once)
    assert xs[4.0] > xs[3.0] + 0.3  # and goes on once the person is gone
    assert ep.reason == "goal_reached"
