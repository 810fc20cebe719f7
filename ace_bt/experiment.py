"""Experiment files (SPEC "Experiment format"): which worlds, tree, seeds and plugins to run.

What it is: :func:`load_experiment` (structure, types and paths, each mistake an
:class:`~ace_bt.errors.InputError` with file, line, key and a "did you mean"),
:meth:`Experiment.selections` (one :class:`~ace_bt.plugins.Selection` per stage for a variant,
checked against the :class:`~ace_bt.plugins.Registry`: unknown stage or plugin, unknown or
mistyped parameter), :func:`validate_experiment` (everything, including the worlds and the
tree, without running anything) and :func:`default_experiment`. What it is not: the runner or
the sweep (:mod:`ace_bt.runner`, :mod:`ace_bt.sweep`).

Format::

    experiment: planner-comparison
    world: ../worlds/munich_mini.yaml   # or a list, or {generate: {blocks: [3, 3], seed: 5}}
    tree: ../trees/ace_mission.yaml     # optional (default: the mission tree); unused with --course
    seeds: [1, 2, 3]                    # optional (default [0]); integers >= 0
    stages: {slam: rbpf_grid, planner: visibility_voronoi}    # one plugin per stage; null skips
    params: {rbpf_grid: {particles: 30}}                      # by plugin name, or by stage name
    variants:                                                 # optional; the sweep runs
      - {name: diffusion, stages: {planner: diffusion}}       # variants × seeds × worlds
      - {name: vis-vor}
    course: true                        # extension: run the world's course instead of the tree
    time_limit_s: 300                   # extension: default time limit of its episodes
    shaking: true                       # extension: shake the LMS400 (SPEC); a variant may too

Stages not named take :data:`ace_bt.stages.DEFAULT_PLUGINS`; a default that is not installed
is skipped when the stage is optional (traversability, tracking, roadmap, exploration) and an
error when navigation needs it (slam, fusion, planner, local). Paths resolve relative to the
experiment file.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ace_bt.errors import InputError, InputErrors
from ace_bt.paths import DEFAULT_TREE, DEFAULT_WORLD, data_dir
from ace_bt.plugins import Registry, Selection
from ace_bt.stages import DEFAULT_PLUGINS, STAGE_NAMES
from ace_bt.validation import (
    SEED_RULE,
    build_dataclass,
    did_you_mean,
    expect_keys,
    expect_kind,
    is_seed,
    referred,
)
from ace_bt.yamlio import line_of, load_yaml, resolve_path

log = logging.getLogger(__name__)

TOP_REQUIRED = ("experiment",)
TOP_OPTIONAL = (
    "description",
    "world",
    "tree",
    "seeds",
    "stages",
    "params",
    "variants",
    "course",
    "time_limit_s",
    "shaking",
)
REQUIRED_STAGES = ("slam", "fusion", "planner", "local")
"""Stages navigation cannot run without."""
SKIP = (None, "none")


@dataclass(frozen=True)
class WorldSource:
    """Where a world comes from: a file, or a generated city (``blocks`` default 3 x 3)."""

    path: Path | None = None
    blocks: tuple[int, int] | None = None
    seed: int = 0
    knowledge: bool = False
    """Generated: people's knowledge drawn by ace_bt.sim.knowledge (issue 15's rates)."""
    goal_hops: tuple[int, int] | None = None
    """Generated: the goal this many intersections from the start."""
    waiting: float = 0.0
    """Generated: the share of crossing ends where someone waits to cross."""

    @property
    def name(self) -> str:
        """How messages name it: the file, or the generator's label."""
        return str(self.path) if self.path is not None else self.label

    @property
    def label(self) -> str:
        """A short name for tables and folders."""
        if self.path is not None:
            return self.path.stem
        assert self.blocks is not None
        return f"gen{self.blocks[0]}x{self.blocks[1]}s{self.seed}"

    def load(self) -> Any:
        """The validated WorldSpec (InputError on bad input)."""
        from ace_bt.sim import generate_world, load_world

        if self.path is not None:
            return load_world(self.path)
        return load_world(
            generate_world(self.blocks, self.seed, params=self.gen_params()), source=self.label
        )

    def gen_params(self) -> Any:
        """The generator's options this source asks for (None: its defaults)."""
        if not self.knowledge and self.goal_hops is None and not self.waiting:
            return None
        from ace_bt.sim.generate import GenParams
        from ace_bt.sim.knowledge import KnowledgeRates

        return GenParams(
            knowledge=KnowledgeRates() if self.knowledge else None,
            goal_hops=self.goal_hops,
            waiting=self.waiting,
        )


