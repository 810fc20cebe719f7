"""safety_guard (SPEC "The mission tree"): the swept footprint over the stopping distance,
the engaged person excepted, at most 8 s of holding, and pre-emption of every branch.

The behaviour is ticked standalone on the blackboard (its ports set up with its default
keys, as the tree builder does); the pre-emption tests build a priority selector from YAML
and check py_trees' own semantics: the running branch is stopped (INVALID, ``terminate``
called) when the guard fires, and restarts when it clears; one slow test closes the loop on
tiny's course with the simulator and the default perception.
"""

from __future__ import annotations

import itertools
import math
import textwrap

import numpy as np
import py_trees
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from py_trees.common import Status
from py_trees.parsers.behaviour_tree_xml import parse_behaviour_tree_xml
from test_tree_support import BEHAVIOURS as SUPPORT

from ace_bt.behaviours.safety import (
    SafetyGuard,
    SafetyGuardParams,
    arc_distance,
    braking_sweep,
)
from ace_bt.errors import InputErrors
from ace_bt.geometry import IDENTITY, Pose2D
from ace_bt.grid import P_OCC, OccupancyGrid
from ace_bt.messages import FusedGrid, Track
from ace_bt.paths import data_dir
from ace_bt.plugins import Registry, make_plugin_manager
from ace_bt.tree import build_tree, load_tree, to_xml, xml_registry

BB = py_trees.blackboard.Blackboard
BEHAVIOURS = {**SUPPORT, SafetyGuard.NAME: SafetyGuard}
R, RP = 0.4, 0.25  # robot and person radius
CLEAR = R + RP  # centre to centre at contact
SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@pytest.fixture(autouse=True)
def _clean(ace_blackboard):
    yield ace_blackboard


def stopping(v: float) -> float:
    """SPEC: v²/(2a) + 0.1 m with a = 0.5 m/s²."""
    return v * v / (2 * 0.5) + 0.1


def guard(**params) -> SafetyGuard:
    node = SafetyGuard("Guard", SafetyGuardParams(**params))
    node.setup_ports(port_remappings=dict(SafetyGuard.DEFAULT_KEYS))
    return node


def scene(
    v: float = 0.0,
    omega: float = 0.0,
    pose: Pose2D = IDENTITY,
    tracks: tuple[Track, ...] = (),
    grid: FusedGrid | None = None,
    t: float = 0.0,
    engaged: int | None = None,
) -> None:
    """Write every key the guard reads."""
    BB.set("/pose", pose)
    BB.set("/velocity", (v, omega))
    BB.set("/tracks", tuple(tracks))
    BB.set("/grid", grid)
    BB.set("/time", t)
    BB.set("/mission/engaged_track", engaged)


def tick(node: SafetyGuard) -> Status:
    node.tick_once()
    return node.status


def person(x: float, y: float, vx: float = 0.0, vy: float = 0.0, pid: int = 1, seen=0.0):
    return Track(pid, x, y, vx, vy, seen)


def free_grid() -> OccupancyGrid:
    """Observed free 20 m × 20 m; cell centres on multiples of 0.1 m."""
    g = OccupancyGrid.empty(-10.05, -10.05, 9.95, 9.95, 0.1)
    g.prob[:] = 0.1
    g.observed[:] = True
    return g


def grid_with(*cells: tuple[float, float], p: float = 0.95) -> FusedGrid:
    g = free_grid()
    for x, y in cells:
        r, c = g.world_to_cell(np.array([[x, y]]))[0]
        g.prob[r, c] = p
    return FusedGrid(0.0, g, None)


def in_world(pose: Pose2D, fwd: float, left: float) -> tuple[float, float]:
    """A point given in the robot frame, in the map frame."""
    x, y = pose.transform_points(np.array([[fwd, left]]))[0]
    return float(x), float(y)


# ================================================================== registration ==


