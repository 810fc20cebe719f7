"""The carriageway from the robot's own perception (ace_bt.runner.carriageway) and the navigator
keeping out of it unless the goal allows it (SPEC "The mission tree")."""

from __future__ import annotations

import itertools
import math

import numpy as np
import py_trees
import pytest
from ace_bt_plugins.planner.grid_astar import GridAstar, GridAstarParams
from ace_bt_plugins.traversability.ace_neighbours import AceNeighbours, AceNeighboursParams
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from py_trees.blackboard import Blackboard

from ace_bt.errors import ErrorCode
from ace_bt.geometry import Pose2D
from ace_bt.grid import OccupancyGrid
from ace_bt.messages import (
    CarriagewayMap,
    FusedGrid,
    NavGoal,
    NavState,
    Path,
    TraversabilityEstimate,
    VelocityCommand,
)
from ace_bt.paths import default_file
from ace_bt.plugins import Registry, Selection, make_plugin_manager
from ace_bt.robot import RobotSpec
from ace_bt.runner.carriageway import CarriagewayLayer, CarriagewayParams
from ace_bt.runner.episode import Episode, EpisodeConfig
from ace_bt.runner.navigation import Navigator
from ace_bt.sim import Simulator, load_world
from ace_bt.stages import DEFAULT_PLUGINS, StageContext
from ace_bt.testing.synthetic_scans import (
    Area,
    Scanner,
    Scene,
    crossing_scene,
    drive,
    sidewalk_scene,
)
from ace_bt.yamlio import load_yaml

# ------------------------------------------------------------------------------ the layer --


def traversability() -> AceNeighbours:
    return AceNeighbours(
        AceNeighboursParams(), StageContext(rng=np.random.default_rng(1), robot=RobotSpec())
    )


SCANNER = Scanner(n_beams=150)  # fewer beams than the LMS400's: the test's cost is ray casting


def perceive(scene: Scene, start: Pose2D, distance: float, seed: int = 0):
    """Drive straight through ``scene`` feeding the default traversability stage's output to a
    layer (true poses stand in for SLAM's); returns the layer and its last map."""
    stage, layer = traversability(), CarriagewayLayer()
    cw = None
    rng = np.random.default_rng(seed)
    for pose, cloud, _ in drive(scene, start, distance, SCANNER, rng):
        cw = layer.update(stage.update(cloud, pose), pose)
    return layer, cw


def shares(layer: CarriagewayLayer, cw: CarriagewayMap, scene: Scene) -> dict[str, tuple]:
    """Per area kind: (carriageway cells, observed cells) over the cells seen 3+ times."""
    rows, cols = np.nonzero(layer.n >= 3)
    assert layer.geom is not None
    xy = layer.geom.cell_to_world(np.stack([rows, cols], axis=1))
    kinds = np.array([a.kind for a in scene.areas])[scene.kind(xy[:, 0], xy[:, 1])]
    on = cw.mask[rows, cols]
    return {k: (int(on[kinds == k].sum()), int((kinds == k).sum())) for k in set(kinds)}


def test_the_street_beside_a_sidewalk_becomes_carriageway_the_ramp_does_not():
    scene = sidewalk_scene()  # sidewalk +0.12 for y > -1, street below, a ramp at x 6..8
    layer, cw = perceive(scene, Pose2D(0.0, 0.0, 0.0), 10.0)
    got = shares(layer, cw, scene)
    street_on, street_seen = got["street"]
    assert street_seen > 700 and street_on >= 0.9 * street_seen
    assert got["sidewalk"][0] == 0 and got["ramp"][0] == 0
    assert got["ramp"][1] > 100  # the ramp was seen, down to its foot
    assert abs(cw.drive_level) < 0.01 and cw.sidewalk_level == pytest.approx(0.0, abs=0.01)


def test_nothing_is_carriageway_before_the_robot_has_looked_at_it():
    scene = sidewalk_scene()
    layer, cw = perceive(scene, Pose2D(0.0, 0.0, 0.0), 3.0)
    assert layer.geom is not None
    xy = layer.geom.cell_to_world(np.argwhere(cw.mask))
    assert len(xy) > 100 and xy[:, 0].min() < 3.5  # seen from the start on ...
    assert xy[:, 0].max() < 3.0 + 3.5  # ... and nothing beyond what the scanner reached


