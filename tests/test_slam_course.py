"""SLAM plugins on the default world (ace_bt.sim), driven along its course on the TRUE pose by
a waypoint follower in this harness (never inside a plugin), then replayed into each plugin.

The whole course (353 m, driven here at 0.8 m/s by the harness) takes about half a minute to
drive and replay. The issue's figure is measured on the stream the runner records (the
default course driven once by experiments/baseline.yaml, as bench/bench_slam.py records it):
the last test records it and replays it into rbpf_grid and odometry_only.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from ace_bt_plugins.slam.ground_truth import GroundTruthSlam
from ace_bt_plugins.slam.odometry_only import MappingParams, OdometryOnly
from ace_bt_plugins.slam.rbpf_grid import RbpfGrid, RbpfGridParams

from ace_bt.paths import BASELINE_EXPERIMENT, data_dir
from ace_bt.stages import StageContext
from ace_bt.testing import slam_world as syn

STEPS = 20_000  # more than the whole course takes (it ends the drive)


@pytest.fixture(scope="module")
def drive():
    from ace_bt.sim import load_world

    spec = load_world(data_dir("worlds") / "munich_mini.yaml")
    frames, truth, sim = syn.drive_simulator(spec, seed=1, max_steps=STEPS)
    return frames, truth, sim.truth_raster(0.1)


def _replay(plugin, frames, oracle=None):
    out = []
    for k, fr in enumerate(frames):
        if oracle is not None:
            oracle.k = k
        out.append(plugin.update(fr.odometry, fr.scan))
    return out


@pytest.mark.slow
def test_rbpf_on_the_default_course_beats_odometry_and_maps_what_the_lms200_sees(drive):
    frames, truth, truth_grid = drive
    ctx = StageContext(rng=np.random.default_rng(1))
    rbpf = _replay(RbpfGrid(RbpfGridParams(), ctx), frames)
    odo = _replay(OdometryOnly(MappingParams(), ctx), frames)
    oracle = syn.ReplayOracle(truth)
    gt = _replay(GroundTruthSlam(MappingParams(), StageContext(ctx.rng, oracle=oracle)), frames,
                 oracle)  # fmt: skip
    ate = {n: syn.ate([e.pose for e in o], truth) for n, o in
           (("rbpf_grid", rbpf), ("odometry_only", odo), ("ground_truth", gt))}  # fmt: skip
    agree = {n: syn.map_scores(o[-1].grid, truth_grid) for n, o in
             (("rbpf_grid", rbpf), ("odometry_only", odo), ("ground_truth", gt))}  # fmt: skip
    for n in ate:
        print(f"{n:<14} ATE {ate[n]:.3f} m  agreement {agree[n][0]:.3f}  IoU {agree[n][1]:.3f}")
    assert all(math.isfinite(v) for e in rbpf for v in e.pose)
    assert ate["ground_truth"] == 0.0
    # the harness drives at 0.8 m/s, faster than the runner: 0.177 m here (the defaults before
    # 2026-12-14: 0.168-0.208 m over filter seeds 0-3); issue 4's 0.15 m is measured on the
    # runner's recording (the next test). The rest is odometry along plain facades (see
    # rbpf_grid's docstring).
    assert ate["rbpf_grid"] < 0.25 and ate["odometry_only"] > 1.0
    # g^b sees no curbs and no car bodies above its plane: agreement is below the fused grid's
    # (measured 0.957; dropouts no longer cut free space through walls, before: 0.93)
    assert agree["rbpf_grid"][0] > 0.945 and agree["ground_truth"][0] > 0.945
    assert agree["rbpf_grid"][0] > agree["odometry_only"][0]


@pytest.mark.slow
def test_rbpf_on_the_recorded_default_course(tmp_path):
    """The stream bench/bench_slam.py measures, filter seed the recording's. Issue 4 asks for
    ATE at most 0.15 m: the defaults give 0.113 m (filter seeds 0-9: 0.113-0.141; the
    defaults before 2026-12-14, experiments/slam.yaml's rbpf-grid-coarse, 0.324 m and
    0.156-0.334). odometry_only over 1 m, map agreement at least 95%. About a minute:
    recording drives the course."""
    from ace_bt.runner.record import load_recording
    from ace_bt.sim import Simulator, load_world

    path = tmp_path / "course.pkl.gz"
    ace_bt = Path(sys.executable).with_name("ace-bt")
    subprocess.run(
        [str(ace_bt), "run", "--experiment", str(data_dir("experiments") / BASELINE_EXPERIMENT),
         "--record", str(path), "--out", str(tmp_path / "run")],
        check=True, capture_output=True,
    )  # fmt: skip
    rec = load_recording(path)
    sim = Simulator(load_world(data_dir("worlds") / "munich_mini.yaml"), rec.seed)
    truth_grid = sim.truth_raster(0.1)

    def ctx() -> StageContext:
        return StageContext(rng=np.random.default_rng(rec.seed))

    runs = {
        "rbpf_grid": _replay(RbpfGrid(RbpfGridParams(), ctx()), rec.frames),
        "odometry_only": _replay(OdometryOnly(MappingParams(), ctx()), rec.frames),
    }
    ate = {n: syn.ate([e.pose for e in o], rec.truth) for n, o in runs.items()}
    agree = {n: syn.map_scores(o[-1].grid, truth_grid)[0] for n, o in runs.items()}
    print(ate, agree)
    assert ate["rbpf_grid"] <= 0.15, ate
    assert ate["odometry_only"] > 1.0, ate
    assert agree["rbpf_grid"] >= 0.95, agree
