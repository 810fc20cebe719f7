"""diffusion: unsteady-diffusion path planning in a local window (ALGORITHMS §10).

What it is: the planner of Burschka & Färber (after Schmidt & Azarm): a concentration spread
from the goal by the non-oscillating update, obstacles (inflated by the robot radius plus
``margin``) held at 0; the path climbs the concentration from the start, and the cell path is
approximated by straight segments by recursive splitting (``segment_mode`` "deviation": the
segments stay within ``segment_tol`` of the cell path; "shortest": the shortest way, one chord
split only where it would enter the inflated obstacles). In both modes no segment may pass an
obstacle nearer than the cell path it replaces did, up to ``segment_keep`` beyond the inflation
(the clearance rule of :mod:`ace_bt_plugins.planner.common`): a chord that only avoids the
inflated cells cuts each corner down to the inflation. ``mode`` "unsteady" runs
``iterations`` updates (continuing in steps of ``iterations`` up to ``max_iterations``, and at
most ``max_work`` cell updates, while the start is not yet reached; then no_path); "steady"
solves the converged field directly (a sparse factorisation, kept and reused by the next
query while the window's free mask is unchanged: only the goal differs). Algorithms, the
underflow rule and the steady-state equation: :mod:`ace_bt_plugins.planner.diffusion_core`.
Window and endpoint rules: :mod:`ace_bt_plugins.planner.common` (first window:
``window_margin`` around start and goal — it is meant for local windows). What it is not: a
global planner for a whole city (the cost grows with window area × iterations).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from ace_bt_plugins.planner.common import Problem, WindowPlanParams, plan_path
from ace_bt_plugins.planner.diffusion_core import (
    SteadyStateSolver,
    ascend,
    check_gamma,
    diffuse,
    segments,
)

from ace_bt import StagePlugin, hookimpl
from ace_bt.errors import NoPathFound
from ace_bt.messages import FusedGrid, Path, Roadmap
from ace_bt.stages import StageContext

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DiffusionParams(WindowPlanParams):
    """Parameters of :class:`Diffusion` (lengths in metres; margin and p_occ from
    :class:`WindowPlanParams`)."""

    iterations: int = 400
    """Updates per round (the paper shows 100 and 400)."""
    max_iterations: int = 20000
    """Give up (no_path) when the start is still unreached after this many updates."""
    max_work: float = 4e8
    """... or after this many cell updates (window cells × updates): the bound on one query's
    cost. A window grown to 163 m × 160 m to find a 160 m detour (a gap closed in the map)
    needed 1600+ updates of 2.6 M cells, half an hour in log space; now it fails after 150. The
    longest bench query (two course legs, 76 m round a corner) needs 800 updates of 0.23 M
    cells = 1.9e8."""
    gamma: float = 0.01
    """Decay γ; 0 ≤ γ ≤ 1/(2(1+M))."""
    neighbours: int = 8
    """M: 8 or 4."""
    mode: str = "unsteady"
    """"unsteady" (iterate) or "steady" (solve the converged field directly)."""
    steady_solver: str = "fronts"
    """Direct solver of the steady mode: "fronts" (nested dissection, dense fronts; fastest with
    one BLAS thread) or "superlu" (insensitive to BLAS threads; same results to ~1e-13 in
    log u). See diffusion_core.SteadyStateSolver and diffusion_nd."""
    segment_mode: str = "deviation"
    """"deviation" (minimal deviation) or "shortest" (shortest way)."""
    segment_tol: float = 0.15
    """Tolerance of the segment approximation."""
    segment_min_len: float = 0.3
    """Segments shorter than this are not split further."""
    segment_keep: float = 0.3
    """Corner cutting: a segment may not come nearer to an obstacle than the cell path it
    replaces did, up to this much beyond the inflation (m; 0: only the inflation is kept)."""
    window_margin: float = 5.0
    """Smaller first window than the other planners: diffusion is meant for local windows."""
    max_window: float = 120.0
    """Largest window side before giving up with no_path."""

    def __post_init__(self) -> None:
        check_gamma(self.gamma, self.neighbours)
        if self.mode not in ("unsteady", "steady"):
            raise ValueError(f"mode must be 'unsteady' or 'steady', not {self.mode!r}")
        if self.steady_solver not in ("fronts", "superlu"):
            raise ValueError(
                f"steady_solver must be 'fronts' or 'superlu', not {self.steady_solver!r}"
            )
        if self.segment_mode not in ("deviation", "shortest"):
            raise ValueError(
                f"segment_mode must be 'deviation' or 'shortest', not {self.segment_mode!r}"
            )
        if self.segment_keep < 0:
            raise ValueError("segment_keep must be >= 0")
        if self.max_work <= 0:
            raise ValueError("max_work must be > 0")
        if self.iterations < 1 or self.max_iterations < self.iterations:
            raise ValueError("need 1 <= iterations <= max_iterations")


class Diffusion:
    """The diffusion planner (follows :class:`ace_bt.stages.PlannerStage`)."""

    def __init__(self, params: DiffusionParams, ctx: StageContext) -> None:
        self.params = params
        self.ctx = ctx
        self.last_field: np.ndarray | None = None
        """log u of the last query's window (for plots and tests)."""
        self.last_iterations = 0
        self._steady: SteadyStateSolver | None = None
        """The last window's factorised steady-state matrix (reused while the mask holds)."""

    def field(self, prob: Problem) -> np.ndarray:
        """log u over the problem's window, by the configured mode."""
        p = self.params
        free = ~prob.inflated
        s = prob.start_rc
        if p.mode == "steady":
            if self._steady is None or not self._steady.matches(free, p.gamma, p.neighbours):
                self._steady = SteadyStateSolver(free, p.gamma, p.neighbours, p.steady_solver)
            lu = self._steady.log_field(prob.goal_rc)
            if ascend(lu, s, prob.goal_rc, free) is not None:
                self.last_iterations = 0
                return lu
            log.info("diffusion: steady field too flat for the ascent; iterating instead")
        limit = min(p.max_iterations, int(p.max_work // free.size))
        if limit < 1:
            raise NoPathFound(f"diffusion: a {free.shape} window exceeds max_work")
        done = min(p.iterations, limit)
        lu = diffuse(free, prob.goal_rc, done, p.gamma, p.neighbours)
        while not np.isfinite(lu[s]) and done < limit:
            step = min(p.iterations, limit - done)
            lu = diffuse(free, prob.goal_rc, step, p.gamma, p.neighbours, log_u0=lu)
            done += step
        self.last_iterations = done
        return lu

    def _solve(self, prob: Problem) -> np.ndarray:
        p = self.params
        lu = self.field(prob)
        self.last_field = lu
        cells = ascend(lu, prob.start_rc, prob.goal_rc, ~prob.inflated)
        if cells is None:
            raise NoPathFound(
                f"diffusion: the start is unreached after {self.last_iterations} updates of a "
                f"{prob.inflated.shape} window (max_iterations, max_work), or the ascent stalled"
            )
        res = prob.win.resolution
        dist = None
        if p.segment_keep > 0:
            dist = prob.distance()
        cap = self.ctx.robot.radius + p.margin + p.segment_keep
        tol, min_len = p.segment_tol / res, p.segment_min_len / res
        return segments(cells, prob.inflated, tol, min_len, p.segment_mode, dist, cap, 0.5 * res)

    def plan(
        self,
        fused: FusedGrid,
        roadmap: Roadmap | None,
        start: tuple[float, float],
        goal: tuple[float, float],
    ) -> Path:
        """Plan from start to goal (map frame, metres); raises the typed planning errors."""
        return plan_path(fused, start, goal, self._solve, self.params, self.ctx.robot.radius)


@hookimpl
def ace_planner_plugins() -> list[StagePlugin]:
    return [
        StagePlugin(
            name="diffusion",
            stage="planner",
            factory=Diffusion,
            params=DiffusionParams,
            summary="unsteady diffusion from the goal, steepest ascent, segments (local)",
        )
    ]
