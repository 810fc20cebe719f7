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
    "slam": "ground_truth",  # dialogue logic under test, not SLAM: the pose is exact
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


@pytest.mark.slow  # each ~10 s: two people, no driving to speak of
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


@pytest.mark.slow  # ~15 s: the 10 s silence, then bob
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


def square_world(pedestrians: list[dict]) -> dict:
    """STRIP with the west block's building moved back to y = 22 (the sidewalk a square 12 m
    deep), a billboard standing on the square, and the Cafe on the east block, out of sight.
    The robot starts at (20, 14.1) facing north; the billboard's 0.85 m face, about 1 m
    north-west of it, hides from it a person walking west along y = 15.55 from x 18.9 to
    16.9 (2 m, longer than the tracker keeps a person it should see but does not)."""
    doc = world(pedestrians)
    obstacles = copy.deepcopy(STRIP["obstacles"])
    obstacles[0]["polygon"] = [[0, 22], [36, 22], [36, 34], [0, 34]]
    obstacles.append({"kind": "billboard", "box": [18.825, 14.95, 0.85, 0.2, 0], "z": [0, 2.0]})
    doc["obstacles"] = obstacles
    doc["places"] = {"Cafe": [62.0, 12.0]}
    doc["robot"] = {"start": [20.0, 14.1, 90.0], "goal": "Cafe"}
    return doc


def test_a_walker_tracked_again_under_a_new_id_is_not_asked_twice(ace_world, ace_episode):
    """Issue 15: anna walks past the robot, is asked, does not know, and walks on; behind the
    billboard the tracker loses her, and it reports her again under a new track id (and once
    more after the robot looked away, when she has stopped). She is the same person: the
    robot asks bob, standing behind it, instead (today's code asked anna again)."""
    # anna passes 1.45 m in front of the robot (hearing distance) at the default 1.2 m/s
    anna = person(
        "anna",
        [20.3, 15.55],
        [{"ask": "direction", "reply": "dont_know"}],
        walk={"path": [[15.0, 15.55]], "loop": False},
    )
    doc = square_world([anna, person("bob", [20.0, 11.0], [POINT_J])])
    # the default local planner: pure_pursuit drives into the billboard when turning to anna
    stages = {**STAGES, "local": "dynamic_window"}
    result = run(ace_world, ace_episode, doc, stages=stages, until=answers_applied(1))
    assert result.summary["reason"] == "until", result.summary
    ev = result.events
    helped = [e["pedestrian"] for e in ev.of("sim", event="pedestrian_heard", question="help")]
    assert helped == ["anna", "bob"]  # by the simulator's ids: anna was asked once
    first, second = approaches(result)
    again = [e["track"] for e in ev.of("mission", event="same_person")]
    assert again and second not in [first, *again]  # anna's tracks, and bob's
    ev.assert_order(
        mission("approach", track=first),
        said("help"),
        heard("direction", "dont_know"),
        said("thanks"),
        mission("explore"),  # nobody else in sight
        mission("same_person", was=first),  # she walks on, tracked again under a new id
        mission("person_found", track=second),
        mission("approach", track=second),
        said("help"),
        heard("route", "answer"),
        is_("route", change="connection_added"),
    )


# ============================================================ nobody in sight ========


@pytest.mark.slow  # ~12 s: the look round before bob is seen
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


# ========================================================== led across the street =====


def ramp(x0: float, x1: float, low_x: float, top_x: float) -> dict:
    return {
        "kind": "ramp",
        "polygon": [[x0, 10.8], [x1, 10.8], [x1, 13.2], [x0, 13.2]],
        "height": [H, H],
        "axis": [[low_x, 12.0], [top_x, 12.0]],
    }


def crossing_world(pedestrians: list[dict]) -> dict:
    """STRIP with a crossing over the north-south street at y = 12 (ramps at x 38.8-40 and
    48-49.2, fences along the east block's curbs), the Cafe on the east block."""
    doc = world(pedestrians)
    doc["areas"] += [ramp(38.8, 40.0, 40.0, 38.8), ramp(48.0, 49.2, 48.0, 49.2)]
    doc["obstacles"] += [
        fence(40.0, 10.0, 40.3, 10.8),
        fence(40.0, 13.2, 40.3, 14.0),
        fence(47.7, 10.0, 48.0, 10.8),
        fence(47.7, 13.2, 48.0, 34.0),
        fence(48.0, 9.7, 70.0, 10.0),
    ]
    doc["places"] = {"Cafe": [62.0, 12.0]}
    doc["robot"] = {"start": [14.0, 12.0, 0.0], "goal": "Cafe"}
    return doc


LEADER = [
    {"ask": "direction", "point_to": "E", "route": []},
    {"ask": "cross_street", "reply": "yes"},
]


@pytest.mark.slow  # ~30 s: 25 m to the corner, the talk, the crossing
def test_a_person_leads_the_robot_across_the_street(ace_world, ace_episode):
    doc = crossing_world(
        [
            person(
                "anna", [16.3, 12.0], [{"ask": "direction", "point_to": "J", "route": ["straight"]}]
            ),
            person("bob", [37.0, 12.8], LEADER),
        ]
    )
    result = run(
        ace_world,
        ace_episode,
        doc,
        time_limit_s=120.0,
        until=lambda ep: (
            {"crossing_completed", "crossed"}
            <= {e.get("event") for e in ep.log.events if e["type"] in ("sim", "mission")}
        ),
    )
    s = result.summary
    assert s["reason"] == "until", s
    assert s["crossings"] == 1 and s["crossings_led"] == 1 and s["collisions"] == 0
    assert s["carriageway_unled_s"] == 0.0  # every step on the carriageway led
    first = approaches(result)[0]
    second = result.events.first("mission", event="leader")["track"]
    assert first != second  # the leader is another pedestrian
    result.events.assert_order(
        mission("approach", track=first),
        is_("route", change="connection_added", edge=["S", "N1"]),
        mission("edge_begun", edge=["S", "N1"]),
        is_("route", change="node_metric", node="N1"),
        mission("arrived", node="N1"),
        mission("approach", track=second),
        heard("route", "answer"),
        is_("route", change="raised", edge=["N1", "G"]),
        said("cross_street"),
        heard("cross_street", "yes"),
        mission("leader", track=second),
        mission("crossing_begun", track=second),
        mission("crossed", track=second),
        said("thanks"),  # the robot thanks the leader on the far side
    )
    result.events.assert_order(  # led all the way onto the far sidewalk
        mission("crossing_begun", track=second), is_("sim", event="crossing_completed", led=True)
    )
    # the cross_street utterance names the street by bearing (robot frame, facing bob)
    ask = result.events.first("dialogue", role="robot", question="cross_street")
    assert ask["bearing"] is not None


