"""Valid trees build into py_trees and tick with the statuses py_trees' semantics give.

Memory on sequences and selectors, parallel policies, decorators (on simulated time where
time matters), remapping that routes data through the blackboard, subtree parameter
overrides and namespaces, default names, and the generic behaviours.
"""

from __future__ import annotations

import textwrap

import py_trees
import pytest
from py_trees.common import Status
from test_tree_support import BEHAVIOURS, DATA, clean_blackboard, tick_statuses  # noqa: F401

from ace_bt.plugins import Registry, make_plugin_manager
from ace_bt.tree import AceBehaviour, build_tree, load_tree
from ace_bt.tree.decorators import ConditionGuard, SimTimeout

BB = py_trees.blackboard.Blackboard


def tree_from(tmp_path, text: str, **kwargs):
    path = tmp_path / "t.yaml"
    path.write_text(textwrap.dedent(text))
    spec = load_tree(path, BEHAVIOURS, **kwargs)
    tree = build_tree(spec)
    tree.setup()
    return spec, tree


def node(tree, name):
    return next(n for n in tree.root.iterate() if n.name == name)


@pytest.mark.parametrize(("memory", "first_ticks"), [(True, 1), (False, 2)])
def test_sequence_memory(tmp_path, memory, first_ticks) -> None:
    _, tree = tree_from(
        tmp_path,
        f"""
        tree: t
        root:
          type: sequence
          name: Seq
          memory: {str(memory).lower()}
          children:
            - {{type: script, name: A}}
            - {{type: script, name: B, params: {{statuses: [running, success]}}}}
        """,
    )
    assert tick_statuses(tree, 2) == ["RUNNING", "SUCCESS"]
    assert node(tree, "A").ticks == first_ticks
    assert node(tree, "B").ticks == 2


def test_priority_selector_preempts_running_child(tmp_path) -> None:
    _, tree = tree_from(
        tmp_path,
        """
        tree: t
        root:
          type: selector
          name: Sel
          memory: false
          children:
            - {type: script, name: High, params: {statuses: [failure, success]}}
            - {type: script, name: Low, params: {statuses: [running]}}
        """,
    )
    assert tick_statuses(tree, 2) == ["RUNNING", "SUCCESS"]
    assert node(tree, "Low").status == Status.INVALID
    assert node(tree, "Low").terminated == [Status.INVALID]


def test_selector_with_memory_keeps_running_child(tmp_path) -> None:
    _, tree = tree_from(
        tmp_path,
        """
        tree: t
        root:
          type: selector
          name: Sel
          memory: true
          children:
            - {type: script, name: High, params: {statuses: [failure, success]}}
            - {type: script, name: Low, params: {statuses: [running, running, success]}}
        """,
    )
    assert tick_statuses(tree, 3) == ["RUNNING", "RUNNING", "SUCCESS"]
    assert node(tree, "High").ticks == 1


@pytest.mark.parametrize(
    ("policy", "extra", "expected"),
    [
        ("success_on_all", "", ["RUNNING", "SUCCESS"]),
        ("success_on_one", "", ["SUCCESS", "SUCCESS"]),
        ("success_on_selected", "selected: [Quick]", ["SUCCESS", "SUCCESS"]),
        ("success_on_selected", "selected: [Slow]", ["RUNNING", "SUCCESS"]),
    ],
)
def test_parallel_policies(tmp_path, policy, extra, expected) -> None:
    _, tree = tree_from(
        tmp_path,
        f"""
        tree: t
        root:
          type: parallel
          name: Par
          policy: {policy}
          {extra}
          children:
            - {{type: script, name: Quick}}
            - {{type: script, name: Slow, params: {{statuses: [running, success]}}}}
        """,
    )
    assert tick_statuses(tree, 2) == expected


@pytest.mark.parametrize(
    ("decorator", "params", "child", "expected"),
    [
        ("retry", "{num_failures: 3}", "[failure]", ["RUNNING", "RUNNING", "FAILURE"]),
        ("retry", "{num_failures: 3}", "[failure, success]", ["RUNNING", "SUCCESS"]),
        ("repeat", "{num_success: 2}", "[success]", ["RUNNING", "SUCCESS"]),
        ("inverter", "{}", "[success]", ["FAILURE"]),
        ("success_is_failure", "{}", "[success]", ["FAILURE"]),
        ("failure_is_success", "{}", "[failure]", ["SUCCESS"]),
        ("running_is_failure", "{}", "[running]", ["FAILURE"]),
        ("running_is_success", "{}", "[running]", ["SUCCESS"]),
        ("failure_is_running", "{}", "[failure]", ["RUNNING"]),
        ("success_is_running", "{}", "[success]", ["RUNNING"]),
        ("pass_through", "{}", "[running, failure]", ["RUNNING", "FAILURE"]),
        ("one_shot", "{}", "[failure, success]", ["FAILURE", "FAILURE"]),
        (
            "one_shot",
            "{policy: on_successful_completion}",
            "[failure, success]",
            ["FAILURE", "SUCCESS", "SUCCESS"],
        ),
    ],
)
def test_decorators(tmp_path, decorator, params, child, expected) -> None:
    _, tree = tree_from(
        tmp_path,
        f"""
        tree: t
        root:
          type: {decorator}
          name: Deco
          params: {params}
          child: {{type: script, name: Child, params: {{statuses: {child}}}}}
        """,
    )
    assert tick_statuses(tree, len(expected)) == expected


