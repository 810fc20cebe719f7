"""The mission's memory of the people it asked (ace_bt.mission.memory): a person who walks on
and is tracked again under a new track id is the same person (same_person, observe), so the
mission never asks them twice; someone elsewhere, or seen long after, is someone else."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ace_bt.behaviours.mission import candidates
from ace_bt.geometry import Pose2D
from ace_bt.messages import Track
from ace_bt.mission import IntersectionMatcher, RouteGraph
from ace_bt.mission.memory import SAME_PERSON_GATE, MissionMemory, Sighting, same_person

GATE = SAME_PERSON_GATE
heading = st.floats(-math.pi, math.pi)
speed = st.floats(0.8, 1.3)  # how fast people walk in generated cities (walks away at 1.3)
unit = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))


def walker(h: float, v: float) -> Sighting:
    """A person last detected at t = 10 s at (3, 2), walking at ``v`` along ``h``."""
    return Sighting(3.0, 2.0, v * math.cos(h), v * math.sin(h), 10.0)


def at(seen: Sighting, dt: float, dx: float = 0.0, dy: float = 0.0) -> Track:
    """A new track where ``seen`` walked on to ``dt`` later, off by (dx, dy)."""
    return Track(9, seen.x + seen.vx * dt + dx, seen.y + seen.vy * dt + dy, 0.0, 0.0, 10.0 + dt)


@settings(max_examples=200, deadline=None)
@given(
    h=heading,
    v=speed,
    dt=st.floats(0.2, 13.0),
    pos=unit,
    vel=unit,
)
def test_a_walker_tracked_again_on_their_line_is_the_same_person(h, v, dt, pos, vel):
    # errors the size of the tracker's (ace_bt.mission.memory.same_person): the velocity it
    # had for them off by up to 0.14 m/s, the new track up to 0.28 m from where they are
    seen = walker(h, v)
    err_v = (0.1 * vel[0], 0.1 * vel[1])
    true = Sighting(seen.x, seen.y, seen.vx + err_v[0], seen.vy + err_v[1], seen.stamp)
    track = at(true, dt, 0.2 * pos[0], 0.2 * pos[1])
    assert same_person(seen, track, born=10.0 + dt, now=10.0 + dt)


@settings(max_examples=200, deadline=None)
@given(
    h=heading,
    v=speed,
    dt=st.floats(0.0, 20.0),
    along=st.floats(0.0, 1.0),
    far=st.floats(0.01, 10.0),
)
def test_someone_beside_their_way_beyond_the_gate_is_someone_else(h, v, dt, along, far):
    seen = walker(h, v)
    r = min(GATE.radius + GATE.growth * dt, GATE.max_radius) + far
    side = at(seen, along * dt, -r * math.sin(h), r * math.cos(h))  # off the way, to the left
    assert not same_person(seen, side, born=10.0 + dt, now=10.0 + dt)
    ahead = at(seen, dt, r * math.cos(h), r * math.sin(h))  # further on than they could be
    assert not same_person(seen, ahead, born=10.0 + dt, now=10.0 + dt)


@settings(max_examples=100, deadline=None)
@given(h=heading, v=speed, dt=st.floats(0.5, 20.0), stop=st.floats(0.0, 1.0), pos=unit)
def test_a_walker_who_stopped_on_their_way_is_the_same_person(h, v, dt, stop, pos):
    # they walked on for a while (stop * dt), then stood: at the end of their walk, or waiting
    seen = walker(h, v)
    track = at(seen, stop * dt, 0.2 * pos[0], 0.2 * pos[1])
    assert same_person(seen, track, born=10.0 + dt, now=10.0 + dt)


@settings(max_examples=100, deadline=None)
@given(h=heading, v=speed, dt=st.floats(0.0, 20.0), back=st.floats(0.01, 10.0))
def test_someone_on_the_way_they_came_from_is_someone_else(h, v, dt, back):
    seen = walker(h, v)
    r = min(GATE.radius + GATE.growth * dt, GATE.max_radius) + back
    track = Track(9, seen.x - r * math.cos(h), seen.y - r * math.sin(h), 0.0, 0.0, 10.0 + dt)
    assert not same_person(seen, track, born=10.0 + dt, now=10.0 + dt)


@settings(deadline=None)
@given(h=heading, v=speed, dt=st.floats(20.01, 600.0))
def test_long_after_nobody_is_taken_for_them(h, v, dt):
    seen = walker(h, v)
    assert not same_person(seen, at(seen, dt), born=10.0 + dt, now=10.0 + dt)


@pytest.mark.parametrize("born", [5.0, 10.0])
def test_a_track_seen_together_with_theirs_is_another_person(born):
    # first reported before (or in the same image as) their own track's last detection
    seen = walker(0.0, 1.0)
    assert not same_person(seen, at(seen, 0.5), born=born, now=10.5)
    assert same_person(seen, at(seen, 0.5), born=10.1, now=10.5)


def test_the_gate_grows_with_time_since_last_seen_and_is_bounded():
    seen = walker(0.0, 1.0)

    def side(dt: float, d: float) -> Track:  # d metres beside the line, dt later
        return at(seen, dt, 0.0, d)

    assert same_person(seen, side(0.1, 0.5), 10.1, 10.1)
    assert not same_person(seen, side(0.1, 0.6), 10.1, 10.1)
    assert same_person(seen, side(3.0, 1.9), 13.0, 13.0)
    assert same_person(seen, side(10.0, 2.9), 20.0, 20.0)
    assert not same_person(seen, side(10.0, 3.1), 20.0, 20.0)


# ============================================================ MissionMemory.observe ==


def test_observe_keeps_a_walker_from_being_asked_again_under_a_new_id():
    """anna (track 1) said "I don't know" and walks on east at 1 m/s, tracked; at t = 3 s she
    passes behind something and her track ends; at t = 5 s the tracker reports her again as
    track 4, 2 m on. bob (track 2) stood 1.5 m from her all along; carl (track 5) appears
    elsewhere at t = 5 s."""
    mem = MissionMemory(IntersectionMatcher(RouteGraph()))
    here = Pose2D(0.0, 0.0, 0.0)
    bob = Track(2, 2.0, 1.5, 0.0, 0.0, 0.0)
    anna = Track(1, 2.0, 0.0, 0.0, 0.0, 0.0)
    mem.observe((anna, bob), 0.0)
    mem.addressed(1, anna)  # asked while she stood talking
    mem.told.add(1)  # (say she had told the way: that is kept too)
    for k in range(1, 31):  # she walks on, tracked
        t = k / 10
        anna = Track(1, 2.0 + 1.0 * max(0.0, t - 1.0), 0.0, 1.0 if t > 1.2 else 0.5, 0.0, t)
        bob = Track(2, 2.0, 1.5, 0.0, 0.0, t)
        assert mem.observe((anna, bob), t) == []
    assert mem.sightings[1] == Sighting(4.0, 0.0, 1.0, 0.0, 3.0)
    assert mem.observe((bob,), 4.0) == []  # her track ended
    again = Track(4, 6.1, 0.1, 0.2, 0.0, 5.0)  # confirmed at t = 5 s, where she walked to
    carl = Track(5, 4.0, -3.0, 0.0, 0.0, 5.0)
    assert mem.observe((again, bob, carl), 5.0) == [(4, 1)]
    assert {4, 1} <= mem.asked and 4 in mem.told
    assert 4 in mem.sightings and 1 not in mem.sightings
    assert candidates([again, bob, carl], here, mem, 15.0) == [bob, carl]
    # and she is followed on under track 4: a third id further on is still her
    later = Track(6, 9.0, 0.1, 1.0, 0.0, 8.0)
    mem.observe((Track(4, 7.0, 0.0, 1.0, 0.0, 6.0), bob), 6.0)
    assert mem.observe((later, bob), 8.0) == [(6, 4)]


def test_a_leader_tracked_again_under_a_new_id_is_still_the_leader():
    """The leader (track 2) walks on past the far ramp, leaves the tracker for a moment and
    comes back as track 3: the crossing follows track 3 (munich_mini mission, seed 0: the
    robot lost its leader 3 s later and its recovery stood 30 s, stuck)."""
    mem = MissionMemory(IntersectionMatcher(RouteGraph()))
    leader = Track(2, 2.0, 0.0, 1.0, 0.0, 0.0)
    mem.observe((leader,), 0.0)
    mem.addressed(2, leader)
    mem.leader = 2
    assert mem.observe((), 1.0) == []  # out of sight
    assert mem.observe((Track(3, 3.1, 0.0, 1.0, 0.0, 1.5),), 1.5) == [(3, 2)]
    assert mem.leader == 3


def test_a_lost_sighting_is_forgotten_after_the_expiry():
    mem = MissionMemory(IntersectionMatcher(RouteGraph()))
    anna = Track(1, 2.0, 0.0, 1.0, 0.0, 0.0)
    mem.observe((anna,), 0.0)
    mem.addressed(1, anna)
    mem.observe((), 10.0)
    assert 1 in mem.sightings
    mem.observe((), 20.5)
    assert mem.sightings == {}


def test_the_trail_leads_back_the_way_the_robot_drove():
    """Round a corner: 6 m north, then 6 m east. Four metres back from the end is on the
    way east; eight metres back lies up the first leg, not on the straight line to it."""
    from ace_bt.mission import IntersectionMatcher, RouteGraph
    from ace_bt.mission.memory import MissionMemory

    mem = MissionMemory(IntersectionMatcher(RouteGraph()))
    for k in range(13):
        mem.drove(0.0, k * 0.5)
    for k in range(1, 13):
        mem.drove(k * 0.5, 6.0)
    mem.drove(6.1, 6.0)  # under TRAIL_STEP from the newest point: not a new one
    assert mem.trail[-1] == (6.0, 6.0) and len(mem.trail) == 25
    assert mem.trail_back(6.0, 6.0, 4.0) == pytest.approx((2.0, 6.0))
    assert mem.trail_back(6.0, 6.0, 8.0) == pytest.approx((0.0, 4.0))
    assert mem.trail_back(6.0, 6.0, 30.0) is None  # longer than the trail