def test_registered_through_the_behaviours_hook():
    registry = Registry.collect(make_plugin_manager())
    assert registry.behaviours["safety_guard"] is SafetyGuard
    assert SafetyGuardParams() == SafetyGuardParams(
        decel=0.5, margin=0.1, hold_s=8.0, robot_radius=0.4
    )


# ======================================================================= people ==


@pytest.mark.parametrize(("v", "gap", "holds"), [
    (1.0, 1.05, True),   # edge gap inside 1.1 m
    (1.0, 1.15, False),  # ... beyond it
    (0.5, 0.30, True),   # 0.35 m at half speed
    (0.5, 0.40, False),
    (0.0, 0.05, True),   # standing: the 0.1 m margin
    (0.0, 0.15, False),
])  # fmt: skip
def test_a_person_ahead_holds_within_the_stopping_distance(v, gap, holds):
    g = guard()
    scene(v=v, tracks=(person(CLEAR + gap, 0.0),))
    assert tick(g) is (Status.RUNNING if holds else Status.FAILURE)
    assert BB.get("/stop") is holds
    assert (gap <= stopping(v)) is holds


def test_a_person_beside_the_swept_arc_does_not_hold():
    g = guard()
    scene(v=1.0, tracks=(person(1.0, CLEAR + 0.05),))
    assert tick(g) is Status.FAILURE
    scene(v=1.0, tracks=(person(1.0, CLEAR - 0.05),))
    assert tick(g) is Status.RUNNING


@pytest.mark.parametrize(("omega", "holds"), [(0.0, True), (1.0, False), (-1.0, False)])
def test_the_arc_decides_not_the_heading(omega, holds):
    # 1.5 m straight ahead: in the way of a straight sweep (1.1 m + contact), but 0.80 m off
    # a left or right turn of radius 1 m
    g = guard()
    scene(v=1.0, omega=omega, tracks=(person(1.5, 0.0),))
    assert (tick(g) is Status.RUNNING) is holds


@SETTINGS
@given(
    v=st.floats(-1.0, 1.0),
    fwd=st.floats(-3.0, 3.0),
    left=st.floats(-2.0, 2.0),
    x=st.floats(-50.0, 50.0),
    theta=st.floats(-math.pi, math.pi),
)
def test_footprint_of_a_straight_sweep_is_the_swept_disc_ahead(v, fwd, left, x, theta):
    """ω = 0: a standing person is in the way iff within contact of the segment the robot
    sweeps in its direction of motion, and not behind it (below the standstill speed the
    robot stands: the footprint lies along its heading)."""
    pose = Pose2D(x, -x / 3.0, theta)
    if abs(v) < SafetyGuardParams().standstill_speed:
        v = 0.0
    along = fwd if v >= 0.0 else -fwd  # in the direction of motion
    s = stopping(v)
    gap = math.hypot(along - min(max(along, 0.0), s), left)
    assume(abs(gap - CLEAR) > 1e-6 and abs(along) > 1e-6)
    expected = along > 0.0 and gap <= CLEAR
    BB.clear()
    g = guard()
    scene(v=v, pose=pose, tracks=(person(*in_world(pose, fwd, left)),))
    assert (tick(g) is Status.RUNNING) is expected


