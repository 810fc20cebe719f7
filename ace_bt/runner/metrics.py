"""The numbers summary.json reports about one episode, measured against the simulator's truth.

What it is: :class:`EpisodeMetrics`, accumulated step by step by the runner (path length on
the true trajectory, SLAM absolute trajectory error, least clearance and least person
distance, and the paths navigation replaced because of each pedestrian), :func:`map_metrics`,
the comparison of the thresholded fused grid with the simulator's truth raster, and
:class:`StageClock`, the wall time of each stage, the tree and the simulator (summary.json's
``stage_ms``). What it is not: anything a plugin or behaviour sees — these numbers are computed
outside the information wall, after the fact, from the simulator's own truth (and the clock's
from the wall clock, read by no decision).

Map metrics (SPEC summary.json): a fused cell is *occupied* when p >= ``p_occ``
(:data:`ace_bt.grid.P_OCC`), else free. Both grids are in the map frame (the robot's true start
pose), so no alignment beyond that is needed: each observed fused cell's centre is looked up in
the truth raster (a centre outside the raster counts as free). ``map_agreement`` is the
fraction of observed cells where the two agree; ``map_iou`` is |occ ∩ occ*| / |occ ∪ occ*|
over the observed cells (cells the robot never observed say nothing about its map). Both are
None when no cell was observed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ace_bt.geometry import Pose2D
from ace_bt.grid import P_OCC, OccupancyGrid


def map_metrics(
    fused: OccupancyGrid, truth: OccupancyGrid, p_occ: float = P_OCC
) -> tuple[float | None, float | None]:
    """(map_agreement, map_iou) of a fused grid against a truth raster (module docstring)."""
    rows, cols = np.nonzero(fused.observed)
    if rows.size == 0:
        return None, None
    est = fused.prob[rows, cols] >= p_occ
    centres = fused.cell_to_world(np.stack([rows, cols], axis=1))
    rc = truth.world_to_cell(centres)
    inside = truth.in_bounds(rc)
    true_occ = np.zeros(rows.size, dtype=bool)
    true_occ[inside] = truth.prob[rc[inside, 0], rc[inside, 1]] >= 0.5
    agreement = float(np.count_nonzero(est == true_occ)) / float(rows.size)
    union = np.count_nonzero(est | true_occ)
    iou = float(np.count_nonzero(est & true_occ)) / float(union) if union else 1.0
    return agreement, iou


@dataclass
class EpisodeMetrics:
    """Step-by-step accumulation of the trajectory metrics (all from the simulator's truth)."""

    path_length_m: float = 0.0
    min_clearance_m: float = math.inf
    min_person_distance_m: float = math.inf
    replans_per_person: dict[str, int] = field(default_factory=dict)
    """Pedestrian id → paths replaced because of them (``path_invalid`` whose cause lay on
    their body: a standing person's track on the path, or occupied cells of their legs)."""
    _ate_sq: float = 0.0
    _ate_n: int = 0
    _last: tuple[float, float] | None = None

    def step(
        self,
        true_pose: Pose2D,
        estimate: Pose2D | None,
        clearance: float | None,
        person_distance: float | None,
    ) -> None:
        """Add one control step: the true pose (map frame), the SLAM estimate (map frame)."""
        if self._last is not None:
            self.path_length_m += math.hypot(
                true_pose[0] - self._last[0], true_pose[1] - self._last[1]
            )
        self._last = (true_pose[0], true_pose[1])
        if estimate is not None:
            dx, dy = estimate[0] - true_pose[0], estimate[1] - true_pose[1]
            self._ate_sq += dx * dx + dy * dy
            self._ate_n += 1
        if clearance is not None and clearance < self.min_clearance_m:
            self.min_clearance_m = clearance
        if person_distance is not None and person_distance < self.min_person_distance_m:
            self.min_person_distance_m = person_distance

    def path_replaced(self, pedestrian: str | None) -> None:
        """A path was replaced; ``pedestrian``: the one whose body caused it (None: no one)."""
        if pedestrian is not None:
            self.replans_per_person[pedestrian] = self.replans_per_person.get(pedestrian, 0) + 1

    @property
    def slam_ate_m(self) -> float | None:
        """RMS position error of the SLAM estimate over every step (None: no estimate)."""
        if self._ate_n == 0:
            return None
        return math.sqrt(self._ate_sq / self._ate_n)

    def as_dict(self) -> dict[str, Any]:
        """The trajectory fields of summary.json (inf → None: nothing measured)."""

        def finite(x: float) -> float | None:
            return None if not math.isfinite(x) else float(x)

        return {
            "path_length_m": float(self.path_length_m),
            "min_clearance_m": finite(self.min_clearance_m),
            "min_person_distance_m": finite(self.min_person_distance_m),
            "slam_ate_m": self.slam_ate_m,
            "replans_per_person_max": max(self.replans_per_person.values(), default=0),
            "replans_per_person": dict(sorted(self.replans_per_person.items())),
        }


STAGE_MS_KEYS = (
    "slam",
    "traversability",
    "fusion",
    "tracking",
    "roadmap",
    "exploration",
    "tree",
    "planner",
    "local",
    "simulator",
    "other",
)
"""summary.json's ``stage_ms`` keys (SPEC): the stages, the tree's ticks, the simulator's
steps and the rest of the runner (its measuring side included)."""


@dataclass
class StageClock:
    """Wall seconds of every call, per ``stage_ms`` key (measurement only: no decision of
    the episode reads it, so the wall clock never reaches its logic)."""

    calls: dict[str, list[float]] = field(default_factory=dict)

    def add(self, key: str, seconds: float) -> None:
        """One call of ``key`` that took ``seconds``."""
        self.calls.setdefault(key, []).append(seconds)

    def ms_per_sim_s(self, wall_s: float, sim_s: float) -> dict[str, float] | None:
        """SPEC's ``stage_ms``: wall ms per simulated second, every key; ``other`` is the
        wall time no timed call took, so the keys sum to ``wall_s`` (None when no
        simulated time passed)."""
        if sim_s <= 0:
            return None
        timed = {k: sum(self.calls.get(k, ())) for k in STAGE_MS_KEYS if k != "other"}
        timed["other"] = max(0.0, wall_s - sum(timed.values()))
        return {k: round(1000.0 * timed[k] / sim_s, 3) for k in STAGE_MS_KEYS}

    def per_call_ms(self) -> dict[str, dict[str, float]]:
        """key → calls, mean and 95th-percentile wall ms of one call (keys called at all)."""
        out = {}
        for key in STAGE_MS_KEYS:
            times = self.calls.get(key)
            if times:
                ms = 1000.0 * np.asarray(times)
                out[key] = {
                    "calls": len(times),
                    "mean_ms": round(float(ms.mean()), 3),
                    "p95_ms": round(float(np.percentile(ms, 95)), 3),
                }
        return out
