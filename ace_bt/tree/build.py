"""Building a py_trees tree from a checked :class:`~ace_bt.tree.spec.TreeSpec`.

What it is: :func:`build_tree` (a :class:`py_trees.trees.BehaviourTree`) and
:func:`build_node`: composites, decorators and behaviours instantiated with their parameters,
and every ported node's ``setup_ports`` called with the spec's absolute keys and its subtree
namespace, exactly as py_trees' XML parser wires ports. Nothing is set up or ticked here
(the runner calls ``tree.setup()``). What it is not: parsing or validation.
"""

from __future__ import annotations

import py_trees
from py_trees.common import ParallelPolicy

from ace_bt.tree.decorators import DECORATORS, ConditionGuard
from ace_bt.tree.spec import NodeSpec, TreeSpec

Behaviour = py_trees.behaviour.Behaviour


def _policy(spec: NodeSpec, children: list[Behaviour]) -> ParallelPolicy.Base:
    if spec.policy == "success_on_one":
        return ParallelPolicy.SuccessOnOne()
    if spec.policy == "success_on_selected":
        chosen = [
            c for c, s in zip(children, spec.children, strict=True) if s.name in spec.selected
        ]
        return ParallelPolicy.SuccessOnSelected(children=chosen, synchronise=spec.synchronise)
    return ParallelPolicy.SuccessOnAll(synchronise=spec.synchronise)


def build_node(spec: NodeSpec) -> Behaviour:
    """One node and everything below it, ports wired."""
    name = spec.display_name
    children = [build_node(c) for c in spec.children]
    node: Behaviour
    if spec.kind == "composite":
        if spec.type == "sequence":
            node = py_trees.composites.Sequence(
                name=name, memory=bool(spec.memory), children=children
            )
        elif spec.type == "selector":
            node = py_trees.composites.Selector(
                name=name, memory=bool(spec.memory), children=children
            )
        else:
            node = py_trees.composites.Parallel(
                name=name, policy=_policy(spec, children), children=children
            )
    elif spec.kind == "decorator":
        if spec.type == "eternal_guard":
            assert spec.condition is not None
            node = ConditionGuard(
                name=name, child=children[0], condition=build_node(spec.condition)
            )
        else:
            node = DECORATORS[spec.type].factory(name, children[0], spec.params)
    else:
        assert spec.cls is not None
        node = spec.cls(name, spec.params)
    if hasattr(node, "setup_ports"):
        node.setup_ports(port_remappings=dict(spec.ports), subtree_namespace=spec.namespace)
    return node


def build_tree(spec: TreeSpec) -> py_trees.trees.BehaviourTree:
    """A fresh py_trees tree for ``spec`` (behaviours instantiated, ports set up, not set up).

    Args:
        spec: a tree from :func:`ace_bt.tree.load_tree`.

    Returns:
        The :class:`py_trees.trees.BehaviourTree`; call ``setup()`` before ticking.
    """
    return py_trees.trees.BehaviourTree(root=build_node(spec.root))
