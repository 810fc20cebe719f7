"""Benchmark of rbpf_grid on revisits (issue 14 item 2): prints figures, asserts nothing.

Three loops of one block of a generated city with plain facades
(``ace_bt.testing.slam_world.loop_city``: no furniture, cars, fences or people; blocks whose
sidewalk loop is 120-180 m), driven on the TRUE pose in the simulator at 0.8 m/s, replayed into
rbpf_grid variants. Per city and variant: the error where each loop ends (the issue's bounds:
every loop within 0.2 m, loop 3 within loop 1 + 0.05 m), the ATE, the particles' spread, N_eff,
resamplings, revisit updates and old-map fixes, and at the resamplings during revisits the kept
and dropped particles' mean old-map log-likelihood and true error (whether particles whose map
disagrees with the revisited part die out), and milliseconds per update (median).

Measured on 2026-12-21 (30 particles, filter seed = city seed; one draw each; the machine at
a load of about 6, so the milliseconds are several times the unloaded ones: compare them only
within ``--timing``). Loop ends in metres, ok = both bounds; "wide" is ``match_wide_margin``
0.1, "rev" ``revisits``:

    city      loop m  refined (defaults)      refined-wide            refined-wide-rev
    0 (dev)   153     0.136 0.106 0.105 ok    0.136 0.106 0.105 ok    0.136 0.110 0.097 ok
    1 (dev)   139     0.660 0.725 0.739 NO    0.327 0.345 0.386 NO    0.333 0.345 0.416 NO
    2 (dev)   135     0.318 0.308 0.302 NO    0.318 0.308 0.302 NO    0.318 0.304 0.282 NO
    100000    139     0.236 0.215 0.201 NO                            0.049 0.181 0.179 NO
    100001    162     0.407 0.389 0.904 NO                            0.407 0.417 0.811 NO
    100002    132     0.060 0.065 0.121 NO                            0.060 0.066 0.114 NO
    100003    164     0.025 0.033 0.036 ok                            0.126 0.041 0.050 ok
    100004    150     0.387 0.468 0.435 NO                            0.391 0.493 0.412 NO

The improved proposal (``proposal: improved``), held-out cities: improved (defaults) 100000
0.501 0.501 0.497 NO (33 resamplings); improved-wide 100000 0.073 0.110 0.112 ok (35: the wide
margin, not the revisits, made the difference there); improved-wide-rev 100000 0.125 0.105
0.135 ok (38 resamplings), 100001 0.420 0.449 0.411 NO (43), 100004 0.078 0.133 0.169 NO (30;
every loop within 0.2 m, the third not within the first + 0.05). At its resamplings on revisits
the kept particles' mean old-map log-likelihood was above the dropped ones' (-0.02 against
-0.03, -0.07 against -0.08, -0.02 against -0.02), but their true errors were the same (0.149
against 0.150 m, 0.362 / 0.363, 0.068 / 0.068): the lineages a few millimetres apart have the
same first-pass map.

Milliseconds per update in lockstep (``--timing``, city 0, 30 particles, load about 6):
refined 80.7 (median), refined-wide-rev 106.0 over all updates and 128.8 over the revisit
updates with an old-map fit: +31% and +60% (about 17 and 20 ms unloaded, scaled from the
refined 12.6 ms in rbpf_grid's docstring).

The first loop sets the loop ends: along plain streets only corners correct the odometry's
distance scale (SPEC's right wheel is 0.5% large), and a revisit brings the pose back to the
first loop's map, not to the truth. ``match_wide_margin`` removed city 1's 0.3 m jump (a wide
search at a corner that slid along the new street); revisits moved loop ends by a few
centimetres either way. No resampling happened with the refined proposal (N_eff median
27-29 of 30): its particles are a millimetre apart (spread median 1.5-2.2 mm), so their old
maps agree; tests/test_slam_revisits.py shows the selection where lineages' first-pass maps do
differ.

Usage: ``.venv/bin/python bench/bench_slam_loops.py --seeds 0,1,2 [--variants refined,improved]
[--particles 30] [--cache DIR] [--timing]``; ``--cache`` keeps each drive in DIR (a pickle per
seed, a trusted file) and reuses it; ``--timing`` steps the variants in lockstep over the first
seed's drive and prints milliseconds per update (the same load for each). Held-out cities:
seeds 100000 and up.
"""

from __future__ import annotations

import argparse
import math
import pickle
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from ace_bt_plugins.slam.rbpf_grid import RbpfGrid, RbpfGridParams

from ace_bt.stages import StageContext
from ace_bt.testing import slam_world as syn

VARIANTS = {
    "refined": RbpfGridParams(),  # the defaults
    "refined-rev": RbpfGridParams(revisits=True),
    "refined-wide": RbpfGridParams(match_wide_margin=0.1),
    "refined-wide-rev": RbpfGridParams(match_wide_margin=0.1, revisits=True),
    "improved": RbpfGridParams(proposal="improved"),
    "improved-wide-rev": RbpfGridParams(proposal="improved", match_wide_margin=0.1, revisits=True),
}


def drive(seed: int, cache: Path | None):
    """The recorded drive of city ``seed`` (frames, truth, loop length)."""
    path = cache / f"loops-{seed}.pkl" if cache else None
    if path is not None and path.exists():
        with path.open("rb") as fh:
            return pickle.load(fh)
    got = syn.drive_loops(seed)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("wb") as fh:
            pickle.dump(got, fh)
    return got


