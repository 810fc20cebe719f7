"""Perception benchmarks (issue 4, items 2 and 3): prints figures, asserts nothing.

1. ace_neighbours: time of one pass over a 250-point LMS400-like scan (and the simulator's
   281-point scans), beside the literal paper rule and height_threshold.
2. ace_max: fusing a changed 10 m x 10 m region of 200 m x 150 m grids (g^b 0.1 m, g^t
   0.05 m and 0.1 m), beside a full recompute; and the whole update() when g^b must be
   diffed (it does not report its changes) or reports them.
3. Classification table: share of points classified traversable per ground-truth label,
   ace_neighbours (and variants) vs height_threshold, with and without shaking — on the
   synthetic scenes and on the default world's course (``--no-course`` skips the latter).

Run: ``.venv/bin/python bench/bench_perception.py [--no-course] [--seed N]``. Times are the
best of several repeats on one core; a shared machine inflates them.
"""

from __future__ import annotations

import argparse
import math
import time
import timeit

import numpy as np
from ace_bt_plugins.fusion.ace_max import AceMax, AceMaxParams, fuse_window
from ace_bt_plugins.traversability.ace_core import AceRule, classify_scan, classify_scan_offset
from ace_bt_plugins.traversability.ace_memory import HeightMemory
from ace_bt_plugins.traversability.ace_neighbours import AceNeighbours, AceNeighboursParams
from ace_bt_plugins.traversability.counting_grid import CountingGrid, cloud_to_map
from ace_bt_plugins.traversability.height_threshold import (
    HeightThreshold,
    HeightThresholdParams,
)

from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid, TrackedGrid
from ace_bt.stages import StageContext
from ace_bt.testing.synthetic_scans import (
    Scanner,
    crossing_scene,
    drive,
    sidewalk_scene,
    traversable_share,
)

CTX = StageContext(np.random.default_rng(0))
RULES = {
    "ace_neighbours": AceNeighboursParams(),
    "ace (no column)": AceNeighboursParams(column=0),
    "ace (column, not a)": AceNeighboursParams(column_overrides_a=False),
    "ace (column, nn frame)": AceNeighboursParams(column_same_beam=False),
    "ace (no history)": AceNeighboursParams(history_slope=math.inf),
    "ace (no common mode)": AceNeighboursParams(common_mode=False),
    "ace (no guards)": AceNeighboursParams(
        slope_max=math.inf,
        chord_slope_max=math.inf,
        common_mode=False,
        history_slope=math.inf,
        column=0,
    ),
    "ace (paper rule)": AceNeighboursParams(
        rule="paper", slope_max=math.inf, chord_slope_max=math.inf, common_mode=False, column=0
    ),
}
COLUMNS = ("level", "ramp", "face", "face_edge", "lower", "upper", "obstacle")


def best_ms(fn, number: int, repeat: int = 5) -> float:
    """Best-of-``repeat`` mean time of ``fn`` in milliseconds."""
    return 1000.0 * min(timeit.repeat(fn, number=number, repeat=repeat)) / number


# ------------------------------------------------------------------------ timing --


def bench_scan(scans: list[np.ndarray], label: str) -> None:
    """Time classify_scan over consecutive scans."""
    print(f"\n== one pass over a scan: {label} ({scans[0].shape[0]} points) ==")
    ref = None
    for name, rule in (
        ("ace_neighbours", AceRule()),
        ("ace (no column)", AceRule(column=0)),
        ("ace (paper rule)", AceRule(rule="paper")),
    ):
        trav = [classify_scan(scans[0], None, None, rule)]

        def run(rule=rule, trav=trav) -> None:
            prev, prev_t = scans[0], trav[0]
            memory = HeightMemory(rule.column)
            memory.push(scans[0], 0.0)
            for j, s in enumerate(scans[1:], start=1):
                older = scans[j - rule.history] if j >= rule.history else None
                prev_t, off = classify_scan_offset(s, prev, prev_t, rule, older, memory.stack())
                memory.push(s, off)
                prev = s

        ms = best_ms(run, 3) / (len(scans) - 1)
        ref = ref or ms
        print(f"  {name:18s} {ms:7.3f} ms/scan")
    thr = best_ms(lambda: [(s[:, 2] > -0.02) & (s[:, 2] < 0.02) for s in scans], 3)
    thr /= len(scans)
    print(f"  {'height_threshold':18s} {thr:7.3f} ms/scan  (ace / threshold = {ref / thr:.0f}x)")


