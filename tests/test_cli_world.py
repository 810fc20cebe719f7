"""ace-bt world generate | show, and ace-bt run's GIF and progress bar."""

from __future__ import annotations

import pytest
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
    assert res.summary["reason"] in ("goal_reached", "time_limit")


def test_progress_bar_on_request(capsys):
    registry = fake_registry()[1]
    run_episode(course_config(registry, progress=True, time_limit_s=3.0))
    assert "sim s" in capsys.readouterr().err
