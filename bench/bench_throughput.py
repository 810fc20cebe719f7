"""Sweep throughput (issue 16, item 5): a sweep with 2 workers at least 1.8x one worker's
episodes per hour, and Dask's overhead per episode at most 0.5 s.

What it runs: one set of short episodes (the course on one small world, seeds 1..N, a short
simulated time limit, so every episode runs to the limit and they all take about as long)
through the real sweep machinery, :func:`ace_bt.sweep.run_sweep` (what ``ace-bt sweep``
calls), four ways in this one process: the local pool with 1 worker, a Dask LocalCluster with
1 worker (``dask="local"``), the pool with 2 workers, Dask with 2 — each like-for-like pair
back to back, so drifting load hits both alike. One episode runs first, untimed, to warm the
disk cache the first sweep would otherwise pay for alone. Each sweep is timed whole, as a
user waits for it: planning, every episode's child process, results.csv, the report. The
sweep shows its own progress bar when stderr is a terminal.

What it prints: per sweep its wall time, episodes per hour, the episodes' own wall times
summed (results.csv's ``wall_time_s``: the episode loop inside the child) and the time spent
outside them per episode, in worker-seconds (``(workers x wall - sum of own) / episodes``:
the child's start, imports, world and plugin set-up, outputs, scheduling, the report, a worker
idle at the tail); then the 2-vs-1 worker ratio against 1.8x, Dask's overhead per episode at
the same worker count (``(Dask wall - pool wall) / episodes``, and the same with the two
sweeps' own episode wall times taken out, which the machine's noise moves) against 0.5 s, and
what starting and closing a LocalCluster costs alone (the part of Dask's overhead that a
longer sweep amortises). The machine's cores and load average at the start and the end: the
ratio means nothing on a loaded machine (a warning above 0.5 at the start). Dask's nanny
hands its workers, and so their episodes' children, OMP/OPENBLAS/MKL_NUM_THREADS=1 and writes
them into this process as it starts; each Dask sweep runs with this process's environment put
back afterwards, so the pool's episodes get what ``ace-bt sweep --workers N`` gives them.

What it is not: a measure of the episode itself (bench_runner.py, bench_sim.py) or of a remote
Dask cluster (a LocalCluster on this machine only). Output goes to a temporary folder,
removed at the end, or to ``--out`` (kept; it must not hold a previous run).

    .venv/bin/python bench/bench_throughput.py             # ~7 min on 2 quiet cores
    .venv/bin/python bench/bench_throughput.py --episodes 16 --time-limit 60
    .venv/bin/python bench/bench_throughput.py --quick     # a machinery check, ~30 s
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ace_bt.paths import data_dir

GOAL_RATIO = 1.8  # 2 workers vs 1, episodes per hour
GOAL_DASK_S = 0.5  # Dask's extra wall seconds per episode, same worker count
LOAD_WARNING = 0.5  # 1-minute load average above which the figures are suspect
QUICK = {"world": "tiny", "episodes": 2, "time_limit": 5.0}


# ============================================================== figures from rows ==


def _own_wall(row: dict[str, Any]) -> float | None:
    try:
        x = float(row["wall_time_s"])
    except (KeyError, TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _failed(row: dict[str, Any]) -> bool:
    reason = str(row.get("reason") or "")
    return reason.startswith("error") or reason == "timeout"


@dataclass(frozen=True)
class Timing:
    """One timed sweep: how it ran, how long it took, what its rows say."""

    label: str  # "pool" or "dask"
    workers: int
    wall_s: float  # the whole run_sweep call
    episodes: int
    own_s: float | None  # the episodes' own wall_time_s summed; None when a row has none
    failed: int  # rows with reason error... or timeout
    outcomes: tuple[tuple[str, ...], ...] = ()  # (variant, world, seed, reason, sim_time_s)

    @classmethod
    def from_rows(
        cls, label: str, workers: int, wall_s: float, rows: Sequence[dict[str, Any]]
    ) -> Timing:
        own = [x for x in map(_own_wall, rows) if x is not None]
        total = sum(own) if rows and len(own) == len(rows) else None
        outcomes = tuple(
            sorted(
                tuple(
                    str(r.get(k, "")) for k in ("variant", "world", "seed", "reason", "sim_time_s")
                )
                for r in rows
            )
        )
        return cls(label, workers, wall_s, len(rows), total, sum(map(_failed, rows)), outcomes)

    @property
    def per_hour(self) -> float:
        """Episodes per hour of wall time."""
        return 3600.0 * self.episodes / self.wall_s

    @property
    def outside_s(self) -> float | None:
        """Worker-seconds per episode spent outside the episodes' own loops."""
        if self.own_s is None or not self.episodes:
            return None
        return (self.workers * self.wall_s - self.own_s) / self.episodes