@SETTINGS
@given(
    v=st.floats(0.1, 1.0),  # slower, a hard turn swings the heading past 90° (see below)
    omega=st.floats(-1.0, 1.0),
    fwd=st.floats(-1.0, 2.5),
    left=st.floats(-2.5, 2.5),
    theta=st.floats(-math.pi, math.pi),
)
def test_footprint_of_a_curved_sweep_matches_a_dense_arc(v, omega, fwd, left, theta):
    """Any (v, ω): the guard agrees with the arc sampled every 0.3 mm (an independent
    oracle), minus the current rear half-disc. (With v ≥ 0.1 m/s and |ω| ≤ 1 rad/s the heading
    turns at most 1.1 rad over the sweep, so no point ahead ends up behind the axle.)"""
    pose = Pose2D(2.0, -1.0, theta)
    s = stopping(v)
    arc = np.linspace(0.0, s, 4000)
    if abs(omega) < 1e-9:
        ax, ay = arc, np.zeros_like(arc)
    else:
        k = omega / v
        ax, ay = np.sin(k * arc) / k, (1.0 - np.cos(k * arc)) / k
    gap = float(np.min(np.hypot(ax - fwd, ay - left)))
    assume(abs(gap - CLEAR) > 3e-3 and abs(fwd) > 1e-3)
    expected = gap <= CLEAR and not (fwd < 0.0 and math.hypot(fwd, left) <= CLEAR)
    BB.clear()
    g = guard()
    scene(v=v, omega=omega, pose=pose, tracks=(person(*in_world(pose, fwd, left)),))
    assert (tick(g) is Status.RUNNING) is expected


@settings(max_examples=200, deadline=None)
@given(
    kappa=st.floats(-20.0, 20.0),
    length=st.floats(0.0, 3.0),
    px=st.floats(-2.0, 2.0),
    py=st.floats(-2.0, 2.0),
)
def test_arc_distance_matches_sampling(kappa, length, px, py):
    """Even for arcs longer than a full turn."""
    s = np.linspace(0.0, length, 20001)
    if abs(kappa) < 1e-6:
        ax, ay = s, np.zeros_like(s)
    else:
        ax, ay = np.sin(kappa * s) / kappa, (1.0 - np.cos(kappa * s)) / kappa
    want = float(np.min(np.hypot(ax - px, ay - py)))
    got = float(arc_distance(np.array([px, py]), np.zeros(3), kappa, np.array(length)))
    assert got == pytest.approx(want, abs=length / 20000 * 1.01 + 1e-9)


def test_the_sweep_covers_the_stopping_distance():
    for v in (0.0, 0.3, -0.7, 1.0):
        sweep = braking_sweep(Pose2D(0, 0, 0), v, 0.4, 0.5, 0.1, 0.05)
        assert sweep.stopping_distance == pytest.approx(stopping(v))
        assert sweep.times[0] == 0.0 and sweep.times[-1] <= abs(v) / 0.5


@pytest.mark.parametrize(
    ("who", "holds"),
    [
        (person(3.0, 0.0, vx=-1.2), True),  # coming towards the robot
        (person(1.2, 0.0, vx=1.2), False),  # walking away ahead, as fast as the robot
        (person(1.0, -2.0, vy=1.4), True),  # about to cross in front
        (person(1.0, -2.0, vy=-1.4), False),  # walking off to the side
        (person(-0.5, 0.0, vx=1.5), False),  # catching up from behind, at its back now
        (person(-2.0, 0.0, vx=1.5), False),  # ... and later (it walks round the robot)
        (person(-0.5, 1.1, vx=2.0, vy=-0.8), True),  # overtaking, cutting in ahead
        (person(1.2, 0.0, seen=-5.0), False),  # a stale track: its position is a guess
    ],
    ids=[
        "oncoming",
        "leading-away",
        "crossing",
        "leaving",
        "at-its-back",
        "from-behind",
        "overtaking-across",
        "stale",
    ],
)
def test_walkers_are_predicted_at_constant_velocity(who, holds):
    g = guard()
    scene(v=1.0, tracks=(who,))
    assert (tick(g) is Status.RUNNING) is holds