def test_a_robot_starting_on_the_street_learns_it_is_carriageway_once_up_the_ramp():
    scene = crossing_scene()  # street, a ramp up at x 4..5.5, sidewalk beyond
    layer, cw = perceive(scene, Pose2D(-2.0, 0.0, 0.0), 9.0)
    assert cw.drive_level == pytest.approx(0.12, abs=0.01)
    assert cw.sidewalk_level == pytest.approx(0.12, abs=0.01)
    got = shares(layer, cw, scene)
    assert got["street"][0] >= 0.9 * got["street"][1] and got["street"][1] > 500
    assert got["sidewalk"][0] == 0 and got["ramp"][0] == 0


@pytest.mark.parametrize(
    ("curb", "ramp_length", "seed"), [(0.08, 1.2, 1), (0.15, 1.5, 2), (0.2, 1.2, 3)]
)
def test_curbs_of_other_heights_and_ramps_of_other_lengths(curb, ramp_length, seed):
    scene = Scene(
        areas=(
            Area("street", (-50, -50, 50, 50), 0.0),
            Area("sidewalk", (-50, -1.0, 50, 3.0), curb),
            Area("ramp", (4.0, -1.0, 6.4, -1.0 + ramp_length), 0.0, curb, axis="y"),
        )
    )
    layer, cw = perceive(scene, Pose2D(0.0, 0.5, 0.0), 6.0, seed)
    got = shares(layer, cw, scene)
    assert got["street"][0] >= 0.8 * got["street"][1] > 160
    assert got["sidewalk"][0] == 0 and got["ramp"][0] == 0


def test_a_short_drive_in_tiny_world_sees_the_street_and_the_crosswalk_but_not_the_ramp():
    doc = load_yaml(default_file("worlds", "tiny.yaml"))
    doc["robot"]["start"] = [3.0, 14.5, 0.0]  # east along the block's north edge
    sim = Simulator(load_world(doc), 1)
    stage, layer = traversability(), CarriagewayLayer()
    cw = None
    for _ in range(220):  # 8.8 m at 0.8 m/s, past the ramp at x 12.3..14.7
        frame = sim.step(VelocityCommand(0.8, 0.0))
        if frame.cloud is not None:
            pose = sim.true_pose_map()
            cw = layer.update(stage.update(frame.cloud, pose), pose)
    assert cw is not None and layer.geom is not None
    rows, cols = np.nonzero(layer.n >= 3)
    xy = layer.geom.cell_to_world(np.stack([rows, cols], axis=1)) + np.array([3.0, 14.5])
    _, tops = sim.ground.compose(xy)
    kinds = np.array([a.kind for a in sim.ground.areas] + ["none"])[tops]
    on = cw.mask[rows, cols]
    # the crosswalk seen lies within a metre of the ramp's foot, whose nearest 0.4 m the
    # slope test leaves out
    for kind, share in (("street", 0.75), ("crosswalk", 0.5)):
        assert on[kinds == kind].sum() >= share * (kinds == kind).sum() > 50, kind
    assert not on[kinds == "sidewalk"].any() and not on[kinds == "ramp"].any()
    assert (kinds == "ramp").sum() > 100


def test_a_pose_jump_over_the_street_does_not_drag_the_drive_level_down_a_curb():
    scene = sidewalk_scene()
    layer, cw = perceive(scene, Pose2D(0.0, 0.0, 0.0), 5.0)
    assert abs(cw.drive_level) < 0.01
    nothing = TraversabilityEstimate(
        10.0, np.zeros((0, 3)), np.zeros(0, dtype=bool), OccupancyGrid.empty(0, 0, 1, 1)
    )
    for _ in range(3):  # three updates with the pose (wrongly) over the street beside
        cw = layer.update(nothing, Pose2D(3.0, -1.6, 0.0))
    assert -0.035 < cw.drive_level < -0.005  # it moves, but by a ramp's pace only
    for _ in range(5):
        cw = layer.update(nothing, Pose2D(5.0, 0.0, 0.0))
    assert abs(cw.drive_level) < 0.01 and cw.sidewalk_level == pytest.approx(0.0, abs=0.01)


def test_params_are_checked():
    with pytest.raises(ValueError, match="step_min"):
        CarriagewayParams(step_min=0.3, step_max=0.2)
    with pytest.raises(ValueError, match="slope_dz"):
        CarriagewayParams(slope_dz=0.1)


# -------------------------------------------------------------------------- the navigator --

CURB_S, CURB_N = 0.0, 6.0  # the street between two sidewalks: y in [0, 6)


