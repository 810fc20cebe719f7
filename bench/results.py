"""Regenerate the committed results pages, docs/results/<page>.md, unattended, outside CI.

What it runs: for each page (planners, slam, traversability) the page's variants on two sets
of worlds, each set through ``ace-bt sweep`` (:func:`ace_bt.sweep.run_sweep`: rows land in
results.csv as episodes finish, and a rerun resumes: rows already there are kept):

* **shipped** — the worlds of ``experiments/shipped_course.yaml`` (munich_mini, narrow; its
  seeds), which the defaults were tuned on;
* **unseen** — the first ``--cities`` held-out cities of ``experiments/unseen.yaml`` (seeds
  100000-100019, one episode seed each), never tuned on.

Worlds, seeds, time limit and base parameters come from those two files; the variants from
the experiment each page names (``experiments/unseen.yaml`` for the planners,
``experiments/slam.yaml``, ``experiments/traversability.yaml``), so a page compares exactly
what those files define and nothing is restated here.

What it writes: per page, ``docs/results/<page>.md`` — the command that regenerates it, the
commit(s) that produced its rows, its wall time, a paragraph of findings generated from the
numbers (best and worst variant, whether their 95% Wilson intervals overlap) and a fixed one
on what the page does not show, then per set the page's table and plot (from
:mod:`ace_bt.report`; the PNG beside the page), every metric, every episode (bench_unseen's
lines) and the experiment that ran — plus ``docs/results/README.md``, the index. Sweep
folders go to ``--out`` (not committed).

What it is not: CI (a full regeneration is ~240 episodes: hours on two cores) or a
statistics package (intervals on success rates only).

    .venv/bin/python bench/results.py                       # every page, 10 held-out cities
    .venv/bin/python bench/results.py --pages slam --cities 20
    .venv/bin/python bench/results.py --pages traversability --quick   # machinery check
    .venv/bin/python bench/results.py --write-only          # pages from the CSVs already there
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = ROOT / "experiments"
SCRIPT = "bench/results.py"

SETS = {"shipped": "shipped_course.yaml", "unseen": "unseen.yaml"}
"""Set name → the experiment file its worlds, seeds, time limit and base params come from."""
SET_TITLES = {"shipped": "Shipped worlds", "unseen": "Held-out cities"}
MAX_CITIES = 20
QUICK_TIME_LIMIT_S = 60.0
_STAMP = "%Y-%m-%d %H:%M UTC"  # how the invocation logs and the pages write a time


@dataclass(frozen=True)
class Page:
    """One results page: which variants it compares and how it reads the numbers."""

    name: str
    title: str
    source: str  # the experiment file (under experiments/) defining the variants
    variants: tuple[str, ...]  # their names there, in the page's order
    metrics: tuple[str, ...]  # the page's table and plot, after success
    better: Mapping[str, str]  # metric → "higher" / "lower", for the findings
    what: str  # what the page compares
    not_shown: str  # what it does not show (fixed text)
    rename: Mapping[str, str] = field(default_factory=dict)  # source name → page name


COMMON_LIMITS = (
    "Every episode is the course (the `course.yaml` tree), not the mission; one episode seed "
    "per held-out city, and outcomes are chaotic (a rounding change reshuffles trajectories), "
    "so judge the distribution, not a city. The interval is on the success rate only; a "
    "metric's ± is its spread over episodes, not an interval on its mean. Success is judged on "
    "the truth (goal_distance_m ≤ 1 m)."
)

PAGES: dict[str, Page] = {
    p.name: p
    for p in (
        Page(
            name="planners",
            title="Global planners with dynamic_window",
            source="unseen.yaml",
            variants=("defaults", "diffusion", "grid-astar"),
            rename={"defaults": "visibility-voronoi"},
            metrics=(
                "path_length_m",
                "min_clearance_m",
                "collisions",
                "goal_distance_m",
                "sim_time_s",
                "stage_ms.planner",
            ),
            better={
                "min_clearance_m": "higher",
                "collisions": "lower",
                "goal_distance_m": "lower",
                "path_length_m": "lower",
            },
            what=(
                "visibility_voronoi (on the extended_voronoi roadmap: SPEC's default), diffusion "
                "and grid_astar (`clearance_weight: 1.0`), each followed by dynamic_window, on "
                "SPEC's default perception (rbpf_grid, ace_neighbours, ace_max, "
                "nearest_neighbour): the variants of experiments/unseen.yaml, where "
                "visibility-voronoi is called `defaults`."
            ),
            not_shown=(
                "The planners are judged through the whole stack: a SLAM divergence or a "
                "traversability miss ends a run whichever planner ran, so a difference here is "
                "the planner's only when the other columns (slam_ate_m, collisions) agree; "
                "experiments/planners.yaml isolates the planner on ground-truth perception. "
                "Planning time per call is in summary.json's `stage_call_ms`, not here."
            ),
        ),
        Page(
            name="slam",
            title="SLAM: rbpf_grid (defaults and coarse), odometry_only, ground_truth",
            source="slam.yaml",
            variants=("rbpf-grid", "rbpf-grid-coarse", "odometry-only", "ground-truth"),
            metrics=(
                "slam_ate_m",
                "map_agreement",
                "map_iou",
                "goal_distance_m",
                "collisions",
                "stage_ms.slam",
            ),
            better={
                "slam_ate_m": "lower",
                "map_agreement": "higher",
                "map_iou": "higher",
                "goal_distance_m": "lower",
            },
            what=(
                "rbpf_grid with its defaults and with the settings it had before 2026-12-14 "
                "(`rbpf-grid-coarse`), odometry_only and the ground_truth oracle (the ceiling), "
                "every other stage at SPEC's default: the variants of experiments/slam.yaml "
                "(not its base stages)."
            ),
            not_shown=(
                "ATE is the RMS over the run the robot drove, and each variant drives its own "
                "run, so a filter that steers the robot into trouble is charged for it; "
                "bench/bench_slam_streams.py replays identical sensor streams for a like-for-"
                "like filter comparison. ground_truth is an oracle (summary.json lists it), "
                "not a method."
            ),
        ),
        Page(
            name="traversability",
            title="Traversability: ace_neighbours vs height_threshold, with and without shaking",
            source="traversability.yaml",
            variants=(
                "ace-neighbours",
                "ace-neighbours-shaking",
                "height-threshold",
                "height-threshold-shaking",
            ),
            metrics=(
                "trav_accuracy.level",
                "trav_accuracy.curb",
                "trav_accuracy.ramp",
                "collisions",
                "min_clearance_m",
                "stage_ms.traversability",
            ),
            better={
                "trav_accuracy.curb": "higher",
                "trav_accuracy.level": "higher",
                "trav_accuracy.ramp": "higher",
                "collisions": "lower",
            },
            what=(
                "ace_neighbours (ALGORITHMS §2) and the naive height_threshold, each with the "
                "LMS400 still and shaken as SPEC models it (experiment key `shaking`), every "
                "other stage at SPEC's default: the variants of "
                "experiments/traversability.yaml. `trav_accuracy` is the share of LMS400 "
                "points classified as the simulator's truth says (level and ramp points "
                "traversable, curb faces not), scored on every second scan."
            ),
            not_shown=(
                "trav_accuracy scores the points each variant's own run saw, so runs that end "
                "early or stand at a curb weigh differently; points within 3 cm of a curb's "
                "edge, on other levels and on obstacles are not scored, and neither is the "
                "counting grid g^t the planner uses. The per-scan shaking jitter (0.05°) is "
                "not in the labels (about 2.5 mm of height)."
            ),
        ),
    )
}


# ====================================================================== experiments ==


def page_experiment(
    page: Page,
    set_name: str,
    *,
    cities: int = 10,
    shipped_seeds: int | None = None,
    quick: bool = False,
    time_limit_s: float | None = None,
) -> dict[str, Any]:
    """The experiment (a YAML-ready dict) one set of one page runs (module docstring)."""
    import yaml

    base = yaml.safe_load((EXPERIMENTS / SETS[set_name]).read_text(encoding="utf-8"))
    source = yaml.safe_load((EXPERIMENTS / page.source).read_text(encoding="utf-8"))
    by_name = {v["name"]: v for v in source["variants"]}
    variants = []
    for name in page.variants:
        v = dict(by_name[name])  # KeyError: the page names a variant its file lacks
        v["name"] = page.rename.get(name, name)
        variants.append(v)
    worlds = base["world"] if isinstance(base["world"], list) else [base["world"]]
    worlds = [w if isinstance(w, dict) else str((EXPERIMENTS / w).resolve()) for w in worlds]
    seeds = list(base.get("seeds", [0]))
    if set_name == "unseen":
        worlds = worlds[:cities]
    elif shipped_seeds is not None:
        seeds = seeds[:shipped_seeds]
    if quick:
        worlds, seeds = worlds[:1], seeds[:1]
    limit = time_limit_s or (QUICK_TIME_LIMIT_S if quick else base.get("time_limit_s", 900))
    return {
        "experiment": f"results-{page.name}-{set_name}",
        "description": f"{SCRIPT}: page {page.name}, set {set_name} (from {SETS[set_name]} "
        f"and the variants of {page.source}).",
        "world": worlds,
        "seeds": seeds,
        "course": True,
        "time_limit_s": limit,
        "params": base.get("params") or {},
        "variants": variants,
    }


def git_commit(root: Path = ROOT) -> str:
    """The checkout's short commit, with ``+dirty`` when tracked files other than the
    pages (docs/results/) changed."""
    try:
        head = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            # the pages themselves are what a run rewrites: they do not make the code dirty
            [
                *("git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"),
                *("--", ".", ":!docs/results"),
            ],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


@dataclass
class SetRun:
    """One set's sweep folder: its results.csv and the invocations that filled it."""

    name: str
    folder: Path
    runs: list[dict[str, Any]] = field(default_factory=list)

    @property
    def csv(self) -> Path:
        return self.folder / "results.csv"

    @property
    def log(self) -> Path:
        return self.folder / "runs.json"

    def load(self) -> SetRun:
        if self.log.is_file():
            self.runs = json.loads(self.log.read_text(encoding="utf-8"))
        return self

    def record(self, **run: Any) -> None:
        self.runs.append(run)
        self.log.write_text(json.dumps(self.runs, indent=1) + "\n", encoding="utf-8")