def test_the_engaged_person_is_excepted_and_only_that_one():
    body = [(1.2 + dx, dy) for dx in (-0.1, 0.0, 0.1) for dy in (-0.1, 0.0, 0.1)]
    legs = grid_with(*body)  # the person's body in g^f too
    anna, bert = person(1.2, 0.0, pid=7), person(1.3, 0.3, pid=8)
    g = guard()
    scene(v=1.0, tracks=(anna,), grid=legs, engaged=7)
    assert tick(g) is Status.FAILURE and BB.get("/stop") is False
    scene(v=1.0, tracks=(anna,), grid=legs, engaged=8)
    assert tick(g) is Status.RUNNING
    scene(v=1.0, tracks=(anna, bert), grid=legs, engaged=7)
    assert tick(g) is Status.RUNNING, "someone else next to the engaged person still counts"
    scene(v=1.0, tracks=(anna,), grid=grid_with(*body, (0.7, -0.2)), engaged=7)
    assert tick(g) is Status.RUNNING, "an obstacle in front of the engaged person counts"


# ======================================================================== cells ==


@pytest.mark.parametrize(
    ("v", "cell", "holds"),
    [
        (0.8, (0.7, 0.0), True),  # ahead: 0.3 m edge gap inside 0.74 m
        (0.8, (1.2, 0.0), False),  # ahead beyond it
        (0.8, (0.7, 0.5), False),  # beside
        (0.8, (-0.3, 0.0), False),  # behind, under the robot's rear half
        (0.8, (-1.0, 0.0), False),  # behind
        (-0.8, (-0.7, 0.0), True),  # reversing: behind is the way
        (-0.8, (0.7, 0.0), False),
        (0.0, (0.45, 0.0), True),  # standing: the margin ahead
        (0.0, (0.6, 0.0), False),
    ],
)
def test_an_occupied_cell_in_the_way_holds(v, cell, holds):
    g = guard()
    scene(v=v, grid=grid_with(cell))
    assert (tick(g) is Status.RUNNING) is holds


def test_cells_below_p_occ_do_not_hold_and_the_map_frame_counts():
    scene(v=0.8, grid=grid_with((0.7, 0.0), p=P_OCC - 0.05))
    assert tick(guard()) is Status.FAILURE
    pose = Pose2D(3.0, 2.0, math.pi / 2)  # facing +y: (3, 2.7) is ahead
    scene(v=0.8, pose=pose, grid=grid_with((3.0, 2.7)))
    assert tick(guard()) is Status.RUNNING
    scene(v=0.8, pose=pose, grid=grid_with((3.7, 2.0)))
    assert tick(guard()) is Status.FAILURE


# ================================================================ holding, release ==


def hold_until(g: SafetyGuard, t0: float, t1: float, blocked: bool = False) -> list[Status]:
    """Tick every 0.05 s over [t0, t1), someone standing just ahead (seen each tick) or not."""
    out = []
    for t in np.arange(t0, t1 - 1e-9, 0.05):
        tracks = (person(CLEAR + 0.05, 0.0, seen=float(t)),) if blocked else ()
        scene(t=float(t), tracks=tracks)
        out.append(tick(g))
    return out


def test_releases_after_8_s_with_stuck_then_rearms_when_clear():
    g = guard()
    assert set(hold_until(g, 0.0, 8.0, blocked=True)) == {Status.RUNNING}
    assert BB.get("/stop") is True and not BB.exists("/mission/error")
    assert hold_until(g, 8.0, 8.05, blocked=True) == [Status.FAILURE]
    assert BB.get("/mission/error") == "stuck" and BB.get("/stop") is False
    # still blocked: the guard lets the rest of the tree (a recovery) run
    assert set(hold_until(g, 8.05, 12.0, blocked=True)) == {Status.FAILURE}
    assert BB.get("/stop") is False
    # a way clear for rearm_s (0.5 s) re-arms it: the same person back holds again
    assert set(hold_until(g, 12.0, 12.45)) == {Status.FAILURE}
    assert hold_until(g, 12.45, 12.5, blocked=True) == [Status.FAILURE], "not clear long enough"
    assert set(hold_until(g, 12.5, 13.05)) == {Status.FAILURE}
    assert hold_until(g, 13.05, 13.1, blocked=True) == [Status.RUNNING]
    assert BB.get("/stop") is True


