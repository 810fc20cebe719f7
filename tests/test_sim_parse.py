"""World and dialogue loading: every malformed world gets its exact error (file, line, key)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ace_bt.errors import InputError
from ace_bt.sim import load_dialogue, load_world
from ace_bt.yamlio import load_yaml

DATA = Path(__file__).parent / "data" / "worlds"

# (case, message, line, where, hint)
BAD = [
    ("unknown_top_key", "unknown key 'obstacle'", 7, "obstacle", "obstacles"),
    ("missing_robot", "missing key 'robot'", 1, None, None),
    ("bounds_arity", "expected [xmin, ymin, xmax, ymax], got [0, 0, 20]", 2, "bounds", None),
    (
        "bounds_order",
        "bounds must be [xmin, ymin, xmax, ymax] with xmax > xmin and ymax > ymin",
        2,
        "bounds",
        None,
    ),
    ("area_kind", "unknown area kind 'sidwalk'", 5, "areas[1].kind", "sidewalk"),
    ("polygon_two_points", "a polygon needs 3 or more points, got 2", 4, "areas[0].polygon", None),
    ("point_not_pair", "expected a point [x, y], got [20, 0, 1]", 5, "areas[1].polygon[1]", None),
    (
        "ramp_height",
        "a ramp's height is [at axis start, at axis end], got 0.12",
        6,
        "areas[2].height",
        None,
    ),
    ("ramp_missing_axis", "missing key 'axis'", 6, "areas[2]", None),
    ("height_type", "expected a number, got 'high'", 5, "areas[1].height", None),
    (
        "two_footprints",
        "an obstacle needs exactly one footprint (polygon, box or circle), got 2",
        9,
        "obstacles[1]",
        None,
    ),
    ("z_order", "bottom must be below top, got z: [10, 0]", 8, "obstacles[0].z", None),
    (
        "box_arity",
        "expected box: [cx, cy, length, width, yaw], got [5, 10, 4.2, 1.8]",
        9,
        "obstacles[1].box",
        None,
    ),
    ("circle_radius", "a circle's radius must be positive, got 0", 10, "obstacles[2].circle", None),
    ("obstacle_key", "unknown key 'heigth'", 10, "obstacles[2].heigth", None),
    ("street_unknown", "unknown intersection 'BB'", 12, "streets[0][1]", "B"),
    ("goal_unknown", "unknown place 'Hme'", 14, "robot.goal", "Home"),
    ("duplicate_pedestrian", "duplicate pedestrian id 'eve'", 21, "pedestrians[1].id", None),
    ("walk_speed", "speed must be positive, got -1", 21, "pedestrians[1].walk.speed", None),
    ("knows_type", "expected true or false, got 'maybe'", 18, "pedestrians[0].knows", None),
    ("start_outside", "the start (25, 5) lies outside bounds", 14, "robot.start", None),
    (
        "start_in_building",
        "the start is not free: it overlaps obstacles[0] (building)",
        14,
        "robot.start",
        None,
    ),
    (
        "start_on_curb",
        "the start is not free: it lies within the robot's radius of a curb",
        14,
        "robot.start",
        None,
    ),
    (
        "point_to_unknown",
        "unknown intersection 'Q'",
        20,
        "pedestrians[0].dialogue.answers[0].point_to",
        None,
    ),
    (
        "dialogue_reply",
        "unknown reply 'wlak_away'",
        20,
        "pedestrians[0].dialogue.answers[0].reply",
        "walk_away",
    ),
    (
        "dialogue_ask",
        "unknown question 'directions'",
        20,
        "pedestrians[0].dialogue.answers[0].ask",
        "direction",
    ),
    (
        "dialogue_turn",
        "unknown turn 'rigth'",
        20,
        "pedestrians[0].dialogue.answers[0].route[1]",
        "right",
    ),
    (
        "dialogue_file_missing",
        f"dialogue file not found: {DATA / 'nothere.yaml'}",
        18,
        "pedestrians[0].dialogue",
        None,
    ),
    ("duplicate_key", "duplicate key 'world'", 21, "world", None),
    ("yaml_syntax", "YAML syntax error: expected ',' or ']', but got '<scalar>'", 13, None, None),
]


@pytest.mark.parametrize(("case", "message", "line", "where", "hint"), BAD, ids=[b[0] for b in BAD])
def test_malformed_world_gets_its_exact_error(case, message, line, where, hint):
    path = DATA / f"bad_{case}.yaml"
    with pytest.raises(InputError) as info:
        load_world(path)
    err = info.value
    assert (err.message, err.line, err.where, err.hint) == (message, line, where, hint)
    assert err.file == str(path)


def test_the_table_covers_every_bad_file_and_at_least_15_kinds():
    files = {p.stem[4:] for p in DATA.glob("bad_*.yaml")}
    assert files == {b[0] for b in BAD}
    assert len(files) >= 15


def test_base_world_loads_with_radians_and_inline_dialogue():
    spec = load_world(DATA / "base.yaml")
    assert spec.name == "t"
    assert spec.bounds == (0.0, 0.0, 20.0, 20.0)
    assert spec.goal_name == "Home"
    assert spec.robot_start == (4.0, 5.5, 0.0)
    assert [a.kind for a in spec.areas] == ["street", "sidewalk", "ramp"]
    assert spec.obstacles[2].circle == (15.0, 7.5, 0.08)
    assert spec.pedestrians[0].dialogue.answers[0].point_to == "B"
    assert spec.streets == (("A", "B"),)


def test_a_mapping_loads_like_a_file_and_degrees_become_radians():
    doc = load_yaml(DATA / "base.yaml")
    doc["robot"]["start"] = [4, 5.5, 90]
    doc["obstacles"][1]["box"] = [5, 10, 4.2, 1.8, 90]
    spec = load_world(doc)
    assert spec.robot_start[2] == pytest.approx(math.pi / 2)
    car = spec.obstacles[1].polygon
    assert car[:, 0].max() - car[:, 0].min() == pytest.approx(1.8)  # rotated by 90°
    assert car[:, 1].max() - car[:, 1].min() == pytest.approx(4.2)


def test_dialogue_file_relative_to_world_and_bearing_in_radians(tmp_path):
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "eve.yaml").write_text(
        "answers:\n  - {ask: direction, point_to: {bearing: 90}, route: [left]}\n"
        "  - {ask: confirm, reply: no}\n  - {ask: any, reply: walk_away}\n"
    )
    text = [*(DATA / "base.yaml").read_text().splitlines()[:17], "    dialogue: d/eve.yaml"]
    (tmp_path / "w.yaml").write_text("\n".join(text) + "\n")
    spec = load_world(tmp_path / "w.yaml")
    ans = spec.pedestrians[0].dialogue.answers
    assert ans[0].point_to == pytest.approx(math.pi / 2)
    assert ans[0].route == ("left",)
    assert ans[1].reply == "no"  # YAML's boolean no becomes the reply "no"
    assert ans[2].ask == "any"


@pytest.mark.parametrize(
    ("text", "message", "where"),
    [
        (
            "answers: [{ask: confirm, point_to: A}]",
            "point_to and route answer a direction question, not 'confirm'",
            "answers[0].ask",
        ),
        (
            "answers: [{ask: direction, route: [left]}]",
            "a route needs point_to (where the first leg goes)",
            "answers[0].route",
        ),
        ("answers: [{ask: direction}]", "an answer needs reply or point_to", "answers[0]"),
        (
            "answers: [{ask: direction, point_to: A, reply: refuse}]",
            "point_to goes with reply 'answer', not 'refuse'",
            "answers[0].reply",
        ),
        ("replies: []", "unknown key 'replies'", "replies"),
    ],
)
def test_malformed_dialogue(tmp_path, text, message, where):
    _assert_dialogue_error(tmp_path, text, message, where)


def _assert_dialogue_error(tmp_path, text: str, message: str, where: str) -> None:
    """One line of dialogue YAML fails with this message at this key, on line 1 of its file."""
    f = tmp_path / "d.yaml"
    f.write_text(text + "\n")
    with pytest.raises(InputError) as info:
        load_dialogue(f)
    assert (info.value.message, info.value.where, info.value.file, info.value.line) == (
        message,
        where,
        str(f),
        1,
    )


def _world(polygon, z):
    doc = load_yaml(DATA / "base.yaml")
    doc["obstacles"].append({"kind": "thing", "polygon": polygon, "z": z})
    return doc


@settings(max_examples=40, deadline=None)
@given(
    pts=st.lists(st.tuples(st.floats(12, 19), st.floats(12, 19)), min_size=0, max_size=6),
    z=st.tuples(st.floats(-1, 5), st.floats(-1, 5)),
)
def test_parser_accepts_exactly_the_valid_prisms(pts, z):
    doc = _world([list(p) for p in pts], list(z))
    if not z[0] < z[1]:
        with pytest.raises(InputError, match="bottom must be below top"):
            load_world(doc)
    elif len(pts) < 3:
        with pytest.raises(InputError, match="a polygon needs 3 or more points"):
            load_world(doc)
    else:
        spec = load_world(doc)
        assert spec.obstacles[-1].bottom == z[0]


# -- people's knowledge (knows: true | false | {legs: N}, misleads) and the protocol's asks --


def _eve(tmp_path, *lines):
    """base.yaml with extra lines in eve's mapping (after `at`); returns the file."""
    text = (DATA / "base.yaml").read_text().splitlines()
    at = text.index("    at: [12, 5]")
    f = tmp_path / "w.yaml"
    f.write_text("\n".join([*text[: at + 1], *lines, *text[at + 1 :]]) + "\n")
    return f, at + 2  # the first extra line's number