@dataclass(frozen=True)
class Variant:
    """One named change of the base stages and parameters."""

    name: str
    stages: Mapping[str, Any] = field(default_factory=dict)
    params: Mapping[str, Any] = field(default_factory=dict)
    shaking: bool | None = None  # None: the experiment's


@dataclass(frozen=True)
class Experiment:
    """A loaded experiment file (mappings keep their YAML line numbers)."""

    name: str
    file: str | None
    worlds: tuple[WorldSource, ...]
    tree: Path | None
    seeds: tuple[int, ...]
    stages: Mapping[str, Any]
    params: Mapping[str, Any]
    variants: tuple[Variant, ...] = ()
    course: bool = False
    time_limit_s: float | None = None
    shaking: bool = False

    def variant(self, name: str | None) -> Variant | None:
        """The named variant (None: the base); unknown names are an InputError."""
        if name is None:
            return None
        for v in self.variants:
            if v.name == name:
                return v
        names = [v.name for v in self.variants]
        raise InputError(
            f"unknown variant {name!r} (known: {', '.join(names) or 'none'})",
            self.file,
            None,
            "variants",
            did_you_mean(name, names),
        )

    def shaking_for(self, variant: str | None = None) -> bool:
        """Whether the variant's episodes shake the LMS400 (its own ``shaking``, else the
        experiment's)."""
        names = [v.name for v in self.variants]
        if variant is None or (variant == "base" and "base" not in names):
            return self.shaking
        own = self.variant(variant).shaking  # type: ignore[union-attr]
        return self.shaking if own is None else own

    def variant_names(self) -> list[str]:
        """The names the sweep runs (the base alone when there are no variants)."""
        return [v.name for v in self.variants] or ["base"]

    def selections(self, registry: Registry, variant: str | None = None) -> dict[str, Selection]:
        """One checked Selection per stage that runs (module docstring for the rules)."""
        names = [v.name for v in self.variants]
        base = variant is None or (variant == "base" and "base" not in names)
        var = None if base else self.variant(variant)
        chosen: dict[str, tuple[Any, Any]] = {s: (DEFAULT_PLUGINS[s], None) for s in STAGE_NAMES}
        explicit: set[str] = set()
        for stages in (self.stages, var.stages if var else {}):
            for stage, name in stages.items():
                _check_stage(registry, stage, stages, self.file)
                chosen[stage] = (name, stages)
                explicit.add(stage)
        params = _merge_params(self.params, var.params if var else {})
        _check_param_keys(registry, params, self.file)
        out: dict[str, Selection] = {}
        for stage in STAGE_NAMES:
            name, where = chosen[stage]
            if name in SKIP:
                if stage in REQUIRED_STAGES:
                    raise InputError(
                        f"stage {stage!r} cannot be skipped (navigation needs it)",
                        self.file,
                        line_of(where, stage),
                        f"stages.{stage}",
                    )
                continue
            if not isinstance(name, str):
                raise InputError(
                    f"a stage names one plugin (a string), got {name!r}",
                    self.file,
                    line_of(where, stage),
                    f"stages.{stage}",
                )
            if stage not in explicit and name not in registry.stages[stage]:
                if stage in REQUIRED_STAGES:
                    known = ", ".join(sorted(registry.stages[stage])) or "none"
                    raise InputError(
                        f"the default {stage} plugin {name!r} is not installed (installed: "
                        f"{known}); name one in the experiment's stages",
                        self.file,
                        None,
                        "stages",
                    )
                log.info("stage %s skipped: default plugin %r not installed", stage, name)
                continue
            p, p_where = params.get(name, params.get(stage, (None, None)))
            line = line_of(p_where, name) or line_of(p_where, stage) or line_of(where, stage)
            out[stage] = Selection.build(registry, stage, name, p, file=self.file, line=line)
        return out


