"""Mission trees: YAML tree files to py_trees (loading, validation, building, export).

What it is: the public API of the tree machinery, re-exported from its modules —
:class:`AceBehaviour` (:mod:`~ace_bt.tree.behaviour`), :func:`load_tree` and
:func:`validate_tree_file` (:mod:`~ace_bt.tree.load`, :mod:`~ace_bt.tree.validate`),
:class:`TreeSpec` (:mod:`~ace_bt.tree.spec`), :func:`build_tree` (:mod:`~ace_bt.tree.build`)
and the exporters (:mod:`~ace_bt.tree.export`). What it is not: the behaviours themselves
(:mod:`ace_bt.behaviours` and plugins) or the runner that ticks the tree.
"""

from __future__ import annotations

from ace_bt.tree.behaviour import AceBehaviour, PortInformation
from ace_bt.tree.build import build_node, build_tree
from ace_bt.tree.export import render_png, to_dot, to_unicode, to_xml, xml_registry
from ace_bt.tree.load import load_tree, validate_tree_file
from ace_bt.tree.spec import NodeSpec, TreeSpec

__all__ = [
    "AceBehaviour",
    "NodeSpec",
    "PortInformation",
    "TreeSpec",
    "build_node",
    "build_tree",
    "load_tree",
    "render_png",
    "to_dot",
    "to_unicode",
    "to_xml",
    "validate_tree_file",
    "xml_registry",
]