def variant_config(experiment: Mapping[str, Any], variant: Mapping[str, Any]) -> str:
    """What decides a variant's episodes, canonically (JSON): every stage's plugin (defaults
    filled in), the merged parameters, the shaking and the time limit. Two variants with the
    same config give the same rows for the same world and seed (names only label them)."""
    from ace_bt.stages import DEFAULT_PLUGINS

    stages = {**DEFAULT_PLUGINS, **(experiment.get("stages") or {})}
    stages.update(variant.get("stages") or {})
    params = {k: dict(v or {}) for k, v in (experiment.get("params") or {}).items()}
    for key, value in (variant.get("params") or {}).items():
        params.setdefault(key, {}).update(value or {})
    shaking = variant.get("shaking", experiment.get("shaking", False))
    return json.dumps(
        [stages, params, bool(shaking), experiment.get("time_limit_s")], sort_keys=True
    )


def share_rows(
    page: Page, set_name: str, out: Path, experiment: Mapping[str, Any], commit: str
) -> int:
    """Copy into this set's results.csv the rows other pages already ran with an identical
    variant config (:func:`variant_config`) on the same world and seed — SPEC's defaults are
    a variant of every page — renamed to this page's variant; only from a set whose every
    sweep ran at ``commit`` (clean), so a page never mixes in rows of other code. Failed rows
    (errors, timeouts) are not shared. Returns how many rows were copied."""
    import yaml

    from ace_bt.report import read_results
    from ace_bt.sweep import COLUMNS

    mine = {variant_config(experiment, v): v["name"] for v in experiment["variants"]}
    csv_path = out / page.name / set_name / "results.csv"
    have = {(r["variant"], r["world"], r["seed"]) for r in _rows(csv_path)}
    borrowed = []
    for other in PAGES:
        folder = out / other / set_name
        if other == page.name or not (folder / "experiment.yaml").is_file():
            continue
        commits = {r["commit"] for r in SetRun(set_name, folder).load().runs}
        if commits != {commit} or commit.endswith("+dirty") or commit == "unknown":
            continue
        theirs = yaml.safe_load((folder / "experiment.yaml").read_text(encoding="utf-8"))
        if (theirs.get("world"), theirs.get("seeds")) != (
            experiment.get("world"),
            experiment.get("seeds"),
        ):
            continue
        names = {v["name"]: mine.get(variant_config(theirs, v)) for v in theirs["variants"]}
        for row in (
            read_results(folder / "results.csv") if (folder / "results.csv").is_file() else []
        ):
            name = names.get(row["variant"])
            key = (name, row["world"], row["seed"])
            reason = row.get("reason") or ""
            if name and key not in have and not reason.startswith(("error", "timeout")):
                borrowed.append({**row, "variant": name})
                have.add(key)
    if borrowed:
        import csv

        new = not csv_path.is_file()
        csv_path.parent.mkdir(parents=True, exist_ok=True)
        with open(csv_path, "a", newline="", encoding="utf-8") as fh:
            writer = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
            if new:
                writer.writeheader()
            writer.writerows(borrowed)
    return len(borrowed)


