"""Timing of the local, tracking and exploration stages (prints figures; not a timed test).

- dynamic_window: one command() with a 181-beam LMS200 scan of a corridor and 5 tracked
  people nearby (and pure_pursuit, the obstacle-blind baseline, for the ratio); the same with
  design=cost_to_go and the corridor's walls as map cells, and its field alone;
- nearest_neighbour: one update() with 5 detections against 5 tracks (10 Hz images);
- frontiers: one goals() on a 60 m x 60 m grid at 0.1 m, half explored, with walls, for
  geodesic and straight-line cost; scikit-image's label beside scipy's for scale.

Run: .venv/bin/python bench/bench_local.py
"""

from __future__ import annotations

import time

import numpy as np
from ace_bt_plugins.exploration.frontiers import Frontiers, FrontiersParams, frontier_cells
from ace_bt_plugins.local.cost_to_go import cost_to_go
from ace_bt_plugins.local.dynamic_window import (
    DynamicWindow,
    DynamicWindowParams,
    people_in_robot_frame,
)
from ace_bt_plugins.local.path_follow import resample
from ace_bt_plugins.local.pure_pursuit import PurePursuit, PurePursuitParams
from ace_bt_plugins.tracking.nearest_neighbour import NearestNeighbour, NearestNeighbourParams
from scipy import ndimage

from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import FusedGrid, Path, PersonDetections
from ace_bt.stages import StageContext
from ace_bt.testing import toy_world as tw


def timeit(fn, repeat: int) -> np.ndarray:
    """Per-call wall times in seconds."""
    out = np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter()
        fn(i)
        out[i] = time.perf_counter() - t0
    return out


def show(name: str, t: np.ndarray) -> float:
    med = float(np.median(t))
    print(f"{name:48s} median {med * 1e3:8.3f} ms   p90 {np.quantile(t, 0.9) * 1e3:8.3f} ms")
    return med


def bench_local() -> None:
    segs = np.array([[-1, -1.0, 30, -1.0], [-1, 1.0, 30, 1.0], [6, -1, 6, -0.5]])
    people = np.array([[3.0, 0.4], [4.5, -0.5], [6.0, 0.6], [8.0, 0.0], [2.0, -0.6]])
    vel = np.array([[-1.0, 0.0], [0.0, 0.8], [-0.8, -0.2], [-1.2, 0.0], [0.3, 0.0]])
    circles = np.concatenate([people, np.full((5, 1), 0.25)], axis=1)
    pose = Pose2D(0.0, 0.0, 0.0)
    scan = tw.laser_scan(pose, segs, circles, 0.0, sigma=0.01, rng=np.random.default_rng(0))
    tracks = tuple(
        tw.Track(i, *map(float, p), *map(float, v), 0.0)
        for i, (p, v) in enumerate(zip(people, vel, strict=True))
    )
    path = Path(0.0, np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]))
    ctx = StageContext(rng=np.random.default_rng(0))
    dw = DynamicWindow(DynamicWindowParams(), ctx)
    pp = PurePursuit(PurePursuitParams(), ctx)
    n_pts = len(scan.points())
    print(f"scan: {len(scan.ranges)} beams, {n_pts} returns; {len(tracks)} tracks")
    t_dw = timeit(lambda i: dw.command(pose, (0.6, 0.1), path, scan, tracks, 0.05 * i), 400)
    t_pp = timeit(lambda i: pp.command(pose, (0.6, 0.1), path, scan, tracks, 0.05 * i), 400)
    a = show("dynamic_window.command", t_dw)
    b = show("pure_pursuit.command (baseline, no avoidance)", t_pp)
    p = dw.params
    samples = p.n_v * p.n_omega + 1
    steps = dw._k_h + dw._k_tail
    print(f"  dynamic_window / pure_pursuit: {a / b:.1f}x;  {samples} samples x {steps} steps")
    # the cost-to-go design, with a fused grid of the corridor's walls (map cells) as well
    grid = OccupancyGrid.empty(-6.0, -6.0, 30.0, 6.0, 0.1)
    grid.observed[:] = True
    grid.prob[:] = 0.05
    for y in (-1.0, 1.0):
        row = int(grid.world_to_cell(np.array([0.0, y]))[0])
        grid.prob[row, :] = 0.95
    ctg = DynamicWindow(DynamicWindowParams(design="cost_to_go"), ctx)
    ctg.observe_map(FusedGrid(0.0, grid, None))
    t_ctg = timeit(lambda i: ctg.command(pose, (0.6, 0.1), path, scan, tracks, 0.05 * i), 200)
    c = show("dynamic_window.command (design=cost_to_go, + map)", t_ctg)
    f = ctg.last_field
    assert f is not None
    n = f.field.shape[0]
    print(f"  cost_to_go / legacy: {c / a:.1f}x;  field {n} x {n} cells at {f.resolution} m")
    local = pose.inverse_transform_points(np.asarray(path.waypoints))
    ahead = resample(local, 0.0, 1.5 * ctg.params.window_m, 0.1)
    pts, mapped = scan.points(), ctg._map_points(pose, 0.75 * ctg.params.window_m + 1.0)
    ppos, _ = people_in_robot_frame(tracks, pose)
    t_f = timeit(lambda i: cost_to_go(ctg._spec, pts, mapped, 0.05, ppos, ahead), 100)
    show("  cost_to_go field alone (k-d tree gaps + Dijkstra)", t_f)


