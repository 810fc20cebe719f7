"""The clearance rule of the grid planners (planner/common.py): grid_astar's clearance cost and
clearance-keeping string pulling, and the diffusion segments' corner-cutting check.

The scene is the narrow world's case that got grid_astar stuck on the course: a sidewalk
with a bench leaving a gap a little wider than the robot plus its inflation margin.
"""

from __future__ import annotations

import numpy as np
import pytest
from ace_bt_plugins.planner.common import clearance_penalty, pull_keeping_clearance
from ace_bt_plugins.planner.diffusion import Diffusion, DiffusionParams
from ace_bt_plugins.planner.diffusion_core import segments
from ace_bt_plugins.planner.grid_astar import GridAstar, GridAstarParams, astar_cells
from scipy.spatial import cKDTree

from ace_bt.grid import OccupancyGrid
from ace_bt.gridops import distance_m, resample_polyline
from ace_bt.messages import FusedGrid
from ace_bt.stages import StageContext

RES = 0.1
INFLATION = 0.45  # robot radius 0.4 + the default margin 0.05


def _ctx() -> StageContext:
    return StageContext(rng=np.random.default_rng(0))


def _bench_sidewalk() -> OccupancyGrid:
    """Facade cells at y = -0.05, curb cells at y = 2.05 (cell centres 2.1 m apart); a bench
    against the facade from x = 5 to 7 whose front cells lie at y = 0.65: the gap between
    cell centres there is 1.4 m, its middle 0.7 m from both."""
    p = np.zeros((40, 140), dtype=np.float32)  # origin (-1, -1): row r ↔ y = -1 + 0.1 r + 0.05
    p[:10, :] = 1.0  # facade: y < 0
    p[31:, :] = 1.0  # curb: y > 2.0
    p[10:17, 60:80] = 1.0  # bench: x 5..7, y 0..0.7
    g = OccupancyGrid((-1.0, -1.0), RES, p)
    g.observed[:] = True
    return g


