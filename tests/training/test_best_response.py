import dataclasses
import json

import pytest
import torch

from agents.match import play_game
from agents.specs import AgentSpecError, load_agent
from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from training.best_response import BestResponseConfig, load_pool, train
from training.export import ExportConfig, export
from training.mappo import PRESETS
from training.mappo import train as train_mappo


@pytest.fixture(scope="module")
def sp_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("sp") / "run"
    config = dataclasses.replace(PRESETS["smoke"][1], run_dir=str(run), teams=3, total_env_steps=1200)
    train_mappo(config)
    return run


def test_fcp_pool_holds_initial_middle_and_final_of_each_team(sp_run):
    pool = load_pool(sp_run, "fcp", teams=2, n_agents=2)
    labels = [entry.split(":")[1].split("@")[0] for entry in pool.entries]
    assert labels == ["initial"] * 2 + ["middle"] * 2 + ["final"] * 2
    assert pool.actors.members == 6 * 2
    with pytest.raises(ValueError, match="pool_teams=5"):
        load_pool(sp_run, "fcp", teams=5, n_agents=2)


@pytest.mark.parametrize("prioritized", [False, True])
def test_best_response_trains_and_resumes(sp_run, tmp_path, prioritized):
    config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                rollout_steps=50, total_env_steps=600, hidden=16, minibatch=100, epochs=2,
                                run_dir=str(tmp_path / "br"), progress=False, checkpoint_every=1,
                                prioritized=prioritized)
    run, actors, metrics = train(config)
    assert len(metrics) == 600 // (3 * 2 * 50)
    again = dataclasses.replace(config, total_env_steps=1200)
    _, more, rows = train(again)  # continues from the checkpoint
    assert [int(r["update"]) for r in rows] == [3, 4]
    assert json.loads((run / "config.json").read_text())["pool_entries"] == ["team0:final", "team1:final",
                                                                            "team2:final"]
    assert json.loads((run / "config.json").read_text())["rules"] == RulesConfig().to_dict()
    # the on-disk run format that export, distill and shipped runs read
    payload = torch.load(run / "checkpoint.pt", weights_only=False)
    assert set(payload) == {"actors", "critics", "optimizer", "value_norm", "generator", "counters", "partners",
                            "steering"}
    assert set(payload["partners"]) == {"entry", "seat", "returns", "seen"} and payload["steering"] is None
    assert list(rows[0])[:4] == ["update", "env_steps", "score", "deliveries"]
    assert list(rows[0])[-2:] == ["env_steps_per_s", "wall_time"] and "policy_loss" in rows[0]
    assert {"update", "env_steps", "wall_time"} <= set(json.loads((run / "done.json").read_text()))


