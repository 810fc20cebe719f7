"""g^t forgets dynamic obstacles (issue 5): bounded evidence and the free space of tall
evidence in the counting grid; curbs, car bodies and bench seats stay."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ace_bt_plugins.traversability.ace_neighbours import AceNeighbours, AceNeighboursParams
from ace_bt_plugins.traversability.counting_grid import CountingGrid

from ace_bt.geometry import Pose2D
from ace_bt.grid import P_OCC
from ace_bt.stages import StageContext
from ace_bt.testing.synthetic_scans import (
    Area,
    Prism,
    Scanner,
    Scene,
    drive,
    sidewalk_scene,
)

CTX = StageContext(np.random.default_rng(0))
PAPER = {"max_hits": math.inf, "tall_z": math.inf}  # ALGORITHMS §2: count for ever


def _cell_p(g: CountingGrid, xy) -> float:
    r, c = g.grid.world_to_cell(np.array(xy, dtype=float))
    return float(g.grid.prob[r, c])


def _scan_cell(g: CountingGrid, n_points: int, traversable: bool) -> None:
    """One scan's hits in the cell at (0.05, 0.05)."""
    pts = np.full((n_points, 2), 0.05) + np.linspace(-0.03, 0.03, n_points)[:, None]
    g.add(pts, np.full(n_points, traversable))


@pytest.mark.parametrize("max_hits, cleared_after", [(40.0, 3), (math.inf, None)])
def test_a_passing_pedestrians_cell_turns_traversable_after_a_few_ground_scans(
    max_hits, cleared_after
) -> None:
    # A pedestrian crossing the LMS400's line: 10 scans of 17 body hits in one cell (as
    # measured in the sidewalk test), then the ground seen again at 6 hits per scan.
    g = CountingGrid(0.1, max_hits=max_hits)
    for _ in range(10):
        _scan_cell(g, 17, traversable=False)
    assert _cell_p(g, (0.05, 0.05)) == 1.0
    history = []
    for _ in range(10):
        _scan_cell(g, 6, traversable=True)
        history.append(_cell_p(g, (0.05, 0.05)))
    if cleared_after is None:  # §2's counts: 170 blocked against 60 traversable
        assert history[-1] == pytest.approx(170 / 230)
        assert history[-1] >= P_OCC
    else:
        assert history[cleared_after - 2] >= P_OCC  # not at once ...
        assert history[cleared_after - 1] < P_OCC  # ... but after `cleared_after` scans
        assert history[-1] < 0.2


def test_bounded_counts_keep_the_ratio_of_agreeing_evidence() -> None:
    g = CountingGrid(0.1, max_hits=10.0)
    _scan_cell(g, 8, traversable=False)  # 8 / 8
    _scan_cell(g, 4, traversable=True)  # old scaled to 6 (6 blocked), + 4 free: 6 / 10
    assert _cell_p(g, (0.05, 0.05)) == pytest.approx(0.6)
    r, c = g.grid.world_to_cell(np.array([0.05, 0.05]))
    assert g.hits[r, c] == pytest.approx(10.0)
    for _ in range(20):  # a static obstacle never loses its p
        _scan_cell(g, 7, traversable=False)
    assert _cell_p(g, (0.05, 0.05)) == pytest.approx(1.0, abs=1e-3)
    with pytest.raises(ValueError):
        CountingGrid(0.1, max_hits=0.0)


FLAT = (Area("street", (-50, -50, 50, 50), 0.0),)
PERSON = Prism((1.45, -0.25, 1.95, 0.25), 0.0, 1.7)  # 1.15-1.65 m ahead of the sensor


def _stand(stage: AceNeighbours, scene: Scene, scans: int, t0: int) -> None:
    rng = np.random.default_rng(t0)
    scanner = Scanner()
    for i in range(scans):
        cloud, _ = scanner.scan(scene, Pose2D(0.0, 0.0, 0.0), (t0 + i) / 20.0, rng)
        stage.update(cloud, Pose2D(0.0, 0.0, 0.0))


