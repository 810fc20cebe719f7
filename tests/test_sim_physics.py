"""Physics and lasers on purpose-built little worlds: what blocks, what each laser sees."""

from __future__ import annotations

import numpy as np
import pymunk
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ace_bt.messages import VelocityCommand
from ace_bt.sim import Simulator, load_world


def street_world(start, extra_obstacles=(), ramp=True):
    """A 30 m square: street, a raised sidewalk (y < 10, curb at y = 10), optionally a ramp at
    x = 20..22.4, a car on the street at y 10.5..12.3, a bench on the sidewalk at y 2.75..3.25."""
    areas = [
        {"kind": "street", "height": 0.0, "polygon": [[0, 0], [30, 0], [30, 30], [0, 30]]},
        {"kind": "sidewalk", "height": 0.12, "polygon": [[0, 0], [30, 0], [30, 10], [0, 10]]},
    ]
    if ramp:
        areas.append(
            {
                "kind": "ramp",
                "height": [0.0, 0.12],
                "axis": [[21.2, 10], [21.2, 8.8]],
                "polygon": [[20, 8.8], [22.4, 8.8], [22.4, 10], [20, 10]],
            }
        )
    return {
        "world": "street",
        "bounds": [0, 0, 30, 30],
        "areas": areas,
        "obstacles": [
            {"kind": "car", "box": [15, 11.4, 4.2, 1.8, 0], "z": [0.3, 1.5]},
            {"kind": "bench", "box": [5, 3, 1.8, 0.5, 0], "z": [0.45, 0.9]},
            *extra_obstacles,
        ],
        "places": {"P": [1, 1]},
        "robot": {"start": list(start), "goal": "P"},
    }


def sim_at(start, seed=0, **kw):
    return Simulator(load_world(street_world(start, **kw)), seed)


def drive(sim, v, seconds, omega=0.0):
    frames = [sim.step(VelocityCommand(v, omega)) for _ in range(round(seconds / sim.dt))]
    return frames


def first_scan(sim):
    for _ in range(4):
        f = sim.step(VelocityCommand(0.0, 0.0))
        if f.scan is not None:
            return f
    raise AssertionError("no scan")


def world_points(sim, cloud):
    """LMS400 points into the world frame, z absolute."""
    robot = cloud.mount.to_robot(cloud.points[np.isfinite(cloud.points[:, 0])])
    pose = sim.true_pose_world()
    xy = pose.transform_points(robot[:, :2])
    ground = float(sim.ground.height_at(np.array([[pose.x, pose.y]]))[0])
    return np.column_stack([xy, robot[:, 2] + ground])


def test_curb_lms200_blind_lms400_sees_the_step():
    sim = sim_at((5, 8.0, 45))  # looking north-east across the curb at y = 10
    f = first_scan(sim)
    assert np.all(f.scan.ranges == 30.0)  # nothing at all in the LMS200 plane
    pts = world_points(sim, f.cloud)
    on_sidewalk = np.abs(pts[:, 2] - 0.12) < 0.02
    on_street = np.abs(pts[:, 2]) < 0.02
    assert on_sidewalk.sum() > 30 and on_street.sum() > 30
    assert np.all(pts[on_sidewalk, 1] < 10.05) and np.all(pts[on_street, 1] > 9.95)
    assert f.cloud.points.shape[0] >= 200


def test_car_body_lms200_passes_under_lms400_hits_it():
    sim = sim_at((15, 8.5, 90))  # car body 2 m ahead, on the street beyond the curb
    f = first_scan(sim)
    centre = f.scan.ranges[80:101]
    assert np.all(centre == 30.0)  # the plane (0.24 m) passes under the body (0.3 m)
    pts = world_points(sim, f.cloud)
    body = pts[pts[:, 2] > 0.3]
    assert len(body) > 50
    assert np.all((body[:, 1] > 10.45) & (body[:, 1] < 12.35))


