"""Benchmark of the SLAM plugins (issue 4): prints figures, asserts nothing.

1. One rbpf_grid update, part by part (scan matching, sampling, weighting, map integration
   with free-space ray tracing — tracing the scan once plus placing it at every particle with
   copy on write plus writing — and resampling), for 30 and 100 particles with the refined
   proposal (the default) and 30, 100 and 200 with the improved one (its "sampling" is every
   particle's fit on its own map and the draw), 181 beams, on the synthetic city block; beams
   x particles per second.
2. Peak memory (tracemalloc) of 100 particles exploring a synthetic 200 m x 150 m grid city,
   beside what unshared float32 grids of the explored extent would take.
3. The ATE table (RMS position error), map agreement and occupied IoU over observed cells of
   rbpf_grid (and with the paper's proposal: no particle refinement; and with the improved
   proposal) / odometry_only / ground_truth, replayed from one recorded stream of the default
   world's course, recorded afresh with
   ``ace-bt run --experiment experiments/baseline.yaml --record FILE`` (about a minute);
   ``--recording FILE`` keeps it in FILE and reuses it when it exists. A stream recorded by
   older code is another stream: the planner and local stage decide the path (the defaults
   before 2026-12-14 gave 0.154 m on a recording of 12:23 on 2026-12-13, 0.324 m on one made
   at 165bca6). Beside the ATE, each rbpf_grid's particle diagnostics
   (rbpf_grid.FilterDiagnostics): the particles' spread (RMS distance from their mean, and
   the heading's standard deviation; median and max over the updates), N_eff (median and
   least) and the number of resamplings. Then rbpf_grid's ATE over filter seeds 0-9 on that
   stream, the defaults beside rbpf-grid-coarse (the defaults before 2026-12-14) and the
   improved proposal, with the same diagnostics: one seed is one draw.
4. ace_max fusion of g^b alone, per step, over the first 3000 steps of that stream: with the
   grid's own change log (``revision``/``changes_since``, what the SLAM plugins publish) and
   with the same raster handed over as a plain OccupancyGrid (fusion diffs it whole).

One stream is one path: bench/bench_slam_streams.py replays settings into the 36 closed-loop
streams of the course check.

Usage: ``.venv/bin/python bench/bench_slam.py [--recording F] [--skip-memory] [--quick]``.
"""

from __future__ import annotations

import argparse
import itertools
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
from ace_bt_plugins.slam.ground_truth import GroundTruthSlam
from ace_bt_plugins.slam.odometry_only import MappingParams, OdometryOnly
from ace_bt_plugins.slam.rbpf_grid import RbpfGrid, RbpfGridParams
from ace_bt_plugins.slam.tiles import TILE

from ace_bt.stages import StageContext
from ace_bt.testing import slam_world as syn

PARTS = ("scan_matching", "sampling", "refining", "weighting", "integration", "resampling")
ROOT = Path(__file__).resolve().parents[1]


def timing(particles: int, frames, proposal: str = "refined") -> dict[str, float]:
    """Median milliseconds per part over the updates of a drive (first 5 skipped; the median
    resists the load of a shared machine better than the mean)."""
    params = RbpfGridParams(particles=particles, proposal=proposal)
    f = RbpfGrid(params, StageContext(rng=np.random.default_rng(1)))
    acc: dict[str, list[float]] = {}
    for fr in frames:
        if f.update(fr.odom, fr.scan).updated and f.timings and f.updates > 5:
            for k, v in f.timings.items():
                acc.setdefault(k, []).append(1000 * v)
    return {k: float(np.median(v)) for k, v in acc.items()}


def print_timing(frames) -> None:
    print("\n== one rbpf_grid update (ms, median over the updates of a 55 m drive; 181 beams)")
    print("   (improved: 'sampling' is the per-particle fit on its own map and the draw)")
    cols = [("refined", 30), ("refined", 100), ("improved", 30), ("improved", 100),
            ("improved", 200)]  # fmt: skip
    rows = {c: timing(c[1], frames, c[0]) for c in cols}
    print(f"{'part':<28}" + "".join(f"{pr[:4]:>7} {p:>3} p" for pr, p in rows))
    for part in (*PARTS, "tracing", "placing"):
        label = part if part in PARTS else f"  (of integration) {part}"
        print(f"{label:<28}" + "".join(f"{rows[c][part]:>12.2f}" for c in rows))
    totals = {c: sum(rows[c][k] for k in PARTS) for c in rows}
    print(f"{'total':<28}" + "".join(f"{totals[c]:>12.2f}" for c in rows))
    budget = {30: 15.0, 100: 40.0, 200: 80.0}
    print(f"{'budget':<28}" + "".join(f"{budget[c[1]]:>12.2f}" for c in rows))
    print(
        f"{'beams x particles / s':<28}"
        + "".join(f"{181 * c[1] / totals[c] * 1e3:>12.3g}" for c in rows)
    )


