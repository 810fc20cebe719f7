"""Sweeps: an experiment's variants × seeds × worlds in parallel, results.csv row by row.

What it is: :func:`run_sweep`, which runs every episode of an experiment on local workers
(``workers``) or a Dask cluster (``dask=ADDRESS|local``, the optional ``dask`` extra) and
appends one row to ``results.csv`` as each episode finishes, so an interrupted sweep keeps
its rows and ``resume=True`` skips them (``retry=("errors", "timeout")`` re-runs those).
Every episode runs in a child process of its own (``python -m ace_bt.sweep --job``) under a
wall-clock limit (``episode_timeout_s``): a hung episode becomes a row with reason
``timeout``, a worker that dies a row with reason ``error: worker died ...`` — never a
stalled or lost sweep. Local workers and Dask run the same child, so they give the same rows
(wall-time fields aside). At the end the report (:mod:`ace_bt.report`) is written beside the
CSV. What it is not: the episode runner (each child calls
:func:`ace_bt.runner.episode.run_episode`) or the report.

Each episode writes its own outputs to ``<out>/<variant>/<world>/seed<N>/``.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ace_bt.errors import InputError
from ace_bt.paths import folder_name
from ace_bt.runner.summary import flat_columns, flatten

KEY_COLUMNS = ("variant", "world", "seed")
METRIC_COLUMNS = flat_columns()
"""One column per summary field, in summary.json's order (``stage_ms.slam``, ... for the
keyed ones)."""
WALL_TIME_COLUMNS = ("wall_time_s", *(c for c in METRIC_COLUMNS if c.startswith("stage_ms.")))
"""Columns that measure wall time: they differ between two runs of the same episode."""
COLUMNS = (*KEY_COLUMNS, *METRIC_COLUMNS, "out_dir")

DEFAULT_EPISODE_TIMEOUT_S = 3600.0
"""Wall-clock seconds one episode may take before it is a ``timeout`` row. A 900 s course
takes 2-4 minutes on one core; an hour leaves room for a loaded machine and long missions."""

RETRYABLE = {"errors": "error", "timeout": "timeout"}
"""``retry`` names → the reason (prefix) of the rows they re-run."""


@dataclass(frozen=True)
class Job:
    """One episode of a sweep."""

    experiment: str
    variant: str
    world_index: int
    world: str
    seed: int
    out_dir: str
    time_limit_s: float | None = None

    @property
    def key(self) -> tuple[str, str, str]:
        """The row key in results.csv."""
        return (self.variant, self.world, str(self.seed))


def plan_jobs(
    experiment_path: str | Path, out: Path, time_limit_s: float | None = None
) -> list[Job]:
    """Every (variant, world, seed) of an experiment, checked up front (InputError)."""
    from ace_bt.experiment import load_experiment
    from ace_bt.plugins import Registry, make_plugin_manager

    exp = load_experiment(experiment_path)
    registry = Registry.collect(make_plugin_manager())
    for name in exp.variant_names():
        exp.selections(registry, name)
    jobs = []
    for variant in exp.variant_names():
        for i, world in enumerate(exp.worlds):
            for seed in exp.seeds:
                folder = out / folder_name(variant) / folder_name(world.label) / f"seed{seed}"
                jobs.append(
                    Job(
                        str(experiment_path),
                        variant,
                        i,
                        world.label,
                        seed,
                        str(folder),
                        time_limit_s,
                    )
                )
    return jobs


def run_job(job: Job) -> dict[str, Any]:
    """Run one job (in a worker process); returns its results.csv row. Never raises."""
    from ace_bt.experiment import load_experiment
    from ace_bt.paths import DEFAULT_TREE, data_dir
    from ace_bt.plugins import Registry, make_observer_manager, make_plugin_manager
    from ace_bt.runner.episode import EpisodeConfig, run_episode
    from ace_bt.tree import load_tree

    row: dict[str, Any] = {"variant": job.variant, "world": job.world, "seed": job.seed}
    try:
        exp = load_experiment(job.experiment)
        pm = make_plugin_manager()
        registry = Registry.collect(pm)
        selections = exp.selections(registry, job.variant)
        world = exp.worlds[job.world_index].load()
        tree_path = data_dir("trees") / ("course.yaml" if exp.course else DEFAULT_TREE)
        tree_path = exp.tree if exp.tree is not None and not exp.course else tree_path
        config = EpisodeConfig(
            world=world,
            selections=selections,
            tree=load_tree(tree_path, registry.behaviours),
            seed=job.seed,
            course=exp.course,
            time_limit_s=job.time_limit_s or exp.time_limit_s or 900.0,
            out_dir=Path(job.out_dir),
            shaking=exp.shaking_for(job.variant),
            progress=False,
            observers=make_observer_manager(),
            meta={
                "experiment": exp.name,
                "variant": job.variant,
                "world": world.name,
                "goal": world.goal_name,
            },
        )
        summary = run_episode(config).summary
    except Exception as exc:  # a crashed job is a row, not a crashed sweep
        summary = {"success": False, "reason": f"error: {type(exc).__name__}: {exc}"}
    for col, value in flatten(summary).items():
        row[col] = ";".join(value) if isinstance(value, list) else value
    row["out_dir"] = job.out_dir
    return row


def _failure_row(job: Job, reason: str, wall_time_s: float | None = None) -> dict[str, Any]:
    row: dict[str, Any] = {"variant": job.variant, "world": job.world, "seed": job.seed}
    row.update(success=False, reason=reason, wall_time_s=wall_time_s, out_dir=job.out_dir)
    return row


_ONE_THREAD = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Thread pools of numpy's BLAS and OpenMP: one each per episode child."""


