"""Every message that crosses the information wall, and every stage output and command.

What it is: stamped, frozen dataclasses. Sensor messages carry what the real sensor would
give and nothing more, in the sensor's own frame (with the sensor's mounting pose where it
matters); stage outputs are in the map frame (the robot's start pose). ``stamp`` is simulated
time in seconds. What it is not: the world (no world-frame quantity, no ids of world objects
ever appears here except the ids a pedestrian *says*, i.e. intersection names spoken over HRI
are not sent either: pointing is a bearing).

Arrays inside messages are numpy arrays that the receiver must not modify.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ace_bt.geometry import Pose2D, Pose3D
from ace_bt.grid import OccupancyGrid

# ============================================================================ sensors ==


@dataclass(frozen=True)
class Odometry:
    """Wheel odometry: the integrated pose in the odometry frame (starts at 0, 0, 0) and the
    measured body velocities. Noisy per SPEC (Thrun's model plus a wheel-radius bias)."""

    stamp: float
    pose: Pose2D
    v: float
    omega: float


@dataclass(frozen=True)
class LaserScan:
    """A planar scan (the LMS200). ``ranges[i]`` is along ``angle_min + i * angle_increment``
    in the sensor frame; a beam with no return reads ``range_max``. ``mount`` is the sensor's
    pose in the robot frame; ``height`` its plane above the ground under the robot."""

    stamp: float
    angle_min: float
    angle_increment: float
    ranges: np.ndarray
    range_max: float
    mount: Pose2D
    height: float

    @property
    def angles(self) -> np.ndarray:
        """Beam angles in the sensor frame."""
        return self.angle_min + self.angle_increment * np.arange(self.ranges.shape[0])

    def points(self, include_max_range: bool = False) -> np.ndarray:
        """(N, 2) end points in the *robot* frame (max-range beams dropped by default)."""
        a = self.angles
        keep = (
            np.ones_like(self.ranges, dtype=bool)
            if include_max_range
            else (self.ranges < self.range_max)
        )
        local = np.stack(
            [self.ranges[keep] * np.cos(a[keep]), self.ranges[keep] * np.sin(a[keep])], axis=1
        )
        return self.mount.transform_points(local)


@dataclass(frozen=True)
class PointCloud:
    """A scan of 3-D points (the tilted LMS400), in the sensor frame, ordered by beam index.

    ``points`` is (N, 3); a beam with no return is a row of NaN, so indices stay aligned
    between scans (ALGORITHMS §2 uses neighbouring indices). ``mount`` is the nominal mounting
    pose in the robot frame (shaking, if any, is not reported: the real sensor does not know)."""

    stamp: float
    points: np.ndarray
    mount: Pose3D


@dataclass(frozen=True)
class IntersectionDetection:
    """An *anonymous* intersection seen by vision: its noisy position and the bearings of the
    carriageways that leave it, in the robot frame (radians). Which route node it is, is the
    robot's problem."""

    stamp: float
    position: tuple[float, float]
    bearings: tuple[float, ...]


@dataclass(frozen=True)
class PersonDetections:
    """Pedestrians in the camera's field of view within range: noisy positions in the robot
    frame, anonymous (the tracking stage gives ids). ``head_pan`` is the camera's pan at the
    time of the image, and ``fov`` its horizontal field of view (radians)."""

    stamp: float
    positions: np.ndarray  # (N, 2)
    head_pan: float
    fov: float


@dataclass(frozen=True)
class PlaceRecognition:
    """The goal place recognised: its name and noisy position in the robot frame."""

    stamp: float
    name: str
    position: tuple[float, float]


# ================================================================================ HRI ==


class Question(str, Enum):
    """What the robot can say: the dialogue protocol's steps (SPEC "Dialogue protocol").

    In protocol order: HELP ("could you help me? please touch the screen": YES when the person
    touches it, or REFUSE / WALK_AWAY / no reply at all), DIRECTION ("point to the next
    intersection I must reach": the coarse pointing gesture), PICK ("touch the exact
    direction on this image": the fine bearing, after the head panned that way), ROUTE ("the
    rest of the route, please": the left / right / straight buttons, one per intersection),
    CROSS_STREET ("would you lead me across the street at this bearing?", with
    :attr:`Utterance.bearing`), THANKS ("thank you": no reply; the conversation ends).
    CONFIRM ("are you sure?") follows an answer that conflicts with the route graph.
    EXCUSE_ME ("excuse me", to a person standing in the robot's way) is no step of the
    protocol: it gets no reply over the channel (a person who hears it may step aside, which
    the robot sees), opens no conversation and is not a request for help.

    A DIRECTION reply also carries the fine bearing and the route (the whole answer, for
    trees that ask once); PICK and ROUTE repeat those parts of the same answer as their own
    steps. Dialogue scripts answer PICK with the ``direction`` entry that answered DIRECTION.
    """

    HELP = "help"
    DIRECTION = "direction"
    PICK = "pick"
    ROUTE = "route"
    CONFIRM = "confirm"
    CROSS_STREET = "cross_street"
    THANKS = "thanks"
    EXCUSE_ME = "excuse_me"


class ReplyKind(str, Enum):
    """How a pedestrian can respond (an ignored question gets no reply at all)."""

    ANSWER = "answer"  # directions: gestures and a route
    YES = "yes"
    NO = "no"
    DONT_KNOW = "dont_know"
    REFUSE = "refuse"
    WALK_AWAY = "walk_away"


class Turn(str, Enum):
    """The touch-screen route buttons (ALGORITHMS §6)."""

    LEFT = "left"
    RIGHT = "right"
    STRAIGHT = "straight"


HRI_REPLY_TIMEOUT_S = 10.0
"""No reply within this many seconds of an utterance means the person ignored it
(``person_ignored``). The HRI channel never replies to an ignored question: the robot side
detects the silence, e.g. with :meth:`Utterance.unanswered`."""


@dataclass(frozen=True)
class Utterance:
    """The robot speaks to whoever stands in front of it (robot → HRI channel).

    ``goal`` names the place asked about (DIRECTION, PICK, ROUTE); ``bearing`` is, for
    CROSS_STREET, the direction across the street to cross, in the robot frame at ``stamp``
    (radians; None: the nearest crossing). ``stamp`` identifies the utterance: a reply's
    ``in_reply_to`` is this very object, so ``reply.in_reply_to == utterance`` matches them.
    """

    stamp: float
    question: Question
    goal: str = ""
    bearing: float | None = None

    def unanswered(self, now: float, replies: tuple[HriReply, ...] = ()) -> bool:
        """True when ``now`` is :data:`HRI_REPLY_TIMEOUT_S` or more after ``stamp`` and none of
        ``replies`` answers this utterance (the robot side's person_ignored test)."""
        if any(r.in_reply_to == self for r in replies):
            return False
        return now - self.stamp >= HRI_REPLY_TIMEOUT_S


@dataclass(frozen=True)
class HriReply:
    """A reply on the HRI channel (pedestrian → robot), arriving on a later tick.

    For ``ANSWER``: ``coarse_bearing`` is the pointing gesture (σ 15°) and ``fine_bearing`` the
    direction picked on the screen (σ 3°), both in the robot frame at ``stamp`` (radians);
    ``route`` the turns at the pointed intersection and each one after. A DIRECTION answer
    carries all three, a PICK answer only ``fine_bearing``, a ROUTE answer only ``route``.
    ``in_reply_to`` is the utterance answered (None only from senders that predate it).
    ``ignore`` sends no reply at all; the robot must time out (:data:`HRI_REPLY_TIMEOUT_S`).
    """

    stamp: float
    question: Question
    kind: ReplyKind
    coarse_bearing: float | None = None
    fine_bearing: float | None = None
    route: tuple[Turn, ...] = ()
    in_reply_to: Utterance | None = None

    def answers(self, utterance: Utterance) -> bool:
        """True when this reply answers ``utterance``."""
        return self.in_reply_to == utterance


@dataclass(frozen=True)
class TouchEvent:
    """A touch on the robot's screen (a button name, e.g. "left", "start"); stamped."""

    stamp: float
    button: str


# ===================================================================== stage outputs ==


@dataclass(frozen=True)
class PoseEstimate:
    """SLAM output: the pose in the map frame and the map g^b from the horizontal laser.
    ``updated`` is True on the steps where the filter integrated a scan."""

    stamp: float
    pose: Pose2D
    grid: OccupancyGrid
    updated: bool = False


@dataclass(frozen=True)
class TraversabilityEstimate:
    """Traversability output: the newest scan's points in the map frame (z relative to the
    driving plane), their class, and the counting grid g^t."""

    stamp: float
    points: np.ndarray  # (N, 3) map frame
    traversable: np.ndarray  # (N,) bool
    grid: OccupancyGrid


@dataclass(frozen=True)
class CarriagewayMap:
    """The carriageway as the robot perceives it (:mod:`ace_bt.runner.carriageway`): a layer
    of its own, not occupied cells of g^f. ``mask[row, col]`` is True where ground a curb step
    below the sidewalk level was seen (rows along +y from ``origin``, like
    :class:`~ace_bt.grid.OccupancyGrid`). ``drive_level`` and ``sidewalk_level`` are the
    robot's estimates (m) relative to the level it started on."""

    stamp: float
    origin: tuple[float, float]
    resolution: float
    mask: np.ndarray
    drive_level: float = 0.0
    sidewalk_level: float = 0.0

    def at(self, xy: np.ndarray) -> np.ndarray:
        """(N,) bool: which map-frame points lie on carriageway cells (False outside)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        col = np.floor((xy[:, 0] - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((xy[:, 1] - self.origin[1]) / self.resolution).astype(np.int64)
        ny, nx = self.mask.shape
        ok = (row >= 0) & (row < ny) & (col >= 0) & (col < nx)
        out = np.zeros(len(xy), dtype=bool)
        out[ok] = self.mask[row[ok], col[ok]]
        return out

    def on_grid(self, grid: OccupancyGrid) -> np.ndarray:
        """The layer resampled onto ``grid``'s cells (by cell centre): a bool raster of its
        shape."""
        out = np.zeros(grid.shape, dtype=bool)
        rows, cols = np.nonzero(self.mask)
        if len(rows) == 0:
            return out
        res = self.resolution
        lo = (self.origin[0] + cols.min() * res, self.origin[1] + rows.min() * res)
        hi = (self.origin[0] + (cols.max() + 1) * res, self.origin[1] + (rows.max() + 1) * res)
        r0, c0 = grid.world_to_cell(np.array([lo]))[0]
        r1, c1 = grid.world_to_cell(np.array([hi]))[0] + 1
        r0, c0 = max(int(r0), 0), max(int(c0), 0)
        r1, c1 = min(int(r1), grid.shape[0]), min(int(c1), grid.shape[1])
        if r0 >= r1 or c0 >= c1:
            return out
        rr, cc = np.mgrid[r0:r1, c0:c1]
        centres = grid.cell_to_world(np.stack([rr.ravel(), cc.ravel()], axis=1))
        out[r0:r1, c0:c1] = self.at(centres).reshape(rr.shape)
        return out


@dataclass(frozen=True)
class FusedGrid:
    """Fusion output: g^f, and the cell window that changed since the last output as
    (row0, row1, col0, col1) half-open, or None when unchanged. ``shift`` is how far old
    indices moved if the grid grew."""

    stamp: float
    grid: OccupancyGrid
    changed: tuple[int, int, int, int] | None
    shift: tuple[int, int] = (0, 0)


@dataclass(frozen=True)
class Track:
    """One tracked person in the map frame."""

    id: int
    x: float
    y: float
    vx: float
    vy: float
    last_seen: float


@dataclass(frozen=True)
class Roadmap:
    """A graph of maximum-clearance paths: ``nodes`` (N, 2) in the map frame, ``edges`` (E, 2)
    node indices, ``clearance`` (E,) the least obstacle distance along each edge (m),
    ``polylines`` the cells each edge follows (list of (K, 2) arrays, metric), and
    ``junction`` (N,) True where three or more branches meet."""

    stamp: float
    nodes: np.ndarray
    edges: np.ndarray
    clearance: np.ndarray
    polylines: tuple[np.ndarray, ...] = ()
    junction: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))


@dataclass(frozen=True)
class Path:
    """Waypoints (N, 2) in the map frame, start first."""

    stamp: float
    waypoints: np.ndarray

    @property
    def length(self) -> float:
        """Polyline length in metres."""
        if len(self.waypoints) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.waypoints, axis=0), axis=1).sum())


@dataclass(frozen=True)
class ExplorationGoal:
    """A candidate goal: a point in the map frame, a view heading, and a rating (higher is
    better)."""

    x: float
    y: float
    heading: float
    rating: float


# ========================================================================== commands ==


@dataclass(frozen=True)
class VelocityCommand:
    """Actuator command: forward speed (m/s), turn rate (rad/s), camera pan (rad, robot
    frame)."""

    v: float
    omega: float
    head_pan: float = 0.0


@dataclass(frozen=True)
class NavGoal:
    """What a behaviour asks navigation for: reach (x, y) in the map frame within
    ``tolerance``. Navigation keeps out of the perceived carriageway (``/carriageway``) unless
    ``allow_carriageway``: set only by follow_person_across_street (its ramp-to-ramp goals and
    its way back to a sidewalk) and by follow_course (a course is an instruction).
    ``heading`` (map frame, radians; None: any) is the heading to turn to on the spot once
    there, within ``heading_tolerance`` (e.g. facing a person to talk to them). ``walked``:
    map-frame points a tracked person was seen walking over (follow_person_across_street's
    leader's trail): navigation treats the fused grid's cells within
    ``NavigatorParams.walked_m`` of them as free (what the traversability stage left where the
    person's body was), for the planner, the path check and the local stage alike."""

    x: float
    y: float
    tolerance: float = 0.5
    allow_carriageway: bool = False
    heading: float | None = None
    heading_tolerance: float = 0.15
    walked: tuple[tuple[float, float], ...] = ()


class NavState(str, Enum):
    """Navigation's report to behaviours."""

    IDLE = "idle"
    ACTIVE = "active"
    REACHED = "reached"
    FAILED = "failed"


@dataclass(frozen=True)
class NavStatus:
    """Written by the runner each step: the state for the current :class:`NavGoal` and, when
    FAILED, the error code (an ``ErrorCode`` value)."""

    stamp: float
    state: NavState
    goal: NavGoal | None = None
    error: str | None = None


# ===================================================================== sensor frames ==


@dataclass(frozen=True)
class SensorFrame:
    """Everything the robot's sensors delivered in one control step (None: no new message
    from that sensor this step). This is what crosses the wall, what the runner feeds the
    stages, and what an episode recording stores, frame by frame."""

    stamp: float
    odometry: Odometry
    scan: LaserScan | None = None
    cloud: PointCloud | None = None
    intersection: IntersectionDetection | None = None
    persons: PersonDetections | None = None
    place: PlaceRecognition | None = None
    replies: tuple[HriReply, ...] = ()
    touches: tuple[TouchEvent, ...] = ()
