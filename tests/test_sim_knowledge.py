"""People's knowledge drawn from a seed (ace_bt.sim.knowledge): the documented rates, the
same people for the same seed, and worlds that load and answer accordingly."""

from __future__ import annotations

import numpy as np
import pytest

from ace_bt.messages import Question, ReplyKind, Utterance, VelocityCommand
from ace_bt.paths import default_file
from ace_bt.sim import Simulator, load_world
from ace_bt.sim.knowledge import WALK_AWAY_STEPS, KnowledgeRates, draw_knowledge
from ace_bt.yamlio import load_yaml

TINY = default_file("worlds", "tiny.yaml")


def _draws(seed, n, rates=None):
    rng = np.random.default_rng(seed)
    return [draw_knowledge(rng, rates) for _ in range(n)]


def _reply_of(d):
    answers = d.get("dialogue", {}).get("answers", [])
    return answers[0]["reply"] if answers else None


def test_rates_are_issue_15s_people():
    people = _draws(3, 6000)
    knowing = [d for d in people if d["knows"] is not False]
    share = lambda xs, n: len(xs) / n  # noqa: E731
    assert share(knowing, len(people)) == pytest.approx(0.8, abs=0.02)
    legs = [d["knows"]["legs"] for d in knowing]
    assert set(legs) == {1, 2, 3}  # a knowing person describes 1-3 intersections
    assert np.bincount(legs)[1:] / len(legs) == pytest.approx([1 / 3] * 3, abs=0.03)
    misleading = [d for d in knowing if d.get("misleads")]
    assert share(misleading, len(knowing)) == pytest.approx(0.15, abs=0.02)
    assert not any(d.get("misleads") for d in people if d["knows"] is False)
    replies = [_reply_of(d) for d in people]
    for reply, rate in (("refuse", 0.10), ("ignore", 0.05), ("walk_away", 0.05)):
        assert replies.count(reply) / len(people) == pytest.approx(rate, abs=0.015), reply
    steps = {d["dialogue"]["answers"][0]["ask"] for d in people if _reply_of(d) == "walk_away"}
    assert steps == set(WALK_AWAY_STEPS)


def test_the_same_seed_draws_the_same_people_and_each_draw_uses_the_same_count():
    assert _draws(11, 50) == _draws(11, 50)
    assert _draws(11, 50) != _draws(12, 50)
    # five draws per person, whatever the outcome: the next person does not depend on this one
    rng = np.random.default_rng(4)
    draw_knowledge(rng, KnowledgeRates(knows=0.0, refuse=1.0, ignore=0.0, walk_away=0.0))
    after = rng.random()
    rng = np.random.default_rng(4)
    draw_knowledge(rng)
    assert rng.random() == after


def test_whole_route_rates_and_bad_rates():
    d = _draws(0, 20, KnowledgeRates(knows=1.0, legs=None))
    assert all(x["knows"] is True for x in d)
    with pytest.raises(ValueError, match="share in"):
        KnowledgeRates(misleads=1.5)
    with pytest.raises(ValueError, match="exceed 1"):
        KnowledgeRates(refuse=0.6, ignore=0.3, walk_away=0.2)
    with pytest.raises(ValueError, match="legs"):
        KnowledgeRates(legs=(0, 2))


def test_drawn_people_load_into_a_world_and_answer_as_drawn():
    doc = load_yaml(TINY)
    doc["robot"]["start"] = [15.2, 13.7, 90.0]
    drawn = _draws(21, 40)
    first_refusing = next(i for i, d in enumerate(drawn) if _reply_of(d) == "refuse")
    doc["pedestrians"] = [
        {"id": f"p{i}", "at": [15.2, 15.0] if i == first_refusing else [30.0 + i * 0.1, 5.0], **d}
        for i, d in enumerate(drawn)
    ]
    spec = load_world(doc, source=str(TINY))
    for d, ped in zip(drawn, spec.pedestrians, strict=True):
        assert ped.knows is (d["knows"] is not False)
        assert ped.legs == (d["knows"]["legs"] if isinstance(d["knows"], dict) else None)
        assert ped.misleads is d.get("misleads", False)
    sim = Simulator(spec, 1)
    sim.say(Utterance(sim.time, Question.HELP, "Cafe"))
    replies = [r for _ in range(20) for r in sim.step(VelocityCommand(0.0, 0.0)).replies]
    assert [r.kind for r in replies] == [ReplyKind.REFUSE]


# ======================================================= wired into the generator ==


def test_the_generator_draws_people_s_knowledge_from_the_seed_and_the_goal_hops_away():
    """GenParams.knowledge: every person's knows / misleads / dialogue drawn from its own
    stream of the seed, after every other draw (the city itself is the same as without);
    GenParams.goal_hops: the goal that many streets from the start."""
    from ace_bt.sim.generate import GenParams, generate_world

    opts = GenParams(knowledge=KnowledgeRates(), goal_hops=(4, 8))
    plain = generate_world((3, 3), 200001)
    city = generate_world((3, 3), 200001, params=opts)
    again = generate_world((3, 3), 200001, params=opts)
    assert city == again  # seeded
    assert city["areas"] == plain["areas"] and city["obstacles"] == plain["obstacles"]
    assert [p["at"] for p in city["pedestrians"]] == [p["at"] for p in plain["pedestrians"]]
    knows = [p["knows"] for p in city["pedestrians"]]
    assert all(k is False or (isinstance(k, dict) and 1 <= k["legs"] <= 3) for k in knows)
    assert any(k is not False for k in knows)
    xs = sorted({v[0] for v in city["intersections"].values()})
    ys = sorted({v[1] for v in city["intersections"].values()})

    def nearest(pt):
        return (
            min(range(len(xs)), key=lambda i: abs(xs[i] - pt[0])),
            min(range(len(ys)), key=lambda j: abs(ys[j] - pt[1])),
        )

    (si, sj) = nearest(city["robot"]["start"])
    (gi, gj) = nearest(next(iter(city["places"].values())))
    assert 4 <= abs(si - gi) + abs(sj - gj) <= 8
    load_world(city)  # a valid world


def test_goal_hops_a_city_cannot_meet_is_named():
    from ace_bt.sim.generate import GenerationError, GenParams, generate_world

    with pytest.raises(GenerationError, match="goal_hops"):
        generate_world((1, 1), 0, params=GenParams(goal_hops=(5, 8)))
