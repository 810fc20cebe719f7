"""Parsing tree YAML files (and their subtrees) into a :class:`~ace_bt.tree.spec.TreeSpec`.

What it is: :func:`load_tree` and :func:`validate_tree_file`. A tree file is ``tree: NAME``,
``root: NODE`` and optional ``params`` (defaults a subtree's nodes refer to as ``"$name"``).
Every node is checked here, before anything is instantiated or ticked, and every mistake is
collected as an :class:`~ace_bt.errors.InputError` with file, line, node path and a "did you
mean": keys, types, child counts, parameters, remaps, subtree files, include cycles. The
whole-tree checks (duplicate names, unconnected input ports) are in
:mod:`ace_bt.tree.validate`. Strings are never evaluated or imported: YAML is safe-loaded and
behaviours come only from the ``behaviours`` registry. What it is not: the py_trees builder
(:mod:`ace_bt.tree.build`).

Node format (SPEC "The mission tree")::

    type: sequence | selector      memory: bool (required), children: [NODE, ...]
    type: parallel                 policy: success_on_all | success_on_one |
                                   success_on_selected (+ selected: [child names]),
                                   synchronise: bool (optional), children
    type: <decorator>              child: NODE, params (retry: num_failures, ...)
    type: eternal_guard            condition: NODE, child: NODE
    type: <behaviour NAME>         params, remap: {port: "{key}" | "{/abs/key}"}
    type: subtree                  file, params (overrides), remap: {key: "{parent key}"},
                                   name (the namespace; default: the subtree's tree name)

``name`` is optional everywhere (default: the type in CamelCase, qualified by the parent's name
when that is ambiguous). A params value ``"$x"`` takes the enclosing file's parameter ``x``
(``"$$x"`` is the literal string ``"$x"``).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

from ace_bt.errors import InputError, InputErrors
from ace_bt.tree.nodes import NODE_KEYS, Ctx, NodeParser, describe
from ace_bt.tree.spec import KEY_RE, NAMESPACE_RE, NodeSpec, TreeSpec, ns_join
from ace_bt.validation import did_you_mean, kind_error
from ace_bt.yamlio import YamlMap, line_of, load_yaml, resolve_path

TOP_KEYS = ("tree", "root", "params", "description")


class _Loader(NodeParser):
    """One pass over a tree file and its subtrees, collecting every error."""

    # -- files ------------------------------------------------------------------------

    def read_file(self, path: Path, where: str | None) -> tuple[str, Any, YamlMap] | None:
        """(tree name, root node, declared params) of a tree file, or None after errors."""
        try:
            doc = load_yaml(path)
        except InputError as exc:
            self.errors.append(exc)
            return None
        except yaml.YAMLError as exc:  # raised before parsing starts (e.g. control chars)
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            self.errors.append(InputError(f"YAML error: {problem}", str(path)))
            return None
        file = str(path)
        if not isinstance(doc, dict):
            self.err(
                f"a tree file is a mapping with `tree` and `root`, got {describe(doc)}",
                file,
                line_of(doc) or 1,
                where,
            )
            return None
        wrong_kind = kind_error(doc, "tree", file, where)
        if wrong_kind is not None:
            self.errors.append(wrong_kind)
            return None
        if "tree" not in doc:
            self.err("missing key 'tree'", file, line_of(doc) or 1, where)
            return None
        for key in doc:
            if key not in TOP_KEYS:
                self.err(
                    f"unknown top-level key {key!r}",
                    file,
                    line_of(doc, key),
                    where,
                    did_you_mean(str(key), TOP_KEYS),
                )
        name = doc["tree"]
        if not isinstance(name, str) or not NAMESPACE_RE.match(name):
            self.err(
                f"`tree` must be a name of letters, digits, _ and -, got {describe(name)}",
                file,
                line_of(doc, "tree"),
                where,
            )
            name = "tree"
        params = doc.get("params")
        if params is None:
            params = YamlMap()
        elif not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
            self.err(
                f"`params` must be a mapping of names to values, got {describe(params)}",
                file,
                line_of(doc, "params"),
                where,
            )
            params = YamlMap()
        if "root" not in doc:
            self.err("missing key 'root'", file, line_of(doc) or 1, where)
            return None
        return name, doc["root"], params

    def load(self, path: Path, overrides: dict[str, Any] | None) -> TreeSpec | None:
        read = self.read_file(path, None)
        if read is None:
            return None
        name, root_raw, declared = read
        file = str(path)
        values = dict(declared)
        for key, value in (overrides or {}).items():
            if key not in declared:
                self.err(
                    f"unknown tree parameter {key!r}",
                    file,
                    line_of(declared),
                    "params",
                    did_you_mean(str(key), declared),
                )
            else:
                values[key] = value
        ctx = Ctx(file, "/", values, {}, (path.resolve(),))
        root = self.node(root_raw, ctx, "", line_of(root_raw))
        if root is None:
            return None
        return TreeSpec(name=name, file=file, root=root, params=values)

    # -- subtrees ---------------------------------------------------------------------

    def subtree(
        self, raw: dict, ctx: Ctx, parent: str, path: str, line: int | None
    ) -> NodeSpec | None:
        self.check_keys(raw, "subtree", "subtree", NODE_KEYS["subtree"], ctx, path)
        file = raw.get("file")
        if not isinstance(file, str) or not file:
            msg = "missing key 'file'" if "file" not in raw else "`file` must be a path (a string)"
            self.err(msg, ctx.file, line_of(raw, "file"), path)
            return None
        target = resolve_path(file, ctx.file)
        if not target.is_file():
            self.err(
                f"subtree file not found: {file} ({target})", ctx.file, line_of(raw, "file"), path
            )
            return None
        real = target.resolve()
        if real in ctx.stack:
            chain = " -> ".join(p.name for p in (*ctx.stack[ctx.stack.index(real) :], real))
            self.err(f"include cycle: {chain}", ctx.file, line_of(raw, "file"), path)
            return None
        read = self.read_file(target, path)
        if read is None:
            return None
        tree_name, root_raw, declared = read
        inst = raw.get("name", tree_name)
        if not isinstance(inst, str) or not NAMESPACE_RE.match(inst):
            self.err(
                "a subtree name is its blackboard namespace: letters, digits, _ and -, "
                f"got {inst!r}",
                ctx.file,
                line_of(raw, "name"),
                path,
            )
            return None
        values = dict(declared)
        overrides = raw.get("params")
        if overrides is not None and not isinstance(overrides, dict):
            self.err(
                f"`params` must be a mapping, got {describe(overrides)}",
                ctx.file,
                line_of(raw, "params"),
                path,
            )
        elif overrides:
            overrides = self.subst(overrides, ctx, line_of(raw, "params"), path)
            for key, value in overrides.items():
                if key not in declared:
                    have = ", ".join(map(str, declared)) or "none"
                    self.err(
                        f"unknown subtree parameter {key!r} ({file} declares: {have})",
                        ctx.file,
                        line_of(overrides, key),
                        path,
                        did_you_mean(str(key), declared),
                    )
                else:
                    values[key] = value
        keymap: dict[str, str] = {}
        remap = raw.get("remap")
        if remap is not None and not isinstance(remap, dict):
            self.err(
                f"`remap` must be a mapping, got {describe(remap)}",
                ctx.file,
                line_of(raw, "remap"),
                path,
            )
            remap = None
        for local, value in (remap or {}).items():
            kline = line_of(remap, local)
            if not isinstance(local, str) or local.startswith("/") or not KEY_RE.match(local):
                self.err(
                    f"bad subtree key {local!r}: a key name inside the subtree",
                    ctx.file,
                    kline,
                    path,
                )
                continue
            target_key = self.key(value, ctx, kline, path, f"key {local!r}")
            if target_key is not None:
                keymap[local] = target_key
        namespace = ns_join(ctx.namespace, inst)
        sub = Ctx(str(target), namespace, values, keymap, (*ctx.stack, real))
        root = self.node(root_raw, sub, f"{parent}/{inst}", line_of(root_raw))
        for local in keymap:
            if local not in sub.used_keys:
                self.err(
                    f"the subtree never uses key {local!r}",
                    ctx.file,
                    line_of(remap, local),
                    path,
                    did_you_mean(local, sub.used_keys),
                )
        if root is not None:
            root.subtree = tree_name
            root.included_at = (ctx.file, line)
        return root


def _errors_only(
    behaviours: dict[str, type],
    path: str | Path,
    params: dict | None,
    provided: Iterable[str] = (),
) -> tuple[TreeSpec | None, list[InputError]]:
    from ace_bt.tree.validate import check_tree

    loader = _Loader(behaviours)
    spec = loader.load(Path(path), params)
    if spec is not None:
        loader.errors.extend(check_tree(spec, frozenset(provided)))
    # a subtree included twice repeats its mistakes: report each place once
    seen: set[tuple] = set()
    errors = []
    for e in loader.errors:
        if (e.file, e.line, e.message) not in seen:
            seen.add((e.file, e.line, e.message))
            errors.append(e)
    return spec, errors


def load_tree(
    path: str | Path,
    behaviours: dict[str, type],
    params: dict[str, Any] | None = None,
    *,
    provided: Iterable[str] = (),
) -> TreeSpec:
    """Parse and check a tree file and its subtrees; nothing is instantiated or ticked.

    Args:
        path: the tree YAML file.
        behaviours: the behaviour registry, NAME → class (``Registry.behaviours``).
        params: overrides of the file's top-level ``params``.
        provided: blackboard keys written outside the tree besides the runner's (tests).

    Returns:
        The checked :class:`TreeSpec`.

    Raises:
        InputErrors: every error found (each an :class:`InputError` with file, line, node
            path and a "did you mean" where one fits).
    """
    spec, errors = _errors_only(behaviours, path, params, provided)
    if errors or spec is None:
        raise InputErrors(errors or [InputError("no tree", str(path))])
    return spec


def validate_tree_file(
    path: str | Path, behaviours: dict[str, type], *, provided: Iterable[str] = ()
) -> list[InputError]:
    """Every error in a tree file (and its subtrees), empty when it is valid. Runs nothing."""
    return _errors_only(behaviours, path, None, provided)[1]
