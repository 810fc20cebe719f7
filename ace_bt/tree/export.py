"""Showing and exporting a checked tree: py_trees' XML format, dot, unicode text and PNG.

What it is: :func:`to_xml` (py_trees' own XML format, which
:func:`py_trees.parsers.behaviour_tree_xml.parse_behaviour_tree_xml` reads back given
:func:`xml_registry`), :func:`to_dot` and :func:`to_unicode` (``py_trees.display`` on the built
tree) and :func:`render_png` (matplotlib, no graphviz). What it is not: parsing.

XML mapping: a composite is ``<Sequence|Selector|Parallel name memory|policy>``; a decorator
its py_trees class name with its constructor arguments as attributes; a behaviour is its
``NAME`` tag with one attribute per parameter (the value in JSON) and one per wired port
(``"{key}"``); each subtree instance is a ``<SubTree ID name .../>`` referring to its own
``<BehaviorTree>``, so the parser gives it the same namespace. Absolute keys outside a
subtree's namespace are passed down through the ``SubTree`` attributes under an alias
(``abs__nav__goal`` for ``/nav/goal``). Two nodes have no py_trees XML form and are written as
their equivalent: ``eternal_guard`` as a memoryless sequence of condition then child, and
``timeout`` as ``<Timeout>`` (read back as ace-bt's simulated-time timeout through the
registry). Limits of py_trees' format and parser: a parallel's ``synchronise`` is written but
ignored on reading (py_trees' default applies); ``success_on_selected`` is written with a
``selected`` attribute, which py_trees' parser cannot read (it has no way to name the selected
children); mapping-valued parameters cannot be written (its parser reads braces as keys), so
:func:`to_xml` raises ValueError for them.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import py_trees

from ace_bt.tree.behaviour import encode_xml_param
from ace_bt.tree.build import build_node
from ace_bt.tree.decorators import DECORATORS, SimTimeout
from ace_bt.tree.spec import NodeSpec, TreeSpec

_COMPOSITE_TAGS = {"sequence": "Sequence", "selector": "Selector", "parallel": "Parallel"}


def xml_registry(behaviours: dict[str, type]) -> dict[str, type]:
    """The ``node_registry`` for py_trees' XML parser that reads :func:`to_xml` output."""
    return {**behaviours, "Timeout": SimTimeout}


def _alias(key: str) -> str:
    return "abs__" + key[1:].replace("/", "__")


def _ref(key: str, namespace: str) -> str:
    """How ``key`` is written inside ``namespace`` (a subtree's local name, or an alias)."""
    if namespace == "/":
        return "{" + key[1:] + "}"
    if key.startswith(namespace + "/"):
        return "{" + key[len(namespace) + 1 :] + "}"
    return "{" + _alias(key) + "}"


def _outside_keys(root: NodeSpec) -> set[str]:
    """Absolute keys used at or below ``root`` that lie outside its namespace."""
    ns = root.namespace
    return {k for n in root.iterate() for k in n.ports.values() if not k.startswith(ns + "/")}


class _XmlWriter:
    def __init__(self, spec: TreeSpec) -> None:
        self.doc = ET.Element("root", BTCPP_format="4", main_tree_to_execute=spec.name)
        self.trees: list[ET.Element] = []
        main = ET.Element("BehaviorTree", ID=spec.name)
        self.trees.append(main)
        main.append(self.node(spec.root, top=True))

    def node(self, n: NodeSpec, top: bool = False) -> ET.Element:
        if n.subtree is not None and not top:
            return self.subtree(n)
        attrs: dict[str, str] = {"name": n.name}
        kids = list(n.children)
        if n.kind == "composite":
            tag = _COMPOSITE_TAGS[n.type]
            if n.type == "parallel":
                attrs["policy"] = str(n.policy)
                attrs["synchronise"] = str(n.synchronise).lower()
                if n.selected:
                    attrs["selected"] = ",".join(n.selected)
            else:
                attrs["memory"] = str(bool(n.memory)).lower()
        elif n.type == "eternal_guard":
            tag, attrs["memory"] = "Sequence", "false"
            kids = [n.condition, *kids] if n.condition else kids
        elif n.kind == "decorator":
            info = DECORATORS[n.type]
            tag = info.xml_tag
            attrs.update(info.xml_attrs(n.params))
        else:
            tag = n.type
            attrs.update(self.params(n))
        for port, key in n.ports.items():
            attrs[port] = _ref(key, n.namespace)
        elem = ET.Element(tag, attrs)
        for kid in kids:
            elem.append(self.node(kid))
        return elem

    @staticmethod
    def params(n: NodeSpec) -> dict[str, str]:
        import dataclasses

        if n.params is None or not dataclasses.is_dataclass(n.params):
            return {}
        out = {}
        for f in dataclasses.fields(n.params):
            value: Any = getattr(n.params, f.name)
            if isinstance(value, dict):
                raise ValueError(
                    f"{n.path}: parameter {f.name!r} is a mapping, which py_trees' XML "
                    "format cannot hold"
                )
            text = encode_xml_param(value)
            out[f.name] = text.replace("{", "\\u007b").replace("}", "\\u007d")
        return out

    def subtree(self, n: NodeSpec) -> ET.Element:
        inst = n.namespace.rsplit("/", 1)[-1]
        tree_id = f"{n.subtree}@{n.namespace}"
        parent_ns = n.namespace.rsplit("/", 1)[0] or "/"
        attrs = {"ID": tree_id, "name": inst}
        for key in sorted(_outside_keys(n)):
            attrs[_alias(key)] = _ref(key, parent_ns)
        bt = ET.Element("BehaviorTree", ID=tree_id)
        self.trees.append(bt)
        bt.append(self.node(n, top=True))
        return ET.Element("SubTree", attrs)

    def text(self) -> str:
        for bt in self.trees:
            self.doc.append(bt)
        ET.indent(self.doc)
        return ET.tostring(self.doc, encoding="unicode") + "\n"


