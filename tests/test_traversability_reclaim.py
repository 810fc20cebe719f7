"""g^t finds a lower level reachable over a ramp whatever way the robot first looked at it
(ace_neighbours' ``reclaim_dz`` and ``remembered_dz``): blocked ground that a later scan finds
traversable at the same height is dropped, and a scan line that starts mid-ramp links to the
ramp ground remembered beside it. Without them the crossing of munich_mini's first street
stayed blocked in g^f after the robot had talked to a person beside the ramp (the street
beyond the ramp's foot was seen blocked from the sidewalk first; the scan line, 2-3 m ahead,
first fell on the ramp half way down), and the leader was lost (issue 15, item 6)."""

from __future__ import annotations

import math

import numpy as np
import py_trees
from ace_bt_plugins.traversability.counting_grid import CountingGrid
from py_trees.blackboard import Blackboard

from ace_bt.geometry import Pose2D
from ace_bt.messages import NavGoal, NavState
from ace_bt.paths import default_file
from ace_bt.plugins import Registry, Selection, make_plugin_manager
from ace_bt.runner.episode import Episode, EpisodeConfig
from ace_bt.sim import load_world
from ace_bt.stages import DEFAULT_PLUGINS
from ace_bt.yamlio import load_yaml

# ------------------------------------------------------------------ the counting grid --


def cell_of(grid: CountingGrid, x: float, y: float) -> float:
    assert grid.grid is not None
    r, c = grid.grid.world_to_cell(np.array([[x, y]]))[0]
    return float(grid.grid.prob[r, c])


def scans(grid: CountingGrid, n: int, z: float, trav: bool, edge: bool = False, k: int = 5):
    xy = np.tile([[0.55, 0.55]], (k, 1))
    for _ in range(n):
        zz = np.full(k, z)
        grid.add(xy, np.full(k, trav), z=zz, edge=np.full(k, edge))


def test_blocked_ground_found_traversable_at_its_height_is_dropped():
    grid = CountingGrid(max_hits=40.0, tall_z=0.2, reclaim_dz=0.025)
    scans(grid, 10, -0.12, trav=False)  # the street seen from the sidewalk: no chain yet
    assert cell_of(grid, 0.55, 0.55) == 1.0
    scans(grid, 1, -0.118, trav=True)  # found reachable over a ramp since: the same ground
    assert cell_of(grid, 0.55, 0.55) == 0.0


def test_other_heights_edges_and_faces_keep_their_blocked_hits():
    other = CountingGrid(max_hits=40.0, tall_z=0.2, reclaim_dz=0.025)
    scans(other, 10, -0.12, trav=False)
    scans(other, 1, 0.0, trav=True)  # ground at another height: only counted
    assert cell_of(other, 0.55, 0.55) > 0.65
    edge = CountingGrid(max_hits=40.0, tall_z=0.2, reclaim_dz=0.025)
    scans(edge, 10, 0.0, trav=False, edge=True)  # a step's lip: blocked on purpose
    scans(edge, 1, 0.0, trav=True)
    assert cell_of(edge, 0.55, 0.55) > 0.65
    face = CountingGrid(max_hits=40.0, tall_z=0.2, reclaim_dz=0.025)
    for z in np.linspace(-0.12, 0.0, 10):  # a curb face: heights spread
        scans(face, 1, float(z), trav=False)
    scans(face, 1, -0.06, trav=True)
    assert cell_of(face, 0.55, 0.55) > 0.65
    off = CountingGrid(max_hits=40.0, tall_z=0.2)  # the default: §2's counting model
    scans(off, 10, -0.12, trav=False)
    scans(off, 1, -0.12, trav=True)
    assert cell_of(off, 0.55, 0.55) > 0.65


def test_ground_near_finds_remembered_traversable_ground_at_the_height_beside():
    grid = CountingGrid(reclaim_dz=0.025)
    grid.add(np.tile([[1.05, 1.05]], (4, 1)), np.ones(4, bool), z=np.full(4, -0.03))
    pts = np.array([[1.12, 1.15], [1.12, 1.15], [1.5, 1.5], [np.nan, 0.0]])
    z = np.array([-0.045, 0.0, -0.045, -0.045])
    assert grid.ground_near(pts, z, 0.025).tolist() == [True, False, False, False]


# ---------------------------------------------------------- a crossing in tiny.yaml ------


class GoTo(py_trees.behaviour.Behaviour):
    """Asks navigation for one goal until it is reached."""

    def __init__(self, name: str, goal: NavGoal) -> None:
        super().__init__(name)
        self.goal = goal

    def update(self):
        Blackboard.storage["/nav/goal"] = self.goal
        nav = Blackboard.storage.get("/nav/status")
        done = nav is not None and nav.goal == self.goal and nav.state is NavState.REACHED
        return py_trees.common.Status.SUCCESS if done else py_trees.common.Status.RUNNING


RECLAIM = {"reclaim_dz": 0.025, "remembered_dz": 0.025}
"""ace_neighbours with reclaimed and remembered ground on (off by default until measured
better on the course too)."""


def cross(start: tuple[float, float, float], via: list[tuple[float, float, bool]]) -> dict:
    """Drive tiny.yaml from ``start`` (world x, y, yaw in degrees) through the world points
    ``via`` (x, y, allow_carriageway), then across the crossing to the far sidewalk, with
    every default stage but SLAM (exact poses: this is about g^t); the simulator's counts."""
    registry = Registry.collect(make_plugin_manager())
    names = {**DEFAULT_PLUGINS, "slam": "ground_truth"}
    sels = {s: Selection.build(registry, s, n) for s, n in names.items() if s != "exploration"}
    sels["traversability"] = Selection.build(registry, "traversability", "ace_neighbours", RECLAIM)
    doc = load_yaml(default_file("worlds", "tiny.yaml"))
    doc["robot"]["start"] = list(start)
    doc["pedestrians"] = []
    s0 = Pose2D(start[0], start[1], math.radians(start[2]))
    c, s = math.cos(-s0.theta), math.sin(-s0.theta)
    goals = []
    for i, (x, y, allow) in enumerate([*via, (13.5, 27.5, True)]):
        dx, dy = x - s0.x, y - s0.y
        goals.append(GoTo(f"go{i}", NavGoal(c * dx - s * dy, s * dx + c * dy, 0.3, allow)))
    tree = py_trees.composites.Sequence("route", memory=True, children=goals)
    cfg = EpisodeConfig(
        world=load_world(doc), selections=sels, tree=tree, seed=1, time_limit_s=50.0,
        progress=False,
    )  # fmt: skip
    ep = Episode(cfg)
    ep.run()
    return {**ep.sim.stats(), "collisions": len(ep.sim.collisions)}


def test_a_crossing_first_seen_from_too_near_is_crossed_after_backing_off():
    # 2.3 m from the ramp's top the scan line falls half way down it: the ramp and the
    # street beyond are seen blocked; backed off and driven at again head-on, the rule's
    # chain reaches the street, and g^t drops what it had counted blocked there
    stats = cross((13.5, 12.5, 90.0), [(13.5, 13.0, True), (13.5, 9.0, False)])
    assert stats["crossings"] == 1 and stats["collisions"] == 0


def test_a_ramp_passed_along_the_sidewalk_is_found_again_from_near_it():
    # driven east along the sidewalk past the ramp's top, then turned to it 2 m before it:
    # the scan line's first look at the ramp is half way down, beside the ground seen
    stats = cross((10.2, 15.2, 0.0), [(13.5, 12.7, False)])
    assert stats["crossings"] == 1 and stats["collisions"] == 0