def diagnostics_line(slam: RbpfGrid) -> str:
    """The particles' spread, N_eff and resamplings of a run (rbpf_grid.FilterDiagnostics)."""
    d = slam.diagnostics.summary()
    if not d:
        return "no updates"
    th, th_max = np.degrees(d["spread_theta_median"]), np.degrees(d["spread_theta_max"])
    return (
        f"spread {1000 * d['spread_xy_median']:.1f} mm (max {1000 * d['spread_xy_max']:.1f}), "
        f"{th:.3f}° (max {th_max:.3f}); N_eff median {d['n_eff_median']:.2f} min "
        f"{d['n_eff_min']:.2f} of {slam.params.particles}; "
        f"{int(d['resamplings'])} resamplings in {int(d['updates'])} updates"
    )


def grid_city(quick: bool):
    """Blocks of 30 m x 30 m buildings on a 40 m pitch, parked cars and poles, covering
    210 m x 170 m (quick: 90 m x 90 m), and a lawnmower course along its streets."""
    rng = np.random.default_rng(4)
    nx, ny = (2, 2) if quick else (5, 4)
    segs = [
        syn.polygon([(0, 0), (40 * nx + 10, 0), (40 * nx + 10, 40 * ny + 10), (0, 40 * ny + 10)])
    ]
    for i in range(nx):
        for j in range(ny):
            segs.append(syn.box(25 + 40 * i, 25 + 40 * j, 30, 30))
            for _ in range(3):
                segs.append(syn.box(12 + 40 * i + rng.uniform(0, 26), 8.5 + 40 * j, 4, 1.8))
                segs.append(syn.circle(12 + 40 * i + rng.uniform(0, 26), 1.5 + 40 * j, 0.15))
    course, east = [], True
    for j in range(ny + 1):
        y = 5 + 40 * j
        xs = (5, 40 * nx + 5) if east else (40 * nx + 5, 5)
        course += [(xs[0], y), (xs[1], y)]
        east = not east
    world = syn.World(np.concatenate(segs), rng=np.random.default_rng(5))
    return world, course[1:], syn.Pose2D(5.0, 5.0, 0.0)


def print_memory(quick: bool) -> None:
    world, course, start = grid_city(quick)
    print(
        f"\n== memory: 100 particles over a {'80 m x 70 m' if quick else '200 m x 150 m'} grid city"
    )
    f = RbpfGrid(RbpfGridParams(particles=100), StageContext(rng=np.random.default_rng(2)))
    tracemalloc.start()
    t0 = time.perf_counter()
    frames = syn.drive(world, course, start, np.random.default_rng(3), scan_every=10)
    est, truth = [], []
    for fr in frames:
        est.append(f.update(fr.odom, fr.scan).pose)
        truth.append(fr.true_pose)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    s = f.store
    _, nr, nc = s.table.shape
    x0, y0, x1, y1 = f.grid.extent
    unshared = 100 * nr * nc * TILE * TILE * 4
    travelled = sum(a.distance_to(b) for a, b in itertools.pairwise(truth))
    wall = time.perf_counter() - t0
    print(
        f"  drive {travelled:.0f} m, {f.updates} updates, {f.resamplings} resamplings, {wall:.0f} s"
    )
    print(f"  grid extent {x1 - x0:.0f} m x {y1 - y0:.0f} m; tiles in use {s.tiles_in_use} "
          f"(pool {s.pool.shape[0]}), {s.nbytes() / 2**20:.0f} MiB held")  # fmt: skip
    print(f"  PEAK traced memory {peak / 2**20:.0f} MiB  (limit 2048 MiB; 100 unshared float32 "
          f"grids of that extent: {unshared / 2**20:.0f} MiB)")  # fmt: skip
    print(f"  ATE on this drive: {syn.ate(est, truth):.3f} m")


