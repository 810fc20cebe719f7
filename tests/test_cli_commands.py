"""The ace-bt command line: exit statuses, one-line errors, validate dispatch, plugins."""

from __future__ import annotations

import json
import textwrap

import pytest
from test_runner_fakes import TestPlugins
from test_runner_real import _Fallbacks

from ace_bt import cli
from ace_bt.paths import data_dir
from ace_bt.plugins import Registry, make_plugin_manager

TINY = data_dir("worlds") / "tiny.yaml"


@pytest.fixture
def with_test_plugins(monkeypatch):
    """The installed plugins plus the test stand-ins (fake_slam, boom, chase, ...)."""
    pm = make_plugin_manager()
    pm.register(TestPlugins(), name="test-plugins")
    pm.register(_Fallbacks(), name="test-fallbacks")
    reg = Registry.collect(pm)
    monkeypatch.setattr(cli, "_registry", lambda: (pm, reg))
    return reg


def experiment(tmp_path, stages, extra=""):
    path = tmp_path / "exp.yaml"
    path.write_text(
        textwrap.dedent(
            f"""\
            experiment: cli-test
            world: {TINY}
            course: true
            stages: {stages}
            """
        )
        + extra
    )
    return str(path)


FAKE = "{slam: rbpf_grid, fusion: test_pass, planner: grid_astar, local: pure_pursuit}"


def one_line_error(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_run_course_success_exit_0_and_outputs(tmp_path, capsys, with_test_plugins):
    out = tmp_path / "out"
    code = cli.main(["run", "--experiment", experiment(tmp_path, FAKE), "--out", str(out)])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reason"] == "goal_reached" and summary["experiment"] == "cli-test"
    assert "SUCCESS: goal_reached" in capsys.readouterr().out


def test_run_time_limit_exit_1(tmp_path, capsys, with_test_plugins):
    code = cli.main(
        [
            "run",
            "--experiment",
            experiment(tmp_path, FAKE),
            "--time-limit",
            "2",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert code == 1
    assert "FAILED: time_limit" in capsys.readouterr().out


def test_plugin_raising_mid_step_exit_1_with_plugin_named(tmp_path, capsys, with_test_plugins):
    stages = "{slam: rbpf_grid, fusion: test_pass, planner: grid_astar, local: boom_local}"
    extra = "params: {boom_local: {after: 5}}\n"
    code = cli.main(
        ["run", "--experiment", experiment(tmp_path, stages, extra), "--out", str(tmp_path / "o")]
    )
    cap = capsys.readouterr()
    assert code == 1
    assert "FAILED: plugin_error" in cap.out
    line = one_line_error(cap.err)
    assert "local plugin 'boom_local' raised ValueError" in line
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["reason"] == "plugin_error"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "--world", "nowhere.yaml", "--course"], "nowhere.yaml: no such file"),
        (["run", "--experiment", "nowhere.yaml"], "nowhere.yaml: no such file"),
        (["validate", "nowhere.yaml"], "nowhere.yaml: no such file"),
        (["tree", "show", "nowhere.yaml"], "no such file"),
        (["world", "show", "nowhere.yaml", "-o", "x.png"], "nowhere.yaml: no such file"),
    ],
)
def test_missing_files_exit_2_with_one_line(args, message, capsys):
    assert cli.main(args) == 2
    assert message in one_line_error(capsys.readouterr().err)


@pytest.mark.parametrize(
    ("stages", "extra", "message"),
    [
        ("{slam: rbpf_gird}", "", "unknown slam plugin 'rbpf_gird'"),
        ("{slma: rbpf_grid}", "", "unknown stage 'slma'"),
        (FAKE, "params: {grid_astar: {margin: fat}}\n", "wrong type"),
        (
            "{slam: rbpf_grid, fusion: test_pass, planner: grid_astar, local: pure_pursuit, "
            "tracking: boom}",
            "params: {boom: {in_setup: true}}\n",
            "tracking plugin 'boom' raised RuntimeError: cannot start",
        ),
    ],
)
def test_bad_experiments_exit_2(tmp_path, capsys, with_test_plugins, stages, extra, message):
    code = cli.main(
        ["run", "--experiment", experiment(tmp_path, stages, extra), "--out", str(tmp_path / "o")]
    )
    assert code == 2
    assert message in one_line_error(capsys.readouterr().err)


def test_yaml_syntax_error_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("experiment: [x\n")
    assert cli.main(["run", "--experiment", str(bad)]) == 2
    assert f"{bad}:2: YAML syntax error" in one_line_error(capsys.readouterr().err)


def test_validate_tells_file_kinds_apart(tmp_path, capsys, with_test_plugins):
    dialogue = data_dir("worlds") / "tiny_anna.yaml"
    files = [
        str(data_dir("trees") / "course.yaml"),
        str(TINY),
        str(dialogue),
        experiment(tmp_path, FAKE),
    ]
    assert cli.main(["validate", *files]) == 0
    out = capsys.readouterr().out
    for kind in ("(tree)", "(world)", "(dialogue)", "(experiment)"):
        assert kind in out


def test_validate_reports_each_error_with_file_and_line(tmp_path, capsys):
    tree = tmp_path / "t.yaml"
    tree.write_text("tree: t\nroot:\n  type: follow_corse\n")
    other = tmp_path / "o.yaml"
    other.write_text("something: else\n")
    assert cli.main(["validate", str(tree), str(other)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith(f"{tree}:3: ") and "follow_course" in err[0]
    assert err[1].startswith(f"{other}:1: cannot tell what this file is")


def test_plugins_lists_stages_parameters_and_defaults(capsys, with_test_plugins):
    assert cli.main(["plugins"]) == 0
    out = capsys.readouterr().out
    for stage in ("slam:", "traversability:", "fusion:", "planner:", "local:", "exploration:"):
        assert stage in out
    assert "rbpf_grid (default)" in out
    assert "particles: int = 30" in out
    assert "line: a line" in out and "fail_calls: int = 0" in out


def test_tree_show_unicode(capsys):
    assert cli.main(["tree", "show", str(data_dir("trees") / "course.yaml")]) == 0
    assert "FollowCourse" in capsys.readouterr().out


def test_unknown_variant_exit_2(tmp_path, capsys, with_test_plugins):
    code = cli.main(["run", "--experiment", experiment(tmp_path, FAKE), "--variant", "nope"])
    assert code == 2
    assert "unknown variant 'nope'" in one_line_error(capsys.readouterr().err)


def test_license_file_is_the_mit_licence_pyproject_names():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "LICENSE").read_text()
    assert text.startswith("MIT License") and "Copyright (c) 2026 the ace-bt authors" in text
    assert 'license = { text = "MIT" }' in (root / "pyproject.toml").read_text()