def speedup(one: Timing, many: Timing) -> float:
    """``many``'s episodes per hour over ``one``'s."""
    return many.per_hour / one.per_hour


def dask_overhead(dask: Timing, pool: Timing) -> tuple[float, float | None]:
    """Dask's extra wall seconds per episode over the pool at the same worker count: the
    sweeps' walls compared, and (second, None without own times) the same with each sweep's
    own episode wall time, spread over its workers, taken out.

    Raises:
        ValueError: the two sweeps differ in workers or episodes (not like with like).
    """
    if (dask.workers, dask.episodes) != (pool.workers, pool.episodes) or not pool.episodes:
        raise ValueError(f"not like with like: {dask} vs {pool}")
    n, w = pool.episodes, pool.workers
    raw = (dask.wall_s - pool.wall_s) / n
    if dask.own_s is None or pool.own_s is None:
        return raw, None
    return raw, ((dask.wall_s - dask.own_s / w) - (pool.wall_s - pool.own_s / w)) / n


def outcome_lines(timings: Sequence[Timing], time_limit_s: float) -> list[str]:
    """How the episodes ended, and whether every sweep gave the same outcomes (it should:
    the same child runs each episode whichever way it is sent)."""
    if not timings:
        return []
    first = timings[0]
    reasons: dict[str, int] = {}
    for o in first.outcomes:
        reasons[o[3]] = reasons.get(o[3], 0) + 1
    ended = ", ".join(f"{n} {r}" for r, n in sorted(reasons.items()))
    lines = [f"episodes ended: {ended}"]
    if set(reasons) != {"time_limit"}:
        lines.append(
            f"WARNING: not every episode ran to the {time_limit_s:g} s limit, so they differ in "
            "length and the 2-worker ratio depends on how they were dealt out"
        )
    differ = [t for t in timings[1:] if t.outcomes != first.outcomes]
    if differ:
        names = ", ".join(f"{t.label}-{t.workers}" for t in differ)
        lines.append(f"WARNING: {names} ended differently from {first.label}-{first.workers}")
    else:
        lines.append("every sweep gave the same outcomes (reason, sim_time_s) for every seed")
    return lines


def verdict(ok: bool) -> str:
    return "met   " if ok else "MISSED"


# ================================================================== the machine ==


def machine_line(when: str) -> tuple[str, float]:
    """Cores and load average now, and the 1-minute load."""
    load = os.getloadavg()
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
    cores = f"{os.cpu_count()} cores" + (f" ({usable} usable)" if usable else "")
    return f"{when}: {cores}, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}", load[0]


BLAS_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def own_environ() -> Iterator[None]:
    """Put os.environ back as it was after the block.

    A LocalCluster's nanny runs in this process and writes its ``pre-spawn-environ``
    (OMP_NUM_THREADS=1, ...) into this process's environment before spawning a worker, so
    without this every pool sweep after the first Dask one would hand its episodes Dask's
    thread settings, which ``ace-bt sweep --workers N`` never does.
    """
    saved = dict(os.environ)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


def blas_line() -> str:
    """What the two ways hand their episodes' children (sweep.episode_env of each parent's
    environment: the pool's, and a Dask worker's with its nanny's pre-spawn-environ)."""
    from ace_bt.sweep import episode_env

    names = (*BLAS_VARIABLES, "MALLOC_TRIM_THRESHOLD_")
    pool = episode_env(os.environ)
    here = ", ".join(f"{v}={pool.get(v, 'unset')}" for v in names)
    try:
        import dask

        spawn = dask.config.get("distributed.nanny.pre-spawn-environ", {})
        worker = episode_env({**os.environ, **{k: str(v) for k, v in spawn.items()}})
        there = ", ".join(f"{v}={worker.get(v, 'unset')}" for v in names)
    except ImportError:
        there = "?"
    return (
        f"(episodes' children get {here} under the pool, {there} under Dask: own s/ep should agree)"
    )


# ================================================================== the sweeps ==


