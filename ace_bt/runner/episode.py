"""One episode: the step loop of SPEC "Data flow", its end conditions, and what it leaves behind.

What it is: :class:`EpisodeConfig` (what to run) and :class:`Episode` / :func:`run_episode`.
Each control step: world.step → sensors (one :class:`SensorFrame`) → perception stages
(:mod:`ace_bt.runner.pipeline`) → the runner's blackboard keys
(:data:`ace_bt.hookspecs.BLACKBOARD_KEYS`) → ``tree.tick()`` → utterances to the HRI channel →
navigation (:mod:`ace_bt.runner.navigation`) → the actuator command for the next world step.
The episode ends when a behaviour sets ``/done``, the root succeeds or fails, ``time_limit_s``
passes, the stuck detector fires (< ``stuck_distance_m`` of progress in ``stuck_window_s``) or
a caller's ``until`` predicate holds. Outputs: events.jsonl (as it runs), summary.json, PNGs,
an optional GIF and an optional sensor recording (:mod:`ace_bt.runner.record`).

What it is not: the simulator (only its public methods are called; stages and behaviours see
only sensor frames and the blackboard), nor the experiment format (:mod:`ace_bt.experiment`).

Blackboard conventions: the runner writes its keys straight into py_trees' storage (with a
registered "runner" client so py_trees' tools show it as the writer); a value of None is
written as an absent key (py_trees ports cannot carry None).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
from py_trees.blackboard import Blackboard

from ace_bt.errors import ErrorCode
from ace_bt.hookspecs import BLACKBOARD_KEYS
from ace_bt.messages import (
    HRI_REPLY_TIMEOUT_S,
    NavGoal,
    NavState,
    NavStatus,
    Question,
    Utterance,
    VelocityCommand,
)
from ace_bt.plugins import PluginFailure, Selection
from ace_bt.robot import RobotSpec
from ace_bt.runner.events import EventLog, Events
from ace_bt.runner.metrics import EpisodeMetrics, StageClock
from ace_bt.runner.navigation import Navigator, NavigatorParams
from ace_bt.runner.pipeline import NAV_STAGES, Perception, build_stages
from ace_bt.runner.summary import SUMMARY_FIELDS, build_summary, rounded, write_outputs
from ace_bt.runner.trav_truth import TravAccuracy, label_cloud
from ace_bt.sim import wall

__all__ = ["SUMMARY_FIELDS", "Episode", "EpisodeConfig", "EpisodeResult", "run_episode"]

OPTIONAL_TREE_STAGES = {"exploration": "/exploration/goals"}
"""Stages only behaviours consume: skipped when no node of the tree reads their key."""

_STORAGE = Blackboard.storage

COURSE_GOAL_RADIUS_M = 1.0
"""A course run succeeds only this close (true distance) to the course's last waypoint."""
MISSION_GOAL_RADIUS_M = 3.0
"""A mission succeeds only this close (true distance) to the goal place's approach point."""
TRAV_SCORE_EVERY = 2
"""trav_accuracy scores every second classified cloud (10 Hz): labelling one costs ~1.5 ms
(211 points, munich_mini), ~15 ms per simulated second at 10 Hz; a 900 s course still labels
about 1.9 million points."""
PERSON_CAUSE_M = 0.6
"""A replaced path counts against a pedestrian (``replans_per_person``) when what invalidated
it lay this close to their centre: their track, or their legs in the fused grid."""
_Behaviour = py_trees.behaviour.Behaviour


@dataclass
class EpisodeConfig:
    """What one episode runs.

    Attributes:
        world: a loaded world (``ace_bt.sim.load_world``).
        selections: stage → chosen plugin; a stage left out is skipped.
        tree: a tree spec (``ace_bt.tree.load_tree``), a built py_trees tree or a root
            behaviour.
        seed: the episode seed; every random draw derives from it.
        course: give the robot the world's course on ``/course``.
        time_limit_s: simulated seconds before ``time_limit``.
        out_dir: where summary.json, events.jsonl and PNGs go (None: nothing written).
        gif: also write an animation (needs pillow).
        progress: a progress bar on stderr (None: only when stderr is a terminal).
        record: write the sensor stream to this file.
        observers: an observer manager (:func:`ace_bt.plugins.make_observer_manager`) whose
            episode hooks observe the run; the stage plugins' manager has no such hooks.
        force_stages: optional stages (:data:`OPTIONAL_TREE_STAGES`) run even when no node of
            the tree reads their output (e.g. exploration on a course, for the wall test).
        meta: extra facts for summary.json and the start event (world, experiment, variant).
    """

    world: Any
    selections: Mapping[str, Selection]
    tree: Any = None
    seed: int = 0
    course: bool = False
    time_limit_s: float = 900.0
    out_dir: Path | None = None
    gif: bool = False
    progress: bool | None = None
    record: Path | None = None
    observers: Any = None
    force_stages: frozenset[str] = frozenset()
    shaking: bool = False
    robot: RobotSpec = field(default_factory=RobotSpec)
    stuck_window_s: float = 30.0
    stuck_distance_m: float = 0.5
    tick_event_period_s: float = 1.0
    navigator: NavigatorParams = field(default_factory=NavigatorParams)
    meta: dict[str, Any] = field(default_factory=dict)
    simulator: Callable[..., Any] | None = None
    """``simulator(world, seed, shaking=, robot=)``; default :class:`ace_bt.sim.Simulator`."""