def run_set(
    page: Page,
    set_name: str,
    out: Path,
    *,
    experiment: dict[str, Any],
    workers: int,
    fresh: bool,
    retry: Sequence[str],
    episode_timeout_s: float | None,
    options: Mapping[str, Any] | None = None,
) -> SetRun:
    """Sweep one set (resuming what its folder holds unless ``fresh``); log the invocation,
    with the page ``options`` it was made with (:func:`page_command`'s keywords), so that
    ``--write-only`` later prints the command that made the rows."""
    import yaml

    from ace_bt.sweep import run_sweep

    folder = out / page.name / set_name
    folder.mkdir(parents=True, exist_ok=True)
    exp_path = folder / "experiment.yaml"
    exp_path.write_text(yaml.safe_dump(experiment, sort_keys=False), encoding="utf-8")
    sr = SetRun(set_name, folder)
    if fresh:
        for stale in (sr.csv, sr.log):
            stale.unlink(missing_ok=True)
    sr.load()
    commit = git_commit()  # the code the episodes start from
    shared = share_rows(page, set_name, out, experiment, commit)
    print(
        f"results: {page.name} / {set_name} -> {sr.csv}"
        + (f" ({shared} rows shared from other pages)" if shared else ""),
        file=sys.stderr,
    )
    started = datetime.now(timezone.utc).strftime(_STAMP)
    t0 = time.monotonic()
    result = run_sweep(
        exp_path,
        out=folder,
        workers=workers,
        resume=True,
        retry=retry,
        episode_timeout_s=episode_timeout_s,
    )
    sr.record(
        commit=commit,
        started=started,
        wall_s=round(time.monotonic() - t0, 1),
        episodes=len(result.rows),
        shared=shared,
        workers=workers,
        **({"options": dict(options)} if options is not None else {}),
    )
    return sr


