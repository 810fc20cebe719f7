"""Sweeps: variants × seeds × worlds, results.csv row by row, --resume, report."""

from __future__ import annotations

import csv
import textwrap

import pytest

from ace_bt import cli, sweep
from ace_bt.paths import data_dir

TINY = data_dir("worlds") / "tiny.yaml"


def experiment(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text(
        textwrap.dedent(
            f"""\
            experiment: sweep-test
            world: {TINY}
            seeds: [1, 2]
            course: true
            time_limit_s: 4
            stages: {{slam: rbpf_grid, traversability: null, tracking: null, roadmap: null,
                      exploration: null, fusion: ace_max, planner: grid_astar}}
            variants:
              - {{name: pp, stages: {{local: pure_pursuit}}}}
              - {{name: dwa, stages: {{local: dynamic_window}}}}
            """
        )
    )
    return path


def rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_sweep_runs_variants_by_seeds_in_a_pool(tmp_path, capsys):
    out = tmp_path / "out"
    code = cli.main(["sweep", str(experiment(tmp_path)), "--workers", "2", "--out", str(out)])
    assert code == 0
    got = rows(out / "results.csv")
    assert sorted((r["variant"], r["seed"]) for r in got) == [
        ("dwa", "1"),
        ("dwa", "2"),
        ("pp", "1"),
        ("pp", "2"),
    ]
    assert all(r["reason"] == "time_limit" for r in got)
    assert all(float(r["sim_time_s"]) == pytest.approx(4.0, abs=0.06) for r in got)
    assert (out / "pp" / "tiny" / "seed1" / "summary.json").is_file()
    assert (out / "comparison.png").stat().st_size > 1000


def test_interrupted_sweep_keeps_rows_and_resume_skips_them(tmp_path, monkeypatch):
    calls = []

    def fake_run(job):
        calls.append(job.key)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return {
            "variant": job.variant,
            "world": job.world,
            "seed": job.seed,
            "success": True,
            "reason": "goal_reached",
            "sim_time_s": 1.0,
        }

    monkeypatch.setattr(sweep, "run_job", fake_run)
    exp, out = experiment(tmp_path), tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(exp, out=out, workers=1)
    assert len(rows(out / "results.csv")) == 2  # written as they finished
    calls.clear()
    new = sweep.run_sweep(exp, out=out, workers=1, resume=True)
    assert len(new) == 2 and len(calls) == 2
    assert len(rows(out / "results.csv")) == 4
    assert len({(r["variant"], r["seed"]) for r in rows(out / "results.csv")}) == 4


def test_report_table_and_plot(tmp_path, capsys):
    path = tmp_path / "results.csv"
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=sweep.COLUMNS)
        w.writeheader()
        w.writerow({"variant": "a", "world": "w", "seed": 1, "success": True, "sim_time_s": 10})
        w.writerow({"variant": "a", "world": "w", "seed": 2, "success": False, "sim_time_s": 20})
        w.writerow({"variant": "b", "world": "w", "seed": 1, "success": True, "sim_time_s": 5})
    assert cli.main(["report", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    a = next(line for line in out if line.startswith("a "))
    assert a.split()[1:4] == ["2", "0.500", "15.000"]
    assert (tmp_path / "comparison.png").is_file()


def test_sweep_with_bad_experiment_runs_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("experiment: x\nstages: {planner: nope}\n")
    assert cli.main(["sweep", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "unknown planner plugin 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "o" / "results.csv").exists()


@pytest.mark.slow
def test_sweep_on_a_local_dask_cluster(tmp_path):
    pytest.importorskip("dask.distributed")
    out = tmp_path / "out"
    exp = experiment(tmp_path)
    text = exp.read_text().replace("seeds: [1, 2]", "seeds: [1]")
    exp.write_text(text)
    rows_ = sweep.run_sweep(exp, out=out, workers=1, dask="local")
    assert sorted(r["variant"] for r in rows_) == ["dwa", "pp"]
    assert all(r["reason"] == "time_limit" for r in rows_)


def test_dask_missing_is_a_clear_message(tmp_path, monkeypatch, capsys):
    import builtins

    real_import = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name.startswith("dask"):
            raise ImportError("no dask (test)")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    code = cli.main(
        ["sweep", str(experiment(tmp_path)), "--dask", "local", "--out", str(tmp_path / "o")]
    )
    assert code == 2
    assert 'pip install "ace-bt[dask]"' in capsys.readouterr().err