def test_a_short_gap_does_not_restart_the_8_s_but_a_clear_way_does():
    g = guard()
    hold_until(g, 0.0, 5.0, blocked=True)
    assert set(hold_until(g, 5.0, 5.2)) == {Status.FAILURE}  # crept forward: clear briefly
    statuses = hold_until(g, 5.2, 8.05, blocked=True)
    assert set(statuses[:-1]) == {Status.RUNNING} and statuses[-1] is Status.FAILURE
    assert BB.get("/mission/error") == "stuck"
    g = guard()
    BB.set("/mission/error", None)
    hold_until(g, 0.0, 5.0, blocked=True)
    hold_until(g, 5.0, 6.0)  # clear for a second: that encounter is over
    assert set(hold_until(g, 6.0, 14.0, blocked=True)) == {Status.RUNNING}
    assert BB.get("/mission/error") is None
    assert hold_until(g, 14.0, 14.05, blocked=True) == [Status.FAILURE]


def test_a_hold_once_begun_lasts_until_the_robot_stands():
    g = guard()
    ahead = (person(CLEAR + 1.0, 0.0),)
    scene(v=1.0, tracks=ahead)
    assert tick(g) is Status.RUNNING
    scene(v=0.6, t=0.05, tracks=ahead)  # braked harder than 0.5 m/s²: 0.46 m < 1.0 m
    assert tick(g) is Status.RUNNING and BB.get("/stop") is True
    scene(v=0.04, t=0.5, tracks=ahead)  # standing (below standstill_speed)
    assert tick(g) is Status.FAILURE and BB.get("/stop") is False
    scene(v=0.6, t=0.55, tracks=ahead)  # moving again, the way clear at this speed
    assert tick(g) is Status.FAILURE
    g = guard()  # odometry that never reports the stop: still at most 8 s
    scene(v=1.0, tracks=ahead)
    assert tick(g) is Status.RUNNING
    scene(v=0.6, t=7.95, tracks=ahead)
    assert tick(g) is Status.RUNNING
    scene(v=0.6, t=8.0, tracks=ahead)
    assert tick(g) is Status.FAILURE and BB.get("/mission/error") == "stuck"


def test_interrupting_the_guard_lets_the_robot_go():
    g = guard()
    scene(tracks=(person(CLEAR + 0.05, 0.0),))
    assert tick(g) is Status.RUNNING and BB.get("/stop") is True
    g.stop(Status.INVALID)
    assert BB.get("/stop") is False


def test_setting_the_tree_up_again_forgets_the_encounter():
    g = guard()
    hold_until(g, 0.0, 8.05, blocked=True)
    assert g.status is Status.FAILURE  # released
    g.setup()
    assert hold_until(g, 8.05, 8.1, blocked=True) == [Status.RUNNING]


def test_no_pose_yet_lets_the_tree_run():
    g = guard()
    BB.set("/time", 0.0)
    assert tick(g) is Status.FAILURE


@pytest.mark.parametrize(
    "params",
    [
        "{decel: 0.0}",
        "{hold_s: -1}",
        "{p_occ: 1.5}",
        "{error_code: stuk}",
        "{radius: 1}",
        "{standstill_speed: -0.1}",
    ],
)
def test_bad_parameters_are_input_errors(tmp_path, params):
    path = tmp_path / "t.yaml"
    path.write_text(f"tree: t\nroot: {{type: safety_guard, params: {params}}}\n")
    with pytest.raises(InputErrors) as err:
        load_tree(path, BEHAVIOURS)
    assert "t.yaml:2" in str(err.value)


# ================================================================== pre-emption ==

TREE = """
tree: guarded
root:
  type: selector
  name: Mission
  memory: false
  children:
    - {type: safety_guard, name: Safety}
    - type: sequence
      name: Approach
      memory: true
      children:
        - {type: check_blackboard, params: {key: /branch, value: approach}}
        - {type: script, name: ApproachWork, params: {statuses: [running]}}
    - type: sequence
      name: Cross
      memory: true
      children:
        - {type: check_blackboard, params: {key: /branch, value: cross}}
        - {type: script, name: CrossWork, params: {statuses: [running]}}
    - {type: script, name: Explore, params: {statuses: [running]}}
"""


