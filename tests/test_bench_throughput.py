"""bench/bench_throughput.py's arithmetic (issue 16, item 5): episodes per hour, the 2-vs-1
worker ratio, time outside the episodes and Dask's overhead, from rows — no episodes run."""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench():
    """bench/bench_throughput.py as a module (bench/ is not a package)."""
    spec = importlib.util.spec_from_file_location(
        "bench_throughput", ROOT / "bench/bench_throughput.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_throughput"] = module  # dataclasses look their module up there
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop("bench_throughput", None)


def rows(*walls):
    return [
        {"variant": "base", "world": "w", "seed": i, "reason": "time_limit", "wall_time_s": w}
        for i, w in enumerate(walls, 1)
    ]


def test_episodes_per_hour_and_time_outside_the_episodes(bench):
    # 4 episodes of 9 s each on 2 workers in a 20 s sweep: 720 per hour; the workers had
    # 40 worker-seconds, 36 of them in episodes: 1 s per episode outside
    t = bench.Timing.from_rows("pool", 2, 20.0, rows("9.0", "9.0", "9.0", "9.0"))
    assert t.episodes == 4 and t.own_s == pytest.approx(36.0) and t.failed == 0
    assert t.per_hour == pytest.approx(720.0)
    assert t.outside_s == pytest.approx(1.0)


def test_a_row_without_its_own_wall_time_leaves_the_sum_out_and_counts_as_failed(bench):
    got = rows("9.0", "9.0")
    got[1].update(reason="error: worker died (exit 1): boom", wall_time_s="")
    t = bench.Timing.from_rows("pool", 1, 20.0, got)
    assert t.own_s is None and t.outside_s is None and t.failed == 1
    assert t.per_hour == pytest.approx(360.0)  # the row still counts as an episode run


def test_two_workers_vs_one(bench):
    one = bench.Timing.from_rows("pool", 1, 100.0, rows(*["12"] * 8))
    two = bench.Timing.from_rows("pool", 2, 52.0, rows(*["12"] * 8))
    assert bench.speedup(one, two) == pytest.approx(100.0 / 52.0)


def test_dask_overhead_raw_and_with_the_episodes_own_wall_taken_out(bench):
    # Dask's sweep is 4 s longer over 8 episodes (+0.5 s each), but its episodes ran 2 s
    # longer in all (spread over 2 workers: 1 s of the wall): +0.375 s each is Dask's
    pool = bench.Timing.from_rows("pool", 2, 50.0, rows(*["10"] * 8))
    dask = bench.Timing.from_rows("dask", 2, 54.0, rows(*["10.25"] * 8))
    raw, net = bench.dask_overhead(dask, pool)
    assert raw == pytest.approx(0.5)
    assert net == pytest.approx(0.375)
    with pytest.raises(ValueError, match="like with like"):
        bench.dask_overhead(dask, bench.Timing.from_rows("pool", 1, 90.0, rows(*["10"] * 8)))


def test_the_environment_a_dask_nanny_writes_is_put_back(bench, monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setenv("ACE_BT_KEEP", "1")
    with bench.own_environ():
        os.environ["OMP_NUM_THREADS"] = "1"  # what a LocalCluster's nanny does to its process
        del os.environ["ACE_BT_KEEP"]
    assert "OMP_NUM_THREADS" not in os.environ and os.environ["ACE_BT_KEEP"] == "1"


def test_sweeps_that_end_alike_and_one_that_does_not(bench):
    pool = bench.Timing.from_rows("pool", 1, 10.0, rows("4", "4"))
    dask = bench.Timing.from_rows("dask", 1, 11.0, list(reversed(rows("4.5", "3.9"))))
    lines = bench.outcome_lines([pool, dask], 5.0)
    assert lines == [
        "episodes ended: 2 time_limit",
        "every sweep gave the same outcomes (reason, sim_time_s) for every seed",
    ]
    stuck = rows("4", "4")
    stuck[1]["reason"] = "stuck"
    lines = bench.outcome_lines([pool, bench.Timing.from_rows("pool", 2, 6.0, stuck)], 5.0)
    assert lines[0] == "episodes ended: 2 time_limit"
    assert lines[1] == "WARNING: pool-2 ended differently from pool-1"
    lines = bench.outcome_lines([bench.Timing.from_rows("pool", 2, 6.0, stuck)], 5.0)
    assert lines[0] == "episodes ended: 1 stuck, 1 time_limit"
    assert "not every episode ran to the 5 s limit" in lines[1]
