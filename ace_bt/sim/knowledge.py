"""People's knowledge and manners drawn from a seed, for generated worlds.

What it is: :class:`KnowledgeRates` (how a city's people answer, issue 15's rates as the
defaults) and :func:`draw_knowledge`, which turns a few draws of a seeded generator into one
pedestrian's world-file keys (SPEC "World format": ``knows``, ``misleads``, and an inline
``dialogue`` script for someone who refuses, ignores the robot or walks away). The result is
plain YAML data that :func:`ace_bt.sim.parse.load_world` validates like a hand-written world.
What it is not: the world generator (:mod:`ace_bt.sim.generate` can call this per person) nor
the answers themselves (:mod:`ace_bt.sim.hri`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

WALK_AWAY_STEPS = ("help", "direction", "route")
"""The protocol steps at which a person who walks away does so (drawn uniformly)."""


@dataclass(frozen=True)
class KnowledgeRates:
    """How a city's people answer (shares in [0, 1]).

    ``knows``: who know the way at all (0.8, the generator's share so far); ``legs``: a knowing
    person describes the next N intersections, N uniform in this inclusive range (None: the
    whole route); ``misleads``: the share of knowing people who give one wrong leg or turn;
    ``refuse`` / ``ignore`` / ``walk_away``: the shares (of everyone, exclusive of each other)
    who refuse to help, never answer, or walk away in mid-dialogue.
    """

    knows: float = 0.8
    legs: tuple[int, int] | None = (1, 3)
    misleads: float = 0.15
    refuse: float = 0.10
    ignore: float = 0.05
    walk_away: float = 0.05

    def __post_init__(self) -> None:
        for name in ("knows", "misleads", "refuse", "ignore", "walk_away"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"KnowledgeRates.{name} is a share in [0, 1], got {v!r}")
        if self.refuse + self.ignore + self.walk_away > 1.0:
            raise ValueError("KnowledgeRates: refuse + ignore + walk_away exceed 1")
        if self.legs is not None and not 1 <= self.legs[0] <= self.legs[1]:
            raise ValueError(
                f"KnowledgeRates.legs is (low, high), 1 <= low <= high, got {self.legs}"
            )


def draw_knowledge(rng: np.random.Generator, rates: KnowledgeRates | None = None) -> dict[str, Any]:
    """One pedestrian's ``knows`` / ``misleads`` / ``dialogue`` keys, drawn from ``rng``.

    Always five uniform draws, whatever comes out and whatever the rates, so one person's
    answer does not shift the next person's. ``misleads`` and ``dialogue`` appear only when
    they apply; the dialogue is a one-entry script (``{ask: help, reply: refuse | ignore}``,
    or ``walk_away`` at a drawn step of :data:`WALK_AWAY_STEPS`), so everything else the
    person says comes from ``knows``.
    """
    r = rates or KnowledgeRates()
    u_knows, u_misleads, u_manner, u_legs, u_step = (float(x) for x in rng.random(5))
    lo, hi = r.legs if r.legs is not None else (1, 1)
    legs = min(lo + int(u_legs * (hi - lo + 1)), hi)
    step = WALK_AWAY_STEPS[min(int(u_step * len(WALK_AWAY_STEPS)), len(WALK_AWAY_STEPS) - 1)]
    knows = u_knows < r.knows
    out: dict[str, Any] = {
        "knows": ({"legs": legs} if r.legs is not None else True) if knows else False
    }
    if knows and u_misleads < r.misleads:
        out["misleads"] = True
    entry = None
    if u_manner < r.refuse:
        entry = {"ask": "help", "reply": "refuse"}
    elif u_manner < r.refuse + r.ignore:
        entry = {"ask": "help", "reply": "ignore"}
    elif u_manner < r.refuse + r.ignore + r.walk_away:
        entry = {"ask": step, "reply": "walk_away"}
    if entry is not None:
        out["dialogue"] = {"answers": [entry]}
    return out
