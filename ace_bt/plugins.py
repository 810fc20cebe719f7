"""The plugin manager, the registry of stage plugins and behaviours, and the typed wrapper the
runner calls stages through.

What it is: :func:`make_plugin_manager` (hookspecs, the "ace_bt" entry points — built-ins
included — ``check_pending``, optional tracing with ``ACE_BT_TRACE=1``);
:func:`make_observer_manager`, the separate manager of episode observers (the
:class:`ace_bt.hookspecs.ObserverSpecs` hooks, the "ace_bt.observers" entry points), kept apart
so that no hook hands an event or a true pose to the robot's side (a plugin implementing hooks
of both managers is rejected by either, naming it); :class:`Registry`,
what the hooks registered, by stage and name; :class:`Stages`, the chosen stage objects
behind typed methods that contain a plugin's unexpected exception as :class:`PluginFailure`
(documented :class:`ace_bt.errors.StageError` subclasses pass through). What it is not: the
experiment format (which plugin to choose is :mod:`ace_bt.experiment`'s job).
"""

from __future__ import annotations

import inspect
import logging
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import pluggy

from ace_bt import PROJECT_NAME, hookspecs
from ace_bt.errors import ErrorCode, InputError, StageError
from ace_bt.stages import STAGE_NAMES, STAGE_PROTOCOLS, StageContext, StagePlugin
from ace_bt.validation import build_dataclass, did_you_mean

log = logging.getLogger(__name__)

STAGE_HOOKS = {stage: f"ace_{stage}_plugins" for stage in STAGE_NAMES}
"""The registering hook of each stage."""

OBSERVER_GROUP = f"{PROJECT_NAME}.observers"
"""The entry-point group episode observers load from (stage plugins: :data:`PROJECT_NAME`)."""


def _spec_names(namespace: Any) -> frozenset[str]:
    marker = f"{PROJECT_NAME}_spec"
    return frozenset(n for n in dir(namespace) if hasattr(getattr(namespace, n), marker))


ROBOT_HOOKS = _spec_names(hookspecs)
"""Hooks of the robot's side: the stages' and the behaviours' (the stage manager's)."""

OBSERVER_HOOKS = _spec_names(hookspecs.ObserverSpecs)
"""Hooks of episode observers (the observer manager's)."""


class PluginLoadError(InputError):
    """A plugin could not be loaded or registered (bad entry point, misspelt hook, a plugin
    that is both a stage or behaviour plugin and an observer)."""


class _SideManager(pluggy.PluginManager):
    """A plugin manager that refuses plugins implementing the other side's hooks."""

    def __init__(self, side: str, forbidden: frozenset[str]) -> None:
        super().__init__(PROJECT_NAME)
        self.side, self.forbidden = side, forbidden

    def register(self, plugin: object, name: str | None = None) -> str | None:
        """pluggy's register, after checking that ``plugin`` keeps to this side."""
        other = sorted(h for h in self.forbidden if self._implements(plugin, h))
        if other:
            mine = [
                h for h in sorted(dir(plugin)) if h not in other and self._implements(plugin, h)
            ]
            raise PluginLoadError(_mixed_message(plugin, name, self.side, other, mine))
        return super().register(plugin, name)

    def _implements(self, plugin: object, hook: str) -> bool:
        return hasattr(plugin, hook) and self.parse_hookimpl_opts(plugin, hook) is not None


def _mixed_message(
    plugin: object, name: str | None, side: str, other: list[str], mine: list[str]
) -> str:
    if inspect.ismodule(plugin):
        what = f"module {plugin.__name__}"
    else:
        what = f"a {type(plugin).__qualname__} object"
    label = f"plugin {name!r} ({what})" if name else f"plugin ({what})"
    if side == "observer":
        where = (
            f"implements stage/behaviour hooks ({', '.join(other)})"
            + (f" and observer hooks ({', '.join(mine)})" if mine else "")
            + f"; stage and behaviour plugins load through the {PROJECT_NAME!r} group"
        )
    else:
        where = (
            f"implements observer hooks ({', '.join(other)})"
            + (f" and stage/behaviour hooks ({', '.join(mine)})" if mine else "")
            + f"; observers load through the {OBSERVER_GROUP!r} entry-point group"
        )
    return (
        f"{label} {where}. A module is a stage/behaviour plugin or an observer, never "
        "both: the robot's side never receives an event or a true pose through a hook"
    )


