"""nearest_neighbour tracking: ids through a crossing, misses, false alarms, velocity, FOV."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ace_bt_plugins.tracking.nearest_neighbour import NearestNeighbour, NearestNeighbourParams
from hypothesis import given, settings
from hypothesis import strategies as st

from ace_bt.geometry import Pose2D
from ace_bt.messages import PersonDetections
from ace_bt.stages import StageContext, TrackingStage
from ace_bt.testing.toy_world import person_detections

FOV = 1.2  # rad


def tracker(**kw) -> NearestNeighbour:
    return NearestNeighbour(NearestNeighbourParams(**kw), StageContext(np.random.default_rng(0)))


def run(
    people,
    seconds: float,
    seed: int = 0,
    pose_at=lambda t: Pose2D(0.0, 0.0, 0.0),
    pan_at=lambda t: 0.0,
    miss_at=lambda t: 0.0,
    clutter: float = 0.0,
    trk: TrackingStage | None = None,
):
    """Control steps at 20 Hz, images at 10 Hz. ``people`` is a list of functions t → (x, y)
    in the map frame. Returns the tracker and a list of (t, truth (N, 2), tracks)."""
    rng = np.random.default_rng(seed)
    trk = trk or tracker()
    log = []
    for k in range(round(seconds / 0.05)):
        t = k * 0.05
        pose = pose_at(t)
        truth = np.array([p(t) for p in people]).reshape(-1, 2)
        det = None
        if k % 2 == 0:
            fa = None
            if clutter and rng.random() < clutter:
                r, b = rng.uniform(1.0, 12.0), rng.uniform(-FOV / 2, FOV / 2) + pan_at(t)
                fa = np.array([[r * math.cos(b), r * math.sin(b)]])  # robot frame, in view
            det = person_detections(
                truth, pose, t, rng, fov=FOV, head_pan=pan_at(t), miss=miss_at(t), false_alarms=fa
            )
        log.append((t, truth, trk.update(det, pose, t)))
    return trk, log


def nearest_id(tracks, xy) -> int | None:
    if not tracks:
        return None
    d = [math.hypot(tr.x - xy[0], tr.y - xy[1]) for tr in tracks]
    return tracks[int(np.argmin(d))].id if min(d) < 0.6 else None


def walker(x0, y0, vx, vy):
    return lambda t: (x0 + vx * t, y0 + vy * t)


def test_two_people_crossing_keep_their_ids() -> None:
    a = walker(6.0, -2.5, 0.45, 1.0)  # they pass 0.3 m apart at t = 3
    b = walker(8.7, -2.2, -0.45, 1.0)
    for seed in range(5):
        _, log = run([a, b], 6.0, seed=seed)
        _, truth0, tracks0 = log[30]  # 1.5 s: both confirmed, well apart
        ia, ib = nearest_id(tracks0, truth0[0]), nearest_id(tracks0, truth0[1])
        assert ia is not None and ib is not None and ia != ib
        for t, truth, tracks in log[30:]:
            assert nearest_id(tracks, truth[0]) in (ia, None), f"seed {seed}, t {t}"
            assert nearest_id(tracks, truth[1]) in (ib, None), f"seed {seed}, t {t}"
        _, truth, tracks = log[-1]
        assert nearest_id(tracks, truth[0]) == ia and nearest_id(tracks, truth[1]) == ib
        assert len(tracks) == 2


def test_missed_detections_do_not_kill_a_track() -> None:
    walk = walker(5.0, -1.0, 0.0, 0.4)
    _, log = run([walk], 5.0, miss_at=lambda t: 1.0 if 2.0 <= t < 3.0 else 0.3)
    ids = {tr.id for _, _, tracks in log[20:] for tr in tracks}
    assert ids == {1}
    assert all(len(tracks) == 1 for _, _, tracks in log[20:])
    _, truth, tracks = log[-1]
    assert math.hypot(tracks[0].x - truth[0, 0], tracks[0].y - truth[0, 1]) < 0.3


@pytest.mark.parametrize("seed", range(8))
def test_false_alarms_never_become_tracks(seed) -> None:
    _, log = run([], 20.0, clutter=0.3, seed=seed)  # 3 false alarms a second
    assert all(len(tracks) == 0 for _, _, tracks in log)


def test_a_false_alarm_among_people_does_not_steal_or_add_tracks() -> None:
    walk = walker(6.0, 0.0, -0.5, 0.0)
    _, log = run([walk], 8.0, clutter=0.3, seed=1)
    assert all(len(tracks) <= 1 for _, _, tracks in log)
    assert {tr.id for _, _, tracks in log for tr in tracks} == {1}


def test_velocity_estimate_is_close_to_truth() -> None:
    walk = walker(8.0, -2.0, -0.8, 0.6)
    _, log = run([walk], 4.0)
    tr = log[-1][2][0]
    assert math.hypot(tr.vx + 0.8, tr.vy - 0.6) < 0.15


def test_tracks_are_in_the_map_frame_while_the_robot_moves_and_turns() -> None:
    stand = walker(6.0, 2.0, 0.0, 0.0)

    def pose_at(t):  # drives forward while turning left, so the person stays in view
        return Pose2D(0.5 * t, 0.0, 0.15 * t)

    _, log = run([stand], 5.0, pose_at=pose_at)
    tr = log[-1][2][0]
    assert math.hypot(tr.x - 6.0, tr.y - 2.0) < 0.15
    assert math.hypot(tr.vx, tr.vy) < 0.2


def test_out_of_view_is_not_a_miss_but_unseen_in_view_is() -> None:
    walk = walker(6.0, 0.0, 0.0, 0.0)

    def pan_at(t):  # look away for 4 s (far longer than the 1.5 s timeout), then back
        return 1.5 if 2.0 <= t < 6.0 else 0.0

    _, log = run([walk], 8.0, pan_at=pan_at)
    assert all(len(tracks) == 1 for _, _, tracks in log[20:])
    assert {tr.id for _, _, tracks in log for tr in tracks} == {1}
    # in view but never detected again: gone after the timeout
    trk, log = run([walk], 3.0)
    _, log2 = run([walk], 3.0, miss_at=lambda t: 1.0, trk=_Shift(trk, 3.0))
    assert len(log2[10][2]) == 1  # 0.5 s later: still there
    assert len(log2[-1][2]) == 0  # 3 s later: dropped


class _Shift:
    """Feeds a tracker with times shifted by ``dt`` (to continue a run)."""

    def __init__(self, trk: NearestNeighbour, dt: float) -> None:
        self.trk, self.dt = trk, dt

    def update(self, det: PersonDetections | None, pose: Pose2D, stamp: float):
        if det is not None:
            det = PersonDetections(det.stamp + self.dt, det.positions, det.head_pan, det.fov)
        return self.trk.update(det, pose, stamp + self.dt)


def test_a_track_is_reported_after_n_hits() -> None:
    trk = tracker(confirm_hits=3)
    pose = Pose2D(0.0, 0.0, 0.0)
    for k in range(3):
        det = PersonDetections(0.1 * k, np.array([[5.0, 0.0]]), 0.0, FOV)
        out = trk.update(det, pose, 0.1 * k)
        assert len(out) == (1 if k == 2 else 0)


@pytest.mark.parametrize("n", [5, 10])
def test_many_people_keep_distinct_ids(n) -> None:
    rng = np.random.default_rng(n)
    lanes = np.linspace(-2.0, 2.0, n)  # at least 0.44 m apart
    people = [walker(rng.uniform(5, 12), y, rng.uniform(-0.5, 0.5), 0.0) for y in lanes]
    _, log = run(people, 3.0)
    tracks = log[-1][2]
    ids = [nearest_id(tracks, xy) for xy in log[-1][1]]
    assert None not in ids and len(set(ids)) == n


point = st.tuples(st.floats(0.5, 14.0), st.floats(-4.0, 4.0))


@settings(max_examples=40, deadline=None)
@given(frames=st.lists(st.one_of(st.none(), st.lists(point, max_size=6)), max_size=40))
def test_ids_are_unique_and_never_reused(frames) -> None:
    trk = tracker()
    seen: set[int] = set()
    alive_before: set[int] = set()
    for k, frame in enumerate(frames):
        det = None
        if frame is not None:
            det = PersonDetections(0.05 * k, np.array(frame).reshape(-1, 2), 0.0, FOV)
        out = trk.update(det, Pose2D(0.1 * k, 0.0, 0.0), 0.05 * k)
        ids = [tr.id for tr in out]
        assert len(ids) == len(set(ids))
        assert all(i in alive_before or i not in seen for i in ids)  # no resurrection
        seen |= set(ids)
        alive_before = set(ids)
        assert all(np.isfinite([tr.x, tr.y, tr.vx, tr.vy]).all() for tr in out)


def test_check_plugin() -> None:
    import ace_bt_plugins.tracking.nearest_neighbour as module

    from ace_bt.testing import check_plugin

    assert check_plugin(module)