def test_bench_seat_lms200_passes_under_lms400_hits_it():
    sim = sim_at((5, 4.5, -90))  # bench seat 0.85 m ahead
    f = first_scan(sim)
    assert np.all(f.scan.ranges[80:101] == 30.0)
    pts = world_points(sim, f.cloud)
    seat = pts[(pts[:, 2] > 0.44) & (pts[:, 2] < 0.91)]
    assert len(seat) > 50
    assert np.all(np.abs(seat[:, 1] - 3.0) < 0.3)


def test_lms200_sees_a_pole_at_the_right_range():
    pole = {"kind": "pole", "circle": [10, 6, 0.1], "z": [0, 4]}
    sim = sim_at((5, 6, 0), extra_obstacles=[pole])
    f = first_scan(sim)
    # sensor 0.25 m ahead of the centre: the pole's face is 5 - 0.25 - 0.1 = 4.65 m ahead
    assert f.scan.ranges[90] == pytest.approx(4.65, abs=0.05)


def test_robot_cannot_drive_up_a_curb():
    sim = sim_at((5, 12, -90))  # on the street facing the curb 2 m away
    drive(sim, 0.8, 8.0)
    assert sim.true_pose_world().y > 10.0 + 0.4 - 0.05
    assert any(c["with"] == "curb" for c in sim.collisions)


def test_robot_drives_up_a_ramp():
    sim = sim_at((21.2, 12, -90))
    drive(sim, 0.8, 8.0)
    pose = sim.true_pose_world()
    assert pose.y < 8.0  # on the sidewalk, 2 m past the curb line
    assert float(sim.ground.height_at(np.array([[pose.x, pose.y]]))[0]) == pytest.approx(0.12)
    assert sim.collisions == []


def test_bench_blocks_the_robot():
    sim = sim_at((5, 6, -90))
    drive(sim, 0.5, 8.0)
    assert sim.true_pose_world().y > 3.25 + 0.4 - 0.05
    assert [c["with"] for c in sim.collisions][:1] == ["bench"]
    assert sim.clearance() < 0.05


def test_limits_speed_and_acceleration():
    sim = sim_at((5, 6, 0))
    drive(sim, 5.0, 1.0, omega=5.0)
    # 0.5 m/s² from rest: 0.5 m/s after 1 s (true speed, one substep late), never 5
    assert sim._speed[0] == pytest.approx(0.5, abs=0.03)
    assert sim._speed[1] == pytest.approx(1.0, abs=0.06)
    drive(sim, 5.0, 4.0)
    assert sim._v == pytest.approx(1.0)
    assert abs(sim._w) <= 1.0


def test_clearance_and_truth_raster():
    sim = sim_at((5, 6, 0))
    # nearest: bench edge at y = 3.25 (2.75 from the centre) -> 2.35 edge to edge
    assert sim.clearance() == pytest.approx(6 - 3.25 - 0.4, abs=1e-6)
    grid = sim.truth_raster(0.1)
    assert grid.observed.all()
    # map frame = start pose (5, 6, 0): the bench centre (5, 3) is at (0, -3)
    assert grid.value_at(np.array([[0.0, -3.0]]))[0] == 1.0
    assert grid.value_at(np.array([[0.0, 0.0]]))[0] == 0.0
    assert grid.value_at(np.array([[0.0, 4.0]]))[0] == 1.0  # the curb at y = 10


boxes = st.lists(
    st.tuples(
        st.floats(2, 28),
        st.floats(12, 28),
        st.floats(0.3, 5),
        st.floats(0.3, 5),
        st.floats(-180, 180),
    ),
    min_size=1,
    max_size=6,
)
circles = st.lists(st.tuples(st.floats(2, 28), st.floats(12, 28), st.floats(0.05, 1.0)), max_size=4)


