"""Every hook in ace_bt.hookspecs is documented and exercised (datasette's
test_plugin_hooks_have_tests, done by watching the calls)."""

from __future__ import annotations

import inspect

import pytest
from test_runner_episode import course_config
from test_runner_fakes import fake_registry

from ace_bt import hookimpl, hookspecs
from ace_bt.plugins import STAGE_HOOKS, Registry, make_plugin_manager
from ace_bt.runner.episode import run_episode

HOOKS = sorted(
    name
    for name, fn in inspect.getmembers(hookspecs, inspect.isfunction)
    if name.startswith("ace_") and hasattr(fn, "ace_bt_spec")
)


def test_there_are_hooks_for_every_stage_behaviours_and_episodes():
    assert set(STAGE_HOOKS.values()) <= set(HOOKS)
    assert {"ace_behaviours", "ace_episode_start", "ace_episode_event", "ace_episode_end"} <= set(
        HOOKS
    )


@pytest.mark.parametrize("hook", HOOKS)
def test_hook_is_documented(hook):
    doc = getattr(hookspecs, hook).__doc__ or ""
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
    pm.register(Observer(), name="observer")
    pm.add_hookcall_monitoring(lambda name, impls, kw: called.add(name), lambda *a: None)
    registry = Registry.collect(pm)
    run_episode(course_config(registry, pm=pm, time_limit_s=1.0))
    missing = sorted(set(HOOKS) - called)
    assert not missing, f"hooks never called: {missing}"


def test_every_stage_hook_has_a_builtin_implementation():
    pm = make_plugin_manager()
    registry = Registry.collect(pm)
    for stage, hook in STAGE_HOOKS.items():
        assert registry.stages[stage], f"no built-in plugin implements {hook}"
    assert "follow_course" in registry.behaviours
