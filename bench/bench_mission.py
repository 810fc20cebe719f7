"""The mission at scale (issue 15, item 8): trees/ace_mission.yaml in 20 generated cities,
judged on the truth.

What it runs: ``experiments/mission_cities.yaml`` — the cities of seeds 200000-200019
(3 x 3 to 4 x 4 blocks), the goal 4-8 intersections from the start, people's knowledge drawn
from the seed (``generate.knowledge``: 80% know the next 1-3 intersections, 15% of them
mislead, 10% refuse, 5% ignore, 5% walk away), SPEC's default plugins, 1800 s. It goes
through ``ace-bt sweep`` (:func:`ace_bt.sweep.run_sweep`): rows land in ``results.csv`` as
episodes finish and ``--resume`` picks an interrupted run up; a city the generator cannot
make is a failed row (``error: ...``), never dropped.

What it prints: one line per city — truth-checked success, reason, simulated seconds, people
addressed, wrong answers given / caught by "are you sure?" (a doubted answer discarded) /
ended in dead_end or route_exhausted, crossings / led, collisions — read from each row and
its episode's events.jsonl; then the totals (success rate, people addressed per crossing,
effective speed: straight-line start-goal distance over simulated time, summed over the
cities) and the whole mission's speed (simulated seconds per wall second), and the issue's
goals met or missed. The same text goes to ``<out>/report.md``.

Held out: never tune on these seeds.

    .venv/bin/python bench/bench_mission.py --workers 2         # hours on 2 cores
    .venv/bin/python bench/bench_mission.py --resume            # finish an interrupted run
    .venv/bin/python bench/bench_mission.py --worlds 0:2 --time-limit 120   # a quick look
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from dataclasses import dataclass
from pathlib import Path

from bench_unseen import _subset, read_rows

from ace_bt.paths import data_dir
from ace_bt.report import row_succeeded

EXPERIMENT = "mission_cities.yaml"
GOAL_SUCCESS = 0.90
GOAL_SPEED = 0.2  # m/s, straight-line start-goal over time


def _num(row: dict, key: str) -> float:
    try:
        return float(row[key])
    except (KeyError, TypeError, ValueError):
        return 0.0


@dataclass(frozen=True)
class Dialogues:
    """What one episode's event log says about wrong answers."""

    caught: int = 0  # answers doubted ("are you sure?") and discarded
    dead_ends: int = 0  # dead_end errors
    exhausted: int = 0  # route_exhausted errors


def dialogues(out_dir: str | None) -> Dialogues:
    """Count the episode's doubted-and-discarded answers, dead ends and exhausted routes."""
    path = Path(out_dir or "") / "events.jsonl"
    if not out_dir or not path.is_file():
        return Dialogues()
    caught = dead = exhausted = 0
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if '"mission"' not in line:
                continue
            e = json.loads(line)
            if e.get("event") == "discarded":
                caught += 1
            elif e.get("event") == "error" and e.get("code") == "dead_end":
                dead += 1
            elif e.get("event") == "error" and e.get("code") == "route_exhausted":
                exhausted += 1
    return Dialogues(caught, dead, exhausted)


def straight_line(experiment: Path, world_label: str) -> float | None:
    """Start-goal distance (m) of the experiment's world named ``world_label`` (the city is
    generated again: about a second)."""
    from ace_bt.experiment import load_experiment

    for src in load_experiment(experiment).worlds:
        if src.label == world_label:
            try:
                w = src.load()
            except Exception:  # a city that cannot be made has no distance
                return None
            (sx, sy, _), (gx, gy) = w.robot_start, w.places[w.goal_name]
            return math.hypot(gx - sx, gy - sy)
    return None


def city_lines(rows: list[dict], ds: dict[str, Dialogues]) -> list[str]:
    head = (
        f"{'world':<16}{'ok':<4}{'reason':<18}{'sim s':>7}{'people':>7}"
        f"{'wrong':>6}{'caught':>7}{'dead/exh':>9}{'cross/led':>10}{'coll':>5}"
    )
    out = [head, "-" * len(head)]
    for r in sorted(rows, key=lambda r: r["world"]):
        d = ds[r["world"]]
        cross = f"{int(_num(r, 'crossings'))}/{int(_num(r, 'crossings_led'))}"
        out.append(
            f"{r['world']:<16}{'yes' if r.get('success') == 'True' else 'NO':<4}"
            f"{(r.get('reason') or '')[:17]:<18}{_num(r, 'sim_time_s'):>7.0f}"
            f"{int(_num(r, 'interactions')):>7}{int(_num(r, 'wrong_answers')):>6}"
            f"{d.caught:>7}{f'{d.dead_ends}/{d.exhausted}':>9}"
            f"{cross:>10}"
            f"{int(_num(r, 'collisions')):>5}"
        )
    return out