def _check_stage(registry: Registry, stage: Any, where: Any, file: str | None) -> None:
    if stage not in STAGE_NAMES:
        raise InputError(
            f"unknown stage {stage!r} (stages: {', '.join(STAGE_NAMES)})",
            file,
            line_of(where, stage),
            f"stages.{stage}",
            did_you_mean(str(stage), STAGE_NAMES),
        )


def _merge_params(*layers: Mapping[str, Any]) -> dict[str, tuple[Any, Any]]:
    """key → (merged mapping, the YAML mapping naming it) — later layers override keys."""
    out: dict[str, tuple[Any, Any]] = {}
    for layer in layers:
        for key, value in layer.items():
            if key in out and isinstance(out[key][0], dict) and isinstance(value, dict):
                merged = type(value)(out[key][0])
                merged.update(value)
                for attr in ("file", "line", "key_lines"):
                    if hasattr(value, attr):
                        setattr(merged, attr, getattr(value, attr))
                out[key] = (merged, layer)
            else:
                out[key] = (value, layer)
    return out


def _check_param_keys(registry: Registry, params: Mapping[str, Any], file: str | None) -> None:
    """Every params key names a plugin or a stage; a plugin's mapping fits its dataclass
    even when no stage of this variant uses it (so a typo never hides)."""
    plugins = {n for s in registry.stages.values() for n in s}
    for key, (value, where) in params.items():
        if key in plugins and key != "ground_truth":  # ground_truth: two stages, checked on use
            for stage_plugins in registry.stages.values():
                if key in stage_plugins:
                    build_dataclass(
                        stage_plugins[key].params,
                        value,
                        file=file,
                        where=f"params.{key}",
                        line=line_of(where, key),
                    )
        if key not in plugins and key not in STAGE_NAMES:
            raise InputError(
                f"params for unknown plugin {key!r}",
                file,
                line_of(where, key),
                f"params.{key}",
                did_you_mean(str(key), sorted(plugins | set(STAGE_NAMES))),
            )


# ============================================================================ loading ==


def _err(msg: str, file: str | None, where_map: Any, key: Any, path: str) -> InputError:
    return InputError(msg, file, line_of(where_map, key), path)