# ===================================== a partial answer, then "are you sure?" ========


@pytest.mark.slow  # ~30 s: the robot drives to J before the second and third person
def test_an_answer_sending_the_robot_back_is_doubted_and_another_person_asked(
    ace_world, ace_episode
):
    # anna knows the way only to J: at J the route has run out; bob sends the robot back the
    # way it came (west), is asked "are you sure?", says no; carl is asked next
    bob = [{"ask": "direction", "point_to": "W", "route": []}, {"ask": "confirm", "reply": "no"}]
    carl = [{"ask": "direction", "point_to": "N", "route": []}]
    doc = world(
        [
            person("anna", [8.3, 12.0], [POINT_J]),
            person("bob", [37.6, 13.2], bob),
            person("carl", [33.0, 13.2], carl),
        ],
        places={"Cafe": [38.0, 30.0]},
    )
    result = run(ace_world, ace_episode, doc, time_limit_s=120.0, until=answers_applied(2))
    s = result.summary
    assert s["reason"] == "until", s
    tracks = approaches(result)
    assert len(set(tracks)) == 3, tracks  # three different people
    anna, bob_id, carl_id = tracks[:3]
    result.events.assert_order(
        mission("approach", track=anna),
        is_("route", change="connection_added", edge=["S", "G"]),
        mission("edge_begun", edge=["S", "G"]),
        # the route ran out at J: the leg now ends at a new metric node there
        is_("route", change="deleted", edge=["S", "G"], reason="exhausted"),
        mission("arrived", node="N1"),
        mission("approach", track=bob_id),
        heard("route", "answer"),
        mission("answer", track=bob_id, applied=False, conflict="back_along_traversed"),
        said("confirm"),
        heard("confirm", "no"),
        mission("discarded", track=bob_id),
        said("thanks"),
        mission("approach", track=carl_id),
        heard("route", "answer"),
        is_("route", change="connection_added", edge=["N1", "G"]),
    )
    # the doubted answer changed nothing: no connection towards the west was ever added
    added = result.events.of("route", change="connection_added")
    assert all(abs(abs(e["bearing_deg"]) - 180.0) > 45.0 for e in added)


# ========================================= a wrong answer ending in a dead end ========


@pytest.mark.slow  # ~20 s
def test_a_fence_across_the_sidewalk_is_a_dead_end_and_another_person_is_asked(
    ace_world, ace_episode
):
    doc = world(
        [
            person("anna", [8.3, 12.0], [POINT_J]),
            person("bob", [14.0, 13.3], [{"ask": "direction", "point_to": "N", "route": []}]),
        ]
    )
    doc["obstacles"].append(fence(19.0, 10.0, 19.3, 14.0))  # closes the sidewalk
    result = run(ace_world, ace_episode, doc, time_limit_s=90.0, until=answers_applied(2))
    s = result.summary
    assert s["reason"] == "until" and s["collisions"] == 0, s
    anna, bob_id = approaches(result)[:2]
    assert anna != bob_id
    result.events.assert_order(
        mission("approach", track=anna),
        mission("edge_begun", edge=["S", "G"]),
        mission("error", code="dead_end"),
        is_("route", change="deleted", edge=["S", "G"], reason="dead_end"),
        mission("connection_deleted", edge=["S", "G"]),
        mission("approach", track=bob_id),
        heard("route", "answer"),
        is_("route", change="connection_added"),
    )


# ============================================== a leader lost mid-crossing (unit) =====


def _wired(cls, **params):
    node = cls(cls.NAME, cls.Params(**params))
    node.setup_ports(port_remappings=dict(cls.DEFAULT_KEYS), subtree_namespace="/")
    return node


def test_a_leader_lost_mid_crossing_is_lost_person_and_the_robot_goes_back(ace_blackboard):
    from py_trees.common import Status

    from ace_bt.behaviours.dialogue import FollowPersonAcrossStreet
    from ace_bt.behaviours.mission import ReturnToSidewalk
    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track
    from ace_bt.mission import IntersectionMatcher, RouteGraph
    from ace_bt.mission.memory import MissionEvents, MissionMemory

    bb = ace_blackboard.storage
    graph = RouteGraph()
    mem = MissionMemory(IntersectionMatcher(graph), MissionEvents())
    mem.leader, mem.cross_from, mem.cross_bearing = 7, (0.0, 0.0), 0.0
    bb.update({"/route": graph, "/mission/state": mem, "/mission/leader": 7})
    follow = _wired(FollowPersonAcrossStreet)
    back = _wired(ReturnToSidewalk)

    def at(t: float, x: float, tracks: tuple) -> None:
        bb.update({"/time": t, "/pose": Pose2D(x, 0.0, 0.0), "/tracks": tracks})

    # the leader walks ahead across the street; the robot follows 1.6 m behind, on the
    # carriageway (the only goals that allow it)
    for k in range(10):
        t = 0.1 * k
        at(t, 0.5 * t, (Track(7, 2.5 + 0.6 * t, 0.0, 0.6, 0.0, t),))
        assert follow.tick_once() is None and follow.status is Status.RUNNING
    goal = bb["/nav/goal"]
    # 1.6 m behind the leader (the goal moves in steps of 0.4 m)
    assert goal.allow_carriageway and goal.x == pytest.approx(2.5 + 0.6 * 0.9 - 1.6, abs=0.45)
    # mid-crossing the leader is no longer tracked: after lost_s, lost_person
    last_seen = (Track(7, 3.04, 0.0, 0.6, 0.0, 0.9),)
    at(2.0, 1.0, last_seen)
    follow.tick_once()
    assert follow.status is Status.RUNNING
    at(4.0, 1.0, last_seen)
    follow.tick_once()
    assert follow.status is Status.FAILURE
    assert bb["/mission/error"] == "lost_person"
    assert mem.leader is None and bb.get("/mission/leader") is None
    assert 7 in mem.asked  # not asked to lead again
    # the recovery: back to where the crossing began (the sidewalk), then ask again
    back.tick_once()
    goal = bb["/nav/goal"]
    assert (goal.x, goal.y) == (0.0, 0.0) and goal.allow_carriageway
    assert bb["/mission/error"] == "lost_person"
    at(20.0, 0.3, ())
    back.tick_once()
    assert bb.get("/mission/error") is None and bb.get("/nav/goal") is None
    kinds = [e["event"] for e in mem.events.drain()]
    assert kinds == ["crossing_begun", "error", "back_on_sidewalk"]