@pytest.mark.parametrize(
    ("branch", "work", "parent"),
    [("approach", "ApproachWork", "Approach"), ("cross", "CrossWork", "Cross"),
     ("explore", "Explore", None)],
)  # fmt: skip
def test_the_guard_preempts_each_branch(tmp_path, branch, work, parent):
    path = tmp_path / "guarded.yaml"
    path.write_text(textwrap.dedent(TREE))
    tree = build_tree(load_tree(path, BEHAVIOURS, provided=["/branch"]))
    tree.setup()
    nodes = {n.name: n for n in tree.root.iterate()}
    BB.set("/branch", branch)
    scene(v=0.8, t=0.0)
    tree.tick()
    assert tree.root.status is Status.RUNNING and nodes[work].status is Status.RUNNING
    assert nodes["Safety"].status is Status.FAILURE and BB.get("/stop") is False

    scene(v=0.8, t=0.05, tracks=(person(1.2, 0.1),))  # someone steps into the way
    tree.tick()
    assert nodes["Safety"].status is Status.RUNNING and BB.get("/stop") is True
    assert nodes[work].status is Status.INVALID and nodes[work].terminated == [Status.INVALID]
    if parent is not None:
        assert nodes[parent].status is Status.INVALID
    others = {"ApproachWork", "CrossWork", "Explore"} - {work}
    assert all(nodes[n].ticks == 0 for n in others)

    scene(v=0.0, t=0.10)  # gone: the branch starts again
    tree.tick()
    assert nodes[work].status is Status.RUNNING and nodes[work].initialised == 2
    assert BB.get("/stop") is False


def test_the_guard_survives_the_xml_round_trip(tmp_path):
    path = tmp_path / "guarded.yaml"
    path.write_text(
        textwrap.dedent(TREE).replace("name: Safety}", "name: Safety, params: {hold_s: 5.0}}")
    )
    spec = load_tree(path, BEHAVIOURS, provided=["/branch"])
    xml = tmp_path / "guarded.xml"
    xml.write_text(to_xml(spec))
    root = parse_behaviour_tree_xml(str(xml), node_registry=xml_registry(BEHAVIOURS))
    parsed = next(n for n in root.iterate() if isinstance(n, SafetyGuard))
    assert parsed.params == SafetyGuardParams(hold_s=5.0)
    assert parsed._get_blackboard_key("engaged_track") == "/mission/engaged_track"
    assert parsed._get_blackboard_key("error") == "/mission/error"


# ================================================================= closed loop ==

GUARDED_COURSE = """
tree: guarded_course
root:
  type: parallel
  name: Course
  policy: success_on_one
  children:
    - type: failure_is_running
      name: Guarding
      child: {type: safety_guard, name: Safety}
    - {type: follow_course, name: FollowCourse}
"""


@pytest.mark.slow
def test_closed_loop_the_guard_keeps_a_blind_follower_off_an_oncoming_walker(
    tmp_path, ace_world, ace_episode
):
    """tiny's course with pure_pursuit (which ignores people) and someone walking straight
    at the robot along the sidewalk: the guard holds the robot (``/stop``), for less than
    8 s, and the walker passes without contact. (Run to its end, the course succeeds with 0
    collisions; without the guard the robot touches the walker: min_person_distance_m 0.0.)"""
    dora = {
        "id": "dora",
        "at": [12.0, 14.0],
        "walk": {"path": [[12.0, 14.0], [2.0, 14.0]], "speed": 1.0, "loop": False},
        "knows": False,
    }
    world = ace_world(data_dir("worlds") / "tiny.yaml", pedestrians=[dora])
    tree = tmp_path / "guarded_course.yaml"
    tree.write_text(textwrap.dedent(GUARDED_COURSE))
    res = ace_episode(
        world,
        tree=tree,
        course=True,
        stages={"local": "pure_pursuit"},
        time_limit_s=60.0,
        until=lambda episode: episode.t >= 12.0,  # dora has passed by then
    )
    s = res.summary
    assert s["collisions"] == 0 and s["min_person_distance_m"] > 0.2
    changes = [(e["t"], e["status"]) for e in res.events.of("behaviour", name="Safety")]
    holds = [(t0, t1) for (t0, st), (t1, _) in itertools.pairwise(changes) if st == "RUNNING"]
    assert holds, f"the guard never held: {changes}"
    assert all(t1 - t0 < 8.0 for t0, t1 in holds)