def street_scene(ramp_x: float) -> tuple[FusedGrid, CarriagewayMap]:
    """g^f of two sidewalks either side of a street whose curbs (occupied) open only at a pair
    of 2.4 m ramps facing each other at ``ramp_x``; the street itself is free in g^f (as the
    traversability rule sees ground reached over a ramp), and carriageway in the layer."""
    g = OccupancyGrid.empty(-12, -6, 32, 12, 0.1)
    g.prob[:] = 0.1
    g.observed[:] = True
    y = g.cell_to_world(np.stack(np.indices(g.shape), axis=-1).reshape(-1, 2))[:, 1]
    x = g.cell_to_world(np.stack(np.indices(g.shape), axis=-1).reshape(-1, 2))[:, 0]
    curb = (np.abs(y - CURB_S) < 0.1) | (np.abs(y - CURB_N) < 0.1)
    ramp = (x > ramp_x) & (x < ramp_x + 2.4)
    walls = (x < -11.8) | (x > 31.8)  # closed at both ends, ways round beyond them long
    g.prob.reshape(-1)[(curb & ~ramp) | walls] = 1.0
    mask = ((y > CURB_S + 0.1) & (y < CURB_N - 0.1)).reshape(g.shape)
    return FusedGrid(0.0, g, None), CarriagewayMap(0.0, g.origin, g.resolution, mask)


class AStar:
    def __init__(self) -> None:
        self.planner = GridAstar(GridAstarParams(), StageContext(rng=np.random.default_rng(0)))
        self.seen: list[FusedGrid] = []

    def plan(self, fused, roadmap, start, goal):
        self.seen.append(fused)
        return self.planner.plan(fused, roadmap, start, goal)

    def local(self, pose, velocity, path, scan, tracks, t):
        return 0.5, 0.0


def step(nav, goal, fused, cw, at=(2.0, -3.0), t=0.0):
    return nav.step(t, Pose2D(*at, 0.0), (0, 0), goal, fused, None, None, (), carriageway=cw)


def test_a_goal_on_the_carriageway_is_refused_unless_allowed():
    fused, cw = street_scene(10.0)
    nav = Navigator(AStar())
    res = step(nav, NavGoal(5.0, 3.0), fused, cw)
    assert res.status.state is NavState.FAILED
    assert res.status.error == ErrorCode.GOAL_OCCUPIED.value
    assert "carriageway" in res.events[-1]["message"]
    res = step(Navigator(AStar()), NavGoal(5.0, 3.0, allow_carriageway=True), fused, cw)
    assert res.status.state is NavState.ACTIVE and res.path is not None


def test_the_robot_on_the_carriageway_needs_an_allowing_goal_to_leave_it():
    fused, cw = street_scene(10.0)
    res = step(Navigator(AStar()), NavGoal(2.0, -3.0), fused, cw, at=(11.0, 3.0))
    assert res.status.error == ErrorCode.START_OCCUPIED.value
    res = step(
        Navigator(AStar()), NavGoal(2.0, -3.0, allow_carriageway=True), fused, cw, at=(11.0, 3.0)
    )
    assert res.status.state is NavState.ACTIVE


def densify(wp: np.ndarray) -> np.ndarray:
    return np.concatenate([np.linspace(a, b, 100) for a, b in itertools.pairwise(wp)])


def test_without_allow_carriageway_no_path_crosses_the_street():
    fused, cw = street_scene(10.0)
    st_ = AStar()
    res = step(Navigator(st_), NavGoal(2.0, 9.0), fused, cw)
    # beyond the mapped area everything is unknown, hence free for the planner: the only way
    # left to the other sidewalk is round the map's end, never over the carriageway
    if res.path is not None:
        assert not cw.at(densify(res.path.waypoints)).any()
    planned = st_.seen[-1].grid
    free = fused.grid.prob < 0.5  # g^f itself stays untouched ...
    assert free[cw.mask].sum() > 1000
    assert (planned.prob[cw.mask & free] == 1.0).all()  # ... the planner's copy is stamped
    # with no layer at all (no perception yet) the street is as free as g^f says
    res = step(Navigator(AStar()), NavGoal(2.0, 9.0), fused, None)
    assert res.status.state is NavState.ACTIVE


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ramp_x=st.floats(0.0, 17.0))
def test_an_allowed_goal_across_plans_over_the_ramps(ramp_x):
    fused, cw = street_scene(ramp_x)
    mid = ramp_x + 1.2  # start and goal 2 m either side of the crossing's line
    goal = NavGoal(mid - 2.0, 9.0, allow_carriageway=True)
    res = step(Navigator(AStar()), goal, fused, cw, at=(mid + 2.0, -3.0))
    assert res.status.state is NavState.ACTIVE and res.path is not None
    wp = res.path.waypoints
    dense = densify(wp)
    for curb in (CURB_S, CURB_N):
        i = int(np.argmin(np.abs(dense[:, 1] - curb)))
        assert ramp_x <= dense[i, 0] <= ramp_x + 2.4, (curb, dense[i])


