"""The generated reference pages of the user documentation: docs/behaviours.md, docs/plugins.md.

What it is: functions that render Markdown from a :class:`ace_bt.plugins.Registry` — every
stage with its plugins, their parameters (type, default, the field's docstring) and summaries
(:func:`render_plugins`); every node type a tree may use: composites, decorators, and each
registered behaviour and condition with its ``NAME``, docstring summary, parameters and ports,
plus the blackboard keys (:func:`render_behaviours`) — and :func:`write_docs` /
:func:`stale_docs`, behind ``ace-bt docs -o docs/`` and ``ace-bt docs --check`` (also
``python -m ace_bt.docgen``). The listing reuses what ``ace-bt plugins`` prints
(:func:`ace_bt.plugins.plugin_list`, :func:`ace_bt.validation.describe_params`) and the tree
machinery's own tables (:data:`ace_bt.tree.decorators.DECORATORS`, the parallel policies).
What it is not: the hand-written pages of docs/ (formats, tutorials), nor a docs tool: the
output is plain Markdown that reads as it is on a code host.

The pages describe what the ace-bt distribution ships (:func:`builtin_registry`: the "ace_bt"
entry points of the ace-bt distribution only), so a third-party plugin installed beside it
does not make the committed pages look stale. The output depends on nothing but the registry
and the source docstrings (no dates, no paths, no memory addresses), so the same code always
renders the same bytes.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import re
import sys
import textwrap
from collections.abc import Callable, Sequence
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ace_bt.plugins import Registry

REGENERATE = "ace-bt docs -o docs/"
"""The command that rewrites the generated pages (also ``python -m ace_bt.docgen``)."""

GENERATED_NOTE = (
    f"<!-- Generated from the plugin registry by `{REGENERATE}`; do not edit by hand. -->\n"
    "<!-- `ace-bt docs --check` (and tests/test_docs.py) fail when this page is stale. -->"
)


# ========================================================================== registry ==


def builtin_registry() -> Registry:
    """The registry of what the ace-bt distribution itself registers.

    Loads only the "ace_bt" entry points of the installed ace-bt distribution (the built-ins
    load that way, exactly like third-party plugins), so that other installed plugins do not
    enter the committed pages. Falls back to every installed entry point when ace-bt is not
    installed as a distribution (running from a bare source tree).
    """
    from importlib.metadata import PackageNotFoundError, distribution

    from ace_bt import PROJECT_NAME
    from ace_bt.plugins import Registry, check, make_plugin_manager

    try:
        dist = distribution("ace-bt")
    except PackageNotFoundError:
        return Registry.collect(make_plugin_manager())
    pm = make_plugin_manager(autoload=False)
    points = sorted((ep for ep in dist.entry_points if ep.group == PROJECT_NAME), key=_ep_name)
    for ep in points:
        if pm.get_plugin(ep.name) is None:
            pm.register(ep.load(), name=ep.name)
    check(pm)
    return Registry.collect(pm)


def _ep_name(ep: Any) -> str:
    return str(ep.name)


# ========================================================================= docstrings ==


def summary_of(obj: Any) -> str:
    """The first paragraph of ``obj``'s own docstring, on one line ("" when it has none; a
    class never borrows its base's docstring)."""
    if obj is None:
        return ""
    doc = obj.__doc__ if isinstance(obj, type) and "__doc__" in vars(obj) else None
    if doc is None and not isinstance(obj, type):
        doc = getattr(obj, "__doc__", None)
    return first_paragraph(doc)


def first_paragraph(doc: str | None) -> str:
    """The first paragraph of a docstring, joined into one line."""
    if not doc:
        return ""
    text = " ".join(inspect.cleandoc(doc).split("\n\n", 1)[0].split())
    return markdown_inline(text)


def markdown_inline(text: str) -> str:
    """reStructuredText inline markup of docstrings as Markdown: ``x`` and :role:`x` → `x`."""
    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"`\1`", text)
    return text.replace("``", "`")