def replay(params: RbpfGridParams, frames, truth, seed: int) -> dict[str, float]:
    """One variant over one drive: the figures of the module docstring."""
    f = RbpfGrid(params, StageContext(rng=np.random.default_rng(seed)))
    errors, ms = [], []
    kept_ll, dead_ll, kept_e, dead_e = [], [], [], []
    for fr, t in zip(frames, truth, strict=True):
        t0 = time.perf_counter()
        out = f.update(fr.odometry, fr.scan)
        if out.updated:
            ms.append(1000 * (time.perf_counter() - t0))
        errors.append(out.pose.distance_to(t))
        d = f.diagnostics
        if not out.updated or d.last_ancestors is None or d.last_old_loglik is None:
            continue
        idx = d.last_ancestors
        dead = np.setdiff1d(np.arange(idx.size), idx)
        if not dead.size:
            continue
        e = np.hypot(d.last_poses[:, 0] - t.x, d.last_poses[:, 1] - t.y)
        kept_ll.append(float(d.last_old_loglik[idx].mean()))
        dead_ll.append(float(d.last_old_loglik[dead].mean()))
        kept_e.append(float(e[idx].mean()))
        dead_e.append(float(e[dead].mean()))
    ends = syn.loop_end_errors(errors, truth, 3)
    s = f.diagnostics.summary()
    return {
        "end1": ends[0], "end2": ends[1], "end3": ends[2],
        "ate": math.sqrt(float(np.mean(np.square(errors)))), "max": max(errors),
        "spread_mm": 1000 * s["spread_xy_median"], "n_eff": s["n_eff_median"],
        "n_eff_min": s["n_eff_min"], "resamplings": s["resamplings"],
        "revisits": s["revisits"], "fixes": s["revisit_fixes"],
        "kept_ll": float(np.mean(kept_ll)) if kept_ll else math.nan,
        "dead_ll": float(np.mean(dead_ll)) if dead_ll else math.nan,
        "kept_e": float(np.mean(kept_e)) if kept_e else math.nan,
        "dead_e": float(np.mean(dead_e)) if dead_e else math.nan,
        "ms": float(np.median(ms)),
    }  # fmt: skip


def lockstep_timing(frames, names: list[str], particles: int, seed: int) -> None:
    """Milliseconds per update of the variants stepped in lockstep over one drive (each update
    of every variant under the same load): the median over all updates and over revisit
    updates (those with an old-map fit)."""

    def make(name: str) -> RbpfGrid:
        params = replace(VARIANTS[name], particles=particles)
        return RbpfGrid(params, StageContext(rng=np.random.default_rng(seed)))

    filters = {n: make(n) for n in names}
    ms: dict[str, list[float]] = {n: [] for n in names}
    rev: dict[str, list[float]] = {n: [] for n in names}
    for fr in frames:
        for n, f in filters.items():
            fixes = f.diagnostics.revisit_fixes
            t0 = time.perf_counter()
            out = f.update(fr.odometry, fr.scan)
            if out.updated:
                ms[n].append(1000 * (time.perf_counter() - t0))
                if f.diagnostics.revisit_fixes > fixes:
                    rev[n].append(ms[n][-1])
    print(f"\n== ms per update, variants in lockstep ({particles} particles)")
    for n in names:
        r = f"{np.median(rev[n]):.1f}" if rev[n] else "-"
        print(
            f"{n:<18} all {np.median(ms[n]):6.1f}   revisit updates {r:>6}   "
            f"mean {np.mean(ms[n]):6.1f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0,1,2", help="city seeds, comma-separated")
    ap.add_argument("--variants", default="refined,refined-wide-rev", help=", ".join(VARIANTS))
    ap.add_argument("--particles", type=int, default=30)
    ap.add_argument("--cache", type=Path, default=None)
    ap.add_argument("--timing", action="store_true", help="only the lockstep timing")
    args = ap.parse_args()
    if args.timing:
        seed = int(args.seeds.split(",")[0])
        frames, _, _ = drive(seed, args.cache)
        lockstep_timing(frames, args.variants.split(","), args.particles, seed)
        return
    head = (f"{'seed':>7} {'loop m':>6} {'variant':<15} {'end1':>6} {'end2':>6} {'end3':>6} "
            f"{'ok':>3} {'ATE':>6} {'spr mm':>6} {'Neff':>5} {'least':>5} {'res':>4} "
            f"{'revis':>5} {'fixes':>5} {'kept/dead ll':>13} {'kept/dead e':>12} "
            f"{'ms':>5}")  # fmt: skip
    print(head)
    print("-" * len(head))
    for seed in (int(s) for s in args.seeds.split(",")):
        frames, truth, length = drive(seed, args.cache)
        for name in args.variants.split(","):
            params = replace(VARIANTS[name], particles=args.particles)
            r = replay(params, frames, truth, seed)
            ok = max(r["end1"], r["end2"], r["end3"]) < 0.2 and r["end3"] <= r["end1"] + 0.05
            print(f"{seed:>7} {length:>6.0f} {name:<15} {r['end1']:>6.3f} {r['end2']:>6.3f} "
                  f"{r['end3']:>6.3f} {'yes' if ok else 'NO':>3} {r['ate']:>6.3f} "
                  f"{r['spread_mm']:>6.1f} {r['n_eff']:>5.1f} {r['n_eff_min']:>5.1f} "
                  f"{r['resamplings']:>4.0f} {r['revisits']:>5.0f} {r['fixes']:>5.0f} "
                  f"{r['kept_ll']:>6.2f}/{r['dead_ll']:<6.2f} "
                  f"{r['kept_e']:>5.3f}/{r['dead_e']:<6.3f} "
                  f"{r['ms']:>5.1f}", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