@pytest.mark.parametrize(
    ("lines", "legs", "misleads"),
    [
        (["    knows: {legs: 2}"], 2, False),
        (["    knows: {legs: 1}", "    misleads: true"], 1, True),
        (["    knows: true", "    misleads: false"], None, False),
    ],
)
def test_knows_legs_and_misleads_load(tmp_path, lines, legs, misleads):
    f, _ = _eve(tmp_path, *lines)
    eve = load_world(f).pedestrians[0]
    assert (eve.knows, eve.legs, eve.misleads) == (True, legs, misleads)


@pytest.mark.parametrize(
    ("lines", "message", "offset", "where", "hint"),
    [
        (
            ["    knows: {legs: 0}"],
            "legs is how many legs of the route the person describes, an integer >= 1, got 0",
            0,
            "pedestrians[0].knows.legs",
            None,
        ),
        (
            ["    knows:", "      legs: two"],
            "legs is how many legs of the route the person describes, an integer >= 1, got 'two'",
            1,
            "pedestrians[0].knows.legs",
            None,
        ),
        (
            ["    knows: {leg: 2}"],
            "unknown key 'leg'",
            0,
            "pedestrians[0].knows.leg",
            "legs",
        ),
        (["    knows: {}"], "missing key 'legs'", 0, "pedestrians[0].knows", None),
        (
            ["    misleads: often"],
            "expected true or false, got 'often'",
            0,
            "pedestrians[0].misleads",
            None,
        ),
        (
            ["    knows: false", "    misleads: true"],
            "misleads needs a person who knows (knows: true or {legs: N})",
            1,
            "pedestrians[0].misleads",
            None,
        ),
        (["    mislead: true"], "unknown key 'mislead'", 0, "pedestrians[0].mislead", "misleads"),
    ],
)
def test_bad_knowledge_gets_its_exact_error(tmp_path, lines, message, offset, where, hint):
    f, line = _eve(tmp_path, *lines)
    with pytest.raises(InputError) as info:
        load_world(f)
    err = info.value
    assert (err.message, err.line, err.where, err.hint, err.file) == (
        message,
        line + offset,
        where,
        hint,
        str(f),
    )


