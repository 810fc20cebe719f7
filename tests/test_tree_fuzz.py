"""Arbitrary YAML gives a TreeSpec or a clean InputError / InputErrors, nothing else.

Three generators: random nested mappings, lists and scalars (keys drawn from the tree
vocabulary so that deep nodes get exercised); random mutations of a valid tree (keys deleted,
values replaced, keys added, children duplicated); and random edits of a valid file's text
(syntax errors). A tree that loads must also build.
"""

from __future__ import annotations

import copy
import tempfile
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_tree_support import BEHAVIOURS, DATA, clean_blackboard  # noqa: F401

from ace_bt.errors import InputError, InputErrors
from ace_bt.tree import TreeSpec, build_tree, load_tree

KEYS = [
    "tree",
    "root",
    "params",
    "type",
    "name",
    "memory",
    "children",
    "child",
    "condition",
    "policy",
    "selected",
    "synchronise",
    "remap",
    "file",
    "value",
    "key",
    "statuses",
    "num_failures",
    "speed",
]
WORDS = [
    "sequence",
    "selector",
    "parallel",
    "retry",
    "timeout",
    "eternal_guard",
    "inverter",
    "one_shot",
    "subtree",
    "succeed",
    "fail",
    "script",
    "produce",
    "consume",
    "wait",
    "check_blackboard",
    "success_on_all",
    "success_on_selected",
    "{x}",
    "{/x}",
    "$v",
    "$$v",
    "sub.yaml",
    "/abs/key",
    "",
]

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-5, 5),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(WORDS),
    st.text(max_size=8),
)
keys = st.one_of(st.sampled_from(KEYS), st.text(max_size=6), st.integers(-2, 2))
documents = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=6)),
    max_leaves=30,
)

FUZZ = settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def _check(text: str, folder: Path) -> None:
    """Loading ``text`` gives a TreeSpec (which builds) or a clean input error."""
    path = folder / "tree.yaml"
    path.write_text(text, encoding="utf-8")
    (folder / "sub.yaml").write_text(
        "tree: sub\nparams: {v: 1}\nroot: {type: produce, params: {value: $v}}\n"
    )
    try:
        spec = load_tree(path, BEHAVIOURS)
    except InputErrors as exc:
        assert exc.errors
        assert all(isinstance(e, InputError) for e in exc.errors)
        for e in exc.errors:
            assert str(e)
        return
    except InputError as exc:
        assert str(exc)
        return
    assert isinstance(spec, TreeSpec)
    build_tree(spec)


@FUZZ
@given(documents)
def test_arbitrary_yaml(doc: Any) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        _check(yaml.safe_dump(doc, allow_unicode=True), Path(tmp))


@FUZZ
@given(st.dictionaries(st.sampled_from(KEYS), documents, max_size=4))
def test_arbitrary_root_node(node: dict) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        _check(yaml.safe_dump({"tree": "t", "root": node}), Path(tmp))


VALID = yaml.safe_load((DATA / "valid" / "decorators.yaml").read_text())


def _containers(doc: Any, path: tuple = ()) -> list[tuple]:
    out = [path] if isinstance(doc, (dict, list)) else []
    items = (
        doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    )
    for k, v in items:
        out.extend(_containers(v, (*path, k)))
    return out


def _get(doc: Any, path: tuple) -> Any:
    for k in path:
        doc = doc[k]
    return doc


mutation = st.tuples(
    st.integers(0, 10_000),
    st.sampled_from(["delete", "replace", "add", "duplicate"]),
    keys,
    documents,
)


@FUZZ
@given(st.lists(mutation, min_size=1, max_size=4))
def test_mutations_of_a_valid_tree(mutations) -> None:
    doc = copy.deepcopy(VALID)
    for pick, action, key, value in mutations:
        spots = _containers(doc)
        target = _get(doc, spots[pick % len(spots)])
        if isinstance(target, dict):
            names = list(target)
            name = names[pick % len(names)] if names else key
            if action == "delete" and names:
                del target[name]
            elif action == "replace":
                target[name] = value
            elif action == "add":
                target[key] = value
            elif names:
                target[f"{name}_"] = copy.deepcopy(target[name])
        elif isinstance(target, list):
            i = pick % len(target) if target else 0
            if action == "delete" and target:
                del target[i]
            elif action == "replace" and target:
                target[i] = value
            elif action == "duplicate" and target:
                target.append(copy.deepcopy(target[i]))
            else:
                target.insert(i, value)
    with tempfile.TemporaryDirectory() as tmp:
        _check(yaml.safe_dump(doc), Path(tmp))


TEXT = (DATA / "valid" / "mission.yaml").read_text()


@FUZZ
@given(
    st.lists(
        st.tuples(st.integers(0, len(TEXT)), st.integers(0, 3), st.text(max_size=3)), max_size=5
    )
)
def test_text_edits_of_a_valid_tree(edits) -> None:
    text = TEXT
    for at, cut, insert in edits:
        at = min(at, len(text))
        text = text[:at] + insert + text[at + cut :]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "subtrees").mkdir()
        (folder / "subtrees" / "pair.yaml").write_text(
            (DATA / "valid" / "subtrees" / "pair.yaml").read_text()
        )
        _check(text, folder)
