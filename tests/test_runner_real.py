"""The runner with the real simulator and the installed plugins (test-only stand-ins fill a
stage whose built-in plugin has not landed): tiny world course, determinism, recording."""

from __future__ import annotations

import pytest

from ace_bt import StagePlugin, hookimpl
from ace_bt.messages import FusedGrid
from ace_bt.paths import data_dir
from ace_bt.plugins import Registry, Selection, make_plugin_manager
from ace_bt.runner.episode import EpisodeConfig, run_episode
from ace_bt.sim import load_world
from ace_bt.tree import load_tree


class _PassFusion:
    """g^b as g^f (stand-in while no fusion plugin is installed)."""

    def __init__(self, params, ctx) -> None:
        pass

    def update(self, gb, gt, stamp):
        return FusedGrid(stamp, gb, (0, gb.shape[0], 0, gb.shape[1]))


class _Fallbacks:
    @hookimpl
    def ace_fusion_plugins(self):
        return [StagePlugin("test_pass", "fusion", _PassFusion, summary="g^b as g^f")]


PREFERRED = {
    "slam": ["rbpf_grid", "odometry_only"],
    "traversability": ["ace_neighbours", None],
    "fusion": ["ace_max", "test_pass"],
    "tracking": ["nearest_neighbour", None],
    "planner": ["grid_astar"],
    "local": ["pure_pursuit", "dynamic_window"],
}


def real_registry() -> Registry:
    pm = make_plugin_manager()
    pm.register(_Fallbacks(), name="test-fallbacks")
    return Registry.collect(pm)


def real_selections(registry: Registry, **override) -> dict[str, Selection]:
    out = {}
    for stage, names in PREFERRED.items():
        name = override.get(stage) or next(
            (n for n in names if n is None or n in registry.stages[stage]), None
        )
        if name is not None:
            out[stage] = Selection.build(registry, stage, name)
    return out


def _config(registry, tmp_path, seed=1, limit=60.0, **kw):
    world = load_world(data_dir("worlds") / "tiny.yaml")
    tree = load_tree(data_dir("trees") / "course.yaml", registry.behaviours)
    return EpisodeConfig(
        world=world,
        selections=real_selections(registry),
        tree=tree,
        seed=seed,
        course=True,
        time_limit_s=limit,
        out_dir=tmp_path,
        progress=False,
        meta={"world": world.name, "goal": world.goal_name},
        **kw,
    )


def test_tiny_course_with_the_real_simulator(tmp_path):
    registry = real_registry()
    res = run_episode(_config(registry, tmp_path, record=tmp_path / "stream.pkl.gz"))
    s = res.summary
    assert s["success"] and s["reason"] == "goal_reached"
    assert s["sim_time_s"] < 45.0
    assert s["slam_ate_m"] is not None and s["slam_ate_m"] < 1.0
    assert s["min_clearance_m"] > 0.0
    assert (tmp_path / "stream.pkl.gz").is_file()


def test_record_then_replay_slam_gives_the_same_estimates(tmp_path):
    from ace_bt.runner.record import load_recording, replay

    registry = real_registry()
    run_episode(_config(registry, tmp_path, limit=6.0, record=tmp_path / "s.pkl.gz"))
    rec = load_recording(tmp_path / "s.pkl.gz")
    assert len(rec) == 120  # 6 s at 20 Hz
    sel = real_selections(registry)["slam"]
    outs = list(replay(rec, sel))
    assert len(outs) == len(rec)
    # the same plugin, the same seed, the same input: the live estimates come back
    for (i, est, _truth), live in zip(outs, rec.estimates, strict=True):
        assert est.pose == pytest.approx(live, abs=1e-9), i
    again = [o[1].pose for o in replay(tmp_path / "s.pkl.gz", sel)]
    assert again == [o[1].pose for o in outs]


@pytest.mark.slow
def test_real_event_log_is_deterministic(tmp_path):
    registry = real_registry()
    run_episode(_config(registry, tmp_path / "a", seed=4, limit=15.0))
    run_episode(_config(registry, tmp_path / "b", seed=4, limit=15.0))
    a = (tmp_path / "a" / "events.jsonl").read_bytes()
    assert a == (tmp_path / "b" / "events.jsonl").read_bytes()


def test_replay_pipeline_rebuilds_the_fused_map(tmp_path):
    from ace_bt.runner.record import replay_pipeline

    registry = real_registry()
    res = run_episode(_config(registry, tmp_path, limit=4.0, record=tmp_path / "s.pkl.gz"))
    sels = real_selections(registry)
    last = None
    for _i, perception, _truth in replay_pipeline(tmp_path / "s.pkl.gz", sels):
        last = perception
    assert last is not None and last.fused is not None
    from ace_bt.runner.metrics import map_metrics
    from ace_bt.sim import Simulator

    sim = Simulator(load_world(data_dir("worlds") / "tiny.yaml"), 1)
    agreement, _ = map_metrics(last.fused.grid, sim.truth_raster(last.fused.grid.resolution))
    assert agreement == pytest.approx(res.summary["map_agreement"], abs=1e-9)
