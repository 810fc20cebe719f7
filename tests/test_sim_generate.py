"""Generated cities vary, and the generator proves their courses and goals reachable."""

from __future__ import annotations

import copy
import itertools
from functools import cache

import numpy as np
import pytest

from ace_bt.errors import InputError
from ace_bt.sim import generate_world, load_world
from ace_bt.sim.generate import WAITING_BESIDE_RAMP, GenerationError, GenParams
from ace_bt.sim.geom import contains, polygon_distance, segment_distance
from ace_bt.sim.reach import rasterise, reachability_problems
from ace_bt.sim.wall import inside_block

SEEDS = range(6)


@cache
def city(seed: int, blocks: tuple[int, int] = (2, 2)) -> dict:
    return generate_world(blocks, seed)


def blocks_of(doc):
    """The raised block rectangles (sidewalk areas after the outer ring's four pieces)."""
    return [np.array(a["polygon"]) for a in doc["areas"] if a["kind"] == "sidewalk"][4:]


def sidewalk_widths(doc):
    """Per block side (south, east, north, west): curb to the nearest facade."""
    buildings = [np.array(o["polygon"]) for o in doc["obstacles"] if o["kind"] == "building"]
    out = []
    for b in blocks_of(doc):
        x0, y0 = b.min(axis=0)
        x1, y1 = b.max(axis=0)
        inside = [q for q in buildings if contains(b, q.mean(axis=0)[None])[0]]
        lo = np.array([q.min(axis=0) for q in inside])
        hi = np.array([q.max(axis=0) for q in inside])
        out.append(
            (lo[:, 1].min() - y0, x1 - hi[:, 0].max(), y1 - hi[:, 1].max(), lo[:, 0].min() - x0)
        )
    return np.array(out)


def course_length(course) -> float:
    return float(sum(np.hypot(*np.subtract(b, a)) for a, b in itertools.pairwise(course)))


def samples(course, step=0.2):
    c = np.asarray(course, dtype=float)
    return np.concatenate(
        [
            a + np.linspace(0, 1, max(2, int(np.hypot(*(b - a)) / step)))[:, None] * (b - a)
            for a, b in itertools.pairwise(c)
        ]
    )


def test_block_sizes_and_sidewalks_vary_within_and_across_cities():
    sizes, widths = [], []
    for seed in SEEDS:
        doc = city(seed)
        ext = np.array([b.max(axis=0) - b.min(axis=0) for b in blocks_of(doc)])
        assert max(np.ptp(ext[:, 0]), np.ptp(ext[:, 1])) > 2.0  # within a city
        w = sidewalk_widths(doc)
        assert w.min() >= 2.5 - 1e-6 and w.max() <= 4.0 + 1e-6
        assert np.ptp(w) > 0.5
        sizes.append(tuple(np.round(ext[0], 1)))
        widths.append(tuple(np.round(w[0], 2)))
    assert len(set(sizes)) == len(SEEDS) and len(set(widths)) == len(SEEDS)  # across seeds


def test_furniture_of_several_kinds_buildings_with_gaps_and_walkers():
    for seed in SEEDS:
        doc = city(seed)
        kinds = {o["kind"] for o in doc["obstacles"]}
        assert len(kinds & {"pole", "bin", "tree", "bike_stand", "bench", "kiosk"}) >= 4
        assert "car" in kinds
        n_blocks = len(blocks_of(doc))
        assert sum(o["kind"] == "building" for o in doc["obstacles"]) > n_blocks  # gaps
        assert any("walk" in p for p in doc["pedestrians"])


def test_fences_exist_on_some_seeds_and_the_course_never_crosses_one():
    fenced = 0
    for seed in range(12):
        doc = city(seed)
        fences = [o for o in doc["obstacles"] if o["kind"] == "fence"]
        fenced += bool(fences)
        spec = load_world(doc)
        pts = samples(doc["course"])
        with inside_block():
            for ob in spec.obstacles:
                if ob.kind == "fence":
                    assert polygon_distance(ob.polygon, pts).min() >= 0.4
    assert 2 <= fenced <= 11


