"""pytest plugin and helpers for people who test missions and plugins (SPEC "Tests users write").

What it is: registered as the ``ace_bt`` pytest plugin (``pytest11`` entry point), it gives

- ``ace_world`` — build a world from a dict or a file: ``ace_world({...})``,
  ``ace_world("worlds/tiny.yaml", pedestrians=[...])`` (keyword arguments replace top-level
  keys);
- ``ace_dialogue`` — script a pedestrian: ``ace_dialogue(world_dict, "anna", [{"ask":
  "direction", "point_to": "I3", "route": ["left"]}])`` returns the world dict with that
  script inline;
- ``ace_episode`` — run an episode to an end condition (``until=until_event("dialogue")``
  stops at the first matching event) and get an
  :class:`~ace_bt.runner.episode.EpisodeResult` whose ``events`` answer
  ``events.of("dialogue")`` and ``events.assert_order(...)``;
- ``ace_registry`` — the plugin registry; ``ace_blackboard`` — a cleared py_trees blackboard;

and :func:`check_plugin` for plugin authors (as Gymnasium ships ``check_env``). What it is not:
the runner — fixtures only assemble and call it. Imports are lazy so that loading this pytest
plugin costs nothing in test sessions that do not use it.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

__all__ = ["check_plugin", "make_world", "run_test_episode", "script_pedestrian", "until_event"]


# ============================================================================ helpers ==


def make_world(source: Mapping[str, Any] | str | Path, **replace: Any) -> Any:
    """A validated WorldSpec from a dict or a file, with top-level keys replaced."""
    from ace_bt.sim import load_world
    from ace_bt.yamlio import load_yaml

    if isinstance(source, (str, Path)):
        if not replace:
            return load_world(source)
        doc, origin = dict(load_yaml(source)), str(source)
    else:
        doc, origin = copy.deepcopy(dict(source)), None
    doc.update(replace)
    return load_world(doc, source=origin or "test world")


def script_pedestrian(world: Mapping[str, Any], pedestrian: str, answers: list[Any]) -> dict:
    """A copy of a world dict whose pedestrian ``pedestrian`` follows ``answers`` (inline)."""
    doc = copy.deepcopy(dict(world))
    peds = doc.get("pedestrians") or []
    for ped in peds:
        if ped.get("id") == pedestrian:
            ped["dialogue"] = {"answers": list(answers)}
            return doc
    known = ", ".join(str(p.get("id")) for p in peds) or "none"
    raise KeyError(f"no pedestrian {pedestrian!r} in the world (pedestrians: {known})")


def until_event(type_: str, **match: Any) -> Callable[[Any], bool]:
    """An ``until`` predicate: stop once an event of ``type_`` with fields ``match`` was
    logged, e.g. ``until=until_event("dialogue", role="person")``."""

    def done(episode: Any) -> bool:
        return any(
            e["type"] == type_ and all(e.get(k) == v for k, v in match.items())
            for e in reversed(episode.log.events)
        )

    return done


def run_test_episode(
    world: Any,
    *,
    tree: Any = None,
    stages: Mapping[str, Any] | None = None,
    params: Mapping[str, Any] | None = None,
    registry: Any = None,
    seed: int = 0,
    course: bool = False,
    time_limit_s: float = 60.0,
    until: Callable[[Any], bool] | None = None,
    out_dir: str | Path | None = None,
    **config: Any,
) -> Any:
    """Run one episode for a test and return its EpisodeResult.

    Args:
        world: a WorldSpec, a world dict or a world file.
        tree: a tree file, a TreeSpec, a py_trees tree or a root behaviour (default: the
            course tree when ``course`` is set).
        stages: stage → plugin name, as in an experiment file (others: SPEC defaults;
            optional stages whose default is not installed are skipped).
        params: plugin or stage name → parameter mapping.
        registry: a :class:`ace_bt.plugins.Registry` (default: the installed plugins).
        seed: the episode seed.
        course: put the world's course on ``/course``.
        time_limit_s: simulated seconds.
        until: stop early when ``until(episode)`` holds (reason ``until``).
        out_dir: where outputs go (None: in memory only).
        **config: further :class:`ace_bt.runner.episode.EpisodeConfig` fields.
    """
    from ace_bt.experiment import Experiment, WorldSource
    from ace_bt.paths import data_dir
    from ace_bt.plugins import Registry, make_plugin_manager
    from ace_bt.runner.episode import EpisodeConfig, run_episode
    from ace_bt.tree import load_tree

    if registry is None:
        registry = Registry.collect(make_plugin_manager())
    if not hasattr(world, "goal_name"):
        world = make_world(world)
    exp = Experiment(
        "test", None, (WorldSource(),), None, (seed,), dict(stages or {}), dict(params or {})
    )
    selections = exp.selections(registry)
    if tree is None and course:
        tree = data_dir("trees") / "course.yaml"
    if isinstance(tree, (str, Path)):
        tree = load_tree(tree, registry.behaviours)
    cfg = EpisodeConfig(
        world=world,
        selections=selections,
        tree=tree,
        seed=seed,
        course=course,
        time_limit_s=time_limit_s,
        out_dir=Path(out_dir) if out_dir is not None else None,
        progress=False,
        meta={"world": world.name, "goal": world.goal_name},
        **config,
    )
    return run_episode(cfg, until)


# ============================================================================ fixtures ==


@pytest.fixture
def ace_blackboard() -> Iterator[Any]:
    """The py_trees blackboard, cleared before and after the test."""
    from py_trees.blackboard import Blackboard

    Blackboard.clear()
    yield Blackboard
    Blackboard.clear()


@pytest.fixture
def ace_registry() -> Any:
    """The registry of installed plugins and behaviours."""
    from ace_bt.plugins import Registry, make_plugin_manager

    return Registry.collect(make_plugin_manager())


@pytest.fixture
def ace_world() -> Callable[..., Any]:
    """``ace_world(dict_or_file, **replace)`` → a validated WorldSpec."""
    return make_world


@pytest.fixture
def ace_dialogue() -> Callable[..., dict]:
    """``ace_dialogue(world_dict, pedestrian_id, answers)`` → the world dict, scripted."""
    return script_pedestrian


@pytest.fixture
def ace_episode(tmp_path: Path) -> Callable[..., Any]:
    """``ace_episode(world, tree=..., stages=..., until=...)`` → an EpisodeResult (outputs in
    the test's tmp_path/episode)."""

    def run(world: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("out_dir", tmp_path / "episode")
        return run_test_episode(world, **kwargs)

    return run


# ======================================================================= check_plugin ==


class _SyntheticOracle:
    """Ground truth of the synthetic smoke inputs: a free room, the robot on its path."""

    def __init__(self) -> None:
        from ace_bt.geometry import Pose2D

        self.pose = Pose2D(0.0, 0.0, 0.0)

    def true_pose(self) -> Any:
        return self.pose

    def truth_grid(self, resolution: float) -> Any:
        grid = _room(resolution).grid
        return grid

    def points_traversable(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points)[:, 2] < 0.05


def _room(resolution: float = 0.1, stamp: float = 0.0) -> Any:
    """A 10 m × 10 m observed room with walls and a wall across the middle (with a gap)."""
    from ace_bt.grid import OccupancyGrid
    from ace_bt.messages import FusedGrid

    g = OccupancyGrid.empty(-5.0, -5.0, 5.0, 5.0, resolution)
    g.prob[:] = 0.05
    g.observed[:] = True
    n = g.shape[0]
    g.prob[:2, :] = g.prob[-2:, :] = g.prob[:, :2] = g.prob[:, -2:] = 0.95
    g.prob[: n // 2 - 10, n // 2 : n // 2 + 2] = 0.95
    return FusedGrid(stamp, g, (0, n, 0, n))


def _smoke(stage: str, obj: Any, oracle: _SyntheticOracle) -> list[Any]:
    """Call one stage object on a few steps of synthetic input; returns its outputs."""
    from ace_bt.geometry import Pose2D, Pose3D
    from ace_bt.messages import LaserScan, Odometry, Path, PersonDetections, PointCloud

    outs: list[Any] = []
    angles = np.radians(np.arange(-90, 91))
    for k in range(6):
        t = 0.05 * (k + 1)
        pose = Pose2D(0.1 * k, 0.0, 0.0)
        oracle.pose = pose
        if stage == "slam":
            wall = 4.0 - pose.x
            with np.errstate(divide="ignore"):
                r = np.where(np.abs(angles) < 1.3, wall / np.cos(angles), 30.0)
            scan = LaserScan(
                t, -math.pi / 2, math.pi / 180, np.minimum(r, 30.0), 30.0, Pose2D(0, 0, 0), 0.12
            )
            outs.append(obj.update(Odometry(t, pose, 2.0, 0.0), scan))
        elif stage == "traversability":
            xs, ys = np.meshgrid(np.linspace(2.0, 3.0, 20), np.linspace(-1.0, 1.0, 12))
            pts = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, -1.0)], axis=1)
            pts[::7, 2] = -0.6  # something 40 cm high
            outs.append(obj.update(PointCloud(t, pts, Pose3D(0, 0, 1.0, 0, 0, 0)), pose))
        elif stage == "fusion":
            gb = _room(0.1, t).grid
            outs.append(obj.update(gb, None if k == 0 else gb.copy(), t))
        elif stage == "tracking":
            det = PersonDetections(t, np.array([[3.0 - 0.05 * k, 1.0]]), 0.0, math.radians(60))
            outs.append(tuple(obj.update(det if k % 2 == 0 else None, pose, t)))
        elif stage == "roadmap":
            outs.append(obj.update(_room(0.1, t)))
        elif stage == "planner":
            outs.append(obj.plan(_room(0.1, t), None, (-3.0, -3.0), (3.0, -3.0)))
        elif stage == "local":
            path = Path(t, np.array([[0.0, 0.0], [5.0, 0.0]]))
            scan = LaserScan(
                t, -math.pi / 2, math.pi / 180, np.full(181, 30.0), 30.0, Pose2D(0, 0, 0), 0.12
            )
            if callable(getattr(obj, "observe_map", None)):  # optional (LocalStage)
                obj.observe_map(_room(0.1, t))
            v, w = obj.command(pose, (0.2, 0.0), path, scan, (), t)
            if not (math.isfinite(v) and math.isfinite(w)):
                raise AssertionError(f"local stage returned a non-finite command {(v, w)}")
            outs.append((float(v), float(w)))
        elif stage == "exploration":
            fused = _room(0.1, t)
            fused.grid.observed[:, fused.grid.shape[1] // 2 :] = False
            outs.append(tuple(obj.goals(fused, pose, t)))
    return outs


def _fingerprint(value: Any) -> Any:
    """A comparable, hashable picture of a stage output."""
    if isinstance(value, np.ndarray):
        return (value.shape, str(value.dtype), value.tobytes())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (
            type(value).__name__,
            *(_fingerprint(getattr(value, f.name)) for f in dataclasses.fields(value)),
        )
    if isinstance(value, (list, tuple)):
        return tuple(_fingerprint(v) for v in value)
    if isinstance(value, dict):
        return tuple(sorted((str(k), _fingerprint(v)) for k, v in value.items()))
    if isinstance(value, float):
        return repr(value)
    return value


_OUTPUT_TYPES = {
    "slam": "PoseEstimate",
    "traversability": "TraversabilityEstimate",
    "fusion": "FusedGrid",
    "roadmap": "Roadmap",
    "planner": "Path",
}


def _check_descriptor(plugin: Any) -> list[str]:
    problems = []
    if not isinstance(plugin.name, str) or not plugin.name.isidentifier():
        problems.append(f"name {plugin.name!r} is not a snake_case identifier")
    if not plugin.summary:
        problems.append(f"{plugin.name}: no summary (shown by `ace-bt plugins`)")
    if not callable(plugin.factory):
        problems.append(f"{plugin.name}: factory is not callable")
    params = plugin.params
    if not dataclasses.is_dataclass(params):
        problems.append(f"{plugin.name}: params {params!r} is not a dataclass")
        return problems
    if not params.__dataclass_params__.frozen:  # type: ignore[attr-defined]
        problems.append(f"{plugin.name}: params dataclass {params.__name__} is not frozen")
    for f in dataclasses.fields(params):
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            problems.append(f"{plugin.name}: parameter {f.name!r} has no default")
    return problems


def _check_stage_plugin(plugin: Any, seed: int) -> list[str]:
    from ace_bt import messages
    from ace_bt.errors import StageError
    from ace_bt.plugins import Selection, build_stage
    from ace_bt.stages import StageContext

    problems = _check_descriptor(plugin)
    if problems:
        return problems
    runs = []
    for _ in range(2):
        oracle = _SyntheticOracle()
        ctx = StageContext(
            rng=np.random.default_rng(seed),
            oracle=oracle if plugin.name == "ground_truth" else None,
        )
        try:
            obj = build_stage(Selection(plugin, plugin.params()), ctx)
            outs = _smoke(plugin.stage, obj, oracle)
        except StageError as exc:
            return [f"{plugin.stage}/{plugin.name}: smoke call failed: {exc}"]
        except AssertionError as exc:
            return [f"{plugin.stage}/{plugin.name}: {exc}"]
        except Exception as exc:
            return [f"{plugin.stage}/{plugin.name}: raised {type(exc).__name__}: {exc}"]
        expected = _OUTPUT_TYPES.get(plugin.stage)
        if expected is not None:
            cls = getattr(messages, expected)
            for out in outs:
                if not isinstance(out, cls):
                    return [
                        f"{plugin.stage}/{plugin.name}: returned {type(out).__name__}, "
                        f"expected {expected}"
                    ]
        runs.append(_fingerprint(outs))
    if runs[0] != runs[1]:
        problems.append(
            f"{plugin.stage}/{plugin.name}: not deterministic — two builds with seed {seed} gave "
            "different outputs on the same input (use ctx.rng, never global random state)"
        )
    return problems


def _check_behaviour(name: str, cls: Any) -> list[str]:
    from ace_bt.tree.behaviour import AceBehaviour

    if not (isinstance(cls, type) and issubclass(cls, AceBehaviour)):
        return [f"behaviour {name!r}: {cls!r} is not an AceBehaviour subclass"]
    if not name.isidentifier() or name != name.lower():
        return [f"behaviour {name!r}: NAME must be snake_case"]
    problems = []
    if not dataclasses.is_dataclass(cls.Params):
        problems.append(f"behaviour {name!r}: Params is not a dataclass")
    for port in cls.DEFAULT_KEYS:
        if port not in cls.INPUT_PORTS and port not in cls.OUTPUT_PORTS:
            problems.append(f"behaviour {name!r}: DEFAULT_KEYS names unknown port {port!r}")
    required = [
        f.name
        for f in dataclasses.fields(cls.Params)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]
    if not required and not problems:  # with required parameters only a tree can build it
        try:
            cls(name=name)
        except Exception as exc:
            problems.append(f"behaviour {name!r}: cannot be built with default params: {exc}")
    return problems


def check_plugin(plugin: Any, *, seed: int = 0) -> list[str]:
    """Check a plugin (a module or object with ``@hookimpl`` functions) the way ace-bt uses it.

    Registers it alone in a plugin manager (``check_pending``: no misspelt hooks), calls every
    hook it implements, validates each :class:`~ace_bt.StagePlugin` descriptor (name, summary,
    a frozen params dataclass whose fields all have defaults), builds each stage with default
    parameters and checks its stage protocol, runs a smoke call on small synthetic input, and
    checks that two builds with the same seed give the same outputs. Behaviours are checked to
    be AceBehaviour subclasses that build with default parameters.

    Returns:
        One line per checked item (what was checked).

    Raises:
        AssertionError: listing every problem found.
    """
    from ace_bt.plugins import PluginLoadError, Registry, check, make_plugin_manager

    pm = make_plugin_manager(autoload=False)
    name = getattr(plugin, "__name__", type(plugin).__name__)
    pm.register(plugin, name=name)
    try:
        check(pm)
        registry = Registry.collect(pm)
    except PluginLoadError as exc:
        raise AssertionError(str(exc)) from None
    hooks = [h.name for h in pm.get_hookcallers(plugin) or []]
    if not hooks:
        raise AssertionError(f"{name}: implements no ace_bt hook (forgot @hookimpl?)")
    problems: list[str] = []
    checked: list[str] = []
    for stage, plugins in registry.stages.items():
        for p in plugins.values():
            problems.extend(_check_stage_plugin(p, seed))
            checked.append(f"{stage}/{p.name}: descriptor, protocol, smoke call, determinism")
    for bname, cls in registry.behaviours.items():
        problems.extend(_check_behaviour(bname, cls))
        checked.append(f"behaviour {bname}")
    if problems:
        raise AssertionError(f"check_plugin({name}):\n  " + "\n  ".join(problems))
    return checked
