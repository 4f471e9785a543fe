"""A second pool's teams in part of a best response's slots, and the variants that wire HSP's pool into them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from agents.networks import StackedMLP
from overcooked.enums import Action
from tests.training.test_variants import FAIR, paper_only
from training.algorithms.partners import MixedPool, Pool, PoolPartners
from training.algorithms.rollout import N_ACTIONS
from training.experiments.experiment import ExperimentError, load, parse

SLOTS, GAMES, SEATS, FEATURES = 4, 3, 3, 5


def always(action: Action, teams: int) -> Pool:
    """A pool of `teams` teams whose every actor always picks `action`."""
    actors = StackedMLP(teams * SEATS, [FEATURES, 4, N_ACTIONS])
    with torch.no_grad():
        actors.biases[-1][..., int(action)] = 100.0
    return Pool(actors.requires_grad_(False), [f"team{k}" for k in range(teams)])


def test_the_mixed_slots_play_the_second_pool_and_keep_their_returns_apart():
    generator = torch.Generator().manual_seed(0)
    inner = PoolPartners(always(Action.NORTH, SLOTS), SEATS, games_per_slot=GAMES, seat=-1, prioritized=True,
                         priority_alpha=1.0, generator=generator)
    mixed = MixedPool(inner, always(Action.SOUTH, 2), 0.5, n_agents=SEATS, games_per_slot=GAMES, generator=generator)
    assert mixed.entries == [f"team{k}" for k in range(SLOTS)] + ["mixed:team0", "mixed:team1"]
    for _ in range(5):  # every episode: half the slots, drawn anew, play the second pool at every seat
        mixed.draw()
        actions = mixed.act(torch.zeros(SLOTS * GAMES, SEATS, FEATURES), generator).reshape(SLOTS, GAMES, SEATS)
        assert int(mixed.mixed.sum()) == 2
        assert (actions[mixed.mixed] == Action.SOUTH).all() and (actions[~mixed.mixed] == Action.NORTH).all()
    scores = np.repeat(np.arange(SLOTS, dtype=float) * 10, GAMES)
    mixed.record(scores)
    slots = torch.nonzero(mixed.mixed)[:, 0].tolist()
    for team in set(mixed.team.tolist()):  # each mixed team holds the mean score of the slot it played
        assert mixed.returns[team] in {10.0 * slot for slot in slots}
    kept = set(torch.nonzero(~mixed.mixed)[:, 0].tolist())
    assert {e for e in range(SLOTS) if inner.seen[e]} == {int(inner.entry[s]) for s in kept}  # only the inner slots
    state = mixed.state_dict()
    again = MixedPool(inner, always(Action.SOUTH, 2), 0.5, n_agents=SEATS, games_per_slot=GAMES, generator=generator)
    again.load_state_dict(state)
    assert torch.equal(again.mixed, mixed.mixed) and torch.equal(again.team, mixed.team)


@pytest.mark.parametrize("share", [0.0, 1.5])
def test_a_share_outside_the_slots_is_refused(share):
    inner = PoolPartners(always(Action.NORTH, 2), SEATS, games_per_slot=1, seat=0, prioritized=False,
                         priority_alpha=1.0, generator=torch.Generator())
    with pytest.raises(ValueError, match="--mix-pool-share"):
        MixedPool(inner, always(Action.SOUTH, 1), share, n_agents=SEATS, games_per_slot=1,
                  generator=torch.Generator())


def test_the_hsp_variants_wire_the_hidden_utility_pool_into_their_best_responses(tmp_path):
    fair = load(FAIR, runs=tmp_path)
    scope = "forced_coordination_3/seed1"
    pool = f"hsp_pool/{scope}"
    for node_id in (f"mep/{scope}/mep-hsp", f"gamma/{scope}/gamma-hsp",
                    *(f"teacher/{scope}/ibts-hsp/seat{s}" for s in range(3))):
        node = fair.nodes[node_id]
        argv = list(node.argv)
        assert argv[argv.index("--mix-pool-run") + 1] == str(fair.runs / pool) and pool in node.deps, node_id
        assert argv[argv.index("--mix-pool-share") + 1] == "0.5"
    distill = fair.nodes[f"distill/{scope}/ibts-hsp"]  # the distillation rolls the teachers out with their own pool
    assert "--mix-pool-run" not in distill.argv and pool not in distill.deps
    assert "--mix-pool-run" not in fair.nodes[f"mep/{scope}"].argv  # the paper's MEP is untouched


VARIANT = """
[variants.mep-mix]
method = "mep"
{body}
"""


@pytest.mark.parametrize(("body", "methods", "message"), [
    ('partner_pool = "hsp"', '"sp", "mep", "hsp", "mep-mix"', "no stage sets mix_pool_share"),
    ("mep = { mix_pool_share = 0.5 }", '"sp", "mep", "hsp", "mep-mix"', "needs partner_pool"),
    ('partner_pool = "hsp"\nmep = { mix_pool_share = 0.5 }', '"sp", "mep", "mep-mix"', "add 'hsp' to methods"),
    ('partner_pool = "nope"\nmep = { mix_pool_share = 0.5 }', '"sp", "mep", "mep-mix"', "a method that trains a pool"),
    ('partner_pool = "hsp"\nmep = { mix_pool_share = 0.5, mix_pool_run = "x" }', '"sp", "mep", "hsp", "mep-mix"',
     "wired from partner_pool"),
])
def test_a_partner_pool_variant_that_does_not_hold_together_is_refused(tmp_path, body, methods, message):
    text = paper_only().replace('methods = ["sp", "fcp", "mep", "gamma", "ibts"]', f"methods = [{methods}]")
    with pytest.raises(ExperimentError, match=message):
        parse(text + VARIANT.format(body=body), FAIR, runs=tmp_path)


STUDY_LIKE = """
name = "s"
[stages.sp]
preset = "smoke"
[stages.hsp_pool]
preset = "smoke"
hidden_utility = 3.0
[settings.forced_coordination_3]
env_steps = 3_000_000
methods = ["sp", "mep", "hsp"]
{extra}
"""


def test_a_setting_s_partner_pool_plays_the_mixed_slots_of_its_methods_stages(tmp_path):
    """Outside variants (a study's shipped recipe), the setting names the pool and a stage the share of its slots."""
    text = STUDY_LIKE.format(extra='partner_pool = "hsp"\n[settings.forced_coordination_3.mep]\nmix_pool_share = 0.5\n')
    study = parse(text, tmp_path / "s.toml", runs=tmp_path)
    mep = study.nodes["mep/forced_coordination_3"]
    argv = list(mep.argv)
    assert argv[argv.index("--mix-pool-run") + 1] == str(tmp_path / "s" / "hsp_pool" / "forced_coordination_3")
    assert argv[argv.index("--mix-pool-share") + 1] == "0.5" and "hsp_pool/forced_coordination_3" in mep.deps
    assert "--mix-pool-run" not in study.nodes["hsp/forced_coordination_3"].argv  # a stage without a share


def test_a_policy_directory_as_partner_pool_plays_the_mixed_slots_without_a_pool_node(tmp_path):
    """`partner_pool = "{zoo}/{layout}/bc"`: the train split's human clones in the slots, a setting's or a variant's."""
    extra = ('partner_pool = "{zoo}/{layout}/bc"\n[settings.forced_coordination_3.mep]\nmix_pool_share = 0.5\n')
    study = parse(STUDY_LIKE.format(extra=extra).replace('"mep", "hsp"', '"mep"'), tmp_path / "s.toml", runs=tmp_path)
    mep = study.nodes["mep/forced_coordination_3"]
    argv = list(mep.argv)
    assert argv[argv.index("--mix-pool-run") + 1] == str(study.zoo / "forced_coordination_3" / "bc")
    assert sorted(mep.deps) == ["mep_pool/forced_coordination_3"]  # the directory is no node of the graph
    text = paper_only() + VARIANT.format(body='partner_pool = "{zoo}/{layout}/bc"\nmep = { mix_pool_share = 0.5 }')
    text = text.replace('methods = ["sp", "fcp", "mep", "gamma", "ibts"]', 'methods = ["sp", "mep", "mep-mix"]')
    fair = parse(text, FAIR, runs=tmp_path)
    mixed = fair.nodes["mep/pipeline/seed0/mep-mix"]
    argv = list(mixed.argv)
    assert argv[argv.index("--mix-pool-run") + 1] == str(fair.zoo / "pipeline" / "bc")
    assert not any(dep.startswith("hsp_pool") for dep in mixed.deps)


@pytest.mark.parametrize(("extra", "message"), [
    ("[settings.forced_coordination_3.mep]\nmix_pool_share = 0.5\n",
     r"mep/forced_coordination_3: mix_pool_share = 0.5 needs partner_pool"),
    ('partner_pool = "ppo_bc"\n', r"partner_pool = 'ppo_bc': a method that trains a pool"),
    ("partner_pool = 3\n", r"partner_pool = 3: a method that trains a pool .*, or a policy directory"),
    ('partner_pool = "ibts"\n', r"missing dependency: partner_pool = 'ibts' plays the pool of 'ibts'; add 'ibts'"),
])
def test_a_setting_s_partner_pool_that_does_not_hold_together_is_refused(tmp_path, extra, message):
    with pytest.raises(ExperimentError, match=message):
        parse(STUDY_LIKE.format(extra=extra), tmp_path / "s.toml", runs=tmp_path)


def test_the_slots_a_wrapper_fills_are_not_the_method_s_own():
    """`Partners.own`: a second pool's, the scripted agents' and the learner's copies' slots are strangers' slots."""
    import torch

    from training.algorithms.partners import LearnerCopy, MixedPool, SelfCopy

    class Inner:
        slots, entries, warming = 4, ["a", "b", "c", "d"], False
        own = torch.ones(4, dtype=torch.bool)
        seat = torch.zeros(8, dtype=torch.long)

        def draw(self) -> None:
            pass

    pool = type("P", (), {"entries": ["x", "y"]})()
    mixed = MixedPool(Inner(), pool, 0.5, n_agents=2, games_per_slot=2, generator=torch.Generator().manual_seed(0))
    assert mixed.own.tolist() == (~mixed.mixed).tolist() and int(mixed.own.sum()) == 2
    copies = SelfCopy(mixed, LearnerCopy(), 0.25, n_agents=2, games_per_slot=2,
                      generator=torch.Generator().manual_seed(1))
    assert copies.own.tolist() == (~mixed.mixed & ~copies.copied).tolist()
    assert int(copies.copied.sum()) == 1


def test_a_card_names_the_second_pool_below_the_runs_root(monkeypatch, tmp_path):
    from training.algorithms.best_response import outside_the_paper

    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path))
    pool = tmp_path / "fair" / "hsp_pool" / "pipeline" / "seed0"
    assert outside_the_paper({"mix_pool_run": str(pool), "mix_pool_share": 0.5}) == [
        "50% of its slots with the teams of `fair/hsp_pool/pipeline/seed0`"]  # not this machine's absolute path


