"""The README's first command: a bare `ace-bt run`, from any folder (slow: the whole default
mission). It runs trees/ace_mission.yaml on munich_mini with SPEC's default plugins (no
ground_truth), says so, and must reach Marienplatz, judged on the truth, having asked 4 to 10
people, every crossing led, touching nothing (issue 15, item 6)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ace_bt.paths import DEFAULT_TREE, data_dir

ACE_BT = Path(sys.executable).with_name("ace-bt")


@pytest.mark.slow
def test_bare_run_from_another_folder(tmp_path):
    if not (data_dir("trees") / DEFAULT_TREE).is_file():
        pytest.skip("the default mission tree is not installed")
    proc = subprocess.run(
        [str(ACE_BT), "run", "--out", str(tmp_path / "out")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=3600,
    )
    assert "Traceback" not in proc.stderr
    assert "the default mission (ace_mission.yaml) on munich_mini" in proc.stdout
    assert "ground_truth" not in proc.stdout.split("stages", 1)[-1].splitlines()[0]
    out = tmp_path / "out"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["oracles"] == [] and summary["course"] is False
    assert proc.returncode == (0 if summary["success"] else 1)
    assert summary["reason"] == "goal_reached", summary
    assert summary["goal_distance_m"] <= 3.0
    assert summary["collisions"] == 0
    assert summary["min_person_distance_m"] > 0.0  # no contact with anyone
    assert 4 <= summary["interactions"] <= 10
    assert summary["crossings"] >= 4 and summary["crossings_led"] == summary["crossings"]
    assert (out / "events.jsonl").stat().st_size > 0
    assert (out / "route_graph.png").is_file()