def record_run(path: Path, out: Path, *run_args: str, quiet: bool = False) -> None:
    """``ace-bt run RUN_ARGS --record PATH --out OUT`` with this interpreter (output captured
    when ``quiet``). An episode that ends without success (exit status 1: stuck, time limit)
    is a stream like any other; any other status, or no stream written, raises."""
    proc = subprocess.run(
        [sys.executable, "-m", "ace_bt.cli", "run", *run_args, "--record", str(path),
         "--out", str(out)],
        capture_output=quiet, text=True,
    )  # fmt: skip
    if proc.returncode not in (0, 1) or not path.exists():
        raise RuntimeError(
            f"ace-bt run {' '.join(run_args)} exited {proc.returncode}: {proc.stderr or ''}"
        )


def record(path: Path) -> None:
    print(f"recording the default course to {path} (baseline experiment, ground-truth stages)")
    baseline = str(ROOT / "experiments" / "baseline.yaml")
    record_run(path, path.parent / "bench_slam_run", "--experiment", baseline)


def coarse_params() -> RbpfGridParams:
    """experiments/slam.yaml's rbpf-grid-coarse: the defaults before 2026-12-14 (0.5 m updates,
    a softer heading pull, the override on), printed beside the defaults."""
    from ace_bt.experiment import load_experiment

    coarse = load_experiment(ROOT / "experiments" / "slam.yaml").variant("rbpf-grid-coarse")
    return RbpfGridParams(**coarse.params["rbpf_grid"])


def print_ate(path: Path) -> None:
    from ace_bt.runner.record import load_recording
    from ace_bt.sim import Simulator, load_world

    rec = load_recording(path)
    spec = load_world(ROOT / "worlds" / "munich_mini.yaml")
    truth_grid = Simulator(spec, rec.seed).truth_raster(0.1)
    oracle = syn.ReplayOracle(rec.truth)

    def ctx(oracle=None) -> StageContext:  # each plugin its own generator, the same seed
        return StageContext(rng=np.random.default_rng(rec.seed), oracle=oracle)

    plugins = {
        "rbpf_grid": RbpfGrid(RbpfGridParams(), ctx()),
        "  (coarse)": RbpfGrid(coarse_params(), ctx()),
        "  (paper: no refine)": RbpfGrid(RbpfGridParams(particle_refine=0), ctx()),
        "  (improved)": RbpfGrid(RbpfGridParams(proposal="improved"), ctx()),
        "odometry_only": OdometryOnly(MappingParams(), ctx()),
        "ground_truth": GroundTruthSlam(MappingParams(), ctx(oracle)),
    }
    length = sum(a.distance_to(b) for a, b in itertools.pairwise(rec.truth))
    print(f"\n== SLAM on the recorded course ({len(rec)} steps, {length:.0f} m, seed {rec.seed})")
    head = ("plugin", "ATE m", "final m", "agree", "IoU", "observed", "ms/step")
    print(f"{head[0]:<15}" + "".join(f"{h:>10}" for h in head[1:]))
    for name, plugin in plugins.items():
        t0 = time.perf_counter()
        est = []
        for k, fr in enumerate(rec.frames):
            oracle.k = k
            out = plugin.update(fr.odometry, fr.scan)
            est.append(out.pose)
        ms = 1000 * (time.perf_counter() - t0) / len(rec)
        agree, iou, n = syn.map_scores(out.grid, truth_grid)
        final = est[-1].distance_to(rec.truth[-1])
        vals = (syn.ate(est, rec.truth), final, agree, iou)
        print(f"{name:<15}" + "".join(f"{v:>10.3f}" for v in vals) + f"{n:>10}{ms:>10.2f}")
    for name, plugin in plugins.items():
        if isinstance(plugin, RbpfGrid):
            print(f"{name:<22} {diagnostics_line(plugin)}")
    print(
        "agree/IoU: g^b over its observed cells vs the truth raster (prisms in the robot's band"
        " and curbs): the LMS200 never sees curbs or car bodies above its plane"
    )


def replay_ate(path: Path, params: RbpfGridParams, seed: int | None = None) -> float:
    """ATE of rbpf_grid with ``params`` replayed on the recording at ``path`` (see
    :func:`replay`)."""
    return replay(path, params, seed)[0]


