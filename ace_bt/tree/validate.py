"""Whole-tree checks of a parsed tree: node names and blackboard wiring.

What it is: :func:`check_tree`, run by :func:`ace_bt.tree.load_tree` once every node is
parsed. It settles default names (an unnamed node whose CamelCase type is already taken in
its subtree namespace is qualified by its parent's name), reports duplicate explicit names
(after subtree namespacing), and reports every input port that no one writes: not an output
port of the tree, not a key the runner writes (``BLACKBOARD_KEYS`` with writer ``runner``),
and with no default value. Output and input ports wired to one key must agree on its type.
What it is not: per-node checks (:mod:`ace_bt.tree.load`).
"""

from __future__ import annotations

from collections import defaultdict

from ace_bt.errors import InputError
from ace_bt.hookspecs import BLACKBOARD_KEYS
from ace_bt.tree.spec import NodeSpec, TreeSpec
from ace_bt.validation import did_you_mean

RUNNER_KEYS = frozenset(k for k, v in BLACKBOARD_KEYS.items() if v.writer == "runner")
"""Keys the runner writes before every tick."""


def _parents(root: NodeSpec) -> dict[int, NodeSpec]:
    out: dict[int, NodeSpec] = {}
    for node in root.iterate():
        for child in (*([node.condition] if node.condition else []), *node.children):
            out[id(child)] = node
    return out


def _settle_names(spec: TreeSpec) -> list[InputError]:
    """Qualify clashing default names; report clashing explicit names."""
    errors: list[InputError] = []
    instances: dict[str, NodeSpec] = {}
    for node in spec.iterate():
        if node.subtree is None:
            continue
        first = instances.setdefault(node.namespace, node)
        if first is not node:
            file, line = node.included_at or (node.file, node.line)
            was = first.included_at or (first.file, first.line)
            errors.append(
                InputError(
                    f"subtree namespace {node.namespace} is used twice (also at "
                    f"{was[0]}:{was[1]}): give the subtrees different `name`s",
                    file,
                    line,
                    node.path.rsplit("/", 1)[0],
                )
            )
    if errors:
        return errors
    parents = _parents(spec.root)
    for _ in range(4):
        groups: dict[str, list[NodeSpec]] = defaultdict(list)
        for node in spec.iterate():
            groups[node.qualified_name].append(node)
        clashes = [g for g in groups.values() if len(g) > 1]
        renames: list[tuple[NodeSpec, str]] = []
        for group in clashes:
            for node in group:
                if node.explicit_name:
                    continue
                parent = parents.get(id(node))
                same = [c for c in parent.children if c.name == node.name] if parent else [node]
                suffix = str(same.index(node) + 1) if len(same) > 1 and node in same else ""
                prefix = f"{parent.name}." if parent else ""
                renames.append((node, f"{prefix}{node.name}{suffix}"))
        for node, name in renames:
            parent = parents.get(id(node))
            if parent is not None and node.name in parent.selected:
                i = parent.selected.index(node.name)
                parent.selected = (*parent.selected[:i], name, *parent.selected[i + 1 :])
            node.name = name
        if not renames:
            break
    seen: dict[str, NodeSpec] = {}
    for node in spec.iterate():
        first = seen.setdefault(node.qualified_name, node)
        if first is not node:
            errors.append(
                InputError(
                    f"duplicate node name {node.name!r} in namespace {node.namespace} "
                    f"(also at {first.file}:{first.line}, {first.path})",
                    node.file,
                    node.line,
                    node.path,
                )
            )
    _repath(spec.root, "")
    return errors


def _repath(node: NodeSpec, parent: str) -> None:
    if node.subtree is not None:  # the root of a subtree instance: its namespace first
        parent = f"{parent}/{node.namespace.rsplit('/', 1)[-1]}"
    node.path = f"{parent}/{node.name}"
    for child in (*([node.condition] if node.condition else []), *node.children):
        _repath(child, node.path)


def _tn(tp: object) -> str:
    return getattr(tp, "__name__", str(tp))


def _types_agree(a: object, b: object) -> bool:
    if not (isinstance(a, type) and isinstance(b, type)) or object in (a, b):
        return True
    return issubclass(a, b) or issubclass(b, a)


def _key_type(key: str) -> object:
    """The type BLACKBOARD_KEYS gives ``key`` when it is a class (else ``object``)."""
    entry = BLACKBOARD_KEYS.get(key)
    return entry.type if entry is not None and isinstance(entry.type, type) else object


def _check_ports(spec: TreeSpec, provided: frozenset[str]) -> list[InputError]:
    errors: list[InputError] = []

    def err(node: NodeSpec, msg: str, hint: str | None = None) -> None:
        errors.append(InputError(msg, node.file, node.line, node.path, hint))

    writers: dict[str, tuple[NodeSpec, object]] = {}
    ported = [n for n in spec.iterate() if n.cls is not None]
    for node in ported:
        for port, info in getattr(node.cls, "OUTPUT_PORTS", {}).items():
            key = node.ports.get(port)
            if key is None:
                continue
            if key in RUNNER_KEYS:
                err(node, f"output port {port!r} writes {key}, which the runner writes")
            elif not _types_agree(_key_type(key), info.data_type):
                err(
                    node,
                    f"output port {port!r} writes {_tn(info.data_type)} to {key}, "
                    f"which holds {_tn(_key_type(key))}",
                )
            writers.setdefault(key, (node, info.data_type))
    known = sorted({*writers, *RUNNER_KEYS, *provided})
    for node in ported:
        for port, info in getattr(node.cls, "INPUT_PORTS", {}).items():
            optional = info.has_default or not info.required
            key = node.ports.get(port)
            if key is None:
                if not optional:
                    err(
                        node,
                        f"input port {port!r} is not connected: remap it "
                        f'(remap: {{{port}: "{{key}}"}})',
                    )
                continue
            tp = writers[key][1] if key in writers else _key_type(key)
            if not _types_agree(tp, info.data_type):
                source = f"{writers[key][0].path} writes" if key in writers else "it holds"
                err(
                    node,
                    f"input port {port!r} reads {key} as {_tn(info.data_type)}, "
                    f"but {source} {_tn(tp)}",
                )
            elif not optional and key not in {*writers, *RUNNER_KEYS, *provided}:
                err(
                    node,
                    f"input port {port!r} reads {key}, which no node in the tree "
                    "writes and the runner does not provide",
                    did_you_mean(key, known),
                )
    return errors


def check_tree(spec: TreeSpec, provided: frozenset[str] = frozenset()) -> list[InputError]:
    """Settle names and check wiring; returns the errors (empty when the tree is sound).

    Args:
        spec: a parsed tree (names are updated in place).
        provided: extra keys someone outside the tree writes (e.g. a test's fixture).
    """
    return [*_settle_names(spec), *_check_ports(spec, provided)]
