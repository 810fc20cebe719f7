"""Planner benchmarks (issue 5): prints figures and ratios measured in one run.

Run: ``.venv/bin/python bench/bench_planner.py [--quick]``

1. diffusion: time per cell-iteration; the paper's case (8000 cells of 10 cm, 400 iterations;
   the paper reports 2.5 s on a 90 MHz Pentium).
2. diffusion steady state on a 40 m × 40 m window at 0.1 m vs scikit-fmm's travel time on the
   same free mask and goal: one query (factorise + solve) and another goal with the
   factorisation kept, per solver ("fronts", "superlu") and beside the previous solve, plus
   the accuracy in log u against the previous solve; and the fronts solver with the
   process's default OpenBLAS threads beside the one thread it pins (blas_threads).
3. per planner, over 10 fixed start–goal pairs on the default (munich_mini) and the
   narrow-sidewalk worlds (truth rasters at 0.1 m): path length relative to grid_astar and
   clearance (distance from the path to the nearest true obstacle minus the robot radius;
   minimum and mean), with the narrow-sidewalk goal checked.
4. one visibility_voronoi query inside a 60 m window with the graph cached, and the re-plan
   after a local change (incremental graph update).

Start–goal pairs: course waypoints i and i + 2 (i = 0..9, wrapping), each moved to the cell of
largest clearance within 1.5 m that it sees (course points hug the furniture on purpose; the
clearance of a path is bounded by that of its ends for every planner alike).
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time
from pathlib import Path

import numpy as np
from ace_bt_plugins.planner.diffusion import Diffusion, DiffusionParams
from ace_bt_plugins.planner.diffusion_core import (
    SteadyStateSolver,
    ascend,
    diffuse,
    steady_state,
)
from ace_bt_plugins.planner.diffusion_nd import NestedDissection
from ace_bt_plugins.planner.grid_astar import GridAstar, GridAstarParams
from ace_bt_plugins.planner.visibility_voronoi import VisibilityVoronoi, VisibilityVoronoiParams

from ace_bt.grid import OccupancyGrid
from ace_bt.gridops import distance_m, line_of_sight, path_clearance
from ace_bt.messages import FusedGrid
from ace_bt.stages import StageContext

ROOT = Path(__file__).resolve().parents[1]
RADIUS = 0.4


def _best(fn, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def bench_diffusion() -> None:
    print("== diffusion (unsteady update)")
    free = np.ones((80, 100), bool)  # 8000 cells of 10 cm
    free[20:60, 45:50] = False
    t = _best(lambda: diffuse(free, (40, 5), 400, 0.01))
    n = free.size * 400
    print(
        f"paper case 8000 cells x 400 iterations: {t * 1e3:.1f} ms "
        f"({t / n * 1e9:.2f} ns per cell-iteration); paper 2.5 s -> {2.5 / t:.0f}x faster"
    )
    big = np.ones((400, 400), bool)
    big[100:300, 190:200] = False
    t = _best(lambda: diffuse(big, (200, 20), 100, 0.01), repeat=3)
    print(
        f"400x400 window x 100 iterations: {t * 1e3:.1f} ms "
        f"({t / (big.size * 100) * 1e9:.2f} ns per cell-iteration)"
    )


def _dirichlet_mmd(free: np.ndarray, goal: tuple[int, int], gamma: float) -> np.ndarray:
    """The previous steady-state solve (for comparison): the Dirichlet system on the goal's
    component, spsolve with minimum-degree ordering."""
    from scipy import ndimage, sparse
    from scipy.sparse.linalg import spsolve

    lab, _ = ndimage.label(free, structure=np.ones((3, 3), bool))
    unknown = lab == lab[goal]
    unknown[goal] = False
    rows, cols = free.shape
    idx = -np.ones((rows, cols), np.int64)
    n = int(unknown.sum())
    idx[unknown] = np.arange(n)
    ur, uc = np.nonzero(unknown)
    ii, jj, rhs = [], [], np.zeros(n)
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if not (dr or dc):
                continue
            vr, vc = ur + dr, uc + dc
            inside = (vr >= 0) & (vr < rows) & (vc >= 0) & (vc < cols)
            vr, vc, src = vr[inside], vc[inside], idx[ur[inside], uc[inside]]
            j = idx[vr, vc]
            ii.append(src[j >= 0])
            jj.append(j[j >= 0])
            np.add.at(rhs, src[(vr == goal[0]) & (vc == goal[1])], 1.0)
    i = np.concatenate([*ii, np.arange(n)])
    j = np.concatenate([*jj, np.arange(n)])
    v = np.concatenate([-np.ones(len(i) - n), np.full(n, 8 + 9 * gamma)])
    u = spsolve(sparse.csc_matrix((v, (i, j)), shape=(n, n)), rhs, permc_spec="MMD_AT_PLUS_A")
    out = np.full(free.shape, -np.inf)
    out[goal] = 0.0
    with np.errstate(divide="ignore"):
        out[unknown] = np.log(np.maximum(u, 0.0))
    return out


def bench_steady() -> None:
    import skfmm

    print("== diffusion steady state vs scikit-fmm, 40 m x 40 m at 0.1 m (400 x 400 cells)")
    free = np.ones((400, 400), bool)
    free[100:300, 190:200] = False
    free[50:60, 50:150] = False
    goal, goal2, start = (200, 20), (20, 380), (380, 380)
    phi = np.ones(free.shape)
    phi[goal] = -1.0
    masked = np.ma.MaskedArray(phi, ~free)
    speed = np.ones(free.shape)
    ref = _dirichlet_mmd(free, goal, 0.01)
    ok = np.isfinite(ref)
    t_fmm = _best(lambda: skfmm.travel_time(masked, speed, dx=0.1), repeat=5)
    t_old = _best(lambda: _dirichlet_mmd(free, goal, 0.01), repeat=2)
    print(
        f"skfmm.travel_time {t_fmm * 1e3:.1f} ms; previous solve "
        f"(Dirichlet, SuperLU MMD) {t_old * 1e3:.0f} ms = {t_old / t_fmm:.1f}x"
    )
    for method in ("fronts", "superlu"):
        t_one = _best(lambda m=method: steady_state(free, goal, 0.01, method=m), repeat=2)
        solver = SteadyStateSolver(free, 0.01, method=method)
        t_again = _best(lambda s=solver: s.log_field(goal2), repeat=3)
        lu = solver.log_field(goal)
        err = float(np.max(np.abs(lu[ok] - ref[ok])))
        same = np.array_equal(ascend(lu, start, goal, free), ascend(ref, start, goal, free))
        print(
            f"steady {method:7s}: one query {t_one * 1e3:.0f} ms = "
            f"{t_one / t_fmm:.1f}x skfmm (goal <= 10x); another goal, factorisation "
            f"kept {t_again * 1e3:.0f} ms = {t_again / t_fmm:.1f}x; "
            f"max |d log u| vs previous {err:.1e}, same path {same}"
        )
    # why the fronts solver pins OpenBLAS to one thread: the same query with the process's
    # default thread count (all cores), as it ran before
    t_multi = _best(lambda: NestedDissection(free, 0.01, threads=None).solve(goal), repeat=2)
    t_single = _best(lambda: NestedDissection(free, 0.01, threads=1).solve(goal), repeat=2)
    print(
        f"fronts factorise + solve with the default BLAS threads {t_multi * 1e3:.0f} ms, "
        f"with one {t_single * 1e3:.0f} ms (shipped): {t_multi / t_single:.1f}x"
    )


def _world_grid(name: str) -> tuple[OccupancyGrid, list[tuple[float, float]]]:
    from ace_bt.sim import Simulator, load_world

    sim = Simulator(load_world(ROOT / "worlds" / name), 1)
    return sim.truth_raster(0.1), sim.course_in_map_frame()


def _settle(grid: OccupancyGrid, dist: np.ndarray, xy, radius: float = 1.5):
    """The cell of largest clearance within ``radius`` of xy that xy sees."""
    rc = grid.world_to_cell(np.array([xy]))[0]
    k = int(radius / grid.resolution)
    rr, cc = np.mgrid[-k : k + 1, -k : k + 1]
    ok = rr**2 + cc**2 <= k * k
    cand = np.stack([rr[ok] + rc[0], cc[ok] + rc[1]], axis=1)
    cand = cand[grid.in_bounds(cand)]
    vis = line_of_sight(grid.prob >= 0.65, np.repeat(rc[None], len(cand), 0), cand)
    cand = cand[vis]
    best = cand[np.argmax(dist[cand[:, 0], cand[:, 1]])]
    return tuple(float(v) for v in grid.cell_to_world(best))


def _pairs(grid, course):
    dist = distance_m(grid.prob >= 0.65, grid.resolution)
    n = len(course)
    return [
        (_settle(grid, dist, course[i % n]), _settle(grid, dist, course[(i + 2) % n]))
        for i in range(10)
    ]


def _ceiling(grid: OccupancyGrid, dist: np.ndarray, s, g) -> float:
    """The best minimum clearance any path from s to g can have (the bottleneck: largest c
    with s and g connected through cells of clearance >= c), by bisection."""
    from scipy import ndimage

    clear = dist - grid.resolution / 2 - RADIUS
    a, b = grid.world_to_cell(np.array([s, g]))
    lo, hi = 0.0, float(min(clear[a[0], a[1]], clear[b[0], b[1]]))
    for _ in range(14):
        mid = (lo + hi) / 2
        lab, _ = ndimage.label(clear >= mid, structure=np.ones((3, 3), bool))
        if lab[a[0], a[1]] and lab[a[0], a[1]] == lab[b[0], b[1]]:
            lo = mid
        else:
            hi = mid
    return lo


def _planners(quick: bool):
    ctx = StageContext(rng=np.random.default_rng(0))
    out = {
        "grid_astar": GridAstar(GridAstarParams(), ctx),
        "visibility_voronoi": VisibilityVoronoi(VisibilityVoronoiParams(), ctx),
        "vis_vor(paper,w=0)": VisibilityVoronoi(VisibilityVoronoiParams(clearance_weight=0.0), ctx),
    }
    if not quick:
        out["diffusion"] = Diffusion(DiffusionParams(), ctx)
    return out


def bench_worlds(quick: bool) -> None:
    for world in ("munich_mini.yaml", "narrow.yaml"):
        grid, course = _world_grid(world)
        blocked = grid.prob >= 0.65
        fused = FusedGrid(0.0, grid, None)
        pairs = _pairs(grid, course)
        print(f"== {world}: 10 start-goal pairs, truth raster {grid.shape} at 0.1 m")
        res = {}
        for name, pl in _planners(quick).items():
            rows = []
            for s, g in pairs:
                t = time.perf_counter()
                try:
                    p = pl.plan(fused, None, s, g)
                except Exception as e:
                    rows.append((np.nan, np.nan, np.nan, time.perf_counter() - t, type(e).__name__))
                    continue
                dt = time.perf_counter() - t
                c = path_clearance(p.waypoints, blocked, grid.origin, grid.resolution) - RADIUS
                rows.append((p.length, c.min(), c.mean(), dt, ""))
            res[name] = rows
        base = np.array([r[0] for r in res["grid_astar"]])
        base_min = np.array([r[1] for r in res["grid_astar"]])
        print(
            f"{'planner':22s} {'len/astar':>9s} {'(max)':>6s} {'min clr':>8s} {'worst':>6s} "
            f"{'mean clr':>8s} {'min/astar':>9s} {'ms/plan':>8s} fails"
        )
        for name, rows in res.items():
            ln = np.array([r[0] for r in rows])
            mn = np.array([r[1] for r in rows])
            me = np.array([r[2] for r in rows])
            ms = np.array([r[3] for r in rows]) * 1e3
            fails = [r[4] for r in rows if r[4]]
            rel = ln / base
            ratio = mn / np.maximum(base_min, 1e-3)
            print(
                f"{name:22s} {np.nanmean(rel):9.3f} {np.nanmax(rel):6.3f} "
                f"{np.nanmean(mn):8.3f} {np.nanmin(mn):6.3f} {np.nanmean(me):8.3f} "
                f"{np.nanmedian(ratio):9.2f} {np.nanmedian(ms):8.0f} {fails or ''}"
            )
        dist = distance_m(blocked, grid.resolution)
        ceil = np.array([_ceiling(grid, dist, s, g) for s, g in pairs])
        print(
            f"{'best possible':22s} {'':9s} {'':6s} {np.mean(ceil):8.3f} {np.min(ceil):6.3f} "
            "(bottleneck clearance of each pair)"
        )
        if world == "narrow.yaml":
            for name in ("visibility_voronoi", "vis_vor(paper,w=0)"):
                rows = res[name]
                ln = np.array([r[0] for r in rows])
                mn = np.array([r[1] for r in rows])
                ok_len = np.nanmax(ln / base) <= 1.10
                ok_clr = np.all(mn >= 1.5 * base_min) and np.nanmin(mn) >= 0.15
                print(
                    f"narrow goal for {name}: length within 10%: {ok_len}; min clearance "
                    f">= 1.5x astar and >= 0.15 m on every pair: {ok_clr} "
                    f"(pairs passing: {int(np.sum((mn >= 1.5 * base_min) & (mn >= 0.15)))}/10)"
                )


def bench_query() -> None:
    print("== visibility_voronoi: one query in a 60 m window, graph cached")
    grid, course = _world_grid("munich_mini.yaml")
    fused = FusedGrid(0.0, grid, None)
    pairs = _pairs(grid, course)
    vv = VisibilityVoronoi(VisibilityVoronoiParams(), StageContext(rng=np.random.default_rng(0)))
    s, g = pairs[0]
    t = time.perf_counter()
    vv.plan(fused, None, s, g)
    build = time.perf_counter() - t
    x0, y0, x1, y1 = vv._cache.extent
    rng = np.random.default_rng(1)
    times = []
    dist = distance_m(grid.prob >= 0.65, 0.1)
    for _ in range(30):
        for _ in range(1000):
            a = rng.uniform([x0 + 12, y0 + 12], [x1 - 12, y1 - 12], (2, 2))
            rc = grid.world_to_cell(a)
            if grid.in_bounds(rc).all() and (dist[rc[:, 0], rc[:, 1]] > 0.6).all():
                break
        t = time.perf_counter()
        with contextlib.suppress(Exception):
            vv.plan(fused, None, tuple(a[0]), tuple(a[1]))
        times.append(time.perf_counter() - t)
        assert vv.last_retested == 0
    g2 = grid.copy()
    # a 1 m x 1 m box appears on free ground near the window's centre
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    rr, cc = np.nonzero(dist > 1.0)
    xy = grid.cell_to_world(np.stack([rr, cc], axis=1))
    k = int(np.argmin(np.hypot(xy[:, 0] - cx, xy[:, 1] - cy)))
    g2.prob[rr[k] - 5 : rr[k] + 5, cc[k] - 5 : cc[k] + 5] = 1.0
    t = time.perf_counter()
    vv.plan(FusedGrid(1.0, g2, None), None, s, g)
    upd = time.perf_counter() - t
    gsz = vv._cache.graph
    print(
        f"window {x1 - x0:.0f} m x {y1 - y0:.0f} m, {len(gsz.nodes)} nodes, "
        f"{len(gsz.edges)} edges; build {build * 1e3:.0f} ms"
    )
    print(
        f"cached query: median {statistics.median(times) * 1e3:.1f} ms, "
        f"max {max(times) * 1e3:.1f} ms (goal <= 20 ms)"
    )
    print(
        f"re-plan after a 1 m x 1 m change: {upd * 1e3:.0f} ms "
        f"({vv.last_retested} pairs re-tested); build/update {build / upd:.1f}x"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the diffusion planner on worlds")
    args = ap.parse_args()
    bench_diffusion()
    bench_steady()
    bench_query()
    bench_worlds(args.quick)


if __name__ == "__main__":
    main()
