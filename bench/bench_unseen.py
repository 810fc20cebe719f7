"""The held-out check: the course in 20 generated cities the defaults were never tuned on,
beside the shipped worlds they were tuned on, judged on the truth.

What it runs: ``experiments/unseen.yaml`` (the generated cities of seeds 100000-100019, the
generator's defaults, time limit 900 s) and ``experiments/shipped_course.yaml`` (munich_mini
and narrow, seeds 1-6), each with three variants: ``defaults`` (SPEC's default plugins, whose
planner is visibility_voronoi), ``diffusion`` and ``grid-astar``. Both go through
``ace-bt sweep`` (:func:`ace_bt.sweep.run_sweep`), so rows land in ``results.csv`` as
episodes finish and ``--resume`` picks an interrupted run up. Every seed is reported: a city
the generator cannot make is a failed row (reason ``error: ...``), never dropped.

What it prints: per variant, one line per city (truth-checked success, reason, collisions,
least clearance, slam_ate_m, map_agreement, goal_distance_m, simulated seconds), then the
totals of each variant on the held-out cities and on the shipped worlds side by side, and
the robustness issue's goals on the held-out cities (met or missed). The same tables go to
``<out>/report.md``.

Held-out means held out: tune on generated seeds 0-999 and the shipped worlds, never on these.

    .venv/bin/python bench/bench_unseen.py --workers 2            # about an hour on 2 cores
    .venv/bin/python bench/bench_unseen.py --resume               # finish an interrupted run
    .venv/bin/python bench/bench_unseen.py --only unseen --variants defaults
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections import Counter
from pathlib import Path

from ace_bt.errors import InputError
from ace_bt.paths import data_dir
from ace_bt.report import cell_number, read_results, row_succeeded

SETS = {"unseen": "unseen.yaml", "shipped": "shipped_course.yaml"}
VARIANTS = ("defaults", "diffusion", "grid-astar")

# issue 14's goals on the held-out cities
GOALS_DEFAULTS = {"success": 19, "median_ate": 0.15, "max_ate": 0.30, "agreement": 0.95}
GOALS_PLANNERS = {"success": 18}


def _num(row: dict, key: str) -> float | None:
    return cell_number(row.get(key))


def _fmt(x: float | None, spec: str = ".3f") -> str:
    return "-" if x is None else format(x, spec)


def city_lines(rows: list[dict]) -> list[str]:
    """One line per episode, sorted by world and seed."""
    head = (
        f"{'world':<22}{'seed':>5}  {'ok':<4}{'reason':<20}{'coll':>5}{'clear m':>9}"
        f"{'ATE m':>8}{'agree':>7}{'goal m':>8}{'sim s':>7}"
    )
    out = [head, "-" * len(head)]
    for r in sorted(rows, key=lambda r: (r["world"], int(r["seed"]))):
        out.append(
            f"{r['world']:<22}{r['seed']:>5}  {'yes' if row_succeeded(r) else 'NO':<4}"
            f"{(r.get('reason') or '')[:19]:<20}{r.get('collisions') or '-':>5}"
            f"{_fmt(_num(r, 'min_clearance_m')):>9}{_fmt(_num(r, 'slam_ate_m')):>8}"
            f"{_fmt(_num(r, 'map_agreement')):>7}{_fmt(_num(r, 'goal_distance_m'), '.2f'):>8}"
            f"{_fmt(_num(r, 'sim_time_s'), '.0f'):>7}"
        )
    return out


def totals(rows: list[dict]) -> dict:
    """Success count, collisions, least clearance, ATE median / max, least agreement, reasons."""
    ates = [a for a in (_num(r, "slam_ate_m") for r in rows) if a is not None]
    agrees = [a for a in (_num(r, "map_agreement") for r in rows) if a is not None]
    clears = [c for c in (_num(r, "min_clearance_m") for r in rows) if c is not None]
    colls = [int(_num(r, "collisions") or 0) for r in rows]
    return {
        "n": len(rows),
        "success": sum(row_succeeded(r) for r in rows),
        "collisions": sum(colls),
        "runs_with_collisions": sum(c > 0 for c in colls),
        "least_clearance": min(clears) if clears else None,
        "median_ate": statistics.median(ates) if ates else None,
        "max_ate": max(ates) if ates else None,
        "least_agreement": min(agrees) if agrees else None,
        "reasons": Counter((r.get("reason") or "?").split(":")[0] for r in rows),
    }


def totals_line(label: str, t: dict) -> str:
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(t["reasons"].items()))
    colls = f"{t['collisions']} ({t['runs_with_collisions']})"
    return (
        f"{label:<22}{t['success']:>3}/{t['n']:<3}{colls:>12}"
        f"{_fmt(t['least_clearance']):>9}{_fmt(t['median_ate']):>8}{_fmt(t['max_ate']):>8}"
        f"{_fmt(t['least_agreement']):>8}   {reasons}"
    )


def goal_lines(variant: str, t: dict) -> list[str]:
    """Issue 14's goals for this variant on the held-out cities, each met or missed."""
    n = t["n"]
    need = GOALS_DEFAULTS["success"] if variant == "defaults" else GOALS_PLANNERS["success"]
    checks = [(f"success >= {need} of 20 (here {t['success']} of {n})", t["success"] >= need)]
    if variant == "defaults":
        checks += [
            ("median slam_ate_m <= 0.15", (t["median_ate"] or 9) <= GOALS_DEFAULTS["median_ate"]),
            ("every slam_ate_m <= 0.30", (t["max_ate"] or 9) <= GOALS_DEFAULTS["max_ate"]),
            ("map_agreement >= 0.95 each", (t["least_agreement"] or 0) >= 0.95),
        ]
    checks.append(("0 collisions", t["collisions"] == 0))
    return [f"  {'met   ' if ok else 'MISSED'} {what}" for what, ok in checks]