_NANNY_ONLY = ("MALLOC_TRIM_THRESHOLD_",)
"""Set by a Dask nanny (``distributed.nanny.pre-spawn-environ``, 65536) for its workers'
memory reporting; an episode child never gets it: glibc then hands freed memory back at once,
and numpy's many temporaries make an episode 34 % slower (munich_mini course, 120 s: 37.5 s
wall, 1.3 s system time without; 50.4 s, 13.9 s with)."""


def episode_env(environ: Mapping[str, str]) -> dict[str, str]:
    """The environment an episode's child runs in: the sweep's, with one BLAS/OpenMP thread
    unless the user set a number, and without a Dask nanny's malloc trimming (``_NANNY_ONLY``).
    A sweep already runs one episode per worker and core, so more threads only contend; and a
    Dask nanny writes both into the processes it starts, so without this the pool and Dask
    would run episodes differently."""
    env = {k: v for k, v in environ.items() if k not in _NANNY_ONLY}
    for name in _ONE_THREAD:
        env.setdefault(name, "1")
    return env


def run_job_isolated(job: Job, timeout_s: float | None) -> dict[str, Any]:
    """Run one job in a child process under a wall-clock limit; returns its row, never raises.

    The child (``python -m ace_bt.sweep --job JSON --row FILE``) writes its row to a file;
    a child still running after ``timeout_s`` is killed (reason ``timeout``), one that exits
    without a row is a dead worker (reason ``error: worker died ...``, its last stderr line).
    """
    with tempfile.TemporaryDirectory(prefix="ace-bt-job-") as tmp:
        row_file = Path(tmp) / "row.json"
        cmd = [sys.executable, "-m", "ace_bt.sweep", "--job", json.dumps(dataclasses.asdict(job))]
        cmd += ["--row", str(row_file), "--parent", str(os.getpid())]
        try:
            proc = subprocess.run(
                cmd,
                capture_output=True,
                text=True,
                timeout=timeout_s,
                check=False,
                env=episode_env(os.environ),
            )
        except subprocess.TimeoutExpired:
            return _failure_row(job, "timeout", timeout_s)
        if proc.returncode == 0 and row_file.is_file():
            return json.loads(row_file.read_text(encoding="utf-8"))
        last = (proc.stderr.strip().splitlines() or ["no output"])[-1][:300]
        return _failure_row(job, f"error: worker died (exit {proc.returncode}): {last}")


def _done_rows(csv_path: Path) -> list[dict[str, str]]:
    if not csv_path.is_file():
        return []
    with open(csv_path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _row_key(row: dict[str, Any]) -> tuple[str, str, str]:
    return (str(row["variant"]), str(row["world"]), str(row["seed"]))


def _retried(row: dict[str, str], retry: Iterable[str]) -> bool:
    reason = row.get("reason") or ""
    return any(reason.startswith(RETRYABLE[r]) for r in retry)


class _CsvAppender:
    """results.csv, one row written and flushed as each episode finishes."""

    def __init__(self, path: Path, keep: list[dict[str, str]] | None) -> None:
        """``keep``: rows to start from (the file is rewritten with them); None: append."""
        if keep is not None or not path.is_file():
            tmp = path.with_suffix(".csv.tmp")
            with open(tmp, "w", newline="", encoding="utf-8") as fh:
                writer = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
                writer.writeheader()
                writer.writerows(keep or [])
            os.replace(tmp, path)
        self.fh = open(path, "a", newline="", encoding="utf-8")  # noqa: SIM115
        self.writer = csv.DictWriter(self.fh, fieldnames=COLUMNS, extrasaction="ignore")

    def add(self, row: dict[str, Any]) -> None:
        self.writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in COLUMNS})
        self.fh.flush()

    def close(self) -> None:
        self.fh.close()