# ================================================= pre-emption in the mission tree ==


def _mission_tree():
    registry = Registry.collect(make_plugin_manager())
    tree = build_tree(load_tree(data_dir("trees") / "ace_mission.yaml", registry.behaviours))
    tree.setup()
    return tree, {n.name: n for n in tree.root.iterate()}


def _route_to_the_goal(tree) -> None:
    from ace_bt.mission.route_graph import Answer

    BB.get("/route").add_answer(Answer(IDENTITY, 0.0, (), 0.0, person=42))


def _place_ahead(tree) -> None:
    from ace_bt.mission.memory import PlaceEstimate

    place = PlaceEstimate()
    place.add((20.0, 0.0), 0.0)
    BB.get("/mission/state").place = place


def _stuck(tree) -> None:
    BB.set("/mission/error", "stuck")


LEADER = person(2.5, 0.0, vx=0.6, pid=7)
ASKED = person(6.0, 0.0, pid=5)


def _leading(tree) -> None:
    mem = BB.get("/mission/state")
    mem.leader, mem.cross_from, mem.cross_bearing = 7, (0.0, 0.0), 0.0
    BB.set("/mission/leader", 7)
    BB.set("/mission/engaged_track", 7)


@pytest.mark.parametrize(
    ("prepare", "people", "leaf"),
    [
        pytest.param(_stuck, (), "recoveries/BackOff", id="recovery"),
        pytest.param(_leading, (LEADER,), "FollowLeader", id="crossing"),
        pytest.param(_place_ahead, (), "GoToPlace", id="to-the-place"),
        pytest.param(_route_to_the_goal, (), "travel/FollowSidewalk", id="travel"),
        pytest.param(None, (ASKED,), "ask/Approach", id="ask"),
        # nobody in sight: explore, then (the error written) the recovery's own explore
        pytest.param(None, (), "Explore", id="explore"),
    ],
)
def test_the_guard_preempts_each_branch_of_the_mission_tree(prepare, people, leaf):
    """trees/ace_mission.yaml itself: each branch of its priorities running in turn, a
    passer-by (not the person engaged with) stepping into the robot's way makes the guard
    hold the robot and stop that branch (INVALID, terminated); once the way is clear the
    branch runs again."""
    tree, nodes = _mission_tree()
    engaged = 7 if prepare is _leading else None
    grid = FusedGrid(0.0, free_grid(), None)

    def step(t: float, v: float, tracks: tuple[Track, ...]) -> None:
        scene(v=v, t=t, tracks=tracks, grid=grid, engaged=BB.get("/mission/engaged_track"))
        tree.tick()

    scene(t=0.0, grid=grid, engaged=engaged)
    tree.tick()  # update_route creates the route graph and the memory
    BB.unset("/mission/error")  # nobody was in sight on that tick
    if prepare is not None:
        prepare(tree)
    people = tuple(person(p.x, p.y, p.vx, p.vy, p.id, 0.1) for p in people)
    step(0.1, 0.0, people)
    guard, work = nodes["SafetyGuard"], nodes[leaf]
    assert guard.status is Status.FAILURE and work.status is Status.RUNNING, leaf

    passer_by = person(1.2, 0.1, pid=99, seen=0.2)
    step(0.2, 0.8, (*people, passer_by))
    assert guard.status is Status.RUNNING and BB.get("/stop") is True
    assert work.status is Status.INVALID
    assert nodes["Work"].status is Status.INVALID
    if engaged is not None:  # the one engaged with is never the reason to hold
        assert "person 99" in guard.feedback_message

    step(0.3, 0.0, tuple(person(p.x, p.y, p.vx, p.vy, p.id, 0.3) for p in people))
    assert guard.status is Status.FAILURE and BB.get("/stop") is False
    again = "recoveries/SearchPeople" if leaf == "Explore" else leaf
    assert nodes[again].status is Status.RUNNING


