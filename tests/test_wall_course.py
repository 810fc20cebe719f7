"""The information wall (SPEC): missions run with the world's data and the simulator's truth
raising outside the simulator, the runner's metrics and the ground_truth oracles.

The course runs with every default plugin active (SPEC's DEFAULT_PLUGINS: rbpf_grid,
ace_neighbours, ace_max, nearest_neighbour, extended_voronoi, visibility_voronoi,
dynamic_window, frontiers) and exploration forced on (``EpisodeConfig.force_stages``), so
that each of them runs behind the wall. :data:`MISSIONS` is the hook for the default mission:
its parameter runs as soon as ``trees/<DEFAULT_TREE>`` exists (another issue delivers it).
"""

from __future__ import annotations

import collections

import pytest
from test_runner_real import real_registry, real_selections
from test_sim_wall import TRUTH

from ace_bt.paths import DEFAULT_TREE, data_dir
from ace_bt.plugins import Registry, Selection, Stages, make_plugin_manager
from ace_bt.runner.episode import EpisodeConfig, run_episode
from ace_bt.sim import WallViolation, load_world, wall
from ace_bt.stages import DEFAULT_PLUGINS
from ace_bt.tree import load_tree

MISSIONS = [
    pytest.param("course.yaml", True, 60.0, id="course"),
    pytest.param(
        DEFAULT_TREE,
        False,
        25.0,  # the mission is not expected to finish on tiny: it must run, behind the wall
        id="default-mission",
        marks=pytest.mark.skipif(
            not (data_dir("trees") / DEFAULT_TREE).is_file(),
            reason="the default mission tree has not landed yet (another issue)",
        ),
    ),
]
"""(tree file in trees/, course mode, time limit in simulated s) of each mission behind the
wall."""


def _tiny_course(registry, sels, world, **config) -> EpisodeConfig:
    """The course tree on the tiny world, seed 2, no progress bar; ``config`` adds the rest."""
    tree = load_tree(data_dir("trees") / "course.yaml", registry.behaviours)
    return EpisodeConfig(
        world=world, selections=sels, tree=tree, seed=2, course=True, progress=False, **config
    )


def _truth_is_closed(ep) -> None:
    """Every truth method of the running simulator raises from here (the caller's side)."""
    for name, args in TRUTH.items():
        with pytest.raises(WallViolation, match=name):
            member = getattr(ep.sim, name)  # a property raises here
            if args is not None:
                member(*args)


@pytest.mark.slow  # ~15 s: the full default stack for 20 simulated seconds
@pytest.mark.parametrize(("tree_file", "course", "limit"), MISSIONS)
def test_missions_run_behind_the_wall_with_every_default_plugin(
    tmp_path, monkeypatch, tree_file, course, limit
):
    registry = Registry.collect(make_plugin_manager())
    sels = {
        stage: Selection.build(registry, stage, name) for stage, name in DEFAULT_PLUGINS.items()
    }
    world = load_world(data_dir("worlds") / "tiny.yaml")
    calls: collections.Counter[str] = collections.Counter()
    call = Stages.call

    def counting(self, stage, method, *args):
        calls[stage] += 1
        return call(self, stage, method, *args)

    monkeypatch.setattr(Stages, "call", counting)
    probed = []

    def probe(ep) -> bool:  # the caller's side, mid-episode: the truth stays closed
        if not probed and ep.t >= 5.0:
            _truth_is_closed(ep)
            probed.append(ep.t)
        return False

    config = EpisodeConfig(
        world=world,
        selections=sels,
        tree=load_tree(data_dir("trees") / tree_file, registry.behaviours),
        seed=2,
        course=course,
        time_limit_s=limit,
        progress=False,
        out_dir=tmp_path,
        force_stages=frozenset({"exploration"}),
        meta={"world": world.name, "goal": world.goal_name},
    )
    with wall.enforce():
        with pytest.raises(WallViolation):
            _ = world.obstacles
        result = run_episode(config, until=probe)
    s = result.summary
    assert probed, "the episode ended before the truth was probed"
    assert s["plugin_errors"] == [] and s["oracles"] == []
    assert s["stages"] == DEFAULT_PLUGINS
    assert not result.events.of("stage_skipped")
    assert s["steps"] >= 100
    assert set(calls) == set(DEFAULT_PLUGINS), calls  # every stage ran, behind the wall
    assert 0.0 < s["map_agreement"] <= 1.0 and s["slam_ate_m"] is not None
    assert (tmp_path / "map.png").is_file() and (tmp_path / "roadmap.png").is_file()
    if course:
        assert s["reason"] == "goal_reached", s
        assert s["path_length_m"] > 15.0  # tiny's course: 10 m east, 10 m south


def test_forcing_an_unknown_stage_is_an_error():
    registry = real_registry()
    world = load_world(data_dir("worlds") / "tiny.yaml")
    config = _tiny_course(registry, real_selections(registry), world, force_stages={"slam"})
    with pytest.raises(ValueError, match="slam"):
        run_episode(config)


def test_ground_truth_plugins_work_through_the_oracle_behind_the_wall():
    registry = real_registry()
    if "ground_truth" not in registry.stages["slam"]:
        pytest.skip("ground_truth slam has not landed")
    sels = real_selections(registry)
    sels["slam"] = Selection.build(registry, "slam", "ground_truth")
    sels["traversability"] = Selection.build(registry, "traversability", "ground_truth")
    world = load_world(data_dir("worlds") / "tiny.yaml")
    config = _tiny_course(registry, sels, world, time_limit_s=8.0)
    with wall.enforce():
        result = run_episode(config, until=lambda ep: _truth_is_closed(ep) or False)
    s = result.summary
    assert s["reason"] == "time_limit" and s["path_length_m"] > 3.0
    assert s["slam_ate_m"] < 0.01
    assert s["oracles"] == ["slam:ground_truth", "traversability:ground_truth"]
