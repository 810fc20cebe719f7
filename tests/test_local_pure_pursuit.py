"""pure_pursuit: tracks curved paths closely within the limits, stops at the goal, and is
naive about obstacles (it is the baseline)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ace_bt_plugins.local.path_follow import lookahead
from ace_bt_plugins.local.pure_pursuit import PurePursuit, PurePursuitParams

from ace_bt.geometry import Pose2D
from ace_bt.messages import Path
from ace_bt.stages import LocalStage, StageContext
from ace_bt.testing import toy_world as tw


def s_curve() -> np.ndarray:
    """Straight, a left quarter circle of radius 4 m, a right one of radius 3 m, straight."""
    a = np.linspace(0.0, math.pi / 2, 40)
    left = np.stack([5.0 + 4.0 * np.sin(a), 4.0 - 4.0 * np.cos(a)], axis=1)
    right = np.stack([12.0 - 3.0 * np.cos(a), 4.0 + 3.0 * np.sin(a)], axis=1)
    return np.concatenate([[[0.0, 0.0]], left, right[1:], [[16.0, 7.0]]])


def follow(local: LocalStage, wp: np.ndarray, steps: int = 1200):
    path = Path(0.0, wp)
    pose, v, w = Pose2D(0.0, 0.0, 0.0), 0.0, 0.0
    vs, ws, xte = [0.0], [0.0], []
    for k in range(steps):
        v, w = local.command(pose, (v, w), path, None, (), k * 0.05)
        vs.append(v)
        ws.append(w)
        pose = tw.unicycle_step(pose, v, w, 0.05)
        xte.append(lookahead(wp, np.array([pose.x, pose.y]), 0.0).cross_track)
        if v == 0.0 and math.hypot(pose.x - wp[-1, 0], pose.y - wp[-1, 1]) < 0.25:
            break
    return pose, np.array(vs), np.array(ws), np.array(xte)


def test_tracks_a_curved_path_within_a_small_cross_track_error() -> None:
    wp = s_curve()
    pp = PurePursuit(PurePursuitParams(), StageContext(np.random.default_rng(0)))
    pose, vs, ws, xte = follow(pp, wp)
    assert math.hypot(pose.x - wp[-1, 0], pose.y - wp[-1, 1]) < 0.25 and vs[-1] == 0.0
    assert xte.max() < 0.12
    assert xte.mean() < 0.03
    assert np.abs(np.diff(vs)).max() <= 0.5 * 0.05 + 1e-9
    assert np.abs(np.diff(ws)).max() <= 1.0 * 0.05 + 1e-9
    assert vs.max() <= 1.0 and np.abs(ws).max() <= 1.0
    assert vs.max() > 0.9  # it does go at cruise speed on the straights


def test_turns_in_place_towards_a_path_behind() -> None:
    pp = PurePursuit(PurePursuitParams(), StageContext(np.random.default_rng(0)))
    v, w = pp.command(Pose2D(0, 0, 0), (0.0, 0.0), Path(0.0, np.array([[-3.0, 0.1]])), None, (), 0)
    assert v == 0.0 and w > 0.0


def test_ignores_obstacles() -> None:
    def fresh():
        return PurePursuit(PurePursuitParams(), StageContext(np.random.default_rng(0)))

    path = Path(0.0, np.array([[0.0, 0.0], [5.0, 0.0]]))
    wall = tw.laser_scan(Pose2D(0, 0, 0), np.array([[0.6, -2, 0.6, 2]]), np.zeros((0, 3)), 0.0)
    assert fresh().command(Pose2D(0, 0, 0), (0.5, 0.0), path, wall, (), 0.0) == pytest.approx(
        fresh().command(Pose2D(0, 0, 0), (0.5, 0.0), path, None, (), 0.0)
    )


@pytest.mark.parametrize("module", ["dynamic_window", "pure_pursuit"])
def test_check_plugin(module) -> None:
    import importlib

    from ace_bt.testing import check_plugin

    assert check_plugin(importlib.import_module(f"ace_bt_plugins.local.{module}"))


def test_a_sharp_corner_with_noisy_odometry_speeds_is_taken_cleanly() -> None:
    """The odometry's speeds carry SPEC's per-step noise (about 0.05 m/s and rad/s), as much
    as one step's acceleration limit, and the command takes effect a step later. Stepping
    from the measured speeds turned the noise into a random walk of the command: 1.7-3.2 m
    of cross-track error after this corner (and a bench hit on the default world's course).
    Stepping from the last command while the odometry agrees keeps it near the ideal 0.22 m."""
    corner = np.array([[0.0, 0.0], [10.0, 0.0], [9.75, -28.6]])  # a 99° right turn
    for seed in range(3):
        rng = np.random.default_rng(seed)
        pp = PurePursuit(PurePursuitParams(), StageContext(rng=np.random.default_rng(0)))
        pose, v, w, pending, worst = Pose2D(0.0, 0.0, 0.0), 0.0, 0.0, (0.0, 0.0), 0.0
        for k in range(1500):
            measured = (v + rng.normal(0.0, 0.05), w + rng.normal(0.0, 0.05 + 0.05 * abs(w)))
            applied, pending = pending, pp.command(pose, measured, Path(0.0, corner), None, (),
                                                   k * 0.05)  # fmt: skip
            v += float(np.clip(applied[0] - v, -0.025, 0.025))  # the robot's own ramp
            w += float(np.clip(applied[1] - w, -0.05, 0.05))
            pose = tw.unicycle_step(pose, v, w, 0.05)
            worst = max(worst, lookahead(corner, np.array([pose.x, pose.y]), 0.0).cross_track)
            if math.hypot(pose.x - corner[-1, 0], pose.y - corner[-1, 1]) < 0.3:
                break
        assert math.hypot(pose.x - corner[-1, 0], pose.y - corner[-1, 1]) < 0.3
        assert worst < 0.35