@settings(max_examples=25, deadline=None)
@given(boxes=boxes, circles=circles, yaw=st.floats(-180, 180))
def test_lms200_caster_gives_pymunk_segment_query_ranges(boxes, circles, yaw):
    extra = [{"kind": "box", "box": list(b), "z": [0, 2]} for b in boxes]
    extra += [{"kind": "pole", "circle": list(c), "z": [0, 2]} for c in circles]
    sim = sim_at((15, 5, yaw), extra_obstacles=extra, ramp=False)
    pose = sim.true_pose_world()
    ours = sim.lms200.true_ranges(tuple(pose), 0.12, np.zeros((0, 3)))
    space = pymunk.Space()
    for ob in sim.spec.obstacles:
        if not ob.bottom < 0.24 < ob.top:
            continue
        if ob.circle is not None:
            space.add(pymunk.Circle(space.static_body, ob.circle[2], ob.circle[:2]))
        else:
            pts = [tuple(p) for p in ob.polygon]
            for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
                space.add(pymunk.Segment(space.static_body, a, b, 0.0))
    o = pose.transform_points(np.array([[0.25, 0.0]]))[0]
    peer = np.full(181, np.inf)
    for i, a in enumerate(sim.lms200.angles + pose.theta):
        end = (o[0] + 30 * np.cos(a), o[1] + 30 * np.sin(a))
        hit = space.segment_query_first(tuple(o), end, 0.0, pymunk.ShapeFilter())
        if hit is not None:
            peer[i] = hit.alpha * 30.0
    ours = np.where(ours <= 30.0, ours, np.inf)
    # a beam grazing a corner may hit in one and miss in the other; all else is identical
    same = np.isfinite(ours) == np.isfinite(peer)
    assert same.mean() >= 0.97
    both = np.isfinite(ours) & np.isfinite(peer)
    assert np.allclose(ours[both], peer[both], atol=1e-6)


def test_a_corner_is_one_collision_and_sliding_along_a_wall_too():
    box = {"kind": "kiosk", "box": [10, 6, 2, 2, 0], "z": [0, 3]}
    sim = sim_at((7, 7.6, -20), extra_obstacles=[box])  # aimed at the corner (9, 7)
    drive(sim, 0.6, 6.0)
    assert [c["with"] for c in sim.collisions] == ["kiosk"]


def test_true_pose_heading_stays_wrapped():
    sim = sim_at((15, 5, 170))
    drive(sim, 0.0, 6.0, omega=1.0)  # several radians anticlockwise
    th = sim.true_pose_world().theta
    assert -np.pi <= th < np.pi
    assert abs(sim.true_pose_map().theta) < np.pi + 1e-9


def test_nobody_drives_off_the_map():
    sim = sim_at((15, 28, 90), ramp=False)  # on the street, 2 m from the north edge
    drive(sim, 1.0, 6.0)
    assert sim.true_pose_world().y <= 30.0 - 0.4 + 0.03
    assert [c["with"] for c in sim.collisions] == ["bounds"]


def test_a_curb_collision_says_where_robot_pose_and_contact_point():
    sim = sim_at((5, 12, -90))  # on the street facing the curb (y = 10) 2 m away
    drive(sim, 0.8, 6.0)
    events = [e for e in sim.drain_events() if e["event"] == "collision"]
    assert len(events) == 1 and len(sim.collisions) == 1
    ev, c = events[0], sim.collisions[0]
    assert ev["with"] == c["with"] == "curb" and ev["t"] == c["t"]
    # the robot's centre one radius (+ the curb segment's 0.02 m) north of the curb, heading south
    assert ev["x"] == pytest.approx(5.0, abs=0.02)
    assert ev["y"] == pytest.approx(10.0 + 0.4 + 0.02, abs=0.06)
    assert ev["heading"] == pytest.approx(-np.pi / 2, abs=0.01)
    assert ev["contact"] == pytest.approx([5.0, 10.0], abs=0.06)  # on the curb line
