"""The simulator's crossing bookkeeping (SPEC "The mission tree"): a crossing is led only while
its leader is within 3 m ahead on the same crossing, carriageway_unled_s, a person leads at most
once, and interactions count distinct people who heard a request for help."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ace_bt.messages import Question, ReplyKind, Utterance, VelocityCommand
from ace_bt.paths import default_file
from ace_bt.sim import Simulator, load_world
from ace_bt.sim.hri import LED_GAP_M
from ace_bt.sim.pedestrians import CrowdParams, Pedestrian
from ace_bt.sim.simulator import SimParams
from ace_bt.yamlio import load_yaml

TINY = default_file("worlds", "tiny.yaml")
STOP = VelocityCommand(0.0, 0.0)


def tiny(start=(15.2, 13.7, 90.0), pedestrians=None):
    """tiny.yaml with the robot at ``start`` (anna stands at (15.2, 15), 0.65 m ahead); the
    crossing runs north over the west arm at x = 13.5 (ramp feet at y = 16 and y = 24)."""
    doc = load_yaml(TINY)
    doc["robot"]["start"] = list(start)
    if pedestrians is not None:
        doc["pedestrians"] = pedestrians
    return load_world(doc, source=str(TINY))


def say(sim, question, seconds=0.8, **kw):
    sim.say(Utterance(sim.time, question, "Cafe", **kw))
    return [r for _ in range(int(seconds / sim.dt)) for r in sim.step(STOP).replies]


def heading_for(sim, xy, v_max=0.8, keep=1.2):
    """A command towards ``xy`` that stops ``keep`` metres (centre to centre) short of it."""
    pose = sim.true_pose_world()
    d = np.asarray(xy) - np.array([pose.x, pose.y])
    dist = float(np.hypot(*d))
    err = math.remainder(math.atan2(d[1], d[0]) - pose.theta, 2 * math.pi)
    v = 0.0 if dist < keep or abs(err) > 0.6 else min(v_max, dist - keep)
    return VelocityCommand(v, max(-1.0, min(1.0, 2.0 * err)))


def follow(sim, ped, pause=None, limit=1400):
    """Follow ``ped`` 1.2 m behind until the robot stands beyond the far ramp; ``pause``:
    (y, seconds) stop that long once the robot has passed y."""
    paused = 0.0
    for _ in range(limit):
        y = sim.true_pose_world().y
        if pause is not None and y > pause[0] and paused < pause[1]:
            sim.step(STOP)
            paused += sim.dt
            continue
        sim.step(heading_for(sim, ped.xy))
        if ped.state != "leading" and sim.true_pose_world().y > 25.3:  # past the ramp
            return
    raise AssertionError("the robot did not reach the far side")


def drive_to(sim, xy, v=0.8, limit=1200):
    for _ in range(limit):
        pose = sim.true_pose_world()
        if math.hypot(xy[0] - pose.x, xy[1] - pose.y) < 0.2:
            return
        sim.step(heading_for(sim, xy, v_max=v, keep=0.0))
    raise AssertionError(f"did not reach {xy}")


def events(sim, kind):
    return [e for e in sim.drain_events() if e["event"] == kind]


def test_a_crossing_followed_closely_is_led_and_never_unled():
    sim = Simulator(tiny(), 2)
    (r,) = say(sim, Question.CROSS_STREET, 1.0)
    assert r.kind == ReplyKind.YES
    follow(sim, sim.crowd.peds[0])
    stats = sim.stats()
    assert (stats["crossings"], stats["crossings_led"]) == (1, 1)
    assert stats["carriageway_unled_s"] == 0.0
    (done,) = events(sim, "crossing_completed")
    assert done["led"] and done["unled_s"] == 0.0


def test_a_crossing_alone_is_unled_for_every_second_on_the_carriageway():
    sim = Simulator(tiny(start=(13.5, 13.6, 90.0)), 1)
    drive_to(sim, (13.5, 16.0), v=0.5)  # down the ramp: not carriageway yet
    assert sim.stats()["carriageway_unled_s"] == 0.0
    t0 = sim.time
    drive_to(sim, (13.5, 24.0), v=0.5)  # the crosswalk: 8 m at 0.5 m/s
    on_street = sim.time - t0
    drive_to(sim, (13.5, 26.0), v=0.5)
    stats = sim.stats()
    assert (stats["crossings"], stats["crossings_led"]) == (1, 0)
    assert abs(stats["carriageway_unled_s"] - on_street) < 1.0
    kinds = [e["event"] for e in sim.drain_events()]
    assert kinds.count("carriageway_unled") == 1 and "crossing_completed" in kinds


def test_a_leader_waits_with_a_margin_inside_the_led_gap():
    # the robot stops mid-crossing for 6 s; anna walks on until the gap exceeds
    # lead_max_gap (2 m), then waits: she never gets 3 m ahead, every step stays led
    # (waiting only beyond 3 m, a robot a step behind her was unled every other step)
    assert CrowdParams().lead_max_gap <= LED_GAP_M - 0.5
    sim = Simulator(tiny(), 2)
    (r,) = say(sim, Question.CROSS_STREET, 1.0)
    assert r.kind == ReplyKind.YES
    anna = sim.crowd.peds[0]
    gaps = []
    paused = 0.0
    for _ in range(1400):
        pose = sim.true_pose_world()
        if pose.y > 18.0 and paused < 6.0:
            sim.step(STOP)
            paused += sim.dt
            gaps.append(float(np.hypot(*(anna.xy - (pose.x, pose.y)))))
            continue
        sim.step(heading_for(sim, anna.xy))
        if anna.state != "leading" and sim.true_pose_world().y > 25.3:
            break
    edge = sim.hri.robot_radius + sim.params.crowd.radius
    assert max(gaps) - edge < CrowdParams().lead_max_gap + 0.1  # she waited for the robot
    stats = sim.stats()
    assert (stats["crossings"], stats["crossings_led"]) == (1, 1)
    assert stats["carriageway_unled_s"] == 0.0


def test_a_leader_more_than_3_m_ahead_does_not_lead():
    # a leader who waits only beyond 3.5 m: the robot stops mid-crossing; anna walks on until
    # the gap exceeds 3 m (unled from then on), then waits
    params = SimParams(crowd=dataclasses.replace(CrowdParams(), lead_max_gap=3.5))
    sim = Simulator(tiny(), 2, params=params)
    (r,) = say(sim, Question.CROSS_STREET, 1.0)
    assert r.kind == ReplyKind.YES
    follow(sim, sim.crowd.peds[0], pause=(18.0, 6.0))
    stats = sim.stats()
    assert (stats["crossings"], stats["crossings_led"]) == (1, 0)
    assert 1.0 < stats["carriageway_unled_s"] < 6.0
    (done,) = events(sim, "crossing_completed")
    assert not done["led"] and done["unled_s"] == round(stats["carriageway_unled_s"], 3)


def test_leader_ahead_needs_the_same_crossing_ahead_and_near():
    sim = Simulator(tiny(), 2)
    say(sim, Question.CROSS_STREET, 1.0)
    anna = sim.crowd.peds[0]
    (crossing,) = sim.crossings_geom
    hri = sim.hri
    anna.body.position = (13.5, 20.0)
    edge = hri.robot_radius + sim.params.crowd.radius
    behind = np.array([13.5, 20.0 - edge - LED_GAP_M + 0.1])
    assert hri.leader_ahead(behind, crossing) is anna
    assert hri.leader_ahead(behind - (0.0, 0.3), crossing) is None  # too far behind her
    assert hri.leader_ahead(np.array([13.5, 22.0]), crossing) is None  # she is behind
    other = type(crossing)((0, 0), (0, 1), (0, 5), (0, 6))
    assert hri.leader_ahead(behind, other) is None  # another crossing


def led_across() -> tuple[Simulator, Pedestrian]:
    """tiny, seed 2: anna agrees to lead the robot across and does, the robot following her
    to the far side (she then waits there)."""
    sim = Simulator(tiny(), 2)
    (r,) = say(sim, Question.CROSS_STREET, 1.0)
    assert r.kind == ReplyKind.YES
    anna = sim.crowd.peds[0]
    follow(sim, anna)
    return sim, anna


def test_a_person_leads_at_most_once():
    sim, anna = led_across()
    for _ in range(60):  # face her, stopped, within hearing distance
        sim.step(heading_for(sim, anna.xy, keep=1.3))
    for _ in range(20):
        sim.step(STOP)
    (r,) = say(sim, Question.CROSS_STREET, 1.0)  # back across: she led once already
    assert r.kind == ReplyKind.REFUSE
    assert anna.state != "leading"


def test_interactions_count_distinct_people_who_heard_a_request_for_help():
    peds = [
        {"id": "kim", "at": [15.2, 15.0], "knows": True},
        {"id": "lee", "at": [13.9, 13.7], "knows": True},  # west of the robot
    ]
    sim = Simulator(tiny(pedestrians=peds), 1)
    say(sim, Question.DIRECTION)  # not a request for help
    assert sim.stats()["interactions"] == 0
    (r,) = say(sim, Question.HELP)
    assert r.kind == ReplyKind.YES
    say(sim, Question.THANKS)
    say(sim, Question.HELP)  # kim again: still one person
    assert sim.stats()["interactions"] == 1
    for _ in range(200):  # turn to face lee (west)
        pose = sim.true_pose_world()
        err = math.remainder(math.pi - pose.theta, 2 * math.pi)
        if abs(err) < 0.02 and abs(sim._speed[1]) < 0.01:
            break
        sim.step(VelocityCommand(0.0, max(-0.8, min(0.8, 2.0 * err))))
    for _ in range(10):
        sim.step(STOP)
    (r,) = say(sim, Question.HELP)
    assert r.kind == ReplyKind.YES
    assert sim.stats()["interactions"] == 2
    heard = [e["pedestrian"] for e in sim.drain_events() if e["event"] == "pedestrian_heard"]
    assert set(heard) == {"kim", "lee"}


def far_ramp_exit_is_clear(sim, ped) -> bool:
    """Nobody within 1.2 m (centre to centre) of the way 0-3 m on from the far ramp's top
    (the crossing runs north at x = 13.5; the far ramp's top is at y = 25)."""
    way = np.stack([np.full(13, 13.5), np.linspace(25.0, 28.0, 13)], axis=1)
    return bool(np.hypot(*(way - ped.xy).T).min() > 1.2)


def test_a_leader_who_is_thanked_walks_off_out_of_the_robots_way():
    """Before: she stood for good where the lead ended, 1.5 m beyond the far ramp's top, in
    the middle of the robot's way off it (a robot on the ramp's top, the carriageway either
    side, had no way on: munich_mini's mission, seed 3)."""
    sim, anna = led_across()
    assert anna.state == "waiting" and not far_ramp_exit_is_clear(sim, anna)
    for _ in range(int(0.5 / sim.dt)):  # heard only once the robot has stopped
        sim.step(STOP)
    say(sim, Question.THANKS, 0.2)
    kinds = [e["event"] for e in sim.drain_events()]
    assert "pedestrian_thanked" in kinds
    for _ in range(int(8.0 / sim.dt)):
        sim.step(STOP)
    assert anna.state in ("leaving", "idle") and far_ramp_exit_is_clear(sim, anna)
    assert anna.xy[1] > 24.5, "she stays on this side"
    assert sim.ground.is_carriageway(anna.xy[None, :])[0] == False  # noqa: E712


def test_a_leader_not_thanked_walks_off_once_the_robot_has_stood_near_for_a_while():
    sim, anna = led_across()
    for _ in range(int(12.0 / sim.dt)):  # near, 5 s of waiting, then a few seconds' walk
        sim.step(STOP)
    assert far_ramp_exit_is_clear(sim, anna)
    assert any(e["event"] == "pedestrian_walked_on" for e in sim.drain_events())
