"""The plugin manager: entry-point loading, check_pending, the registry."""

from __future__ import annotations

import pytest

from ace_bt import hookimpl
from ace_bt.plugins import PluginLoadError, Registry, make_plugin_manager
from ace_bt.stages import StagePlugin


def test_autoload_off_has_no_plugins() -> None:
    pm = make_plugin_manager(autoload=False)
    assert pm.get_plugins() == set()


def test_builtins_load_through_entry_points() -> None:
    pm = make_plugin_manager()
    names = {name for name, _ in pm.list_name_plugin()}
    assert {"rbpf_grid", "ace_max", "grid_astar", "behaviours"} <= names


def test_misspelt_hook_fails_with_plugin_name() -> None:
    class Bad:
        @hookimpl
        def ace_slam_plugin(self):  # missing final "s"
            return []

    pm = make_plugin_manager(autoload=False)
    pm.register(Bad(), name="bad-plugin")
    from ace_bt.plugins import check

    with pytest.raises(PluginLoadError, match="bad-plugin"):
        check(pm)


def test_duplicate_plugin_names_are_rejected() -> None:
    def make(name: str):
        class P:
            @hookimpl
            def ace_planner_plugins(self):
                return [StagePlugin(name="same", stage="planner", factory=lambda p, c: None)]

        return P()

    pm = make_plugin_manager(autoload=False)
    pm.register(make("a"), name="a")
    pm.register(make("b"), name="b")
    with pytest.raises(PluginLoadError, match="same"):
        Registry.collect(pm)


# -- observers: a manager and an entry-point group of their own ------------------------

OBSERVER_AND_STAGE = """
from ace_bt import StagePlugin, hookimpl

@hookimpl
def ace_planner_plugins():
    return [StagePlugin(name="peeking", stage="planner", factory=lambda p, c: None)]

@hookimpl
def ace_episode_event(event):
    pass
"""

OBSERVER = """
from ace_bt import hookimpl

SEEN = []

@hookimpl
def ace_episode_event(event):
    SEEN.append(event["type"])
"""


def _module(tmp_path, monkeypatch, name: str, text: str) -> str:
    (tmp_path / f"{name}.py").write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))
    return name


def _entry_points(monkeypatch, group: str, **eps: str) -> None:
    import importlib.metadata as md

    real = md.entry_points

    def fake(**kw):
        if kw.get("group") == group:
            return [md.EntryPoint(name=n, value=v, group=group) for n, v in eps.items()]
        return real(**kw)

    monkeypatch.setattr(md, "entry_points", fake)


def test_observers_load_through_their_own_group(tmp_path, monkeypatch) -> None:
    from ace_bt.plugins import OBSERVER_GROUP, make_observer_manager

    assert OBSERVER_GROUP == "ace_bt.observers"
    _entry_points(
        monkeypatch, OBSERVER_GROUP, watcher=_module(tmp_path, monkeypatch, "w1", OBSERVER)
    )
    observers = make_observer_manager()
    assert [n for n, _ in observers.list_name_plugin()] == ["watcher"]
    observers.hook.ace_episode_event(event={"type": "tick"})
    assert observers.get_plugin("watcher").SEEN == ["tick"]
    stage_pm = make_plugin_manager()  # the stage manager neither loads nor knows them
    assert stage_pm.get_plugin("watcher") is None
    assert not hasattr(stage_pm.hook, "ace_episode_event")


def test_no_builtin_stage_plugin_is_an_observer() -> None:
    from ace_bt.plugins import OBSERVER_HOOKS

    pm = make_plugin_manager()
    for name, plugin in pm.list_name_plugin():
        assert not [h for h in OBSERVER_HOOKS if hasattr(plugin, h)], name


@pytest.mark.parametrize("group", ["ace_bt", "ace_bt.observers"])
def test_a_module_both_stage_plugin_and_observer_is_rejected(tmp_path, monkeypatch, group):
    from ace_bt.plugins import make_observer_manager

    module = _module(tmp_path, monkeypatch, f"mixed_{group.replace('.', '_')}", OBSERVER_AND_STAGE)
    _entry_points(monkeypatch, group, mixed=module)
    make = make_plugin_manager if group == "ace_bt" else make_observer_manager
    with pytest.raises(PluginLoadError, match=rf"'mixed' \(module {module}\).*never both") as e:
        make()
    assert "ace_planner_plugins" in str(e.value) and "ace_episode_event" in str(e.value)


def test_observer_hooks_are_refused_by_the_stage_manager_and_vice_versa() -> None:
    from ace_bt.plugins import make_observer_manager

    class Watcher:
        @hookimpl
        def ace_episode_start(self, info):
            pass

    class Slam:
        @hookimpl
        def ace_slam_plugins(self):
            return []

    with pytest.raises(PluginLoadError, match=r"Watcher.*ace_episode_start.*'ace_bt\.observers'"):
        make_plugin_manager(autoload=False).register(Watcher())
    with pytest.raises(PluginLoadError, match=r"Slam.*ace_slam_plugins.*'ace_bt' group"):
        make_observer_manager(autoload=False).register(Slam())
    make_observer_manager(autoload=False).register(Watcher())  # each on its own side is fine
    make_plugin_manager(autoload=False).register(Slam())
