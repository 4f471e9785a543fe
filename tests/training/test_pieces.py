import numpy as np
import torch

from agents.networks import StackedMLP
from training.algorithms.gae import compute_gae
from training.algorithms.mappo import MappoConfig, build_population, mep_bonus
from training.algorithms.ppo import ValueNorm, approx_kl, clip_grad_norm_per_member, policy_loss, value_loss


def gae_loop(rewards, values, next_value, dones, gamma, lam):
    """Textbook GAE, one sequence at a time."""
    t_len = len(rewards)
    adv = np.zeros(t_len)
    last = 0.0
    for t in reversed(range(t_len)):
        nxt = next_value if t == t_len - 1 else values[t + 1]
        alive = 1.0 - dones[t]
        delta = rewards[t] + gamma * nxt * alive - values[t]
        last = delta + gamma * lam * alive * last
        adv[t] = last
    return adv


def test_gae_matches_a_plain_loop():
    rng = np.random.default_rng(0)
    rewards, values = rng.normal(size=(50, 3, 4)), rng.normal(size=(50, 3, 4))
    dones = (rng.random((50, 3, 4)) < 0.1).astype(float)
    next_values = rng.normal(size=(3, 4))
    adv, ret = compute_gae(*(torch.tensor(x) for x in (rewards, values, next_values, dones)), 0.99, 0.95)
    for i in range(3):
        for j in range(4):
            expected = gae_loop(rewards[:, i, j], values[:, i, j], next_values[i, j], dones[:, i, j], 0.99, 0.95)
            np.testing.assert_allclose(adv[:, i, j].numpy(), expected, rtol=1e-10)
    np.testing.assert_allclose(ret.numpy(), adv.numpy() + values)


def test_ppo_losses_on_hand_made_numbers():
    logp = torch.log(torch.tensor([[0.5, 0.2]]))
    old = torch.log(torch.tensor([[0.25, 0.4]]))  # ratios 2.0 and 0.5
    adv = torch.tensor([[1.0, -1.0]])
    # clip 0.2: first min(2*1, 1.2*1) = 1.2; second min(0.5*-1, 0.8*-1) = -0.8; loss = -(1.2 - 0.8)/2
    assert torch.allclose(policy_loss(logp, old, adv, 0.2), torch.tensor([-0.2]))
    values, old_v, ret = torch.tensor([[2.0, 0.0]]), torch.tensor([[0.0, 0.0]]), torch.tensor([[3.0, 30.0]])
    # first: unclipped error 1 -> 0.5, clipped value 0.2 -> error 2.8 -> 3.92: max 3.92
    # second: error 30 with delta 10 -> huber 10 * (30 - 5) = 250 (both branches)
    assert torch.allclose(value_loss(values, old_v, ret, 0.2, 10.0), torch.tensor([(3.92 + 250.0) / 2]))
    assert torch.allclose(approx_kl(logp, logp), torch.tensor([0.0]))


def test_stacked_mlp_equals_separate_modules():
    torch.manual_seed(0)
    stacked = StackedMLP(3, [5, 8, 8, 6])
    x = torch.randn(3, 7, 5)
    out = stacked(x)
    for k in range(3):
        member = stacked.member(k)
        seq = torch.nn.Sequential(torch.nn.Linear(5, 8), torch.nn.Tanh(), torch.nn.Linear(8, 8), torch.nn.Tanh(),
                                  torch.nn.Linear(8, 6))
        with torch.no_grad():
            for i, layer in enumerate([seq[0], seq[2], seq[4]]):
                layer.weight.copy_(member[f"weight_{i}"].T)
                layer.bias.copy_(member[f"bias_{i}"][0])
        torch.testing.assert_close(out[k], seq(x[k]))
    rebuilt = StackedMLP.from_members([stacked.member(k) for k in range(3)])
    torch.testing.assert_close(rebuilt(x), out)


def test_grad_clipping_is_per_member():
    w = torch.nn.Parameter(torch.zeros(2, 3))
    w.grad = torch.tensor([[3.0, 4.0, 0.0], [0.3, 0.4, 0.0]])  # norms 5 and 0.5
    norms = clip_grad_norm_per_member([w], max_norm=1.0)
    torch.testing.assert_close(norms, torch.tensor([5.0, 0.5]))
    torch.testing.assert_close(w.grad, torch.tensor([[0.6, 0.8, 0.0], [0.3, 0.4, 0.0]]), rtol=1e-4, atol=1e-4)


def test_value_norm_round_trip():
    norm = ValueNorm(2)
    x = torch.tensor([[1.0, 3.0, 5.0], [100.0, 200.0, 300.0]])
    for _ in range(50):
        norm.update(x)
    torch.testing.assert_close(norm.denormalize(norm.normalize(x)), x)
    assert norm.normalize(x).abs().max() < 2.0


def test_mep_bonus_equals_a_direct_computation():
    config = MappoConfig(teams=3, hidden=8)
    pop = build_population(config, n_agents=2, obs_size=5, global_size=4)
    obs = torch.randn(6, 4, 5)  # members (team-major: team k seat a = 2k + a), 4 games each
    actions = torch.randint(0, 6, (6, 4))
    bonus = mep_bonus(pop, obs, actions, teams=3, n_agents=2, eps=1e-8)
    with torch.no_grad():
        for team in range(3):
            for seat in range(2):
                m = 2 * team + seat
                probs = [torch.softmax(pop.actors(obs.new_zeros(6, 4, 5).index_copy(0, torch.tensor([2 * k + seat]),
                                                                                      obs[m : m + 1]))[2 * k + seat],
                                       -1) for k in range(3)]
                mean = torch.stack([p.gather(-1, actions[m].unsqueeze(-1)).squeeze(-1) for p in probs]).mean(0)
                torch.testing.assert_close(bonus[m], -torch.log(mean.clamp(min=1e-8)))