def test_the_engaged_person_and_where_they_just_stood_do_not_hold_the_robot():
    """The leader sets off from beside the robot: the laser-built grid still shows them
    where they stood, in the robot's way; those cells are theirs, not an obstacle."""
    g = guard()
    ghost = grid_with((1.0, 0.0), (1.0, 0.1))
    scene(v=0.0, t=0.0, tracks=(person(1.0, 0.05, pid=7),), grid=ghost, engaged=7)
    assert tick(g) is Status.FAILURE
    # 3 s later the leader is 2 m on, the cells are still there: still theirs
    walked_on = (person(3.0, 0.05, 0.6, 0.0, pid=7, seen=3.0),)
    scene(v=0.9, t=3.0, tracks=walked_on, grid=ghost, engaged=7)
    assert tick(g) is Status.FAILURE
    # the same cells with nobody engaged are an obstacle (0.6 m ahead, inside 0.91 m)
    h = guard()
    scene(v=0.9, t=3.0, tracks=walked_on, grid=ghost)
    assert tick(h) is Status.RUNNING and "occupied cell" in h.feedback_message


# ====================================================== the recovery of stuck ==


def test_back_off_drives_away_from_what_blocked_and_clears_stuck():
    """The robot held facing a wall 0.41 m ahead (its centre to the cells): back_off
    drives 1 m the other way, then clears /mission/error for the branch to plan again."""
    from ace_bt.behaviours.mission import BackOff
    from ace_bt.messages import NavState, NavStatus

    node = BackOff("BackOff", BackOff.Params())
    node.setup_ports(port_remappings=dict(BackOff.DEFAULT_KEYS), subtree_namespace="/")
    wall = grid_with(*[(0.4, y / 10.0) for y in range(-20, 21)])
    scene(t=0.0, grid=wall)
    BB.set("/mission/error", "stuck")
    node.tick_once()
    goal = BB.get("/nav/goal")
    assert node.status is Status.RUNNING
    assert goal.x == pytest.approx(-1.0, abs=0.05) and abs(goal.y) < 0.3  # straight back
    assert not goal.allow_carriageway and BB.get("/mission/error") == "stuck"
    BB.set("/nav/status", NavStatus(2.0, NavState.REACHED, goal))
    scene(t=2.0, pose=Pose2D(goal.x, goal.y, math.pi), grid=wall)
    node.tick_once()
    assert "/mission/error" not in BB.storage and "/nav/goal" not in BB.storage


def test_back_off_turns_on_the_spot_when_boxed_in():
    from ace_bt.behaviours.mission import BackOff

    node = BackOff("BackOff", BackOff.Params())
    node.setup_ports(port_remappings=dict(BackOff.DEFAULT_KEYS), subtree_namespace="/")
    ring = [(0.45 * math.cos(a), 0.45 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 60)]
    scene(t=0.0, grid=grid_with(*ring))
    BB.set("/mission/error", "stuck")
    node.tick_once()
    goal = BB.get("/nav/goal")
    assert (goal.x, goal.y) == (0.0, 0.0) and abs(goal.heading) == pytest.approx(math.pi)