@dataclass
class EpisodeResult:
    """What an episode gives back."""

    summary: dict[str, Any]
    events: Events
    out_dir: Path | None

    @property
    def exit_code(self) -> int:
        """0 when the mission succeeded, else 1 (SPEC "CLI")."""
        return 0 if self.summary["success"] else 1


def _build_tree(tree: Any) -> py_trees.trees.BehaviourTree:
    if isinstance(tree, py_trees.trees.BehaviourTree):
        return tree
    if isinstance(tree, py_trees.behaviour.Behaviour):
        return py_trees.trees.BehaviourTree(tree)
    if tree is None:
        raise ValueError("an episode needs a tree")
    from ace_bt.tree import build_tree

    return build_tree(tree)


def _set(key: str, value: Any) -> None:
    if value is None:
        _STORAGE.pop(key, None)
    else:
        _STORAGE[key] = value


class Episode:
    """A running episode; :meth:`run` drives it to an end condition."""

    def __init__(self, config: EpisodeConfig) -> None:
        self.config = config
        if config.simulator is not None:
            Simulator = config.simulator
        else:
            from ace_bt.sim import Simulator
        self.out_dir = Path(config.out_dir) if config.out_dir is not None else None
        if self.out_dir is not None:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        self.sim = Simulator(config.world, config.seed, shaking=config.shaking, robot=config.robot)
        oracle = None
        if any(sel.plugin.name == "ground_truth" for sel in config.selections.values()):
            with wall.measuring():  # SPEC's one hand-over: ground_truth plugins get an oracle
                oracle = self.sim.oracle
        stages = build_stages(config.selections, config.seed, config.robot, oracle)
        self.clock = StageClock()  # summary.json's stage_ms (wall time; never read by logic)
        stages.clock = self.clock
        self.trav_accuracy = TravAccuracy()
        self._clouds = 0
        self.perception = Perception(stages)
        self.navigator = Navigator(stages, config.navigator, config.robot)
        self.names = dict(stages.names)
        observers = []
        if config.observers is not None and not hasattr(config.observers.hook, "ace_episode_event"):
            raise ValueError(
                "EpisodeConfig.observers must come from ace_bt.plugins.make_observer_manager() "
                "(the stage plugins' manager has no observer hooks)"
            )
        if config.observers is not None:
            observers.append(lambda e: config.observers.hook.ace_episode_event(event=e))
        self.log = EventLog(
            self.out_dir / "events.jsonl" if self.out_dir is not None else None, observers
        )
        if not isinstance(config.tree, (py_trees.trees.BehaviourTree, _Behaviour)):
            Blackboard.clear()
        else:  # a tree built by the caller keeps its clients; no value survives an episode
            for key in BLACKBOARD_KEYS:
                _STORAGE.pop(key, None)
        self._register_runner_keys()
        self.tree = _build_tree(config.tree)
        # No timeout: py_trees would arm a signal (main thread only, e.g. not in Dask workers);
        # behaviours set up without blocking (STYLE: setup stays light).
        try:
            self.tree.setup(timeout=py_trees.common.Duration.INFINITE)
        except Exception as exc:  # a behaviour raising in setup: reported like a plugin's
            node = _raising_behaviour(exc)
            raise PluginFailure("behaviour", node.name if node else "?", exc) from exc
        self.nodes = list(self.tree.root.iterate())
        self._status = [n.status for n in self.nodes]
        self.skipped = self._skip_unread_stages()
        self.metrics = EpisodeMetrics()
        self.plugin_errors: list[dict[str, str]] = []
        self.command = VelocityCommand(0.0, 0.0, 0.0)
        self.t = 0.0
        self.steps = 0
        self.reason: str | None = None
        self.success = False
        self.goal_distance_m: float | None = None
        self._pending_error: str | None = None
        self._next_tick_event = 0.0
        self._stuck_anchor: tuple[float, float, float] | None = None
        self._awaiting: Utterance | None = None  # the question whose reply is awaited
        self.route_graph: Any = None  # the mission's route graph (/route), if any
        self.trajectory: list[tuple[float, float, float, float, float]] = []
        self.world_trajectory: list[tuple[float, float]] = []
        self._frames: list[Any] = []
        from ace_bt.runner.plots import GifFrames
        from ace_bt.runner.record import Recorder

        self.recorder = Recorder(config.record, config.seed) if config.record else None
        self.gif = GifFrames() if config.gif else None

    def _skip_unread_stages(self) -> list[str]:
        """Stages whose output only the tree reads, no node of this tree reads it, and the
        config does not force on."""
        unknown = set(self.config.force_stages) - set(OPTIONAL_TREE_STAGES)
        if unknown:
            known = sorted(OPTIONAL_TREE_STAGES)
            raise ValueError(f"force_stages: {sorted(unknown)} are not optional stages ({known})")
        read = {OPTIONAL_TREE_STAGES[s] for s in self.config.force_stages}
        for node in self.nodes:
            for client in getattr(node, "blackboards", ()):
                read.update(client.remappings.get(k, k) for k in client.read)
        skipped = []
        for stage, key in OPTIONAL_TREE_STAGES.items():
            if self.perception.active.get(stage) and key not in read:
                self.perception.active[stage] = False
                skipped.append(stage)
        return skipped

    def skip_reasons(self) -> dict[str, str]:
        """stage → why it will not run (the CLI's header prints it before the run)."""
        return {s: f"no behaviour reads {OPTIONAL_TREE_STAGES[s]}" for s in self.skipped}

    # ------------------------------------------------------------------ blackboard --
    def _register_runner_keys(self) -> None:
        client = py_trees.blackboard.Client(name="runner")
        for key in BLACKBOARD_KEYS.values():
            access = (
                py_trees.common.Access.WRITE
                if key.writer == "runner" or key.name in ("/hri/say", "/hri/reply")
                else py_trees.common.Access.READ
            )
            client.register_key(key=key.name, access=access)
        self._client = client

    def _write_keys(self, t: float, report_error: str | None, nav: NavStatus) -> None:
        p = self.perception
        _STORAGE["/time"] = t
        _STORAGE["/pose"] = p.pose
        odom = self._frame.odometry
        _STORAGE["/velocity"] = (odom.v, odom.omega)
        _set("/grid", p.fused)
        _set("/roadmap", p.roadmap)
        _set("/carriageway", p.carriageway)
        _STORAGE["/tracks"] = p.tracks
        _STORAGE["/exploration/goals"] = p.goals
        _STORAGE["/nav/status"] = nav
        _set("/path", self.navigator.path)
        _set("/error", report_error)
        frame = self._frame
        if frame.intersection is not None:
            _STORAGE["/intersection"] = frame.intersection
        if frame.place is not None:
            _STORAGE["/place"] = frame.place
        _STORAGE["/hri/replies"] = tuple(frame.replies)
        for reply in frame.replies:
            _STORAGE["/hri/reply"] = reply
            if self._awaiting is not None and reply.answers(self._awaiting):
                self._awaiting = None
            asked = reply.in_reply_to
            self.log.emit(
                t,
                "dialogue",
                role="person",
                question=reply.question,
                kind=reply.kind,
                coarse_bearing=reply.coarse_bearing,
                fine_bearing=reply.fine_bearing,
                route=list(reply.route),
                in_reply_to=asked.question if asked is not None else None,
                asked_t=asked.stamp if asked is not None else None,
            )

    # ------------------------------------------------------------------------ run --
    def start(self) -> None:
        """Write the first keys and the start event (called by :meth:`run`)."""
        course = None
        if self.config.course:
            course = tuple((float(x), float(y)) for x, y in self.sim.course_in_map_frame())
        _set("/course", course)
        goal_name = self.config.meta.get("goal")
        _set("/goal_name", goal_name)
        _STORAGE["/nav/status"] = NavStatus(0.0, NavState.IDLE)
        info = {
            "seed": self.config.seed,
            "stages": self.names,
            "course": self.config.course,
            "time_limit_s": self.config.time_limit_s,
            **{k: v for k, v in self.config.meta.items() if k != "out_dir"},
        }
        self.log.emit(0.0, "start", **info)
        if self.config.observers is not None:
            self.config.observers.hook.ace_episode_start(
                info={**info, "out_dir": str(self.out_dir) if self.out_dir else None}
            )
        for stage in self.skipped:
            self.log.emit(0.0, "stage_skipped", stage=stage, why="no behaviour reads its output")
        for name, plugin in sorted(self.names.items()):
            if plugin == "ground_truth":
                self.log.emit(0.0, "oracle", stage=name, plugin=plugin)

    def step(self) -> bool:
        """One control step; returns True when the episode has ended."""
        sim, log = self.sim, self.log
        t0 = time.perf_counter()
        frame = sim.step(self.command)
        self._frame = frame
        t = self.t = float(frame.stamp)
        self.steps += 1
        with wall.measuring():  # world-side events go to the log and observers only
            sim_events = sim.drain_events()
        self.clock.add("simulator", time.perf_counter() - t0)
        for ev in sim_events:
            ev = dict(ev)
            kind = ev.pop("type", ev.pop("event", "sim"))
            log.emit(t, "sim", event=kind, **ev)
        report = self.perception.step(frame)
        error = self._pending_error
        for exc in report.errors:
            error = exc.code.value
        for failure in report.failures:
            self._plugin_failure(t, failure)
            error = ErrorCode.PLUGIN_ERROR.value
        nav_status = _STORAGE.get("/nav/status") or NavStatus(t, NavState.IDLE)
        if self.navigator.broken is not None:
            nav_status = NavStatus(t, NavState.FAILED, self.navigator.goal, "plugin_error")
        self._score_traversability(frame)
        self._write_keys(t, error, nav_status)
        t0 = time.perf_counter()
        try:
            self.tree.tick()
        except Exception as exc:  # a behaviour raised: report it, end cleanly
            self._behaviour_failure(t, exc)
            return True
        finally:
            self.clock.add("tree", time.perf_counter() - t0)
        self._log_status_changes(t)
        self._drain_mission_events(t)
        self._speak(t)
        est = self.perception.pose if self.perception.estimate is not None else None
        with wall.measuring():  # the metrics; nothing in here reaches the robot's side
            true_pose = sim.true_pose_map()
            self.metrics.step(true_pose, est, sim.clearance(), sim.person_distance())
            self._sample(t, est, true_pose)
        if self._ended(t):
            self.command = VelocityCommand(0.0, 0.0, 0.0)
            return True
        self.command = self._navigate(t)
        if t + 1e-9 >= self._next_tick_event:
            self._next_tick_event = t + self.config.tick_event_period_s
            p = self.perception.pose
            log.emit(
                t,
                "tick",
                pose=[p.x, p.y, p.theta],
                true=[true_pose[0], true_pose[1], true_pose[2]],
                root=self.tree.root.status.value,
                nav=self.navigator.state,
            )
        return False

    def _score_traversability(self, frame: Any) -> None:
        """summary.json's trav_accuracy: every :data:`TRAV_SCORE_EVERY`-th cloud the
        traversability stage classified this step, against the simulator's labels."""
        trav, cloud = self.perception.trav, frame.cloud
        if cloud is None or trav is None or trav.stamp != cloud.stamp:
            return
        if not hasattr(self.sim, "ground"):  # a stand-in simulator without a world's ground
            return
        self._clouds += 1
        if (self._clouds - 1) % TRAV_SCORE_EVERY or len(trav.traversable) != len(cloud.points):
            return
        with wall.measuring():  # the labels are truth; only the tally keeps them
            labels = label_cloud(self.sim, cloud, self.config.shaking)
        self.trav_accuracy.add(labels, np.asarray(trav.traversable, dtype=bool))

    def _navigate(self, t: float) -> VelocityCommand:
        goal = _STORAGE.get("/nav/goal")
        if goal is not None and not isinstance(goal, NavGoal):
            goal = NavGoal(float(goal[0]), float(goal[1]))
        odom = self._frame.odometry
        p = self.perception
        scan = self._frame.scan if self._frame.scan is not None else getattr(self, "_scan", None)
        self._scan = scan
        res = self.navigator.step(
            t, p.pose, (odom.v, odom.omega), goal, p.fused, p.roadmap, scan, p.tracks,
            carriageway=p.carriageway,
        )  # fmt: skip
        for ev in res.events:
            self.log.emit(t, "nav", **ev)
            if ev.get("event") == "path_invalid":
                self._path_replaced(ev.get("at"))
        self._pending_error = res.status.error if res.error is not None else None
        if res.error is not None and hasattr(res.error, "plugin"):
            self._plugin_failure(t, res.error)  # type: ignore[arg-type]
        _STORAGE["/nav/status"] = res.status
        _set("/path", res.path)
        v, omega = res.v, res.omega
        if _STORAGE.get("/stop"):
            v, omega = 0.0, 0.0
        return VelocityCommand(v, omega, float(_STORAGE.get("/head_pan") or 0.0))

    def _path_replaced(self, at: Any) -> None:
        """Count a replaced path against the pedestrian whose body caused it, if any (the
        measuring side: whose it was is the simulator's truth)."""
        pedestrian = None
        near = getattr(self.sim, "pedestrian_near", None)  # stand-in simulators may lack it
        if at is not None and near is not None:
            with wall.measuring():
                pedestrian = near((float(at[0]), float(at[1])), PERSON_CAUSE_M)
        self.metrics.path_replaced(pedestrian)

    def _plugin_failure(self, t: float, failure: Any) -> None:
        entry = {"stage": failure.stage, "plugin": failure.plugin, "message": str(failure)}
        self.plugin_errors.append(entry)
        self.log.emit(t, "plugin_error", **entry)
        if failure.stage in NAV_STAGES and self.navigator.broken is None:
            self.navigator.fail_for_good(failure)

    def _behaviour_failure(self, t: float, exc: Exception) -> None:
        node = _raising_behaviour(exc)
        name = node.name if node is not None else "?"
        kind = getattr(node, "NAME", None) or type(node).__name__ if node is not None else "?"
        entry = {
            "stage": "behaviour",
            "plugin": kind,
            "message": f"behaviour {name!r} ({kind}) raised {type(exc).__name__}: {exc}",
        }
        self.plugin_errors.append(entry)
        self.log.emit(t, "plugin_error", node=name, **entry)
        self._log_status_changes(t)
        self.reason, self.success = ErrorCode.PLUGIN_ERROR.value, False
        self.command = VelocityCommand(0.0, 0.0, 0.0)

    def _drain_mission_events(self, t: float) -> None:
        """The events the mission's behaviours queued on ``/mission/events`` this tick (the
        route graph's ``route`` events among them) go to events.jsonl, in order."""
        queue = _STORAGE.get("/mission/events")
        self.route_graph = _STORAGE.get("/route", self.route_graph)
        drain = getattr(queue, "drain", None)
        if drain is None:
            return
        for ev in drain():
            ev = dict(ev)
            stamp = float(ev.pop("t", t))
            kind = str(ev.pop("type", "mission"))
            self.log.emit(stamp, kind, **ev)

    def _speak(self, t: float) -> None:
        say = _STORAGE.get("/hri/say")
        if say is None:
            return
        _STORAGE.pop("/hri/say", None)
        if isinstance(say, Utterance):
            # "thank you" and "excuse me" expect no reply: nothing is awaited
            no_reply = say.question in (Question.THANKS, Question.EXCUSE_ME)
            self._awaiting = None if no_reply else say
            self.sim.say(say)
            bearing = {} if say.bearing is None else {"bearing": say.bearing}
            self.log.emit(
                t, "dialogue", role="robot", question=say.question, goal=say.goal, **bearing
            )

    def _log_status_changes(self, t: float) -> None:
        prev = self._status
        for i, node in enumerate(self.nodes):
            status = node.status
            if status is not prev[i]:
                prev[i] = status
                self.log.emit(t, "behaviour", name=node.name, status=status.value)

    def _sample(self, t: float, est: Any, true_pose: Any) -> None:
        if self.steps % 5 == 1:
            e = est if est is not None else true_pose
            self.trajectory.append((t, e[0], e[1], true_pose[0], true_pose[1]))
            w = self.sim.true_pose_world()
            self.world_trajectory.append((w[0], w[1]))
        if self.recorder is not None:
            self.recorder.add(self._frame, self.command, est, true_pose)
        if self.gif is not None:
            self.gif.maybe_add(t, self.perception.fused, self.trajectory)

    def _ended(self, t: float) -> bool:
        done = _STORAGE.get("/done")
        status = self.tree.root.status
        if done is not None:
            self.reason = str(getattr(done, "value", done))
        elif status is py_trees.common.Status.SUCCESS:
            self.reason = ErrorCode.GOAL_REACHED.value
        elif status is py_trees.common.Status.FAILURE:
            nav = _STORAGE.get("/nav/status")
            self.reason = (
                (nav.error if nav is not None and nav.state is NavState.FAILED else None)
                or _STORAGE.get("/error")
                or ("plugin_error" if self.plugin_errors else "tree_failure")
            )
        elif t + 1e-9 >= self.config.time_limit_s:
            self.reason = ErrorCode.TIME_LIMIT.value
        elif self._stuck(t):
            self.reason = ErrorCode.STUCK.value
        elif self._until is not None and self._until(self):
            self.reason = "until"
        if self.reason is None:
            return False
        self.success = self.reason == ErrorCode.GOAL_REACHED.value
        return True

    def _judge_on_the_truth(self) -> None:
        """SPEC "Outcome": the tree's goal_reached counts only when the true distance to the
        goal is within the bound; otherwise the reason becomes wrong_place."""
        with wall.measuring():
            self.goal_distance_m = self.sim.goal_distance(self.config.course)
        bound = COURSE_GOAL_RADIUS_M if self.config.course else MISSION_GOAL_RADIUS_M
        there = self.goal_distance_m is not None and self.goal_distance_m <= bound
        if self.success and not there:
            self.success, self.reason = False, ErrorCode.WRONG_PLACE.value

    def _waiting_on_a_person(self, t: float) -> bool:
        """SPEC: the stuck detector does not count time while a question awaits its reply
        (up to the reply timeout) or a person is leading the robot."""
        asked = self._awaiting
        if asked is not None and t - asked.stamp < HRI_REPLY_TIMEOUT_S:
            return True
        return _STORAGE.get("/mission/leader") is not None

    def _stuck(self, t: float) -> bool:
        with wall.measuring():  # the stuck detector judges progress on the truth
            x, y, _ = self.sim.true_pose_map()
        a = self._stuck_anchor
        if a is not None and self._waiting_on_a_person(t):  # that time does not count
            self._stuck_anchor = a = (a[0], a[1], a[2] + self.config.robot.dt)
        if a is None or math.hypot(x - a[0], y - a[1]) >= self.config.stuck_distance_m:
            self._stuck_anchor = (x, y, t)
            return False
        return t - a[2] >= self.config.stuck_window_s

    def run(self, until: Callable[[Episode], bool] | None = None) -> EpisodeResult:
        """Step to an end condition (or until ``until(episode)`` holds); write outputs."""
        self._until = until
        wall0 = time.perf_counter()
        bar = self._progress_bar()
        self.start()
        try:
            last = 0.0
            while not self.step():
                if bar is not None and self.t - last >= 1.0:
                    bar.update(self.t - last)
                    last = self.t
        finally:
            if bar is not None:
                bar.close()
        self._judge_on_the_truth()
        self.log.emit(
            self.t,
            "end",
            reason=self.reason,
            success=self.success,
            goal_distance_m=rounded(self.goal_distance_m),
        )
        summary = build_summary(self, time.perf_counter() - wall0)
        write_outputs(self, summary)
        self.log.close()
        if self.config.observers is not None:
            self.config.observers.hook.ace_episode_end(summary=summary)
        return EpisodeResult(summary, Events(self.log.events), self.out_dir)

    _until: Callable[[Episode], bool] | None = None

    def _progress_bar(self) -> Any:
        show = self.config.progress
        if show is None:
            show = sys.stderr.isatty()
        if not show:
            return None
        from tqdm import tqdm

        return tqdm(
            total=self.config.time_limit_s,
            unit="sim s",
            file=sys.stderr,
            leave=False,
            bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} sim s [{elapsed}<{remaining}]",
        )


def _raising_behaviour(exc: BaseException) -> Any:
    """The innermost py_trees behaviour on the traceback of ``exc`` (None if none)."""
    tb, found = exc.__traceback__, None
    while tb is not None:
        candidate = tb.tb_frame.f_locals.get("self")
        if isinstance(candidate, _Behaviour):
            found = candidate
        tb = tb.tb_next
    return found


def run_episode(
    config: EpisodeConfig, until: Callable[[Episode], bool] | None = None
) -> EpisodeResult:
    """Build and run one episode (see :class:`Episode`)."""
    return Episode(config).run(until)