def test_a_leader_lost_after_getting_across_sends_the_robot_on_not_back(ace_blackboard):
    """The leader walked 6 m across and on, out of sight, while the robot, 4.5 m across, was
    not yet sure by its own perception to be off the carriageway: lost_person. The nearer
    sidewalk is the far one, where the leader was last seen: the recovery goes there, not
    back over the street unled (munich_mini missions seeds 4 and 7, with leaders who walk
    off after the lead)."""
    from py_trees.common import Status

    from ace_bt.behaviours.mission import ReturnToSidewalk
    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track

    bb, follow = _follower(ace_blackboard)
    back = _wired(ReturnToSidewalk)
    mem = bb["/mission/state"]
    t = 0.0
    for k in range(40):  # they walk 6 m across at 0.6 m/s, the robot 1.6 m behind
        t = 0.25 * k
        x = min(1.0 + 0.6 * t, 7.0)
        bb.update({"/time": t, "/pose": Pose2D(max(x - 2.5, 0.0), 0.0, 0.0)})
        bb["/tracks"] = (Track(7, x, 0.0, 0.6, 0.0, t),)
        follow.tick_once()
    assert follow.status is Status.RUNNING
    for _ in range(20):  # out of sight
        t += 0.25
        bb.update({"/time": t, "/pose": Pose2D(4.5, 0.0, 0.0), "/tracks": ()})
        follow.tick_once()
        if follow.status is not Status.RUNNING:
            break
    assert follow.status is Status.FAILURE and bb["/mission/error"] == "lost_person"
    assert mem.cross_to == pytest.approx((7.0, 0.0), abs=0.2)  # last seen
    back.tick_once()
    goal = bb["/nav/goal"]
    assert goal.allow_carriageway and (goal.x, goal.y) == pytest.approx(mem.cross_to)


def test_a_return_that_navigation_cannot_drive_gives_up_rather_than_stands(ace_blackboard):
    """Where the crossing began is unreachable now (navigation fails: it lies in the inflated
    obstacles, say): the recovery clears the error where the robot stands so that the
    mission asks again, instead of holding a goal nobody reaches until the episode ends as
    stuck (munich_mini mission, seed 0: goal_occupied at 116.95 s, stuck at 146.85 s)."""
    from ace_bt.behaviours.mission import ReturnToSidewalk
    from ace_bt.geometry import Pose2D
    from ace_bt.messages import NavState, NavStatus
    from ace_bt.mission import IntersectionMatcher, RouteGraph
    from ace_bt.mission.memory import MissionEvents, MissionMemory

    bb = ace_blackboard.storage
    mem = MissionMemory(IntersectionMatcher(RouteGraph()), MissionEvents())
    mem.cross_from = (5.0, 0.0)
    bb.update(
        {"/mission/state": mem, "/mission/error": "lost_person", "/time": 1.0,
         "/pose": Pose2D(0.0, 0.0, 0.0)}
    )  # fmt: skip
    back = _wired(ReturnToSidewalk)
    back.tick_once()
    goal = bb["/nav/goal"]
    assert (goal.x, goal.y) == (5.0, 0.0)
    bb["/nav/status"] = NavStatus(1.0, NavState.ACTIVE, goal)
    back.tick_once()
    assert bb["/mission/error"] == "lost_person" and bb["/nav/goal"] == goal
    bb["/nav/status"] = NavStatus(1.1, NavState.FAILED, goal, "goal_occupied")
    back.tick_once()
    assert bb.get("/mission/error") is None and bb.get("/nav/goal") is None
    assert mem.cross_from is None
    events = mem.events.drain()
    assert [e["event"] for e in events] == ["return_failed"]
    assert events[0]["why"] == "goal_occupied"


def test_the_follower_engages_its_leader_under_a_new_track_id(ace_blackboard):
    """UpdateRoute took track 9 for the leader (track 7) seen again: the follower follows
    track 9 and the guards except it, as they excepted track 7."""
    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track

    bb, follow = _follower(ace_blackboard)
    mem = bb["/mission/state"]
    bb["/mission/engaged_track"] = 7
    for k in range(6):
        t = 0.25 * k
        bb.update(
            {"/time": t, "/pose": Pose2D(0.0, 0.0, 0.0),
             "/tracks": (Track(7, 1.6 + 0.6 * t, 0.0, 0.6, 0.0, t),)}
        )  # fmt: skip
        follow.tick_once()
    mem.leader = 9  # what MissionMemory.observe does when it takes 9 for 7
    bb.update(
        {"/time": 1.75, "/pose": Pose2D(0.3, 0.0, 0.0),
         "/tracks": (Track(9, 2.7, 0.0, 0.6, 0.0, 1.75),)}
    )  # fmt: skip
    follow.tick_once()
    assert bb["/mission/engaged_track"] == 9 and bb["/mission/leader"] == 9
    assert bb.get("/mission/error") is None


# ========================================================= the dead-end test (unit) ===


def test_way_ahead_tells_a_closed_sidewalk_from_an_open_one():
    import numpy as np

    from ace_bt.geometry import Pose2D
    from ace_bt.grid import OccupancyGrid
    from ace_bt.mission.perception import way_ahead

    g = OccupancyGrid.empty(-10.0, -4.0, 20.0, 4.0, 0.1)
    g.prob[:] = 0.05
    g.observed[:] = True
    rows = g.world_to_cell(np.array([[0.0, -2.0], [0.0, 2.0]]))[:, 0]
    g.prob[rows[0] - 1 : rows[0] + 1, :] = 0.95  # the curb
    g.prob[rows[1] : rows[1] + 2, :] = 0.95  # the building
    pose = Pose2D(0.0, 0.0, 0.0)
    assert way_ahead(g, pose, 0.0)  # a clear sidewalk 20 m on
    col = g.world_to_cell(np.array([[4.0, 0.0]]))[0, 1]
    closed = g.copy()
    closed.prob[:, col : col + 2] = 0.95  # a fence across, 4 m ahead
    closed.observed[:, col + 2 :] = False  # what lies behind it is unseen
    assert not way_ahead(closed, pose, 0.0)
    assert way_ahead(closed, pose, np.pi)  # the way back is open
    gap = closed.copy()
    gap.prob[rows[0] + 5 : rows[0] + 15, col : col + 2] = 0.05  # a 1 m gap in the fence
    assert way_ahead(gap, pose, 0.0)