def test_a_behaviour_cloned_model_plays_the_mixed_slots_and_the_human_proxy_is_refused():
    """`--mix-pool-run` may name the train split's bc policy directory: it plays every partner seat of those slots."""
    from pathlib import Path

    from overcooked.layouts import get_layout
    from training.algorithms.best_response import BestResponseConfig, make_partners

    zoo = Path(__file__).parents[2] / "agents" / "zoo" / "forced_coordination"
    layout = get_layout("forced_coordination")
    config = BestResponseConfig(pool_run=str(zoo / "bc"), method="bc", pool_teams=3, mix_pool_run=str(zoo / "bc"),
                                mix_pool_share=0.5)
    partners = make_partners(config, layout, torch.Generator().manual_seed(0))
    assert isinstance(partners, MixedPool) and partners.entries[-1] == "mixed:bc#0" and len(partners.pool.entries) == 1
    assert int(partners.mixed.sum()) == 2  # half of the 3 slots, rounded half up
    with pytest.raises(ValueError, match="hproxy is for evaluation only"):
        make_partners(dataclasses.replace(config, mix_pool_run=str(zoo / "hproxy")), layout, torch.Generator())
    other = zoo.parent / "asymmetric_advantages" / "bc"
    with pytest.raises(ValueError, match="made on 'asymmetric_advantages', the pool plays 'forced_coordination'"):
        make_partners(dataclasses.replace(config, mix_pool_run=str(other)), layout, torch.Generator())


