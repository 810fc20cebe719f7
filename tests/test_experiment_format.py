"""Experiment files: structure, stage selection with SPEC defaults, and each mistake's error."""

from __future__ import annotations

import textwrap

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_runner_fakes import fake_registry

from ace_bt.errors import InputError
from ace_bt.experiment import REQUIRED_STAGES, load_experiment, validate_experiment
from ace_bt.paths import data_dir


@pytest.fixture
def registry():
    return fake_registry()[1]


def write(tmp_path, text, name="exp.yaml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


GOOD = """\
    experiment: demo
    world: w.yaml
    seeds: [1, 2]
    stages: {slam: fake_slam, fusion: fake_fusion, planner: line, local: chase}
    params: {line: {fail_calls: 1}}
    variants:
      - {name: frozen, stages: {local: frozen}}
      - {name: patient, params: {line: {fail_calls: 3}}}
    """


def test_good_experiment_resolves_paths_and_variants(tmp_path, registry):
    (tmp_path / "w.yaml").write_text("world: x\n")
    exp = load_experiment(write(tmp_path, GOOD))
    assert exp.worlds[0].path == tmp_path / "w.yaml"
    assert exp.seeds == (1, 2)
    assert exp.variant_names() == ["frozen", "patient"]
    base = exp.selections(registry)
    assert {s: sel.plugin.name for s, sel in base.items()} == {
        "slam": "fake_slam",
        "fusion": "fake_fusion",
        "planner": "line",
        "local": "chase",
    }  # optional stages whose default is not installed are skipped
    assert base["planner"].params.fail_calls == 1
    assert exp.selections(registry, "frozen")["local"].plugin.name == "frozen"
    assert exp.selections(registry, "patient")["planner"].params.fail_calls == 3


def test_generated_world_and_list_of_worlds(tmp_path):
    (tmp_path / "a.yaml").write_text("world: a\n")
    exp = load_experiment(
        write(
            tmp_path,
            """\
            experiment: e
            world: [a.yaml, {generate: {blocks: [2, 3], seed: 5}}]
            """,
        )
    )
    assert [w.label for w in exp.worlds] == ["a", "gen2x3s5"]
    assert exp.worlds[1].blocks == (2, 3)


def test_a_generated_world_with_people_waiting_to_cross(tmp_path):
    exp = load_experiment(
        write(tmp_path, "experiment: e\nworld: {generate: {seed: 5, waiting: 0.25}}\n")
    )
    (world,) = exp.worlds
    assert world.waiting == 0.25 and world.gen_params().waiting == 0.25
    plain = load_experiment(write(tmp_path, "experiment: e\nworld: {generate: {seed: 5}}\n"))
    assert plain.worlds[0].gen_params() is None, "the generator's own defaults: nobody waits"


HEAD = (
    "experiment: e\nstages: {slam: fake_slam, fusion: fake_fusion, planner: line, local: chase}\n"
)
BAD = [
    ("experiment: e\nstages: {slma: fake_slam}\n", 2, "unknown stage 'slma'", "slam"),
    (
        "experiment: e\nstages: {slam: fake_slan}\n",
        2,
        "unknown slam plugin 'fake_slan'",
        "fake_slam",
    ),
    (
        HEAD + "params:\n  line: {fail_calls: 'two'}\n",
        4,
        "wrong type: expected an integer",
        None,
    ),
    (
        HEAD + "params:\n  line: {fail_call: 2}\n",
        4,
        "unknown parameter 'fail_call'",
        "fail_calls",
    ),
    (
        HEAD + "params:\n  lien: {fail_calls: 2}\n",
        4,
        "params for unknown plugin 'lien'",
        "line",
    ),
    ("experiment: e\nseed: [1]\n", 2, "unknown key 'seed'", "seeds"),
    ("experiment: e\nseeds: [1, x]\n", 2, "seeds must be a list of integers", None),
    ("experiment: e\nworld: nowhere.yaml\n", 2, "no such world file", None),
    ("experiment: e\nworld: {generate: {blocks: [0, 2], seed: 1}}\n", 2, "blocks must be", None),
    ("experiment: e\nworld: {generate: {seed: 1, waiting: 2}}\n", 2, "waiting is the share", None),
    (
        "experiment: e\nvariants:\n  - {name: a}\n  - {name: a}\n",
        4,
        "duplicate variant name 'a'",
        None,
    ),
    ("experiment: e\nvariants:\n  - {nme: a}\n", 3, "unknown key 'nme'", "name"),
    (
        HEAD.replace("local: chase", "local: null"),
        2,
        "cannot be skipped",
        None,
    ),
    ("experiment: e\ntree: missing.yaml\n", 2, "no such tree file", None),
    ("experiment: e\ncourse: yes please\n", 2, "course must be true or false", None),
    ("experiment: e\nshaking: 1\n", 2, "shaking must be true or false, got 1", None),
    (
        "experiment: e\nvariants:\n  - {name: a}\n  - {name: b, shaking: 'on'}\n",
        4,
        "shaking must be true or false, got 'on'",
        None,
    ),
    ("experiment: e\nvariants:\n  - {name: a, shakin: true}\n", 3, "unknown key", "shaking"),
    ("experiment: [e\n", 2, "YAML syntax error", None),
]


@pytest.mark.parametrize(("text", "line", "message", "hint"), BAD)
def test_each_mistake_has_its_error(tmp_path, registry, text, line, message, hint):
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        exp = load_experiment(path)
        exp.selections(registry)
        for v in exp.variants:
            exp.selections(registry, v.name)
    err = info.value
    assert message in str(err)
    assert err.file == str(path)
    assert err.line == line, str(err)
    assert err.hint == hint


def test_shaking_comes_from_the_variant_else_the_experiment(tmp_path):
    exp = load_experiment(
        write(
            tmp_path,
            """\
            experiment: e
            shaking: true
            variants:
              - {name: still, shaking: false}
              - {name: inherits}
            """,
        )
    )
    assert exp.shaking_for(None) is True
    assert exp.shaking_for("still") is False
    assert exp.shaking_for("inherits") is True
    assert load_experiment(write(tmp_path, "experiment: e\n", "b.yaml")).shaking_for() is False
    with pytest.raises(InputError, match="unknown variant"):
        exp.shaking_for("nope")


def test_a_bad_shaking_names_file_line_and_key(tmp_path):
    path = write(tmp_path, "experiment: e\nvariants:\n  - name: a\n    shaking: maybe\n")
    with pytest.raises(InputError) as info:
        load_experiment(path)
    assert (info.value.file, info.value.line, info.value.where) == (
        str(path),
        4,
        "variants[0].shaking",
    )


def test_unknown_variant_has_did_you_mean(tmp_path, registry):
    (tmp_path / "w.yaml").write_text("world: x\n")
    exp = load_experiment(write(tmp_path, GOOD))
    with pytest.raises(InputError, match="unknown variant 'frozn'") as info:
        exp.selections(registry, "frozn")
    assert info.value.hint == "frozen"


def test_missing_required_default_is_reported(tmp_path):
    from ace_bt.plugins import Registry, make_plugin_manager

    empty = Registry.collect(make_plugin_manager(autoload=False))
    exp = load_experiment(write(tmp_path, "experiment: e\n"))
    with pytest.raises(InputError, match="default slam plugin 'rbpf_grid' is not installed"):
        exp.selections(empty)
    assert "slam" in REQUIRED_STAGES


def test_validate_collects_errors_of_every_variant(tmp_path, registry):
    (tmp_path / "sub").mkdir()
    path = write(
        tmp_path,
        """\
        experiment: e
        world: ../w.yaml
        stages: {slam: fake_slam, fusion: fake_fusion, planner: line, local: chase}
        variants:
          - {name: a, stages: {local: nope}}
          - {name: b, stages: {planner: nada}}
        """,
        name="sub/e.yaml",
    )
    (tmp_path / "w.yaml").write_text("world: x\n")
    errors = validate_experiment(path, registry)
    messages = [str(e) for e in errors]
    assert any("unknown local plugin 'nope'" in m for m in messages)
    assert any("unknown planner plugin 'nada'" in m for m in messages)


def test_shipped_experiments_load():
    for name in ("baseline.yaml", "planners.yaml", "slam.yaml"):
        exp = load_experiment(data_dir("experiments") / name)
        assert exp.course and exp.worlds[0].path.name == "munich_mini.yaml"
    base = load_experiment(data_dir("experiments") / "baseline.yaml")
    assert base.stages["slam"] == "ground_truth" and base.stages["planner"] == "grid_astar"


_leaf = st.one_of(
    st.none(), st.booleans(), st.integers(-3, 3), st.floats(allow_nan=False), st.text(max_size=6)
)
_value = st.recursive(
    _leaf,
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)
_keys = st.sampled_from(
    ["experiment", "world", "tree", "seeds", "stages", "params", "variants", "course", "x"]
)


@settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(doc=st.dictionaries(_keys, _value, max_size=6))
def test_arbitrary_yaml_gives_an_experiment_or_a_clean_error(tmp_path, registry, doc):
    import yaml

    path = tmp_path / "h.yaml"
    path.write_text(yaml.safe_dump(doc))
    try:
        exp = load_experiment(path)
        for name in [None, *(v.name for v in exp.variants)]:
            exp.selections(registry, name)
    except InputError as exc:
        assert exc.file == str(path)
        assert str(exc)


def test_shipped_experiments_validate_against_the_installed_plugins():
    from ace_bt.plugins import Registry, make_plugin_manager

    registry = Registry.collect(make_plugin_manager())
    for path in sorted(data_dir("experiments").glob("*.yaml")):
        assert validate_experiment(path, registry) == [], path


def test_params_of_a_plugin_no_stage_uses_are_still_checked(tmp_path, registry):
    exp = load_experiment(write(tmp_path, HEAD + "params:\n  frozen: {}\n  boom: {aftr: 3}\n"))
    with pytest.raises(InputError, match="unknown parameter 'aftr'") as info:
        exp.selections(registry)
    assert info.value.line == 5 and info.value.hint == "after"


def test_a_generated_world_loads_and_is_seeded():
    from ace_bt.experiment import WorldSource

    a = WorldSource(blocks=(2, 2), seed=3).load()
    b = WorldSource(blocks=(2, 2), seed=3).load()
    assert a.name == b.name and a.bounds == b.bounds and a.goal_name