def bench_fusion() -> None:
    """ace_max on 200 m x 150 m grids with a changed 10 m x 10 m region."""
    print("\n== ace_max: changed 10 m x 10 m region of 200 m x 150 m grids ==")
    rng = np.random.default_rng(0)
    gb = OccupancyGrid.empty(0, 0, 200, 150, 0.1)
    gb.prob[:] = rng.random(gb.shape)
    gb.observed[:] = True
    for res_t in (0.05, 0.1):
        counts = CountingGrid(res_t, margin=0.0)
        counts.cover(np.array([0.0, 0.0]), np.array([200.0, 150.0]))
        counts.add(rng.uniform([0, 0], [200, 150], (200_000, 2)), rng.random(200_000) < 0.7)
        gt = counts.grid
        fusion = AceMax(AceMaxParams(), CTX)
        fusion.update(gb, gt, 0.0)
        out = fusion.out
        win = (700, 800, 1000, 1100)  # 10 m x 10 m of g^b
        ms_win = best_ms(lambda gt=gt, out=out, w=win: fuse_window(out, gb, gt, w, 0.65), 20)
        full = (0, gb.shape[0], 0, gb.shape[1])
        ms_full = best_ms(lambda gt=gt, out=out, w=full: fuse_window(out, gb, gt, w, 0.65), 1, 3)
        print(
            f"  g^t {res_t:.2f} m: fuse the window {ms_win:6.3f} ms; full recompute "
            f"{ms_full:7.1f} ms ({ms_full / ms_win:.0f}x)"
        )

        def step_tracked(counts=counts, fusion=fusion) -> None:
            counts.add(rng.uniform([100, 70], [110, 80], (300, 2)), rng.random(300) < 0.5)
            fusion.update(gb, counts.grid, 1.0)

        def step_diffed(counts=counts, fusion=fusion) -> None:
            gb.prob[700:800, 1000:1100] = rng.random((100, 100))
            fusion.update(gb, counts.grid, 1.0)

        tb = TrackedGrid(gb.origin, gb.resolution, gb.prob, gb.observed)
        both = AceMax(AceMaxParams(), CTX)
        both.update(tb, gt, 0.0)

        def step_both(counts=counts, both=both, tb=tb) -> None:
            tb.prob[700:800, 1000:1100] = rng.random((100, 100))
            tb.record((100.0, 70.0, 110.0, 80.0))
            counts.add(rng.uniform([100, 70], [110, 80], (300, 2)), rng.random(300) < 0.5)
            both.update(tb, counts.grid, 1.0)

        print(
            f"    whole update(): g^t changed, g^b diffed (it reports no changes) "
            f"{best_ms(step_tracked, 5):6.2f} ms; g^b changed and diffed "
            f"{best_ms(step_diffed, 5):6.2f} ms; both report their changes "
            f"{best_ms(step_both, 5):6.2f} ms"
        )


# ----------------------------------------------------------------- classification --


def _table_row(name: str, share: dict) -> str:
    cells = []
    for k in COLUMNS:
        v = share.get(k)
        cells.append(f"{v[0]:10.3f}" if v else "         -")
    return f"  {name:22s}" + "".join(cells)


def _header() -> str:
    return "  " + " " * 22 + "".join(f"{k:>10s}" for k in COLUMNS)


def table_synthetic(seed: int) -> None:
    """Synthetic scenes: share traversable per label."""
    print("\n== share of points classified traversable (synthetic scenes, 1 m/s, 20 Hz) ==")
    print("   want: level, ramp ~1; face ~0 (face_edge and lower/upper: reported only)")
    for scene_name, scene, dist in (
        ("crossing", crossing_scene(), 6.0),
        ("sidewalk", sidewalk_scene(), 14.0),
    ):
        for shake in (False, True):
            data = drive(
                scene, Pose2D(0, 0, 0), dist, Scanner(shake=shake), np.random.default_rng(seed)
            )
            print(f" {scene_name}, shaking {'on' if shake else 'off'}, {len(data)} scans")
            print(_header())
            stages = {k: (lambda p=p: AceNeighbours(p, CTX)) for k, p in RULES.items()}
            stages["height_threshold"] = lambda: HeightThreshold(HeightThresholdParams(), CTX)
            for name, make in stages.items():
                stage = make()
                labels, trav = [], []
                for pose, cloud, lab in data:
                    trav.append(stage.update(cloud, pose).traversable)
                    labels.append(lab)
                print(_table_row(name, traversable_share(labels, trav)))


def table_course(seed: int) -> None:
    """The default world's course (the simulator, harness outside the wall)."""
    from ace_bt.testing.traversability_course import drive_course

    print(
        "\n== share traversable on the default world's course (munich_mini, seed "
        f"{seed}; odometry pose; labels from the simulator's ground truth) =="
    )
    print("   issue 4: level >= 0.98, ramp >= 0.98, face <= 0.02 (steps, not ramps)")
    stages = {k: (lambda p=p: AceNeighbours(p, CTX)) for k, p in RULES.items()}
    stages["height_threshold"] = lambda: HeightThreshold(HeightThresholdParams(), CTX)
    for shake in (False, True):
        t = time.perf_counter()
        tallies = drive_course(stages, seed=seed, shaking=shake)
        any_t = next(iter(tallies.values()))
        print(
            f" shaking {'on' if shake else 'off'}: {any_t.scans} scans, "
            f"{sum(any_t.total.values())} points ({time.perf_counter() - t:.0f} s)"
        )
        print(_header() + "   ms/scan")
        for name, tl in tallies.items():
            share = {k: (tl.share(k), tl.total[k]) for k in COLUMNS if tl.total[k]}
            print(_table_row(name, share) + f"  {1000 * tl.seconds / max(tl.scans, 1):6.2f}")
        counts = {k: any_t.total[k] for k in COLUMNS}
        print(f"  points per label: {counts}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-course", action="store_true", help="skip the simulator course")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    data = drive(crossing_scene(), Pose2D(0, 0, 0), 3.0, Scanner(shake=True), rng)
    bench_scan([cloud_to_map(c, p) for p, c, _ in data], "synthetic, shaking")
    try:
        from ace_bt.paths import data_dir
        from ace_bt.sim import Simulator, load_world
        from ace_bt.testing.traversability_course import drive_course  # noqa: F401

        sim = Simulator(load_world(data_dir("worlds") / "munich_mini.yaml"), 1, shaking=True)
        from ace_bt.messages import VelocityCommand

        clouds = []
        for _ in range(60):
            f = sim.step(VelocityCommand(0.8, 0.0))
            clouds.append(cloud_to_map(f.cloud, f.odometry.pose))
        bench_scan(clouds[10:], "simulator LMS400, shaking")
    except ImportError as exc:  # the simulator is optional here
        print(f"(simulator not available: {exc})")
    bench_fusion()
    table_synthetic(args.seed)
    if not args.no_course:
        table_course(args.seed)


if __name__ == "__main__":
    main()
