"""Plugin ``ace_neighbours``: the ACE traversability rule (ALGORITHMS §2), the default.

What it is: the thin stage layer over :func:`.ace_core.classify_scan_offset` — each LMS400
cloud is put into the map frame with the pose estimate (never the truth), classified against
the previous scan and the short height memory of the last scans (:mod:`.ace_memory`, for
the column test that finds curb faces), and counted into the grid g^t
(:mod:`.counting_grid`), which here forgets people who walked by (bounded evidence, and the
cloud's rays clear tall evidence they pass through; ``max_hits``/``tall_z`` = inf: §2's
count for ever), and counts the cells of the lips of height steps as blocked, along the scan
line (:func:`.ace_core.step_lips`: a drop seen from above has no face to hit) and between
consecutive scans (:func:`.ace_core.cross_scan_lips`: an edge met head-on). What it is not:
the rule itself (documented, with its open choices
and measured effects, in :mod:`.ace_core`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields

import numpy as np
from ace_bt_plugins.traversability.ace_core import (
    AceRule,
    classify_scan_offset,
    cross_scan_lips,
    step_lips,
)
from ace_bt_plugins.traversability.ace_memory import HeightMemory
from ace_bt_plugins.traversability.counting_grid import CountingGrid
from ace_bt_plugins.traversability.stage_base import PointClassifierStage

from ace_bt import StagePlugin, hookimpl
from ace_bt.geometry import Pose2D
from ace_bt.messages import PointCloud, TraversabilityEstimate
from ace_bt.stages import StageContext


@dataclass(frozen=True)
class AceNeighboursParams:
    """Parameters (k, z_lower, z_upper, z_diff: the paper's values).

    Attributes:
        k: neighbourhood half-width in beam indices.
        z_lower: condition (a) lower bound (m, relative to the driving plane).
        z_upper: condition (a) upper bound (m).
        z_diff: condition (b) largest step to a traversable nearest neighbour (m).
        rule: "components" (default) or "paper" (literal single nearest neighbour).
        vote: share of a component's cross-scan links needed to inherit traversability.
        slope_max: cross-scan links steeper than this (dz / horizontal distance) are refused;
            a large value (e.g. 1e9) switches the guard off.
        slope_tol: height tolerance of that guard (m).
        chord_slope_max: points where the scan line climbs faster than this over the chord
            x_{i-2}..x_{i+2} (a face seen obliquely) neither link nor inherit; a large value
            switches it off.
        veto: points failing the slope guard also lose their within-scan links.
        common_mode: compare heights across scans after removing the scan's median height
            change (the shaking pitch moves a whole scan at once).
        common_band: the common mode is the median over beams within this of the driving
            plane in both scans (ground; a wall in view biased an all-beam median); over all
            beams when fewer than ``common_min`` qualify; inf: all beams.
        common_min: see ``common_band``.
        common_max: the common mode is clipped to ± this (m), the most the shaking moves
            a scan; a larger change is the ground changing (a curb down, crossed by the
            whole scan line at once, head-on).
        history: compare each beam with the same beam this many scans back ...
        history_slope: ... and refuse it if its height changed faster than this per metre
            its hit moved (a face seen head-on); a large value (e.g. 1e9) switches it off.
        column: scans of height memory for the column test (0: off; :mod:`.ace_memory`):
            a point with a remembered point within ``column_radius`` horizontally but more
            than ``column_dz`` above or below is a face (a curb seen head-on) ...
        column_k: candidates on either side along the scan line per remembered scan.
        column_overrides_a: ... and non-traversable even inside the band of (a).
        column_same_beam: the memory's heights follow each beam's median height change
            (else the links' nearest-neighbour common mode, biased ~1 mm per scan).
        resolution: cell size of g^t (m); may be finer than g^b's.
        max_hits: bound on a g^t cell's hits (:mod:`.counting_grid`, bounded evidence): p is
            the blocked share of about the last this many hits, so a passing pedestrian's
            cells turn traversable again once their ground is seen; inf: ALGORITHMS §2's
            count for ever.
        tall_z: non-traversable hits at least this high (m) are tall evidence that later rays
            passing through it at its height clear (:mod:`.counting_grid`: a pedestrian
            hit on the body where the ground is out of view); inf: off.
        tall_up: ... also by rays up to this far above the heights it was seen at (m): a
            robot driving closer sees a cell's object at rising heights (the sensor is 1 m
            up, people 1.7 m tall); a false clearing needs an object whose top was seen and
            lies within this below the ray (a bench seat's top).
        lip_dz: a step along the scan line higher than this (m) ...
        lip_slope: ... and steeper than this (height per metre between the two points) has
            its upper point, the step's lip when it is traversable ground
            (:func:`.ace_core.step_lips`: a drop seen from above, e.g. a ramp's side edge
            from the sidewalk), counted into g^t with every
            point of its cell as blocked (the step's edge lies in that cell); the points
            keep their class (the next scan inherits from them); inf: off ...
        lip_weight: ... and each lip as this many further blocked hits of its cell (scan
            lines that cross the edge's cell beside their lip count ground there).
        lip_reach: the same test between consecutive scans, each point against its nearest
            point of the previous scan within this distance (m;
            :func:`.ace_core.cross_scan_lips`: an edge met head-on lies along the scan line).
        reclaim_dz: a g^t cell's blocked ground hits are dropped when a scan finds the cell
            traversable within this (m) of their mean height and they spread by at most
            ``reclaim_std`` (:mod:`.counting_grid`, "Reclaimed ground"); inf: off.
        reclaim_std: see ``reclaim_dz``.
        remembered_dz: a point within this (m) of the mean traversable height of a
            traversable g^t cell beside it (within one cell, at least ``remembered_hits``
            hits) seeds its in-scan component as condition (a) does: the ground there was
            found reachable before (:meth:`.CountingGrid.ground_near`). The rule's chain
            runs only from scan to scan, so a scan line whose first look at a ramp fell half
            way down it (the robot turning to the ramp 2 m before its top, after talking to
            a person there) never found the ramp, nor the street beyond its foot; inf: off.
        remembered_hits: see ``remembered_dz``.

    ``reclaim_dz`` and ``remembered_dz`` are off by default (inf) until a sweep shows them
    better on the course as well as on the mission's crossings: on the tuning cities of
    experiments/tune_course.yaml (seeds 11-20, episode seeds 1-2, 18 episodes) both at
    0.025 gave 9/18 successes and 14 curb contacts in 8 runs against 11/18 and 10 in 6
    without (noise-level, not better); on munich_mini's mission (seed 0) they took the robot
    down the first ramp and across behind its leader, which nothing else did (issue 15).
    experiments/mission_munich_mini.yaml has them as the variant ``reclaim``.
    """

    k: int = AceRule.k
    z_lower: float = AceRule.z_lower
    z_upper: float = AceRule.z_upper
    z_diff: float = AceRule.z_diff
    rule: str = AceRule.rule
    vote: float = AceRule.vote
    slope_max: float = AceRule.slope_max
    slope_tol: float = AceRule.slope_tol
    chord_slope_max: float = AceRule.chord_slope_max
    veto: bool = AceRule.veto
    common_mode: bool = AceRule.common_mode
    common_band: float = AceRule.common_band
    common_min: int = AceRule.common_min
    common_max: float = AceRule.common_max
    history: int = AceRule.history
    history_slope: float = AceRule.history_slope
    column: int = AceRule.column
    column_k: int = AceRule.column_k
    column_radius: float = AceRule.column_radius
    column_dz: float = AceRule.column_dz
    column_overrides_a: bool = AceRule.column_overrides_a
    column_same_beam: bool = AceRule.column_same_beam
    lip_dz: float = AceRule.lip_dz
    lip_slope: float = AceRule.lip_slope
    lip_reach: float = AceRule.lip_reach
    lip_weight: float = 4.0
    resolution: float = 0.1
    max_hits: float = 40.0
    tall_z: float = 0.2
    tall_up: float = 0.15
    reclaim_dz: float = math.inf  # measured on: 0.025 (AceRule.z_diff); see the docstring
    reclaim_std: float = 0.015
    remembered_dz: float = math.inf  # measured on: 0.025
    remembered_hits: float = 3.0

    def to_rule(self) -> AceRule:
        """The :class:`AceRule` these parameters describe (the rule's own defaults for what
        the plugin does not expose; the guard is compensated exactly when common mode is)."""
        shared = {f.name: getattr(self, f.name) for f in fields(AceRule) if hasattr(self, f.name)}
        return AceRule(**shared, guard_compensated=self.common_mode)


class AceNeighbours:
    """Follows :class:`ace_bt.stages.TraversabilityStage`."""

    def __init__(self, params: AceNeighboursParams, ctx: StageContext) -> None:
        self.params = params
        self.rule = params.to_rule()
        self._prev: tuple[np.ndarray, np.ndarray] | None = None
        self._before: tuple[np.ndarray, np.ndarray, float] | None = None
        """The scan before the one just classified, its classes and the common-mode height
        change between them (for the cross-scan lips)."""
        self._older: deque[np.ndarray] = deque(maxlen=max(1, params.history))
        self._memory = HeightMemory(params.column)
        counts = CountingGrid(
            params.resolution, max_hits=params.max_hits, tall_z=params.tall_z,
            carve_up=params.tall_up, reclaim_dz=params.reclaim_dz,
            reclaim_std=params.reclaim_std,
        )  # fmt: skip
        self._stage = PointClassifierStage(self._classify, counts, self._lips, params.lip_weight)

    def _classify(self, points: np.ndarray) -> np.ndarray:
        prev_pts, prev_trav = self._prev if self._prev is not None else (None, None)
        full = len(self._older) == self._older.maxlen
        older = self._older[0] if full and self.params.history > 0 else None
        memory = self._memory.stack()
        seed = None
        if math.isfinite(self.params.remembered_dz):
            seed = self._stage.counts.ground_near(
                points[:, :2], points[:, 2], self.params.remembered_dz,
                self.params.remembered_hits,
            )  # fmt: skip
        trav, offset = classify_scan_offset(
            points, prev_pts, prev_trav, self.rule, older, memory, seed
        )
        self._memory.push(points, offset)
        self._before = None if prev_pts is None else (prev_pts, prev_trav, offset)
        self._prev = (points, trav)
        self._older.append(points)
        return trav

    def _lips(self, points: np.ndarray, traversable: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # ground only: a person's or an obstacle's edge is blocked already, and the ground
        # round a walker's feet must stay free to be cleared by later rays
        lips = step_lips(points, self.rule)
        earlier = np.zeros((0, 2))
        if self._before is not None:
            prev_pts, prev_trav, offset = self._before
            now, then = cross_scan_lips(points, prev_pts, offset, self.rule)
            lips |= now
            earlier = prev_pts[then & prev_trav, :2]
        return lips & traversable, earlier

    def update(self, cloud: PointCloud, pose: Pose2D) -> TraversabilityEstimate:
        """Classify one cloud against the previous one and count it into g^t; its rays then
        clear the tall evidence they pass through (:meth:`.CountingGrid.carve`)."""
        return self._stage.update(cloud, pose)


@hookimpl
def ace_traversability_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="ace_neighbours",
            stage="traversability",
            factory=AceNeighbours,
            params=AceNeighboursParams,
            summary="ACE rule: height band, or a small step to a traversable neighbour "
            "in this or the previous scan; counting grid g^t",
        )
    ]
