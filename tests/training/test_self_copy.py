"""The learner's own copies at the partner seats of part of a best response's slots (`--self-play-share`)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch

from agents.networks import StackedMLP
from overcooked.enums import Action
from overcooked.layouts import get_layout
from overcooked.observe import vector_size
from tests.training.test_best_response import sp_run  # noqa: F401  (the module's self-play pool fixture)
from tests.training.test_mixed_pool import FEATURES, GAMES, SEATS, SLOTS, always
from training.algorithms.best_response import BestResponseConfig, make_partners, train
from training.algorithms.partners import LearnerCopy, PoolPartners, RandomWarmup, SelfCopy
from training.algorithms.rollout import N_ACTIONS


def learner_that_picks(action: Action, inputs: int = FEATURES) -> StackedMLP:
    actors = StackedMLP(1, [inputs, 4, N_ACTIONS])
    with torch.no_grad():
        actors.biases[-1][..., int(action)] = 100.0
    return actors


def test_the_copied_slots_play_the_learner_s_current_weights_at_every_seat():
    generator = torch.Generator().manual_seed(0)
    inner = PoolPartners(always(Action.NORTH, SLOTS), SEATS, games_per_slot=GAMES, seat=-1, prioritized=True,
                         priority_alpha=1.0, generator=generator)
    learner = LearnerCopy(learner_that_picks(Action.SOUTH))
    partners = SelfCopy(inner, learner, 0.5, n_agents=SEATS, games_per_slot=GAMES, generator=generator)
    assert partners.entries == [f"team{k}" for k in range(SLOTS)] + ["self"]
    drawn = set()
    for _ in range(6):  # every episode: half the slots, drawn anew, are the learner's own
        partners.draw()
        actions = partners.act(torch.zeros(SLOTS * GAMES, SEATS, FEATURES), generator).reshape(SLOTS, GAMES, SEATS)
        assert int(partners.copied.sum()) == 2
        assert (actions[partners.copied] == Action.SOUTH).all() and (actions[~partners.copied] == Action.NORTH).all()
        drawn.add(tuple(partners.copied.tolist()))
    assert len(drawn) > 1
    learner.actors = learner_that_picks(Action.EAST)  # the copies follow the learner's weights as they change
    actions = partners.act(torch.zeros(SLOTS * GAMES, SEATS, FEATURES), generator).reshape(SLOTS, GAMES, SEATS)
    assert (actions[partners.copied] == Action.EAST).all()

    partners.record(np.repeat(np.arange(SLOTS, dtype=float) * 10, GAMES))  # the copies' games rank no pool team
    kept = set(torch.nonzero(~partners.copied)[:, 0].tolist())
    assert {e for e in range(SLOTS) if inner.seen[e]} == {int(inner.entry[s]) for s in kept}
    again = SelfCopy(inner, learner, 0.5, n_agents=SEATS, games_per_slot=GAMES, generator=generator)
    again.load_state_dict(partners.state_dict())
    assert torch.equal(again.copied, partners.copied)


def test_a_teacher_s_copies_see_its_context_of_their_own_game():
    class Context:
        context = torch.arange(SLOTS * GAMES, dtype=torch.float32)[:, None]  # (B, 1): the game's index

    actors = StackedMLP(1, [FEATURES + 1, N_ACTIONS])
    with torch.no_grad():  # logits = (context, 0, ...): NORTH (0) wins wherever the game index is above 0
        actors.weights[0].zero_()
        actors.weights[0][0, FEATURES, int(Action.NORTH)] = 100.0
        actors.biases[0][..., int(Action.SOUTH)] = 50.0
    generator = torch.Generator().manual_seed(1)
    inner = PoolPartners(always(Action.WEST, SLOTS), SEATS, games_per_slot=GAMES, seat=0, prioritized=False,
                         priority_alpha=1.0, generator=generator)
    partners = SelfCopy(inner, LearnerCopy(actors, Context()), 1.0, n_agents=SEATS, games_per_slot=GAMES,
                        generator=generator)
    actions = partners.act(torch.zeros(SLOTS * GAMES, SEATS, FEATURES), generator)
    assert (actions[0] == Action.SOUTH).all() and (actions[1:] == Action.NORTH).all()


@pytest.mark.parametrize("share", [-0.1, 1.5])
def test_a_share_outside_the_slots_is_refused(share):
    inner = PoolPartners(always(Action.NORTH, 2), SEATS, games_per_slot=1, seat=0, prioritized=False,
                         priority_alpha=1.0, generator=torch.Generator())
    with pytest.raises(ValueError, match="--self-play-share"):
        SelfCopy(inner, LearnerCopy(), share, n_agents=SEATS, games_per_slot=1, generator=torch.Generator())


def test_copies_act_only_once_bound_and_only_for_a_trainer(sp_run):  # noqa: F811
    config = BestResponseConfig(pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                self_play_share=0.5)
    layout = get_layout(json.loads((sp_run / "config.json").read_text())["config"]["layout"])
    with pytest.raises(ValueError, match="only a trainer's own partners"):
        make_partners(config, layout, torch.Generator())
    unbound = make_partners(config, layout, torch.Generator(), LearnerCopy())
    with pytest.raises(RuntimeError, match="bound"):
        unbound.act(torch.zeros(3 * 2, layout.n_agents, vector_size(layout)), torch.Generator())
    warm = make_partners(dataclasses.replace(config, warmup_env_steps=10), layout, torch.Generator(), LearnerCopy())
    assert isinstance(warm, RandomWarmup) and isinstance(warm.inner, SelfCopy)  # the warm-up is random everywhere


def test_a_best_response_with_its_copies_trains_and_resumes(sp_run, tmp_path):  # noqa: F811
    config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                rollout_steps=50, total_env_steps=600, hidden=16, minibatch=100, epochs=1,
                                run_dir=str(tmp_path / "br"), progress=False, checkpoint_every=1, prioritized=True,
                                self_play_share=0.34)
    run, _, metrics = train(config)
    assert len(metrics) == 2
    info = json.loads((run / "config.json").read_text())
    assert info["pool_entries"] == ["team0:final", "team1:final", "team2:final", "self"]
    assert info["config"]["self_play_share"] == 0.34
    saved = torch.load(run / "checkpoint.pt", weights_only=False)["partners"]
    assert set(saved) == {"inner", "copied"} and int(saved["copied"].sum()) == 1
    _, _, rows = train(dataclasses.replace(config, total_env_steps=1200))  # continues from the checkpoint
    assert [int(r["update"]) for r in rows] == [3, 4]


def test_the_selfplay_variants_give_their_best_responses_the_share(tmp_path):
    from tests.training.test_variants import FAIR
    from training.experiments.experiment import load

    fair = load(FAIR, runs=tmp_path)
    scope = "pipeline/seed1"
    argv = list(fair.nodes[f"mep/{scope}/mep-selfplay"].argv)
    assert argv[argv.index("--self-play-share") + 1] == "0.4"
    assert "--self-play-share" not in fair.nodes[f"mep/{scope}"].argv  # the paper's MEP is untouched
    warm, random_first = (list(fair.nodes[f"mep/{scope}/{v}"].argv) for v in ("mep-selfwarmup", "mep-warmup"))
    assert warm[warm.index("--warmup-partners") + 1] == "self" and "--warmup-partners" not in random_first
    assert warm[warm.index("--warmup-env-steps") + 1] == random_first[random_first.index("--warmup-env-steps") + 1]
    gentle = list(fair.nodes[f"teacher/{scope}/ibts-warmup-gentle/seat0"].argv)
    assert "--no-steer-in-warmup" in gentle and gentle[gentle.index("--steer-alpha") + 1] == "0.05"


def test_a_learner_warm_started_from_a_best_response_acts_as_it_did_and_ignores_new_inputs():
    from training.algorithms.best_response import warm_start

    source = StackedMLP(1, [FEATURES, 8, N_ACTIONS])
    target = StackedMLP(1, [FEATURES + 3, 8, N_ACTIONS])  # a teacher: its c_t after the observation
    warm_start(target, source.state_dict(), "actor")
    obs = torch.randn(1, 10, FEATURES)
    context = torch.randn(1, 10, 3)
    assert torch.allclose(target(torch.cat([obs, context], dim=-1)), source(obs))
    target.weights[0].data[0, FEATURES:] += 1.0  # the new inputs do count once the learner trains them
    assert not torch.allclose(target(torch.cat([obs, context], dim=-1)), source(obs))
    with pytest.raises(ValueError, match="layer 0 is"):
        warm_start(StackedMLP(1, [FEATURES, 16, N_ACTIONS]), source.state_dict(), "actor")
    with pytest.raises(ValueError, match="layers"):
        warm_start(StackedMLP(1, [FEATURES, 8, 8, N_ACTIONS]), source.state_dict(), "actor")


def test_a_best_response_starts_from_another_run_s_weights(sp_run, tmp_path):  # noqa: F811
    config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                rollout_steps=50, total_env_steps=600, hidden=16, minibatch=100, epochs=1,
                                run_dir=str(tmp_path / "first"), progress=False)
    first, trained, _ = train(dataclasses.replace(config, seed=1))  # another seed: another initial actor

    def distance(actors: StackedMLP) -> float:
        return sum(float((a - b).abs().sum()) for a, b in zip(actors.state_dict().values(),
                                                               trained.state_dict().values(), strict=True))

    one_update = dataclasses.replace(config, total_env_steps=300)
    _, started, _ = train(dataclasses.replace(one_update, run_dir=str(tmp_path / "second"), init_from=str(first)))
    _, fresh, _ = train(dataclasses.replace(one_update, run_dir=str(tmp_path / "fresh")))
    assert distance(started) < distance(fresh) / 10  # one update away from the source, not from a fresh start
    with pytest.raises(FileNotFoundError):
        train(dataclasses.replace(config, run_dir=str(tmp_path / "third"), init_from=str(tmp_path / "nowhere")))