def test_timeout_runs_on_simulated_time(tmp_path) -> None:
    _, tree = tree_from(
        tmp_path,
        """
        tree: t
        root:
          type: timeout
          name: Limit
          params: {duration: 3.0}
          child: {type: running, name: Busy}
        """,
    )
    assert isinstance(tree.root, SimTimeout)
    got = []
    for t in (0.0, 2.0, 3.0, 3.5):
        BB.set("/time", t)
        tree.tick()
        got.append(tree.root.status.name)
    assert got == ["RUNNING", "RUNNING", "RUNNING", "FAILURE"]
    assert node(tree, "Busy").status == Status.INVALID


def test_wait_counts_simulated_seconds(tmp_path) -> None:
    _, tree = tree_from(
        tmp_path,
        """
        tree: t
        root: {type: wait, name: Pause, params: {seconds: 1.0}}
        """,
    )
    got = []
    for t in (10.0, 10.5, 10.99, 11.0):
        BB.set("/time", t)
        tree.tick()
        got.append(tree.root.status.name)
    assert got == ["RUNNING", "RUNNING", "RUNNING", "SUCCESS"]


def test_eternal_guard_stops_child_when_condition_fails(tmp_path) -> None:
    _, tree = tree_from(
        tmp_path,
        """
        tree: t
        root:
          type: eternal_guard
          name: Guard
          condition: {type: check_blackboard, name: Ok, params: {key: /ok, value: true}}
          child: {type: script, name: Work, params: {statuses: [running]}}
        """,
        provided=["/ok"],
    )
    assert isinstance(tree.root, ConditionGuard)
    BB.set("/ok", True)
    assert tick_statuses(tree, 2) == ["RUNNING", "RUNNING"]
    BB.set("/ok", False)
    assert tick_statuses(tree, 1) == ["FAILURE"]
    work = node(tree, "Work")
    assert work.status == Status.INVALID
    assert work.ticks == 2
    assert [n.name for n in tree.root.iterate()] == ["Ok", "Work", "Guard"]


def test_remap_routes_data_between_behaviours(tmp_path) -> None:
    spec, tree = tree_from(
        tmp_path,
        """
        tree: t
        root:
          type: sequence
          name: Flow
          memory: true
          children:
            - {type: produce, name: P, params: {value: 42}, remap: {out: "{answer}"}}
            - type: consume
              name: C
              params: {expect: 42}
              remap: {inp: "{answer}", seen: "{/copy}"}
        """,
    )
    assert spec.find("C").ports == {"inp": "/answer", "seen": "/copy"}
    assert tick_statuses(tree, 1) == ["SUCCESS"]
    assert BB.get("/answer") == 42
    assert BB.get("/copy") == 42


def test_unremapped_output_is_private_to_its_node(tmp_path) -> None:
    _, tree = tree_from(
        tmp_path,
        """
        tree: t
        root:
          type: sequence
          name: Two
          memory: true
          children:
            - {type: produce, name: P1, params: {value: 1}}
            - {type: produce, name: P2, params: {value: 2}}
        """,
    )
    tree.tick()
    values = sorted(v for k, v in BB.storage.items() if k.endswith("/out"))
    assert values == [1, 2]


def test_subtree_overrides_and_namespaces(tmp_path) -> None:
    spec = load_tree(DATA / "valid" / "mission.yaml", BEHAVIOURS)
    tree = build_tree(spec)
    tree.setup()
    BB.set("/error", None)
    for t in (0.0, 0.6, 1.2):
        BB.set("/time", t)
        tree.tick()
    assert tree.root.status == Status.SUCCESS
    # the override (v: 5) took effect in the first instance; the second kept the default 1
    assert BB.get("/first/out") == 5
    assert BB.get("/first/done") == 5
    assert BB.get("/second/done") == 1
    # the second instance's remap sent its `out` to an absolute key, not /second/out
    assert BB.get("/second_out") == 1
    assert not BB.exists("/second/out")
    assert spec.find("/Mission/Work/first/Pair/Give").namespace == "/first"
    assert spec.find("/Mission/Work/second/Pair/Give").display_name == "second/Give"


