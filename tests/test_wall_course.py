"""The information wall: the course runs with the world's accessors raising outside the
simulator (and the ground-truth oracles), and with only non-oracle plugins."""

from __future__ import annotations

import pytest
from test_runner_real import real_registry, real_selections

from ace_bt.paths import data_dir
from ace_bt.runner.episode import EpisodeConfig, run_episode
from ace_bt.sim import WallViolation, load_world, wall
from ace_bt.tree import load_tree


def _tiny_course(registry, sels, world, **config) -> EpisodeConfig:
    """The course tree on the tiny world, seed 2, no progress bar; ``config`` adds the rest."""
    tree = load_tree(data_dir("trees") / "course.yaml", registry.behaviours)
    return EpisodeConfig(
        world=world, selections=sels, tree=tree, seed=2, course=True, progress=False, **config
    )


def test_course_runs_behind_the_wall(tmp_path):
    registry = real_registry()
    sels = real_selections(registry)
    assert all(sel.plugin.name != "ground_truth" for sel in sels.values())
    world = load_world(data_dir("worlds") / "tiny.yaml")
    config = _tiny_course(
        registry,
        sels,
        world,
        time_limit_s=60.0,
        out_dir=tmp_path,
        meta={"world": world.name, "goal": world.goal_name},
    )
    with wall.enforce():
        with pytest.raises(WallViolation):
            _ = world.obstacles
        with pytest.raises(WallViolation):
            _ = world.course
        result = run_episode(config)
    s = result.summary
    assert s["reason"] == "goal_reached", s
    assert s["oracles"] == []
    assert s["path_length_m"] > 15.0  # tiny's course: 10 m east, 10 m south
    assert 0.0 < s["map_agreement"] <= 1.0
    assert (tmp_path / "map.png").is_file()


def test_ground_truth_plugins_work_through_the_oracle_behind_the_wall():
    from ace_bt.plugins import Selection

    registry = real_registry()
    if "ground_truth" not in registry.stages["slam"]:
        pytest.skip("ground_truth slam has not landed")
    sels = real_selections(registry)
    sels["slam"] = Selection.build(registry, "slam", "ground_truth")
    sels["traversability"] = Selection.build(registry, "traversability", "ground_truth")
    world = load_world(data_dir("worlds") / "tiny.yaml")
    config = _tiny_course(registry, sels, world, time_limit_s=8.0)
    with wall.enforce():
        result = run_episode(config)
    s = result.summary
    assert s["reason"] == "time_limit" and s["path_length_m"] > 3.0
    assert s["slam_ate_m"] < 0.01
    assert s["oracles"] == ["slam:ground_truth", "traversability:ground_truth"]