def make_plugin_manager(autoload: bool = True) -> pluggy.PluginManager:
    """Build the plugin manager of stages and behaviours (the robot's side).

    Args:
        autoload: load every "ace_bt" entry point (the built-ins are entry points too). Tests
            pass False and register what they need.

    Returns:
        The manager, with ``check_pending()`` done, so a misspelt hook fails loudly.

    Raises:
        PluginLoadError: a plugin failed to load, misspelt a hook, or implements an observer
            hook (:data:`OBSERVER_HOOKS`; observers use :func:`make_observer_manager`).
    """
    pm = _SideManager("robot", OBSERVER_HOOKS)
    pm.add_hookspecs(hookspecs)
    return _finish(pm, PROJECT_NAME if autoload else None)


def make_observer_manager(autoload: bool = True) -> pluggy.PluginManager:
    """Build the plugin manager of episode observers (``EpisodeConfig.observers``).

    Args:
        autoload: load every "ace_bt.observers" entry point.

    Returns:
        The manager, with ``check_pending()`` done.

    Raises:
        PluginLoadError: an observer failed to load, misspelt a hook, or implements a stage or
            behaviour hook (:data:`ROBOT_HOOKS`).
    """
    pm = _SideManager("observer", ROBOT_HOOKS)
    pm.add_hookspecs(hookspecs.ObserverSpecs)
    return _finish(pm, OBSERVER_GROUP if autoload else None)


def _finish(pm: pluggy.PluginManager, group: str | None) -> pluggy.PluginManager:
    if group is not None:
        _load_entry_points(pm, group)
    check(pm)
    if os.environ.get("ACE_BT_TRACE"):
        pm.trace.root.setwriter(lambda msg: log.debug("pluggy: %s", msg.rstrip()))
        pm.enable_tracing()
    return pm


def _load_entry_points(pm: pluggy.PluginManager, group: str) -> None:
    from importlib.metadata import entry_points

    for ep in entry_points(group=group):
        if pm.get_plugin(ep.name) is not None or pm.is_blocked(ep.name):
            continue
        try:
            module = ep.load()
        except Exception as exc:
            raise PluginLoadError(
                f"plugin {ep.name!r} ({ep.value}) failed to load: {type(exc).__name__}: {exc}"
            ) from exc
        pm.register(module, name=ep.name)


def check(pm: pluggy.PluginManager) -> None:
    """``check_pending`` with the plugin's name in the message."""
    try:
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        raise PluginLoadError(f"plugin {pm.get_name(exc.plugin)!r}: {exc}") from exc


@dataclass
class Registry:
    """Everything the hooks registered: stage plugins by stage and name, behaviours by name."""

    stages: dict[str, dict[str, StagePlugin]] = field(default_factory=dict)
    behaviours: dict[str, type] = field(default_factory=dict)

    @classmethod
    def collect(cls, pm: pluggy.PluginManager) -> Registry:
        """Call every registering hook once and index the results."""
        reg = cls({stage: {} for stage in STAGE_NAMES}, {})
        for stage, hook_name in STAGE_HOOKS.items():
            for batch in getattr(pm.hook, hook_name)():
                for plugin in batch or ():
                    if plugin.stage != stage:
                        raise PluginLoadError(
                            f"{hook_name} returned plugin {plugin.name!r} of stage {plugin.stage!r}"
                        )
                    if plugin.name in reg.stages[stage]:
                        raise PluginLoadError(f"two {stage} plugins are named {plugin.name!r}")
                    reg.stages[stage][plugin.name] = plugin
        for batch in pm.hook.ace_behaviours():
            for behaviour in batch or ():
                name = behaviour.NAME
                if name in reg.behaviours and reg.behaviours[name] is not behaviour:
                    raise PluginLoadError(f"two behaviours are named {name!r}")
                reg.behaviours[name] = behaviour
        return reg

    def plugin(
        self, stage: str, name: str, *, file: str | None = None, line: int | None = None
    ) -> StagePlugin:
        """Look up one plugin; unknown stage or name is an InputError with a did-you-mean."""
        if stage not in self.stages:
            raise InputError(
                f"unknown stage {stage!r}",
                file,
                line,
                f"stages.{stage}",
                did_you_mean(stage, self.stages),
            )
        found = self.stages[stage].get(name)
        if found is None:
            known = ", ".join(sorted(self.stages[stage])) or "none installed"
            raise InputError(
                f"unknown {stage} plugin {name!r} (known: {known})",
                file,
                line,
                f"stages.{stage}",
                did_you_mean(name, self.stages[stage]),
            )
        return found


