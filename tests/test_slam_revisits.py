"""rbpf_grid's revisits (issue 14 item 2): the old part of a particle's map, matched over a
window scaled by the drift, and the filter on three loops of a generated block.

The small worlds are ``ace_bt.testing.slam_world``'s exact ray caster; the loops are a generated
city of plain facades (``slam_world.loop_city``) driven on the TRUE pose in the simulator.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from ace_bt_plugins.slam.mapping import MapModel, integrate, place, scan_samples
from ace_bt_plugins.slam.rbpf_grid import RbpfGrid, RbpfGridParams
from ace_bt_plugins.slam.revisit import Drift, RevisitParams, Trail, match_old
from ace_bt_plugins.slam.scanmatch import MatchParams
from ace_bt_plugins.slam.tiles import TileStore

from ace_bt.geometry import Pose2D
from ace_bt.stages import StageContext
from ace_bt.testing import slam_world as syn


def test_stamps_keep_the_first_observation_and_are_copied_on_write():
    store = TileStore(2, stamped=True)
    world = syn.World(syn.box(5.0, 0.0, 1.0, 6.0), rng=np.random.default_rng(0))
    model = MapModel()
    samples = scan_samples(world.scan(Pose2D(0.0, 0.0, 0.0), 0.0), model)
    poses = np.zeros((2, 3))
    integrate(store, place(store, samples, poses, 0.1), samples, model, 3.0)
    store.resample(np.array([0, 0]))  # both grids share grid 0's tiles
    integrate(store, place(store, samples, poses[:1], 0.1), samples, model, 7.0)
    flat = place(store, samples, poses, 0.1)
    cells = flat[:, samples.size - samples.n_occ :]
    st = store.stamps.reshape(-1)[cells]
    # the first stamp stays (7 > 3), in both copies
    assert np.all(st == 3.0)
    # a grid that sees a cell for the first time stamps it then, the other keeps inf
    samples2 = scan_samples(world.scan(Pose2D(0.0, 0.0, math.pi), 0.0), model)
    one = place(store, samples2, np.tile([0.0, 0.0, math.pi], (2, 1)), 0.1)
    integrate(store, one[:1], samples2, model, 9.0)  # grid 0 only
    new = store.stamps.reshape(-1)[one[:, samples2.size - 1]]
    assert new[0] == 9.0 and np.isinf(new[1])
    with pytest.raises(ValueError, match="stamps"):
        TileStore(1).gather(np.zeros((1, 1), np.int64), np.zeros((1, 1), np.int64), stamps=True)


def test_the_drift_window_grows_along_the_motion_and_a_fit_shrinks_it():
    d = Drift(RevisitParams())
    for _ in range(300):  # 90 m east
        d.grow(0.0, 0.3, 0.0)
    axes, half, th = d.window()
    along = half[int(np.argmax(np.abs(axes[0])))]
    across = half[int(np.argmax(np.abs(axes[1])))]
    assert along > 2.5 * across, (along, across)
    assert th < 0.12
    # an old-map fit that fixes only y (a wall along x) shrinks y, not x
    from ace_bt_plugins.slam.revisit import OldMatch

    fit = OldMatch(np.array([0.0, 0.05, 0.0]), np.diag([0.0, 1e4, 1e3]), 1.0, None, None)
    x = d.fuse(np.zeros(3), fit)
    assert x is not None and abs(x[0]) < 1e-9 and 0.04 < x[1] <= 0.05
    assert d.cov[1, 1] < 1e-3 and d.cov[0, 0] > 0.05
    # an innovation far outside the window is aliasing: refused
    far = OldMatch(np.array([0.0, 3.0, 0.0]), np.diag([0.0, 1e4, 1e3]), 1.0, None, None)
    assert d.fuse(np.zeros(3), far) is None


def _stamped_map(world, xs, stamp: float, store=None):
    model = MapModel()
    store = store or TileStore(1, stamped=True)
    for x in xs:
        samples = scan_samples(world.scan(Pose2D(x, 0.0, 0.0), 0.0), model)
        flat = place(store, samples, np.array([[x, 0.0, 0.0]]), model.resolution)
        integrate(store, flat, samples, model, stamp)
    return store


def _old_fit(world, store, truth, predicted, before=1.0, sd_along=0.4):
    d = Drift(RevisitParams())
    d.cov = np.diag([sd_along**2, 0.01**2, 1e-6])
    scan = scan_samples(world.scan(Pose2D(*truth), 0.0), MapModel())
    return match_old(
        store, 0, 0.1, scan.hits, np.asarray(predicted, float), before, d, RevisitParams(),
        MatchParams(),
    )  # fmt: skip


def test_the_end_of_an_old_plain_facade_does_not_pull_the_scan_along_it():
    """The old part maps a plain corridor from x = 0 on (scans looking east); the robot now
    stands 1.5 m behind where that map begins, so the returns beside it fall in cells the old
    part never observed. A fit must not slide the scan forward onto the old walls (measured
    before unobserved cells counted as on a wall: +1.4 m, fused every update)."""
    walls = np.concatenate(
        [syn.polygon([(-40, 2.0), (60, 2.0), (60, 2.1), (-40, 2.1)]),
         syn.polygon([(-40, -3.0), (60, -3.0), (60, -3.1), (-40, -3.1)])]
    )  # fmt: skip
    world = syn.World(walls, rng=np.random.default_rng(0), p_max_range=0.0)
    store = _stamped_map(world, np.arange(0.0, 6.0, 0.3), stamp=0.0)
    fit = _old_fit(world, store, (-1.5, 0.0, 0.0), (-1.5, 0.0, 0.0))
    assert fit is not None
    assert fit.info[0, 0] < 0.1 * fit.info[1, 1], fit.info  # little along the corridor
    d = Drift(RevisitParams())
    d.cov = np.diag([0.4**2, 0.01**2, 1e-6])
    fused = d.fuse(np.array([-1.5, 0.0, 0.0]), fit)
    assert fused is not None and abs(fused[0] + 1.5) < 0.05, fused


def _closed_corridor() -> syn.World:
    """A 5 m wide corridor along x whose end at x = 20 is closed by a cross wall."""
    walls = np.concatenate(
        [syn.polygon([(-40, 2.0), (20, 2.0), (20, 2.1), (-40, 2.1)]),
         syn.polygon([(-40, -3.0), (20, -3.0), (20, -3.1), (-40, -3.1)]),
         syn.polygon([(20, -3.1), (20.1, -3.1), (20.1, 2.1), (20, 2.1)])]
    )  # fmt: skip
    return syn.World(walls, rng=np.random.default_rng(0), p_max_range=0.0)


def test_an_old_corner_corrects_the_along_track_drift():
    """A corridor that ends in a cross wall, mapped on the first pass: back there with the
    pose 0.5 m off along the corridor, the old-map fit finds the truth."""
    world = _closed_corridor()
    store = _stamped_map(world, np.arange(0.0, 8.0, 0.3), stamp=0.0)
    # newer cells (stamp 100) mapped 0.5 m off do not count: only the old part is matched
    _stamped_map(world, np.arange(0.5, 6.5, 0.3), stamp=100.0, store=store)
    fit = _old_fit(world, store, (5.0, 0.0, 0.0), (5.5, 0.0, 0.0))
    assert fit is not None
    assert abs(fit.pose[0] - 5.0) < 0.1 and abs(fit.pose[1]) < 0.05, fit.pose
    assert fit.info[0, 0] > 1.0, fit.info


def test_particles_whose_old_map_disagrees_with_the_revisited_part_die_out():
    """Twenty particles at the same pose on a revisit of a corridor's closed end: six built
    their first-pass map right, fourteen 0.4 m off along the corridor (their lineage drifted).
    The old-map log-likelihood gives the fourteen a weight that the resampling (at N_eff <
    N/2) drops; the few copies it keeps end with no weight."""
    from ace_bt_plugins.slam.rbpf_grid import low_variance_resample
    from ace_bt_plugins.slam.revisit import old_log_likelihood

    world = _closed_corridor()
    model = MapModel()
    store = TileStore(20, stamped=True)
    GOOD = 6  # particles with the right first-pass map
    for x in np.arange(0.0, 10.0, 0.3):
        samples = scan_samples(world.scan(Pose2D(x, 0.0, 0.0), 0.0), model)
        # the disagreeing lineage put every scan 0.4 m further along
        poses = np.array([[x, 0.0, 0.0]] * GOOD + [[x + 0.4, 0.0, 0.0]] * (20 - GOOD))
        integrate(store, place(store, samples, poses, 0.1), samples, model, 0.0)
    rng = np.random.default_rng(3)
    logw = np.zeros(20)
    alive = np.arange(20)
    resampled = 0
    p = RevisitParams()
    for k in range(10):  # ten revisit updates, the robot back at x = 6 ... 8.7
        scan = scan_samples(world.scan(Pose2D(6.0 + 0.3 * k, 0.0, 0.0), 0.0), model)
        here = np.tile([6.0 + 0.3 * k, 0.0, 0.0], (20, 1))
        ll = old_log_likelihood(store, 0.1, scan.hits, here, 1.0, p, MatchParams())
        if (alive >= GOOD).any():
            assert ll[alive < GOOD].mean() > ll[alive >= GOOD].mean() + 0.5, ll
        logw = logw + ll
        w = np.exp(logw - logw.max())
        w /= w.sum()
        if 1.0 / np.sum(w * w) < 10:
            idx = low_variance_resample(w, rng)
            resampled += 1
            alive, logw = alive[idx], np.zeros(20)
            store.resample(idx)
    w = np.exp(logw - logw.max())
    w /= w.sum()
    assert resampled >= 1 and np.count_nonzero(alive >= GOOD) <= 3, alive
    assert w[alive >= GOOD].sum() < 0.01, (alive, w)


def test_the_trail_names_the_earliest_pass_from_long_ago():
    t = Trail()
    for k in range(400):  # two 60 m laps of a 30 m line, back and forth
        x = 0.3 * (k % 200) if k % 200 < 100 else 0.3 * (200 - k % 200)
        t.add(x, 0.0, 0.3 * k)
    p = RevisitParams()
    assert t.revisits(3.0, 0.0, 0.3 * 399, p) == pytest.approx(3.0, abs=0.31 + p.radius)
    assert t.revisits(3.0, 10.0, 0.3 * 399, p) is None  # nowhere near
    assert t.revisits(3.0, 0.0, 40.0, p) is None  # nothing old enough yet


@functools.cache
def _drive(seed: int):
    return syn.drive_loops(seed)


@functools.cache
def _loops(seed: int, params: RbpfGridParams) -> dict:
    """rbpf_grid over three loops of generated city ``seed``: the loop ends, and at every
    resampling on a revisit the kept and dropped particles' mean old-map log-likelihood."""
    frames, truth, _ = _drive(seed)
    f = RbpfGrid(params, StageContext(rng=np.random.default_rng(seed)))
    errors, kept, dead = [], [], []
    for fr, t in zip(frames, truth, strict=True):
        out = f.update(fr.odometry, fr.scan)
        errors.append(out.pose.distance_to(t))
        d = f.diagnostics
        if out.updated and d.last_ancestors is not None and d.last_old_loglik is not None:
            gone = np.setdiff1d(np.arange(params.particles), d.last_ancestors)
            if gone.size:
                kept.append(float(d.last_old_loglik[d.last_ancestors].mean()))
                dead.append(float(d.last_old_loglik[gone].mean()))
    return {"ends": syn.loop_end_errors(errors, truth, 3), "kept": kept, "dead": dead,
            "summary": d.summary()}  # fmt: skip


@pytest.mark.slow
def test_three_loops_of_a_generated_plain_block_end_where_they_started():
    """Generated city 0 (2 x 2 blocks, plain facades, a 153 m loop) driven three times round
    its block with revisits on: every loop ends within 0.2 m and the third within the first +
    0.05 m (measured 0.136 / 0.110 / 0.097 m; without revisits 0.136 / 0.106 / 0.105), and the
    old-map fits run on the revisits (every 2nd update there: 452 of 1426 updates). A dev city
    where the bounds hold: on 4 of the 5 held-out cities they do not (bench/bench_slam_loops.py).
    About 40-60 s of CPU (drive and replay)."""
    run = _loops(0, RbpfGridParams(revisits=True))
    ends = run["ends"]
    assert max(ends) < 0.2, ends
    assert ends[2] <= ends[0] + 0.05, ends
    assert run["summary"]["revisit_fixes"] > 0.15 * run["summary"]["updates"]
