"""Bad input a new user types: exit 2 with one line on stderr, never an internal error (3)."""

from __future__ import annotations

import json

import pytest
import yaml
from test_cli_commands import FAKE, TINY, experiment, one_line_error, with_test_plugins  # noqa: F401

from ace_bt import cli
from ace_bt.paths import data_dir

KIND_FILES = {
    "tree": data_dir("trees") / "course.yaml",
    "world": TINY,
    "dialogue": data_dir("worlds") / "tiny_anna.yaml",
    "experiment": data_dir("experiments") / "baseline.yaml",
}
A = {"tree": "a tree", "world": "a world", "dialogue": "a dialogue", "experiment": "an experiment"}


def course_run(tmp_path, *extra: str) -> list[str]:
    return ["run", "--course", "--world", str(TINY), "--out", str(tmp_path / "o"), *extra]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--seed", "-1"], "--seed: a seed is an integer >= 0, got -1"),
        (["--time-limit", "-5"], "--time-limit: simulated seconds, a number > 0, got -5"),
        (["--time-limit", "0"], "--time-limit: simulated seconds, a number > 0, got 0"),
        (["--time-limit", "nan"], "a number > 0, got nan"),
    ],
)
def test_bad_numbers_exit_2_before_anything_runs(tmp_path, capsys, args, message):
    assert cli.main(course_run(tmp_path, *args)) == 2
    assert message in one_line_error(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()  # nothing ran


def test_world_generate_negative_seed_exit_2(tmp_path, capsys):
    out = tmp_path / "c.yaml"
    assert cli.main(["world", "generate", "--blocks", "1x1", "--seed", "-1", "-o", str(out)]) == 2
    assert "--seed: a seed is an integer >= 0" in one_line_error(capsys.readouterr().err)
    assert not out.exists()


@pytest.mark.parametrize("under", ["file", "proc"])
def test_unwritable_out_exit_2(tmp_path, capsys, under):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    out = blocker / "x" if under == "file" else "/proc/ace-bt-x"
    args = ["run", "--course", "--world", str(TINY), "--time-limit", "1", "--out", str(out)]
    assert cli.main(args) == 2
    line = one_line_error(capsys.readouterr().err)
    assert f"--out {out}: cannot create this folder" in line


def test_unwritable_record_and_picture_exit_2(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert cli.main(course_run(tmp_path, "--record", str(blocker / "s.pkl.gz"))) == 2
    assert "--record" in one_line_error(capsys.readouterr().err)
    assert cli.main(["world", "show", str(TINY), "-o", str(blocker / "w.png")]) == 2
    assert f"cannot create its folder {blocker}" in one_line_error(capsys.readouterr().err)
    assert cli.main(["world", "show", str(TINY), "-o", str(tmp_path)]) == 2
    assert "is a folder, expected a file name" in one_line_error(capsys.readouterr().err)


@pytest.mark.usefixtures("with_test_plugins")
def test_time_limit_option_overrides_the_experiment_exactly(tmp_path, capsys):
    out = tmp_path / "o"
    exp = experiment(tmp_path, FAKE, "time_limit_s: 600\n")
    assert cli.main(["run", "--experiment", exp, "--time-limit", "0.5", "--out", str(out)]) == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reason"] == "time_limit" and summary["sim_time_s"] <= 0.55


def courseless_world(tmp_path):
    """tiny.yaml without its course (and without its dialogue files, which stay beside it)."""
    doc = yaml.safe_load(TINY.read_text())
    del doc["course"]
    for ped in doc["pedestrians"]:
        ped.pop("dialogue", None)
    world = tmp_path / "no_course.yaml"
    world.write_text(yaml.safe_dump(doc))
    return world


def test_course_run_on_a_world_without_a_course_exit_2(tmp_path, capsys):
    world = courseless_world(tmp_path)
    out = tmp_path / "o"
    assert cli.main(["run", "--course", "--world", str(world), "--out", str(out)]) == 2
    line = one_line_error(capsys.readouterr().err)
    assert f"{world} has no course" in line
    assert not (out / "events.jsonl").exists()  # said before the episode starts


@pytest.mark.usefixtures("with_test_plugins")
def test_validate_rejects_negative_seeds_and_courseless_worlds(tmp_path, capsys):
    world = courseless_world(tmp_path)
    exp = tmp_path / "neg.yaml"
    exp.write_text(f"experiment: neg\nworld: {world}\nseeds: [1, -1]\ncourse: true\n")
    assert cli.main(["validate", str(exp)]) == 2
    assert f"{exp}:3: seeds[1]: a seed is an integer >= 0, got -1" in capsys.readouterr().err
    exp.write_text(f"experiment: neg\nworld: {world}\nseeds: [1]\ncourse: true\n")
    assert cli.main(["validate", str(exp)]) == 2
    assert f"{exp}:4: course: {world} has no course" in capsys.readouterr().err
    gen = tmp_path / "gen.yaml"
    gen.write_text("experiment: g\nworld: {generate: {blocks: [1, 1], seed: -3}}\n")
    assert cli.main(["validate", str(gen)]) == 2
    assert "world.generate.seed: a seed is an integer >= 0" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("option", "kind"),
    [(o, k) for o in ("world", "tree", "experiment") for k in sorted(KIND_FILES) if k != o],
)
def test_a_file_of_the_wrong_kind_says_what_it_is(capsys, option, kind):
    path = KIND_FILES[kind]
    args = ["run", f"--{option}", str(path)] + (["--course"] if option != "experiment" else [])
    assert cli.main(args) == 2
    line = one_line_error(capsys.readouterr().err)
    assert line == f"ace-bt: error: {path} is {A[kind]} file, expected {A[option]}"


def test_world_show_and_dialogue_references_use_the_same_shape(tmp_path, capsys):
    exp = KIND_FILES["experiment"]
    assert cli.main(["world", "show", str(exp), "-o", str(tmp_path / "w.png")]) == 2
    line = one_line_error(capsys.readouterr().err)
    assert line.endswith(f"{exp} is an experiment file, expected a world")
    doc = yaml.safe_load(TINY.read_text())
    doc["pedestrians"][0]["dialogue"] = str(TINY)  # a world where a dialogue belongs
    world = tmp_path / "w.yaml"
    world.write_text(yaml.safe_dump(doc))
    assert cli.main(["validate", str(world)]) == 2
    line = one_line_error(capsys.readouterr().err)
    assert line.startswith(f"{world}:") and "pedestrians[0].dialogue: " in line
    assert line.endswith(f"{TINY} is a world file, expected a dialogue")


@pytest.mark.usefixtures("with_test_plugins")
def test_validate_names_where_an_experiment_refers_to_a_file_of_the_wrong_kind(tmp_path, capsys):
    tree = KIND_FILES["tree"]
    exp = tmp_path / "refs.yaml"
    exp.write_text(f"experiment: refs\nworld: [{TINY}, {tree}]\ntree: {TINY}\n")
    assert cli.main(["validate", str(exp)]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"{exp}:2: world[1]: {tree} is a tree file, expected a world",
        f"{exp}:3: tree: {TINY} is a world file, expected a tree",
    ]


def test_no_command_prints_help_and_exits_2(capsys):
    assert cli.main([]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    assert "usage: ace-bt" in cap.err and "run" in cap.err and "validate" in cap.err


@pytest.mark.usefixtures("with_test_plugins")
def test_header_says_which_stages_are_skipped(tmp_path, capsys):
    stages = FAKE[:-1] + ", exploration: count_goals}"
    exp = experiment(tmp_path, stages)
    args = ["run", "--experiment", exp, "--time-limit", "1", "--out", str(tmp_path / "o")]
    assert cli.main(args) == 1
    header = capsys.readouterr().out.splitlines()[0]
    assert "exploration=count_goals (skipped: no behaviour reads /exploration/goals)" in header
    assert "slam=rbpf_grid," in header and "slam=rbpf_grid (skipped" not in header