@dataclass(frozen=True)
class Selection:
    """One chosen plugin for one stage, with its validated parameters."""

    plugin: StagePlugin
    params: Any

    @classmethod
    def build(
        cls,
        registry: Registry,
        stage: str,
        name: str,
        params: Any = None,
        *,
        file: str | None = None,
        line: int | None = None,
    ) -> Selection:
        """Look up ``name`` for ``stage`` and validate ``params`` against its dataclass."""
        plugin = registry.plugin(stage, name, file=file, line=line)
        return cls(
            plugin,
            build_dataclass(plugin.params, params, file=file, where=f"params.{name}", line=line),
        )


class PluginFailure(StageError):
    """A plugin raised something it does not document; the runner reports it with the
    plugin's name and stage and the behaviour that needed it fails with plugin_error."""

    code = ErrorCode.PLUGIN_ERROR

    def __init__(self, stage: str, plugin: str, exc: BaseException) -> None:
        self.stage, self.plugin, self.original = stage, plugin, exc
        super().__init__(f"{stage} plugin {plugin!r} raised {type(exc).__name__}: {exc}")


def build_stage(selection: Selection, ctx: StageContext) -> Any:
    """Instantiate a stage object and check it against its stage's protocol."""
    plugin = selection.plugin
    try:
        obj = plugin.factory(selection.params, ctx)
    except StageError:
        raise
    except Exception as exc:
        raise PluginFailure(plugin.stage, plugin.name, exc) from exc
    protocol = STAGE_PROTOCOLS[plugin.stage]
    if not isinstance(obj, protocol):
        raise PluginFailure(
            plugin.stage, plugin.name, TypeError(f"does not implement {protocol.__name__}")
        )
    return obj


class Stages:
    """The chosen stage objects behind typed calls.

    ``Stages.call(stage, method, *args)`` runs one stage method, turning an undocumented
    exception into :class:`PluginFailure`. Stages with no selection are None (skipped).
    """

    def __init__(self, objects: dict[str, Any], names: dict[str, str]) -> None:
        self.objects = objects
        self.names = names
        self.clock: Any = None
        """Anything with ``add(stage, seconds)`` (the runner's StageClock): told the wall
        time of every call. Measurement only; None: calls are not timed."""

    def has(self, stage: str) -> bool:
        """True when a plugin was chosen for ``stage``."""
        return self.objects.get(stage) is not None

    def period(self, stage: str) -> float:
        """The stage's own period in seconds (0: every call)."""
        return float(getattr(self.objects.get(stage), "period_s", 0.0) or 0.0)

    def call(self, stage: str, method: str, *args: Any) -> Any:
        """Call ``method`` of the stage object, containing undocumented exceptions."""
        obj = self.objects[stage]
        t0 = time.perf_counter()
        try:
            return getattr(obj, method)(*args)
        except StageError:
            raise
        except Exception as exc:
            raise PluginFailure(stage, self.names[stage], exc) from exc
        finally:
            if self.clock is not None:
                self.clock.add(stage, time.perf_counter() - t0)

    def notify(self, stage: str, method: str, *args: Any) -> Any:
        """Call an optional ``method`` of the stage object, like :meth:`call`; a no-op
        (None) when no plugin was chosen for ``stage`` or its object lacks the method."""
        obj = self.objects.get(stage)
        if obj is None or not callable(getattr(obj, method, None)):
            return None
        return self.call(stage, method, *args)

    # Typed conveniences, so the runner reads like the data flow.
    def slam(self, *args: Any) -> Any:
        return self.call("slam", "update", *args)

    def traversability(self, *args: Any) -> Any:
        return self.call("traversability", "update", *args)

    def fusion(self, *args: Any) -> Any:
        return self.call("fusion", "update", *args)

    def tracking(self, *args: Any) -> Any:
        return self.call("tracking", "update", *args)

    def roadmap(self, *args: Any) -> Any:
        return self.call("roadmap", "update", *args)

    def plan(self, *args: Any) -> Any:
        return self.call("planner", "plan", *args)

    def local(self, *args: Any) -> Any:
        return self.call("local", "command", *args)

    def exploration(self, *args: Any) -> Any:
        return self.call("exploration", "goals", *args)


def plugin_list(registry: Registry) -> Sequence[tuple[str, StagePlugin]]:
    """(stage, plugin) pairs in data-flow order, defaults first within a stage."""
    from ace_bt.stages import DEFAULT_PLUGINS

    out = []
    for stage in STAGE_NAMES:
        names = sorted(registry.stages[stage], key=lambda n: (n != DEFAULT_PLUGINS[stage], n))
        out.extend((stage, registry.stages[stage][n]) for n in names)
    return out