def write_experiment(folder: Path, world: Path, episodes: int, time_limit_s: float) -> Path:
    """The experiment every sweep runs: the course on ``world``, seeds 1..episodes."""
    import yaml

    doc = {
        "experiment": "throughput",
        "description": "bench/bench_throughput.py: the same short episodes for every sweep",
        "world": str(world.resolve()),
        "seeds": list(range(1, episodes + 1)),
        "course": True,
        "time_limit_s": time_limit_s,
    }
    path = folder / "throughput.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


def timed_sweep(experiment: Path, out: Path, label: str, workers: int, timeout_s: float) -> Timing:
    from ace_bt.sweep import run_sweep

    print(f"bench_throughput: {label}, {workers} worker(s) -> {out}", file=sys.stderr)
    t0 = time.perf_counter()
    result = run_sweep(
        experiment,
        out=out,
        workers=workers,
        dask="local" if label == "dask" else None,
        episode_timeout_s=timeout_s,
    )
    return Timing.from_rows(label, workers, time.perf_counter() - t0, result.rows)


def cluster_cost(workers: int) -> tuple[float, float]:
    """Seconds to start and to close a LocalCluster as the sweep makes one, with no work."""
    from dask.distributed import Client

    t0 = time.perf_counter()
    client = Client(n_workers=workers, threads_per_worker=1)
    t1 = time.perf_counter()
    client.close()
    return t1 - t0, time.perf_counter() - t1


def warm_up(experiment: Path, out: Path, timeout_s: float) -> float:
    """One episode, untimed by the figures (its wall time returned)."""
    from ace_bt.sweep import plan_jobs, run_job_isolated

    job = plan_jobs(experiment, out)[0]
    print(f"bench_throughput: warm-up episode -> {out}", file=sys.stderr)
    t0 = time.perf_counter()
    run_job_isolated(job, timeout_s)
    return time.perf_counter() - t0


# ====================================================================== report ==


def table(timings: Sequence[Timing]) -> list[str]:
    head = (
        f"{'sweep':<18}{'wall s':>9}{'episodes/h':>12}{'own s':>9}{'own s/ep':>10}"
        f"{'outside s/ep':>14}"
    )
    out = [head, "-" * len(head)]
    for t in timings:
        own = "-" if t.own_s is None else f"{t.own_s:.1f}"
        mean = "-" if t.own_s is None else f"{t.own_s / t.episodes:.2f}"
        outside = "-" if t.outside_s is None else f"{t.outside_s:.2f}"
        name = f"{t.label}, {t.workers} worker{'s' * (t.workers != 1)}"
        fails = f"   ({t.failed} failed rows)" if t.failed else ""
        out.append(
            f"{name:<18}{t.wall_s:>9.1f}{t.per_hour:>12.0f}{own:>9}{mean:>10}{outside:>14}{fails}"
        )
    return out


def goal_lines(
    timings: dict[tuple[str, int], Timing], workers: int, cluster: dict[int, tuple[float, float]]
) -> list[str]:
    lines = []
    for label in ("pool", "dask"):
        one, many = timings.get((label, 1)), timings.get((label, workers))
        if one and many and workers > 1:
            r = speedup(one, many)
            goal = f"(goal at 2 workers: >= {GOAL_RATIO}x)"
            mark = verdict(r >= GOAL_RATIO) if workers == 2 else "      "
            lines.append(
                f"  {mark} {label}: {workers} workers give {r:.2f}x one worker's episodes "
                f"per hour {goal}"
            )
    for w in sorted({1, workers}):
        dask, pool = timings.get(("dask", w)), timings.get(("pool", w))
        if not (dask and pool):
            continue
        raw, net = dask_overhead(dask, pool)
        net_text = "" if net is None else f"; {net:+.2f} s with the episodes' own wall taken out"
        lines.append(
            f"  {verdict(raw <= GOAL_DASK_S)} Dask overhead, {w} worker{'s' * (w != 1)}: "
            f"{raw:+.2f} s per episode (sweep wall vs the pool{net_text}) "
            f"(goal <= {GOAL_DASK_S} s)"
        )
        if w in cluster:
            start, close = cluster[w]
            lines.append(
                f"         for scale, a LocalCluster's start + close alone: {start:.1f} + "
                f"{close:.1f} s = {(start + close) / pool.episodes:.2f} s per episode over "
                f"{pool.episodes} episodes"
            )
    return lines


