"""Every hook in ace_bt.hookspecs is documented and exercised (datasette's
test_plugin_hooks_have_tests, done by watching the calls)."""

from __future__ import annotations

import inspect

import pytest
from test_runner_episode import course_config
from test_runner_fakes import fake_registry

from ace_bt import hookimpl, hookspecs
from ace_bt.plugins import (
    OBSERVER_HOOKS,
    ROBOT_HOOKS,
    STAGE_HOOKS,
    Registry,
    make_observer_manager,
    make_plugin_manager,
)
from ace_bt.runner.episode import run_episode


def _specs(namespace) -> dict[str, object]:
    return {
        name: fn
        for name, fn in inspect.getmembers(namespace, inspect.isfunction)
        if name.startswith("ace_") and hasattr(fn, "ace_bt_spec")
    }


SPECS = {**_specs(hookspecs), **_specs(hookspecs.ObserverSpecs)}
HOOKS = sorted(SPECS)


def test_there_are_hooks_for_every_stage_behaviours_and_episodes():
    assert set(STAGE_HOOKS.values()) <= set(HOOKS)
    assert "ace_behaviours" in ROBOT_HOOKS
    assert {"ace_episode_start", "ace_episode_event", "ace_episode_end"} == set(OBSERVER_HOOKS)
    assert set(HOOKS) == ROBOT_HOOKS | OBSERVER_HOOKS and not ROBOT_HOOKS & OBSERVER_HOOKS


@pytest.mark.parametrize("hook", HOOKS)
def test_hook_is_documented(hook):
    doc = SPECS[hook].__doc__ or ""
    assert "Called" in doc, f"{hook}: say when it is called"


class Observer:
    @hookimpl
    def ace_episode_start(self, info):
        pass

    @hookimpl
    def ace_episode_event(self, event):
        pass

    @hookimpl
    def ace_episode_end(self, summary):
        pass


def test_every_hook_is_exercised_by_registry_and_an_episode():
    called: set[str] = set()
    pm, _ = fake_registry()
    observers = make_observer_manager(autoload=False)
    observers.register(Observer(), name="observer")
    for manager in (pm, observers):
        manager.add_hookcall_monitoring(lambda name, impls, kw: called.add(name), lambda *a: None)
    registry = Registry.collect(pm)
    run_episode(course_config(registry, observers=observers, time_limit_s=1.0))
    missing = sorted(set(HOOKS) - called)
    assert not missing, f"hooks never called: {missing}"


def test_every_stage_hook_has_a_builtin_implementation():
    pm = make_plugin_manager()
    registry = Registry.collect(pm)
    for stage, hook in STAGE_HOOKS.items():
        assert registry.stages[stage], f"no built-in plugin implements {hook}"
    assert "follow_course" in registry.behaviours
