"""dynamic_window: a crowded sidewalk, the dynamic window itself, goal and turning behaviour."""

from __future__ import annotations

import math
from pathlib import Path as Path_

import numpy as np
import pytest
from ace_bt_plugins.local.dynamic_window import DynamicWindow, DynamicWindowParams
from hypothesis import given, settings
from hypothesis import strategies as st

from ace_bt.geometry import Pose2D
from ace_bt.messages import LaserScan, Path, Track
from ace_bt.stages import LocalStage, StageContext
from ace_bt.testing import toy_world as tw

DESIGNS = ["legacy", "cost_to_go"]


def make(design: str = "legacy") -> DynamicWindow:
    params = DynamicWindowParams(design=design)
    return DynamicWindow(params, StageContext(rng=np.random.default_rng(0)))


GAPS = [(4.0, 5.5), (8.0, 9.5), (12.0, 13.5), (16.0, 17.5)]
"""Openings in both walls of the corridor (shop doors, side passages) that people cross by."""


def corridor() -> np.ndarray:
    """Walls 10 cm thick bounding a 2 m wide corridor along +x, with openings at GAPS."""
    xs = [-1.0]
    for a, b in GAPS:
        xs += [a, b]
    xs.append(24.0)
    segs = []
    for y0, y1 in ((-1.1, -1.0), (1.0, 1.1)):
        for i in range(0, len(xs), 2):
            a, b = xs[i], xs[i + 1]
            segs += [[a, y0, b, y0], [b, y0, b, y1], [b, y1, a, y1], [a, y1, a, y0]]
    segs += [[-1.0, -1.0, -1.0, 1.0], [24.0, -1.0, 24.0, 1.0]]
    return np.array(segs)


def crowd(t_a: float, t_c: float, t_d: float) -> list[tw.Pedestrian]:
    """Two people crossing the corridor and two walking towards the robot, then turning off."""
    return [
        tw.Pedestrian([(4.75, -6.0), (4.75, 6.0)], speed=1.2, start_s=t_a),
        tw.Pedestrian([(23.0, 0.3), (12.75, 0.3), (12.75, 6.0)], speed=1.0),
        tw.Pedestrian([(16.75, 6.0), (16.75, -6.0)], speed=1.0, start_s=t_c),
        tw.Pedestrian([(23.0, -0.4), (16.75, -0.4), (16.75, -6.0)], speed=1.2, start_s=t_d),
    ]


def drive(local: LocalStage, peds, goal=(20.0, 0.0), steps=900, seed=0):
    """Run the controller on truth pose and truth tracks; return per-step records."""
    rng = np.random.default_rng(seed)
    segs = corridor()
    dt = 0.05
    path = Path(0.0, np.array([[0.0, 0.0], goal]))
    pose, v, w = Pose2D(0.0, 0.0, 0.0), 0.0, 0.0
    rec = {"v": [0.0], "w": [0.0], "obs": [], "per": [], "reached": None}
    for k in range(steps):
        t = k * dt
        circles = np.array([[p.pos[0], p.pos[1], p.radius] for p in peds]).reshape(-1, 3)
        scan = tw.laser_scan(pose, segs, circles, t, sigma=0.01, rng=rng)
        v, w = local.command(pose, (v, w), path, scan, tw.true_tracks(peds, t), t)
        rec["v"].append(v)
        rec["w"].append(w)
        pose = tw.unicycle_step(pose, v, w, dt)
        for p in peds:
            p.step(t, dt, pose, 0.4, v)
        xy = np.array([pose.x, pose.y])
        rec["obs"].append(tw.segment_distance(xy, segs) - 0.4)
        gaps = [np.hypot(*(xy - p.pos)) - 0.4 - p.radius for p in peds]
        rec["per"].append(min(gaps, default=np.inf))
        if math.hypot(pose.x - goal[0], pose.y - goal[1]) < 0.25 and v == 0.0:
            rec["reached"] = t
            break
    return rec