def field_docs(cls: type) -> dict[str, str]:
    """The attribute docstrings of a dataclass (the string literal after each field).

    Python keeps no such docstrings at run time, so they are read from the source of the
    class and of its bases (a subclass's own docstring wins); a class whose source cannot be
    found gets none (the pages then show an empty meaning, never an error).
    """
    docs: dict[str, str] = {}
    for base in reversed(cls.__mro__[:-1]):
        docs.update(_own_field_docs(base))
    return docs


def _own_field_docs(cls: type) -> dict[str, str]:
    """A class's own field docs: the docstring after a field, else its trailing comment (and
    the comment lines right below it)."""
    try:
        source = textwrap.dedent(inspect.getsource(cls))
        tree = ast.parse(source)
    except (OSError, TypeError, SyntaxError, IndentationError):
        return {}
    node = next((n for n in tree.body if isinstance(n, ast.ClassDef)), None)
    if node is None:
        return {}
    lines = source.splitlines()
    docs: dict[str, str] = {}
    body = node.body
    for i, stmt in enumerate(body):
        if not (isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name)):
            continue
        after = body[i + 1] if i + 1 < len(body) else None
        if (
            isinstance(after, ast.Expr)
            and isinstance(after.value, ast.Constant)
            and isinstance(after.value.value, str)
        ):
            text = " ".join(inspect.cleandoc(after.value.value).split())
            docs[stmt.target.id] = markdown_inline(text)
        else:
            text = _comment_after(lines, (stmt.end_lineno or stmt.lineno) - 1)
            if text:
                docs[stmt.target.id] = markdown_inline(text)
    return docs


def _comment_after(lines: list[str], row: int) -> str:
    """The ``# comment`` ending line ``row`` (0-based) and the comment-only lines below it."""
    comments = _trailing_comment(lines[row]) if row < len(lines) else None
    if comments is None:
        return ""
    parts = [comments]
    for line in lines[row + 1 :]:
        stripped = line.strip()
        if not stripped.startswith("#"):
            break
        parts.append(stripped.lstrip("#").strip())
    return " ".join(" ".join(parts).split())


def _trailing_comment(line: str) -> str | None:
    """The comment at the end of one line of code (None when there is none)."""
    import io
    import tokenize

    try:
        for tok in tokenize.generate_tokens(io.StringIO(line.strip() + "\n").readline):
            if tok.type == tokenize.COMMENT:
                return tok.string.lstrip("#").strip()
    except (tokenize.TokenError, IndentationError, SyntaxError):
        return None
    return None


# ========================================================================= markdown ==


def cell(text: Any) -> str:
    """Text made safe for one Markdown table cell (pipes escaped, one line)."""
    return " ".join(str(text).split()).replace("|", "\\|")


def code(text: Any) -> str:
    """Inline code for a table cell (backticks inside are avoided by the values we show)."""
    return f"`{cell(text)}`"


def table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A GitHub-flavoured Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines.extend("| " + " | ".join(row) + " |" for row in rows)
    return lines


