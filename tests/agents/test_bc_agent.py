"""The behaviour-cloned agent: masked time features, no horizon warning, the unstuck rule, loader errors."""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import pytest
import torch

from agents.bc import BCAgent
from agents.checkpoints import STUCK_STEPS, save_policy
from agents.match import play_game
from agents.networks import StackedMLP
from agents.policy import History
from agents.specs import AgentSpecError, load_agent
from overcooked.enums import Action
from overcooked.layouts import get_layout
from overcooked.observe import VECTOR_ENCODER_VERSION, encode_vector, vector_size
from overcooked.rules import RulesConfig
from overcooked.snapshot import to_snapshot
from overcooked.state import reset

FC = get_layout("forced_coordination")


def _policy(tmp_path: Path, favourite: Action, **meta_extra) -> Path:
    """A BC directory whose actor prefers one action whatever it sees."""
    size = vector_size(FC)
    actor = StackedMLP(1, [size, 8, 6])
    with torch.no_grad():
        actor.weights[1].zero_()
        actor.biases[1].zero_()
        actor.biases[1][0, 0, favourite] = 10.0
    meta = {"method": "bc", "layout": FC.name, "n_agents": 2, "unstuck": True,
            "encoder": {"name": "vector", "version": VECTOR_ENCODER_VERSION, "size": size, "masked": [-2, -1]},
            **meta_extra}
    save_policy(tmp_path / "bc", {"any": actor.member(0)}, meta, card="test\n")
    return tmp_path / "bc"


class _Stay:
    def reset(self, *, layout, seat, n_agents, seed, rules) -> None:
        pass

    def act(self, history: History) -> int:
        return int(Action.STAY)


def test_an_agent_walking_into_a_counter_stops_repeating_itself(tmp_path):
    # seat 0 starts at (3, 1) facing north; west of it is a counter, so WEST turns it once and then does nothing
    policy = _policy(tmp_path, Action.WEST)
    stuck = BCAgent(policy, deterministic=True, unstuck=False)
    result = play_game(FC, [stuck, _Stay()], rules=RulesConfig(horizon=12))
    assert [joint[0] for joint in result.history.actions] == [Action.WEST] * 12
    freed = BCAgent(policy, deterministic=True)
    actions = [joint[0] for joint in play_game(FC, [freed, _Stay()], rules=RulesConfig(horizon=12)).history.actions]
    # states 1..4 are the same (x, y, facing): at step 4 WEST, the action of steps 1-3, is not allowed
    assert actions[:STUCK_STEPS + 1] == [Action.WEST] * (STUCK_STEPS + 1)
    assert actions[STUCK_STEPS + 1] != Action.WEST
    assert actions.count(Action.WEST) < 12


def test_time_features_are_masked_and_no_horizon_is_out_of_range(tmp_path):
    agent = load_agent(str(_policy(tmp_path, Action.STAY)))
    assert isinstance(agent, BCAgent)
    rules = RulesConfig(horizon=60)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a HorizonWarning would fail here
        agent.reset(layout=FC, seat=1, n_agents=2, seed=0, rules=rules)
    assert agent.rules_warning is None
    state = reset(FC, 1)
    state.t[:] = 50  # 10 steps left: the urgency flag is on in the raw features
    obs = agent.observe(History(snapshots=[to_snapshot(FC, state, rules)]))
    raw = torch.from_numpy(encode_vector(FC, state, rules)[0, 1])  # the unmasked features of seat 1
    assert raw[-2:].tolist() == pytest.approx([50 / 60, 1.0])
    assert obs[-2:].tolist() == [0.0, 0.0] and torch.equal(obs[:-2], raw[:-2])


def test_a_bc_directory_without_the_masked_features_is_refused(tmp_path):
    policy = _policy(tmp_path, Action.STAY)
    meta = json.loads((policy / "meta.json").read_text())
    meta["encoder"].pop("masked")
    (policy / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(AgentSpecError, match="masked features"):
        load_agent(str(policy))


def test_batched_and_single_calls_choose_the_same_actions(tmp_path):
    policy = _policy(tmp_path, Action.EAST)
    agents = [BCAgent(policy) for _ in range(3)]
    singles = [BCAgent(policy) for _ in range(3)]
    rules = RulesConfig()
    for k, (a, b) in enumerate(zip(agents, singles, strict=True)):
        a.reset(layout=FC, seat=0, n_agents=2, seed=k, rules=rules)
        b.reset(layout=FC, seat=0, n_agents=2, seed=k, rules=rules)
    history = History(snapshots=[to_snapshot(FC, reset(FC, 1), rules)])
    assert BCAgent.act_batch(agents, [history] * 3) == [b.act(history) for b in singles]


@pytest.mark.parametrize("name", ["mep", "ibts"])
def test_a_trained_policy_whose_card_turns_the_unstuck_rule_on_obeys_it(tmp_path, name):
    """The rule is the loaders' (`MLPPolicyAgent`, `IBTSAgent`): in no state that repeats the last STUCK_STEPS ones
    does such an agent play an action it played in them; without `unstuck` in meta.json it plays as before."""
    zoo = Path(__file__).parents[2] / "agents" / "zoo" / "forced_coordination" / name
    policy, without = (shutil.copytree(zoo, tmp_path / label) for label in (name, "without"))
    meta = json.loads((policy / "meta.json").read_text())
    (policy / "meta.json").write_text(json.dumps({**meta, "unstuck": True}))
    (without / "meta.json").write_text(json.dumps({k: v for k, v in meta.items() if k != "unstuck"}))
    rules = RulesConfig(horizon=120)
    plain = play_game(FC, [_Stay(), load_agent(str(without))], rules=rules, seed=3).history
    freed = play_game(FC, [_Stay(), load_agent(str(policy))], rules=rules, seed=3).history
    assert plain.actions == play_game(FC, [_Stay(), load_agent(str(without))], rules=rules, seed=3).history.actions
    places = [(tuple(s["players"][1]["pos"]), s["players"][1]["orient"]) for s in freed.snapshots]
    mine = [joint[1] for joint in freed.actions]
    stuck = [t for t in range(STUCK_STEPS, len(mine)) if len(set(places[t - STUCK_STEPS: t + 1])) == 1]
    assert stuck, "the partner never moves, so the agent must get stuck somewhere in 120 steps"
    assert all(mine[t] not in mine[t - STUCK_STEPS: t] for t in stuck)
    plain_places = [(tuple(s["players"][1]["pos"]), s["players"][1]["orient"]) for s in plain.snapshots]
    plain_mine = [joint[1] for joint in plain.actions]
    assert any(plain_mine[t] in plain_mine[t - STUCK_STEPS: t] for t in range(STUCK_STEPS, len(plain_mine))
               if len(set(plain_places[t - STUCK_STEPS: t + 1])) == 1)  # the rule is what differs
