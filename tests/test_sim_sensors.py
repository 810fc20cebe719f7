"""Sensor streams: determinism, odometry drift, the vision detectors, LMS400 shaking."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ace_bt.messages import VelocityCommand
from ace_bt.paths import default_file
from ace_bt.sim import Simulator, load_world
from ace_bt.sim.odometry import OdometryParams, OdometrySensor
from ace_bt.yamlio import load_yaml

TINY = default_file("worlds", "tiny.yaml")


def commands(n):
    return [
        VelocityCommand(0.6, 0.4 * math.sin(0.05 * k), 0.3 * math.sin(0.1 * k)) for k in range(n)
    ]


def stream(seed, n=80):
    sim = Simulator(load_world(TINY), seed, shaking=True)
    out = []
    for cmd in commands(n):
        f = sim.step(cmd)
        out.append(
            (
                tuple(sim.true_pose_world()),
                tuple(f.odometry.pose),
                None if f.scan is None else f.scan.ranges.tobytes(),
                f.cloud.points.tobytes(),
                None if f.persons is None else f.persons.positions.tobytes(),
                None
                if f.intersection is None
                else (f.intersection.position, f.intersection.bearings),
            )
        )
    return out


def test_same_world_and_seed_give_identical_streams_and_other_seeds_differ():
    a, b, c = stream(5), stream(5), stream(6)
    assert a == b
    assert [x[0] for x in a] == [x[0] for x in c]  # the true trajectory depends on commands
    assert [x[1] for x in a] != [x[1] for x in c]  # odometry noise differs
    assert [x[2] for x in a if x[2]] != [x[2] for x in c if x[2]]


def course_motion(course, v=1.0, omega=1.0, dt=0.05):
    """Per-step true motion (dx, dy, dth) of a robot driving the course: turn on the spot,
    then straight, at full speed."""
    pts = np.asarray(course, dtype=float)
    heading = math.atan2(*(pts[1] - pts[0])[::-1])
    for a, b in itertools.pairwise(pts):
        want = math.atan2(b[1] - a[1], b[0] - a[0])
        turn = (want - heading + math.pi) % (2 * math.pi) - math.pi
        for _ in range(int(abs(turn) / (omega * dt))):
            yield 0.0, 0.0, math.copysign(omega * dt, turn)
        heading = want
        for _ in range(int(np.hypot(*(b - a)) / (v * dt))):
            yield v * dt, 0.0, 0.0


def test_odometry_only_drifts_more_than_a_metre_on_the_default_course():
    spec = load_world(default_file("worlds", "munich_mini.yaml"))
    course = load_yaml(default_file("worlds", "munich_mini.yaml"))["course"]
    assert sum(np.hypot(*np.subtract(b, a)) for a, b in itertools.pairwise(course)) >= 300
    errors = []
    for seed in range(3):
        odo = OdometrySensor(OdometryParams(), np.random.default_rng(seed))
        x = y = th = 0.0
        for dx, dy, dth in course_motion(course):
            x += dx * math.cos(th) - dy * math.sin(th)
            y += dx * math.sin(th) + dy * math.cos(th)
            th += dth
            m = odo.measure(0.0, dx, dy, dth, 0.05)
        errors.append(math.hypot(m.pose.x - x, m.pose.y - y))
    assert min(errors) > 1.0
    del spec


def test_odometry_bias_turns_right_on_a_straight_line():
    odo = OdometrySensor(OdometryParams(alpha=(0, 0, 0, 0)), np.random.default_rng(0))
    for _ in range(200):  # 10 m straight
        m = odo.measure(0.0, 0.05, 0.0, 0.0, 0.05)
    # right wheel 0.5% too large reads 0.5% short: -0.01 rad per metre
    assert m.pose.theta == pytest.approx(-0.1, rel=0.01)


def test_intersection_detector_anonymous_noisy_with_carriageway_bearings():
    sim2_doc = load_yaml(TINY)
    sim2_doc["robot"]["start"] = [14.5, 14.5, 45]  # 7.8 m
    sim2 = Simulator(load_world(sim2_doc, source=str(TINY)), 0)
    dets = [sim2.step(VelocityCommand(0.0, 0.0)).intersection for _ in range(40)]
    dets = [d for d in dets if d is not None]
    assert len(dets) in (0, 20)  # a whole pass is missed (p = 0.1) or every frame reports
    if not dets:
        pytest.skip("missed pass")
    pos = np.array([d.position for d in dets])
    true = np.array([5.5 * math.sqrt(2), 0.0])  # robot frame, 45° heading towards C
    assert np.linalg.norm(pos.mean(axis=0) - true) < 0.4
    assert 0.2 < pos.std(axis=0).mean() < 0.8
    b = np.sort(np.array([d.bearings for d in dets]).mean(axis=0))
    # carriageways leave C east, north, west, south: in the robot frame (yaw 45°)
    assert np.degrees(b) == pytest.approx([-135, -45, 45, 135], abs=4)


def test_intersection_missed_with_probability_point_one_per_pass():
    doc = load_yaml(TINY)
    doc["robot"]["start"] = [14.5, 14.5, 45]
    spec = load_world(doc, source=str(TINY))
    misses = 0
    for seed in range(120):
        sim = Simulator(spec, seed)
        sim.step(VelocityCommand(0, 0))
        f = sim.step(VelocityCommand(0, 0))
        misses += f.intersection is None
    assert 3 <= misses <= 24  # 120 passes, p = 0.1: 12 ± 3.3


def test_person_detector_follows_the_head_pan():
    doc = load_yaml(TINY)
    doc["robot"]["start"] = [10.0, 14.0, 0]  # anna at (15.2, 15): ahead, to the left
    doc["pedestrians"] = doc["pedestrians"][:1]
    sim = Simulator(load_world(doc, source=str(TINY)), 0)
    away = [sim.step(VelocityCommand(0, 0, math.pi / 2)).persons for _ in range(2)][1]
    assert away.positions.shape == (0, 2)  # camera panned to the left: she is out of view
    sim.step(VelocityCommand(0, 0, 0.0))
    ahead = sim.step(VelocityCommand(0, 0, 0.0)).persons
    assert ahead.positions.shape == (1, 2)
    assert ahead.positions[0] == pytest.approx([5.2, 1.0], abs=0.4)  # robot frame
    assert ahead.head_pan == 0.0


def test_place_recognised_within_ten_metres():
    doc = load_yaml(TINY)
    doc["robot"]["start"] = [30, 21, 90]  # Cafe at (26, 30): 9.8 m
    sim = Simulator(load_world(doc, source=str(TINY)), 0)
    places = [sim.step(VelocityCommand(0, 0)).place for _ in range(2)]
    assert places[1] is not None and places[1].name == "Cafe"
    doc["robot"]["start"] = [30, 19.5, 90]  # 11.2 m
    sim = Simulator(load_world(doc, source=str(TINY)), 0)
    assert all(sim.step(VelocityCommand(0, 0)).place is None for _ in range(4))


def test_lms400_shaking_moves_the_ground_line():
    doc = load_yaml(TINY)
    doc["robot"]["start"] = [20, 10, 90]
    spec = load_world(doc, source=str(TINY))
    still = Simulator(spec, 0)
    shaky = Simulator(spec, 0, shaking=True)
    r0, r1 = [], []
    for _ in range(20):  # one second: one period of the 1 Hz shake
        r0.append(
            np.nanmean(np.linalg.norm(still.step(VelocityCommand(0, 0)).cloud.points, axis=1))
        )
        r1.append(
            np.nanmean(np.linalg.norm(shaky.step(VelocityCommand(0, 0)).cloud.points, axis=1))
        )
    assert np.ptp(r0) < 0.005
    assert 0.1 < np.ptp(r1) < 0.6  # ±1° of pitch at ~22° moves the line by ~±0.13 m of range


def test_a_world_reused_after_another_episode_gives_the_same_clouds():
    fresh = Simulator(load_world(TINY), 3)
    shared = load_world(TINY)
    other = Simulator(shared, 9)
    for _ in range(40):  # another episode moves the world's cached ground raster elsewhere
        other.step(VelocityCommand(1.0, -0.5))
    again = Simulator(shared, 3)
    for cmd in commands(60):
        fa, fb = fresh.step(cmd), again.step(cmd)
        assert np.array_equal(fa.cloud.points, fb.cloud.points, equal_nan=True)


def wide_cross(width=16.0):
    """A cross of two carriageways ``width`` wide meeting at (40, 40), four sidewalk blocks."""
    h = width / 2
    lo, hi = 40 - h, 40 + h
    blocks = [(0, 0, lo, lo), (hi, 0, 80, lo), (hi, hi, 80, 80), (0, hi, lo, 80)]
    rect = lambda x0, y0, x1, y1: [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]  # noqa: E731
    return {
        "world": "wide-cross",
        "bounds": [0, 0, 80, 80],
        "areas": [{"kind": "street", "height": 0.0, "polygon": rect(0, 0, 80, 80)}]
        + [{"kind": "sidewalk", "height": 0.12, "polygon": rect(*b)} for b in blocks],
        "intersections": {"C": [40, 40]},
        "places": {"P": [70, 70]},
        "robot": {"start": [lo - 1.5, lo - 1.5, 45], "goal": "P"},
    }


@pytest.mark.parametrize(("back", "seen"), [(0.0, True), (5.0, True), (8.5, False)])
def test_a_wide_junction_is_seen_from_its_corner(back, seen):
    """SPEC: the range counts from the junction's carriageway square, not its centre (here
    the corner is 11.3 m from the centre, the robot 2.1 m from the corner, and more)."""
    from ace_bt.sim import SimParams
    from ace_bt.sim.detectors import VisionParams

    doc = wide_cross()
    x = 32.0 - 1.5 - back / math.sqrt(2)
    doc["robot"]["start"] = [x, x, 45]
    params = SimParams(vision=VisionParams(miss=0.0))
    sim = Simulator(load_world(doc), 0, params=params)
    assert len(sim.vision.squares[0]) >= 1
    corners = np.concatenate(sim.vision.squares[0])
    assert corners.min(axis=0) == pytest.approx([32, 32], abs=0.1)
    assert corners.max(axis=0) == pytest.approx([48, 48], abs=0.1)
    dets = [sim.step(VelocityCommand(0.0, 0.0)).intersection for _ in range(16)]
    dets = [d for d in dets if d is not None]
    assert bool(dets) is seen
    if seen:
        assert math.hypot(40 - x, 40 - x) > 8.0  # out of range of the centre point
        b = np.sort(np.degrees([d.bearings for d in dets]), axis=1).mean(axis=0)
        assert b == pytest.approx([-135, -45, 45, 135], abs=6)  # 8 looks at sigma 5 deg


@pytest.mark.parametrize("seed", [11, 15])
def test_every_junction_of_a_generated_city_is_probed_outside_its_square(seed):
    """A junction at a generated city's edge (three wide streets and the outer sidewalk) was
    probed on a circle still inside its square's corners: one bearing, no square, its range
    counted from the centre, so the robot at its corner never saw it (city 11: 4 of 16)."""
    from ace_bt.sim.generate import generate_world

    sim = Simulator(load_world(generate_world(None, seed)), 0)
    vision = sim.vision
    for xy, bearings, squares in zip(
        vision.junctions, vision.bearings, vision.squares, strict=True
    ):
        assert len(bearings) >= 2 and squares, f"junction at {xy}: bearings {bearings}"
        # a grid city: every street leaves along an axis
        off = np.degrees(np.asarray(bearings)) % 90.0
        assert np.all(np.minimum(off, 90.0 - off) < 5.0), f"junction at {xy}: {bearings}"


def test_a_robot_at_the_corner_of_an_edge_junction_is_in_its_detection_range():
    from ace_bt.sim.generate import generate_world

    sim = Simulator(load_world(generate_world(None, 11)), 0)
    # the south-west corner of the bottom-middle block, beside the junction of the south
    # street and the street west of the block (x 62.0-74.7, y 4.5-15.8)
    d = sim.vision.square_distances((75.3, 17.9))
    assert d.min() < 3.0