@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("timing", [(2.0, 10.0, 10.0), (1.0, 9.0, 11.0), (1.5, 8.0, 10.0)])
def test_crowded_sidewalk_keeps_margins_and_arrives(timing, design) -> None:
    """legacy keeps a hard 0.5 m from people; cost_to_go grades the gap (hard only within
    0.1 m), and in this 2 m corridor a walker leaves about 0.45 m beside them: 0.3 m."""
    rec = drive(make(design), crowd(*timing))
    assert rec["reached"] is not None and rec["reached"] < 40.0
    assert min(rec["obs"]) >= 0.2
    assert min(rec["per"]) >= (0.5 if design == "legacy" else 0.3)
    # it had to yield: people came within 1 m edge to edge, and it slowed below walking pace
    assert min(rec["per"]) < 1.0
    assert min(rec["v"][60:]) < 0.5
    # acceleration limits at every step
    assert np.max(np.abs(np.diff(rec["v"]))) <= 0.5 * 0.05 + 1e-9
    assert np.max(np.abs(np.diff(rec["w"]))) <= 1.0 * 0.05 + 1e-9


@pytest.mark.parametrize("design", DESIGNS)
def test_empty_corridor_runs_at_full_speed(design) -> None:
    rec = drive(make(design), [])
    assert rec["reached"] is not None and rec["reached"] < 24.0
    assert max(rec["v"]) == pytest.approx(1.0)


@pytest.mark.parametrize("design", DESIGNS)
def test_stops_before_a_wall_across_the_path(design) -> None:
    dw = make(design)
    wall = np.array([[3.0, -5.0, 3.0, 5.0]])
    path = Path(0.0, np.array([[0.0, 0.0], [10.0, 0.0]]))
    pose, v, w = Pose2D(0.0, 0.0, 0.0), 0.0, 0.0
    for k in range(300):
        scan = tw.laser_scan(pose, wall, np.zeros((0, 3)), k * 0.05)
        v, w = dw.command(pose, (v, w), path, scan, (), k * 0.05)
        pose = tw.unicycle_step(pose, v, w, 0.05)
        assert 3.0 - pose.x - 0.4 >= 0.2 - 1e-6
    assert abs(v) < 0.05


@pytest.mark.parametrize("design", DESIGNS)
def test_stops_at_the_goal_and_turns_in_place_towards_a_path_behind(design) -> None:
    """legacy turns on the spot (a mode); cost_to_go turns on the spot until its roll-outs,
    turning on, face down the field, and rolls off on a tight arc: it stays near the spot."""
    dw = make(design)
    at_goal = Path(0.0, np.array([[0.0, 0.0], [0.1, 0.0]]))
    assert dw.command(Pose2D(0, 0, 0), (0.5, 0.2), at_goal, None, (), 0.0) == pytest.approx(
        (0.475, 0.15)
    )
    behind = Path(0.0, np.array([[0.0, 0.0], [-5.0, 0.0]]))
    pose, v, w = Pose2D(0.0, 0.0, 0.0), 0.0, 0.0
    for _ in range(120):
        v, w = dw.command(pose, (v, w), behind, None, (), 0.0)
        pose = tw.unicycle_step(pose, v, w, 0.05)
        if abs(abs(pose.theta) - math.pi) < 0.4:
            break
    assert abs(abs(pose.theta) - math.pi) < 0.4
    assert math.hypot(pose.x, pose.y) < (0.05 if design == "legacy" else 0.6)


@pytest.mark.parametrize("design", DESIGNS)
def test_person_walking_at_a_waiting_robot_is_given_room(design) -> None:
    """A person straight ahead walking towards the robot: it never drives closer than 0.5 m
    (legacy's hard margin; 0.4 m for cost_to_go's graded one)."""
    dw = make(design)
    least = 0.5 if design == "legacy" else 0.4
    path = Path(0.0, np.array([[0.0, 0.0], [10.0, 0.0]]))
    pose, v, w = Pose2D(0.0, 0.0, 0.0), 0.8, 0.0
    person = np.array([5.0, 0.0])
    for k in range(100):
        t = k * 0.05
        track = Track(1, float(person[0]), float(person[1]), -0.5, 0.0, t)
        v, w = dw.command(pose, (v, w), path, None, (track,), t)
        pose = tw.unicycle_step(pose, v, w, 0.05)
        person = person + np.array([-0.5, 0.0]) * 0.05
        gap = math.hypot(pose.x - person[0], pose.y - person[1]) - 0.65
        assert v <= 1e-9 or gap >= least


finite = st.floats(-1.0, 1.0, allow_nan=False)


