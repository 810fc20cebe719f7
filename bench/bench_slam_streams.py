"""SLAM settings replayed on many closed-loop streams (issue 4): prints figures, asserts nothing.

Why: one recorded stream is one path. A setting tuned on bench/bench_slam.py's single
recording can lose elsewhere (a distance-residual scan matcher that took the defaults of the
time, rbpf-grid-coarse now, from 0.324 to 0.16 m there doubled the mean error over the 36
streams below). The course check (experiments/course_check.yaml: munich_mini and narrow,
three global planners, dynamic_window) drives other paths: turns in place, wiggles, tighter
corners.

What it does:

1. records the course check's streams, one per world x variant x seed, with the code checked
   out now (``ace-bt run --course ... --record``, two at a time; about 15 minutes for the 36
   of the default selection on 2 cores), into ``--streams DIR`` with a ``manifest.json``
   naming the commit and each run's closed-loop outcome (reason, collisions, ATE). A folder
   that already has a manifest is reused as it is, and the manifest's commit is printed: a
   stream depends on the code that drove it;
2. replays each stream into rbpf_grid with the defaults, experiments/slam.yaml's
   rbpf-grid-coarse (the defaults before 2026-12-14) and any ``--params JSON`` settings,
   each with the generator the runner gives the SLAM stage for that seed
   (``stage_rng(seed, "slam")``), so the defaults' replay of a stream the defaults drove
   reproduces the live run's ATE exactly (printed side by side);
3. prints per stream the ATE (RMS position error, m) of each setting, then mean, median, max
   and the count of streams over 0.3 m.

Usage::

    .venv/bin/python bench/bench_slam_streams.py --streams /tmp/streams
    .venv/bin/python bench/bench_slam_streams.py --streams /tmp/streams \\
        --params '{"update_distance": 0.4}' --params '{"match_prior_theta": 0.02}'
    .venv/bin/python bench/bench_slam_streams.py --quick   # 6 streams of munich_mini
    .venv/bin/python bench/bench_slam_streams.py --streams /tmp/gen --worlds gen11 gen12 \\
        --variants vis-vor --seeds 1        # generated tuning cities (gen<SEED>, 3x3 blocks)
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from ace_bt_plugins.slam.rbpf_grid import RbpfGridParams
from bench_slam import coarse_params, record_run, replay_ate  # run as a script: bench/ on sys.path
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
CHECK = ROOT / "experiments" / "course_check.yaml"


@dataclass(frozen=True)
class Stream:
    """One closed-loop run of the course check, and what it did live."""

    world: str
    variant: str
    seed: int
    reason: str = ""
    collisions: int = 0
    live_ate: float = float("nan")

    @property
    def name(self) -> str:
        return f"{self.world}-{self.variant}-{self.seed}"


def _commit() -> str:
    out = subprocess.run(
        ["git", "-C", str(ROOT), "describe", "--always", "--dirty"], capture_output=True, text=True
    )
    return out.stdout.strip() or "unknown"


GENERATED = "gen"  # world names gen<SEED>: the generated city of that seed (3x3 blocks)


def _world_file(world: str, folder: Path) -> Path:
    """A shipped world's file, or a generated city written into ``folder/worlds`` once (the
    same city as an experiment's ``{generate: {seed: SEED}}``)."""
    if not world.startswith(GENERATED):
        return ROOT / "worlds" / f"{world}.yaml"
    path = folder / "worlds" / f"{world}.yaml"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        seed = world.removeprefix(GENERATED)
        subprocess.run(
            [sys.executable, "-m", "ace_bt.cli", "world", "generate", "--seed", seed,
             "-o", str(path)],
            check=True, capture_output=True, text=True,
        )  # fmt: skip
    return path


def _record_one(args: tuple[Stream, Path]) -> Stream:
    stream, folder = args
    run_dir = folder / "runs" / stream.name
    record_run(
        folder / f"{stream.name}.pkl.gz", run_dir, "--course", "--experiment", str(CHECK),
        "--world", str(_world_file(stream.world, folder)), "--variant", stream.variant,
        "--seed", str(stream.seed), quiet=True,
    )  # fmt: skip
    summary = json.loads((run_dir / "summary.json").read_text())
    return Stream(
        stream.world, stream.variant, stream.seed, summary["reason"], summary["collisions"],
        float(summary["slam_ate_m"]),
    )  # fmt: skip