def read_rows(csv_path: Path) -> list[dict]:
    """The rows so far: none before the sweep has written any (no file, or its header only)."""
    if not csv_path.is_file():
        return []
    try:
        return read_results(csv_path)
    except InputError:
        return []


def report(outs: list[Path], sets: list[str], variants: list[str]) -> str:
    """The whole printout from the CSVs under every folder of ``outs``."""
    rows = {s: [r for out in outs for r in read_rows(out / s / "results.csv")] for s in sets}
    lines: list[str] = []
    for v in variants:
        for s in sets:
            mine = [r for r in rows[s] if r["variant"] == v]
            if mine:
                lines += ["", f"## {v} on {s} ({len(mine)} episodes)", "", *city_lines(mine)]
    head = (
        f"{'variant / set':<22}{'ok':>7}{'coll (runs)':>12}{'clear m':>9}{'ATE med':>8}"
        f"{'ATE max':>8}{'agree':>8}   reasons"
    )
    lines += ["", "## totals (success judged on the truth: goal_distance_m <= 1 m)", "", head]
    lines.append("-" * len(head))
    for v in variants:
        for s in sets:
            mine = [r for r in rows[s] if r["variant"] == v]
            if mine:
                lines.append(totals_line(f"{v} / {s}", totals(mine)))
    if "unseen" in sets:
        lines += ["", "## issue 14's goals on the held-out cities", ""]
        for v in variants:
            mine = [r for r in rows["unseen"] if r["variant"] == v]
            if mine:
                lines += [f"{v}:", *goal_lines(v, totals(mine))]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="sweeps/bench_unseen", help="sweep folders go here")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resume", action="store_true", help="skip rows already in results.csv")
    ap.add_argument("--only", choices=sorted(SETS), help="run one set only")
    ap.add_argument(
        "--variants", default=",".join(VARIANTS), help="comma-separated subset of " + str(VARIANTS)
    )
    ap.add_argument("--report-only", action="store_true", help="print from existing CSVs")
    ap.add_argument(
        "--worlds",
        metavar="I:J",
        help="run only the experiment's worlds I..J-1 (a Python slice), e.g. to split one set "
        "over two machines or folders; the report reads every --also folder too",
    )
    ap.add_argument(
        "--also",
        action="append",
        default=[],
        metavar="DIR",
        help="another --out folder whose results.csv rows join the report",
    )
    args = ap.parse_args(argv)
    from ace_bt.sweep import run_sweep

    out = Path(args.out)
    sets = [args.only] if args.only else list(SETS)
    variants = [v for v in args.variants.split(",") if v]
    unknown = set(variants) - set(VARIANTS)
    if unknown:
        ap.error(f"unknown variants {sorted(unknown)}; choose from {VARIANTS}")
    if not args.report_only:
        for s in sets:
            exp = _subset(data_dir("experiments") / SETS[s], variants, out / s, args.worlds)
            print(f"bench_unseen: {s} -> {out / s}/results.csv", file=sys.stderr)
            run_sweep(exp, out=out / s, workers=args.workers, resume=args.resume)
    text = report([out, *map(Path, args.also)], sets, variants)
    print(text)
    (out / "report.md").write_text(text + "\n", encoding="utf-8")
    return 0


def _subset(
    experiment: Path, variants: list[str], folder: Path, world_slice: str | None = None
) -> Path:
    """The experiment with only ``variants`` and the ``worlds`` slice (a copy beside the
    results; paths made absolute)."""
    import yaml

    doc = yaml.safe_load(experiment.read_text(encoding="utf-8"))
    doc["variants"] = [v for v in doc["variants"] if v["name"] in variants]
    worlds = doc["world"] if isinstance(doc["world"], list) else [doc["world"]]
    doc["world"] = [
        w if isinstance(w, dict) else str((experiment.parent / w).resolve()) for w in worlds
    ]
    if world_slice:
        i, _, j = world_slice.partition(":")
        doc["world"] = doc["world"][int(i) if i else None : int(j) if j else None]
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / experiment.name
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


if __name__ == "__main__":
    raise SystemExit(main())
