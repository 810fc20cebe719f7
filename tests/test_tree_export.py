"""Exports: py_trees' XML format round-trips through py_trees' own parser; dot, unicode, PNG.

The XML test parses :func:`to_xml` output with
:func:`py_trees.parsers.behaviour_tree_xml.parse_behaviour_tree_xml` and checks that the
result is the tree :func:`build_tree` makes: same shape, classes, parameters, memory and
policies, the same absolute blackboard key on every wired port, and the same statuses on
every node over several ticks.
"""

from __future__ import annotations

import re

import py_trees
import pytest
from py_trees.parsers.behaviour_tree_xml import parse_behaviour_tree_xml
from test_tree_support import BEHAVIOURS, DATA, clean_blackboard  # noqa: F401

from ace_bt.tree import build_tree, load_tree, render_png, to_dot, to_unicode, to_xml, xml_registry
from ace_bt.tree.decorators import ConditionGuard

BB = py_trees.blackboard.Blackboard
UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-")
VALID = ["mission.yaml", "decorators.yaml", "params.yaml"]


def _same(a: py_trees.behaviour.Behaviour, b: py_trees.behaviour.Behaviour) -> None:
    plain = a.name.rsplit("/", 1)[-1]
    assert b.name == plain or b.name.endswith("." + plain), (a.name, b.name)
    if isinstance(a, ConditionGuard):
        assert type(b) is py_trees.composites.Sequence and b.memory is False
    else:
        assert type(a) is type(b), (a.name, type(a), type(b))
    for attr in ("memory", "num_failures", "num_success", "duration", "policy", "params"):
        if hasattr(a, attr) and attr != "policy":
            assert getattr(a, attr) == getattr(b, attr), (a.name, attr)
    if isinstance(a, py_trees.composites.Parallel):
        assert type(a.policy) is type(b.policy)
    if isinstance(a, py_trees.decorators.OneShot):
        assert a.policy == b.policy
    if hasattr(a, "_get_blackboard_key"):
        for port in {**a.input_ports(), **a.output_ports()}:
            key = a._get_blackboard_key(port)
            if not UUID.search(key):  # unwired ports get a private per-node key on both sides
                assert key == b._get_blackboard_key(port), (a.name, port)
    assert len(a.children) == len(b.children), a.name
    for ca, cb in zip(a.children, b.children, strict=True):
        _same(ca, cb)


def _run(root: py_trees.behaviour.Behaviour, ticks: int) -> list[list[str]]:
    BB.clear()
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup()
    BB.set("/error", None)
    out = []
    for i in range(ticks):
        BB.set("/time", 0.3 * i)
        tree.tick()
        out.append([n.status.name for n in root.iterate()])
    return out


@pytest.mark.parametrize("name", VALID)
def test_xml_round_trip(tmp_path, name) -> None:
    spec = load_tree(DATA / "valid" / name, BEHAVIOURS)
    xml = tmp_path / "tree.xml"
    xml.write_text(to_xml(spec))
    parsed = parse_behaviour_tree_xml(str(xml), node_registry=xml_registry(BEHAVIOURS))
    built = build_tree(spec).root
    _same(built, parsed)
    assert _run(build_tree(spec).root, 5) == _run(
        parse_behaviour_tree_xml(str(xml), node_registry=xml_registry(BEHAVIOURS)), 5
    )


def test_xml_subtree_keeps_namespace_and_aliases_absolute_keys() -> None:
    spec = load_tree(DATA / "valid" / "mission.yaml", BEHAVIOURS)
    xml = to_xml(spec)
    assert '<SubTree ID="pair@/first" name="first" abs__made="{made}" />' in xml
    assert '<consume name="Outside" expect="null" inp="{abs__made}" />' in xml
    assert '<Selector name="Mission" memory="false">' in xml


def test_xml_rejects_mapping_parameters(tmp_path) -> None:
    path = tmp_path / "t.yaml"
    path.write_text(
        "tree: t\nroot: {type: set_blackboard, name: S, params: {key: /x, value: {a: 1}}}\n"
    )
    spec = load_tree(path, BEHAVIOURS)
    with pytest.raises(ValueError, match="mapping"):
        to_xml(spec)


def test_unicode_and_dot_show_every_node() -> None:
    spec = load_tree(DATA / "valid" / "mission.yaml", BEHAVIOURS)
    text = to_unicode(spec)
    dot = to_dot(spec)
    for n in spec.iterate():
        assert n.display_name in text
    assert dot.startswith("digraph")
    assert dot.count("->") == len(spec) - 1


def test_render_png(tmp_path) -> None:
    spec = load_tree(DATA / "valid" / "mission.yaml", BEHAVIOURS)
    out = render_png(spec, tmp_path / "tree.png")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 10_000
