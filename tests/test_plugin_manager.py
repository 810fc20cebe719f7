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
