"""Batched acting (`agents.policy.act_many`): the same actions as one `act` per agent, in fewer forward passes."""

from pathlib import Path

import numpy as np
import pytest
import torch

from agents.match import play_game, play_games
from agents.policy import History, act_many, batch_key
from agents.specs import load_agent
from overcooked.dynamics import step
from overcooked.layouts import LAYOUTS
from overcooked.observe import encode_vector
from overcooked.rules import RulesConfig
from overcooked.snapshot import to_snapshot
from overcooked.state import reset

ZOO = Path(__file__).parents[2] / "agents" / "zoo"


def games(layout, n, seed):
    """n independent games driven by random actions of the other seats."""
    rng = np.random.default_rng(seed)
    states = [reset(layout, 1) for _ in range(n)]
    rules = RulesConfig()
    histories = [History(snapshots=[to_snapshot(layout, s, rules)]) for s in states]
    return rng, states, histories, rules


@pytest.mark.parametrize("spec", ["forced_coordination_3/ibts", "forced_coordination_3/mep", "pipeline/ibts"])
def test_act_many_gives_every_agent_the_action_it_would_choose_alone(spec):
    layout = LAYOUTS[spec.split("/")[0]]
    seat = layout.n_agents - 1
    batched = [load_agent(str(ZOO / spec)) for _ in range(4)]
    alone = [load_agent(str(ZOO / spec)) for _ in range(4)]
    for i, (a, b) in enumerate(zip(batched, alone, strict=True)):
        a.reset(layout=layout, seat=seat, n_agents=layout.n_agents, seed=10 + i, rules=RulesConfig())
        b.reset(layout=layout, seat=seat, n_agents=layout.n_agents, seed=10 + i, rules=RulesConfig())
    assert len({batch_key(a) for a in batched}) == 1  # one bundle: one forward pass for all four
    rng, states, histories, rules = games(layout, 4, seed=3)
    for _ in range(45):  # past the predictor's 20-step window, so padded and full windows both occur
        together = act_many(batched, histories)
        assert together == [b.act(h) for b, h in zip(alone, histories, strict=True)]
        for g, action in enumerate(together):
            joint = [int(x) for x in rng.integers(0, 6, layout.n_agents)]
            joint[seat] = action
            states[g], _ = step(layout, states[g], np.array([joint]), rules)
            histories[g].append(joint, to_snapshot(layout, states[g], rules))


def test_act_many_mixes_scripted_and_trained_agents_in_order():
    layout = LAYOUTS["forced_coordination"]
    specs = ["greedy", str(ZOO / "forced_coordination/mep"), "random", str(ZOO / "forced_coordination/mep")]
    agents = [load_agent(spec) for spec in specs]
    twins = [load_agent(spec) for spec in specs]
    for i, (a, b) in enumerate(zip(agents, twins, strict=True)):
        a.reset(layout=layout, seat=i % 2, n_agents=2, seed=i, rules=RulesConfig())
        b.reset(layout=layout, seat=i % 2, n_agents=2, seed=i, rules=RulesConfig())
    _, _, histories, _ = games(layout, 4, seed=0)
    assert [batch_key(a) is None for a in agents] == [True, False, True, False]
    assert act_many(agents, histories) == [b.act(h) for b, h in zip(twins, histories, strict=True)]


def test_a_batched_forward_pass_matches_the_single_one_numerically():
    layout = LAYOUTS["forced_coordination_3"]
    agents = [load_agent(str(ZOO / "forced_coordination_3/ibts")) for _ in range(3)]
    for i, agent in enumerate(agents):
        agent.reset(layout=layout, seat=i, n_agents=3, seed=0, rules=RulesConfig())
    rng, states, histories, rules = games(layout, 3, seed=1)
    for _ in range(12):  # different, partly padded windows in the three games
        for g in range(3):
            joint = [int(x) for x in rng.integers(0, 6, 3)]
            states[g], _ = step(layout, states[g], np.array([joint]), rules)
            histories[g].append(joint, to_snapshot(layout, states[g], rules))
    singles = [agent.context(h)[0] for agent, h in zip(agents, histories, strict=True)]
    assert not torch.allclose(singles[0], singles[1])
    tokens = torch.cat([a.online.tokens for a in agents])
    valid = torch.cat([a.online.valid for a in agents])
    together, _ = agents[0].predictor.encode(tokens, valid)
    torch.testing.assert_close(together, torch.cat(singles), rtol=1e-5, atol=1e-6)


def test_games_played_together_are_the_games_played_alone():
    """play_games steps all games as one engine batch; each game equals play_game with the same agents and seed."""
    layout = LAYOUTS["forced_coordination_3"]
    specs = [str(ZOO / "forced_coordination_3/ibts"), "persona:agreeable", str(ZOO / "forced_coordination_3/mep")]
    rules = RulesConfig(horizon=80)
    seeds = [4, 5, 6]
    together = play_games(layout, [[load_agent(s) for s in specs] for _ in seeds], rules=rules, seeds=seeds)
    alone = [play_game(layout, [load_agent(s) for s in specs], rules=rules, seed=seed) for seed in seeds]
    assert [r.history.actions for r in together] == [r.history.actions for r in alone]
    assert [(r.score, r.deliveries, r.sparse_by_seat, r.shaped_by_seat) for r in together] == \
        [(r.score, r.deliveries, r.sparse_by_seat, r.shaped_by_seat) for r in alone]
    assert len({tuple(map(tuple, r.history.actions)) for r in together}) == 3  # the seeds make different games


def test_play_games_refuses_an_agent_at_two_seats_and_unequal_seeds():
    layout = LAYOUTS["forced_coordination"]
    shared = load_agent("greedy")
    with pytest.raises(ValueError, match="two seats"):
        play_games(layout, [[shared, load_agent("greedy")], [load_agent("greedy"), shared]], seeds=[0, 1])
    with pytest.raises(ValueError, match="2 lineups but 1 seeds"):
        play_games(layout, [[load_agent("greedy"), load_agent("greedy")] for _ in range(2)], seeds=[0])
    with pytest.raises(ValueError, match="has 2 seats"):
        play_games(layout, [[load_agent("greedy")]], seeds=[0])


def test_seats_of_games_with_different_rules_are_encoded_each_under_its_own():
    layout = LAYOUTS["forced_coordination"]
    agents = [load_agent(str(ZOO / "forced_coordination/mep")) for _ in range(3)]
    for i, (agent, horizon) in enumerate(zip(agents, (400, 400, 60), strict=True)):
        agent.reset(layout=layout, seat=i % 2, n_agents=2, seed=i, rules=RulesConfig(horizon=horizon))
    state = reset(layout, 1)
    state.t[:] = 30
    history = History(snapshots=[to_snapshot(layout, state, RulesConfig())])
    batch = type(agents[0]).observe_batch(agents, [history] * 3)
    for agent, row in zip(agents, batch, strict=True):
        assert torch.equal(row, torch.from_numpy(encode_vector(layout, state, agent.rules)[0, agent.seat]))
    assert float(batch[2, -2]) == pytest.approx(30 / 60) and float(batch[0, -2]) == pytest.approx(30 / 400)