def test_a_fence_closes_its_sidewalk_from_curb_to_facade():
    seeds = [s for s in range(12) if any(o["kind"] == "fence" for o in city(s)["obstacles"])]
    for seed in seeds[:3]:
        spec = load_world(city(seed))
        with inside_block():
            buildings = [o.polygon for o in spec.obstacles if o.kind == "building"]
            curbs = [a.polygon for a in spec.areas if a.kind == "sidewalk"][4:]
            for fence in (o.polygon for o in spec.obstacles if o.kind == "fence"):
                assert min(polygon_distance(q, fence).min() for q in buildings) == 0.0
                edges = [segment_distance(fence, q, np.roll(q, -1, axis=0)) for q in curbs]
                assert min(e.min() for e in edges) < 0.05  # reaches the curb


def test_a_standing_person_in_the_walkway_of_every_course_with_room_beside():
    for seed in SEEDS:
        doc = city(seed)
        spec = load_world(doc)
        course = np.asarray(doc["course"], dtype=float)
        a, b = course[:-1], course[1:]
        with inside_block():
            ras = rasterise(spec)
        blocked = ras.blocked | ~ras.walkable
        found = False
        for p in doc["pedestrians"]:
            if "walk" in p:
                continue
            xy = np.array(p["at"], dtype=float)
            d = segment_distance(xy[None], a, b)[0]
            k = int(np.argmin(d))
            if d[k] > 1.2 or np.hypot(*(xy - course[0])) < 3.0:
                continue
            u = (b[k] - a[k]) / np.linalg.norm(b[k] - a[k])
            n = np.array([-u[1], u[0]])
            gaps = []
            for sign in (1, -1):
                t = 0.25
                while t < 5.0:
                    r, c = ras.cell(tuple(xy + sign * n * t))
                    if blocked[r, c]:
                        break
                    t += 0.05
                gaps.append(t - 0.25)
            if min(gaps) > 0.25 and max(gaps) >= 1.0:  # not against a facade or curb
                found = True
        assert found, seed


