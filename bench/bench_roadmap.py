"""Benchmark of the roadmap plugins (issue 5): prints figures and ratios measured in one run.

What it measures, on the same grids in one process:

1. extended_voronoi full build vs ``skimage.morphology.medial_axis`` of the free space (the
   goal: ratio <= 1.0), with ``skimage.morphology.skeletonize`` printed beside; both peers
   give only a pixel skeleton, ours includes the graph with clearances.
2. extended_voronoi incremental update after a 5 m x 5 m change vs a full build on a
   200 m x 150 m grid at 0.1 m (the goal: >= 20x), through the plugin (thresholding and the
   grid comparison included), and checks that the result equals a rebuild.
3. lvd: one local diagram at 20 cm vs 50 cm cells on a 20 m x 40 m window (the paper's
   100 x 200 cells; paper: 50 cm costs 20% of 20 cm), with the shape agreement.

Grids: a synthetic city (blocks, sidewalks with curbs and ramp gaps, poles, benches, parked
cars, noisy walls), the same city with its eastern third unknown, and, when the default world
and the simulator exist, the truth raster of ``worlds/munich_mini.yaml``.

Run: ``.venv/bin/python bench/bench_roadmap.py [--repeat N]``. Timings are wall-clock on a
shared machine: take the ratios, not the absolute numbers.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from ace_bt_plugins.roadmap.evg import ExtendedVoronoiGraph
from ace_bt_plugins.roadmap.extended_voronoi import ExtendedVoronoi, ExtendedVoronoiParams
from ace_bt_plugins.roadmap.lvd import Lvd
from ace_bt_plugins.roadmap.lvd_core import LvdParams, label_lvd, pool
from scipy.spatial import cKDTree
from skimage.morphology import medial_axis, skeletonize

from ace_bt.grid import OccupancyGrid
from ace_bt.messages import FusedGrid
from ace_bt.stages import StageContext
from ace_bt.testing.roadmap_grids import city, to_grid


def best(fn, repeat: int) -> float:
    """Best wall time of ``repeat`` calls (seconds)."""
    return interleaved([fn], repeat)[0]


def interleaved(fns, repeat: int) -> list[float]:
    """Best wall time of each function, the functions taking turns (so that a change of the
    machine's load hits all of them alike)."""
    times = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t)
    return [min(t) for t in times]