# ======================================================================== main ==


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="munich_mini", help="a shipped world's name or a path")
    ap.add_argument("--episodes", type=int, default=8, help="episodes per sweep (seeds 1..N)")
    ap.add_argument("--time-limit", type=float, default=120.0, help="simulated s per episode")
    ap.add_argument("--workers", type=int, default=2, help="the sweep compared with 1 worker")
    ap.add_argument("--no-dask", action="store_true", help="the local pool only")
    ap.add_argument("--no-warm-up", action="store_true", help="skip the untimed first episode")
    ap.add_argument("--episode-timeout", type=float, default=600.0, help="wall s per episode")
    ap.add_argument("--out", help="keep the sweeps here (default: a temp folder, removed)")
    ap.add_argument(
        "--quick",
        action="store_true",
        help=f"{QUICK['episodes']} episodes of {QUICK['time_limit']:g} s on {QUICK['world']}: "
        "a machinery check, not the figures",
    )
    args = ap.parse_args(argv)
    sys.stdout.reconfigure(line_buffering=True)  # type: ignore[union-attr]  # amid stderr lines
    if args.quick:
        args.world, args.episodes, args.time_limit = (
            QUICK["world"],
            QUICK["episodes"],
            QUICK["time_limit"],
        )
    if args.episodes < 1 or args.workers < 2 or not args.time_limit > 0:
        ap.error("--episodes >= 1, --workers >= 2 and --time-limit > 0")
    world = Path(args.world)
    if not world.is_file():
        world = data_dir("worlds") / f"{args.world}.yaml"
    if not world.is_file():
        ap.error(f"no world {args.world!r} (a path, or one of worlds/*.yaml by name)")
    use_dask = not args.no_dask
    if use_dask:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            print('bench_throughput: no Dask (pip install "ace-bt[dask]"): pool only')
            use_dask = False
    if args.out:
        root = Path(args.out)
        if root.exists() and any(root.iterdir()):
            ap.error(f"--out {root} is not empty: give a new folder (nothing is overwritten)")
        root.mkdir(parents=True, exist_ok=True)
        return measure(root, world, args, use_dask)
    with tempfile.TemporaryDirectory(prefix="ace-bt-throughput-") as tmp:
        return measure(Path(tmp), world, args, use_dask)


def measure(root: Path, world: Path, args: argparse.Namespace, use_dask: bool) -> int:
    start_line, start_load = machine_line("at start")
    print(
        f"throughput: {args.episodes} episodes per sweep (the course on {world.stem}, seeds "
        f"1-{args.episodes}, {args.time_limit:g} simulated s each){' [quick]' * args.quick}"
    )
    print(start_line)
    if start_load > LOAD_WARNING:
        print(
            f"WARNING: load average {start_load:.2f} > {LOAD_WARNING} at start: other work "
            "shares the cores, so the ratio and the overhead are not the machine's"
        )
    if args.workers > (os.cpu_count() or 1):
        print(f"WARNING: {args.workers} workers on {os.cpu_count()} cores")
    experiment = write_experiment(root, world, args.episodes, args.time_limit)
    if not args.no_warm_up:
        warm = warm_up(experiment, root / "warm-up", args.episode_timeout)
        print(f"warm-up episode: {warm:.1f} s (not in the figures)")
    timings: dict[tuple[str, int], Timing] = {}
    cluster: dict[int, tuple[float, float]] = {}
    for w in (1, args.workers):
        timings["pool", w] = timed_sweep(
            experiment, root / f"pool-{w}", "pool", w, args.episode_timeout
        )
        if use_dask:
            with own_environ():
                cluster[w] = cluster_cost(w)
            with own_environ():
                timings["dask", w] = timed_sweep(
                    experiment, root / f"dask-{w}", "dask", w, args.episode_timeout
                )
    order = [timings[k] for k in sorted(timings, key=lambda k: (k[0] != "pool", k[1]))]
    print()
    print("\n".join(table(order)))
    print("(own s: the episodes' own wall times (results.csv wall_time_s) summed, and per")
    print(" episode; outside s/ep: worker-seconds per episode outside them — the child's start,")
    print(" imports, set-up, outputs, scheduling, the report, a worker idle at the tail)")
    if use_dask:
        print(blas_line())
    print("\n".join(outcome_lines(order, args.time_limit)))
    print()
    print("goals:")
    print("\n".join(goal_lines(timings, args.workers, cluster)))
    if any(t.failed for t in order):
        print("WARNING: some episodes failed (error or timeout): the figures are suspect")
    print()
    print(start_line)
    print(machine_line("at end")[0])
    if args.out:
        print(f"sweeps kept in {root}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