def test_the_robot_follows_in_the_leader_s_footsteps(ace_blackboard):
    """The leader walks 3 m east to a ramp, then north over the street: the robot's goal is
    1.6 m behind them along the way they walked (on the ramp's line), not 1.6 m behind them
    along the direction across (beside the ramp, where its side curb is)."""
    from ace_bt.behaviours.dialogue import FollowPersonAcrossStreet
    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track
    from ace_bt.mission import IntersectionMatcher, RouteGraph
    from ace_bt.mission.memory import MissionEvents, MissionMemory

    bb = ace_blackboard.storage
    graph = RouteGraph()
    mem = MissionMemory(IntersectionMatcher(graph), MissionEvents())
    mem.leader, mem.cross_from, mem.cross_bearing = 7, (0.0, 0.0), 1.5708  # across: north
    bb.update({"/route": graph, "/mission/state": mem, "/mission/leader": 7})
    follow = _wired(FollowPersonAcrossStreet)
    walk = [(1.0 + 0.25 * k, 0.0) for k in range(13)] + [(4.0, 0.25 * k) for k in range(1, 5)]
    for k, (x, y) in enumerate(walk):
        t = 0.25 * k
        vx, vy = (1.0, 0.0) if y == 0.0 else (0.0, 1.0)
        bb.update(
            {"/time": t, "/pose": Pose2D(0.0, 0.0, 0.0), "/tracks": (Track(7, x, y, vx, vy, t),)}
        )
        follow.tick_once()
    goal = bb["/nav/goal"]
    # the leader at (4, 1): 1.6 m back along the walk is (3.4, 0), on the eastward leg
    assert goal.allow_carriageway
    assert goal.x == pytest.approx(3.4, abs=0.45) and goal.y == pytest.approx(0.0, abs=0.3)


def _follower(ace_blackboard, across: float = 0.0):
    from ace_bt.behaviours.dialogue import FollowPersonAcrossStreet
    from ace_bt.mission import IntersectionMatcher, RouteGraph
    from ace_bt.mission.memory import MissionEvents, MissionMemory

    bb = ace_blackboard.storage
    graph = RouteGraph()
    mem = MissionMemory(IntersectionMatcher(graph), MissionEvents())
    mem.leader, mem.cross_from, mem.cross_bearing = 7, (0.0, 0.0), across
    bb.update({"/route": graph, "/mission/state": mem, "/mission/leader": 7})
    return bb, _wired(FollowPersonAcrossStreet)


def _carriageway(x0: float, x1: float):
    """A perceived carriageway: the band x0 <= x < x1 (y from -5 to 5)."""
    import numpy as np

    from ace_bt.messages import CarriagewayMap

    res = 0.1
    mask = np.zeros((100, 200), dtype=bool)
    cols = np.arange(200) * res - 5.0 + res / 2
    mask[:, (cols >= x0) & (cols < x1)] = True
    return CarriagewayMap(0.0, (-5.0, -5.0), res, mask)


def test_the_robot_declares_the_far_side_only_once_off_the_carriageway(ace_blackboard):
    """The leader crossed 6 m and stands. The robot closes in to close_distance behind them,
    and thanks them only once its own perception puts it off the carriageway: not while it
    stands on it, nor beside a hole in the layer with carriageway ahead (a leader who stops
    mid-street). (It used to declare "crossed" 2.6 m behind a stopped leader, wherever it
    stood.)"""
    from py_trees.common import Status

    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track

    bb, follow = _follower(ace_blackboard)
    bb["/carriageway"] = _carriageway(-1.0, 5.0)
    t = 0.0
    for k in range(56):  # walks 6 m at 0.6 m/s, then stands 4 s
        t = 0.25 * k
        x, v = min(0.6 * t, 6.0), (0.6 if 0.6 * t < 6.0 else 0.0)
        bb.update({"/time": t, "/pose": Pose2D(x - 1.8, 0.0, 0.0)})
        bb["/tracks"] = (Track(7, x, 0.0, v, 0.0, t),)
        follow.tick_once()
        assert follow.status is Status.RUNNING, t  # 1.8 m behind, on the carriageway
    goal = bb["/nav/goal"]
    assert goal.allow_carriageway and goal.x == pytest.approx(6.0 - 1.2, abs=0.25)
    assert goal.walked and goal.walked[-1] == pytest.approx((6.0, 0.0))  # their trail

    def stand_at(x: float, seconds: float = 3.0) -> Status:
        nonlocal t
        for _ in range(int(seconds / 0.25)):
            t += 0.25
            bb.update({"/time": t, "/pose": Pose2D(x, 0.0, 0.0)})
            bb["/tracks"] = (Track(7, 6.0, 0.0, 0.0, 0.0, t),)
            follow.tick_once()
            if follow.status is not Status.RUNNING:
                break
        return follow.status

    assert stand_at(4.8) is Status.RUNNING  # close behind them, but on the carriageway
    hole = _carriageway(-1.0, 9.0)  # mid-street, in a hole of the layer round the robot
    hole.mask[44:56, 92:104] = False  # x 4.2-5.4, y -0.6-0.6: the disc lies in it
    bb["/carriageway"] = hole
    assert stand_at(4.8) is Status.RUNNING
    bb["/carriageway"] = _carriageway(-1.0, 4.0)  # up the far ramp: off the carriageway
    assert stand_at(4.8) is Status.SUCCESS
    assert bb["/hri/say"].question.value == "thanks"


def _lead_across(bb, follow, robot_lag: float = 1.8) -> float:
    """The leader walks 6 m across, the robot 1.8 m behind
    them, over the carriageway (x 0-4.2) and up to x 4.8; returns the time."""
    from py_trees.common import Status

    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track

    bb["/carriageway"] = _carriageway(0.0, 4.2)
    t = 0.0
    for k in range(48):
        t = 0.25 * k
        x = min(0.6 * t, 6.0)
        bb.update({"/time": t, "/pose": Pose2D(min(x - robot_lag, 4.8), 0.0, 0.0)})
        bb["/tracks"] = (Track(7, x, 0.0, 0.6 if x < 6.0 else 0.0, 0.0, t),)
        follow.tick_once()
        assert follow.status is Status.RUNNING, t
    return t


