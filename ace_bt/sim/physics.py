"""The pymunk world: static shapes for blocking prisms and curbs, the robot, the pedestrians.

What it is: :class:`Physics`, owning a ``pymunk.Space`` with the robot as a dynamic disc whose
velocity is set each step (differential drive: no sideways command; contacts stop it), the
pedestrians as kinematic discs, and every contact start recorded with what was hit. What it
is not: sensing (the lasers cast their own rays in :mod:`ace_bt.sim.lasers`) or behaviour
(pedestrians decide where to go in :mod:`ace_bt.sim.pedestrians`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from ace_bt.geometry import wrap_angle
from ace_bt.robot import RobotSpec
from ace_bt.sim.ground import Ground
from ace_bt.sim.spec import Prism

ROBOT_TYPE = 1
STATIC_TYPE = 2
PEDESTRIAN_TYPE = 3
CURB_RADIUS = 0.02
EDGE_RADIUS = 0.01
PEDESTRIAN_RADIUS = 0.25


@dataclass(frozen=True)
class Contact:
    """One contact start: what was hit, the robot's true pose then (world frame) and, when
    pymunk reports one, the contact point on the other shape (world frame). Truth, for the
    simulator's collision events only."""

    label: str
    pose: tuple[float, float, float]
    point: tuple[float, float] | None

    def event_fields(self) -> dict:
        """The keys a collision event adds beside ``with`` (rounded to the millimetre)."""
        x, y, th = self.pose
        out: dict = {"x": round(x, 3), "y": round(y, 3), "heading": round(th, 4)}
        if self.point is not None:
            out["contact"] = [round(self.point[0], 3), round(self.point[1], 3)]
        return out


class Physics:
    """A pymunk space holding the world's solid parts (see the module docstring)."""

    def __init__(
        self,
        ground: Ground,
        obstacles: tuple[Prism, ...],
        start: tuple[float, float, float],
        robot: RobotSpec,
        bounds: tuple[float, float, float, float] | None = None,
    ) -> None:
        self.space = pymunk.Space()
        self.space.iterations = 10
        self.labels: dict[int, tuple[str, str]] = {}  # shape id -> (object key, label)
        self.touching: dict[str, int] = {}  # object key -> shapes of it in contact
        self.contacts: list[Contact] = []
        static = self.space.static_body
        for i, ob in enumerate(obstacles):
            if not ground.blocks(ob):
                continue
            key = f"obstacle{i}"
            if ob.circle is not None:
                cx, cy, r = ob.circle
                self._add_static(pymunk.Circle(static, r, (cx, cy)), key, ob.kind)
            else:  # edges, not pymunk.Poly: that would take the convex hull of an L-shape
                pts = [tuple(map(float, p)) for p in ob.polygon]
                for a, b in zip(pts, pts[1:] + pts[:1], strict=True):
                    self._add_static(pymunk.Segment(static, a, b, EDGE_RADIUS), key, ob.kind)
        if bounds is not None:  # the world's edge: invisible, but nobody drives off the map
            x0, y0, x1, y1 = bounds
            corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
            for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
                self._add_static(pymunk.Segment(static, a, b, CURB_RADIUS), "bounds", "bounds")
        for j, c in enumerate(ground.curbs()):
            self._add_static(pymunk.Segment(static, c.a, c.b, CURB_RADIUS), f"curb{j}", "curb")
        mass = 80.0
        self.robot = pymunk.Body(mass, math.inf)
        self.robot.position = (start[0], start[1])
        self.robot.angle = start[2]
        self.robot_shape = pymunk.Circle(self.robot, robot.radius)
        self.robot_shape.friction = 0.0
        self.robot_shape.collision_type = ROBOT_TYPE
        self.space.add(self.robot, self.robot_shape)
        self._target = (0.0, 0.0)
        self.robot.velocity_func = self._velocity_func
        self.pedestrians: dict[str, pymunk.Body] = {}
        self.space.on_collision(ROBOT_TYPE, None, begin=self._begin, separate=self._separate)

    def _add_static(self, shape: pymunk.Shape, key: str, label: str) -> None:
        shape.friction = 0.0
        shape.collision_type = STATIC_TYPE
        self.space.add(shape)
        self.labels[id(shape)] = (key, label)

    def add_pedestrian(self, pid: str, x: float, y: float) -> pymunk.Body:
        """A kinematic disc for a pedestrian (moved by setting its velocity)."""
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = (x, y)
        shape = pymunk.Circle(body, PEDESTRIAN_RADIUS)
        shape.collision_type = PEDESTRIAN_TYPE
        self.space.add(body, shape)
        self.labels[id(shape)] = (f"pedestrian:{pid}", f"pedestrian:{pid}")
        self.pedestrians[pid] = body
        return body

    def _other(self, arbiter: pymunk.Arbiter) -> tuple[str, str]:
        a, b = arbiter.shapes
        other = b if a is self.robot_shape else a
        return self.labels.get(id(other), ("unknown", "unknown"))

    def _begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        # one collision per object touched (a building's corner is two edges, one contact)
        key, label = self._other(arbiter)
        n = self.touching.get(key, 0)
        if n == 0:
            self.contacts.append(Contact(label, self.pose, _contact_point(arbiter)))
        self.touching[key] = n + 1

    def _separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        key, _ = self._other(arbiter)
        self.touching[key] = max(0, self.touching.get(key, 0) - 1)

    def _velocity_func(self, body: pymunk.Body, gravity, damping: float, dt: float) -> None:
        # Chipmunk integrates positions, finds contacts, then calls this before the impulse
        # solver: the commanded velocity set here is corrected for contacts before it moves
        # the robot (setting body.velocity before step() would push it into walls).
        v, omega = self._target
        th = body.angle
        body.velocity = (v * math.cos(th), v * math.sin(th))
        body.angular_velocity = omega

    def drive(self, v: float, omega: float) -> None:
        """Command the robot's forward speed and turn rate (differential drive)."""
        self._target = (v, omega)

    def step(self, dt: float, substeps: int = 2) -> list[Contact]:
        """Advance the space by dt; returns the contacts that started (see :class:`Contact`)."""
        self.contacts = []
        for _ in range(substeps):
            self.space.step(dt / substeps)
        return self.contacts

    @property
    def pose(self) -> tuple[float, float, float]:
        """The robot's true (x, y, theta), world frame."""
        p = self.robot.position
        return (float(p.x), float(p.y), float(wrap_angle(self.robot.angle)))


def _contact_point(arbiter: pymunk.Arbiter) -> tuple[float, float] | None:
    """The first contact point on the shape the robot touched, or None when pymunk gives no
    point (a sensor-like begin without points)."""
    pts = arbiter.contact_point_set.points
    if not pts:
        return None
    a, _ = arbiter.shapes
    # point_a lies on the arbiter's first shape, point_b on the second: take the other's
    p = pts[0].point_b if a.collision_type == ROBOT_TYPE else pts[0].point_a
    return (float(p.x), float(p.y))