def grids(rng: np.random.Generator) -> list[tuple[str, OccupancyGrid, tuple[float, float]]]:
    """The benchmark grids, each with the centre of its LVD window (map frame)."""
    occ = city(200.0, 150.0, 0.1, rng)
    out = [("city 200x150 m", to_grid(occ, 0.1), (100.0, 75.0))]
    observed = np.ones(occ.shape, dtype=bool)
    observed[:, 2 * occ.shape[1] // 3 :] = False
    out.append(("city, east third unknown", to_grid(occ, 0.1, observed), (100.0, 75.0)))
    try:
        from ace_bt.paths import data_dir
        from ace_bt.sim.parse import load_world
        from ace_bt.sim.simulator import Simulator

        spec = load_world(data_dir("worlds") / "munich_mini.yaml")
        truth = Simulator(spec, 0).truth_raster(0.1)
        out.append(("munich_mini truth raster", truth, (0.0, 0.0)))  # around the start
    except Exception as exc:  # the world or the simulator is not there yet
        print(f"(munich_mini truth raster unavailable: {exc!r})")
    return out


def bench_full(name: str, grid: OccupancyGrid, repeat: int) -> None:
    occ = grid.occupied()
    free = ~occ
    params = ExtendedVoronoiParams()

    def ours():
        ExtendedVoronoiGraph(params).build(occ, grid.observed, grid.origin, grid.resolution)

    t_ours, t_ma, t_sk = interleaved(
        [ours, lambda: medial_axis(free), lambda: skeletonize(free)], repeat
    )
    g = ExtendedVoronoiGraph(params)
    g.build(occ, grid.observed, grid.origin, grid.resolution)
    rm = g.graph.roadmap(0.0)
    print(
        f"[full]  {name:28s} {grid.shape[1]}x{grid.shape[0]} cells: extended_voronoi "
        f"{t_ours * 1e3:7.1f} ms ({len(rm.nodes)} nodes, {len(rm.edges)} edges); "
        f"medial_axis {t_ma * 1e3:7.1f} ms; skeletonize {t_sk * 1e3:6.1f} ms"
    )
    print(
        f"        ratio ours/medial_axis = {t_ours / t_ma:.2f} (goal <= 1.0); "
        f"ours/skeletonize = {t_ours / t_sk:.2f}"
    )


def _changes(grid: OccupancyGrid, rng: np.random.Generator, n: int) -> list[OccupancyGrid]:
    """n successive grids, each one 5 m x 5 m window changed (a parked car, clutter, and the
    window observed)."""
    out = []
    cur = grid
    side = round(5.0 / grid.resolution)
    ny, nx = grid.shape
    for _ in range(n):
        nxt = cur.copy()
        r = int(rng.integers(0, ny - side))
        c = int(rng.integers(0, nx - side))
        win = nxt.prob[r : r + side, c : c + side]
        clutter = rng.random(win.shape) < 0.03
        win[clutter] = 1.0
        win[10:19, 5:27] = 1.0  # a car
        nxt.observed[r : r + side, c : c + side] = True
        out.append(nxt)
        cur = nxt
    return out


def bench_incremental(
    name: str, grid: OccupancyGrid, rng: np.random.Generator, n: int, repeat: int
) -> None:
    ctx = StageContext(np.random.default_rng(0))
    plugin = ExtendedVoronoi(ExtendedVoronoiParams(), ctx)
    t = time.perf_counter()
    plugin.update(FusedGrid(0.0, grid, None))
    t_full = time.perf_counter() - t
    steps = []
    last = grid
    for i, nxt in enumerate(_changes(grid, rng, n)):
        t = time.perf_counter()
        rm = plugin.update(FusedGrid(float(i + 1), nxt, None))
        steps.append(time.perf_counter() - t)
        last = nxt
    for _ in range(repeat):
        fresh = ExtendedVoronoi(ExtendedVoronoiParams(), ctx)
        t = time.perf_counter()
        ref = fresh.update(FusedGrid(0.0, last, None))
        t_full = min(t_full, time.perf_counter() - t)
    same = (plugin.evg.skeleton() == fresh.evg.skeleton()).all() and _canon(rm) == _canon(ref)
    med = float(np.median(steps))
    print(
        f"[incr]  {name:28s} full {t_full * 1e3:7.1f} ms; update after a 5x5 m change: "
        f"median {med * 1e3:5.1f} ms, max {max(steps) * 1e3:5.1f} ms over {n}; "
        f"speed-up {t_full / med:5.1f}x (goal >= 20x); equals rebuild: {same}"
    )


def _canon(rm) -> set:
    out = set()
    for p in rm.polylines:
        t = tuple(map(tuple, np.round(p, 4)))
        out.add(min(t, t[::-1]))
    return out


def bench_lvd(name: str, grid: OccupancyGrid, centre, repeat: int) -> None:
    params = LvdParams()
    ny, nx = grid.shape
    h, w = round(20.0 / grid.resolution), round(40.0 / grid.resolution)
    rc, cc = grid.world_to_cell(np.array(centre))
    r0 = int(np.clip(rc - h // 2, 0, ny - h))
    c0 = int(np.clip(cc - w // 2, 0, nx - w))
    occ = grid.occupied()[r0 : r0 + h, c0 : c0 + w]
    obs = grid.observed[r0 : r0 + h, c0 : c0 + w]
    runs = {}
    for cell in (0.2, 0.5):
        f = round(cell / grid.resolution)

        def run(f=f):
            return label_lvd(pool(occ, f), pool(obs, f), f * grid.resolution, params)

        runs[cell] = run
    times = dict(zip(runs, interleaved(list(runs.values()), 5 * repeat), strict=True))
    out = {cell: run() for cell, run in runs.items()}
    a, b = out[0.2].points()[1], out[0.5].points()[1]
    if len(a) and len(b):
        d_ab = cKDTree(b).query(a)[0]
        d_ba = cKDTree(a).query(b)[0]
        shape = (
            f"shape: 20->50 cm p95 {np.percentile(d_ab, 95):.2f} / max {d_ab.max():.2f} m, "
            f"50->20 cm p95 {np.percentile(d_ba, 95):.2f} / max {d_ba.max():.2f} m"
        )
    else:
        shape = "no Voronoi points"
    plugin = Lvd(LvdParams(), StageContext(np.random.default_rng(0)))
    steps = []
    for i in range(5):  # the robot moving 3 m between local models, as in the paper
        r = int(np.clip(rc + i * round(3.0 / grid.resolution), 0, ny - 1))
        c = int(np.clip(cc, 0, nx - 1))
        t = time.perf_counter()
        rm = plugin.update(FusedGrid(float(i), grid, (r, r + 1, c, c + 1)))
        steps.append(time.perf_counter() - t)
    model = (
        f"plugin update (30 m window + centre-of-mass merge) median "
        f"{np.median(steps) * 1e3:.1f} ms; model {len(rm.nodes)} centres, {len(rm.edges)} links"
    )
    print(
        f"[lvd]   {name:28s} 20x40 m window: 20 cm {out[0.2].labels.shape} "
        f"{times[0.2] * 1e3:6.1f} ms, 50 cm {out[0.5].labels.shape} {times[0.5] * 1e3:6.1f} ms;"
        f" ratio 50/20 = {times[0.5] / times[0.2]:.2f} (paper 0.20); {shape}"
    )
    print(f"        {model}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timing repetitions (best of)")
    parser.add_argument("--changes", type=int, default=10, help="incremental updates timed")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    for name, grid, centre in grids(rng):
        bench_full(name, grid, args.repeat)
        bench_incremental(name, grid, np.random.default_rng(1), args.changes, args.repeat)
        bench_lvd(name, grid, centre, args.repeat)


if __name__ == "__main__":
    main()
