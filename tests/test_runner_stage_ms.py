"""summary.json's stage_ms (SPEC: wall ms per simulated second per stage) and trav_accuracy
(LMS400 points classified as the simulator's truth says), and the experiment's ``shaking``
reaching the episode (issue 16)."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest

from ace_bt import sweep
from ace_bt.paths import data_dir
from ace_bt.runner.metrics import STAGE_MS_KEYS, StageClock
from ace_bt.runner.summary import SUMMARY_FIELDS, flat_columns, flatten
from ace_bt.runner.trav_truth import TravAccuracy


def test_stage_clock_fills_other_so_the_keys_sum_to_the_wall_time() -> None:
    clock = StageClock()
    for _ in range(4):
        clock.add("slam", 0.010)
    clock.add("planner", 0.100)
    clock.add("planner", 0.300)
    ms = clock.ms_per_sim_s(wall_s=1.0, sim_s=2.0)
    assert list(ms) == list(STAGE_MS_KEYS)
    assert ms["slam"] == pytest.approx(20.0)  # 40 ms over 2 simulated seconds
    assert ms["planner"] == pytest.approx(200.0)
    assert ms["fusion"] == 0.0
    assert ms["other"] == pytest.approx(280.0)  # 1000 ms wall - 440 timed, per 2 s
    assert sum(ms.values()) == pytest.approx(500.0)
    calls = clock.per_call_ms()
    assert set(calls) == {"slam", "planner"}
    assert calls["planner"]["calls"] == 2
    assert calls["planner"]["mean_ms"] == pytest.approx(200.0)
    assert 280.0 <= calls["planner"]["p95_ms"] <= 300.0
    assert clock.ms_per_sim_s(1.0, 0.0) is None
    # timed calls that exceed the wall time (clock jitter) never make "other" negative
    assert clock.ms_per_sim_s(0.1, 1.0)["other"] == 0.0


def test_trav_accuracy_scores_level_ramp_and_curb_points_only() -> None:
    acc = TravAccuracy()
    labels = np.array(["level", "level", "face", "face", "ramp", "obstacle", "none"], dtype=object)
    trav = np.array([True, False, False, True, True, False, False])
    acc.add(labels, trav)
    assert acc.total == {"level": 2, "curb": 2, "ramp": 1}
    assert acc.fractions() == {"level": 0.5, "curb": 0.5, "ramp": 1.0}
    assert TravAccuracy().fractions() == {"level": None, "curb": None, "ramp": None}


def test_keyed_fields_flatten_to_one_column_per_key() -> None:
    cols = flat_columns()
    assert "stage_ms" not in cols and "trav_accuracy" not in cols
    assert {f"stage_ms.{k}" for k in STAGE_MS_KEYS} <= set(cols)
    assert {"trav_accuracy.level", "trav_accuracy.curb", "trav_accuracy.ramp"} <= set(cols)
    assert cols == sweep.METRIC_COLUMNS
    flat = flatten({"success": True, "trav_accuracy": {"curb": 0.5}, "stage_ms": None})
    assert flat["trav_accuracy.curb"] == 0.5 and flat["trav_accuracy.level"] is None
    assert flat["stage_ms.slam"] is None and flat["success"] is True
    assert set(flat) == set(cols) and len(SUMMARY_FIELDS) < len(cols)


@pytest.mark.slow
def test_a_shaken_course_reports_stage_ms_and_trav_accuracy(tmp_path) -> None:
    """tiny's course for 12 s on the real simulator: the variant's shaking reaches the
    episode, every stage_ms key is there and sums to the wall time, and ace_neighbours is
    scored on the level ground and the ramp it sees."""
    exp = tmp_path / "e.yaml"
    exp.write_text(
        textwrap.dedent(
            f"""\
            experiment: stage-ms
            world: {data_dir("worlds") / "tiny.yaml"}
            seeds: [1]
            course: true
            time_limit_s: 12
            stages: {{slam: ground_truth, traversability: ace_neighbours, fusion: ace_max,
                      tracking: null, roadmap: null, exploration: null, planner: grid_astar,
                      local: pure_pursuit}}
            variants:
              - {{name: shaken, shaking: true}}
            """
        )
    )
    (job,) = sweep.plan_jobs(exp, tmp_path / "out")
    row = sweep.run_job(job)
    assert row["reason"] == "time_limit", row["reason"]
    summary = json.loads(
        (tmp_path / "out" / "shaken" / "tiny" / "seed1" / "summary.json").read_text()
    )
    assert summary["shaking"] is True
    ms = summary["stage_ms"]
    assert set(ms) == set(STAGE_MS_KEYS)
    assert ms["slam"] > 0 and ms["traversability"] > 0 and ms["simulator"] > 0
    assert ms["roadmap"] == 0.0  # skipped
    per_sim_s = 1000 * summary["wall_time_s"] / summary["sim_time_s"]
    assert sum(ms.values()) == pytest.approx(per_sim_s, rel=0.05)
    assert summary["stage_call_ms"]["simulator"]["calls"] == summary["steps"]
    assert summary["trav_points"]["level"] > 10_000
    assert 0.9 <= summary["trav_accuracy"]["level"] <= 1.0
    assert row["trav_accuracy.level"] == summary["trav_accuracy"]["level"]


def test_ace_bt_run_shakes_the_lms400_when_the_variant_says_so(tmp_path, capsys) -> None:
    from ace_bt import cli

    exp = tmp_path / "e.yaml"
    exp.write_text(
        textwrap.dedent(
            f"""\
            experiment: shake-run
            world: {data_dir("worlds") / "tiny.yaml"}
            course: true
            stages: {{slam: ground_truth, traversability: ground_truth, fusion: ace_max,
                      tracking: null, roadmap: null, exploration: null, planner: grid_astar,
                      local: pure_pursuit}}
            variants:
              - {{name: still}}
              - {{name: shaken, shaking: true}}
            """
        )
    )
    out = tmp_path / "out"
    args = ["run", "--experiment", str(exp), "--variant", "shaken", "--time-limit", "1"]
    assert cli.main([*args, "--out", str(out)]) == 1  # the time limit
    assert any(
        " on tiny, " in x and "LMS400 shaking" in x for x in capsys.readouterr().out.split("\n")
    )
    assert json.loads((out / "summary.json").read_text())["shaking"] is True
