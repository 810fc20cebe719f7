"""ace-bt world generate | show, and ace-bt run's GIF and progress bar."""

from __future__ import annotations

from types import SimpleNamespace

import pytest
from test_cli_commands import FAKE, experiment, with_test_plugins  # noqa: F401
from test_runner_episode import course_config
from test_runner_fakes import fake_registry

from ace_bt import cli
from ace_bt.runner.episode import run_episode
from ace_bt.sim import load_world


def test_generate_then_validate_and_show(tmp_path, capsys):
    out = tmp_path / "city.yaml"
    assert cli.main(["world", "generate", "--blocks", "2x2", "--seed", "3", "-o", str(out)]) == 0
    spec = load_world(out)
    assert spec.name and spec.goal_name
    assert cli.main(["validate", str(out)]) == 0
    png = tmp_path / "city.png"
    assert cli.main(["world", "show", str(out), "-o", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    again = tmp_path / "again.yaml"
    cli.main(["world", "generate", "--blocks", "2x2", "--seed", "3", "-o", str(again)])
    assert again.read_text() == out.read_text()  # seeded: the same city


@pytest.mark.parametrize("blocks", ["2y2", "0x3", "x"])
def test_bad_blocks_exit_2(blocks, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["world", "generate", "--blocks", blocks, "-o", str(tmp_path / "c.yaml")])
    assert info.value.code == 2
    assert "--blocks" in capsys.readouterr().err


def test_gif_has_one_frame_per_two_seconds(tmp_path):
    from PIL import Image

    registry = fake_registry()[1]
    res = run_episode(course_config(registry, tmp_path, gif=True, time_limit_s=9.0))
    with Image.open(tmp_path / "episode.gif") as gif:
        assert gif.n_frames == 5  # t = 0.05, 2.05, 4.05, 6.05, 8.05
        assert gif.size == (640, 560)  # drawn with axes and a legend, large enough to read
    assert res.summary["reason"] in ("goal_reached", "time_limit")


def test_progress_bar_on_request(capsys):
    registry = fake_registry()[1]
    run_episode(course_config(registry, progress=True, time_limit_s=3.0))
    assert "sim s" in capsys.readouterr().err


def test_long_gif_keeps_at_most_max_frames_evenly(tmp_path):
    import numpy as np
    from PIL import Image

    from ace_bt.runner.plots import GifFrames

    grid = SimpleNamespace(
        shape=(40, 40),
        observed=np.ones((40, 40), bool),
        prob=np.full((40, 40), 0.2),
        extent=(-5.0, -5.0, 15.0, 15.0),
    )
    frames = GifFrames(size_px=(320, 280), max_frames=4)
    trajectory = [(t, t / 10, 0.0, t / 10, 0.0) for t in range(100)]
    for k in range(10):
        frames.maybe_add(2.0 * k, SimpleNamespace(grid=grid), trajectory[: 10 * k + 1])
    frames.save(tmp_path / "g.gif")
    with Image.open(tmp_path / "g.gif") as gif:
        assert gif.n_frames == 4 and gif.size == (320, 280)


def _legend(ax) -> list[str]:
    legend = ax.get_legend()
    return [t.get_text() for t in legend.get_texts()] if legend is not None else []


def test_world_figure_has_title_with_the_goal_name_legend_and_world_axes(tmp_path):
    import matplotlib.pyplot as plt
    import yaml

    from ace_bt.sim import generate_world
    from ace_bt.sim.draw import world_figure

    doc = generate_world((1, 1), 4)
    old = doc["robot"]["goal"]
    doc["places"] = {"Odeonsplatz": doc["places"][old]}
    doc["robot"]["goal"] = "Odeonsplatz"
    path = tmp_path / "city.yaml"
    path.write_text(yaml.safe_dump(doc))
    fig = world_figure(load_world(path), trajectory=[(1.0, 1.0), (5.0, 5.0)])
    try:
        (ax,) = [a for a in fig.axes if a.get_title()]
        assert "goal: Odeonsplatz" in ax.get_title() and old not in ax.get_title()
        labels = _legend(ax)
        for label in ("street", "sidewalk", "curb", "building", "course", "driven path (true)"):
            assert label in labels, labels
        assert "robot start and heading" in labels
        assert ax.get_xlabel() == "x (m), world frame" and ax.get_ylabel() == "y (m), world frame"
    finally:
        plt.close(fig)


def test_map_figure_names_its_frame_with_legend_and_metres():
    import matplotlib.pyplot as plt

    from ace_bt.grid import OccupancyGrid
    from ace_bt.runner.plots import MAP_FRAME, map_figure

    grid = OccupancyGrid.empty(-5.0, -5.0, 10.0, 10.0, 0.2)
    grid.observed[20:40, 20:40] = True
    trajectory = [(0.0, 0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.1, 1.0, 0.0)]
    roadmap = SimpleNamespace(nodes=[(0.0, 0.0), (2.0, 1.0)], edges=[(0, 1)])
    fig = map_figure(grid, trajectory, roadmap, title="roadmap (x): goal_reached")
    try:
        ax = fig.axes[0]
        assert ax.get_title() == "roadmap (x): goal_reached"
        assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
        assert MAP_FRAME in [t.get_text() for t in fig.texts]
        assert "start pose" in MAP_FRAME
        labels = _legend(ax)
        assert {"roadmap", "true path", "estimated path"} <= set(labels)
    finally:
        plt.close(fig)


@pytest.mark.usefixtures("with_test_plugins")
def test_run_writes_titled_pictures_of_the_expected_size(tmp_path):
    from PIL import Image

    out = tmp_path / "o"
    exp = experiment(tmp_path, FAKE)
    assert cli.main(["run", "--experiment", exp, "--time-limit", "2", "--out", str(out)]) == 1
    with Image.open(out / "map.png") as png:
        assert png.size == (800, 640)
    with Image.open(out / "world.png") as png:
        assert png.size[0] > 1500  # 15.2 in at 110 dpi: the map and its legend
    if (out / "roadmap.png").exists():
        with Image.open(out / "roadmap.png") as png:
            assert png.size == (800, 640)
