"""ace_neighbours and height_threshold on synthetic LMS400-like scans (ALGORITHMS §2)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from ace_bt_plugins.traversability.ace_core import AceRule, classify_scan, classify_scan_offset
from ace_bt_plugins.traversability.ace_memory import HeightMemory, column_faces
from ace_bt_plugins.traversability.ace_neighbours import AceNeighbours, AceNeighboursParams
from ace_bt_plugins.traversability.height_threshold import (
    HeightThreshold,
    HeightThresholdParams,
)

from ace_bt.geometry import Pose2D
from ace_bt.stages import StageContext
from ace_bt.testing.synthetic_scans import (
    Scanner,
    crossing_scene,
    drive,
    drop_scene,
    sidewalk_scene,
    traversable_share,
)


def _run(stage, data):
    labels, trav = [], []
    for pose, cloud, lab in data:
        est = stage.update(cloud, pose)
        labels.append(lab)
        trav.append(est.traversable)
    return traversable_share(labels, trav), est


def _ace():
    return AceNeighbours(AceNeighboursParams(), StageContext(np.random.default_rng(0)))


def _thr():
    return HeightThreshold(HeightThresholdParams(), StageContext(np.random.default_rng(0)))


@pytest.fixture(scope="module")
def crossing():
    """Street -> ramp up -> sidewalk, curb faces head-on beside the ramp."""
    return {
        shake: drive(
            crossing_scene(), Pose2D(0, 0, 0), 6.0, Scanner(shake=shake), np.random.default_rng(1)
        )
        for shake in (False, True)
    }


@pytest.fixture(scope="module")
def sidewalk():
    """Along a sidewalk past a lowered curb (ramp down to the street) and a bench."""
    return {
        shake: drive(
            sidewalk_scene(), Pose2D(0, 0, 0), 14.0, Scanner(shake=shake), np.random.default_rng(2)
        )
        for shake in (False, True)
    }


def test_first_scan_uses_condition_a_alone() -> None:
    pts = np.array([[0, 0, 0.0], [0.01, 0, 0.03], [0.02, 0, 0.031], [0.03, 0, -0.019]])
    assert classify_scan(pts, None, None, AceRule()).tolist() == [True, False, False, True]


def _line(z: np.ndarray, x: float, spacing: float = 0.013) -> np.ndarray:
    """A scan line across +y at x, ``spacing`` between beams, heights z."""
    return np.stack([np.full(len(z), x), np.arange(len(z)) * spacing, z], axis=1)


def test_small_step_to_traversable_previous_point_is_traversable() -> None:
    # "paper": the previous scan must be nearer than the in-scan neighbours (here 5 mm
    # behind, beams 3 cm apart), as with the real scanner's hundreds of scans per second.
    for rule, gap, spacing in (("components", 0.05, 0.013), ("paper", 0.005, 0.03)):
        prev = _line(np.zeros(20), 0.0, spacing)
        for step, expected in ((0.022, True), (0.03, False)):
            z = np.zeros(20)
            z[14:] = step
            cur = _line(z, gap, spacing)
            out = classify_scan(cur, prev, np.ones(20, bool), AceRule(rule=rule))
            assert out[16:].all() == expected, (rule, step)  # 14, 15: the step edge
            assert not classify_scan(cur, prev, np.zeros(20, bool), AceRule(rule=rule))[14:].any()


def test_a_whole_scan_shifted_by_shaking_keeps_its_classes() -> None:
    prev = _line(np.full(30, 0.015), 0.0)
    cur = _line(np.full(30, 0.05), 0.04)  # the whole scan 3.5 cm higher: pitch shake
    assert classify_scan(cur, prev, np.ones(30, bool), AceRule()).all()
    plain = AceRule(common_mode=False, guard_compensated=False)
    assert not classify_scan(cur, prev, np.ones(30, bool), plain).any()


def _wall_scans(n_scans: int, climb: float, half: float = 0.3) -> list[np.ndarray]:
    """A head-on face at x = 2: every scan a horizontal segment on it, ``climb`` higher
    than the last, with level ground on either side (beams 1.3 cm apart across y)."""
    y = np.arange(-40, 41) * 0.013
    out = []
    for t in range(n_scans):
        z = np.where(np.abs(y) < half, t * climb, 0.0)
        x = np.where(np.abs(y) < half, 2.0, 2.0 + 0.04 * t)
        out.append(np.stack([x, y, z], axis=1))
    return out


def test_column_finds_a_face_climbing_in_place_but_not_ground() -> None:
    scans = _wall_scans(6, 0.008)  # a slow climb, below every per-scan guard
    memory = HeightMemory(8)
    for s in scans[:-1]:
        memory.push(s, 0.0)
    face = column_faces(scans[-1], memory.stack(), 3, 0.05, 0.02)
    wall = np.abs(scans[-1][:, 1]) < 0.3
    assert face[wall].all() and not face[~wall].any()
    # A ramp (slope 0.15, scans 4 cm apart) and level ground: one height per place.
    ramp = [
        np.stack([np.full(81, 2.0 + 0.04 * t), np.arange(81) * 0.013, np.full(81, 0.006 * t)], 1)
        for t in range(8)
    ]
    memory = HeightMemory(8)
    for s in ramp[:-1]:
        memory.push(s, 0.0)
    assert not column_faces(ramp[-1], memory.stack(), 3, 0.05, 0.02).any()


def test_height_memory_moves_older_scans_into_the_newest_frame() -> None:
    memory = HeightMemory(2)
    a = np.zeros((3, 3))
    up = np.array([0.0, 0.0, 1.0])
    memory.push(a, 0.0)
    memory.push(a + 0.01 * up, 0.01)  # the whole scan 1 cm higher: the pitch
    memory.push(a + 0.03 * up, 0.02)
    st = memory.stack()
    assert st.shape == (2, 3, 3)
    np.testing.assert_allclose(st[:, :, 2], 0.03)
    assert HeightMemory(0).stack() is None


def test_column_under_a_common_pitch_shift_still_finds_the_face() -> None:
    # The stage: face scans climbing 1.2 cm per scan while the whole scan drifts by
    # -1.2 cm per scan (shaking): the raw heights stand still, the face is found (the
    # ground, most of the scan, gives the common mode).
    rule = AceRule()
    scans = _wall_scans(8, 0.012, half=0.15)
    scans = [s - [0, 0, 0.012 * t] for t, s in enumerate(scans)]
    stage = AceNeighbours(AceNeighboursParams(), StageContext(np.random.default_rng(0)))
    for s in scans:
        trav = stage._classify(s)
    wall = np.abs(scans[-1][:, 1]) < 0.15
    assert not trav[wall].any()
    assert trav[np.abs(scans[-1][:, 1]) > 0.2].all()
    assert rule.column > 0


def test_nan_rows_are_never_traversable_and_keep_indices() -> None:
    pts = np.array([[0, 0, 0.0], [np.nan] * 3, [0.02, 0, 0.0]])
    out = classify_scan(pts, pts, np.array([True, False, True]), AceRule())
    assert out.tolist() == [True, False, True]


def test_within_scan_propagation_reaches_along_a_lateral_slope() -> None:
    # One scan line going down a lateral ramp from z = 0 to z = -0.12 in 1.3 cm steps;
    # the previous scan saw only the top part as traversable.
    y = np.arange(100) * 0.013
    cur = np.stack([np.full(100, 1.0), y, -0.12 * y / y[-1]], axis=1)
    prev = cur - [0.05, 0, 0]
    prev_trav = cur[:, 2] > -0.02
    out = classify_scan(cur, prev, prev_trav, AceRule())
    assert out.all()


def test_paper_rule_chain_of_nearest_neighbours_stays_unclassified_without_a_seed() -> None:
    # Three points 1 cm apart at z = 5 cm; the previous scan (traversable) 5 cm behind at
    # z = 4 cm. The literal rule's nearest neighbours are in-scan: the chain has no seed.
    cur = np.array([[0.05, 0.00, 0.05], [0.05, 0.01, 0.05], [0.05, 0.02, 0.05]])
    prev = cur - [0.05, 0, 0.01]
    out = classify_scan(cur, prev, np.ones(3, bool), AceRule(rule="paper"))
    assert not out.any()
    # One seed (a) at the end of the chain propagates along it.
    cur[0, 2] = 0.0
    cur[1, 2] = 0.01
    out = classify_scan(cur, prev, np.ones(3, bool), AceRule(rule="paper"))
    assert out[0] and out[1]


def test_curb_seen_across_the_scan_splits_sidewalk_from_street(sidewalk) -> None:
    share, _ = _run(_ace(), sidewalk[False])
    assert share["level"][0] >= 0.98
    assert share["obstacle"][0] == 0.0  # bench seat and car body
    # The street below the curb is not reachable until the scans reach the lowered curb
    # (x = 6, scanned from x = 3.2); after it, it is (reported separately, not scored).
    before, _ = _run(_ace(), [d for d in sidewalk[False] if d[0].x < 3.0])
    assert before["lower"][0] <= 0.01


def test_ramp_grows_traversable_scan_after_scan_and_head_on_curb_is_not(crossing) -> None:
    ace, _ = _run(_ace(), crossing[False])
    thr, _ = _run(_thr(), crossing[False])
    assert ace["ramp"][0] >= 0.98
    assert thr["ramp"][0] < 0.3  # static thresholds lose the ramp above 2 cm
    # Head-on curb faces beside the ramp (all traversable without the slope guard, which
    # z_diff alone cannot stop: the face climbs ~2 cm per scan).
    assert ace["face"][0] <= 0.01  # measured 0.000 (0.017 without the column test)
    unguarded = AceNeighboursParams(
        slope_max=math.inf, chord_slope_max=math.inf, history_slope=math.inf, column=0
    )
    plain, _ = _run(
        AceNeighbours(unguarded, StageContext(np.random.default_rng(0))), crossing[False]
    )
    assert plain["face"][0] >= 0.9
    assert ace["level"][0] >= 0.98


@pytest.mark.parametrize("shake", [False, True])
def test_street_below_a_curb_met_head_on_is_not_traversable(shake) -> None:
    """Driving at a curb down to the street: the scan line crosses it all at once, so the
    whole scan drops 12 cm. The common mode (the shaking's pitch moves a whole scan) took
    that for a pitch change and the street inherited "traversable" (measured 1.000 of its
    points, 0.996 with shaking) until common_max clipped it."""
    data = drive(drop_scene(), Pose2D(0, 0, 0), 3.0, Scanner(shake=shake), np.random.default_rng(3))
    share, _ = _run(_ace(), data)
    assert share["lower"][1] > 1000 and share["lower"][0] <= 0.01
    assert share["level"][0] >= 0.98
    unclipped = AceNeighbours(
        AceNeighboursParams(common_max=math.inf), StageContext(np.random.default_rng(0))
    )
    assert _run(unclipped, data)[0]["lower"][0] >= 0.9


@pytest.mark.parametrize("scene", ["crossing", "sidewalk"])
def test_shaking_ace_keeps_level_and_ramp_where_thresholds_fail(scene, crossing, sidewalk) -> None:
    data = {"crossing": crossing, "sidewalk": sidewalk}[scene][True]
    ace, _ = _run(_ace(), data)
    thr, _ = _run(_thr(), data)
    assert ace["level"][0] >= 0.98
    assert ace["ramp"][0] >= 0.95
    assert ace["face"][0] <= 0.01  # measured 0.000 in both scenes
    assert thr["level"][0] < 0.5
    assert thr["ramp"][0] < 0.5


def test_column_test_stops_curb_faces_under_shaking(sidewalk) -> None:
    # Sidewalk scene with shaking: the lateral curb's face points fall into the band of (a)
    # (measured 0.354 traversable without the column test, 0.000 with it).
    with_col, _ = _run(_ace(), sidewalk[True])
    no_col, _ = _run(
        AceNeighbours(AceNeighboursParams(column=0), StageContext(np.random.default_rng(0))),
        sidewalk[True],
    )
    assert with_col["face"][0] <= 0.01
    assert no_col["face"][0] >= 0.3
    assert with_col["level"][0] >= 0.98
    assert with_col["ramp"][0] >= 0.98


def test_grid_counts_hits_of_the_estimate(crossing) -> None:
    _, est = _run(_ace(), crossing[False][:20])
    g = est.grid
    assert g.observed.any()
    assert ((g.prob[g.observed] >= 0) & (g.prob[g.observed] <= 1)).all()
    assert (g.prob[~g.observed] == 0.5).all()
    # Points lie in observed cells.
    ok = ~np.isnan(est.points).any(axis=1)
    rc = g.world_to_cell(est.points[ok, :2])
    assert g.observed[rc[:, 0], rc[:, 1]].all()


def test_pose_estimate_is_used_for_the_map_frame(crossing) -> None:
    _, cloud, _ = crossing[False][0]
    est = _ace().update(cloud, Pose2D(10.0, 5.0, math.pi / 2))
    ok = ~np.isnan(est.points).any(axis=1)
    # Sensor looks along +x of the robot: with theta = 90 deg the points lie north.
    assert (est.points[ok, 1] > 6.0).all()
    assert np.abs(est.points[ok, 0] - 10.0).max() < 2.5


def test_one_scan_is_classified_quickly(crossing) -> None:
    # Not a benchmark (bench/bench_perception.py): a generous guard against regressions.
    rule = AceRule()
    scans = [d[1].points for d in crossing[False][30:40]]
    prev, prev_t = scans[0], classify_scan(scans[0], None, None, rule)
    t = time.perf_counter()
    for s in scans[1:]:
        prev_t = classify_scan(s, prev, prev_t, rule)
        prev = s
    assert (time.perf_counter() - t) / 9 < 0.02


def _turning_towards_a_wall(rule: AceRule, n_scans: int = 10) -> tuple[list[float], np.ndarray]:
    """Scans whose right 60 % sweeps up a wall (each beam's hit 7 mm higher every scan, as
    when the robot turns towards a facade) while the left 40 % stays on level ground;
    classified as the stage does (previous scan, history, height memory). Returns the
    common-mode changes and the last scan's classes of the ground beams."""
    y = np.arange(100) * 0.013
    wall = np.arange(100) >= 40
    memory, prev, older, offsets = HeightMemory(rule.column), None, [], []
    trav = None
    for t in range(n_scans):
        x = np.where(wall, 3.0, 2.0 + 0.01 * t)
        z = np.where(wall, 0.1 + 0.007 * t, 0.0)
        pts = np.stack([x, y, z], axis=1)
        old = older[-rule.history] if len(older) >= rule.history else None
        prev_pts, prev_trav = prev if prev is not None else (None, None)
        trav, off = classify_scan_offset(pts, prev_pts, prev_trav, rule, old, memory.stack())
        memory.push(pts, off)
        prev = (pts, trav)
        older.append(pts)
        offsets.append(off)
    return offsets[1:], trav[~wall]


def test_common_mode_ignores_beams_sweeping_up_a_wall() -> None:
    offsets, ground = _turning_towards_a_wall(AceRule())
    assert max(abs(o) for o in offsets) < 1e-3  # the ground beams did not move
    assert ground.all()
    # The all-beam median follows the wall; the memory accumulates it into faces on level
    # ground (the phantom obstacles mid-sidewalk on worlds/narrow.yaml).
    offsets, ground = _turning_towards_a_wall(AceRule(common_band=math.inf))
    assert min(offsets) > 0.006
    assert not ground.all()