def test_the_course_loops_and_revisits_and_has_a_sensible_length():
    for seed in SEEDS:
        course = np.asarray(city(seed)["course"], dtype=float)
        assert 200.0 <= course_length(course) <= 400.0
        pts = samples(course, 0.5)
        s = np.concatenate([[0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        d = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
        far_along = np.abs(s[:, None] - s[None, :]) > 60.0
        assert (far_along & (d < 0.5)).any()  # came back to where it was


def test_the_goal_is_a_named_place_on_a_sidewalk_drawn_from_the_seed():
    names, starts = set(), set()
    for seed in SEEDS:
        doc = city(seed)
        spec = load_world(doc)
        goal = doc["robot"]["goal"]
        names.add(goal)
        starts.add(tuple(doc["robot"]["start"]))
        with inside_block():
            from ace_bt.sim.ground import ground_of

            _, top = ground_of(spec).compose(np.array([doc["places"][goal]]))
            assert spec.areas[top[0]].kind == "sidewalk"
    assert len(names) >= 4 and len(starts) == len(SEEDS)


def test_generation_is_deterministic_and_blocks_default_to_3x3():
    doc = generate_world(seed=4)
    assert doc == city(4, (3, 3))
    assert len(doc["intersections"]) == 16
    assert generate_world((2, 2), 11) == generate_world((2, 2), 11)


def test_the_check_rejects_a_deliberately_blocked_course():
    doc = copy.deepcopy(city(2))
    assert reachability_problems(load_world(doc)) == []
    sx, sy = doc["robot"]["start"][:2]
    for dx, dy, ln, wd in (
        (2.5, 0, 0.2, 5.4),
        (-2.5, 0, 0.2, 5.4),
        (0, 2.5, 5.4, 0.2),
        (0, -2.5, 5.4, 0.2),
    ):
        doc["obstacles"].append(
            {"kind": "fence", "box": [sx + dx, sy + dy, ln, wd, 0.0], "z": [0.0, 2.0]}
        )
    problems = reachability_problems(load_world(doc))
    assert problems and "cut off" in problems[0]


@pytest.mark.parametrize(("spacing", "ok"), [(1.45, False), (2.4, True)])
def test_the_check_wants_a_metre_beside_each_standing_person(spacing, ok):
    """People round the start, 0.95 m apart (the robot's 0.8 m would fit, the rule's 1.0 m
    not) cut it off; 1.9 m apart they do not."""
    doc = copy.deepcopy(city(2))
    sx, sy = doc["robot"]["start"][:2]
    ring = []
    for d in np.arange(-3.0, 3.0, spacing):
        ring += [(sx + d, sy - 3.0), (sx + 3.0, sy + d), (sx - d, sy + 3.0), (sx - 3.0, sy - d)]
    doc["pedestrians"] += [
        {"id": f"q{k}", "at": [float(x), float(y)]} for k, (x, y) in enumerate(ring)
    ]
    problems = reachability_problems(load_world(doc))
    assert (problems == []) is ok, problems


def test_people_wait_beside_the_ramps_at_a_share_of_the_crossing_ends():
    """GenParams.waiting: people to be led across stand where people wait to cross, beside a
    ramp at the curb on its sidewalk (never on the ramp), and nobody is added without it."""
    seed, blocks = 11, (3, 3)
    plain = generate_world(blocks, seed)
    assert generate_world(blocks, seed, params=GenParams(waiting=0.0)) == plain
    doc = generate_world(blocks, seed, params=GenParams(waiting=0.25))
    assert doc == generate_world(blocks, seed, params=GenParams(waiting=0.25))  # seeded
    ramps = [np.array(a["polygon"]) for a in doc["areas"] if a["kind"] == "ramp"]
    axes = [np.array(a["axis"]) for a in doc["areas"] if a["kind"] == "ramp"]
    sidewalks = [np.array(a["polygon"]) for a in doc["areas"] if a["kind"] == "sidewalk"]
    standing = [np.array(p["at"]) for p in doc["pedestrians"] if "walk" not in p]
    beside = []
    for xy in standing:
        d = np.array([polygon_distance(r, xy[None])[0] for r in ramps])
        k = int(np.argmin(d))
        low = axes[k][0]  # the ramp's curb end
        if d[k] <= WAITING_BESIDE_RAMP + 0.05 and np.hypot(*(xy - low)) < 2.5:
            beside.append(xy)
            assert d[k] > 0.25, "a waiting person's body is clear of the ramp"
            assert any(contains(sw, xy[None])[0] for sw in sidewalks), "on a sidewalk"
    ends = len(ramps)  # a ramp at each end of every crossing
    assert 0.15 * ends <= len(beside) <= 0.35 * ends, (len(beside), ends)
    with pytest.raises(GenerationError, match="waiting"):
        generate_world(blocks, seed, params=GenParams(waiting=1.5))


def test_options_that_force_a_blocked_city_are_a_clear_error():
    with pytest.raises(GenerationError, match="standing") as info:
        generate_world((1, 1), 1, params=GenParams(standing=(150, 150), tries=2))
    assert isinstance(info.value, InputError)


@pytest.mark.parametrize(
    ("params", "option"),
    [
        (GenParams(sidewalk=(1.2, 1.5)), "sidewalk"),
        (GenParams(carriageway=(9.0, 7.0)), "carriageway"),
        (GenParams(furniture=("pole", "fountain")), "furniture"),
        (GenParams(block_w=(12.0, 14.0)), "block_w"),
    ],
)
def test_impossible_options_name_the_option(params, option):
    with pytest.raises(GenerationError) as info:
        generate_world((2, 2), 0, params=params)
    assert info.value.where == f"generate.{option}"
    assert option in str(info.value)


def test_bad_blocks_are_an_error():
    with pytest.raises(ValueError, match="blocks"):
        generate_world((0, 2), 1)


def test_blocks_default_on_the_command_line_and_in_experiments(tmp_path):
    from ace_bt import cli
    from ace_bt.experiment import load_experiment

    out = tmp_path / "city.yaml"
    assert cli.main(["world", "generate", "--seed", "4", "-o", str(out)]) == 0
    assert "3x3" in load_world(out).name
    exp = tmp_path / "e.yaml"
    exp.write_text("experiment: e\nworld: {generate: {seed: 4}}\n")
    assert load_experiment(exp).worlds[0].blocks == (3, 3)