class Straight:
    """Plans a straight line whatever the grid (to watch the path check alone)."""

    def plan(self, fused, roadmap, start, goal):
        return Path(0.0, np.array([start, goal], dtype=float))

    def local(self, pose, velocity, path, scan, tracks, t):
        return 0.5, 0.0


def test_a_path_that_carriageway_appears_on_is_replaced_unless_allowed():
    fused, cw = street_scene(10.0)
    empty = CarriagewayMap(0.0, cw.origin, cw.resolution, np.zeros_like(cw.mask))
    for allow, expect in ((False, ["path_invalid", "planned"]), (True, [])):
        nav = Navigator(Straight())
        goal = NavGoal(11.0, 9.0, allow_carriageway=allow)  # straight over the ramps
        step(nav, goal, fused, empty, at=(11.0, -3.0))
        res = step(nav, goal, fused, cw, at=(11.0, -2.9), t=1.0)
        assert [e["event"] for e in res.events][:2] == expect
        if not allow:
            assert res.events[0]["why"] == "carriageway"


def test_on_grid_resamples_the_layer_by_cell_centre():
    mask = np.zeros((10, 10), dtype=bool)
    mask[2:4, 5:8] = True  # x in [0.5, 0.8), y in [0.2, 0.4)
    cw = CarriagewayMap(0.0, (0.0, 0.0), 0.1, mask)
    coarse = OccupancyGrid.empty(0, 0, 1, 1, 0.2)
    on = cw.on_grid(coarse)
    centres = coarse.cell_to_world(np.argwhere(on))
    assert on.sum() == 2 and np.all(cw.at(centres))
    assert math.isclose(float(centres[:, 1].min()), 0.3)


# ------------------------------------------------------------- the whole loop, in tiny.yaml --


class GoTo(py_trees.behaviour.Behaviour):
    """Asks navigation for one goal until it is reached."""

    def __init__(self, goal: NavGoal) -> None:
        super().__init__("go_to")
        self.goal = goal

    def update(self):
        Blackboard.storage["/nav/goal"] = self.goal
        nav = Blackboard.storage.get("/nav/status")
        reached = nav is not None and nav.state is NavState.REACHED
        return py_trees.common.Status.SUCCESS if reached else py_trees.common.Status.RUNNING


def across_episode(tmp_path, allow: bool, limit: float) -> Episode:
    registry = Registry.collect(make_plugin_manager())
    # the oracles for SLAM and the classes (this test is about navigation: the layer is built
    # from the LMS400 points all the same, never from the world)
    names = {**DEFAULT_PLUGINS, "slam": "ground_truth", "traversability": "ground_truth"}
    sels = {
        stage: Selection.build(registry, stage, name)
        for stage, name in names.items()
        if stage != "exploration"
    }
    doc = load_yaml(default_file("worlds", "tiny.yaml"))
    doc["robot"]["start"] = [13.5, 12.5, 90.0]  # facing the crossing's near ramp, 2.3 m off
    doc["pedestrians"] = []
    world = load_world(doc)
    # the far sidewalk beyond the crossing, world (13.5, 27.5), in the map frame (the start
    # pose's: world +y is map +x)
    goal = NavGoal(27.5 - 12.5, 0.0, allow_carriageway=allow)
    config = EpisodeConfig(
        world=world,
        selections=sels,
        tree=GoTo(goal),
        seed=1,
        time_limit_s=limit,
        out_dir=tmp_path,
        progress=False,
    )
    ep = Episode(config)
    ep.run()
    return ep


@pytest.mark.slow
def test_the_robot_keeps_off_the_carriageway_unless_its_goal_allows_it(tmp_path):
    ep = across_episode(tmp_path / "kept", allow=False, limit=20.0)
    stats = ep.sim.stats()
    assert stats["carriageway_unled_s"] == 0.0 and stats["crossings"] == 0, ep.reason
    cw = ep.perception.carriageway
    assert cw is not None and cw.mask.sum() > 50  # it saw the street, and kept off it
    ep = across_episode(tmp_path / "allowed", allow=True, limit=40.0)
    stats = ep.sim.stats()
    assert stats["crossings"] == 1 and stats["crossings_led"] == 0  # crossed, unled
    assert stats["carriageway_unled_s"] > 5.0