@pytest.mark.parametrize("seen", [True, False])
def test_a_leader_who_walks_on_once_the_robot_is_across_ends_the_lead(ace_blackboard, seen):
    """People who led someone across go their way (the simulator's leader walks off once
    thanked or after a few seconds with the robot near). The robot, across and off the
    carriageway, thanks them and goes on: before, a leader walking off along the sidewalk, or
    out of sight, was lost_person, and the recovery drove back over the street, unled
    (munich_mini mission, seed 7)."""
    from py_trees.common import Status

    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track

    bb, follow = _follower(ace_blackboard)
    t = _lead_across(bb, follow)
    for k in range(1, 24):  # they walk off along the far sidewalk (+y) at 1.3 m/s
        t += 0.25
        bb.update({"/time": t, "/pose": Pose2D(4.8, 0.0, 0.0)})
        y = 1.3 * 0.25 * k
        bb["/tracks"] = (Track(7, 6.0, y, 0.0, 1.3, t),) if seen else ()
        follow.tick_once()
        if follow.status is not Status.RUNNING:
            break
    assert follow.status is Status.SUCCESS
    assert bb["/hri/say"].question.value == "thanks"
    assert bb.get("/mission/error") is None


def test_a_crossing_pre_empted_on_the_far_side_goes_on_where_it_was(ace_blackboard):
    """The robot followed its leader across and up the far ramp; a back-off pre-empts the
    crossing for 10 s and the leader walks off meanwhile. Re-entered, the follower still
    knows the leader crossed and the robot with them: the lead is over (thanks), not
    lost_person with a recovery that drives back over the street unled (munich_mini mission
    seed 0). A new lead (MissionMemory.crossing) starts afresh."""
    from py_trees.common import Status

    from ace_bt.geometry import Pose2D

    bb, follow = _follower(ace_blackboard)
    mem = bb["/mission/state"]
    t = _lead_across(bb, follow)
    follow.stop(Status.INVALID)  # pre-empted
    for _ in range(16):  # re-entered, the leader gone from sight
        t += 0.25
        bb.update({"/time": t + 10.0, "/pose": Pose2D(4.8, 0.0, 0.0), "/tracks": ()})
        follow.tick_once()
        if follow.status is not Status.RUNNING:
            break
    assert follow.status is Status.SUCCESS and bb.get("/mission/error") is None
    assert bb["/hri/say"].question.value == "thanks"
    # the next lead: nothing of this one is kept
    mem.leader, mem.crossing = 8, mem.crossing + 1
    follow.stop(Status.INVALID)
    bb.update({"/time": t + 20.0, "/tracks": ()})
    follow.tick_once()
    assert follow._start is None and follow._trail == []


def _walk_on_across(bb, follow, steps: int, robot_x, gone_at: float) -> None:
    """Tick ``follow`` every 0.25 s while the leader walks from x = 1 along +x at 0.6 m/s,
    out of sight once past ``gone_at``; the robot stands at (``robot_x(k)``, 0) at step k.
    Stops once the behaviour is no longer RUNNING."""
    from py_trees.common import Status

    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track

    for k in range(steps):
        t = 0.25 * k
        bb.update({"/time": t, "/pose": Pose2D(robot_x(k), 0.0, 0.0)})
        x = 1.0 + 0.6 * t
        bb["/tracks"] = (Track(7, x, 0.0, 0.6, 0.0, t),) if x < gone_at else ()
        follow.tick_once()
        if follow.status is not Status.RUNNING:
            break


def test_a_robot_that_touched_the_carriageway_at_the_near_curb_is_not_across(ace_blackboard):
    """The robot's disc touches the perceived carriageway at the near curb, it backs off and
    waits there while its leader walks on across and out of sight: not "crossed" (it never
    came across), but lost_person."""
    from py_trees.common import Status

    bb, follow = _follower(ace_blackboard)
    bb["/carriageway"] = _carriageway(0.5, 9.0)
    # on the carriageway's edge a moment, then back
    _walk_on_across(bb, follow, 90, lambda k: 0.6 if k < 4 else -1.5, gone_at=11.0)
    assert follow.status is Status.FAILURE
    assert bb["/mission/error"] == "lost_person"


def test_a_leader_lost_before_the_robot_was_on_the_carriageway_is_still_lost(ace_blackboard):
    """... but a leader gone from sight while the robot still waits on the near side is lost
    (it never crossed)."""
    from py_trees.common import Status

    bb, follow = _follower(ace_blackboard)
    bb["/carriageway"] = _carriageway(0.5, 9.0)
    # they cross 6 m, then out of sight of a robot standing at the curb
    _walk_on_across(bb, follow, 60, lambda k: 0.0, gone_at=7.0)
    assert follow.status is Status.FAILURE
    assert bb["/mission/error"] == "lost_person"


def test_the_robot_waits_off_the_carriageway_while_its_leader_walks_on(ace_blackboard):
    """The robot stands at the curb (the carriageway it perceives begins 0.5 m ahead); its
    leader walks on across, more than enter_gap ahead of it: it does not drive onto the
    carriageway after them, but waits; once they stand waiting for it, it follows."""
    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track

    bb, follow = _follower(ace_blackboard)
    bb["/carriageway"] = _carriageway(0.5, 9.0)
    bb["/pose"] = Pose2D(0.0, 0.0, 0.0)
    t = 0.0
    for k in range(16):  # 1 m ahead, walking on to 3.4 m ahead (2.75 m edge to edge)
        t = 0.25 * k
        bb.update({"/time": t, "/tracks": (Track(7, 1.0 + 0.6 * t, 0.0, 0.6, 0.0, t),)})
        follow.tick_once()
    assert bb.get("/nav/goal") is None  # waits at the curb
    x = 1.0 + 0.6 * t
    for _ in range(12):  # they stand, waiting for the robot
        t += 0.25
        bb.update({"/time": t, "/tracks": (Track(7, x, 0.0, 0.0, 0.0, t),)})
        follow.tick_once()
    goal = bb["/nav/goal"]
    assert goal.allow_carriageway and goal.x > 0.5  # on the carriageway, behind them


