"""Where rbpf_grid's error comes from, replayed on recorded streams: prints figures, asserts
nothing (issue 14, items 1 and 2).

Why: the ATE of a stream is one number; a change to the filter has to know what it is made
of before it can aim at it. A slow drift along plain facades (the scan cannot see motion
along a wall, so the odometry's distance error stays), a heading drift on streets driven for
the first time, and a single bad match at a corner (a jump) call for different remedies.

What it does: replays each stream of ``--streams`` (recordings written by
bench/bench_slam_streams.py, or ``ace-bt run --record``) into rbpf_grid with the defaults (or
``--params JSON``) and the generator a live run gives the SLAM stage, and at every filter
update compares the estimate with the recorded truth. Per stream it prints

- ``ate``: the RMS position error over every step (what bench_slam_streams prints);
- ``along`` / ``across``: the RMS of the error's components along and across the true
  heading, over the filter updates;
- ``head``: the RMS heading error (degrees);
- ``jump``: the largest growth of the position error from one update to the next (m), and
  the match method of that update (``local``, ``heading``, ``unpulled``, ``wide``, or
  ``none`` when the match was rejected): a bad match shows here; a large correction does not
  (it corrects error built up between updates);
- the number of updates whose match was not the plain local fit, by method.

An ``ate`` well above √(along² + across²) means the error grows between updates, which are
due every 0.3 m or 0.3 rad: the odometry alone carries the pose while the robot creeps or
turns a little on the spot, e.g. pushing against a curb at the end of a stuck run (measured
on the 10 tuning streams of issue 14, recorded at b93a3e4: city 14, ATE 0.206 m with 0.063 /
0.083 m at the updates; city 16, 0.094 with 0.020 / 0.032).

Then the same over all streams. Usage::

    .venv/bin/python bench/bench_slam_budget.py --streams /tmp/streams
    .venv/bin/python bench/bench_slam_budget.py --streams /tmp/streams \\
        --params '{"match_accept": 0.0}'
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from ace_bt_plugins.slam.rbpf_grid import RbpfGrid, RbpfGridParams

from ace_bt.stages import StageContext


@dataclass
class Budget:
    """What one replayed stream's error is made of."""

    stream: str
    ate: float
    along: float
    across: float
    heading_deg: float
    jump: float
    jump_method: str
    jump_t: float
    updates: int = 0
    methods: Counter = field(default_factory=Counter)


def budget(path: Path, params: RbpfGridParams) -> Budget:
    """Replay the recording at ``path`` into rbpf_grid with ``params`` (the runner's SLAM
    generator for its seed) and take its error apart."""
    from ace_bt.runner.pipeline import stage_rng
    from ace_bt.runner.record import load_recording

    rec = load_recording(path)
    slam = RbpfGrid(params, StageContext(rng=stage_rng(rec.seed, "slam")))
    sq, along, across, heading = [], [], [], []
    methods: Counter = Counter()
    prev = 0.0
    jump, jump_method, jump_t = 0.0, "-", math.nan
    for frame, truth in zip(rec.frames, rec.truth, strict=True):
        est = slam.update(frame.odometry, frame.scan)
        ex, ey = est.pose.x - truth.x, est.pose.y - truth.y
        sq.append(ex * ex + ey * ey)
        if not est.updated:
            continue
        c, s = math.cos(truth.theta), math.sin(truth.theta)
        along.append(ex * c + ey * s)
        across.append(-ex * s + ey * c)
        heading.append(math.remainder(est.pose.theta - truth.theta, math.tau))
        m = slam.last_match
        method = "none" if m is None else m.method
        if method != "local":
            methods[method] += 1
        err = math.hypot(ex, ey)
        if err - prev > jump:
            jump, jump_method, jump_t = err - prev, method, frame.odometry.stamp
        prev = err

    def rms(values: list[float]) -> float:
        return float(np.sqrt(np.mean(np.square(values)))) if values else 0.0

    return Budget(
        path.name.split(".")[0], rms(np.sqrt(sq).tolist()), rms(along), rms(across),
        math.degrees(rms(heading)), jump, jump_method, jump_t, len(along), methods,
    )  # fmt: skip


def _one(args: tuple[Path, RbpfGridParams]) -> Budget:
    return budget(*args)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--streams", type=Path, required=True, help="folder of *.pkl.gz recordings")
    ap.add_argument("--params", default="{}", help="rbpf_grid params as JSON")
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args()
    paths = sorted(args.streams.glob("*.pkl.gz"))
    if not paths:
        sys.exit(f"bench_slam_budget: no *.pkl.gz recordings in {args.streams}")
    params = RbpfGridParams(**json.loads(args.params))
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(_one, [(p, params) for p in paths]))
    print(f"== rbpf_grid error budget on {len(rows)} streams, params {args.params}")
    head = f"{'stream':<24}{'ate':>7}{'along':>7}{'across':>7}{'head°':>7}{'jump':>7}  at, by"
    print(head + "     non-local matches")
    for b in rows:
        other = " ".join(f"{k} {v}" for k, v in sorted(b.methods.items()))
        print(f"{b.stream:<24}{b.ate:>7.3f}{b.along:>7.3f}{b.across:>7.3f}{b.heading_deg:>7.2f}"
              f"{b.jump:>7.3f}  {b.jump_t:6.1f} s, {b.jump_method:<9}{other}")  # fmt: skip
    for stat, fn in (("median", np.median), ("max", np.max)):
        cols = [fn([getattr(b, k) for b in rows]) for k in ("ate", "along", "across")]
        cols.append(fn([b.heading_deg for b in rows]))
        cols.append(fn([b.jump for b in rows]))
        print(f"{stat:<24}" + "".join(f"{c:>7.3f}" if i < 3 else f"{c:>7.2f}" if i == 3
                                      else f"{c:>7.3f}" for i, c in enumerate(cols)))  # fmt: skip
    total = sum((b.methods for b in rows), Counter())
    print("non-local matches in all: " + (", ".join(f"{k} {v}" for k, v in total.items()) or "0"))
    big = sum(b.jump > 0.2 for b in rows)
    print(f"streams whose error grew by more than 0.2 m in one update: {big} of {len(rows)}")


if __name__ == "__main__":
    main()
