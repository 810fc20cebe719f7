"""The README's first command: a bare `ace-bt run`, from any folder (slow: the whole course of
the default world). Until the ACE mission reaches its goal on munich_mini (issue 15, item 6) it
runs experiments/baseline.yaml, says so and names the mission's command, says it uses
ground_truth, and lists it under `oracles`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ace_bt.paths import BASELINE_EXPERIMENT, data_dir
from ace_bt.plugins import Registry, make_plugin_manager

ACE_BT = Path(sys.executable).with_name("ace-bt")


def _baseline_installed() -> bool:
    from ace_bt.errors import InputError
    from ace_bt.experiment import load_experiment

    try:
        load_experiment(data_dir("experiments") / BASELINE_EXPERIMENT).selections(
            Registry.collect(make_plugin_manager())
        )
    except InputError:
        return False
    return True


@pytest.mark.slow
def test_bare_run_from_another_folder(tmp_path):
    if not _baseline_installed():
        pytest.skip("a baseline plugin has not landed yet")
    proc = subprocess.run(
        [str(ACE_BT), "run", "--out", str(tmp_path / "out")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert "Traceback" not in proc.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert "baseline.yaml" in proc.stdout and "ace_mission.yaml" in proc.stdout
    assert "using ground_truth" in proc.stdout
    assert summary["oracles"] == ["slam:ground_truth", "traversability:ground_truth"]
    assert summary["course"] is True
    assert proc.returncode == (0 if summary["success"] else 1)
    assert summary["reason"] == "goal_reached", summary
    assert summary["collisions"] == 0
    assert summary["path_length_m"] > 300.0
    assert (tmp_path / "out" / "events.jsonl").stat().st_size > 0