def test_error_code_branch(tmp_path) -> None:
    text = """
        tree: t
        root:
          type: selector
          name: Recover
          memory: false
          children:
            - type: sequence
              name: OnNoPath
              memory: true
              children:
                - {type: error_is, params: {codes: [no_path, goal_occupied]}}
                - {type: set_blackboard, params: {key: /recovered, value: true}}
            - {type: fail}
    """
    _, tree = tree_from(tmp_path, text)
    BB.set("/error", None)
    assert tick_statuses(tree, 1) == ["FAILURE"]
    BB.set("/error", "goal_occupied")
    assert tick_statuses(tree, 1) == ["SUCCESS"]
    assert BB.get("/recovered") is True


@pytest.mark.parametrize(
    ("op", "value", "stored", "expected"),
    [
        ("==", 3, 3, "SUCCESS"),
        ("!=", 3, 3, "FAILURE"),
        ("<", 5, 3, "SUCCESS"),
        (">=", 5, 3, "FAILURE"),
        ("in", [1, 2, 3], 3, "SUCCESS"),
        ("<", 5, "text", "FAILURE"),
        ("exists", None, 0, "SUCCESS"),
        ("exists", None, None, "FAILURE"),
        ("is_none", None, None, "SUCCESS"),
    ],
)
def test_check_blackboard(tmp_path, op, value, stored, expected) -> None:
    _, tree = tree_from(
        tmp_path,
        f"""
        tree: t
        root:
          type: check_blackboard
          params: {{key: /x, op: "{op}", value: {value!r}}}
        """.replace("None", "null"),
        provided=["/x"],
    )
    BB.set("/x", stored)
    assert tick_statuses(tree, 1) == [expected]


def test_subtree_params_and_dollar_escape(tmp_path) -> None:
    spec = load_tree(DATA / "valid" / "params.yaml", BEHAVIOURS, params={"speed": 2})
    assert spec.root.params.speed == 2.0
    assert spec.root.params.label == "$speed"
    assert spec.params == {"speed": 2}


def test_default_names_are_unique(tmp_path) -> None:
    spec, _ = tree_from(
        tmp_path,
        """
        tree: t
        root:
          type: selector
          memory: false
          children:
            - {type: succeed}
            - {type: succeed}
            - type: sequence
              memory: true
              children: [{type: succeed}, {type: fail}]
        """,
    )
    names = [n.path for n in spec.iterate()]
    assert names == [
        "/Selector",
        "/Selector/Selector.Succeed1",
        "/Selector/Selector.Succeed2",
        "/Selector/Sequence",
        "/Selector/Sequence/Sequence.Succeed",
        "/Selector/Sequence/Fail",
    ]


def test_same_names_in_two_subtree_instances_are_fine() -> None:
    spec = load_tree(DATA / "valid" / "mission.yaml", BEHAVIOURS)
    quals = [n.qualified_name for n in spec.iterate()]
    assert len(quals) == len(set(quals))
    assert "/first/Give" in quals
    assert "/second/Give" in quals


def test_registry_from_plugins_has_generic_behaviours() -> None:
    reg = Registry.collect(make_plugin_manager())
    for name in ("succeed", "fail", "running", "wait", "check_blackboard", "set_blackboard"):
        assert issubclass(reg.behaviours[name], AceBehaviour)
    assert "error_is" in reg.behaviours


def test_behaviour_init_is_light_and_params_default() -> None:
    cls = BEHAVIOURS["drive"]
    with pytest.raises(Exception, match="missing required parameter 'speed'"):
        cls("x")  # no params at all: Drive needs speed
    b = BEHAVIOURS["produce"]("p")
    assert b.params.value == 1
    with pytest.raises(TypeError, match="clash"):

        class Bad(AceBehaviour):
            NAME = "bad"
            Params = BEHAVIOURS["produce"].Params
            OUTPUT_PORTS = {"value": py_trees.ports.PortInformation(int)}  # noqa: RUF012


def test_selected_follows_renamed_default_names(tmp_path) -> None:
    spec, tree = tree_from(
        tmp_path,
        """
        tree: t
        root:
          type: parallel
          name: Par
          policy: success_on_selected
          selected: [Succeed]
          children:
            - {type: succeed}
            - {type: running}
            - type: sequence
              memory: true
              children: [{type: succeed}]
        """,
    )
    assert spec.root.selected == ("Par.Succeed",)
    assert tick_statuses(tree, 1) == ["SUCCESS"]


def test_errors_of_a_subtree_included_twice_are_reported_once(tmp_path) -> None:
    (tmp_path / "sub.yaml").write_text("tree: sub\nroot: {type: drive, params: {speed: x}}\n")
    path = tmp_path / "t.yaml"
    path.write_text(
        "tree: t\nroot:\n  type: sequence\n  memory: true\n  children:\n"
        "    - {type: subtree, file: sub.yaml, name: a}\n"
        "    - {type: subtree, file: sub.yaml, name: b}\n"
    )
    from ace_bt.tree import validate_tree_file

    (error,) = validate_tree_file(path, BEHAVIOURS)
    assert error.where == "/Sequence/a/Drive"
    assert error.file == str(tmp_path / "sub.yaml")