@pytest.mark.parametrize("design", DESIGNS)
@settings(max_examples=60, deadline=None)
@given(
    v0=st.floats(0.0, 1.0),
    w0=finite,
    pts=st.lists(st.tuples(st.floats(0.05, 6.0), st.floats(-1.6, 1.6)), max_size=40),
    people=st.lists(st.tuples(st.floats(-4, 6), st.floats(-4, 4), finite, finite), max_size=4),
    gx=st.floats(-10, 10),
    gy=st.floats(-10, 10),
)
def test_command_is_always_inside_the_dynamic_window(v0, w0, pts, people, gx, gy, design) -> None:
    dw = make(design)
    ranges = np.full(181, 30.0)
    inc = math.pi / 180
    for r, a in pts:
        i = round((a + math.pi / 2) / inc)
        ranges[min(max(i, 0), 180)] = r
    scan = LaserScan(0.0, -math.pi / 2, inc, ranges, 30.0, Pose2D(0, 0, 0), 0.12)
    tracks = tuple(Track(i, x, y, vx, vy, 0.0) for i, (x, y, vx, vy) in enumerate(people))
    path = Path(0.0, np.array([[0.0, 0.0], [gx, gy]]))
    v, w = dw.command(Pose2D(0.3, -0.2, 0.4), (v0, w0), path, scan, tracks, 0.0)
    assert abs(v - v0) <= 0.5 * 0.05 + 1e-9 and abs(w - w0) <= 1.0 * 0.05 + 1e-9
    assert -1e-9 <= v <= 1.0 and abs(w) <= 1.0


def test_registered_through_the_entry_points() -> None:
    from ace_bt.plugins import make_plugin_manager

    pm = make_plugin_manager()
    names = {p.name for group in pm.hook.ace_local_plugins() for p in group}
    assert {"dynamic_window", "pure_pursuit"} <= names


@pytest.mark.parametrize("design", DESIGNS)
def test_turns_out_of_a_corner_where_every_forward_arc_is_blocked(design) -> None:
    """Standing in a doorway with a wall corner just ahead on the left: plain DWA would stay
    put (only turning on the spot is admissible and turning scores no progress). legacy keeps
    its hard 0.2 m; cost_to_go's gap is graded, hard only at contact (0.05 m): it passes the
    corner at about 0.1 m."""
    dw = make(design)
    least = 0.2 if design == "legacy" else 0.05
    segs = corridor()
    path = Path(0.0, np.array([[0.0, 0.0], [20.0, 0.0]]))
    pose, v, w = Pose2D(12.83, 0.91, -0.34), 0.0, 0.0
    for k in range(200):
        scan = tw.laser_scan(pose, segs, np.zeros((0, 3)), k * 0.05)
        v, w = dw.command(pose, (v, w), path, scan, (), k * 0.05)
        pose = tw.unicycle_step(pose, v, w, 0.05)
        assert tw.segment_distance(np.array([pose.x, pose.y]), segs) - 0.4 >= least
    assert pose.x > 15.0


@pytest.mark.parametrize("design", DESIGNS)
def test_follows_a_curved_path(design) -> None:
    from test_local_pure_pursuit import follow, s_curve

    dw = make(design)
    wp = s_curve()
    pose, _, _, xte = follow(dw, wp)
    assert math.hypot(pose.x - wp[-1, 0], pose.y - wp[-1, 1]) < 0.25
    assert xte.max() < 0.35


@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("with_map", [False, True])
def test_fused_grid_shows_what_the_scan_plane_misses(with_map, design) -> None:
    """A bench seat across the path, above the LMS200's plane: only the map has it. legacy
    stops before it; cost_to_go, a local planner over the map's cells, goes round it."""
    from ace_bt.grid import OccupancyGrid
    from ace_bt.messages import FusedGrid

    grid = OccupancyGrid.empty(-2.0, -3.0, 12.0, 3.0, 0.1)
    grid.observed[:] = True
    grid.prob[:] = 0.05
    seat = grid.world_to_cell(np.array([[5.0, -0.9], [5.6, 0.9]]))
    grid.prob[seat[0, 0] : seat[1, 0], seat[0, 1] : seat[1, 1]] = 0.95
    dw = make(design)
    if with_map:
        dw.observe_map(FusedGrid(0.0, grid, None))
    path = Path(0.0, np.array([[0.0, 0.0], [10.0, 0.0]]))
    pose, v, w = Pose2D(0.0, 0.0, 0.0), 0.0, 0.0
    gap = np.inf  # to the seat's cells' edges
    rr, cc = np.nonzero(grid.prob > 0.9)
    cells = grid.cell_to_world(np.stack([rr, cc], axis=1))
    for k in range(300):
        v, w = dw.command(pose, (v, w), path, None, (), k * 0.05)
        pose = tw.unicycle_step(pose, v, w, 0.05)
        gap = min(gap, float(np.hypot(*(cells - [pose.x, pose.y]).T).min()) - 0.45)
    if with_map and design == "legacy":
        assert 5.0 - pose.x - 0.4 >= 0.2 - 0.05  # cell centres: within half a cell
    elif with_map:
        assert pose.x > 8.0 and gap > 0.0  # round it, without touching
    else:
        assert pose.x > 8.0  # blind to it: drove through (why observe_map exists)