@settings(max_examples=60, deadline=None)
@given(
    knows=st.one_of(
        st.booleans(),
        st.integers(-2, 5),
        st.text(max_size=4),
        st.fixed_dictionaries({"legs": st.one_of(st.integers(-3, 8), st.floats(0, 4))}),
    ),
    misleads=st.booleans(),
)
def test_parser_accepts_exactly_the_valid_knowledge(knows, misleads):
    doc = load_yaml(DATA / "base.yaml")
    doc["pedestrians"][0].update(knows=knows, misleads=misleads)
    legs = knows.get("legs") if isinstance(knows, dict) else None
    valid_legs = isinstance(legs, int) and not isinstance(legs, bool) and legs >= 1
    valid = isinstance(knows, bool) or valid_legs
    knowing = valid and knows is not False
    if not valid or (misleads and not knowing):
        with pytest.raises(InputError):
            load_world(doc)
        return
    eve = load_world(doc).pedestrians[0]
    assert eve.knows is knowing and eve.misleads is misleads
    assert eve.legs == (legs if valid_legs else None)


def test_dialogue_help_and_route_entries(tmp_path):
    f = tmp_path / "d.yaml"
    f.write_text(
        "answers:\n"
        "  - {ask: help, reply: yes}\n"
        "  - {ask: direction, point_to: A}\n"
        "  - {ask: route, route: [left, straight]}\n"
        "  - {ask: route, route: []}\n"
        "  - {ask: route, reply: walk_away}\n"
        "  - {ask: help, reply: ignore}\n"
    )
    a = load_dialogue(f).answers
    assert [(x.ask, x.reply) for x in a] == [
        ("help", "yes"),
        ("direction", "answer"),
        ("route", "answer"),
        ("route", "answer"),
        ("route", "walk_away"),
        ("help", "ignore"),
    ]
    assert a[1].route is None  # no route key: the buttons are left to later entries
    assert a[2].route == ("left", "straight") and a[3].route == ()


@pytest.mark.parametrize(
    ("text", "message", "where"),
    [
        (
            "answers: [{ask: route, point_to: A, route: [left]}]",
            "a route entry answers only the buttons: point_to belongs to a direction entry",
            "answers[0].point_to",
        ),
        ("answers: [{ask: route}]", "a route entry needs route or reply", "answers[0]"),
        (
            "answers: [{ask: route, route: [left], reply: refuse}]",
            "route goes with reply 'answer', not 'refuse'",
            "answers[0].reply",
        ),
        (
            "answers: [{ask: help, route: [left]}]",
            "route answers a direction or route question, not 'help'",
            "answers[0].ask",
        ),
        ("answers: [{ask: helpp, reply: yes}]", "unknown question 'helpp'", "answers[0].ask"),
        ("answers: [{ask: route, route: [lef]}]", "unknown turn 'lef'", "answers[0].route[0]"),
    ],
)
def test_malformed_protocol_entries(tmp_path, text, message, where):
    _assert_dialogue_error(tmp_path, text, message, where)