def totals_lines(rows: list[dict], dist: dict[str, float | None]) -> list[str]:
    n = len(rows)
    ok = sum(map(row_succeeded, rows))
    people = [int(_num(r, "interactions")) for r in rows]
    crossings = sum(int(_num(r, "crossings")) for r in rows)
    led = sum(int(_num(r, "crossings_led")) for r in rows)
    colls = sum(int(_num(r, "collisions")) for r in rows)
    sim = sum(_num(r, "sim_time_s") for r in rows)
    wall = sum(_num(r, "wall_time_s") for r in rows)
    metres = sum(dist.get(r["world"]) or 0.0 for r in rows if row_succeeded(r))
    sim_ok = sum(_num(r, "sim_time_s") for r in rows if row_succeeded(r))
    speed = metres / sim_ok if sim_ok > 0 else 0.0
    median_people = statistics.median(people) if people else 0.0
    median_cross = statistics.median(int(_num(r, "crossings")) for r in rows) if rows else 0
    lines = [
        f"success            {ok}/{n} = {ok / n:.0%}" if n else "success            -",
        f"people addressed   {sum(people)} over {crossings} crossings "
        f"({sum(people) / crossings:.2f} per crossing)"
        if crossings
        else f"people addressed   {sum(people)} (no crossings)",
        f"crossings led      {led}/{crossings}",
        f"collisions         {colls}",
        f"effective speed    {speed:.3f} m/s (straight-line start-goal over sim time, "
        "successful cities)",
        f"mission speed      {sim / wall:.2f} sim s per wall s" if wall else "mission speed      -",
        "",
        "goals:",
        f"  {'met   ' if n and ok / n >= GOAL_SUCCESS else 'MISSED'} success >= 90%",
        f"  {'met   ' if colls == 0 and led == crossings else 'MISSED'} 0 collisions and "
        "every crossing led",
        f"  {'met   ' if median_people <= median_cross + 3 else 'MISSED'} median people "
        f"addressed ({median_people:g}) <= crossings + 3 ({median_cross + 3:g})",
        f"  {'met   ' if speed >= GOAL_SPEED else 'MISSED'} effective speed >= 0.2 m/s",
    ]
    return lines


def report(out: Path, experiment: Path) -> str:
    rows = read_rows(out / "results.csv")
    ds = {r["world"]: dialogues(r.get("out_dir")) for r in rows}
    dist = {r["world"]: straight_line(experiment, r["world"]) for r in rows}
    lines = [f"## the mission in {len(rows)} generated cities", "", *city_lines(rows, ds)]
    lines += ["", "## totals (success judged on the truth: goal_distance_m <= 3 m)", ""]
    lines += totals_lines(rows, dist) if rows else ["no rows yet"]
    return "\n".join(lines)


def _tree_absolute(copy: Path) -> None:
    """The experiment's copy beside the results names the mission tree by absolute path."""
    import yaml

    doc = yaml.safe_load(copy.read_text(encoding="utf-8"))
    doc["tree"] = str((data_dir("experiments") / doc["tree"]).resolve())
    copy.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="sweeps/bench_mission", help="the sweep folder")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--resume", action="store_true", help="skip rows already in results.csv")
    ap.add_argument("--worlds", metavar="I:J", help="only the experiment's worlds I..J-1")
    ap.add_argument(
        "--time-limit", type=float, default=None, help="simulated seconds (default: 1800)"
    )
    ap.add_argument("--report-only", action="store_true", help="print from results.csv")
    args = ap.parse_args(argv)
    from ace_bt.sweep import run_sweep

    out = Path(args.out)
    exp = _subset(data_dir("experiments") / EXPERIMENT, ["defaults"], out, args.worlds)
    _tree_absolute(exp)
    if not args.report_only:
        print(f"bench_mission: -> {out}/results.csv", file=sys.stderr)
        run_sweep(
            exp, out=out, workers=args.workers, resume=args.resume, time_limit_s=args.time_limit
        )
    text = report(out, exp)
    print(text)
    (out / "report.md").write_text(text + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