def _occupied_in(stage: AceNeighbours, box) -> int:
    g = stage._stage.counts.grid
    x0, y0, x1, y1 = box
    lo = g.world_to_cell(np.array([x0, y0]))
    hi = g.world_to_cell(np.array([x1, y1])) + 1
    sub = (g.prob >= P_OCC) & g.observed
    return int(sub[lo[0] : hi[0], lo[1] : hi[1]].sum())


def test_stopped_robot_clears_a_person_who_stood_where_it_cannot_see_the_ground() -> None:
    """The person is hit on the body ~0.4 m up, nearer than the LMS400's ground line
    (2.5 m): the ground of those cells is never seen from here, so only the rays passing
    through where the person stood can clear them."""
    stages = {
        "ace": AceNeighbours(AceNeighboursParams(), CTX),
        "paper": AceNeighbours(AceNeighboursParams(**PAPER), CTX),
    }
    near = (1.3, -0.4, 2.0, 0.4)
    for stage in stages.values():
        _stand(stage, Scene(FLAT), 5, 0)
        _stand(stage, Scene(FLAT, (PERSON,)), 10, 5)  # the person stands there half a second
        assert _occupied_in(stage, near) >= 3  # its front face
        _stand(stage, Scene(FLAT), 6, 15)  # ... and walks on
    assert _occupied_in(stages["ace"], near) == 0
    assert _occupied_in(stages["paper"], near) >= 3  # §2 never forgets them


@pytest.mark.parametrize(
    "prism",
    [
        Prism((1.5, -1.0, 3.5, 1.0), 0.3, 1.5),  # a car body: 0.3-1.5 m, taller than the sensor
        Prism((1.5, -0.75, 2.0, 0.75), 0.45, 0.9),  # a bench seat, top seen
    ],
    ids=["car_body", "bench_seat"],
)
def test_standing_before_an_overhang_keeps_all_its_cells(prism) -> None:
    """1.2 m before a car body or a bench seat (the LMS200 sees neither), the LMS400 shaking:
    rays through its cells at its heights end on it, so nothing clears it however long the
    robot waits, not even the cells its ends only reach into."""
    stage = AceNeighbours(AceNeighboursParams(), CTX)
    rng = np.random.default_rng(0)
    scanner = Scanner(shake=True)
    x0, y0, _, y1 = prism.box
    near = (x0 - 0.1, y0 - 0.05, x0 + 0.1, y1 + 0.05)
    counts = []
    for i in range(200):
        cloud, _ = scanner.scan(Scene(FLAT, (prism,)), Pose2D(0.0, 0.0, 0.0), i / 20.0, rng)
        stage.update(cloud, Pose2D(0.0, 0.0, 0.0))
        if i % 20 == 19:
            counts.append(_occupied_in(stage, near))
    assert counts[0] >= 10 * (y1 - y0)  # its face, a cell per 0.1 m
    assert min(counts[1:]) == max(counts[1:]) >= counts[0]  # none lost (one more seen)


def test_a_drive_past_curb_ramp_bench_and_car_keeps_their_cells() -> None:
    """Along the synthetic sidewalk (curb, lowered curb, bench seat, car body): the grid
    with forgetting marks the same static cells occupied as §2's counting model."""
    rng = np.random.default_rng(3)
    scans = drive(sidewalk_scene(), Pose2D(0.0, 0.0, 0.0), 20.0, Scanner(shake=True), rng)
    ace = AceNeighbours(AceNeighboursParams(), CTX)
    paper = AceNeighbours(AceNeighboursParams(**PAPER), CTX)
    for pose, cloud, _ in scans:
        ace.update(cloud, pose)
        paper.update(cloud, pose)
    ga, gp = ace._stage.counts.grid, paper._stage.counts.grid
    occ_a = (ga.prob >= P_OCC) & ga.observed
    occ_p = (gp.prob >= P_OCC) & gp.observed
    assert occ_p.sum() > 300  # curb line, bench seat and car body
    assert (occ_a & occ_p).sum() >= 0.995 * occ_p.sum()  # measured: all 531
    assert (occ_a & ~occ_p).sum() <= 0.02 * occ_p.sum()
