"""The default mission tree (trees/ace_mission.yaml) against scripted pedestrians, written the
way a user would (ace_bt.testing): each test asserts the order of the event log — the approach,
the questions and replies, the route graph's changes — and how the episode ended.

The worlds are small and flat: a sidewalk strip along an east-west street, a north-south street
crossing it at J, low fences standing in for the curbs (the laser sees them, so the robot
keeps to the sidewalk without the traversability stage; cheap stages keep each run short),
and, where a test needs one, a pair of ramps across the north-south street.
"""

from __future__ import annotations

import copy

import pytest

from ace_bt.paths import data_dir

STAGES = {
    "slam": "odometry_only",
    "traversability": None,
    "roadmap": None,
    "exploration": None,
    "planner": "grid_astar",
    "local": "pure_pursuit",
}
TREE = data_dir("trees") / "ace_mission.yaml"
H = 0.12  # one height for everything: no curbs (the fences stand in for them)


def fence(x0: float, y0: float, x1: float, y1: float) -> dict:
    return {"kind": "fence", "polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], "z": [0, 1.0]}


STRIP = {
    "world": "strip",
    "bounds": [0, 0, 70, 34],
    "areas": [
        {"kind": "street", "height": H, "polygon": [[0, 0], [70, 0], [70, 34], [0, 34]]},
        {"kind": "sidewalk", "height": H, "polygon": [[0, 10], [40, 10], [40, 34], [0, 34]]},
        {"kind": "sidewalk", "height": H, "polygon": [[48, 10], [70, 10], [70, 34], [48, 34]]},
    ],
    "obstacles": [
        {"kind": "building", "polygon": [[0, 14], [36, 14], [36, 34], [0, 34]], "z": [0, 10]},
        {"kind": "building", "polygon": [[52, 14], [70, 14], [70, 34], [52, 34]], "z": [0, 10]},
        fence(0, 9.7, 40, 10.0),  # the curb along the east-west street
        fence(40.0, 14.0, 40.3, 34),  # the curb along the north-south street, north of the ramp
    ],
    "intersections": {"W": [0, 6], "J": [44, 6], "E": [70, 6], "N": [44, 34]},
    "streets": [["W", "J"], ["J", "E"], ["J", "N"]],
    "places": {"Cafe": [30, 12]},
    "robot": {"start": [6, 12, 0], "goal": "Cafe"},
    "pedestrians": [],
}
"""A sidewalk strip (y 10-14) west of J; the Cafe on it, 24 m east of the start."""


def world(pedestrians: list[dict], **replace) -> dict:
    doc = copy.deepcopy(STRIP)
    doc["pedestrians"] = pedestrians
    doc.update(replace)
    return doc


def person(pid: str, at: list[float], answers: list[dict] | None = None, **keys) -> dict:
    p = {"id": pid, "at": at, "knows": True, **keys}
    if answers is not None:
        p["dialogue"] = {"answers": answers}
    return p


POINT_J = {"ask": "direction", "point_to": "J", "route": []}


def is_(type_: str, **match):
    return lambda e: e["type"] == type_ and all(e.get(k) == v for k, v in match.items())


def said(question: str):
    return is_("dialogue", role="robot", question=question)


def heard(question: str, kind: str | None = None):
    m = {"kind": kind} if kind else {}
    return is_("dialogue", role="person", question=question, **m)


def mission(event: str, **match):
    return is_("mission", event=event, **match)


def approaches(result) -> list[int]:
    return [e["track"] for e in result.events.of("mission", event="approach")]


def answers_applied(n: int):
    def until(ep) -> bool:
        done = [e for e in ep.log.events if e["type"] == "mission" and e.get("event") == "answer"]
        return sum(bool(e.get("applied")) for e in done) >= n

    return until


def run(ace_world, ace_episode, doc, **kwargs):
    kwargs.setdefault("time_limit_s", 60.0)
    kwargs.setdefault("stages", STAGES)
    return ace_episode(ace_world(doc), tree=TREE, **kwargs)


# ================================================================ a truthful person ==


@pytest.mark.slow  # ~18 s: the robot drives the 24 m to the Cafe
def test_a_truthful_person_sends_the_robot_to_the_place(ace_world, ace_episode, tmp_path):
    doc = world([person("anna", [8.3, 12.0], [POINT_J])])
    result = run(ace_world, ace_episode, doc)
    s = result.summary
    assert s["success"] and s["reason"] == "goal_reached", s
    assert s["interactions"] == 1 and s["collisions"] == 0
    assert s["goal_distance_m"] <= 3.0
    ev = result.events
    ev.assert_order(
        mission("approach"),
        said("help"),
        heard("help", "yes"),
        said("direction"),
        heard("direction", "answer"),
        said("pick"),
        heard("pick", "answer"),
        said("route"),
        heard("route", "answer"),
        is_("route", change="connection_added", edge=["S", "G"]),
        said("thanks"),
        mission("edge_begun", edge=["S", "G"]),
        is_("route", change="node_metric", node="G"),
        is_("end", reason="goal_reached"),
    )
    # the head panned towards the coarse pointing before the exact direction was picked
    assert (tmp_path / "episode" / "route_graph.png").is_file()


# ====================================================== people who do not help ======


@pytest.mark.parametrize(
    ("script", "code"),
    [
        pytest.param([{"ask": "help", "reply": "refuse"}], "person_refused", id="refusal"),
        pytest.param(
            [{"ask": "direction", "reply": "dont_know"}], "person_dont_know", id="dont_know"
        ),
        pytest.param(
            [{"ask": "direction", "reply": "walk_away"}], "person_walked_away", id="walk_away"
        ),
    ],
)
def test_a_person_who_does_not_help_makes_the_robot_ask_another(
    ace_world, ace_episode, script, code
):
    doc = world([person("anna", [8.3, 12.0], script), person("bob", [12.5, 13.0], [POINT_J])])
    result = run(ace_world, ace_episode, doc, until=answers_applied(1))
    assert result.summary["reason"] == "until", result.summary
    ev = result.events
    first, second = approaches(result)[:2]
    assert first != second  # another pedestrian, by track id
    ev.assert_order(
        mission("approach", track=first),
        said("help"),
        is_("mission", event="error", code=code),
        mission("next_person"),
        mission("approach", track=second),
        said("help"),
        heard("route", "answer"),
        is_("route", change="connection_added"),
    )
    assert result.summary["interactions"] == 2


def test_no_reply_is_person_ignored_after_ten_seconds(ace_world, ace_episode):
    doc = world(
        [
            person("anna", [8.3, 12.0], [{"ask": "help", "reply": "ignore"}]),
            person("bob", [12.5, 13.0], [POINT_J]),
        ]
    )
    result = run(ace_world, ace_episode, doc, until=answers_applied(1))
    ev = result.events
    help_t = ev.first("dialogue", role="robot", question="help")["t"]
    err = ev.first("mission", event="error", code="person_ignored")
    assert err is not None and 10.0 <= err["t"] - help_t < 10.5
    first, second = approaches(result)[:2]
    assert first != second
    ev.assert_order(
        mission("approach", track=first),
        said("help"),
        mission("error", code="person_ignored"),
        mission("approach", track=second),
        heard("help", "yes"),
        is_("route", change="connection_added"),
    )
    # nobody replied to the first "help": no person dialogue between it and the error
    between = [e for e in ev if help_t <= e["t"] < err["t"] and e["type"] == "dialogue"]
    assert [e["role"] for e in between] == ["robot"]


# ============================================================ nobody in sight ========


def test_nobody_in_sight_the_robot_explores_until_someone_is_found(ace_world, ace_episode):
    # bob stands behind the robot, out of the camera's field of view until the head sweeps
    doc = world(
        [person("bob", [3.0, 12.5], [POINT_J])], robot={"start": [6, 12, 0], "goal": "Cafe"}
    )
    result = run(
        ace_world,
        ace_episode,
        doc,
        until=answers_applied(1),
        stages={**STAGES, "exploration": "frontiers"},
    )
    ev = result.events
    ev.assert_order(
        mission("error", code="no_person_found"),
        mission("explore"),
        mission("person_found"),
        mission("approach"),
        heard("route", "answer"),
        is_("route", change="connection_added"),
    )
