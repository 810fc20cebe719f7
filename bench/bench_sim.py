"""Benchmark: one simulated second of the default world (20 control steps, LMS200 at 10 Hz,
LMS400 at 20 Hz, every pedestrian), and each part's share; plus the LMS200 ray caster against
pymunk's own segment queries (the peer), ranges compared.

Run: ``.venv/bin/python bench/bench_sim.py [--seconds 30] [--world worlds/munich_mini.yaml]``.
Prints figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import math
import time
from collections import defaultdict

import numpy as np
import pymunk

from ace_bt.messages import VelocityCommand
from ace_bt.paths import default_file
from ace_bt.sim import Simulator, load_world

CLOCK = time.thread_time  # CPU time of this thread: the machine is shared


def timed(store: dict, key: str, fn):
    def wrapper(*a, **k):
        t = CLOCK()
        try:
            return fn(*a, **k)
        finally:
            store[key] += CLOCK() - t

    return wrapper


def instrument(sim: Simulator) -> dict:
    """Wrap each part of a step with a timer (adds ~1 µs per call)."""
    t: dict = defaultdict(float)
    sim.physics.step = timed(t, "physics (pymunk)", sim.physics.step)
    sim.crowd.step = timed(t, "pedestrians", sim.crowd.step)
    sim.odometry.measure = timed(t, "odometry", sim.odometry.measure)
    sim.lms200.scan = timed(t, "LMS200", sim.lms200.scan)
    sim.lms400.scan = timed(t, "LMS400", sim.lms400.scan)
    sim.vision.intersection = timed(t, "intersection detector", sim.vision.intersection)
    sim.vision.persons = timed(t, "person detector", sim.vision.persons)
    sim.vision.place = timed(t, "place recogniser", sim.vision.place)
    sim.hri.deliver = timed(t, "HRI", sim.hri.deliver)
    return t


def follow_course(sim: Simulator, course: np.ndarray, k: int) -> tuple[VelocityCommand, int]:
    """A pure-pursuit command on the true pose (stands in for the robot's stack)."""
    p = sim.true_pose_world()
    while k < len(course) - 1 and math.hypot(course[k][0] - p.x, course[k][1] - p.y) < 1.0:
        k += 1
    err = math.atan2(course[k][1] - p.y, course[k][0] - p.x) - p.theta
    err = (err + math.pi) % (2 * math.pi) - math.pi
    return VelocityCommand(0.0 if abs(err) > 0.8 else 1.0, max(-1.0, min(1.0, 2.0 * err))), k


def pymunk_lms200(sim: Simulator) -> tuple[np.ndarray, float]:
    """The same scan from pymunk segment queries on a space of the LMS200-visible shapes."""
    space = pymunk.Space()
    sc = sim.lms200.scene
    pose = sim.true_pose_world()
    gz = float(sim.ground.height_at(np.array([[pose.x, pose.y]]))[0])
    plane = gz + sim.lms200.p.height
    for a, b, lo, hi in zip(sc.seg_a, sc.seg_b, sc.seg_bottom, sc.seg_top, strict=True):
        if lo < plane < hi:
            space.add(pymunk.Segment(space.static_body, tuple(a), tuple(b), 0.0))
    for c, r, lo, hi in zip(sc.circ_c, sc.circ_r, sc.circ_bottom, sc.circ_top, strict=True):
        if lo < plane < hi:
            space.add(pymunk.Circle(space.static_body, float(r), tuple(c)))
    m = sim.lms200.p.mount
    ox = pose.x + math.cos(pose.theta) * m.x
    oy = pose.y + math.sin(pose.theta) * m.x
    rmax = sim.lms200.p.range_max
    filt = pymunk.ShapeFilter()
    t0 = time.perf_counter()
    out = np.full(sim.lms200.p.beams, np.inf)
    for i, a in enumerate(sim.lms200.angles + pose.theta):
        end = (ox + rmax * math.cos(a), oy + rmax * math.sin(a))
        hit = space.segment_query_first((ox, oy), end, 0.0, filt)
        if hit is not None:
            out[i] = hit.alpha * rmax
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--world", default=str(default_file("worlds", "munich_mini.yaml")))
    ap.add_argument("--shaking", action="store_true")
    args = ap.parse_args()
    spec = load_world(args.world)
    sim = Simulator(spec, 1, shaking=args.shaking)
    course = np.array(spec.course)
    k = 0
    for _ in range(40):  # warm-up: 2 s (height-field tiles, caches)
        cmd, k = follow_course(sim, course, k)
        sim.step(cmd)
    parts = instrument(sim)
    n = int(args.seconds / sim.dt)
    wall = cpu = 0.0
    for _ in range(n):
        cmd, k = follow_course(sim, course, k)
        t, c = time.perf_counter(), CLOCK()
        sim.step(cmd)
        cpu += CLOCK() - c
        wall += time.perf_counter() - t
    sim_s = n * sim.dt
    per_s = cpu / sim_s * 1000.0
    print(
        f"world {spec.name}: {len(spec.pedestrians)} pedestrians, {len(spec.obstacles)} prisms,"
        f" {len(sim.ground.curbs())} curb pieces; robot drove {sim_s:.0f} s of its course"
    )
    print(
        f"CPU time per simulated second: {per_s:.2f} ms (budget 20 ms; {1000.0 / per_s:.0f}x real"
        f" time); wall time {wall / sim_s * 1000:.2f} ms (includes waiting for a shared core)"
    )
    accounted = sum(parts.values())
    for key, v in sorted(parts.items(), key=lambda kv: -kv[1]):
        print(f"  {key:24s} {v / sim_s * 1000:6.2f} ms/s  {100 * v / cpu:5.1f} %")
    rest = cpu - accounted
    print(
        f"  {'glue (limits, frames...)':24s} {rest / sim_s * 1000:6.2f} ms/s"
        f"  {100 * rest / cpu:5.1f} %"
    )
    # the peer: pymunk segment queries for the same LMS200 scan
    pose = sim.true_pose_world()
    gz = float(sim.ground.height_at(np.array([[pose.x, pose.y]]))[0])
    reps = 50
    t = time.perf_counter()
    for _ in range(reps):
        ours = sim.lms200.true_ranges(tuple(pose), gz, np.zeros((0, 3)))
    ours_s = (time.perf_counter() - t) / reps
    ours = np.where(ours <= sim.lms200.p.range_max, ours, np.inf)  # beyond range: no return
    peer, peer_s = pymunk_lms200(sim)
    both = np.isfinite(ours) & np.isfinite(peer)
    same_miss = np.array_equal(np.isfinite(ours), np.isfinite(peer))
    diff = float(np.abs(ours[both] - peer[both]).max()) if both.any() else 0.0
    print(
        f"LMS200 numpy caster {ours_s * 1e3:.3f} ms/scan vs pymunk segment_query_first x181 "
        f"{peer_s * 1e3:.3f} ms/scan (ratio {peer_s / ours_s:.1f}x); max range difference "
        f"{diff * 1000:.3f} mm over {int(both.sum())} returns, same no-return beams: {same_miss}"
    )


if __name__ == "__main__":
    main()
