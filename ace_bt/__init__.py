"""ace-bt: behaviour-tree missions for the Autonomous City Explorer scenario.

The framework package. Plugin authors need only two names from here::

    from ace_bt import hookimpl, StagePlugin

Everything a plugin may see is in :mod:`ace_bt.messages` (sensor messages, stage outputs,
commands), :mod:`ace_bt.grid`, :mod:`ace_bt.geometry` and the contracts in
:mod:`ace_bt.stages`; the hooks themselves are in :mod:`ace_bt.hookspecs`.
"""

from __future__ import annotations

import pluggy

__version__ = "0.1.0"

PROJECT_NAME = "ace_bt"
"""The pluggy project name and the entry-point group every plugin loads from."""

hookimpl = pluggy.HookimplMarker(PROJECT_NAME)
"""Marker for hook implementations: ``@hookimpl def ace_slam_plugins(): ...``."""

from ace_bt.stages import StagePlugin  # noqa: E402  (needs hookimpl defined first)

__all__ = ["PROJECT_NAME", "StagePlugin", "__version__", "hookimpl"]