def recorded_options(sets: Mapping[str, SetRun]) -> dict[str, Any] | None:
    """The page options of the newest invocation that recorded them (logs written before
    2026-12-25 did not), or None."""
    runs = [r for sr in sets.values() for r in sr.runs if "options" in r]
    return dict(max(runs, key=lambda r: r["started"])["options"]) if runs else None


# ============================================================================= pages ==


def _ended(run: Mapping[str, Any]) -> str:
    """When a recorded sweep ended: its start plus its wall time (the logs keep both)."""
    start = datetime.strptime(run["started"], _STAMP).replace(tzinfo=timezone.utc)
    return (start + timedelta(seconds=float(run["wall_s"]))).strftime(_STAMP)


def _rows(csv_path: Path) -> list[dict[str, str]]:
    from ace_bt.report import read_results

    return read_results(csv_path) if csv_path.is_file() else []


def _duration(seconds: float) -> str:
    minutes = seconds / 60.0
    if minutes < 90:
        return f"{minutes:.1f} min"
    return f"{minutes / 60.0:.1f} h"


def _success_finding(groups: list[Any]) -> str:
    if len(groups) < 2:
        g = groups[0]
        return f"{g.label} succeeds in {g.success_text()}."
    ranked = sorted(groups, key=lambda g: g.success_rate)
    worst, best = ranked[0], ranked[-1]
    if best.success_rate == worst.success_rate:
        return f"every variant has the same success rate ({best.successes}/{best.n} each)."
    overlap = best.success_interval[0] <= worst.success_interval[1]
    verdict = (
        "their 95% intervals overlap, so these runs do not tell them apart"
        if overlap
        else "their 95% intervals do not overlap"
    )
    return (
        f"most successes: {best.label}, {best.success_text()}; fewest: {worst.label}, "
        f"{worst.success_text()} — {verdict}."
    )