def _worlds(doc: Any, file: str | None) -> tuple[WorldSource, ...]:
    if "world" not in doc:
        return (WorldSource(path=data_dir("worlds") / DEFAULT_WORLD),)
    value = doc["world"]
    items = value if isinstance(value, list) else [value]
    if not items:
        raise _err("an empty list of worlds", file, doc, "world", "world")
    out = []
    for i, item in enumerate(items):
        where = f"world[{i}]" if isinstance(value, list) else "world"
        holder, key = (value, i) if isinstance(value, list) else (doc, "world")
        if isinstance(item, str):
            path = resolve_path(item, file)
            if not path.is_file():
                raise _err(f"no such world file: {path}", file, holder, key, where)
            out.append(WorldSource(path=path))
        elif isinstance(item, dict) and set(item) == {"generate"}:
            gen = item["generate"]
            expect_keys(
                gen,
                required=("seed",),
                optional=("blocks", "knowledge", "goal_hops", "waiting"),
                file=file,
                where=f"{where}.generate",
            )
            blocks, seed = gen.get("blocks", [3, 3]), gen["seed"]
            if not (
                isinstance(blocks, list)
                and len(blocks) == 2
                and all(isinstance(b, int) and not isinstance(b, bool) and b > 0 for b in blocks)
            ):
                raise _err(
                    "blocks must be two positive integers, e.g. [3, 3]",
                    file,
                    gen,
                    "blocks",
                    f"{where}.generate.blocks",
                )
            if not is_seed(seed):
                raise _err(
                    f"{SEED_RULE}, got {seed!r}", file, gen, "seed", f"{where}.generate.seed"
                )
            knowledge, hops = gen.get("knowledge", False), gen.get("goal_hops")
            if not isinstance(knowledge, bool):
                raise _err(
                    "knowledge is true or false (people's knowledge drawn from the seed)",
                    file,
                    gen,
                    "knowledge",
                    f"{where}.generate.knowledge",
                )
            if hops is not None and not (
                isinstance(hops, list)
                and len(hops) == 2
                and all(isinstance(h, int) and not isinstance(h, bool) for h in hops)
                and 0 <= hops[0] <= hops[1]
            ):
                raise _err(
                    "goal_hops is [low, high] intersections, 0 <= low <= high, e.g. [4, 8]",
                    file,
                    gen,
                    "goal_hops",
                    f"{where}.generate.goal_hops",
                )
            waiting = gen.get("waiting", 0.0)
            if not (
                isinstance(waiting, (int, float))
                and not isinstance(waiting, bool)
                and 0.0 <= waiting <= 1.0
            ):
                raise _err(
                    "waiting is the share of crossing ends where someone waits to cross, "
                    "0 to 1, e.g. 0.25",
                    file,
                    gen,
                    "waiting",
                    f"{where}.generate.waiting",
                )
            out.append(
                WorldSource(
                    blocks=(blocks[0], blocks[1]),
                    seed=seed,
                    knowledge=knowledge,
                    goal_hops=(hops[0], hops[1]) if hops is not None else None,
                    waiting=float(waiting),
                )
            )
        else:
            raise _err(
                "a world is a file path or {generate: {blocks: [N, M], seed: S}}",
                file,
                holder,
                key,
                where,
            )
    return tuple(out)


def _flag(doc: Any, key: str, file: str | None, where: str) -> bool | None:
    """An optional true/false key (None when absent)."""
    value = doc.get(key)
    if value is not None and not isinstance(value, bool):
        raise _err(f"{key} must be true or false, got {value!r}", file, doc, key, where)
    return value


def _mapping(doc: Any, key: str, file: str | None, where: str) -> Mapping[str, Any]:
    value = doc.get(key)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise _err(f"{key} must be a mapping", file, doc, key, where)
    return value


def _params(doc: Any, file: str | None, where: str) -> Mapping[str, Any]:
    params = _mapping(doc, "params", file, where)
    for key, value in params.items():
        if value is not None and not isinstance(value, dict):
            raise _err("parameters of a plugin are a mapping", file, params, key, f"{where}.{key}")
    return params


def _variants(doc: Any, file: str | None) -> tuple[Variant, ...]:
    value = doc.get("variants")
    if value is None:
        return ()
    if not isinstance(value, list):
        raise _err("variants must be a list", file, doc, "variants", "variants")
    out, seen = [], set()
    for i, item in enumerate(value):
        where = f"variants[{i}]"
        expect_keys(
            item,
            required=("name",),
            optional=("stages", "params", "description", "shaking"),
            file=file,
            where=where,
        )
        name = item["name"]
        if not isinstance(name, str) or not name:
            raise _err("a variant name is a non-empty string", file, item, "name", f"{where}.name")
        if name in seen:
            raise _err(f"duplicate variant name {name!r}", file, item, "name", f"{where}.name")
        seen.add(name)
        out.append(
            Variant(
                name,
                _mapping(item, "stages", file, f"{where}.stages"),
                _params(item, file, f"{where}.params"),
                _flag(item, "shaking", file, f"{where}.shaking"),
            )
        )
    return tuple(out)