def test_before_the_leader_has_set_off_the_robot_waits_beside_their_way(ace_blackboard):
    """The robot talked to its leader from beside their way across (east): while they have
    walked less than ``distance``, the point ``distance`` behind them lies behind the robot;
    it waits, facing them, instead of driving round them (turned away, it lost them from
    sight: munich_mini seed 2), then follows in their footsteps."""
    import math

    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track

    bb, follow = _follower(ace_blackboard, across=0.0)
    bb["/pose"] = Pose2D(0.3, -1.0, math.pi / 2)  # south of them, facing them
    for k in range(4):
        t = 0.25 * k
        bb.update({"/time": t, "/tracks": (Track(7, 0.6 * t, 0.0, 0.6, 0.0, t),)})
        follow.tick_once()
        assert bb.get("/nav/goal") is None
    for k in range(4, 20):
        t = 0.25 * k
        bb.update({"/time": t, "/tracks": (Track(7, 0.6 * t, 0.0, 0.6, 0.0, t),)})
        follow.tick_once()
    goal = bb["/nav/goal"]  # 1.6 m behind them along their walk
    assert goal.allow_carriageway and goal.heading is None
    assert goal.x == pytest.approx(0.6 * t - 1.6, abs=0.5) and goal.y == pytest.approx(0.0)


def test_someone_who_told_the_way_is_asked_to_lead_but_not_asked_again():
    """candidates(): a person who answered (MissionMemory.told) is a candidate again only
    where a street must be crossed (lead=True), and only until asked to lead."""
    from ace_bt.behaviours.mission import candidates
    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track
    from ace_bt.mission import IntersectionMatcher, RouteGraph
    from ace_bt.mission.memory import MissionMemory

    mem = MissionMemory(IntersectionMatcher(RouteGraph()))
    anna, bob = Track(1, 2.0, 0.0, 0.0, 0.0, 0.0), Track(2, 3.0, 0.0, 0.0, 0.0, 0.0)
    mem.asked |= {1, 2}
    mem.asked_at += [(2.0, 0.0), (3.0, 0.0)]
    mem.told.add(1)  # anna told the way; bob refused
    here = Pose2D(0.0, 0.0, 0.0)
    assert candidates([anna, bob], here, mem, 15.0) == []
    assert candidates([anna, bob], here, mem, 15.0, lead=True) == [anna]
    mem.lead_asked.add(1)
    assert candidates([anna, bob], here, mem, 15.0, lead=True) == []


def test_follow_sidewalk_waits_while_a_mission_error_awaits_its_recovery(ace_blackboard):
    """The leader lost on the carriageway (lost_person written this tick): the travel branch
    must not set off on the next edge before the recovery takes the robot back."""
    from py_trees.common import Status

    from ace_bt.behaviours.mission import FollowSidewalk
    from ace_bt.geometry import Pose2D
    from ace_bt.mission import IntersectionMatcher, RouteGraph
    from ace_bt.mission.memory import MissionEvents, MissionMemory
    from ace_bt.mission.route_graph import Answer

    bb = ace_blackboard.storage
    graph = RouteGraph()
    graph.add_answer(Answer(Pose2D(0.0, 0.0, 0.0), 0.0, (), 0.0, person=42))
    mem = MissionMemory(IntersectionMatcher(graph), MissionEvents())
    bb.update({"/route": graph, "/mission/state": mem, "/time": 5.0})
    bb.update({"/pose": Pose2D(0.0, 0.0, 0.0), "/mission/error": "lost_person"})
    follow = _wired(FollowSidewalk)
    follow.tick_once()
    assert follow.status is Status.FAILURE
    assert graph.following is None and bb.get("/nav/goal") is None
    assert bb["/mission/error"] == "lost_person"  # left for its recovery
    del bb["/mission/error"]  # recovered: now it sets off along the edge
    follow.tick_once()
    assert follow.status is Status.RUNNING and graph.following is not None


def _waiting_at_a_corner(bb):
    """A route graph whose current node J (metric, at (5, 0)) is reached, the next action
    "straight on east" beyond it: the robot at (3.5, 0) stands before J, so the street at J
    must be crossed first (direction across: east)."""
    import math

    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Turn
    from ace_bt.mission import IntersectionMatcher, RouteGraph
    from ace_bt.mission.memory import MissionEvents, MissionMemory
    from ace_bt.mission.perception import crossing_bearing
    from ace_bt.mission.route_graph import START, Answer

    graph = RouteGraph()
    graph.add_answer(Answer(Pose2D(0.0, 0.0, 0.0), 0.0, (Turn("straight"),), 0.0, person=1))
    first = graph.next_edge()
    graph.begin_edge(first.key, Pose2D(0.0, 0.0, 0.0), 1.0)
    graph.make_metric(first.head, (5.0, 0.0), 0.3, (0.0, math.pi / 2, math.pi), 3, 2.0)
    here = Pose2D(3.5, 0.0, 0.0)
    graph.record_odometry(here)
    graph.mark_traversed(3.0, here)
    assert graph.current != START and crossing_bearing(graph, here) == pytest.approx(0.0)
    mem = MissionMemory(IntersectionMatcher(graph), MissionEvents())
    bb.update({"/route": graph, "/mission/state": mem, "/pose": here, "/time": 10.0})
    return mem


def test_someone_across_the_other_street_of_the_junction_is_not_asked_to_lead(ace_blackboard):
    """At its corner (north of the street it is to walk along after crossing), the robot may
    ask only people on that corner: someone at the next corner south is behind the
    intersection too, but across that street (generated city 11, people waiting at the
    crossings: the robot set off on a 66 m way round to them, left the intersection and
    looked again, five times until the stuck detector ended the episode)."""
    from py_trees.common import Status

    from ace_bt.behaviours.mission import PersonVisible
    from ace_bt.geometry import Pose2D
    from ace_bt.messages import Track

    bb = ace_blackboard.storage
    mem = _waiting_at_a_corner(bb)
    bb["/pose"] = Pose2D(3.5, 2.5, 0.0)  # on the corner's sidewalk, north of the street
    visible = _wired(PersonVisible)
    south = Track(8, 3.0, -2.5, 0.0, 0.0, 10.0)
    bb["/tracks"] = (south,)
    visible.tick_once()
    assert visible.status is Status.FAILURE, "across the street the robot walks along after"
    mine = Track(9, 2.5, 3.2, 0.0, 0.0, 10.0)
    bb["/tracks"] = (south, mine)
    assert [tr.id for tr in visible.askable(bb["/pose"], mem, 6.0, 15.0)] == [9]