def _dist_along(grid: OccupancyGrid, waypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact distance from points along the path to the nearest occupied cell centre (m)."""
    occ = grid.cell_to_world(np.argwhere(grid.prob >= 0.65))
    pts = resample_polyline(waypoints, 0.02)
    return cKDTree(occ).query(pts)[0], pts


def _y_at(waypoints: np.ndarray, x: float) -> float:
    pts = resample_polyline(waypoints, 0.02)
    return float(pts[np.argmin(np.abs(pts[:, 0] - x)), 1])


START, GOAL = (1.0, 0.5), (11.0, 0.5)  # near the facade, as a course along it puts them


def test_grid_astar_passes_the_bench_through_the_middle_of_the_gap():
    grid = _bench_sidewalk()
    fused = FusedGrid(0.0, grid, None)
    hug = GridAstar(GridAstarParams(clearance_weight=0.0), _ctx()).plan(fused, None, START, GOAL)
    mid = GridAstar(GridAstarParams(clearance_weight=1.0), _ctx()).plan(fused, None, START, GOAL)
    # the textbook baseline runs along the bench's inflation ...
    assert _y_at(hug.waypoints, 6.0) == pytest.approx(0.65 + INFLATION, abs=0.06)
    # ... the clearance cost takes the middle of the gap, 0.7 m from both sides
    assert _y_at(mid.waypoints, 6.0) == pytest.approx(1.35, abs=0.06)
    d_hug, p_hug = _dist_along(grid, hug.waypoints)
    d_mid, p_mid = _dist_along(grid, mid.waypoints)
    along = (p_mid[:, 0] > 5.7) & (p_mid[:, 0] < 7.0)  # beside the bench's front
    assert d_mid[along].min() >= 0.65
    assert d_mid[(p_mid[:, 0] > 4.5) & (p_mid[:, 0] < 7.5)].min() >= 0.58  # its corners too
    assert d_hug[(p_hug[:, 0] > 5.0) & (p_hug[:, 0] < 7.0)].min() < 0.52
    # still nowhere inside the inflation, still few waypoints, hardly longer
    assert d_mid.min() >= INFLATION - 1e-6
    assert len(mid.waypoints) <= 8
    assert mid.length <= 1.05 * hug.length


def test_grid_astar_keeps_clearance_ref_beyond_the_inflation_where_space_allows():
    grid = _bench_sidewalk()
    fused = FusedGrid(0.0, grid, None)
    p = GridAstar(GridAstarParams(clearance_weight=1.0), _ctx()).plan(fused, None, START, GOAL)
    d, pts = _dist_along(grid, p.waypoints)
    # away from the ends (which lie 0.55 m from the facade) and the bench, the 2.1 m
    # sidewalk leaves room for 0.45 + 0.3 = 0.75 m on the path
    free_run = (pts[:, 0] > 2.5) & (pts[:, 0] < 4.0) | (pts[:, 0] > 8.0) & (pts[:, 0] < 9.5)
    assert d[free_run].min() >= 0.75 - 0.06


def test_cost_must_be_at_least_one_on_free_cells():
    free = np.ones((5, 5), dtype=bool)
    with pytest.raises(ValueError):
        astar_cells(free, (0, 0), (4, 4), np.full((5, 5), 0.5))
    cells = astar_cells(free, (0, 0), (4, 4), np.ones((5, 5)))
    assert tuple(cells[0]) == (0, 0) and tuple(cells[-1]) == (4, 4)


def test_clearance_penalty_is_one_at_the_inflation_and_zero_beyond_ref():
    d = np.array([0.0, 0.45, 0.6, 0.75, 2.0, np.inf])
    assert clearance_penalty(d, 0.45, 0.3).tolist() == pytest.approx([1, 1, 0.5, 0, 0, 0])
    assert not clearance_penalty(d, 0.45, 0.0).any()


def _corner():
    """A convex corner: blocked where x < 0 and y < 0 (cells), free elsewhere in 60 × 60."""
    blocked = np.zeros((60, 60), dtype=bool)
    blocked[:30, :30] = True  # rows = y, cols = x
    return blocked


def _around_corner(blocked: np.ndarray, keep_m: float) -> np.ndarray:
    """A cell path round the corner cell (29, 29) at ``keep_m`` from it: up the right face,
    a quarter arc, then left along the top face (rows, cols)."""
    k = keep_m / RES
    up = np.stack([np.linspace(5, 29, 25), np.full(25, 29 + k)], axis=1)
    a = np.linspace(0, np.pi / 2, 40)
    arc = np.stack([29 + k * np.sin(a), 29 + k * np.cos(a)], axis=1)
    left = np.stack([np.full(25, 29 + k), np.linspace(29, 5, 25)], axis=1)
    cells = np.rint(np.concatenate([up, arc, left])).astype(int)
    keep = np.ones(len(cells), dtype=bool)
    keep[1:] = np.any(np.diff(cells, axis=0) != 0, axis=1)
    cells = cells[keep]
    assert not blocked[cells[:, 0], cells[:, 1]].any()
    return cells


@pytest.mark.parametrize("mode", ["deviation", "shortest"])
def test_diffusion_segments_do_not_cut_a_corner_nearer_than_the_cell_path(mode):
    blocked = _corner()
    dist = distance_m(blocked, RES)
    inflated = dist <= INFLATION + 1e-9
    cells = _around_corner(blocked, 0.8)
    own = dist[cells[:, 0], cells[:, 1]].min()
    tol = 3.0  # 0.3 m allowed deviation: a chord may cut the arc

    def least(seg):
        pts = resample_polyline(seg.astype(float), 0.2)
        rc = np.rint(pts).astype(int)
        return dist[rc[:, 0], rc[:, 1]].min()

    cut = segments(cells, inflated, tol, 3.0, mode)
    kept = segments(cells, inflated, tol, 3.0, mode, dist, INFLATION + 0.3, 0.5 * RES)
    assert least(cut) < min(own, INFLATION + 0.3) - 0.1  # without the check: cut
    assert least(kept) >= min(own, INFLATION + 0.3) - 0.5 * RES - 0.03  # with it: kept
    assert len(kept) <= len(cells) // 3


def test_pull_keeping_clearance_keeps_the_ends_and_the_clearance():
    blocked = _corner()
    dist = distance_m(blocked, RES)
    inflated = dist <= INFLATION + 1e-9
    cells = _around_corner(blocked, 0.7).astype(float)
    out = pull_keeping_clearance(cells, inflated, dist, INFLATION + 0.3, 0.5 * RES)
    assert np.array_equal(out[0], cells[0]) and np.array_equal(out[-1], cells[-1])
    pts = np.rint(resample_polyline(out, 0.2)).astype(int)
    assert dist[pts[:, 0], pts[:, 1]].min() >= 0.7 - 0.5 * RES - 0.03
    assert len(out) < len(cells) // 3


def test_diffusion_plans_the_bench_gap_without_coming_nearer_than_its_cell_path():
    grid = _bench_sidewalk()
    dif = Diffusion(DiffusionParams(), _ctx())
    p = dif.plan(FusedGrid(0.0, grid, None), None, START, GOAL)
    d, pts = _dist_along(grid, p.waypoints)
    assert d.min() >= INFLATION - 1e-6
    at_bench = (pts[:, 0] > 5.0) & (pts[:, 0] < 7.0)
    assert d[at_bench].min() >= 0.55
