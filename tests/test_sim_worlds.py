"""The shipped worlds, the generator, drawing, and the composed height field."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ace_bt.paths import default_file
from ace_bt.sim import Simulator, draw_world, generate_world, load_world
from ace_bt.sim.generate import GenParams
from ace_bt.sim.geom import contains, polygon_distance, segment_distance
from ace_bt.sim.ground import Ground
from ace_bt.sim.spec import Area


def course_samples(course, step=0.2):
    c = np.asarray(course, dtype=float)
    out = [
        a + t * (b - a)
        for a, b in itertools.pairwise(c)
        for t in np.linspace(0, 1, int(np.hypot(*(b - a)) / step) + 1)
    ]
    return np.array(out)


def blocking_distance(sim, pts):
    """Centre distance from each point to the nearest blocking prism or curb."""
    best = np.full(len(pts), np.inf)
    for ob in sim.spec.obstacles:
        if sim.ground.blocks(ob):
            best = np.minimum(best, polygon_distance(ob.polygon, pts))
    a, b = sim.ground.curb_arrays()
    return np.minimum(best, segment_distance(pts, a, b).min(axis=1))


@pytest.mark.parametrize(
    ("name", "min_length", "min_centre_clearance"),
    [("munich_mini.yaml", 300.0, 1.19), ("narrow.yaml", 100.0, 0.52), ("tiny.yaml", 20.0, 1.09)],
)
def test_shipped_world_course_is_drivable(name, min_length, min_centre_clearance):
    spec = load_world(default_file("worlds", name))
    sim = Simulator(spec, 0)
    course = spec.course
    length = sum(np.hypot(*np.subtract(b, a)) for a, b in itertools.pairwise(course))
    assert length >= min_length
    pts = course_samples(course)
    clear = blocking_distance(sim, pts)
    assert clear.min() >= min_centre_clearance  # centre distance; the robot's radius is 0.4
    # never on a bare carriageway: crossings go over ramps and crosswalks
    _, top = sim.ground.compose(pts)
    kinds = {spec.areas[i].kind for i in top}
    assert "street" not in kinds
    assert np.allclose(sim.course_in_map_frame()[0], (0.0, 0.0))


def test_default_world_has_the_required_shape():
    spec = load_world(default_file("worlds", "munich_mini.yaml"))
    assert len(spec.intersections) >= 16  # 3 x 3 blocks
    assert sum(a.kind == "ramp" for a in spec.areas) >= 2 * 48
    assert {o.kind for o in spec.obstacles} >= {"building", "car", "pole", "bench"}
    assert len(spec.pedestrians) >= 9


def test_narrow_world_sidewalks_and_free_width():
    spec = load_world(default_file("worlds", "narrow.yaml"))
    blocks = [a for a in spec.areas if a.kind == "sidewalk"][4:]  # after the outer ring
    buildings = [o for o in spec.obstacles if o.kind == "building"]
    for sw, b in zip(blocks, buildings, strict=True):  # 1.6 m from curb to facade
        assert sw.polygon.min(axis=0) + 1.6 == pytest.approx(b.polygon.min(axis=0))
        assert sw.polygon.max(axis=0) - 1.6 == pytest.approx(b.polygon.max(axis=0))
    furniture = [o for o in spec.obstacles if o.kind in ("pole", "bench")]
    assert len(furniture) >= 10
    for o in furniture:  # the wider gap beside each item, curb side or facade side
        c = o.polygon.mean(axis=0)
        k = next(k for k, sw in enumerate(blocks) if contains(sw.polygon, c[None])[0])
        a, b = blocks[k].polygon, np.roll(blocks[k].polygon, -1, axis=0)
        to_curb = segment_distance(o.polygon, a, b).min()
        to_facade = polygon_distance(buildings[k].polygon, o.polygon).min()
        assert max(to_curb, to_facade) >= 1.2 - 1e-6, (o.kind, to_curb, to_facade)


@settings(max_examples=6, deadline=None)
@given(nx=st.integers(1, 3), ny=st.integers(1, 3), seed=st.integers(0, 10_000))
def test_generated_worlds_load_with_a_course(nx, ny, seed):
    doc = generate_world((nx, ny), seed)
    spec = load_world(doc, source="generated")
    assert len(spec.intersections) == (nx + 1) * (ny + 1)
    assert len(spec.streets) == nx * (ny + 1) + ny * (nx + 1)
    length = sum(
        np.hypot(*np.subtract(b, a)) for a, b in zip(spec.course, spec.course[1:], strict=False)
    )
    assert 150 <= length <= 450  # GenParams.course_length (200, 400), cut at a leg's end
    assert generate_world((nx, ny), seed) == doc  # deterministic


def test_generator_options_and_errors():
    params = GenParams(ramps=False, cars=False, furniture=("pole",), fences=(0, 0))
    doc = generate_world((2, 1), 1, params=params)
    kinds = {a["kind"] for a in doc["areas"]}
    assert "ramp" not in kinds and "crosswalk" not in kinds
    assert {o["kind"] for o in doc["obstacles"]} == {"building", "pole", "wall"}
    with pytest.raises(ValueError):
        generate_world((0, 2), 1)


def test_draw_world_writes_a_png(tmp_path):
    spec = load_world(default_file("worlds", "tiny.yaml"))
    out = tmp_path / "w.png"
    draw_world(spec, out, trajectory=[(4, 14), (10, 14), (14, 10)])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert out.stat().st_size > 10_000


# ------------------------------------------------------------------ the height field --

rect = st.tuples(st.floats(0, 8), st.floats(0, 8), st.floats(0.5, 6), st.floats(0.5, 6))


def _box(x, y, w, h):
    return np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]], dtype=float)


@settings(max_examples=40, deadline=None)
@given(
    rects=st.lists(st.tuples(rect, st.floats(0, 0.3)), min_size=1, max_size=4),
    pts=st.lists(st.tuples(st.floats(0, 14), st.floats(0, 14)), min_size=1, max_size=20),
)
def test_later_area_overrides_earlier(rects, pts):
    areas = tuple(Area("sidewalk", _box(*r), h) for r, h in rects)
    g = Ground(areas)
    xy = np.array(pts)
    h = g.height_at(xy)
    for k, p in enumerate(xy):
        want = 0.0
        for r, hh in rects:
            x, y, w, ht = r
            if x < p[0] < x + w and y < p[1] < y + ht:
                want = hh
        on_edge = any(
            min(
                abs(p[0] - r[0]), abs(p[0] - r[0] - r[2]), abs(p[1] - r[1]), abs(p[1] - r[1] - r[3])
            )
            < 1e-9
            for r, _ in rects
        )
        if not on_edge:
            assert h[k] == pytest.approx(want)


@settings(max_examples=40, deadline=None)
@given(s=st.floats(-0.5, 1.5), h0=st.floats(0, 0.2), h1=st.floats(0, 0.2))
def test_ramp_is_linear_along_its_axis_and_clamped(s, h0, h1):
    ramp = Area("ramp", _box(-1, -1, 12, 2), (h0, h1), ((0.0, 0.0), (10.0, 0.0)))
    got = ramp.height_at(np.array([[10.0 * s, 0.3]]))[0]
    assert got == pytest.approx(h0 + (h1 - h0) * min(max(s, 0.0), 1.0))


@settings(max_examples=25, deadline=None)
@given(r=rect, h=st.floats(0.0, 0.2))
def test_curbs_exactly_where_the_ground_jumps_more_than_3cm(r, h):
    g = Ground((Area("street", _box(-5, -5, 30, 30), 0.0), Area("sidewalk", _box(*r), h)))
    curbs = g.curbs()
    if h <= 0.03:
        assert curbs == ()
        return
    length = sum(np.hypot(c.b[0] - c.a[0], c.b[1] - c.a[1]) for c in curbs)
    assert length == pytest.approx(2 * (r[2] + r[3]), rel=1e-6)
    x, y, w, ht = r
    for c in curbs:
        for p in (c.a, c.b):
            assert (
                min(abs(p[0] - x), abs(p[0] - x - w)) < 1e-9
                or min(abs(p[1] - y), abs(p[1] - y - ht)) < 1e-9
            )
        assert c.high - c.low == pytest.approx(h)


@pytest.mark.slow
def test_default_course_driven_on_the_true_pose_without_a_collision():
    """A pure-pursuit follower on the true pose drives all of munich_mini's course: down and
    up the ramps of one crossing, past the furniture and the pedestrians, touching nothing."""
    import math

    from ace_bt.messages import VelocityCommand

    spec = load_world(default_file("worlds", "munich_mini.yaml"))
    sim = Simulator(spec, 1)
    course = np.array(spec.course)
    k, low = 0, np.inf
    for _ in range(int(420 / sim.dt)):
        p = sim.true_pose_world()
        while k < len(course) - 1 and math.hypot(*(course[k] - (p.x, p.y))) < 1.0:
            k += 1
        err = math.atan2(course[k][1] - p.y, course[k][0] - p.x) - p.theta
        err = (err + math.pi) % (2 * math.pi) - math.pi
        sim.step(VelocityCommand(0.0 if abs(err) > 0.8 else 1.0, max(-1.0, min(1.0, 2 * err))))
        if k % 4 == 0:
            low = min(low, sim.clearance())
        if k == len(course) - 1 and math.hypot(*(course[-1] - (p.x, p.y))) < 0.5:
            break
    assert k == len(course) - 1 and sim.time < 420
    assert sim.collisions == []
    assert low > 0.3
    assert sim.stats()["crossings"] == 1
