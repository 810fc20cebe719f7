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
    # keyed summary fields are a column per key; stage_ms per simulated second sums to the
    # episode's wall time per simulated second
    for r in got:
        stage = [float(r[c]) for c in sweep.WALL_TIME_COLUMNS if c.startswith("stage_ms.")]
        assert len(stage) == 11
        total = 1000 * float(r["wall_time_s"]) / float(r["sim_time_s"])
        assert sum(stage) == pytest.approx(total, rel=0.05)
        assert r["trav_accuracy.curb"] == ""  # no traversability stage in this experiment


def test_interrupted_sweep_keeps_rows_and_resume_skips_them(tmp_path, monkeypatch):
    calls = []

    def fake_run(job, timeout_s):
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

    monkeypatch.setattr(sweep, "run_job_isolated", fake_run)
    exp, out = experiment(tmp_path), tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(exp, out=out, workers=1)
    assert len(rows(out / "results.csv")) == 2  # written as they finished
    calls.clear()
    new = sweep.run_sweep(exp, out=out, workers=1, resume=True)
    assert len(new.rows) == 2 and len(calls) == 2 and new.skipped == 2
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
    head = next(line for line in out if line.startswith("metric"))
    assert head.split()[1:] == ["a", "b"]
    ok = next(line for line in out if line.startswith("success"))
    # 1 of 2: Wilson 95% [0.09, 0.91]; 1 of 1: [0.21, 1.00]
    assert "1/2 = 0.50 [0.09, 0.91]" in ok and "1/1 = 1.00 [0.21, 1.00]" in ok
    sim = next(line for line in out if line.startswith("sim_time_s"))
    assert "15 ± 7.1" in sim  # mean ± sample std of 10 and 20
    md = (tmp_path / "results.md").read_text()
    assert "| success [95% Wilson] | 1/2 = 0.50 [0.09, 0.91] |" in md
    assert (tmp_path / "comparison.png").stat().st_size > 1000


def test_wilson_interval_known_values():
    from ace_bt.report import wilson_interval

    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson_interval(19, 20) == pytest.approx((0.7639, 0.9911), abs=1e-4)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_a_report_groups_by_world_when_there_are_several(tmp_path):
    from ace_bt.report import write_report

    path = tmp_path / "results.csv"
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=sweep.COLUMNS)
        w.writeheader()
        for world in ("w1", "w2"):
            w.writerow({"variant": "a", "world": world, "seed": 1, "success": True,
                        "min_clearance_m": 0.2, "interactions": 3})  # fmt: skip
    report = write_report(path)
    assert [g.label for g in report.groups] == ["a / w1", "a / w2"]
    assert "min_clearance_m (m)" in report.text and "interactions" in report.text


def test_an_episode_over_its_wall_clock_limit_is_a_timeout_row(tmp_path):
    jobs = sweep.plan_jobs(experiment(tmp_path), tmp_path / "out")
    row = sweep.run_job_isolated(jobs[0], timeout_s=0.3)  # the child cannot even start
    assert row["reason"] == "timeout" and row["success"] is False
    assert (row["variant"], row["world"], row["seed"]) == ("pp", "tiny", 1)


def test_a_worker_that_dies_is_a_row(tmp_path, monkeypatch):
    dies = tmp_path / "dies.sh"
    dies.write_text("#!/bin/sh\nkill -9 $$\n")
    dies.chmod(0o755)
    monkeypatch.setattr(sweep.sys, "executable", str(dies))
    jobs = sweep.plan_jobs(experiment(tmp_path), tmp_path / "out")
    row = sweep.run_job_isolated(jobs[0], timeout_s=30)
    assert row["reason"].startswith("error: worker died (exit -9)")


def test_resume_with_retry_runs_only_errors_and_timeouts_again(tmp_path, monkeypatch):
    reasons = iter(["timeout", "error: boom", "goal_reached", "time_limit"])
    calls = []

    def fake_run(job, timeout_s):
        calls.append(job.key)
        return {"variant": job.variant, "world": job.world, "seed": job.seed,
                "success": False, "reason": next(reasons, "goal_reached")}  # fmt: skip

    monkeypatch.setattr(sweep, "run_job_isolated", fake_run)
    exp, out = experiment(tmp_path), tmp_path / "out"
    sweep.run_sweep(exp, out=out, workers=1)
    first = {(r["variant"], r["seed"]): r["reason"] for r in rows(out / "results.csv")}
    redo = {k for k, v in first.items() if v in ("timeout", "error: boom")}
    calls.clear()
    again = sweep.run_sweep(exp, out=out, workers=1, resume=True, retry=["errors", "timeout"])
    assert {(k[0], k[2]) for k in calls} == redo and again.skipped == 2
    final = rows(out / "results.csv")
    assert len(final) == 4 and all(r["reason"] == "goal_reached" or (r["variant"], r["seed"])
                                   not in redo for r in final)  # fmt: skip


BAD_OPTIONS = [
    ["--workers", "0"],
    ["--episode-timeout", "0"],
    ["--time-limit", "0"],
    ["--resume", "--retry", "everything"],
]


@pytest.mark.parametrize("argv", BAD_OPTIONS)
def test_bad_sweep_options_are_bad_input(tmp_path, capsys, argv):
    code = cli.main(["sweep", str(experiment(tmp_path)), "--out", str(tmp_path / "o"), *argv])
    assert code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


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
    dask_rows = sweep.run_sweep(exp, out=out, workers=1, dask="local").rows
    assert sorted(r["variant"] for r in dask_rows) == ["dwa", "pp"]
    assert all(r["reason"] == "time_limit" for r in dask_rows)
    # the same jobs on local workers give the same rows, wall-time fields aside
    local_rows = sweep.run_sweep(exp, out=tmp_path / "local", workers=2).rows

    def comparable(rs):
        drop = {*sweep.WALL_TIME_COLUMNS, "out_dir"}  # wall_time_s and stage_ms.*
        return sorted(tuple(sorted((k, str(v)) for k, v in r.items() if k not in drop)) for r in rs)

    assert comparable(dask_rows) == comparable(local_rows)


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