def _metric_finding(groups: list[Any], metric: str, better: str) -> str | None:
    from ace_bt.report import unit_of

    have = [g for g in groups if metric in g.metrics]
    if len(have) < 2:
        return None
    ranked = sorted(have, key=lambda g: g.metrics[metric].mean, reverse=better == "higher")
    best, worst = ranked[0], ranked[-1]
    b, w = best.metrics[metric], worst.metrics[metric]
    unit = unit_of(metric)
    unit = f" {unit}" if unit and unit != "fraction" else ""
    if b.mean == w.mean:
        which = "every variant" if len(have) == len(groups) else f"the {len(have)} that report it"
        return f"`{metric}`: the same mean in {which} ({b.mean:.3g}{unit})."
    apart = abs(b.mean - w.mean) > b.std + w.std
    spread = "apart by more than their spreads" if apart else "within their spreads"
    if min(b.n, w.n) < 2:
        spread = "too few episodes for a spread"
    return (
        f"`{metric}` ({better} is better): best {best.label} {b.text()}{unit}, worst "
        f"{worst.label} {w.text()}{unit} ({spread})."
    )


def findings(page: Page, sets: Mapping[str, list[dict[str, str]]]) -> list[str]:
    """The generated "what it shows" bullets, one set at a time, then the sets compared."""
    from ace_bt.report import group_rows

    out = []
    for set_name, rows in sets.items():
        if not rows:
            continue
        groups = group_rows(rows, by_world=False)
        parts = [_success_finding(groups)]
        for metric, better in page.better.items():
            text = _metric_finding(groups, metric, better)
            if text:
                parts.append(text)
        out.append(f"- **{SET_TITLES[set_name]}**: " + " ".join(parts))
    if all(sets.get(s) for s in SETS):
        pairs = {s: {g.label: g for g in group_rows(sets[s], by_world=False)} for s in SETS}
        both = [v for v in pairs["shipped"] if v in pairs["unseen"]]
        text = "; ".join(
            f"{v} {pairs['shipped'][v].successes}/{pairs['shipped'][v].n} vs "
            f"{pairs['unseen'][v].successes}/{pairs['unseen'][v].n}"
            for v in both
        )
        if text:
            out.append(f"- **Shipped vs held out** (successes): {text}.")
    return out


def _set_heading(set_name: str, rows: list[dict[str, str]]) -> str:
    worlds = sorted({r["world"] for r in rows})
    seeds = sorted({int(r["seed"]) for r in rows if r["seed"].lstrip("-").isdigit()})
    seed_text = ", ".join(map(str, seeds)) if len(seeds) < 4 else f"{seeds[0]}–{seeds[-1]}"
    return (
        f"{SET_TITLES[set_name]}: {len(worlds)} world{'s' * (len(worlds) != 1)} "
        f"({', '.join(worlds) if len(worlds) <= 3 else worlds[0] + ' … ' + worlds[-1]}), "
        f"seed{'s' * (len(seeds) != 1)} {seed_text}, {len(rows)} episodes"
    )


def _set_section(
    page: Page, set_name: str, rows: list[dict[str, str]], docs: Path, experiment: str | None
) -> list[str]:
    from bench_unseen import city_lines

    from ace_bt.report import group_rows, markdown_table, metric_columns, plot_groups

    groups = group_rows(rows, by_world=False)
    columns = [c for c in page.metrics if c in metric_columns(rows)]
    png = docs / f"{page.name}-{set_name}.png"
    plot_groups(groups, columns, png, f"{page.name}: {SET_TITLES[set_name].lower()}")
    lines = [
        f"## {_set_heading(set_name, rows)}",
        "",
        f"![{page.name}, {SET_TITLES[set_name].lower()}: success and the page's metrics per "
        f"variant]({png.name})",
        "",
        markdown_table(groups, columns),
        "",
        "<details><summary>Every metric</summary>",
        "",
        markdown_table(groups, metric_columns(rows)),
        "",
        "</details>",
        "",
        "<details><summary>Every episode</summary>",
        "",
    ]
    for g in groups:
        mine = [r for r in rows if r["variant"] == g.label]
        lines += [f"**{g.label}**", "", "```", *city_lines(mine), "```", ""]
    lines += ["</details>", ""]
    if experiment:
        lines += [
            "<details><summary>The experiment that ran (world paths relative to the "
            "checkout's root: saved there, <code>ace-bt sweep FILE</code> runs it)</summary>",
            "",
            "```yaml",
            experiment.replace(f"{ROOT}/", "").rstrip(),
            "```",
            "",
            "</details>",
            "",
        ]
    return lines