def _dask_results(
    jobs: list[Job], address: str, workers: int | None, timeout_s: float | None
) -> Iterable[dict[str, Any]]:
    try:
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed
    except ImportError:
        raise InputError('--dask needs Dask distributed: pip install "ace-bt[dask]"') from None
    if address == "local":
        client = Client(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1)
    else:
        client = Client(address)
    try:
        futures = client.map(run_job_isolated, jobs, timeout_s=timeout_s, pure=False)
        for future in dask_completed(futures):
            yield future.result()
    finally:
        client.close()


def _local_results(
    jobs: list[Job], workers: int | None, timeout_s: float | None
) -> Iterable[dict[str, Any]]:
    # threads only wait: each episode runs in its own child process
    pool = ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1)
    try:
        futures = [pool.submit(run_job_isolated, job, timeout_s) for job in jobs]
        for future in as_completed(futures):
            yield future.result()
    finally:
        # an interrupted sweep starts no further episode (the running ones end with it)
        pool.shutdown(wait=True, cancel_futures=True)


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did and wrote."""

    rows: list[dict[str, Any]]  # the rows this call ran
    skipped: int  # rows already in results.csv, kept
    csv_path: Path
    report: Any  # ace_bt.report.Report, or None when results.csv has no rows


def run_sweep(
    experiment_path: str | Path,
    *,
    out: Path | None = None,
    workers: int | None = None,
    dask: str | None = None,
    resume: bool = False,
    retry: Iterable[str] = (),
    time_limit_s: float | None = None,
    episode_timeout_s: float | None = DEFAULT_EPISODE_TIMEOUT_S,
) -> SweepResult:
    """Run every job of an experiment (see the module docstring).

    Raises:
        InputError: a bad experiment or option (nothing runs), or Dask missing.
    """
    from ace_bt.experiment import load_experiment
    from ace_bt.report import write_report

    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    if time_limit_s is not None and not 0 < time_limit_s < float("inf"):
        raise InputError(f"--time-limit must be a positive number of seconds, got {time_limit_s}")
    if episode_timeout_s is not None and not episode_timeout_s > 0:
        raise InputError(f"--episode-timeout must be positive, got {episode_timeout_s}")
    unknown = set(retry) - set(RETRYABLE)
    if unknown:
        raise InputError(f"--retry takes {', '.join(RETRYABLE)}; got {', '.join(sorted(unknown))}")
    exp = load_experiment(experiment_path)
    out = out or Path("sweeps") / folder_name(exp.name)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "results.csv"
    jobs = plan_jobs(experiment_path, out, time_limit_s)
    kept = [r for r in _done_rows(csv_path) if not _retried(r, retry)] if resume else []
    done = {_row_key(r) for r in kept}
    pending = [j for j in jobs if j.key not in done]
    appender = _CsvAppender(csv_path, keep=kept if resume else [])
    rows = []
    try:
        if dask:
            results = _dask_results(pending, dask, workers, episode_timeout_s)
        else:
            results = _local_results(pending, workers, episode_timeout_s)
        if sys.stderr.isatty():
            from tqdm import tqdm

            results = tqdm(results, total=len(pending), unit="episode", file=sys.stderr)
        for row in results:
            appender.add(row)
            rows.append(row)
    finally:
        appender.close()
    report = write_report(csv_path, title=f"{exp.name}") if _done_rows(csv_path) else None
    return SweepResult(rows, len(kept), csv_path, report)


PARENT_POLL_S = 1.0
"""How often an episode's child process checks that its sweep still runs."""


def watch_parent(parent_pid: int, poll_s: float = PARENT_POLL_S) -> threading.Thread:
    """End this process as soon as ``parent_pid`` is no longer its parent.

    A sweep killed by a signal it cannot handle (``kill PID``: SIGTERM ends Python at once)
    leaves its children running: orphans that burn the cores for hours and write rows nobody
    reads. Each child therefore polls for its parent (a daemon thread; it reads the clock only
    to sleep, never to decide anything about the episode) and exits with status 3 when it is
    gone. Ctrl-C reaches the whole process group and needs none of this.
    """

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(poll_s)
        os._exit(3)

    thread = threading.Thread(target=watch, name="ace-bt-parent-watch", daemon=True)
    thread.start()
    return thread


def _child(argv: list[str]) -> int:
    """``python -m ace_bt.sweep --job JSON --row FILE``: one episode, its row to FILE."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m ace_bt.sweep")
    ap.add_argument("--job", required=True, help="the Job as JSON")
    ap.add_argument("--row", required=True, help="where to write the row (JSON)")
    ap.add_argument("--parent", type=int, help="end when this process (the sweep) is gone")
    args = ap.parse_args(argv)
    if args.parent is not None:
        watch_parent(args.parent)
    row = run_job(Job(**json.loads(args.job)))
    Path(args.row).write_text(json.dumps(row), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(_child(sys.argv[1:]))
