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


@pytest.mark.parametrize("timing", [(2.0, 10.0, 10.0), (1.0, 9.0, 11.0), (1.5, 8.0, 10.0)])
def test_crowded_sidewalk_keeps_margins_and_arrives(timing) -> None:
    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
    rec = drive(dw, crowd(*timing))
    assert rec["reached"] is not None and rec["reached"] < 40.0
    assert min(rec["obs"]) >= 0.2
    assert min(rec["per"]) >= 0.5
    # it had to yield: people came within 1 m edge to edge, and it slowed below walking pace
    assert min(rec["per"]) < 1.0
    assert min(rec["v"][60:]) < 0.5
    # acceleration limits at every step
    assert np.max(np.abs(np.diff(rec["v"]))) <= 0.5 * 0.05 + 1e-9
    assert np.max(np.abs(np.diff(rec["w"]))) <= 1.0 * 0.05 + 1e-9


def test_empty_corridor_runs_at_full_speed() -> None:
    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
    rec = drive(dw, [])
    assert rec["reached"] is not None and rec["reached"] < 24.0
    assert max(rec["v"]) == pytest.approx(1.0)


def test_stops_before_a_wall_across_the_path() -> None:
    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
    wall = np.array([[3.0, -5.0, 3.0, 5.0]])
    path = Path(0.0, np.array([[0.0, 0.0], [10.0, 0.0]]))
    pose, v, w = Pose2D(0.0, 0.0, 0.0), 0.0, 0.0
    for k in range(300):
        scan = tw.laser_scan(pose, wall, np.zeros((0, 3)), k * 0.05)
        v, w = dw.command(pose, (v, w), path, scan, (), k * 0.05)
        pose = tw.unicycle_step(pose, v, w, 0.05)
        assert 3.0 - pose.x - 0.4 >= 0.2 - 1e-6
    assert abs(v) < 0.05


def test_stops_at_the_goal_and_turns_in_place_towards_a_path_behind() -> None:
    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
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
    assert math.hypot(pose.x, pose.y) < 0.05  # turned on the spot


def test_person_walking_at_a_waiting_robot_is_given_room() -> None:
    """A person straight ahead walking towards the robot: it never drives closer than 0.5 m."""
    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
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
        assert v <= 1e-9 or gap >= 0.5


finite = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(
    v0=st.floats(0.0, 1.0),
    w0=finite,
    pts=st.lists(st.tuples(st.floats(0.05, 6.0), st.floats(-1.6, 1.6)), max_size=40),
    people=st.lists(st.tuples(st.floats(-4, 6), st.floats(-4, 4), finite, finite), max_size=4),
    gx=st.floats(-10, 10),
    gy=st.floats(-10, 10),
)
def test_command_is_always_inside_the_dynamic_window(v0, w0, pts, people, gx, gy) -> None:
    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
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


def test_turns_out_of_a_corner_where_every_forward_arc_is_blocked() -> None:
    """Standing in a doorway with a wall corner just ahead on the left: plain DWA would stay
    put (only turning on the spot is admissible and turning scores no progress)."""
    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
    segs = corridor()
    path = Path(0.0, np.array([[0.0, 0.0], [20.0, 0.0]]))
    pose, v, w = Pose2D(12.83, 0.91, -0.34), 0.0, 0.0
    for k in range(200):
        scan = tw.laser_scan(pose, segs, np.zeros((0, 3)), k * 0.05)
        v, w = dw.command(pose, (v, w), path, scan, (), k * 0.05)
        pose = tw.unicycle_step(pose, v, w, 0.05)
        assert tw.segment_distance(np.array([pose.x, pose.y]), segs) - 0.4 >= 0.2
    assert pose.x > 15.0


def test_follows_a_curved_path() -> None:
    from test_local_pure_pursuit import follow, s_curve

    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
    wp = s_curve()
    pose, _, _, xte = follow(dw, wp)
    assert math.hypot(pose.x - wp[-1, 0], pose.y - wp[-1, 1]) < 0.25
    assert xte.max() < 0.35


@pytest.mark.parametrize("with_map", [False, True])
def test_fused_grid_shows_what_the_scan_plane_misses(with_map) -> None:
    """A bench seat across the path, above the LMS200's plane: only the map has it."""
    from ace_bt.grid import OccupancyGrid
    from ace_bt.messages import FusedGrid

    grid = OccupancyGrid.empty(-2.0, -3.0, 12.0, 3.0, 0.1)
    grid.observed[:] = True
    grid.prob[:] = 0.05
    seat = grid.world_to_cell(np.array([[5.0, -0.9], [5.6, 0.9]]))
    grid.prob[seat[0, 0] : seat[1, 0], seat[0, 1] : seat[1, 1]] = 0.95
    dw = DynamicWindow(DynamicWindowParams(), StageContext(rng=np.random.default_rng(0)))
    if with_map:
        dw.observe_map(FusedGrid(0.0, grid, None))
    path = Path(0.0, np.array([[0.0, 0.0], [10.0, 0.0]]))
    pose, v, w = Pose2D(0.0, 0.0, 0.0), 0.0, 0.0
    for k in range(300):
        v, w = dw.command(pose, (v, w), path, None, (), k * 0.05)
        pose = tw.unicycle_step(pose, v, w, 0.05)
    if with_map:
        assert 5.0 - pose.x - 0.4 >= 0.2 - 0.05  # cell centres: within half a cell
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
