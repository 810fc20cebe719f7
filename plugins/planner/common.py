"""What every built-in planner shares: the planning window, the endpoint rule, connectivity.

What it is: plain functions that turn (grid, start, goal) into a :class:`Problem` inside a
crop window (never the whole city), apply one documented rule for starts and goals near
obstacles, and decide quickly whether growing the window can help. What it is not: a search
(each planner module has its own).

Endpoint rule (the same for start and goal):

* a point whose cell is occupied in the raw grid (``p >= P_OCC``, no inflation) is *really
  occupied*: :class:`~ace_bt.errors.StartOccupied` / :class:`~ace_bt.errors.GoalOccupied`
  (cells beyond the grid are unknown, hence free);
* a point inside the inflated region but not in a raw occupied cell *escapes*: it is joined
  by a straight segment to the nearest cell outside the inflated region, if that cell lies
  within ``escape_m`` and the segment crosses no raw occupied cell; the search starts (or
  ends) there. The path then begins at the true start and ends at the escaped goal (the
  robot stops just outside the inflated region instead of touching the obstacle). If no cell
  qualifies, the point counts as occupied.

Clearance rule (grid_astar, the diffusion planner's segments; visibility_voronoi's edge cost is
the same penalty): the inflation is the hard limit, but a path that runs along it leaves the
robot a few centimetres from a cell that may stand for an obstacle's edge half a cell nearer,
drawn at a pose that may be off by more. So where the space allows, paths keep
``clearance_ref`` beyond the inflation: :func:`clearance_penalty` is 1 at the inflation and falls
linearly to 0 at ``clearance_ref`` beyond it (what a cost-based search pays extra per metre),
and :func:`pull_keeping_clearance` straightens a cell path without bringing any part of it
nearer to the obstacles than the cell path came over the same stretch (capped at
``clearance_ref`` beyond the inflation, beyond which straightening is free).

Window rule: plan inside the box around start and goal plus ``margin_m``; if the start's free
component in that window does not contain the goal but both the start's and the goal's
components touch the window's border, double the margin and retry (up to ``max_window_m``);
otherwise one of them is enclosed, no path exists anywhere, and
:class:`~ace_bt.errors.NoPathFound` is raised at once. (Beyond the grid everything is unknown,
hence free, so growth ends at the latest once the window holds the whole grid.)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy import ndimage

from ace_bt.errors import GoalOccupied, NoPathFound, PlanningError, StartOccupied
from ace_bt.grid import P_OCC, OccupancyGrid
from ace_bt.gridops import (
    Window,
    blocked_in_window,
    distance_m,
    line_of_sight,
    segment_min,
    window_around,
)
from ace_bt.messages import FusedGrid, Path

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class Problem:
    """One planning query inside one window.

    Attributes:
        win: the crop window.
        raw: raw blocked cells of the window (``p >= p_occ``).
        inflated: ``raw`` inflated by the robot radius plus the margin.
        start_xy, goal_xy: the query's metric points.
        start_rc, goal_rc: integer window cells the search starts and ends at (after escape).
        start_escaped, goal_escaped: whether the endpoint rule moved the point.
        dist: distance (m) from each window cell to the nearest raw obstacle, counting the
            obstacles just outside the window too (exact up to :data:`DIST_PAD_M` beyond the
            inflation); None when the caller built the rasters itself.
    """

    win: Window
    raw: np.ndarray
    inflated: np.ndarray
    start_xy: np.ndarray
    goal_xy: np.ndarray
    start_rc: tuple[int, int]
    goal_rc: tuple[int, int]
    start_escaped: bool
    goal_escaped: bool
    dist: np.ndarray | None = None

    def distance(self) -> np.ndarray:
        """:attr:`dist`, or (when the caller built the rasters itself) the distance to the
        nearest raw obstacle within the window alone."""
        return self.dist if self.dist is not None else distance_m(self.raw, self.win.resolution)

    def waypoints(self, rc_path: np.ndarray) -> np.ndarray:
        """Metric waypoints for a window (row, col) path from start_rc to goal_rc: the true
        start first (replacing the start cell's centre unless the start escaped), and the true
        goal last unless the goal escaped (then the path ends at its free cell)."""
        xy = self.win.to_xy(np.asarray(rc_path, dtype=float))
        if len(xy) == 0:
            xy = self.win.to_xy(np.array([self.start_rc, self.goal_rc], dtype=float))
        if not self.goal_escaped:
            xy[-1] = self.goal_xy
        if self.start_escaped:
            xy = np.concatenate([self.start_xy[None, :], xy])
        else:
            xy[0] = self.start_xy
        if len(xy) == 1:
            xy = np.concatenate([xy, xy])
        return xy


@dataclass(frozen=True)
class WindowPlanParams:
    """The parameters every window planner shares (:func:`plan_path`); a planner's own
    parameter class extends it and may redeclare a field to change its default."""

    margin: float = 0.05
    """Extra inflation beyond the robot radius (m)."""
    p_occ: float = P_OCC
    """Occupancy threshold."""
    window_margin: float = 10.0
    """Margin (m) of the first planning window around start and goal; doubled on need."""
    max_window: float = 400.0
    """Largest window side (m) before giving up with no_path."""


@dataclass(frozen=True)
class ClearancePlanParams(WindowPlanParams):
    """:class:`WindowPlanParams` plus the clearance rule (module docstring)."""

    clearance_weight: float = 1.0
    """Extra cost per metre where the clearance beyond the inflation is below
    ``clearance_ref`` (0: plain length, paths hug the inflated obstacles)."""
    clearance_ref: float = 0.3
    """Clearance beyond the inflation (m) at which that extra cost vanishes, and up to which
    straightening a path keeps the clearance the path had."""


def clearance_penalty(dist_m: np.ndarray, inflation_m: float, ref_m: float) -> np.ndarray:
    """Per-cell low-clearance penalty in [0, 1]: 1 at (and inside) the inflation, falling
    linearly to 0 at ``ref_m`` beyond it. ``dist_m``: distance to the nearest raw obstacle
    cell (:func:`ace_bt.gridops.distance_m`). ``ref_m <= 0``: all zero."""
    if ref_m <= 0:
        return np.zeros(dist_m.shape, dtype=np.float32)
    return np.clip(1.0 - (dist_m - inflation_m) / ref_m, 0.0, 1.0).astype(np.float32)


def pull_keeping_clearance(
    rc: np.ndarray,
    inflated: np.ndarray,
    dist_m: np.ndarray,
    cap_m: float,
    slack_m: float,
    step: float = 0.5,
) -> np.ndarray:
    """Greedy string pulling that keeps clearance (module docstring, "Clearance rule").

    From each kept vertex jump to the farthest later vertex j such that the segment crosses no
    ``inflated`` cell and its least ``dist_m`` (sampled as in :func:`line_of_sight`) is at least
    the least ``dist_m`` of the vertices it replaces, capped at ``cap_m``, less ``slack_m``
    (the sampling's rounding: half a cell). Keeps both ends; the next vertex is always
    reachable, so the result has no collision the input did not have.

    Args:
        rc: (K, 2) continuous window (row, col) polyline, e.g. a cell path.
        inflated: the hard limit (True = blocked).
        dist_m: distance to the nearest raw obstacle (m), same raster.
        cap_m: clearance beyond which straightening is not restricted.
        slack_m: tolerance of the comparison (m).
    """
    rc = np.asarray(rc, dtype=float)
    n = len(rc)
    if n <= 2:
        return rc.copy()
    cells = np.clip(np.rint(rc).astype(np.int64), 0, np.array(dist_m.shape) - 1)
    d = np.minimum(dist_m[cells[:, 0], cells[:, 1]], cap_m)
    keep = [0]
    i = 0
    while i < n - 1:
        cand = np.arange(i + 1, n)
        a = np.repeat(rc[i : i + 1], len(cand), axis=0)
        need = np.minimum.accumulate(d[i:])[1:] - slack_m
        ok = line_of_sight(inflated, a, rc[cand], step)
        ok &= segment_min(dist_m, a, rc[cand], step) >= need
        ok[0] = True  # the next vertex is always reachable along the input
        j = int(cand[np.nonzero(ok)[0].max()])
        keep.append(j)
        i = j
    return rc[keep]


def resolve_endpoint(
    raw: np.ndarray,
    inflated: np.ndarray,
    rc: np.ndarray,
    resolution: float,
    escape_m: float,
    error: type[PlanningError],
) -> tuple[int, int]:
    """Apply the endpoint rule (module docstring) to one continuous window point.

    Returns:
        The integer cell the search uses.

    Raises:
        error: if the point is really occupied or cannot escape.
    """
    cell = np.floor(np.asarray(rc, dtype=float) + 0.5).astype(int)
    r, c = int(cell[0]), int(cell[1])
    rows, cols = raw.shape
    if not (0 <= r < rows and 0 <= c < cols):
        raise error(f"point at window cell {(r, c)} is outside the planning window")
    if raw[r, c]:
        raise error(f"cell {(r, c)} is occupied")
    if not inflated[r, c]:
        return (r, c)
    k = int(np.ceil(escape_m / resolution))
    r0, r1, c0, c1 = max(r - k, 0), min(r + k + 1, rows), max(c - k, 0), min(c + k + 1, cols)
    free = ~inflated[r0:r1, c0:c1]
    fr, fc = np.nonzero(free)
    if len(fr) == 0:
        raise error(f"cell {(r, c)} is inside the inflated obstacles with no free cell near")
    fr, fc = fr + r0, fc + c0
    d2 = (fr - r) ** 2 + (fc - c) ** 2
    order = np.argsort(d2, kind="stable")
    order = order[d2[order] <= k * k]
    if len(order) == 0:
        raise error(f"cell {(r, c)}: no free cell within {escape_m:.2f} m")
    cand = np.stack([fr[order], fc[order]], axis=1)
    ok = line_of_sight(raw, np.repeat([[r, c]], len(cand), axis=0), cand)
    if not ok.any():
        raise error(f"cell {(r, c)}: every escape to free space crosses an obstacle")
    best = cand[int(np.argmax(ok))]
    return (int(best[0]), int(best[1]))


DIST_PAD_M = 1.0
"""How far beyond the inflation :func:`make_problem` looks outside the window for obstacles."""


def make_problem(
    grid: OccupancyGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    win: Window,
    inflation_m: float,
    p_occ: float,
    escape_m: float,
) -> Problem:
    """Crop, inflate and resolve both endpoints (raises the typed errors).

    The inflation and the distance map are computed on the window padded by the inflation plus
    :data:`DIST_PAD_M`, so that an obstacle just outside the window still inflates into it (a
    path along the window's edge once passed 0.3 m from such a cell's centre)."""
    res = grid.resolution
    pad = int(np.ceil((inflation_m + DIST_PAD_M) / res)) + 1
    big = Window(
        win.row0 - pad, win.row1 + pad, win.col0 - pad, win.col1 + pad, win.grid_origin, res
    )
    raw_big = blocked_in_window(grid, big, p_occ)
    inner = (slice(pad, pad + win.shape[0]), slice(pad, pad + win.shape[1]))
    raw = raw_big[inner]
    if raw_big.any():
        dist = distance_m(raw_big, res)[inner]
        inflated = dist <= inflation_m + 1e-9  # as gridops.inflate
    else:
        dist = np.full(win.shape, np.inf)
        inflated = raw.copy()
    prob = problem_from(win, raw, inflated, start, goal, escape_m)
    return replace(prob, dist=dist)


def outside_inflation(
    grid: OccupancyGrid, win: Window, inflation_m: float, p_occ: float = P_OCC
) -> np.ndarray:
    """(rows, cols) of ``win``: the cells within ``inflation_m`` of a blocked cell just
    outside the window. A planner that inflates its own crop (visibility_voronoi keeps one
    crop and its graph across queries) ORs this in, or a path along the window's edge passes
    an obstacle just beyond it closer than the inflation. Only the four border strips are
    cropped and inflated (each ``2·pad`` cells wide), so this costs far less than padding
    the whole window."""
    res = grid.resolution
    pad = int(np.ceil(inflation_m / res)) + 1
    rows, cols = win.shape
    band = np.zeros((rows, cols), dtype=bool)
    r0, r1, c0, c1 = win.row0, win.row1, win.col0, win.col1
    strips = (
        (r0 - pad, r0 + pad, c0 - pad, c1 + pad),
        (r1 - pad, r1 + pad, c0 - pad, c1 + pad),
        (r0 - pad, r1 + pad, c0 - pad, c0 + pad),
        (r0 - pad, r1 + pad, c1 - pad, c1 + pad),
    )
    for a0, a1, b0, b1 in strips:
        raw = blocked_in_window(grid, Window(a0, a1, b0, b1, win.grid_origin, res), p_occ)
        # the strip's part inside the window, in strip and in window cells
        i0, i1, j0, j1 = max(r0, a0), min(r1, a1), max(c0, b0), min(c1, b1)
        inner = (slice(i0 - a0, i1 - a0), slice(j0 - b0, j1 - b0))
        raw[inner] = False  # obstacles inside the window are the planner's own
        if not raw.any():
            continue
        near = distance_m(raw, res) <= inflation_m + 1e-9
        band[i0 - r0 : i1 - r0, j0 - c0 : j1 - c0] |= near[inner]
    return band


def problem_from(
    win: Window,
    raw: np.ndarray,
    inflated: np.ndarray,
    start: tuple[float, float],
    goal: tuple[float, float],
    escape_m: float,
) -> Problem:
    """A :class:`Problem` on already cropped rasters (resolves both endpoints)."""
    res = win.resolution
    s_xy = np.asarray(start, dtype=float)
    g_xy = np.asarray(goal, dtype=float)
    s_rc = resolve_endpoint(raw, inflated, win.to_rc(s_xy), res, escape_m, StartOccupied)
    g_rc = resolve_endpoint(raw, inflated, win.to_rc(g_xy), res, escape_m, GoalOccupied)
    s_moved = tuple(int(v) for v in win.to_cell(s_xy)) != s_rc
    g_moved = tuple(int(v) for v in win.to_cell(g_xy)) != g_rc
    return Problem(win, raw, inflated, s_xy, g_xy, s_rc, g_rc, s_moved, g_moved)


def connectivity(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> tuple[bool, bool]:
    """(a and b lie in one 8-connected free component, growing the window could join them).

    Growing can help only if both a's and b's components touch the window's border.
    """
    labels, _ = ndimage.label(free, structure=_EIGHT)
    la, lb = labels[a], labels[b]
    same = la != 0 and la == lb
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    open_ = la != 0 and lb != 0 and la in border and lb in border
    return bool(same), bool(open_)


def plan_growing(
    grid: OccupancyGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    solve: Callable[[Problem], np.ndarray],
    *,
    inflation_m: float,
    p_occ: float,
    escape_m: float,
    margin_m: float,
    max_window_m: float,
    min_size_m: float = 0.0,
) -> np.ndarray:
    """Run ``solve`` in growing windows (module docstring) and return metric waypoints.

    ``solve(problem)`` returns window (row, col) cells from start_rc to goal_rc and may
    raise :class:`NoPathFound`; it is called only when start and goal are connected.
    """
    pts = np.array([start, goal], dtype=float)
    margin = margin_m
    while True:
        win = window_around(grid, pts, margin, min_size_m=min_size_m)
        prob = make_problem(grid, start, goal, win, inflation_m, p_occ, escape_m)
        same, open_border = connectivity(~prob.inflated, prob.start_rc, prob.goal_rc)
        if same:
            return prob.waypoints(solve(prob))
        size = max(win.extent[2] - win.extent[0], win.extent[3] - win.extent[1])
        if not open_border or size >= max_window_m:
            raise NoPathFound(f"no path from {tuple(start)} to {tuple(goal)} (window {size:.0f} m)")
        margin *= 2


def plan_path(
    fused: FusedGrid,
    start: tuple[float, float],
    goal: tuple[float, float],
    solve: Callable[[Problem], np.ndarray],
    params: WindowPlanParams,
    robot_radius: float,
) -> Path:
    """The ``plan`` of a window planner: inflate by the robot radius plus ``params.margin``
    and run ``solve`` in growing windows."""
    inflation = robot_radius + params.margin
    waypoints = plan_growing(
        fused.grid,
        start,
        goal,
        solve,
        inflation_m=inflation,
        p_occ=params.p_occ,
        escape_m=inflation + fused.grid.resolution,
        margin_m=params.window_margin,
        max_window_m=params.max_window,
    )
    return Path(stamp=fused.stamp, waypoints=waypoints)
