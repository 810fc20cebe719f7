"""Sweeps: an experiment's variants × seeds × worlds in parallel, results.csv, comparison plots.

What it is: :func:`run_sweep` (a process pool, or a Dask cluster with ``dask=ADDRESS|local``,
the optional ``dask`` extra), which appends one row to ``results.csv`` as each episode
finishes, so an interrupted sweep keeps its rows and ``resume=True`` skips them; and
:func:`report`, the table and ``comparison.png`` of a results.csv (``ace-bt report``). What it
is not: the episode runner (each job calls :func:`ace_bt.runner.episode.run_episode`).

Each episode writes its own outputs to ``<out>/<variant>/<world>/seed<N>/``.
"""

from __future__ import annotations

import csv
import math
import os
import sys
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ace_bt.errors import InputError
from ace_bt.runner.summary import SUMMARY_FIELDS

KEY_COLUMNS = ("variant", "world", "seed")
METRIC_COLUMNS = SUMMARY_FIELDS
"""One column per SPEC summary field, in summary.json's order."""
COLUMNS = (*KEY_COLUMNS, *METRIC_COLUMNS, "out_dir")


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
                folder = out / variant / world.label / f"seed{seed}"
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
    for col in METRIC_COLUMNS:
        value = summary.get(col)
        row[col] = ";".join(value) if isinstance(value, list) else value
    row["out_dir"] = job.out_dir
    return row


def _done_keys(csv_path: Path) -> set[tuple[str, str, str]]:
    if not csv_path.is_file():
        return set()
    with open(csv_path, newline="", encoding="utf-8") as fh:
        return {(r["variant"], r["world"], r["seed"]) for r in csv.DictReader(fh)}


class _CsvAppender:
    def __init__(self, path: Path, fresh: bool) -> None:
        new = fresh or not path.is_file()
        self.fh = open(path, "w" if new else "a", newline="", encoding="utf-8")  # noqa: SIM115
        self.writer = csv.DictWriter(self.fh, fieldnames=COLUMNS)
        if new:
            self.writer.writeheader()
            self.fh.flush()

    def add(self, row: dict[str, Any]) -> None:
        self.writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in COLUMNS})
        self.fh.flush()

    def close(self) -> None:
        self.fh.close()


def _dask_results(jobs: list[Job], address: str, workers: int | None) -> Iterable[dict[str, Any]]:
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
        futures = client.map(run_job, jobs, pure=False)
        for future in dask_completed(futures):
            yield future.result()
    finally:
        client.close()


def _pool_results(jobs: list[Job], workers: int | None) -> Iterable[dict[str, Any]]:
    if workers == 1:
        for job in jobs:
            yield run_job(job)
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_job, job) for job in jobs]
        for future in as_completed(futures):
            yield future.result()


def run_sweep(
    experiment_path: str | Path,
    *,
    out: Path | None = None,
    workers: int | None = None,
    dask: str | None = None,
    resume: bool = False,
    time_limit_s: float | None = None,
) -> list[dict[str, Any]]:
    """Run every job of an experiment; returns the rows written by this call.

    Raises:
        InputError: a bad experiment (nothing runs), or Dask missing.
    """
    from ace_bt.experiment import load_experiment

    exp = load_experiment(experiment_path)
    out = out or Path("sweeps") / exp.name
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "results.csv"
    jobs = plan_jobs(experiment_path, out, time_limit_s)
    done = _done_keys(csv_path) if resume else set()
    pending = [j for j in jobs if j.key not in done]
    appender = _CsvAppender(csv_path, fresh=not resume)
    rows = []
    try:
        results = _dask_results(pending, dask, workers) if dask else _pool_results(pending, workers)
        if sys.stderr.isatty():
            from tqdm import tqdm

            results = tqdm(results, total=len(pending), unit="episode", file=sys.stderr)
        for row in results:
            appender.add(row)
            rows.append(row)
    finally:
        appender.close()
    if _done_keys(csv_path):
        report(csv_path)
    return rows


# ============================================================================ report ==


def _num(value: str) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _mean(values: list[float | None]) -> float | None:
    xs = [v for v in values if v is not None]
    return sum(xs) / len(xs) if xs else None


TABLE = (
    ("success", "success"),
    ("sim_time_s", "sim s"),
    ("path_length_m", "path m"),
    ("collisions", "collisions"),
    ("slam_ate_m", "ATE m"),
    ("map_agreement", "agreement"),
    ("map_iou", "IoU"),
)


def report(csv_path: str | Path) -> str:
    """A per-variant table (means over worlds and seeds) and ``comparison.png`` beside the
    CSV; returns the table as text."""
    path = Path(csv_path)
    if not path.is_file():
        raise InputError("no such file", str(path))
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows or "variant" not in rows[0]:
        raise InputError(
            "not a results.csv of ace-bt sweep (no rows or no 'variant' column)", str(path)
        )
    variants: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        variants.setdefault(r["variant"], []).append(r)
    stats: dict[str, dict[str, float | None]] = {}
    for name, rs in variants.items():
        stats[name] = {"n": float(len(rs))}
        for col, _ in TABLE:
            if col == "success":
                stats[name][col] = _mean([1.0 if r[col] == "True" else 0.0 for r in rs])
            else:
                stats[name][col] = _mean([_num(r[col]) for r in rs])
    header = f"{'variant':<18}{'n':>4}" + "".join(f"{label:>12}" for _, label in TABLE)
    lines = [header, "-" * len(header)]
    for name, st in stats.items():
        cells = "".join(f"{'-':>12}" if st[c] is None else f"{st[c]:>12.3f}" for c, _ in TABLE)
        lines.append(f"{name:<18}{int(st['n'] or 0):>4}{cells}")
    _plot(stats, path.parent / "comparison.png")
    return "\n".join(lines)


def _plot(stats: dict[str, dict[str, float | None]], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    names = list(stats)
    fig, axes = plt.subplots(1, len(TABLE), figsize=(2.6 * len(TABLE), 3.2), dpi=100)
    try:
        for ax, (col, label) in zip(axes, TABLE, strict=True):
            values = [stats[n][col] or 0.0 for n in names]
            ax.bar(range(len(names)), values, color="tab:blue")
            ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=7)
            ax.set_title(label, fontsize=9)
        fig.tight_layout()
        fig.savefig(png)
    finally:
        plt.close(fig)
