"""Partners whose actions are now and then uniformly random (`--partner-noise`)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch

from overcooked.enums import Action
from overcooked.layouts import get_layout
from tests.training.test_best_response import sp_run  # noqa: F401  (the module's self-play pool fixture)
from tests.training.test_mixed_pool import FEATURES, GAMES, SEATS, SLOTS, always
from training.algorithms.best_response import BestResponseConfig, make_partners, outside_the_paper, train
from training.algorithms.partners import PartnerNoise, PoolPartners, RandomWarmup, ScriptedPartners


def pool_partners(action: Action, generator: torch.Generator) -> PoolPartners:
    return PoolPartners(always(action, SLOTS), SEATS, games_per_slot=GAMES, seat=-1, prioritized=False,
                        priority_alpha=1.0, generator=generator)


def test_each_partner_action_is_replaced_with_the_given_probability_by_a_uniform_one():
    generator = torch.Generator().manual_seed(0)
    inner = pool_partners(Action.NORTH, generator)
    partners = PartnerNoise(inner, 0.3)
    assert partners.entries == inner.entries and partners.slots == inner.slots
    obs = torch.zeros(SLOTS * GAMES, SEATS, FEATURES)
    actions = torch.cat([partners.act(obs, generator) for _ in range(2000)])
    counts = np.bincount(actions.reshape(-1).numpy(), minlength=6) / actions.numel()
    # kept with 0.7, and each of the six actions with 0.3 / 6, NORTH's own included
    assert counts[int(Action.NORTH)] == pytest.approx(0.7 + 0.05, abs=0.01)
    others = np.delete(counts, int(Action.NORTH))
    assert others == pytest.approx(np.full(5, 0.05), abs=0.006)
    first = PartnerNoise(pool_partners(Action.NORTH, torch.Generator()), 0.3).act(obs, torch.Generator().manual_seed(4))
    again = PartnerNoise(pool_partners(Action.NORTH, torch.Generator()), 0.3).act(obs, torch.Generator().manual_seed(4))
    assert torch.equal(first, again)  # seeded by the generator it is given


def test_the_inner_partners_keep_their_episode_returns_and_checkpoint():
    generator = torch.Generator().manual_seed(1)
    inner = pool_partners(Action.SOUTH, generator)
    partners = PartnerNoise(inner, 0.5)
    partners.draw()
    partners.record(np.repeat(np.arange(SLOTS, dtype=float), GAMES))
    assert inner.seen.all()
    assert partners.state_dict().keys() == inner.state_dict().keys()
    other = pool_partners(Action.SOUTH, torch.Generator())
    PartnerNoise(other, 0.5).load_state_dict(partners.state_dict())
    assert torch.equal(other.entry, inner.entry) and np.array_equal(other.returns, inner.returns)


@pytest.mark.parametrize("prob", [-0.1, 1.5])
def test_a_probability_outside_the_unit_interval_is_refused(prob):
    with pytest.raises(ValueError, match="--partner-noise"):
        PartnerNoise(pool_partners(Action.NORTH, torch.Generator()), prob)


def test_noise_wraps_the_scripted_partners_and_the_warm_up_wraps_it(sp_run):  # noqa: F811
    config = BestResponseConfig(pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                scripted_partners="greedy", scripted_mix=0.5, partner_noise=0.2)
    layout = get_layout(json.loads((sp_run / "config.json").read_text())["config"]["layout"])
    noised = make_partners(config, layout, torch.Generator())
    assert isinstance(noised, PartnerNoise) and isinstance(noised.inner, ScriptedPartners)
    warm = make_partners(dataclasses.replace(config, warmup_env_steps=10), layout, torch.Generator())
    assert isinstance(warm, RandomWarmup) and isinstance(warm.inner, PartnerNoise)
    assert not isinstance(make_partners(dataclasses.replace(config, partner_noise=0.0), layout, torch.Generator()),
                          PartnerNoise)  # 0: the partners' own actions, no draws taken


def test_a_best_response_with_noisy_partners_trains_resumes_and_says_so(sp_run, tmp_path):  # noqa: F811
    config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                rollout_steps=50, total_env_steps=600, hidden=16, minibatch=100, epochs=1,
                                run_dir=str(tmp_path / "br"), progress=False, checkpoint_every=1, partner_noise=0.25)
    run, _, metrics = train(config)
    assert len(metrics) == 2
    recorded = json.loads((run / "config.json").read_text())["config"]
    assert recorded["partner_noise"] == 0.25
    assert "each partner's action uniformly random with probability 0.25" in outside_the_paper(recorded)
    _, _, rows = train(dataclasses.replace(config, total_env_steps=1200))  # continues from the checkpoint
    assert [int(r["update"]) for r in rows] == [3, 4]
    plain = BestResponseConfig(pool_run=str(sp_run), method="mep", run_dir=str(tmp_path / "plain"))
    assert outside_the_paper(dataclasses.asdict(plain)) == []
