"""The geometry of passing a standing person (issue 14, item 4): where a person steps aside
for "excuse me" (ace_bt.sim.pedestrians.step_aside_target), and the gap the robot keeps
where the sidewalk beside them is narrow (ace_bt.passing)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ace_bt.passing import PassParams, person_gap, side_room
from ace_bt.sim.pedestrians import step_aside_target

RES = 0.05  # step_aside_target's default lattice


def strip(angle: float, lo: float, hi: float):
    """A standable band lo <= lateral <= hi across a sidewalk running along ``angle``."""
    lateral = np.array([-math.sin(angle), math.cos(angle)])

    def standable(pts: np.ndarray) -> np.ndarray:
        lat = np.asarray(pts, dtype=float).reshape(-1, 2) @ lateral
        return (lat >= lo) & (lat <= hi)

    return standable, lateral


def room(xy: np.ndarray, direction: np.ndarray, lateral: np.ndarray, lo: float, hi: float):
    """How far from xy along ``direction`` the band reaches (capped at the 2 m probe)."""
    k = float(direction @ lateral)
    l0 = float(xy @ lateral)
    if abs(k) < 1e-12:
        return 2.0
    return min(2.0, ((hi if k > 0 else lo) - l0) / k)


@settings(max_examples=300, deadline=None)
@given(
    angle=st.floats(-math.pi, math.pi),
    width=st.floats(0.3, 4.0),
    where=st.floats(0.0, 1.0),
    along=st.floats(-5.0, 5.0),
    approach=st.floats(-math.pi, math.pi),
    distance=st.floats(0.8, 4.0),
)
def test_step_aside_stays_on_the_sidewalk_and_goes_to_the_roomier_side(
    angle, width, where, along, approach, distance
):
    standable, lateral = strip(angle, 0.0, width)
    axis = np.array([math.cos(angle), math.sin(angle)])
    xy = along * axis + where * width * lateral
    robot = xy - distance * np.array([math.cos(approach), math.sin(approach)])
    to = step_aside_target(xy, robot, standable)
    u = (xy - robot) / distance
    left = np.array([-u[1], u[0]])
    rooms = {1.0: room(xy, left, lateral, 0.0, width), -1.0: room(xy, -left, lateral, 0.0, width)}
    if to is None:
        assert max(rooms.values()) < 0.1 + RES, rooms
        return
    step = np.asarray(to) - xy
    assert float(np.hypot(*step)) <= 0.6 + 1e-9, "at most 0.6 m aside"
    assert abs(float(step @ u)) < 1e-9, "across the robot's way, not towards or away from it"
    way = np.linspace(0.0, 1.0, 25)[1:, None] * step[None, :]  # the way there (from beside
    assert standable(xy[None, :] + way).all()  # their own spot, which is theirs already)
    side = 1.0 if float(step @ left) > 0 else -1.0
    assert rooms[side] >= rooms[-side] - RES, "towards the side with more room"
    assert float(np.hypot(*step)) >= min(0.6, rooms[side]) - RES - 1e-9, "as far as it may"


def test_a_person_by_the_wall_steps_towards_the_open_side():
    standable, _ = strip(0.0, 2.35, 4.65)  # a 3 m sidewalk less 0.35 m either side
    to = step_aside_target(np.array([18.0, 4.3]), np.array([16.7, 4.3]), standable)
    assert to is not None and to[1] == 4.3 - 0.6 and abs(to[0] - 18.0) < 1e-12


def test_no_room_no_step():
    standable, _ = strip(0.0, 3.45, 3.55)
    assert step_aside_target(np.array([18.0, 3.5]), np.array([16.7, 3.5]), standable) is None
    assert (
        step_aside_target(np.array([1.0, 1.0]), np.array([1.0, 1.0]), lambda p: p[:, 0] > 0) is None
    )


def sidewalk_points(width: float, person_y: float, spacing: float = 0.1) -> np.ndarray:
    """Obstacle points along both edges of a sidewalk y in [0, width], x in [-5, 5]."""
    x = np.arange(-5.0, 5.0, spacing)
    return np.concatenate(
        [np.stack([x, np.zeros_like(x)], 1), np.stack([x, np.full_like(x, width)], 1)]
    )


def test_side_room_measures_across_the_way_and_skips_the_persons_legs():
    pts = sidewalk_points(3.0, 1.5)
    legs = np.array([[0.1, 1.4], [-0.1, 1.6]])
    left, right = side_room(np.vstack([pts, legs]), np.array([0.0, 1.5]), np.array([1.0, 0.0]),
                            PassParams())  # fmt: skip
    assert math.isclose(left, 1.5) and math.isclose(right, 1.5)
    # seen from a robot approaching along the other direction, left and right swap
    left, right = side_room(pts, np.array([0.0, 1.0]), np.array([-1.0, 0.0]), PassParams())
    assert math.isclose(left, 1.0) and math.isclose(right, 2.0)


@settings(max_examples=200, deadline=None)
@given(width=st.floats(1.5, 8.0), where=st.floats(0.3, 0.7))
def test_the_gap_shrinks_with_the_width_down_to_the_contact_free_minimum(width, where):
    p = PassParams()
    y = where * width
    assume(y > p.inner and width - y > p.inner)
    gap = person_gap(sidewalk_points(width, y), np.array([0.0, y]), np.array([1.0, 0.0]), p)
    assert p.min_gap <= gap <= p.comfort_gap
    wider = max(y, width - y)
    need = p.person_radius + 2 * p.robot_radius + p.side_margin
    if gap > p.min_gap:  # the robot, its margin and the gap fit on the roomier side
        assert wider >= need + gap - 1e-9
    if wider >= need + p.comfort_gap:
        assert gap == p.comfort_gap
    # more room never means a smaller gap
    more = person_gap(sidewalk_points(width + 0.5, y), np.array([0.0, y]), np.array([1.0, 0.0]), p)
    assert more >= gap - 1e-12


def test_a_3m_sidewalk_with_a_person_in_the_middle_leaves_a_fifth_of_a_metre():
    gap = person_gap(sidewalk_points(3.0, 1.5), np.array([0.0, 1.5]), np.array([1.0, 0.0]),
                     PassParams(side_margin=0.2))  # fmt: skip
    assert math.isclose(gap, 1.5 - 0.25 - 0.8 - 0.2)
    open_square = person_gap(np.zeros((0, 2)), np.array([0.0, 1.5]), np.array([1.0, 0.0]),
                             PassParams())  # fmt: skip
    assert open_square == PassParams().comfort_gap