def test_wriggles_out_of_a_pocket_once_stalled() -> None:
    """A scene recorded in the narrow world (seed 1, visibility_voronoi, t = 226.7 s; robot
    frame): a bench seat ahead on the left (map cells only), a pole cell 0.57 m behind on the
    right, the way on a 1.3 m gap 15° to the right. Every arc from standstill swings the body
    closer to the rear cell or the seat than it is now, and no straight line keeps the full
    margin for a metre, so plain DWA (and the escape turn) stood still there until the stuck
    detector ended the run. Once stalled for ``wriggle_after_s`` it turns on the spot towards
    a direction a creep keeps, and from there a creep is admissible."""
    d = np.load(Path_(__file__).parent / "data" / "local" / "pocket_narrow_seed1.npz")
    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
    args = (d["target"], float(d["remaining"]), d["points"], np.zeros((0, 2)), np.zeros((0, 2)),
            d["near_path"], d["mapped"])  # fmt: skip
    v, w = dw.choose(0.0, 0.0, *args)
    assert v == 0.0 and abs(w) < 1e-9 and dw._stalled and dw._escape is None
    dw.choose(0.0, 0.0, *args, wriggle=True)
    heading = dw._escape
    assert heading is not None and math.radians(-40) < heading < math.radians(-5)
    # turned on the spot to that heading, a forward creep keeps the squeeze margin
    c, s = math.cos(-heading), math.sin(-heading)
    rot = np.array([[c, -s], [s, c]])
    turned = [a @ rot.T for a in (d["target"], d["points"], d["near_path"], d["mapped"])]
    v, w = dw.choose(0.0, 0.0, turned[0], float(d["remaining"]), turned[1],
                     np.zeros((0, 2)), np.zeros((0, 2)), turned[2], turned[3])  # fmt: skip
    assert v > 0.0


def test_creeps_on_once_stalled_inside_a_margin_with_the_way_ahead() -> None:
    """A scene recorded in the narrow world (seed 1, visibility_voronoi, rbpf_grid with
    heading_margin, t = 233.25 s; robot frame): facade cells 0.70 m to the left (inside the
    map margin's 0.71 m), the heading 1.3° into the facade, a pole ahead on the right, the
    path straight on. Straight ahead narrows the facade gap by millimetres; the arcs that do
    not are not roomy, so standing scored best, and the escape turn found the way straight
    ahead (less than 2°, no turn): stood still until the stuck detector ended the run. Once
    stalled for ``wriggle_after_s`` it creeps along an arc that narrows no gap."""
    d = np.load(Path_(__file__).parent / "data" / "local" / "facade_creep_narrow_seed1.npz")
    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
    args = (d["target"], float(d["remaining"]), d["points"], np.zeros((0, 2)), np.zeros((0, 2)),
            d["near_path"], d["mapped"])  # fmt: skip
    assert dw.choose(0.0, 0.0, *args) == (0.0, 0.0) and dw._stalled
    v, w = dw.choose(0.0, 0.0, *args, wriggle=True)
    assert dw._escape is None  # no turn on the spot: the way out lies ahead
    assert v > 0.0 and w <= 0.0  # forward, not into the facade on the left


# -- design = "cost_to_go": one argmin over a cost-to-go field, hard only at contact -------------


def ctg(**kw) -> DynamicWindow:
    params = DynamicWindowParams(design="cost_to_go", **kw)
    return DynamicWindow(params, StageContext(rng=np.random.default_rng(0)))


