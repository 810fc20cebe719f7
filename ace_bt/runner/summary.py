"""What an episode leaves behind: summary.json (every SPEC field) and the files beside it.

What it is: :data:`SUMMARY_FIELDS`, :func:`build_summary` (from the runner's metrics, the
simulator's truth and its statistics) and :func:`write_outputs`. What it is not: the step
loop (:mod:`ace_bt.runner.episode`) or the drawings (:mod:`ace_bt.runner.plots`).
"""

from __future__ import annotations

import json
from typing import Any

from ace_bt.runner.events import jsonable
from ace_bt.runner.metrics import STAGE_MS_KEYS, map_metrics
from ace_bt.runner.trav_truth import SCORED
from ace_bt.sim import wall

SUMMARY_FIELDS = (
    "success",
    "reason",
    "sim_time_s",
    "wall_time_s",
    "path_length_m",
    "collisions",
    "min_clearance_m",
    "min_person_distance_m",
    "interactions",
    "wrong_answers",
    "crossings",
    "crossings_led",
    "slam_ate_m",
    "map_agreement",
    "map_iou",
    "oracles",
    "goal_distance_m",
    "carriageway_unled_s",
    "stage_ms",
    "trav_accuracy",
)
"""The fields SPEC requires in summary.json (more follow them), and trav_accuracy (issue 16)."""

KEYED_FIELDS = {"stage_ms": STAGE_MS_KEYS, "trav_accuracy": tuple(SCORED)}
"""Fields that are a mapping with fixed keys: a results.csv column per key (``stage_ms.slam``)."""


def flat_columns() -> tuple[str, ...]:
    """SUMMARY_FIELDS as results.csv columns: a keyed field becomes ``field.key`` columns."""
    out: list[str] = []
    for name in SUMMARY_FIELDS:
        keys = KEYED_FIELDS.get(name, ())
        out.extend([f"{name}.{k}" for k in keys] or [name])
    return tuple(out)


def flatten(summary: dict[str, Any]) -> dict[str, Any]:
    """The summary's values under :func:`flat_columns` names (a missing value is None)."""
    out: dict[str, Any] = {}
    for name in SUMMARY_FIELDS:
        value = summary.get(name)
        keys = KEYED_FIELDS.get(name)
        if keys:
            for k in keys:
                out[f"{name}.{k}"] = value.get(k) if isinstance(value, dict) else None
        else:
            out[name] = value
    return out


@wall.measuring()  # the runner's measurement side: the outcome and metrics read the truth
def build_summary(ep: Any, wall_time_s: float) -> dict[str, Any]:
    """summary.json of a finished episode (every SPEC field first, then extras)."""
    stats = dict(ep.sim.stats())
    agreement = iou = None
    fused = ep.perception.fused
    if fused is not None:
        truth = ep.sim.truth_raster(fused.grid.resolution)
        agreement, iou = map_metrics(fused.grid, truth)
    m = ep.metrics.as_dict()
    summary: dict[str, Any] = {
        "success": bool(ep.success),
        "reason": ep.reason,
        "sim_time_s": round(ep.t, 3),
        "wall_time_s": round(wall_time_s, 3),
        "path_length_m": m["path_length_m"],
        "collisions": len(ep.sim.collisions),
        "min_clearance_m": m["min_clearance_m"],
        "min_person_distance_m": m["min_person_distance_m"],
        "interactions": int(stats.get("interactions", 0)),
        "wrong_answers": int(stats.get("wrong_answers", 0)),
        "crossings": int(stats.get("crossings", 0)),
        "crossings_led": int(stats.get("crossings_led", 0)),
        "slam_ate_m": m["slam_ate_m"],
        "map_agreement": agreement,
        "map_iou": iou,
        "oracles": [f"{s}:{n}" for s, n in ep.names.items() if n == "ground_truth"],
        "goal_distance_m": rounded(ep.goal_distance_m),
        "carriageway_unled_s": round(float(stats.get("carriageway_unled_s", 0.0)), 3),
        "stage_ms": ep.clock.ms_per_sim_s(wall_time_s, ep.t),
        "trav_accuracy": ep.trav_accuracy.fractions() if "traversability" in ep.names else None,
        "replans_per_person_max": m["replans_per_person_max"],
        "replans_per_person": m["replans_per_person"],
        "seed": ep.config.seed,
        "course": ep.config.course,
        "stages": dict(ep.names),
        "plugin_errors": ep.plugin_errors,
        "steps": ep.steps,
        "shaking": ep.config.shaking,
        "stage_call_ms": ep.clock.per_call_ms(),
        "trav_points": dict(ep.trav_accuracy.total),
    }
    for key, value in ep.config.meta.items():
        summary.setdefault(key, value)
    return summary


def rounded(value: float | None) -> float | None:
    return None if value is None else round(float(value), 3)


def write_outputs(ep: Any, summary: dict[str, Any]) -> None:
    """summary.json, PNGs (route_graph.png when the tree kept a route graph on ``/route``),
    the GIF and the recording into the episode's folder."""
    if ep.out_dir is None:
        return
    with open(ep.out_dir / "summary.json", "w", encoding="utf-8") as fh:
        json.dump(jsonable(summary), fh, indent=2)
        fh.write("\n")
    from ace_bt.runner import plots

    plots.write_episode_pngs(ep)
    graph = getattr(ep, "route_graph", None)
    if graph is not None:  # a mission kept a route graph: ACE's Fig. 9
        from ace_bt.mission.draw import save_route_graph_png

        est = [(row[1], row[2]) for row in ep.trajectory]
        save_route_graph_png(ep.out_dir / "route_graph.png", graph, est, title=str(ep.reason))
    if ep.gif is not None:
        ep.gif.save(ep.out_dir / "episode.gif")
    if ep.recorder is not None:
        ep.recorder.save()
