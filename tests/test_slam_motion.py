"""The odometry motion model and the update trigger."""

from __future__ import annotations

import math

import numpy as np
from ace_bt_plugins.slam.motion import Trigger, decompose, sample_motion
from hypothesis import given
from hypothesis import strategies as st

from ace_bt.geometry import Pose2D

finite = st.floats(-3.0, 3.0, allow_nan=False)


@given(finite, finite, st.floats(-3.1, 3.1))
def test_noise_free_sampling_reproduces_the_motion(dx, dy, dth):
    delta = Pose2D(dx, dy, dth)
    start = np.array([[1.0, -2.0, 0.7]])
    out = sample_motion(start, delta, (0, 0, 0, 0), np.random.default_rng(0))[0]
    want = Pose2D(1.0, -2.0, 0.7).compose(delta)
    assert math.isclose(out[0], want.x, abs_tol=1e-6)
    assert math.isclose(out[1], want.y, abs_tol=1e-6)
    assert math.isclose(math.cos(out[2] - want.theta), 1.0, abs_tol=1e-9)


def test_backward_motion_keeps_the_rotations_small():
    rot1, trans, rot2 = decompose(Pose2D(-0.5, 0.01, 0.0))
    assert trans < 0 and abs(rot1) < 0.05 and abs(rot2) < 0.05


def test_noise_scales_with_the_alphas_as_in_the_std_dev_form():
    rng = np.random.default_rng(1)
    poses = np.zeros((20000, 3))
    out = sample_motion(poses, Pose2D(1.0, 0.0, 0.0), (0.0, 0.0, 0.1, 0.0), rng)
    assert math.isclose(out[:, 0].std(), 0.1, rel_tol=0.05)  # σ_trans = α3 · δtrans
    out = sample_motion(poses, Pose2D(1.0, 0.0, 0.0), (0.0, 0.05, 0.0, 0.0), rng)
    assert math.isclose(out[:, 2].std(), math.sqrt(2) * 0.05, rel_tol=0.05)  # rot1 + rot2


def test_trigger_fires_on_distance_or_angle():
    t = Trigger(0.5, 0.3)
    t.observe(Pose2D(0, 0, 0))
    t.observe(Pose2D(0.3, 0, 0))
    assert not t.due
    t.observe(Pose2D(0.6, 0, 0))
    assert t.due
    t.reset()
    t.observe(Pose2D(0.6, 0, 0.31))
    assert t.due