def cells_grid(boxes, bounds=(-6.0, -6.0, 22.0, 8.0)):
    """A fused grid, all observed and free but for the (x0, y0, x1, y1) boxes."""
    from ace_bt.grid import OccupancyGrid
    from ace_bt.messages import FusedGrid

    grid = OccupancyGrid.empty(*bounds, 0.1)
    grid.observed[:] = True
    grid.prob[:] = 0.05
    for x0, y0, x1, y1 in boxes:
        lo = grid.world_to_cell(np.array([x0, y0]))
        hi = grid.world_to_cell(np.array([x1, y1]))
        grid.prob[lo[0] : hi[0] + 1, lo[1] : hi[1] + 1] = 0.95
    return FusedGrid(0.0, grid, None)


def box_segments(x0, y0, x1, y1) -> list[list[float]]:
    return [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]


def run_scene(dw, segs, path_xy, start, peds=(), fused=None, steps=1200, goal_tol=0.3):
    """Drive on truth pose with a scan of ``segs`` and the people; per-step records."""
    segs = np.asarray(segs, dtype=float).reshape(-1, 4)
    if fused is not None:
        dw.observe_map(fused)
    path = Path(0.0, np.asarray(path_xy, dtype=float))
    goal = np.asarray(path_xy[-1], dtype=float)
    pose, v, w = Pose2D(*start), 0.0, 0.0
    rec = {"x": [], "y": [], "th": [], "v": [], "w": [], "obs": [], "per": [], "reached": None}
    occ = None
    if fused is not None:
        g = fused.grid
        rr, cc = np.nonzero(g.prob >= 0.65)
        occ = g.cell_to_world(np.stack([rr, cc], axis=1))
    for k in range(steps):
        t = k * 0.05
        circles = np.array([[p.pos[0], p.pos[1], p.radius] for p in peds]).reshape(-1, 3)
        scan = tw.laser_scan(pose, segs, circles, t)
        v, w = dw.command(pose, (v, w), path, scan, tw.true_tracks(list(peds), t), t)
        pose = tw.unicycle_step(pose, v, w, 0.05)
        for p in peds:
            p.step(t, 0.05, pose, 0.4, v)
        xy = np.array([pose.x, pose.y])
        gaps = [tw.segment_distance(xy, segs) - 0.4] if len(segs) else [np.inf]
        if occ is not None and len(occ):  # a 0.1 m cell: its edge lies 0.05 m from the centre
            gaps.append(float(np.min(np.hypot(*(occ - xy).T))) - 0.4 - 0.05)
        rec["x"].append(pose.x)
        rec["y"].append(pose.y)
        rec["th"].append(pose.theta)
        rec["v"].append(v)
        rec["w"].append(w)
        rec["obs"].append(min(gaps))
        rec["per"].append(
            min((np.hypot(*(xy - p.pos)) - 0.4 - p.radius for p in peds), default=np.inf)
        )
        if math.hypot(*(xy - goal)) < goal_tol and abs(v) < 1e-9:
            rec["reached"] = t
            break
    return {k: (np.array(v) if isinstance(v, list) else v) for k, v in rec.items()}


def test_cost_to_go_leaves_a_pocket_whose_goal_lies_behind_it() -> None:
    """A U open to the back with the goal 4 m behind its closed end, the path straight through
    it (as a stale path would be): the field's way runs out of the opening and round a side,
    so turning round, leaving and driving round come out of the one argmin."""
    u = [(-1.0, 1.3, 2.2, 1.5), (2.0, -1.5, 2.2, 1.5), (-1.0, -1.5, 2.2, -1.3)]
    segs = [s for b in u for s in box_segments(*b)]
    rec = run_scene(ctg(), segs, [(0.0, 0.0), (6.0, 0.0)], (0.0, 0.0, 0.0), fused=cells_grid(u))
    assert rec["reached"] is not None and rec["reached"] < 60.0
    assert rec["obs"].min() > 0.0  # no contact