def show_default(value: Any) -> str:
    """A default value as YAML users write it, deterministic (no memory addresses)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Enum):
        value = value.value
    if isinstance(value, tuple):
        value = list(value)
    text = repr(value)
    if " at 0x" in text:
        return type(value).__name__
    return text


def params_rows(cls: type) -> list[list[str]]:
    """(parameter, type, default, meaning) rows of a parameter dataclass."""
    from ace_bt.validation import describe_params

    if not dataclasses.is_dataclass(cls):
        return []
    missing = dataclasses.MISSING
    required = {
        f.name
        for f in dataclasses.fields(cls)
        if f.default is missing and f.default_factory is missing  # type: ignore[misc]
    }
    docs = field_docs(cls)
    rows = []
    for name, tp, default in describe_params(cls):
        shown = "*required*" if name in required else code(show_default(default))
        rows.append([code(name), code(tp), shown, cell(docs.get(name, ""))])
    return rows


def params_section(cls: type) -> list[str]:
    """The parameters of a plugin or node: a table, or a sentence when there are none."""
    rows = params_rows(cls)
    if not rows:
        return ["No parameters."]
    return table(("parameter", "type", "default", "meaning"), rows)


def _anchor(prefix: str, name: str) -> str:
    return f"{prefix}-{name}".replace("_", "-").lower()


# ========================================================================== plugins ==


def render_plugins(registry: Registry) -> str:
    """docs/plugins.md: every stage, its plugins, their parameters, defaults and summaries."""
    from ace_bt.plugins import STAGE_HOOKS, plugin_list
    from ace_bt.stages import DEFAULT_PLUGINS, STAGE_NAMES, STAGE_PROTOCOLS

    listed = plugin_list(registry)
    out = [
        "# Stage plugins",
        "",
        GENERATED_NOTE,
        "",
        "Every stage of the control step, in data-flow order, with the plugins the ace-bt",
        "distribution registers for it (the default first) and each plugin's parameters. An",
        "experiment file picks one plugin per stage under `stages:` and sets parameters under",
        "`params:` (see [formats.md](formats.md#experiment-files)); `ace-bt plugins` prints",
        "the same list for whatever is installed. What the algorithms do is told in",
        "[algorithms.md](algorithms.md); how to add a plugin in",
        "[writing-a-plugin.md](writing-a-plugin.md).",
        "",
    ]
    out.extend(
        table(
            ("stage", "default", "plugins"),
            [
                [
                    f"[{stage}](#{_anchor('stage', stage)})",
                    code(DEFAULT_PLUGINS[stage]),
                    ", ".join(code(p.name) for s, p in listed if s == stage) or "none",
                ]
                for stage in STAGE_NAMES
            ],
        )
    )
    for stage in STAGE_NAMES:
        protocol = STAGE_PROTOCOLS[stage]
        out += [
            "",
            f'<a id="{_anchor("stage", stage)}"></a>',
            "",
            f"## Stage `{stage}`",
            "",
            f"Registered through the hook `{STAGE_HOOKS[stage]}`; the stage object follows",
            f"`ace_bt.stages.{protocol.__name__}`: {summary_of(protocol)}",
            "",
        ]
        default = DEFAULT_PLUGINS[stage]
        if default not in registry.stages[stage]:
            out += [f"The default, `{default}`, is not installed.", ""]
        plugins = [p for s, p in listed if s == stage]
        if not plugins:
            out += ["No plugin installed.", ""]
        for plugin in plugins:
            mark = " (default)" if plugin.name == default else ""
            where = getattr(plugin.factory, "__module__", None) or "?"
            params = plugin.params
            out += [
                f"### `{plugin.name}`{mark}",
                "",
                plugin.summary or "(no summary)",
                "",
                f"Module `{where}`; parameters `{params.__module__}.{params.__qualname__}`.",
                "",
                *params_section(params),
                "",
            ]
    return _finish(out)


# ======================================================================= behaviours ==


def _ports_rows(cls: type) -> list[list[str]]:
    from ace_bt.tree.behaviour import AceBehaviour

    remap_by_params = getattr(cls, "params_remap", None) is not None and getattr(
        cls.params_remap, "__func__", None
    ) is not getattr(AceBehaviour.params_remap, "__func__", None)
    defaults = getattr(cls, "DEFAULT_KEYS", {})
    rows = []
    for direction, ports in (
        ("in", getattr(cls, "INPUT_PORTS", {})),
        ("out", getattr(cls, "OUTPUT_PORTS", {})),
    ):
        for port, info in ports.items():
            if port in defaults:
                key = code(defaults[port])
            elif remap_by_params:
                key = "set by a parameter"
            else:
                key = "*private* (remap it)"
            tp = getattr(info, "data_type", None)
            tp_name = _type_text(tp) if tp is not None else ""
            required = getattr(info, "required", True)
            meaning = getattr(info, "description", "") or ""
            if direction == "in" and not required:
                meaning = (meaning + " (optional)").strip()
            rows.append([code(port), direction, code(tp_name), key, cell(meaning)])
    return rows


def _node_section(name: str, cls: type, kind: str) -> list[str]:
    out = [
        f"### `{name}`",
        "",
        summary_of(cls) or "(no docstring)",
        "",
        f"{kind}; class `{cls.__module__}.{cls.__qualname__}`.",
        "",
    ]
    params = getattr(cls, "Params", object)
    if params_rows(params):
        out += ["Parameters:", "", *params_section(params), ""]
    else:
        out += ["No parameters.", ""]
    ports = _ports_rows(cls)
    if ports:
        out += [
            'Ports (remap with `remap: {port: "{key}"}`):',
            "",
            *table(("port", "in/out", "type", "default key", "meaning"), ports),
            "",
        ]
    else:
        out += ["No ports.", ""]
    return out


DECORATOR_NOTES = {
    "count": "Passes the child's status through and counts its ticks and results (a test aid).",
    "failure_is_running": "The child's FAILURE becomes RUNNING.",
    "failure_is_success": "The child's FAILURE becomes SUCCESS (an optional step).",
    "inverter": "SUCCESS becomes FAILURE and FAILURE becomes SUCCESS; RUNNING stays.",
    "one_shot": "Runs the child until it completes (or succeeds, by `policy`), then returns "
    "that result for ever without ticking it again.",
    "pass_through": "Returns the child's status unchanged (a named grouping).",
    "repeat": "Reruns the child after each success until it succeeded `num_success` times "
    "(RUNNING meanwhile); a failure fails at once.",
    "retry": "Reruns the child after each failure (RUNNING meanwhile) until it failed "
    "`num_failures` times; a success succeeds at once.",
    "running_is_failure": "The child's RUNNING becomes FAILURE.",
    "running_is_success": "The child's RUNNING becomes SUCCESS.",
    "success_is_failure": "The child's SUCCESS becomes FAILURE.",
    "success_is_running": "The child's SUCCESS becomes RUNNING (keeps a finished child going).",
}
"""One line per plain py_trees decorator (their own docstrings are terse)."""


def render_behaviours(registry: Registry) -> str:
    """docs/behaviours.md: every node type a tree may use, and the blackboard keys."""
    from ace_bt.hookspecs import BLACKBOARD_KEYS
    from ace_bt.tree.decorators import DECORATORS
    from ace_bt.tree.spec import POLICIES

    conditions = sorted(n for n, c in registry.behaviours.items() if _is_condition(c))
    actions = sorted(n for n, c in registry.behaviours.items() if not _is_condition(c))
    out = [
        "# Node types: composites, decorators, behaviours and conditions",
        "",
        GENERATED_NOTE,
        "",
        "Every `type:` a tree file may use. How a tree file is written is told in",
        "[writing-a-mission-tree.md](writing-a-mission-tree.md) and",
        "[formats.md](formats.md#tree-files); `ace-bt validate TREE` checks a tree against",
        "this list before anything runs.",
        "",
        "## Composites",
        "",
        *table(
            ("type", "keys", "meaning"),
            [
                [
                    "`sequence`",
                    "`memory`, `children`",
                    "Ticks its children in order; fails at the first that fails.",
                ],
                [
                    "`selector`",
                    "`memory`, `children`",
                    "Ticks its children in order; succeeds at the first that succeeds.",
                ],
                [
                    "`parallel`",
                    "`policy`, `synchronise`, `selected`, `children`",
                    "Ticks every child each tick; `policy` is one of "
                    + ", ".join(code(p) for p in POLICIES)
                    + ".",
                ],
            ],
        ),
        "",
        "## Decorators",
        "",
        "A decorator takes one `child` (`eternal_guard` also a `condition` node).",
        "",
    ]
    for name in sorted(DECORATORS):
        info = DECORATORS[name]
        ported = info.ported
        out += [f"### `{name}`", ""]
        if name == "eternal_guard":
            from ace_bt.tree.decorators import ConditionGuard

            what = summary_of(ConditionGuard)
        elif ported is not None:
            what = summary_of(ported)
        elif name in DECORATOR_NOTES:
            what = DECORATOR_NOTES[name]
        else:  # a py_trees decorator added later: its own docstring
            import py_trees

            what = summary_of(getattr(py_trees.decorators, info.xml_tag, None))
        out += [
            (what + " " if what else "") + f"py_trees' `{info.xml_tag}` in the XML export.",
            "",
        ]
        params = info.Params
        if params_rows(params):
            out += ["Parameters:", "", *params_section(params), ""]
        if ported is not None:
            out += [
                "Ports:",
                "",
                *table(("port", "in/out", "type", "default key", "meaning"), _ports_rows(ported)),
                "",
            ]
    leaf_groups = (
        (
            "Behaviours",
            "Behaviour",
            actions,
            "Leaves that act: registered through the `ace_behaviours` hook, used by `NAME`.",
        ),
        (
            "Conditions",
            "Condition",
            conditions,
            "Leaves that only check (SUCCESS or FAILURE, never an output).",
        ),
    )
    for heading, kind, names, intro in leaf_groups:
        out += [f"## {heading}", "", intro, ""]
        for name in names:
            out += _node_section(name, registry.behaviours[name], kind)
        if not names:
            out += ["None registered.", ""]
    out += [
        "## Blackboard keys",
        "",
        "The keys the runner and the behaviours share (`ace_bt.hookspecs.BLACKBOARD_KEYS`).",
        "A port with a default key reads or writes it unless the tree remaps the port.",
        "",
        *table(
            ("key", "type", "written by", "meaning"),
            [
                [code(k.name), code(_type_text(k.type)), k.writer, cell(k.doc)]
                for k in BLACKBOARD_KEYS.values()
            ],
        ),
    ]
    return _finish(out)


def _is_condition(cls: type) -> bool:
    return bool(getattr(cls, "IS_CONDITION", False))


def _type_text(tp: Any) -> str:
    from ace_bt.validation import type_name

    return tp if isinstance(tp, str) else type_name(tp)


def _finish(lines: list[str]) -> str:
    while lines and lines[-1] == "":
        lines.pop()
    return "\n".join(lines) + "\n"


# ============================================================================ pages ==

PAGES: dict[str, Callable[[Registry], str]] = {
    "behaviours.md": render_behaviours,
    "plugins.md": render_plugins,
}
"""Every generated page of docs/, by file name, with its renderer."""


def render_all(registry: Registry | None = None) -> dict[str, str]:
    """Every generated page's text, by file name (default: :func:`builtin_registry`)."""
    registry = registry if registry is not None else builtin_registry()
    return {name: render(registry) for name, render in PAGES.items()}


