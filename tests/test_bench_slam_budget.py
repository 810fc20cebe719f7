"""bench/bench_slam_budget.py (issue 14): its replay is bench_slam's, and its parts add up.

One recorded course on the tiny world (about 10 s to record and replay).
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import pytest
from ace_bt_plugins.slam.rbpf_grid import RbpfGridParams

ROOT = Path(__file__).resolve().parents[1]


def _module(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "bench" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    out = tmp_path_factory.mktemp("budget")
    path = out / "tiny.pkl.gz"
    ace_bt = Path(sys.executable).with_name("ace-bt")
    subprocess.run(
        [str(ace_bt), "run", "--course", "--world", str(ROOT / "worlds" / "tiny.yaml"),
         "--time-limit", "30", "--record", str(path), "--out", str(out / "run")],
        check=True, capture_output=True,
    )  # fmt: skip
    return path


@pytest.fixture(scope="module")
def benches():
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        yield _module("bench_slam_budget"), _module("bench_slam")
    finally:
        sys.path.remove(str(ROOT / "bench"))
        for name in ("bench_slam_budget", "bench_slam"):
            sys.modules.pop(name, None)


def test_the_budget_replays_what_bench_slam_replays(recording, benches):
    budget_mod, bench_slam = benches
    params = RbpfGridParams()
    got = budget_mod.budget(recording, params)
    assert got.ate == pytest.approx(bench_slam.replay_ate(recording, params), abs=1e-9)
    assert got.ate > 0.0


def test_the_matches_are_counted_by_method(recording, benches):
    budget_mod, _ = benches
    got = budget_mod.budget(recording, RbpfGridParams())
    assert got.updates > 10 and got.along > 0.0 and got.across > 0.0
    assert "local" not in got.methods  # only the others are counted
    assert got.methods["none"] == 1  # the first update: no map yet to match against
    assert sum(got.methods.values()) < got.updates / 2  # on the tiny course most are local
    blind = budget_mod.budget(recording, RbpfGridParams(scan_matching=False))
    assert blind.methods == {"none": blind.updates} and blind.jump_method == "none"
    assert math.isfinite(blind.jump_t) and blind.jump > 0.0  # odometry alone drifts
