"""The simulated world: a 2.5-D pymunk city with the robot's hardware and its pedestrians.

Public API::

    from ace_bt.sim import (load_world, load_dialogue, WorldSpec, Simulator,
                            generate_world, draw_world)

What it is: world and dialogue loading (:mod:`.parse`), the composed ground and its curbs
(:mod:`.ground`), physics (:mod:`.physics`), sensors (:mod:`.odometry`, :mod:`.lasers`,
:mod:`.detectors`), pedestrians and HRI (:mod:`.pedestrians`, :mod:`.hri`, :mod:`.streets`),
the :class:`Simulator` itself, ground truth (:mod:`.oracle`), the information wall
(:mod:`.wall`), world generation (:mod:`.generate`, checked by :mod:`.reach`) and drawing
(:mod:`.draw`, matplotlib imported on use). What it is not: the episode runner or any
robot-side algorithm.
"""

from __future__ import annotations

from typing import Any

from ace_bt.sim.dialogue import load_dialogue
from ace_bt.sim.parse import load_world
from ace_bt.sim.simulator import SimParams, Simulator
from ace_bt.sim.spec import Answer, Area, Dialogue, PedestrianSpec, Prism, Walk, WorldSpec
from ace_bt.sim.wall import WallViolation, enforce

__all__ = [
    "Answer",
    "Area",
    "Dialogue",
    "PedestrianSpec",
    "Prism",
    "SimParams",
    "Simulator",
    "Walk",
    "WallViolation",
    "WorldSpec",
    "draw_world",
    "enforce",
    "generate_world",
    "load_dialogue",
    "load_world",
]


def generate_world(blocks: tuple[int, int] | None = None, seed: int = 0, **kwargs: Any) -> dict:
    """A generated city (default 3 x 3 blocks) as a YAML-ready mapping in the SPEC world
    format, checked reachable (see :mod:`.generate`)."""
    from ace_bt.sim.generate import generate_world as _gen

    return _gen(blocks, seed, **kwargs)


def draw_world(spec: WorldSpec, path_png: Any, *, trajectory: Any = None, **kwargs: Any) -> None:
    """Draw a world to a PNG (see :mod:`.draw`; ``dpi`` may be given)."""
    from ace_bt.sim.draw import draw_world as _draw

    _draw(spec, path_png, trajectory=trajectory, **kwargs)