def page_command(
    page: str,
    *,
    cities: int,
    quick: bool = False,
    shipped_seeds: int | None = None,
    time_limit_s: float | None = None,
) -> str:
    """The command that regenerates one page as it was made."""
    cmd = f".venv/bin/python {SCRIPT} --pages {page}"
    if quick:
        cmd += " --quick"
    if not quick or cities != 1:
        cmd += f" --cities {cities}"
    if shipped_seeds is not None:
        cmd += f" --shipped-seeds {shipped_seeds}"
    if time_limit_s is not None:
        cmd += f" --time-limit {time_limit_s:g}"
    return cmd


def write_page(
    page: Page, sets: Mapping[str, SetRun], docs: Path, command: str, *, quick: bool = False
) -> Path:
    """docs/<page>.md (and its PNGs) from the sets' results.csv and invocation logs."""
    docs.mkdir(parents=True, exist_ok=True)
    rows = {s: _rows(sr.csv) for s, sr in sets.items()}
    runs = [r for sr in sets.values() for r in sr.runs]
    by_start = sorted(runs, key=lambda r: r["started"])
    commits = list(dict.fromkeys(r["commit"] for r in by_start)) or ["unknown"]
    wall = sum(float(r["wall_s"]) for r in runs)
    own = sum(
        x for rs in rows.values() for r in rs if (x := _float(r.get("wall_time_s"))) is not None
    )
    workers = sorted({int(r["workers"]) for r in runs})
    began = by_start[0]["started"] if by_start else None
    ended = max((_ended(r) for r in runs), default=None)
    counts = ", ".join(f"{SET_TITLES[s].lower()} {len(r)}" for s, r in rows.items())
    lines = [f"# Results: {page.title}", ""]
    if quick:
        lines += [
            "> **Quick run** — a check of the machinery (one shipped world, one held-out city, "
            f"{QUICK_TIME_LIMIT_S:.0f} s simulated time limit), **not** this page's figures. "
            f"Regenerate in full with `.venv/bin/python {SCRIPT} --pages {page.name}`.",
            "",
        ]
    lines += [
        "Regenerate this page (from the checkout's root; rows already in the sweep folders "
        "are kept, `--fresh` starts over):",
        "",
        "```bash",
        command,
        "```",
        "",
        f"- **Produced by** commit {', '.join(f'`{c}`' for c in commits)}"
        + (f", {began}" if began else "")
        + (f" – {ended}" if ended and ended != began else "")
        + f" ({counts} episodes).",
        f"- **Wall time**: {_duration(wall)} in {len(runs)} sweep{'s' * (len(runs) != 1)} "
        f"with {'/'.join(map(str, workers)) or '?'} worker(s); the episodes' own wall time "
        f"sums to {_duration(own)}.",
    ]
    shared = sum(int(r.get("shared", 0)) for r in runs)
    if shared:
        lines.append(
            f"- **Shared rows**: {shared} episodes come from the other pages' sweeps of the "
            "same configuration at the same commit (SPEC's defaults are a variant of every "
            "page), not run again."
        )
    lines += [
        "",
        "## What it compares",
        "",
        page.what,
        "",
        "## What it shows",
        "",
        "*Generated from the numbers by `bench/results.py` (best and worst variant per set; "
        "for success, whether their 95% Wilson intervals overlap).*",
        "",
        *(findings(page, rows) or ["- No rows yet."]),
        "",
        "## What it does not show",
        "",
        page.not_shown,
        COMMON_LIMITS,
        "",
    ]
    for set_name, set_rows in rows.items():
        if set_rows:
            exp = sets[set_name].folder / "experiment.yaml"
            text = exp.read_text(encoding="utf-8") if exp.is_file() else None
            lines += _set_section(page, set_name, set_rows, docs, text)
    path = docs / f"{page.name}.md"
    path.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return path