def write_docs(out_dir: str | Path, registry: Registry | None = None) -> list[Path]:
    """Write every generated page into ``out_dir``; returns the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in render_all(registry).items():
        path = out / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written


def stale_docs(docs_dir: str | Path, registry: Registry | None = None) -> list[str]:
    """The generated pages in ``docs_dir`` that are missing or differ from the registry."""
    folder = Path(docs_dir)
    stale = []
    for name, text in render_all(registry).items():
        path = folder / name
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            stale.append(name)
    return stale


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``ace-bt docs`` (and ``python -m ace_bt.docgen``)."""
    p.add_argument(
        "-o",
        "--out",
        default="docs",
        metavar="DIR",
        help="folder to write the generated pages into (default docs)",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="write nothing; exit 1 when a generated page in DIR is stale",
    )


def run(args: argparse.Namespace) -> int:
    """``ace-bt docs``: regenerate (or, with --check, compare) the generated pages."""
    if args.check:
        stale = stale_docs(args.out)
        if stale:
            names = ", ".join(str(Path(args.out) / n) for n in stale)
            print(
                f"ace-bt: stale generated docs: {names}; regenerate with `{REGENERATE}`",
                file=sys.stderr,
            )
            return 1
        print(f"ace-bt: generated docs in {args.out}/ are up to date")
        return 0
    for path in write_docs(args.out):
        print(f"ace-bt: wrote {path}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m ace_bt.docgen [-o DIR] [--check]``."""
    p = argparse.ArgumentParser(prog="python -m ace_bt.docgen", description=run.__doc__)
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