def load_experiment(path: str | Path) -> Experiment:
    """Load an experiment file (structure, types, paths; plugins are checked later).

    Raises:
        InputError: the first mistake, with file, line and key.
    """
    doc = load_yaml(path)
    file = str(path)
    if not isinstance(doc, dict):
        raise InputError("an experiment file is a mapping with `experiment: NAME`", file, 1)
    expect_kind(doc, "experiment", file)
    expect_keys(doc, required=TOP_REQUIRED, optional=TOP_OPTIONAL, file=file)
    name = doc["experiment"]
    if not isinstance(name, str) or not name:
        raise _err(
            "the experiment name is a non-empty string", file, doc, "experiment", "experiment"
        )
    tree = None
    if doc.get("tree") is not None:
        if not isinstance(doc["tree"], str):
            raise _err("tree is a file path", file, doc, "tree", "tree")
        tree = resolve_path(doc["tree"], file)
        if not tree.is_file():
            raise _err(f"no such tree file: {tree}", file, doc, "tree", "tree")
    seeds: Any = doc.get("seeds", [0])
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        seeds = [seeds]
    if (
        not isinstance(seeds, list)
        or not seeds
        or not all(isinstance(s, int) and not isinstance(s, bool) for s in seeds)
    ):
        raise _err("seeds must be a list of integers", file, doc, "seeds", "seeds")
    for i, s in enumerate(seeds):
        if not is_seed(s):
            listed = isinstance(doc["seeds"], list)
            holder, key = (doc["seeds"], i) if listed else (doc, "seeds")
            raise _err(
                f"{SEED_RULE}, got {s}", file, holder, key, f"seeds[{i}]" if listed else "seeds"
            )
    course = doc.get("course", False)
    if not isinstance(course, bool):
        raise _err("course must be true or false", file, doc, "course", "course")
    limit = doc.get("time_limit_s")
    if limit is not None and (
        isinstance(limit, bool) or not isinstance(limit, (int, float)) or limit <= 0
    ):
        raise _err(
            "time_limit_s must be a positive number", file, doc, "time_limit_s", "time_limit_s"
        )
    return Experiment(
        name=name,
        file=file,
        worlds=_worlds(doc, file),
        tree=tree,
        seeds=tuple(seeds),
        stages=_mapping(doc, "stages", file, "stages"),
        params=_params(doc, file, "params"),
        variants=_variants(doc, file),
        course=course,
        time_limit_s=float(limit) if limit is not None else None,
        shaking=bool(_flag(doc, "shaking", file, "shaking")),
    )


def no_course(world: str) -> str:
    """What a course run on a world without a course says (the CLI and validate)."""
    return f"{world} has no course: give a world with a `course:` list, or run its mission"


def default_experiment(world: str | Path | None = None) -> Experiment:
    """The experiment a bare ``ace-bt run`` uses when no file is given: SPEC defaults."""
    tree = data_dir("trees") / DEFAULT_TREE
    return Experiment(
        name="default",
        file=None,
        worlds=(WorldSource(path=Path(world) if world else data_dir("worlds") / DEFAULT_WORLD),),
        tree=tree if tree.is_file() else None,
        seeds=(0,),
        stages={},
        params={},
    )


def validate_experiment(path: str | Path, registry: Registry) -> list[InputError]:
    """Every error of an experiment file: structure, each variant's plugins and parameters,
    its worlds and its tree. Runs nothing."""
    try:
        exp = load_experiment(path)
    except InputError as exc:
        return [exc]
    errors: list[InputError] = []
    for name in [None, *(v.name for v in exp.variants)]:
        try:
            exp.selections(registry, name)
        except InputError as exc:
            if not any(str(exc) == str(e) for e in errors):
                errors.append(exc)
    doc = load_yaml(path)  # again, for the lines that name the worlds and the tree
    for i, source in enumerate(exp.worlds):
        listed = isinstance(doc.get("world"), list)
        line = line_of(doc["world"], i) if listed else line_of(doc, "world")
        try:
            world = source.load()
        except InputError as exc:
            errors.append(referred(exc, exp.file, line, f"world[{i}]" if listed else "world"))
            continue
        except InputErrors as exc:
            errors.extend(exc.errors)
            continue
        if exp.course and not world.course:
            line = line_of(doc, "course")
            errors.append(InputError(no_course(source.name), exp.file, line, "course"))
    if exp.tree is not None:
        from ace_bt.tree import validate_tree_file

        for exc in validate_tree_file(exp.tree, registry.behaviours):
            errors.append(referred(exc, exp.file, line_of(doc, "tree"), "tree"))
    return errors
