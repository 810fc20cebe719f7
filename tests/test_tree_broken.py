"""The corpus of broken tree files: each must give exactly the error listed here.

Every file under tests/data/trees/broken/ is in :data:`BROKEN` with the file the first error
names (relative to that folder; a subtree's own mistakes are located in the subtree), its
line, the node path, a message substring and the "did you mean" hint.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from test_tree_support import BEHAVIOURS, DATA, clean_blackboard  # noqa: F401

from ace_bt.errors import InputError, InputErrors
from ace_bt.tree import load_tree, validate_tree_file
from ace_bt.validation import WrongKindError

BROKEN_DIR = DATA / "broken"

# (file, file the error names, line, node path, message substring, hint)
BROKEN = [
    (
        "bad_name.yaml",
        "bad_name.yaml",
        7,
        "/Mission/Succeed",
        "`name` must be a non-empty string without '/', got str 'a/b'",
        None,
    ),
    (
        "bad_policy.yaml",
        "bad_policy.yaml",
        5,
        "/Both",
        "bad parallel policy 'success_on_al': expected one of success_on_all, s",
        "success_on_all",
    ),
    (
        "bad_remap_syntax.yaml",
        "bad_remap_syntax.yaml",
        7,
        "/Mission/P",
        "bad remap syntax for port 'out': expected \"{key}\"",
        None,
    ),
    (
        "bad_subtree_name.yaml",
        "bad_subtree_name.yaml",
        7,
        "/Mission/two words",
        "a subtree name is its blackboard namespace: letters, digits, _ and -, ",
        None,
    ),
    (
        "bad_tree_name.yaml",
        "bad_tree_name.yaml",
        1,
        None,
        "`tree` must be a name of letters, digits, _ and -, got a list",
        None,
    ),
    (
        "child_on_behaviour.yaml",
        "child_on_behaviour.yaml",
        9,
        "/Mission/Ok",
        "'succeed' is a behaviour: it takes no children",
        None,
    ),
    (
        "child_on_composite.yaml",
        "child_on_composite.yaml",
        6,
        "/Mission",
        "'sequence' is a composite: it takes a list of `children`, not `child`",
        None,
    ),
    (
        "children_on_decorator.yaml",
        "children_on_decorator.yaml",
        6,
        "/Again",
        "'retry' is a decorator: it takes one `child`, not `children`",
        None,
    ),
    (
        "decorator_child_list.yaml",
        "decorator_child_list.yaml",
        5,
        "/Not",
        "`child` must be one node",
        None,
    ),
    (
        "decorator_missing_child.yaml",
        "decorator_missing_child.yaml",
        7,
        "/Mission/Not",
        "missing key 'child'",
        None,
    ),
    (
        "default_key_unwritten.yaml",
        "default_key_unwritten.yaml",
        8,
        "/Mission/Follow",
        "input port 'route' reads /route, which no node in the tree writes and ",
        "/course",
    ),
    (
        "duplicate_names.yaml",
        "duplicate_names.yaml",
        11,
        "/Mission/Sequence/Step",
        "duplicate node name 'Step' in namespace /",
        None,
    ),
    (
        "empty_children.yaml",
        "empty_children.yaml",
        6,
        "/Mission",
        "'selector' needs at least one child",
        None,
    ),
    (
        "guard_missing_condition.yaml",
        "guard_missing_condition.yaml",
        3,
        "/Guard",
        "missing key 'condition'",
        None,
    ),
    (
        "include_cycle.yaml",
        "subtrees/cycle_c.yaml",
        7,
        "/Mission/cycle_b/B/cycle_c/C/Subtree",
        "include cycle: include_cycle.yaml -> cycle_b.yaml -> cycle_c.yaml -> i",
        None,
    ),
    (
        "invalid_param_value.yaml",
        "invalid_param_value.yaml",
        5,
        "/Again",
        "invalid parameters: num_failures must be at least 1",
        None,
    ),
    (
        "literal_param.yaml",
        "literal_param.yaml",
        5,
        "/Go",
        "params.mode: wrong type: expected one of 'a', 'b', got 'c'",
        None,
    ),
    (
        "memory_not_bool.yaml",
        "memory_not_bool.yaml",
        5,
        "/Mission",
        "`memory` must be true or false, got int 1",
        None,
    ),
    (
        "missing_children.yaml",
        "missing_children.yaml",
        3,
        "/Mission",
        "missing key 'children'",
        None,
    ),
    ("missing_memory.yaml", "missing_memory.yaml", 3, "/Mission", "missing key 'memory'", None),
    (
        "missing_param.yaml",
        "missing_param.yaml",
        3,
        "/Again",
        "missing required parameter 'num_failures'",
        None,
    ),
    ("missing_policy.yaml", "missing_policy.yaml", 3, "/Both", "missing key 'policy'", None),
    ("missing_root.yaml", "missing_root.yaml", 1, None, "missing key 'root'", None),
    (
        "missing_subtree_file.yaml",
        "missing_subtree_file.yaml",
        8,
        "/Mission/Subtree",
        "subtree file not found: subtrees/nowhere.yaml",
        None,
    ),
    ("missing_tree_key.yaml", "missing_tree_key.yaml", 1, None, "missing key 'tree'", None),
    ("missing_type.yaml", "missing_type.yaml", 7, "/Mission/Lost", "missing key 'type'", None),
    (
        "node_not_mapping.yaml",
        "node_not_mapping.yaml",
        8,
        "/Mission",
        "a node must be a mapping with `type`, got str 'succeed'",
        None,
    ),
    (
        "not_mapping.yaml",
        "not_mapping.yaml",
        1,
        None,
        "a tree file is a mapping with `tree` and `root`, got a list",
        None,
    ),
    (
        "params_not_mapping.yaml",
        "params_not_mapping.yaml",
        5,
        "/Go",
        "`params` must be a mapping, got a list",
        None,
    ),
    (
        "port_type_mismatch.yaml",
        "port_type_mismatch.yaml",
        8,
        "/Mission/S",
        "input port 'text' reads /words as str, but /Mission/P writes int",
        None,
    ),
    (
        "remap_on_plain_decorator.yaml",
        "remap_on_plain_decorator.yaml",
        5,
        "/Not",
        "'inverter' has no ports to remap",
        None,
    ),
    (
        "selected_unknown_child.yaml",
        "selected_unknown_child.yaml",
        6,
        "/Both",
        "selected child 'Nope' is not a child of this parallel",
        None,
    ),
    (
        "subtree_error_inside.yaml",
        "subtrees/broken_inside.yaml",
        10,
        "/Mission/inner/Inner/Go",
        "params.count: wrong type: expected an integer, got 1.5",
        None,
    ),
    (
        "subtree_remap_unused.yaml",
        "subtree_remap_unused.yaml",
        9,
        "/Mission/Subtree",
        "the subtree never uses key 'cuont'",
        "count",
    ),
    (
        "param_ref_wrong_type.yaml",
        "param_ref_wrong_type.yaml",
        6,
        "/Go",
        "params.count: wrong type: expected an integer, got 0.5",
        None,
    ),
    (
        "type_not_string.yaml",
        "type_not_string.yaml",
        7,
        "/Mission",
        "`type` must be a string, got a list",
        None,
    ),
    (
        "unconnected_input.yaml",
        "unconnected_input.yaml",
        8,
        "/Mission/C",
        "input port 'inp' reads /valeu, which no node in the tree writes and th",
        "/value",
    ),
    (
        "unknown_behaviour.yaml",
        "unknown_behaviour.yaml",
        8,
        "/Mission/Done",
        "unknown node type 'succed'",
        "succeed",
    ),
    (
        "unknown_error_code.yaml",
        "unknown_error_code.yaml",
        7,
        "/Recover/NoPath",
        "invalid parameters: unknown error code 'no_pth'",
        None,
    ),
    (
        "unknown_node_key.yaml",
        "unknown_node_key.yaml",
        7,
        "/Mission/Go",
        "unknown key 'parms' for 'drive'",
        "params",
    ),
    (
        "unknown_param.yaml",
        "unknown_param.yaml",
        11,
        "/Mission/Go",
        "params.cuont: unknown parameter 'cuont'",
        "count",
    ),
    (
        "unknown_param_ref.yaml",
        "unknown_param_ref.yaml",
        6,
        "/Go",
        "unknown parameter reference '$sped'",
        "$speed",
    ),
    ("unknown_port.yaml", "unknown_port.yaml", 9, "/Mission/P", "unknown port 'outt'", "out"),
    (
        "unknown_subtree_param.yaml",
        "unknown_subtree_param.yaml",
        9,
        "/Mission/Subtree",
        "unknown subtree parameter 'max_peple'",
        "max_people",
    ),
    (
        "unknown_top_key.yaml",
        "unknown_top_key.yaml",
        2,
        None,
        "unknown top-level key 'parms'",
        "params",
    ),
    (
        "unknown_type.yaml",
        "unknown_type.yaml",
        7,
        "/Mission/Sequnce",
        "unknown node type 'sequnce'",
        "sequence",
    ),
    (
        "unremapped_input.yaml",
        "unremapped_input.yaml",
        7,
        "/Mission/C",
        "input port 'inp' is not connected: remap it",
        None,
    ),
    (
        "world_file.yaml",
        "world_file.yaml",
        1,
        None,
        "is a world file, expected a tree",
        None,
    ),
    (
        "wrong_param_type.yaml",
        "wrong_param_type.yaml",
        9,
        "/Mission/Go",
        "params.speed: wrong type: expected a number, got 'fast'",
        None,
    ),
    (
        "yaml_syntax.yaml",
        "yaml_syntax.yaml",
        4,
        None,
        "YAML syntax error: mapping values are not allowed here",
        None,
    ),
    (
        "writes_runner_key.yaml",
        "writes_runner_key.yaml",
        7,
        "/Mission/Clock",
        "output port 'out' writes /time, which the runner writes",
        None,
    ),
    (
        "runner_key_type.yaml",
        "runner_key_type.yaml",
        7,
        "/Mission/Speak",
        "input port 'text' reads /time as str, but it holds float",
        None,
    ),
    (
        "duplicate_subtree_instances.yaml",
        "duplicate_subtree_instances.yaml",
        8,
        "/Mission/ask",
        "subtree namespace /ask is used twice",
        None,
    ),
    (
        "python_tag.yaml",
        "python_tag.yaml",
        4,
        None,
        "could not determine a constructor for the tag",
        None,
    ),
]


def test_every_broken_file_is_listed() -> None:
    on_disk = {p.name for p in BROKEN_DIR.glob("*.yaml")}
    assert on_disk == {row[0] for row in BROKEN}
    assert len(on_disk) >= 25


@pytest.mark.parametrize(("name", "efile", "line", "where", "message", "hint"), BROKEN)
def test_broken_tree_reports_exact_error(name, efile, line, where, message, hint) -> None:
    errors = validate_tree_file(BROKEN_DIR / name, BEHAVIOURS)
    assert errors, f"{name} should not validate"
    first = errors[0]
    assert isinstance(first, InputError)
    assert Path(first.file).resolve() == (BROKEN_DIR / efile).resolve()
    assert first.line == line
    assert first.where == where
    assert message in first.message
    assert first.hint == hint


@pytest.mark.parametrize("name", [row[0] for row in BROKEN])
def test_load_tree_raises_input_errors(name) -> None:
    with pytest.raises(InputErrors) as info:
        load_tree(BROKEN_DIR / name, BEHAVIOURS)
    assert info.value.errors
    assert all(isinstance(e, InputError) for e in info.value.errors)
    text = str(info.value)
    first = info.value.errors[0]
    # a file of the wrong kind is named by its path alone ("W is a world file, expected a tree")
    assert (first.file if isinstance(first, WrongKindError) else str(first.line)) in text


def test_all_errors_of_a_file_are_reported(tmp_path) -> None:
    bad = tmp_path / "many.yaml"
    bad.write_text(
        "tree: many\n"
        "root:\n"
        "  type: sequence\n"
        "  name: Mission\n"
        "  children:\n"
        "    - {type: succed}\n"
        "    - {type: retry, child: {type: succeed}}\n"
        "    - {type: drive, params: {speed: fast}}\n"
    )
    errors = validate_tree_file(bad, BEHAVIOURS)
    got = [(e.line, e.message.split(" (")[0]) for e in errors]
    assert got == [
        (3, "missing key 'memory'"),
        (6, "unknown node type 'succed'"),
        (7, "missing required parameter 'num_failures'"),
        (8, "params.speed: wrong type: expected a number, got 'fast'"),
    ]
    assert errors[1].hint == "succeed"


def test_str_of_error_has_file_line_path_and_hint() -> None:
    (error,) = validate_tree_file(BROKEN_DIR / "unknown_behaviour.yaml", BEHAVIOURS)
    text = str(error)
    assert text.endswith("(did you mean 'succeed'?)")
    assert "unknown_behaviour.yaml:8: /Mission/Done: unknown node type 'succed'" in text


def test_unknown_tree_parameter_override() -> None:
    with pytest.raises(InputErrors) as info:
        load_tree(DATA / "valid" / "params.yaml", BEHAVIOURS, params={"sped": 1.0})
    (error,) = info.value.errors
    assert error.message == "unknown tree parameter 'sped'"
    assert error.hint == "speed"


def test_missing_file_is_an_input_error(tmp_path) -> None:
    (error,) = validate_tree_file(tmp_path / "nope.yaml", BEHAVIOURS)
    assert error.message == "no such file"