def to_xml(spec: TreeSpec) -> str:
    """The tree in py_trees' XML format (see the module docstring for the mapping).

    Raises:
        ValueError: a parameter holds a mapping, which that format cannot hold.
    """
    return _XmlWriter(spec).text()


def to_unicode(spec: TreeSpec) -> str:
    """The tree drawn by ``py_trees.display.unicode_tree`` (names as py_trees shows them)."""
    return py_trees.display.unicode_tree(build_node(spec.root))


def to_dot(spec: TreeSpec) -> str:
    """The tree in graphviz dot (``py_trees.display.dot_tree``; graphviz is not needed)."""
    return str(py_trees.display.dot_tree(build_node(spec.root)).to_string())


_COLOURS = {
    "sequence": "#fdb462",
    "selector": "#80b1d3",
    "parallel": "#bebada",
    "decorator": "#ffffb3",
    "behaviour": "#b3de69",
    "condition": "#fccde5",
}


def _layout(root: NodeSpec) -> list[tuple[NodeSpec, float, int, NodeSpec | None]]:
    """(node, x, depth, parent) with leaves on consecutive x and parents centred."""
    out: list[tuple[NodeSpec, float, int, NodeSpec | None]] = []
    next_x = [0.0]

    def place(n: NodeSpec, depth: int, parent: NodeSpec | None) -> float:
        kids = [*([n.condition] if n.condition else []), *n.children]
        if not kids:
            x = next_x[0]
            next_x[0] += 1.0
        else:
            xs = [place(k, depth + 1, n) for k in kids]
            x = (min(xs) + max(xs)) / 2
        out.append((n, x, depth, parent))
        return x

    place(root, 0, None)
    return out


def render_png(spec: TreeSpec, path: str | Path) -> Path:
    """Draw the tree to a PNG with matplotlib (boxes coloured by kind, subtrees labelled).

    Args:
        spec: the tree.
        path: the PNG to write.

    Returns:
        The path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    placed = _layout(spec.root)
    where = {id(n): (x, d) for n, x, d, _ in placed}
    width = max(x for _, x, _, _ in placed) + 1
    depth = max(d for _, _, d, _ in placed) + 1
    fig = Figure(figsize=(max(4.0, 1.7 * width), max(2.5, 1.1 * depth)))
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    for n, x, d, parent in placed:
        if parent is not None:
            px, pd = where[id(parent)]
            ax.plot([px, x], [-pd, -d], color="#888888", lw=0.8, zorder=1)
        cond = getattr(n.cls, "IS_CONDITION", False)
        colour = _COLOURS.get(n.type) or _COLOURS["condition" if cond else n.kind]
        label = f"{n.name}\n{n.type}" + (f"\n[{n.subtree}: {n.namespace}]" if n.subtree else "")
        ax.text(
            x,
            -d,
            label,
            ha="center",
            va="center",
            fontsize=7,
            zorder=2,
            bbox={
                "boxstyle": "round,pad=0.3" if cond else "square,pad=0.3",
                "fc": colour,
                "ec": "#333333",
            },
        )
    ax.set_xlim(-0.7, width - 0.3)
    ax.set_ylim(-depth + 0.4, 0.6)
    out = Path(path)
    fig.savefig(out, dpi=110)
    return out
