"""SLAM plugins on the default world (ace_bt.sim), driven along its course on the TRUE pose by
a waypoint follower in this harness (never inside a plugin), then replayed into each plugin.

The full recorded course (353 m) is measured by bench/bench_slam.py; here the first part of it
keeps the test near a minute.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ace_bt_plugins.slam import synthetic as syn
from ace_bt_plugins.slam.ground_truth import GroundTruthSlam
from ace_bt_plugins.slam.odometry_only import MappingParams, OdometryOnly
from ace_bt_plugins.slam.rbpf_grid import RbpfGrid, RbpfGridParams

from ace_bt.paths import data_dir
from ace_bt.stages import StageContext

STEPS = 2400  # 120 s at 20 Hz: about 90 m of the course, two corners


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
    assert ate["rbpf_grid"] < 0.15 and ate["odometry_only"] > 1.0
    # g^b sees no curbs and no car bodies above its plane: agreement is below the fused grid's
    # (measured 0.957; dropouts no longer cut free space through walls, before: 0.93)
    assert agree["rbpf_grid"][0] > 0.945 and agree["ground_truth"][0] > 0.945
    assert agree["rbpf_grid"][0] > agree["odometry_only"][0]