def record(folder: Path, wanted: list[Stream], jobs: int) -> list[Stream]:
    """Record the streams into ``folder`` and write its manifest (or read an existing one)."""
    manifest = folder / "manifest.json"
    if manifest.exists():
        data = json.loads(manifest.read_text())
        print(f"reusing the streams in {folder}, recorded by {data['commit']}")
        return [Stream(**s) for s in data["streams"]]
    folder.mkdir(parents=True, exist_ok=True)
    print(f"recording {len(wanted)} course-check streams into {folder} ({_commit()})")
    with ProcessPoolExecutor(jobs) as pool:
        done = list(
            tqdm(pool.map(_record_one, [(s, folder) for s in wanted]), total=len(wanted),
                 unit="run", file=sys.stderr)
        )  # fmt: skip
    manifest.write_text(
        json.dumps({"commit": _commit(), "streams": [asdict(s) for s in done]}, indent=1)
    )
    return done


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--streams", type=Path, default=None, help="record into / reuse this folder")
    ap.add_argument("--params", action="append", default=[], help="rbpf_grid params as JSON")
    ap.add_argument(
        "--worlds", nargs="+", default=["munich_mini", "narrow"],
        help="shipped worlds by name, or gen<SEED> for a generated city (tune on seeds 0-999)",
    )  # fmt: skip
    ap.add_argument("--variants", nargs="+", default=["vis-vor", "diffusion", "grid-astar"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3, 4, 5, 6])
    ap.add_argument("--quick", action="store_true", help="munich_mini, seeds 1-2 only")
    ap.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1))
    args = ap.parse_args()
    if args.quick:
        args.worlds, args.seeds = ["munich_mini"], [1, 2]
    wanted = [Stream(w, v, s) for w in args.worlds for v in args.variants for s in args.seeds]
    settings = {"defaults": RbpfGridParams(), "coarse": coarse_params()}
    for i, text in enumerate(args.params):
        settings[f"p{i + 1}"] = RbpfGridParams(**json.loads(text))
    with tempfile.TemporaryDirectory() as tmp:
        folder = args.streams or Path(tmp)
        streams = record(folder, wanted, args.jobs)
        paths = [folder / f"{s.name}.pkl.gz" for s in streams]
        ate = {}
        with ProcessPoolExecutor(args.jobs) as pool:
            for label, params in settings.items():
                runs = pool.map(replay_ate, paths, itertools.repeat(params))
                ate[label] = np.array(list(tqdm(runs, total=len(paths), desc=label,
                                                unit="stream", file=sys.stderr)))  # fmt: skip
    defaults = asdict(RbpfGridParams())
    for label, params in settings.items():
        changed = {k: v for k, v in asdict(params).items() if v != defaults[k]}
        print(f"{label:>9}: {json.dumps(changed)}")
    print(f"\n== rbpf_grid ATE (m) replayed on {len(streams)} closed-loop course-check streams")
    live_head = "live: reason, collisions, ATE"
    print(f"{'stream':<26}{live_head:>30}" + "".join(f"{k:>10}" for k in settings))
    for i, s in enumerate(streams):
        live = f"{s.reason} {s.collisions} {s.live_ate:.3f}"
        print(f"{s.name:<26}{live:>30}" + "".join(f"{ate[k][i]:>10.3f}" for k in settings))
    for stat, fn in (("mean", np.mean), ("median", np.median), ("max", np.max)):
        print(f"{stat:<56}" + "".join(f"{fn(ate[k]):>10.3f}" for k in settings))
    over = "".join(f"{int((ate[k] > 0.3).sum()):>10}" for k in settings)
    print(f"{'streams over 0.3 m':<56}{over}")
    print("live: the recording run's own outcome, with the code that recorded it")


if __name__ == "__main__":
    main()