def _float(value: Any) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def write_index(docs: Path) -> Path:
    """docs/results/README.md: every page there, with its producing line."""
    lines = [
        "# Results",
        "",
        "Comparisons a reader can rerun: each page says the command that regenerates it, the "
        "commit that produced it and its wall time. All of them: "
        f"`.venv/bin/python {SCRIPT}` (hours on two cores; it resumes where it stopped).",
        "",
    ]
    for md in sorted(docs.glob("*.md")):
        if md.name == "README.md":
            continue
        text = md.read_text(encoding="utf-8").splitlines()
        title = text[0].removeprefix("# Results: ") if text else md.stem
        made = next((t for t in text if t.startswith("- **Produced by**")), "")
        quick = " *(quick run, not the figures)*" if any("**Quick run**" in t for t in text) else ""
        lines.append(f"- [{title}]({md.name}){quick} — {made.removeprefix('- ')}")
    path = docs / "README.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


# ============================================================================== main ==


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pages", default=",".join(PAGES), help=f"comma-separated of {list(PAGES)}")
    ap.add_argument("--sets", default=",".join(SETS), help=f"comma-separated of {list(SETS)}")
    ap.add_argument("--cities", type=int, help="held-out cities (1-20; default 10, quick 1)")
    ap.add_argument("--shipped-seeds", type=int, help="first N seeds of the shipped worlds")
    ap.add_argument(
        "--quick",
        action="store_true",
        help=f"one shipped world and seed, one city, {QUICK_TIME_LIMIT_S:.0f} s: a machinery "
        "check (its own --out folder; the page says so)",
    )
    ap.add_argument("--time-limit", type=float, help="simulated seconds per episode (override)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", help="sweep folders (default sweeps/results, sweeps/results-quick)")
    ap.add_argument("--docs", default=str(ROOT / "docs" / "results"), help="pages go here")
    ap.add_argument("--fresh", action="store_true", help="discard the rows already there")
    ap.add_argument("--retry", default="", help="re-run these rows: errors,timeout")
    ap.add_argument("--episode-timeout", type=float, default=3600.0, help="wall s per episode")
    ap.add_argument("--write-only", action="store_true", help="pages from existing CSVs only")
    args = ap.parse_args(argv)
    pages = [p for p in args.pages.split(",") if p]
    sets = [s for s in args.sets.split(",") if s]
    if set(pages) - set(PAGES) or set(sets) - set(SETS):
        ap.error(f"--pages takes {list(PAGES)}, --sets {list(SETS)}")
    cities = args.cities if args.cities is not None else (1 if args.quick else 10)
    if not 1 <= cities <= MAX_CITIES:
        ap.error(f"--cities must be 1-{MAX_CITIES}")
    if args.shipped_seeds is not None and args.shipped_seeds < 1:
        ap.error("--shipped-seeds must be at least 1")
    out = Path(args.out or ("sweeps/results-quick" if args.quick else "sweeps/results"))
    docs = Path(args.docs)
    retry = [r for r in args.retry.split(",") if r]
    options = dict(
        cities=cities,
        quick=args.quick,
        shipped_seeds=args.shipped_seeds,
        time_limit_s=args.time_limit,
    )
    for name in pages:
        page = PAGES[name]
        done: dict[str, SetRun] = {}
        for set_name in sets:
            exp = page_experiment(
                page,
                set_name,
                cities=cities,
                shipped_seeds=args.shipped_seeds,
                quick=args.quick,
                time_limit_s=args.time_limit,
            )
            if args.write_only:
                done[set_name] = SetRun(set_name, out / name / set_name).load()
                continue
            done[set_name] = run_set(
                page,
                set_name,
                out,
                experiment=exp,
                workers=args.workers,
                fresh=args.fresh,
                retry=retry,
                episode_timeout_s=args.episode_timeout,
                options=options,
            )
        made = recorded_options(done) if args.write_only else None
        if made is not None and made != options:
            print(
                f"results: {name}: the page gives the command its rows were made with ({made}), "
                f"not this call's ({options})",
                file=sys.stderr,
            )
        command = page_command(name, **(made or options))
        path = write_page(page, done, docs, command, quick=args.quick)
        print(f"results: wrote {path}", file=sys.stderr)
    print(f"results: wrote {write_index(docs)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench_unseen, beside this file
    raise SystemExit(main())
