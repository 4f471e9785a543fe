import dataclasses

import numpy as np
import pytest
import torch

from agents.networks import StackedMLP
from training.algorithms.influence import InfluenceConfig, InfluenceModel, labels_for
from training.algorithms.mappo import PRESETS, train


def constant(module, value):
    """Make every member output `value` (as a logit) whatever the input."""
    with torch.no_grad():
        for weight in module.weights:
            weight.zero_()
        for i, bias in enumerate(module.biases):
            bias.fill_(value if i == len(module.biases) - 1 else 0.0)


def test_influence_reward_sign_and_masking():
    model = InfluenceModel(teams=2, n_agents=3, global_size=4, config=InfluenceConfig(hidden=8))
    constant(model.omega, 0.0)  # ω = 0.5
    constant(model.q, 2.0)  # q = sigmoid(2) ≈ 0.88
    glob = torch.randn(2, 5, 4)
    actions = torch.randint(0, 6, (2, 3, 5))
    valid = torch.tensor([[True, True, False, True, True], [True] * 5])
    reward = model.reward(glob, actions, valid)
    expected = torch.sigmoid(torch.tensor(2.0)) - 0.5
    assert reward.shape == (2, 3, 5)
    torch.testing.assert_close(reward[0, :, 0], torch.full((3,), float(expected)))
    assert (reward[0, :, 2] == 0).all()  # masked window
    constant(model.q, -2.0)  # i's action makes j's event less likely: no reward (positive part only)
    assert (model.reward(glob, actions, valid) == 0).all()


def test_influence_predictors_learn_a_planted_dependence():
    torch.manual_seed(0)
    model = InfluenceModel(teams=1, n_agents=2, global_size=3, config=InfluenceConfig(hidden=16, lr=3e-3, batch=256))
    n = 4096
    glob = torch.randn(1, n, 3)
    actions = torch.randint(0, 6, (1, 2, n))
    labels = torch.zeros(1, 2, n)
    labels[0, 1] = (actions[0, 0] == 5).float()  # j = 1 has an event exactly when i = 0 interacts
    labels[0, 0] = (torch.rand(n) < 0.3).float()
    valid = torch.ones(1, n, dtype=torch.bool)
    generator = torch.Generator().manual_seed(0)
    for _ in range(40):
        model.fit(glob, actions, labels, valid, generator)
    reward = model.reward(glob, actions, valid)
    interacting = actions[0, 0] == 5
    assert reward[0, 0, interacting].mean() > 0.3 > reward[0, 0, ~interacting].mean()


def test_labels_for_orders_samples_like_the_rollout():
    effective = np.zeros((6, 4, 2), dtype=bool)  # T=6, K*B = 2 teams x 2 games, A = 2
    effective[3, 2, 1] = True  # team 1, game 0, seat 1 acts at t = 3
    labels, valid = labels_for(effective, np.zeros((6, 4), dtype=bool), teams=2, horizon_k=2)
    assert labels.shape == (2, 2, 12) and valid.shape == (2, 12)
    # sample index = t * B + b; the label at t = 1 and t = 2 (look-ahead 2) of team 1, game 0, seat 1
    assert labels[1, 1].nonzero().flatten().tolist() == [2, 4]
    assert valid[0].tolist() == [True] * 8 + [False] * 4


def test_smoke_pool_training_with_influence_logs_its_terms(tmp_path):
    config = dataclasses.replace(PRESETS["smoke"][1], teams=2, mep_lambda=0.01, influence_lambda=5.0,
                                 run_dir=str(tmp_path / "ibts"))
    rows = train(config).metrics
    assert {"influence_bce", "influence_reward", "event_rate"} <= set(rows[-1])
    # r_inf is the positive part of q - ω: zero only if q never exceeds ω (a dead term)
    assert all(np.isfinite(r["influence_bce"]) for r in rows)
    assert all(r["influence_reward"] > 0 for r in rows), [r["influence_reward"] for r in rows]


def test_marginal_baseline_counts_only_what_the_action_changes():
    model = InfluenceModel(teams=1, n_agents=2, global_size=4, config=InfluenceConfig(hidden=8))
    constant(model.omega, 0.0)  # ω = 0.5, miscalibrated against q
    constant(model.q, 2.0)  # q ≈ 0.88 whatever i does: no influence at all
    glob = torch.randn(1, 6, 4)
    actions = torch.randint(0, 6, (1, 2, 6))
    valid = torch.ones(1, 6, dtype=torch.bool)
    policy = torch.softmax(torch.randn(1, 2, 6, 6), -1)
    assert (model.reward(glob, actions, valid) > 0.3).all()  # the classifier baseline calls the gap influence
    torch.testing.assert_close(model.reward(glob, actions, valid, policy), torch.zeros(1, 2, 6))
    model.q = StackedMLP(2, [4 + 6, 1])  # now only i's INTERACT (action 5) raises j's event: q = 0.88, else 0.5
    with torch.no_grad():
        model.q.weights[0].zero_()
        model.q.biases[0].zero_()
        model.q.weights[0][:, 4 + 5, 0] = 2.0
    q_yes = torch.sigmoid(torch.tensor(2.0))
    actions[:] = 5
    reward = model.reward(glob, actions, valid, policy)
    marginal = policy[0, 0, :, 5] * q_yes + (1 - policy[0, 0, :, 5]) * 0.5
    torch.testing.assert_close(reward[0, 0], q_yes - marginal, atol=1e-5, rtol=1e-5)


