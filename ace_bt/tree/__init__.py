"""Mission trees: YAML tree files to py_trees (loading, validation, building, export).

What it is: the public API of the tree machinery, re-exported from its modules
(:mod:`~ace_bt.tree.behaviour`, ...). What it is not: the behaviours themselves
(:mod:`ace_bt.behaviours` and plugins) or the runner that ticks the tree.
"""

from __future__ import annotations

from ace_bt.tree.behaviour import AceBehaviour, PortInformation

__all__ = ["AceBehaviour", "PortInformation"]