def replay(
    path: Path, params: RbpfGridParams, seed: int | None = None
) -> tuple[float, dict[str, float]]:
    """ATE of rbpf_grid with ``params`` replayed on the recording at ``path``, its generator
    ``default_rng(seed)``, or with ``seed`` None the one a live run gives the SLAM stage
    (``stage_rng(recording seed, "slam")``: it reproduces the live ATE of the code that
    recorded the stream)."""
    from ace_bt.runner.pipeline import stage_rng
    from ace_bt.runner.record import load_recording

    rec = load_recording(path)
    rng = stage_rng(rec.seed, "slam") if seed is None else np.random.default_rng(seed)
    slam = RbpfGrid(params, StageContext(rng=rng))
    est = [slam.update(fr.odometry, fr.scan).pose for fr in rec.frames]
    return syn.ate(est, rec.truth), slam.diagnostics.summary()


def print_seed_spread(path: Path, seeds: range = range(10)) -> None:
    """The ATE over filter seeds on the one stream: a single seed is one draw (on the stream of
    5e5ae4f the coarse settings gave 0.324 m on seed 0 and 0.160 m with the runner's own
    generator)."""
    from concurrent.futures import ProcessPoolExecutor

    print(f"\n== rbpf_grid ATE (m) on the recorded course over filter seeds {seeds.start}-"
          f"{seeds.stop - 1}")  # fmt: skip
    with ProcessPoolExecutor(min(2, os.cpu_count() or 1)) as pool:
        settings = (("defaults", RbpfGridParams()), ("coarse", coarse_params()),
                    ("improved", RbpfGridParams(proposal="improved")))  # fmt: skip
        for label, params in settings:
            runs = list(pool.map(replay, itertools.repeat(path), itertools.repeat(params), seeds))
            ate = np.array([r[0] for r in runs])
            print(f"{label:<10} mean {ate.mean():.3f} median {np.median(ate):.3f} max "
                  f"{ate.max():.3f}  by seed: " + " ".join(f"{a:.3f}" for a in ate))  # fmt: skip
            diag = {k: np.array([r[1][k] for r in runs]) for k in runs[0][1]}
            print(f"{'':<10} spread median {1000 * np.median(diag['spread_xy_median']):.1f} mm "
                  f"{np.degrees(np.median(diag['spread_theta_median'])):.3f}°, N_eff median "
                  f"{np.median(diag['n_eff_median']):.2f} min {diag['n_eff_min'].min():.2f}, "
                  f"resamplings {' '.join(str(int(r)) for r in diag['resamplings'])}")  # fmt: skip


def print_fusion(path: Path, steps: int = 3000) -> None:
    from ace_bt_plugins.fusion.ace_max import AceMax, AceMaxParams

    from ace_bt.grid import OccupancyGrid
    from ace_bt.runner.record import load_recording

    rec = load_recording(path)
    ctx = StageContext(rng=np.random.default_rng(0))
    slam = OdometryOnly(MappingParams(), ctx)
    tracked, diffed = AceMax(AceMaxParams(), ctx), AceMax(AceMaxParams(), ctx)
    t_tracked = t_diffed = 0.0
    frames = rec.frames[:steps]
    for fr in frames:
        g = slam.update(fr.odometry, fr.scan).grid
        t0 = time.perf_counter()
        tracked.update(g, None, fr.odometry.stamp)
        t1 = time.perf_counter()
        plain = OccupancyGrid(g.origin, g.resolution, g.prob, g.observed, g.stamp)
        diffed.update(plain, None, fr.odometry.stamp)
        t_diffed += time.perf_counter() - t1
        t_tracked += t1 - t0
    n = len(frames)
    print(f"\n== ace_max fusion of odometry_only's g^b, {n} steps (final grid {g.shape})")
    ratio = t_diffed / max(t_tracked, 1e-9)
    print(f"  with changes_since {1000 * t_tracked / n:.3f} ms/step; diffing the raster "
          f"{1000 * t_diffed / n:.3f} ms/step (x{ratio:.0f})")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recording", type=Path, default=None, help="keep/reuse the stream here")
    ap.add_argument("--skip-memory", action="store_true")
    ap.add_argument("--quick", action="store_true", help="small city for the memory run")
    args = ap.parse_args()
    print("machine: 2 cores shared with other jobs; times are indicative")
    world, course, start = syn.block_city()
    frames = list(syn.drive(world, course[:2], start, np.random.default_rng(5)))
    print_timing(frames)
    if not args.skip_memory:
        print_memory(args.quick)
    with tempfile.TemporaryDirectory() as tmp:
        path = args.recording or Path(tmp) / "course.pkl.gz"
        if path.exists():
            print(f"\nreusing the recording {path} (made by the code of its day)")
        else:
            record(path)
        print_ate(path)
        print_seed_spread(path)
        print_fusion(path)


if __name__ == "__main__":
    main()
