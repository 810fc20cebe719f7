"""The checked form of a tree file: :class:`TreeSpec` and :class:`NodeSpec`.

What it is: the data a tree YAML file becomes once parsed and validated (every node with its
resolved name, path, subtree namespace, file and line, typed parameters and the absolute
blackboard key of each port), plus the key-syntax helpers shared by the loader and the
exporters. A TreeSpec holds no py_trees objects: :func:`ace_bt.tree.build_tree` makes a fresh
py_trees tree from it, the exporters draw it. What it is not: the parser
(:mod:`ace_bt.tree.load`).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Literal

COMPOSITES = ("sequence", "selector", "parallel")
"""Composite node types."""

POLICIES = ("success_on_all", "success_on_one", "success_on_selected")
"""Parallel policies (py_trees' ParallelPolicy in snake case)."""

SEGMENT = r"[A-Za-z_][A-Za-z0-9_-]*"
KEY_RE = re.compile(rf"^/?{SEGMENT}(/{SEGMENT})*$")
"""A blackboard key: segments joined by ``/``, absolute when it starts with ``/``."""
REMAP_RE = re.compile(r"^\{([^{}]*)\}$")
NAMESPACE_RE = re.compile(rf"^{SEGMENT}$")


def ns_join(namespace: str, key: str) -> str:
    """``key`` made absolute under ``namespace`` (an absolute ``key`` is kept)."""
    if key.startswith("/"):
        return key
    return namespace.rstrip("/") + "/" + key


def camel(snake: str) -> str:
    """``follow_sidewalk`` → ``FollowSidewalk`` (the default name of a node)."""
    return "".join(part[:1].upper() + part[1:] for part in snake.split("_")) or snake


@dataclass
class NodeSpec:
    """One checked node.

    Attributes:
        kind: ``composite``, ``decorator`` or ``behaviour``.
        type: the YAML ``type`` (``sequence``, ``retry``, a behaviour's NAME).
        name: the node's name (unique within its subtree namespace).
        path: names from the root, ``/Mission/Ask/Approach``.
        namespace: the subtree namespace (``/`` outside subtrees, ``/Ask1`` inside).
        file, line: where the node is written.
        children: composite children, or a decorator's single child.
        memory: sequence/selector memory.
        policy, synchronise, selected: parallel policy, its flag, selected child names.
        params: the typed parameters (a dataclass instance).
        ports: ``{port: absolute key}`` for every wired port (remap, params, DEFAULT_KEYS);
            ports left out get py_trees' private per-node key.
        condition: an eternal_guard's condition subtree.
        cls: the behaviour class (or the ported decorator class).
        explicit_name: the YAML gave ``name``.
        subtree: on the root node of a subtree instance, the subtree's ``tree`` name.
        included_at: on that root, the file and line of the ``subtree`` node naming it.
    """

    kind: Literal["composite", "decorator", "behaviour"]
    type: str
    name: str
    path: str
    namespace: str = "/"
    file: str | None = None
    line: int | None = None
    children: list[NodeSpec] = field(default_factory=list)
    memory: bool | None = None
    policy: str | None = None
    synchronise: bool = True
    selected: tuple[str, ...] = ()
    params: Any = None
    ports: dict[str, str] = field(default_factory=dict)
    condition: NodeSpec | None = None
    cls: type | None = None
    explicit_name: bool = False
    subtree: str | None = None
    included_at: tuple[str | None, int | None] | None = None

    @property
    def qualified_name(self) -> str:
        """The name with its subtree namespace, ``/Ask1/Approach`` (unique in a tree)."""
        return ns_join(self.namespace, self.name)

    @property
    def display_name(self) -> str:
        """The py_trees node name: the name, prefixed by the namespace inside a subtree."""
        return self.qualified_name[1:] if self.namespace != "/" else self.name

    def iterate(self) -> Iterator[NodeSpec]:
        """This node and every node below it (conditions before children), depth first."""
        yield self
        if self.condition is not None:
            yield from self.condition.iterate()
        for child in self.children:
            yield from child.iterate()


@dataclass
class TreeSpec:
    """A checked tree file: its name, file, root node and top-level parameter values."""

    name: str
    file: str | None
    root: NodeSpec
    params: dict[str, Any] = field(default_factory=dict)

    def iterate(self) -> Iterator[NodeSpec]:
        """Every node, depth first."""
        return self.root.iterate()

    def find(self, name: str) -> NodeSpec:
        """The node whose path, qualified name or name is ``name`` (KeyError if none)."""
        for node in self.iterate():
            if name in (node.path, node.qualified_name, node.name, node.display_name):
                return node
        raise KeyError(name)

    def __len__(self) -> int:
        return sum(1 for _ in self.iterate())