def test_several_runs_join_into_one_second_pool_in_order(tmp_path, monkeypatch):
    """`--mix-pool-run A,B`: A's first teams, then B's (and a bc directory's one entry), each named by its place."""
    from pathlib import Path

    from overcooked.layouts import get_layout
    from training.algorithms.best_response import BestResponseConfig, make_partners, outside_the_paper
    from training.algorithms.mappo import PRESETS
    from training.algorithms.mappo import train as train_mappo

    runs = []
    for seed in (0, 1):
        run = tmp_path / f"pool{seed}"
        train_mappo(dataclasses.replace(PRESETS["smoke"][1], run_dir=str(run), teams=2, total_env_steps=400,
                                        seed=seed, layout="forced_coordination", hidden=64))  # as the bc model
        runs.append(run)
    bc = Path(__file__).parents[2] / "agents" / "zoo" / "forced_coordination" / "bc"
    config = BestResponseConfig(pool_run=str(runs[0]), method="mep", pool_teams=2, mix_pool_teams=2,
                                mix_pool_run=",".join(str(r) for r in [*runs, bc]), mix_pool_share=0.5)
    partners = make_partners(config, get_layout("forced_coordination"), torch.Generator().manual_seed(0))
    assert isinstance(partners, MixedPool)
    assert partners.pool.entries == ["run0/team0:final", "run0/team1:final", "run1/team0:final", "run1/team1:final",
                                     "run2/bc#0"]
    first = torch.load(runs[1] / "checkpoint.pt", weights_only=False)["actors"]
    joined = partners.pool.actors.member(2 * 2 + 1)  # run1's team 0, seat 1
    assert torch.equal(joined["weight_0"], StackedMLP.from_state_dict(first).member(1)["weight_0"])
    monkeypatch.setenv("IBTS_RUNS_DIR", str(tmp_path))
    assert outside_the_paper({"mix_pool_run": f"{runs[0]},{runs[1]}", "mix_pool_share": 0.5}) == [
        "50% of its slots with the teams of `pool0`, `pool1`"]
    small = tmp_path / "small"
    train_mappo(dataclasses.replace(PRESETS["smoke"][1], run_dir=str(small), teams=2, total_env_steps=400,
                                    layout="forced_coordination", hidden=16))
    with pytest.raises(ValueError, match="networks differ in shape and cannot play as one pool"):
        make_partners(dataclasses.replace(config, mix_pool_run=f"{runs[0]},{small}"),
                      get_layout("forced_coordination"), torch.Generator())