def bench_tracking() -> None:
    rng = np.random.default_rng(1)
    trk = NearestNeighbour(NearestNeighbourParams(), StageContext(rng=rng))
    start = np.column_stack([np.linspace(4, 10, 5), np.linspace(-2, 2, 5)])
    vel = rng.uniform(-0.8, 0.8, (5, 2))
    pose = Pose2D(0.0, 0.0, 0.0)

    def frame(i: int) -> None:
        t = 0.1 * i
        pos = start + vel * (t % 3.0)
        det = PersonDetections(t, pos + rng.normal(0, 0.1, pos.shape), 0.0, 2.0)
        trk.update(det, pose, t)

    for i in range(20):  # confirm the tracks first
        frame(i)
    t = timeit(lambda i: frame(20 + i), 400)
    show("nearest_neighbour.update (5 detections, 5 tracks)", t)
    t_none = timeit(lambda i: trk.update(None, pose, 42.0 + 0.05 * i), 100)
    show("nearest_neighbour.update (no image: predict only)", t_none)


def city_grid() -> OccupancyGrid:
    """60 m x 60 m at 0.1 m: streets between 10 m blocks; the west half observed."""
    g = OccupancyGrid.empty(0.0, 0.0, 60.0, 60.0, 0.1)
    n = g.shape[0]
    rows, cols = np.mgrid[0:n, 0:n]
    block = ((rows % 150) > 40) & ((cols % 150) > 40) & ((rows % 150) < 140) & ((cols % 150) < 140)
    walls = block & ~ndimage.binary_erosion(block, iterations=2)
    seen = cols < n // 2
    g.observed[seen] = True
    g.prob[seen] = np.where(walls[seen], 0.95, 0.05)
    g.observed[block & ~walls] = False  # inside buildings: never seen
    g.prob[block & ~walls] = 0.5
    return g


def bench_frontiers() -> None:
    g = city_grid()
    fused = FusedGrid(0.0, g, None)
    pose = Pose2D(2.0, 2.0, 0.0)  # in a street
    ctx = StageContext(rng=np.random.default_rng(0))
    geo = Frontiers(FrontiersParams(), ctx)
    euc = Frontiers(FrontiersParams(cost="euclidean"), ctx)
    n_goals = len(geo.goals(fused, pose, 0.0))
    print(f"grid {g.shape[1]} x {g.shape[0]} cells at {g.resolution} m; {n_goals} goals")
    a = show("frontiers.goals (geodesic cost)", timeit(lambda i: geo.goals(fused, pose, 0.0), 10))
    b = show("frontiers.goals (euclidean cost)", timeit(lambda i: euc.goals(fused, pose, 0.0), 10))
    print(f"  geodesic / euclidean: {a / b:.2f}x")
    f = frontier_cells(g)
    eight = np.ones((3, 3), dtype=bool)
    c = show("  scipy.ndimage.label of the frontier", timeit(lambda i: ndimage.label(f, eight), 10))
    try:
        from skimage.measure import label as sk_label
    except ImportError:  # the bench extra is not installed
        return
    d = show("  skimage.measure.label (peer)", timeit(lambda i: sk_label(f, connectivity=2), 10))
    print(f"  scipy / skimage label: {c / d:.2f}x")


if __name__ == "__main__":
    print("== local ==")
    bench_local()
    print("== tracking ==")
    bench_tracking()
    print("== exploration ==")
    bench_frontiers()
    print("(wall-clock timings on a possibly shared machine: compare ratios, not absolutes)")