def test_exported_policies_load_play_and_refuse_damage(sp_run, tmp_path):
    out = export(ExportConfig(run=str(sp_run), out=str(tmp_path / "zoo" / "sp"), episodes=1))
    meta = json.loads((out / "meta.json").read_text())
    assert meta["method"] == "sp" and meta["actors"] == ["seat0", "seat1"]
    assert set(meta["evaluation"]["partners"]) == {"itself", "greedy", "random"}
    assert json.loads((sp_run / "config.json").read_text())["rules"]["horizon"] == 400
    assert meta["trained_horizons"] == [400]  # the horizon of the run's games, which config.json records
    layout = LAYOUTS["cramped_room"]
    result = play_game(layout, [load_agent(str(out)), load_agent("greedy")], seed=1)
    assert len(result.history.actions) == 400
    with pytest.raises(ValueError, match="trained for 'cramped_room'"):
        play_game(LAYOUTS["forced_coordination"], [load_agent(str(out)), load_agent("greedy")])
    weights = out / "actor.safetensors"
    data = weights.read_bytes()
    weights.write_bytes(data[: len(data) // 2])
    with pytest.raises(AgentSpecError, match="corrupt or truncated"):
        load_agent(str(out))
    weights.write_bytes(data)
    meta["encoder"]["version"] = 99
    (out / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(AgentSpecError, match="encoder"):
        load_agent(str(out))
    meta["encoder"]["version"] = 1
    (out / "meta.json").write_text(json.dumps(meta))
    weights.unlink()
    with pytest.raises(AgentSpecError, match="missing weight file"):
        load_agent(str(out))


def test_forward_members_equals_stacked_forward():
    from agents.networks import StackedMLP

    torch.manual_seed(0)
    net = StackedMLP(4, [3, 5, 2])
    x = torch.randn(4, 6, 3)
    index = torch.tensor([2, 2, 0, 3])
    out = net.forward_members(index, x)
    full = net(x[[0, 0, 0, 0]].clone())  # member k on its own input, compared row by row below
    for j, k in enumerate(index.tolist()):
        xs = torch.zeros(4, 6, 3)
        xs[k] = x[j]
        torch.testing.assert_close(out[j], net(xs)[k])
    assert full.shape == (4, 6, 2)


def test_own_shaping_trains_on_learner_reward_and_logs_team_scores(sp_run, tmp_path, monkeypatch):
    """--reward own-shaping trains on `learner_reward` (its arithmetic: the doctest) every step; team: never."""
    import numpy as np

    from training import best_response

    seen = []

    def marked(rewards, seat):
        seen.append(seat.copy())
        return np.full(rewards.sparse.shape[0], 7.0, dtype=np.float32)

    monkeypatch.setattr(best_response, "learner_reward", marked)
    config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                rollout_steps=50, total_env_steps=300, hidden=16, minibatch=100, epochs=1,
                                run_dir=str(tmp_path / "own"), progress=False, reward="own-shaping")
    train(config)
    assert len(seen) == 50 and all(len(s) == 6 for s in seen)  # every step of the rollout, every game's seat
    assert json.loads((tmp_path / "own" / "config.json").read_text())["config"]["reward"] == "own-shaping"
    seen.clear()
    train(dataclasses.replace(config, reward="team", run_dir=str(tmp_path / "team")))
    assert not seen  # the default trains on r_env


class _Constant:
    """A stand-in pool: every partner plays INTERACT (5); it logs draws and recorded episodes."""

    slots, entries = 2, ["a", "b"]

    def __init__(self) -> None:
        self.seat = torch.zeros(4, dtype=torch.long)
        self.draws, self.recorded = 0, []

    def draw(self) -> None:
        self.draws += 1

    def act(self, obs, generator):
        return torch.full((4, 2), 5)

    def record(self, scores) -> None:
        self.recorded.append(scores)

    def state_dict(self):
        return {"draws": self.draws}

    def load_state_dict(self, state) -> None:
        self.draws = state["draws"]


def test_random_warmup_plays_random_partners_until_an_episode_starts_after_the_warmup():
    from training.partners import RandomWarmup

    generator = torch.Generator().manual_seed(0)
    inner = _Constant()
    warm = RandomWarmup(inner, env_steps=8, n_agents=2, games=4)
    warm.draw()
    first = torch.stack([warm.act(None, generator) for _ in range(25)])  # 100 env-steps, past the 8 of warm-up
    assert first.shape == (25, 4, 2) and set(first.unique().tolist()) == set(range(6))  # uniform, all six actions
    warm.record([1.0] * 4)
    assert inner.recorded == []  # warm-up episodes never reach MEP's priorities
    saved = warm.state_dict()
    warm.draw()  # the next episode plays the pool
    assert (warm.act(None, generator) == 5).all() and inner.draws == 2
    warm.record([2.0] * 4)
    assert inner.recorded == [[2.0] * 4]

    resumed = RandomWarmup(_Constant(), env_steps=8, n_agents=2, games=4)
    resumed.load_state_dict(saved)  # resumed games start a new episode: past the warm-up, it meets the pool
    assert resumed.done == 100 and (resumed.act(None, generator) == 5).all()
    early = RandomWarmup(_Constant(), env_steps=800, n_agents=2, games=4)
    early.load_state_dict(saved)
    assert early.warming and not (early.act(None, generator) == 5).all()
    with pytest.raises(ValueError, match="warmup-env-steps -1"):
        RandomWarmup(_Constant(), env_steps=-1, n_agents=2, games=4)


def test_warmup_best_response_meets_the_pool_only_after_the_warmup_and_resumes_it(sp_run, tmp_path, monkeypatch):
    from training.partners import PoolPartners

    calls = []
    real_act = PoolPartners.act
    monkeypatch.setattr(PoolPartners, "act", lambda self, obs, g: calls.append(1) or real_act(self, obs, g))
    config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                rollout_steps=100, total_env_steps=4800, hidden=16, minibatch=200, epochs=1,
                                run_dir=str(tmp_path / "warm"), progress=False, checkpoint_every=1,
                                warmup_env_steps=1200)
    train(config)
    assert len(calls) == 400  # 6 games x 400 steps of the first episode are warm-up: only the second meets the pool
    assert json.loads((tmp_path / "warm" / "config.json").read_text())["config"]["warmup_env_steps"] == 1200
    calls.clear()
    early = dataclasses.replace(config, total_env_steps=600, run_dir=str(tmp_path / "halves"))
    train(early)  # stops inside the warm-up
    assert not calls
    assert torch.load(tmp_path / "halves" / "checkpoint.pt", weights_only=False)["partners"]["warmup_done"] == 600
    train(dataclasses.replace(early, total_env_steps=1800))  # resumed: 600 more warm-up env-steps are owed
    assert not calls
    train(dataclasses.replace(early, total_env_steps=2400))  # resumed past the warm-up: fresh episodes meet the pool
    assert len(calls) == 100