def test_pool_trains_with_the_marginal_baseline(tmp_path):
    config = dataclasses.replace(PRESETS["smoke"][1], run_dir=str(tmp_path / "run"), teams=2, total_env_steps=400,
                                 influence_lambda=5.0, influence_baseline="marginal")
    rows = train(config).metrics
    # the positive part of q(a) - E_π q: zero only if i's action never changes q (the term is dead)
    assert all(row["influence_reward"] > 0 for row in rows), [row["influence_reward"] for row in rows]
    bad = dataclasses.replace(config, influence_baseline="guess", run_dir=str(tmp_path / "bad"))
    try:
        train(bad)
    except ValueError as error:
        assert "classifier or marginal" in str(error)
    else:
        raise AssertionError("an unknown baseline must be refused")


def test_team_reward_sharing_gives_every_agent_its_team_mean(tmp_path, monkeypatch):
    import training.algorithms.mappo as mappo
    from training.algorithms.mappo import Rollout, share_team_reward

    rewards = torch.arange(2 * 6 * 3, dtype=torch.float32).reshape(2, 6, 3)  # T 2, 3 teams x 2 agents, B 3
    rollout = Rollout(*[None] * 5, rewards=rewards.clone(), dones=None, next_values=None, scores=[], deliveries=[])
    share_team_reward(rollout, teams=3, n_agents=2)
    for team in range(3):
        mean = (rewards[:, 2 * team] + rewards[:, 2 * team + 1]) / 2
        for agent in (2 * team, 2 * team + 1):
            torch.testing.assert_close(rollout.rewards[:, agent], mean)
    config = dataclasses.replace(PRESETS["smoke"][1], run_dir=str(tmp_path / "run"), teams=2, total_env_steps=400,
                                 influence_lambda=5.0, reward_sharing="team")
    seen, update = [], mappo.update
    monkeypatch.setattr(mappo, "update", lambda config, pop, rollout, *rest: (
        seen.append(rollout.rewards.clone()), update(config, pop, rollout, *rest))[1])
    train(config)
    for rewards in seen:  # the PPO update sees one reward per team, though influence is paid per agent
        by_team = rewards.reshape(rewards.shape[0], 2, 2, -1)
        torch.testing.assert_close(by_team[:, :, 0], by_team[:, :, 1])
    assert len(seen) == 2
    with pytest.raises(ValueError, match="agent or team"):
        train(dataclasses.replace(config, reward_sharing="seat", run_dir=str(tmp_path / "bad")))


def test_influence_gate_opens_per_team_once_its_episodes_average_the_threshold():
    from training.algorithms.mappo import open_shaping_gate

    gate = torch.tensor([False, False, False, True])
    gate = open_shaping_gate(gate, [[0.0, 20.0], [20.0, 20.0], [], []], threshold=20.0)
    assert gate.tolist() == [False, True, False, True]  # a lucky soup in one episode of two is not enough
    assert open_shaping_gate(gate, [[0.0], [0.0], [], []], 20.0).tolist() == gate.tolist()  # never closes


def test_gated_shaping_pays_only_open_teams_and_survives_a_resume(tmp_path, monkeypatch):
    import training.algorithms.mappo as mappo

    config = dataclasses.replace(PRESETS["smoke"][1], run_dir=str(tmp_path / "run"), teams=2, total_env_steps=400,
                                 influence_lambda=5.0, mep_lambda=0.01,
                                 shaping_after_score=20.0)
    seen, update = [], mappo.update
    monkeypatch.setattr(mappo, "update", lambda config, pop, rollout, *rest: (
        seen.append(rollout.rewards.clone()), update(config, pop, rollout, *rest))[1])
    monkeypatch.setattr(mappo, "open_shaping_gate", lambda gate, scores, threshold: gate | torch.tensor([False, True]))
    rows = train(config).metrics
    assert [row["shaped_teams"] for row in rows] == [1.0, 1.0]
    for rewards in seen:
        by_team = rewards.reshape(rewards.shape[0], 2, 2, -1)
        torch.testing.assert_close(by_team[:, 0, 0], by_team[:, 0, 1])  # closed: the shared r_env alone
    assert any(not torch.equal(r.reshape(r.shape[0], 2, 2, -1)[:, 1, 0], r.reshape(r.shape[0], 2, 2, -1)[:, 1, 1])
               for r in seen)  # open: each agent's own influence on top
    counters = torch.load(tmp_path / "run" / "checkpoint.pt", weights_only=False)["counters"]
    assert (counters["shaping_on_0"], counters["shaping_on_1"]) == (0.0, 1.0)
    monkeypatch.setattr(mappo, "open_shaping_gate", lambda gate, scores, threshold: gate)  # nobody delivers from now on
    (tmp_path / "run" / "done.json").unlink()
    rows = train(dataclasses.replace(config, total_env_steps=600)).metrics
    assert [row["shaped_teams"] for row in rows] == [1.0]  # the resumed run remembers team 1 is open


def test_diversity_bonus_starts_after_mep_start_env_steps(tmp_path, monkeypatch):
    import training.algorithms.mappo as mappo

    config = dataclasses.replace(PRESETS["smoke"][1], run_dir=str(tmp_path / "run"), teams=2, mep_lambda=0.5,
                                 mep_start=400)  # 200 env-steps per team and update: updates 3 and 4 get it
    seen, update = [], mappo.update
    monkeypatch.setattr(mappo, "update", lambda config, pop, rollout, *rest: (
        seen.append(rollout.rewards.clone()), update(config, pop, rollout, *rest))[1])
    train(config)
    assert len(seen) == 4
    for index, rewards in enumerate(seen):
        by_team = rewards.reshape(rewards.shape[0], 2, 2, -1)
        same = torch.equal(by_team[:, :, 0], by_team[:, :, 1])  # r_env alone is the same for both agents
        assert same == (index < 2), index
    with pytest.raises(ValueError, match="must be >= 0"):
        train(dataclasses.replace(config, mep_start=-1, run_dir=str(tmp_path / "bad")))