def test_cost_to_go_passes_a_narrow_gap_along_a_facade() -> None:
    """A facade on the left and a parked van on the right leave a 1.0 m passage for the 0.8 m
    robot: 0.1 m a side, inside every comfort margin. It passes, slowly, with a gap."""
    segs = [[-5.0, 0.5, 20.0, 0.5], *box_segments(4.0, -2.5, 7.0, -0.5)]
    rec = run_scene(ctg(), segs, [(0.0, 0.0), (12.0, 0.0)], (0.0, 0.0, 0.0))
    assert rec["reached"] is not None and rec["reached"] < 40.0
    assert rec["obs"].min() >= 0.04
    inside = (rec["x"] > 4.0) & (rec["x"] < 7.0)
    assert rec["v"][inside].max() < 0.8  # slowed down in the gap


def sidewalk(narrow: bool):
    """A person standing in the middle of a 3 m sidewalk, facade (laser) at y = 3, curb (map
    cells only, below the scan plane) at y = 0 -- or the same person in the open."""
    person = [tw.Pedestrian([(8.0, 1.5)], speed=0.0)]
    segs = [[-5.0, 3.0, 25.0, 3.0]] if narrow else []
    fused = cells_grid([(-5.0, -0.1, 21.0, 0.0)] if narrow else [])
    return ctg(), segs, [(0.0, 1.5), (16.0, 1.5)], (0.0, 1.5, 0.0), person, fused


def test_cost_to_go_passes_a_person_standing_in_the_middle_of_a_narrow_sidewalk() -> None:
    """Issue 14: 1.25 m either side of the person, 0.45 m more than the robot's width. It
    passes without contact, slower and closer than the same person in the open."""
    runs = {}
    for narrow in (True, False):
        dw, segs, path, start, peds, fused = sidewalk(narrow)
        runs[narrow] = rec = run_scene(dw, segs, path, start, peds, fused)
        assert rec["reached"] is not None and rec["reached"] < 60.0
        assert rec["per"].min() >= 0.1  # no contact with the person
        assert rec["obs"].min() >= 0.04  # nor with the facade or the curb
    near = {k: np.abs(r["x"] - 8.0) < 1.0 for k, r in runs.items()}
    assert runs[True]["per"].min() < runs[False]["per"].min() - 0.1
    assert runs[True]["v"][near[True]].mean() < runs[False]["v"][near[False]].mean() - 0.1


@pytest.mark.parametrize("name", ["pocket_narrow_seed1", "facade_creep_narrow_seed1"])
def test_cost_to_go_drives_on_from_the_recorded_stalls(name) -> None:
    """The two narrow-world scenes (seed 1) where the legacy design stood still until the stuck
    detector ended the run (see the two tests above): replayed as static obstacles around a
    driven robot, it gets 2 m along the path (or to its end) without touching anything."""
    d = np.load(Path_(__file__).parent / "data" / "local" / f"{name}.npz")
    path = d["near_path"][np.r_[True, np.hypot(*np.diff(d["near_path"], axis=0).T) > 1e-6]]
    e = (path[-1] - path[-2]) / np.hypot(*(path[-1] - path[-2]))
    ext = np.concatenate([path, path[-1] + np.arange(1, 30)[:, None] * 0.2 * e])
    end = path[-1] if float(d["remaining"]) < 4.0 else ext[-1]
    dw = ctg()
    pose, v, w = Pose2D(0.0, 0.0, 0.0), 0.0, 0.0
    from ace_bt_plugins.local.path_follow import lookahead, resample

    s0 = lookahead(ext, np.zeros(2), 0.0).along
    gap, done = np.inf, False
    for _ in range(300):
        local = pose.inverse_transform_points(ext)
        la = lookahead(local, np.zeros(2), 0.0)
        ahead = resample(local, la.along, 18.0, 0.1)
        pts = pose.inverse_transform_points(d["points"])
        mapped = pose.inverse_transform_points(d["mapped"])
        none = np.zeros((0, 2))
        v, w = dw.plan(v, w, ahead, la.remaining, pts, mapped, none, none, math.inf, pose)
        pose = tw.unicycle_step(pose, v, w, 0.05)
        xy = np.array([pose.x, pose.y])
        gap = min(gap, np.hypot(*(d["points"] - xy).T).min() - 0.4)
        gap = min(gap, np.hypot(*(d["mapped"] - xy).T).min() - 0.4 - 0.05)
        if lookahead(ext, xy, 0.0).along - s0 > 2.0 or math.hypot(*(xy - end)) < 0.3:
            done = True
            break
    assert done
    assert gap > 0.0
