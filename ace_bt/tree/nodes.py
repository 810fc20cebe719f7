"""Parsing one tree node (and the nodes below it) into a :class:`~ace_bt.tree.spec.NodeSpec`.

What it is: :class:`NodeParser`, the per-node half of the tree loader: the keys each node type
takes, composites, parallels, decorators, behaviours, ``$`` parameter references, typed
``params`` and the ``remap`` of ports to blackboard keys, each mistake collected as an
:class:`~ace_bt.errors.InputError` with file, line and node path. What it is not: file
reading, subtrees or whole-tree checks (:mod:`ace_bt.tree.load`,
:mod:`ace_bt.tree.validate`). The node format is described in :mod:`ace_bt.tree.load`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ace_bt.errors import InputError
from ace_bt.tree.decorators import DECORATORS
from ace_bt.tree.spec import COMPOSITES, KEY_RE, POLICIES, REMAP_RE, NodeSpec, camel, ns_join
from ace_bt.validation import build_dataclass, did_you_mean
from ace_bt.yamlio import YamlList, YamlMap, line_of

COMMON = ("type", "name")
NODE_KEYS = {
    "sequence": (*COMMON, "memory", "children"),
    "selector": (*COMMON, "memory", "children"),
    "parallel": (*COMMON, "policy", "synchronise", "selected", "children"),
    "decorator": (*COMMON, "child", "params", "remap"),
    "eternal_guard": (*COMMON, "condition", "child"),
    "behaviour": (*COMMON, "params", "remap"),
    "subtree": (*COMMON, "file", "params", "remap"),
}


@dataclass
class Ctx:
    """Where the parser is: file, subtree namespace, ``$`` parameters, key remaps."""

    file: str | None
    namespace: str = "/"
    params: dict[str, Any] = field(default_factory=dict)
    keymap: dict[str, str] = field(default_factory=dict)
    stack: tuple[Path, ...] = ()
    used_keys: set[str] = field(default_factory=set)


def describe(value: Any) -> str:
    """A short description of a YAML value for messages."""
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if value is None:
        return "nothing (null)"
    return f"{type(value).__name__} {value!r}"


class NodeParser:
    """Checks nodes, collecting every error in ``errors``; subclasses add :meth:`subtree`."""

    def __init__(self, behaviours: dict[str, type]) -> None:
        self.behaviours = behaviours
        self.errors: list[InputError] = []
        self.all_types = sorted({*COMPOSITES, *DECORATORS, "subtree", *behaviours})

    def err(
        self,
        msg: str,
        file: str | None,
        line: int | None,
        where: str | None,
        hint: str | None = None,
    ) -> None:
        self.errors.append(InputError(msg, file, line, where, hint))

    # -- nodes ------------------------------------------------------------------------

    def node(self, raw: Any, ctx: Ctx, parent: str, line: int | None) -> NodeSpec | None:
        """Check one node (and below); None when it cannot be built at all."""
        if not isinstance(raw, dict):
            self.err(
                f"a node must be a mapping with `type`, got {describe(raw)}",
                ctx.file,
                line,
                parent or "/",
            )
            return None
        line = line_of(raw) or line
        t = raw.get("type")
        name = raw.get("name")
        explicit = "name" in raw
        if explicit and (not isinstance(name, str) or not name or "/" in name):
            self.err(
                f"`name` must be a non-empty string without '/', got {describe(name)}",
                ctx.file,
                line_of(raw, "name"),
                f"{parent}/{camel(t) if isinstance(t, str) else '?'}",
            )
            name, explicit = None, False
        if not isinstance(t, str):
            where = f"{parent}/{name}" if name else parent or "/"
            if "type" not in raw:
                self.err("missing key 'type'", ctx.file, line, where)
            else:
                self.err(
                    f"`type` must be a string, got {describe(t)}",
                    ctx.file,
                    line_of(raw, "type"),
                    where,
                )
            return None
        path = f"{parent}/{name or camel(t)}"
        if t == "subtree":
            return self.subtree(raw, ctx, parent, path, line)
        if t in COMPOSITES:
            kind, allowed = "composite", NODE_KEYS[t]
        elif t == "eternal_guard":
            kind, allowed = "decorator", NODE_KEYS["eternal_guard"]
        elif t in DECORATORS:
            kind, allowed = "decorator", NODE_KEYS["decorator"]
        elif t in self.behaviours:
            kind, allowed = "behaviour", NODE_KEYS["behaviour"]
        else:
            self.err(
                f"unknown node type {t!r}",
                ctx.file,
                line_of(raw, "type"),
                path,
                did_you_mean(t, self.all_types),
            )
            return None
        self.check_keys(raw, t, kind, allowed, ctx, path)
        spec = NodeSpec(
            kind=kind,  # type: ignore[arg-type]
            type=t,
            name=name or camel(t),
            path=path,
            namespace=ctx.namespace,
            file=ctx.file,
            line=line,
            explicit_name=explicit,
        )
        if kind == "composite":
            self.composite(raw, spec, ctx)
        elif kind == "decorator":
            self.decorator(raw, spec, ctx)
        else:
            cls = self.behaviours[t]
            spec.cls = cls
            spec.params = self.params(getattr(cls, "Params", None), raw, ctx, path)
            self.wire(raw, spec, ctx)
        return spec

    def check_keys(
        self, raw: dict, t: str, kind: str, allowed: Iterable[str], ctx: Ctx, path: str
    ) -> None:
        allowed = tuple(allowed)
        for key in raw:
            if key in allowed:
                continue
            line = line_of(raw, key)
            if key == "children" and "child" in allowed:
                msg = f"{t!r} is a decorator: it takes one `child`, not `children`"
                self.err(msg, ctx.file, line, path)
            elif key == "child" and "children" in allowed:
                msg = f"{t!r} is a composite: it takes a list of `children`, not `child`"
                self.err(msg, ctx.file, line, path)
            elif key in ("child", "children") and kind == "behaviour":
                self.err(f"{t!r} is a behaviour: it takes no children", ctx.file, line, path)
            else:
                hint = did_you_mean(str(key), allowed)
                self.err(f"unknown key {key!r} for {t!r}", ctx.file, line, path, hint)

    def composite(self, raw: dict, spec: NodeSpec, ctx: Ctx) -> None:
        t, path = spec.type, spec.path
        if t in ("sequence", "selector"):
            if "memory" not in raw:
                self.err(
                    f"missing key 'memory' ({t} memory is always written: true or false)",
                    ctx.file,
                    spec.line,
                    path,
                )
            elif not isinstance(raw["memory"], bool):
                self.err(
                    f"`memory` must be true or false, got {describe(raw['memory'])}",
                    ctx.file,
                    line_of(raw, "memory"),
                    path,
                )
            else:
                spec.memory = raw["memory"]
        else:
            self.parallel(raw, spec, ctx)
        children = raw.get("children")
        if "children" not in raw:
            self.err("missing key 'children'", ctx.file, spec.line, path)
            return
        if not isinstance(children, list):
            self.err(
                f"`children` must be a list of nodes, got {describe(children)}",
                ctx.file,
                line_of(raw, "children"),
                path,
            )
            return
        if not children:
            self.err(f"{t!r} needs at least one child", ctx.file, line_of(raw, "children"), path)
        for i, item in enumerate(children):
            child = self.node(item, ctx, path, line_of(children, i))
            if child is not None:
                spec.children.append(child)
        if spec.policy == "success_on_selected":
            names = {c.name for c in spec.children}
            for i, sel in enumerate(spec.selected):
                if sel not in names:
                    self.err(
                        f"selected child {sel!r} is not a child of this parallel",
                        ctx.file,
                        line_of(raw.get("selected"), i),
                        path,
                        did_you_mean(sel, names),
                    )

    def parallel(self, raw: dict, spec: NodeSpec, ctx: Ctx) -> None:
        path = spec.path
        policy = raw.get("policy")
        if "policy" not in raw:
            self.err(
                f"missing key 'policy' (one of {', '.join(POLICIES)})", ctx.file, spec.line, path
            )
        elif not isinstance(policy, str) or policy not in POLICIES:
            self.err(
                f"bad parallel policy {policy!r}: expected one of {', '.join(POLICIES)}",
                ctx.file,
                line_of(raw, "policy"),
                path,
                did_you_mean(str(policy), POLICIES),
            )
        else:
            spec.policy = policy
        sync = raw.get("synchronise", policy != "success_on_one")
        if not isinstance(sync, bool):
            self.err(
                "`synchronise` must be true or false", ctx.file, line_of(raw, "synchronise"), path
            )
        else:
            spec.synchronise = sync
        selected = raw.get("selected")
        if policy == "success_on_selected":
            if (
                not isinstance(selected, list)
                or not selected
                or not all(isinstance(s, str) for s in selected)
            ):
                self.err(
                    "success_on_selected needs `selected`: a list of child names",
                    ctx.file,
                    line_of(raw, "selected") if "selected" in raw else spec.line,
                    path,
                )
            else:
                spec.selected = tuple(selected)
        elif "selected" in raw:
            self.err(
                "`selected` is only for policy success_on_selected",
                ctx.file,
                line_of(raw, "selected"),
                path,
            )

    def decorator(self, raw: dict, spec: NodeSpec, ctx: Ctx) -> None:
        path = spec.path
        info = DECORATORS[spec.type]
        if spec.type == "eternal_guard":
            if "condition" not in raw:
                self.err(
                    "missing key 'condition' (the guard's condition node)",
                    ctx.file,
                    spec.line,
                    path,
                )
            else:
                cond = raw["condition"]
                spec.condition = self.node(cond, ctx, path, line_of(raw, "condition"))
        else:
            spec.params = self.params(info.Params, raw, ctx, path)
            if info.ported is not None:
                spec.cls = info.ported
                self.wire(raw, spec, ctx)
            elif "remap" in raw:
                self.err(
                    f"{spec.type!r} has no ports to remap", ctx.file, line_of(raw, "remap"), path
                )
        if "child" not in raw:
            if "children" not in raw:
                self.err("missing key 'child'", ctx.file, spec.line, path)
            return
        child_raw = raw["child"]
        if isinstance(child_raw, list):
            self.err(
                f"`child` must be one node (a mapping), got a list of {len(child_raw)}",
                ctx.file,
                line_of(raw, "child"),
                path,
            )
            return
        child = self.node(child_raw, ctx, path, line_of(raw, "child"))
        if child is not None:
            spec.children.append(child)

    # -- params and ports -------------------------------------------------------------

    def subst(self, value: Any, ctx: Ctx, line: int | None, path: str) -> Any:
        """Replace ``"$x"`` strings by the enclosing file's parameter ``x``."""
        if isinstance(value, str) and value.startswith("$"):
            if value.startswith("$$"):
                return value[1:]
            key = value[1:]
            if key in ctx.params:
                return ctx.params[key]
            self.err(
                f"unknown parameter reference {value!r}",
                ctx.file,
                line,
                path,
                ("$" + h) if (h := did_you_mean(key, ctx.params)) else None,
            )
            return value
        if isinstance(value, dict):
            out = YamlMap()
            out.file, out.line = getattr(value, "file", None), getattr(value, "line", line)
            for k, v in value.items():
                kl = line_of(value, k) or line
                out[k] = self.subst(v, ctx, kl, path)
                out.key_lines[k] = kl  # type: ignore[index]
            return out
        if isinstance(value, list):
            items = YamlList(
                self.subst(v, ctx, line_of(value, i) or line, path) for i, v in enumerate(value)
            )
            items.file, items.line = getattr(value, "file", None), getattr(value, "line", line)
            items.item_lines = list(getattr(value, "item_lines", []))
            return items
        return value

    def params(self, params_cls: type | None, raw: dict, ctx: Ctx, path: str) -> Any:
        mapping = raw.get("params")
        line = line_of(raw, "params") or line_of(raw)
        if params_cls is None or not dataclasses.is_dataclass(params_cls):
            if mapping:
                self.err("this node takes no parameters", ctx.file, line, path)
            return None
        if mapping is not None and not isinstance(mapping, dict):
            self.err(f"`params` must be a mapping, got {describe(mapping)}", ctx.file, line, path)
            return None
        before = len(self.errors)
        mapping = self.subst(mapping, ctx, line, path) if mapping is not None else None
        if len(self.errors) > before:
            return None
        try:
            return build_dataclass(params_cls, mapping, file=ctx.file, where="params", line=line)
        except InputError as exc:
            msg = exc.message if exc.where in (None, "params") else f"{exc.where}: {exc.message}"
            self.err(msg, ctx.file, exc.line or line, path, exc.hint)
            return None

    def key(self, value: Any, ctx: Ctx, line: int | None, path: str, what: str) -> str | None:
        """A ``"{key}"`` remap target made absolute in ``ctx`` (None after an error)."""
        m = REMAP_RE.match(value) if isinstance(value, str) else None
        if m is None or not KEY_RE.match(m.group(1)):
            self.err(
                f'bad remap syntax for {what}: expected "{{key}}" (in the subtree namespace) '
                f'or "{{/key}}" (absolute), got {value!r}',
                ctx.file,
                line,
                path,
            )
            return None
        return self.resolve(m.group(1), ctx)

    @staticmethod
    def resolve(key: str, ctx: Ctx) -> str:
        if key.startswith("/"):
            return key
        ctx.used_keys.add(key)
        return ctx.keymap.get(key) or ns_join(ctx.namespace, key)

    def wire(self, raw: dict, spec: NodeSpec, ctx: Ctx) -> None:
        """Fill ``spec.ports``: YAML remap, then the class's params_remap, then DEFAULT_KEYS."""
        cls = spec.cls
        ports = {**getattr(cls, "INPUT_PORTS", {}), **getattr(cls, "OUTPUT_PORTS", {})}
        remap = raw.get("remap")
        given: dict[str, str] = {}
        if remap is not None:
            if not isinstance(remap, dict):
                self.err(
                    f'`remap` must be a mapping of port to "{{key}}", got {describe(remap)}',
                    ctx.file,
                    line_of(raw, "remap"),
                    spec.path,
                )
            else:
                for port, value in remap.items():
                    line = line_of(remap, port)
                    if port not in ports:
                        hint = did_you_mean(str(port), ports)
                        have = ", ".join(sorted(ports)) or "none"
                        self.err(
                            f"unknown port {port!r} (ports: {have})",
                            ctx.file,
                            line,
                            spec.path,
                            hint,
                        )
                        continue
                    key = self.key(value, ctx, line, spec.path, f"port {port!r}")
                    if key is not None:
                        given[port] = key
        from_params = {}
        hook = getattr(cls, "params_remap", None)
        if hook is not None and spec.params is not None:
            from_params = hook(spec.params)
        defaults = getattr(cls, "DEFAULT_KEYS", {})
        for port in ports:
            if port in given:
                spec.ports[port] = given[port]
            elif port in from_params:
                spec.ports[port] = self.resolve(from_params[port], ctx)
            elif port in defaults:
                spec.ports[port] = self.resolve(defaults[port], ctx)

    def subtree(
        self, raw: dict, ctx: Ctx, parent: str, path: str, line: int | None
    ) -> NodeSpec | None:
        """A ``type: subtree`` node (implemented by the file loader)."""
        raise NotImplementedError
