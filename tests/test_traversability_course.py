"""ace_neighbours vs height_threshold on the default world's course (issue 4, item 2).

Drives munich_mini in the simulator with a pure-pursuit follower on the true pose (harness
only: plugins get the odometry pose and the clouds) and scores every LMS400 point against
the simulator's ground truth. Slow. The course is shortened to 58 m of the default one
(``SHORT_COURSE``: along the first block's south side past a crossing's ramps, then across
the street to the next block, where the curb beside the ramp is seen head-on; the same world
otherwise); bench/bench_perception.py prints the full course's figures.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from ace_bt_plugins.traversability.ace_neighbours import AceNeighbours, AceNeighboursParams
from ace_bt_plugins.traversability.height_threshold import (
    HeightThreshold,
    HeightThresholdParams,
)

from ace_bt.paths import data_dir
from ace_bt.stages import StageContext
from ace_bt.testing.traversability_course import drive_course

CTX = StageContext(np.random.default_rng(0))
STAGES = {
    "ace": lambda: AceNeighbours(AceNeighboursParams(), CTX),
    "no_column": lambda: AceNeighbours(AceNeighboursParams(column=0), CTX),
    "threshold": lambda: HeightThreshold(HeightThresholdParams(), CTX),
}
SHORT_COURSE = (
    "[[39.0, 15.2], [62.8, 15.2], [62.8, 15.5], [65.0, 15.5], [73.0, 15.5], [75.2, 15.5], "
    "[75.2, 15.2], [85.0, 15.2]]"
)


@pytest.fixture(scope="module")
def short_world(tmp_path_factory) -> str:
    """munich_mini with the course replaced by ``SHORT_COURSE`` (an absolute path)."""
    text = (data_dir("worlds") / "munich_mini.yaml").read_text()
    text, n = re.subn(r"^course:.*?(?=^\w)", f"course: {SHORT_COURSE}\n", text, flags=re.M | re.S)
    assert n == 1
    path = Path(tmp_path_factory.mktemp("worlds")) / "munich_short.yaml"
    path.write_text(text)
    return str(path)


@pytest.mark.slow
def test_course_with_shaking_ace_keeps_level_and_ramps_where_thresholds_fail(
    short_world,
) -> None:
    t = drive_course(STAGES, world=short_world, shaking=True, seed=1)
    ace, thr, noc = t["ace"], t["threshold"], t["no_column"]
    assert ace.total["ramp"] > 10_000 and ace.total["level"] > 100_000
    assert ace.total["face"] > 300
    assert ace.share("level") >= 0.98
    assert ace.share("ramp") >= 0.98
    assert ace.share("face") <= 0.02  # measured 0.006
    assert noc.share("face") >= 0.5  # measured 0.832 without the column test
    assert thr.share("level") < 0.5
    assert thr.share("ramp") < 0.5


@pytest.mark.slow
def test_course_without_shaking_curb_faces_non_traversable(short_world) -> None:
    t = drive_course(STAGES, world=short_world, shaking=False, seed=1)
    ace, thr = t["ace"], t["threshold"]
    assert ace.total["face"] > 200
    assert ace.share("level") >= 0.98
    assert ace.share("ramp") >= 0.98
    assert ace.share("face") <= 0.02  # issue 4; measured 0.000 (0.030 without the column)
    assert thr.share("ramp") < 0.3  # the naive baseline loses ramps even without shaking