def test_explore_approach_and_person_visible_agree_on_who_may_be_asked(ace_blackboard):
    """Waiting at a corner for someone to lead it across, the robot sees only a person on
    the far side of the street. Explore must not report them found while
    approach_pedestrian, which does not approach someone across unled, says "nobody in
    sight": the two used to judge differently, and munich_mini missions (seeds 0 and 6)
    spun between them every tick, standing, until the stuck detector ended the episode. With
    someone on the robot's side as well, all three pick that person."""
    from py_trees.common import Status

    from ace_bt.behaviours.dialogue import ApproachPedestrian
    from ace_bt.behaviours.mission import Explore, PersonVisible
    from ace_bt.messages import Track

    bb = ace_blackboard.storage
    _waiting_at_a_corner(bb)
    across = Track(8, 8.0, 0.5, 0.0, 0.0, 10.0)
    bb["/tracks"] = (across,)
    explore, visible = _wired(Explore), _wired(PersonVisible)
    approach = _wired(ApproachPedestrian)
    explore.tick_once()
    visible.tick_once()
    approach.tick_once()
    assert explore.status is Status.RUNNING  # still looking: nobody to ask on this side
    assert visible.status is Status.FAILURE
    assert approach.status is Status.FAILURE
    assert bb["/mission/error"] == "no_person_found"
    del bb["/mission/error"]
    near = Track(9, 2.0, 1.0, 0.0, 0.0, 10.0)  # on the robot's side, behind it
    bb["/tracks"] = (across, near)
    for node in (explore, visible, approach):
        node.tick_once()
    assert explore.status is Status.SUCCESS and visible.status is Status.SUCCESS
    assert approach.status is Status.RUNNING and bb["/mission/engaged_track"] == 9


def test_a_person_standing_on_the_sidewalk_is_no_dead_end():
    """A 1.6 m sidewalk between a curb and a building, a person standing in it 3 m ahead
    (their legs and what the LMS400 marked on them: occupied cells 0.45 m round them). The
    fused grid alone says the way is closed; with the person tracked there the sidewalk
    behaviours look past them: free_ray runs on, and way_ahead is no dead end. (munich_mini
    missions, seeds 3 and 4: the leader stood where they had crossed, and the robot deleted
    the street it was to follow.) A fence across the sidewalk behind them still closes it."""
    import numpy as np

    from ace_bt.geometry import Pose2D
    from ace_bt.grid import OccupancyGrid
    from ace_bt.mission.perception import free_ray, way_ahead

    g = OccupancyGrid.empty(-10.0, -4.0, 20.0, 4.0, 0.1)
    g.prob[:] = 0.05
    g.observed[:] = True
    rows = g.world_to_cell(np.array([[0.0, -0.8], [0.0, 0.8]]))[:, 0]
    g.prob[rows[0] - 2 : rows[0], :] = 0.95  # the curb
    g.prob[rows[1] : rows[1] + 2, :] = 0.95  # the building
    g.observed[:, g.world_to_cell(np.array([[9.0, 0.0]]))[0, 1] :] = False  # unseen beyond
    xy = g.cell_to_world(np.argwhere(np.ones(g.shape, dtype=bool)))
    person = np.hypot(xy[:, 0] - 3.0, xy[:, 1]) <= 0.45
    g.prob.reshape(-1)[person] = 0.95
    pose, at = Pose2D(0.0, 0.0, 0.0), np.array([[3.0, 0.0]])
    assert free_ray(g, 0.0, 0.0, 0.0, 6.0, clearance=0.3) < 3.0
    assert not way_ahead(g, pose, 0.0, corridor=1.0, radius=0.3)
    assert free_ray(g, 0.0, 0.0, 0.0, 6.0, clearance=0.3, people=at) == pytest.approx(6.0)
    assert way_ahead(g, pose, 0.0, corridor=1.0, radius=0.3, people=at)
    far = np.array([[3.0, 3.0]])  # someone elsewhere changes nothing
    assert not way_ahead(g, pose, 0.0, corridor=1.0, radius=0.3, people=far)
    fence = g.copy()
    fence.prob.reshape(-1)[np.abs(xy[:, 0] - 5.0) <= 0.1] = 0.95
    assert not way_ahead(fence, pose, 0.0, corridor=1.0, radius=0.3, people=at)


def test_the_robot_can_drive_away_from_an_edge_just_behind_it():
    """Up the far ramp behind its leader, the robot stands 0.25 m past the end of the ramp's
    side edge (a line of occupied cells behind it, within the 0.45 m clearance of its
    centre). Driving on, away from it, is open; backing into it is not. The rays and the
    dead-end test used to count such cells wherever the ray led: every ray was 0 m and the
    street ahead was deleted as a dead end (munich_mini missions, seeds 3 and 4)."""
    import math

    import numpy as np

    from ace_bt.geometry import Pose2D
    from ace_bt.grid import OccupancyGrid
    from ace_bt.mission.perception import free_ray, way_ahead

    g = OccupancyGrid.empty(-10.0, -4.0, 20.0, 4.0, 0.1)
    g.prob[:] = 0.05
    g.observed[:] = True
    xy = g.cell_to_world(np.argwhere(np.ones(g.shape, dtype=bool)))
    edge = (xy[:, 0] >= -3.0) & (xy[:, 0] <= -0.25) & (np.abs(xy[:, 1]) <= 0.1)
    g.prob.reshape(-1)[edge] = 0.95
    assert free_ray(g, 0.0, 0.0, 0.0, 4.0) == pytest.approx(4.0)  # on, away from it
    assert free_ray(g, 0.0, 0.0, math.radians(30.0), 4.0) == pytest.approx(4.0)
    assert free_ray(g, 0.0, 0.0, math.pi, 4.0) == 0.0  # back into it
    assert way_ahead(g, Pose2D(0.0, 0.0, 0.0), 0.0)


def _at_the_end_of_a_sidewalk(bb):
    """The robot at (0, 0), heading east along the first edge (S -> N1, begun at (-10, 0));
    the perceived carriageway from x = 0.5 on (the street crossing its way); g^f free and
    observed everywhere (the LMS200 sees the carriageway beyond a curb as free)."""
    from ace_bt.geometry import Pose2D
    from ace_bt.grid import OccupancyGrid
    from ace_bt.messages import FusedGrid, Turn
    from ace_bt.mission import IntersectionMatcher, RouteGraph
    from ace_bt.mission.memory import MissionEvents, MissionMemory
    from ace_bt.mission.route_graph import Answer

    graph = RouteGraph()
    graph.add_answer(Answer(Pose2D(-10.0, 0.0, 0.0), 0.0, (Turn("straight"),), 0.0, person=1))
    first = graph.next_edge()
    graph.begin_edge(first.key, Pose2D(-10.0, 0.0, 0.0), 1.0)
    g = OccupancyGrid.empty(-20.0, -10.0, 20.0, 10.0, 0.1)
    g.prob[:] = 0.05
    g.observed[:] = True
    mem = MissionMemory(IntersectionMatcher(graph), MissionEvents())
    bb.update(
        {
            "/route": graph,
            "/mission/state": mem,
            "/pose": Pose2D(0.0, 0.0, 0.0),
            "/grid": FusedGrid(0.0, g, None),
            "/carriageway": _carriageway(0.5, 20.0),
            "/tracks": (),
        }
    )
    return graph, mem, first


def _tick_for(node, bb, t0: float, seconds: float) -> float:
    t = t0
    while t < t0 + seconds:
        bb["/time"] = t
        node.tick_once()
        t += 0.1
    return t


def test_a_missed_intersection_is_looked_for_again_once(ace_blackboard):
    """The sidewalk ends at a street and no intersection was detected there: the detector
    missed the pass (it misses a whole pass with SPEC's 10%). The robot drives back 10 m
    along the way it came and comes again, once per edge; only a second stall is stuck.
    Before, it backed off 1.4 m and drove up to the corner again and again until the
    episode ended."""
    from ace_bt.behaviours.mission import FollowSidewalk
    from ace_bt.geometry import Pose2D

    bb = ace_blackboard.storage
    graph, mem, first = _at_the_end_of_a_sidewalk(bb)
    follow = _wired(FollowSidewalk)
    t = _tick_for(follow, bb, 2.0, 5.0)  # longer than stall_s
    assert bb.get("/mission/error") is None
    assert mem.looked_again.get(first.key) == pytest.approx((-10.0, 0.0), abs=0.2)
    goal = bb["/nav/goal"]
    assert (goal.x, goal.y) == pytest.approx((-10.0, 0.0), abs=0.2)
    bb["/pose"] = Pose2D(-9.5, 0.0, 0.0)  # back there: on again
    t = _tick_for(follow, bb, t, 0.3)
    assert mem.looked_again[first.key] is None
    assert bb["/nav/goal"].x > -9.5
    bb["/pose"] = Pose2D(0.0, 0.0, 0.0)  # at the end again, still no detection
    _tick_for(follow, bb, t, 5.0)
    assert bb["/mission/error"] == "stuck"
    assert graph.following == first.key


def test_at_the_corner_of_a_wide_junction_the_head_is_reached(ace_blackboard):
    """The head was detected at the junction's centre, 11.3 m off diagonally (two 13 m
    streets): farther than arrive_radius. The sidewalk ends at the street just ahead, so the
    robot is at its corner: the edge is traversed, and it does not look again."""
    import math

    from ace_bt.behaviours.mission import FollowSidewalk

    bb = ace_blackboard.storage
    graph, mem, first = _at_the_end_of_a_sidewalk(bb)
    graph.make_metric(first.head, (8.0, -8.0), 0.3, (0.0, math.pi / 2, math.pi), 5, 2.0)
    follow = _wired(FollowSidewalk)
    _tick_for(follow, bb, 2.0, 0.3)
    assert graph.current == first.head and graph.following is None
    assert first.key not in mem.looked_again


def test_waiting_at_a_corner_with_nobody_in_sight_the_robot_patrols_its_sidewalk(
    ace_blackboard,
):
    """Nobody to ask at the corner where a street must be crossed: the robot looks, turns
    round, then drives patrol_m back the way it came (its trail, west along y = 0) and
    returns to the corner; never over the street. Before, it only
    looked and turned round, and the stuck detector ended the episode 30 s after it arrived
    (generated cities 13 and 17)."""
    from ace_bt.behaviours.mission import Explore
    from ace_bt.messages import NavState, NavStatus

    bb = ace_blackboard.storage
    mem = _waiting_at_a_corner(bb)
    for x in range(-12, 8):  # it drove east along y = 0 to the corner at (3.5, 0)
        mem.drove(x / 2.0, 0.0)
    bb["/tracks"] = ()
    explore = _wired(Explore)
    t = _tick_for(explore, bb, 10.0, 16.5)  # looking (look_s), then turning round (look_s)
    out = bb["/nav/goal"]
    assert (out.x, out.y) == pytest.approx((-4.5, 0.0), abs=0.05)  # 8 m back, west
    bb["/nav/status"] = NavStatus(t, NavState.REACHED, out)
    t = _tick_for(explore, bb, t, 0.2)
    back = bb["/nav/goal"]
    assert (back.x, back.y) == pytest.approx((3.5, 0.0), abs=0.05)  # to the corner again
    assert explore.status.value == "RUNNING" and bb.get("/mission/error") is None
    # away from the corner (it had walked up to someone who then left): the farther end first
    from ace_bt.geometry import Pose2D

    bb["/pose"] = Pose2D(-3.0, 0.0, 0.0)
    explore = _wired(Explore)
    _tick_for(explore, bb, t, 16.5)
    first = bb["/nav/goal"]
    assert (first.x, first.y) == pytest.approx((3.5, 0.0), abs=0.05)


def test_explore_does_not_set_off_for_a_frontier_across_the_street(ace_blackboard):
    """The best-rated frontier lies across the perceived carriageway (x from 2 m on): the
    robot explores the one on its own side instead (generated city 16: it set off over the
    street for the other and ran into the curb)."""
    from ace_bt.behaviours.mission import Explore
    from ace_bt.geometry import Pose2D
    from ace_bt.messages import ExplorationGoal
    from ace_bt.mission import IntersectionMatcher, RouteGraph
    from ace_bt.mission.memory import MissionEvents, MissionMemory

    bb = ace_blackboard.storage
    graph = RouteGraph()
    mem = MissionMemory(IntersectionMatcher(graph), MissionEvents())
    bb.update(
        {
            "/route": graph,
            "/mission/state": mem,
            "/pose": Pose2D(0.0, 0.0, 0.0),
            "/tracks": (),
            "/carriageway": _carriageway(2.0, 8.0),
            "/exploration/goals": (
                ExplorationGoal(12.0, 0.0, 0.0, 5.0),  # beyond the street
                ExplorationGoal(-6.0, 1.0, 0.0, 2.0),  # along this sidewalk
            ),
        }
    )
    explore = _wired(Explore)
    _tick_for(explore, bb, 0.0, 17.0)  # past looking around and looking behind
    goal = bb["/nav/goal"]
    assert (goal.x, goal.y) == pytest.approx((-6.0, 1.0))
