import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from agents.match import play_game
from agents.specs import AgentSpecError, load_agent
from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from training.algorithms.best_response import BestResponseConfig, load_pool, train
from training.algorithms.export import UNSTUCK_NOTE, ExportConfig, export, run_actors
from training.algorithms.mappo import PRESETS
from training.algorithms.mappo import train as train_mappo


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


def test_an_unstuck_export_plays_and_says_so(sp_run, tmp_path):
    """`--unstuck` (the study's zoo): meta.json turns the rule on, the card lists it, the loader plays by it."""
    out = export(ExportConfig(run=str(sp_run), out=str(tmp_path / "zoo" / "sp"), episodes=1, unstuck=True))
    meta = json.loads((out / "meta.json").read_text())
    assert meta["unstuck"] is True and meta["outside_the_paper"] == [UNSTUCK_NOTE]
    assert f"Outside the paper: {UNSTUCK_NOTE}" in (out / "README.md").read_text()
    assert load_agent(str(out)).unstuck
    plain = export(ExportConfig(run=str(sp_run), out=str(tmp_path / "zoo" / "sp-plain"), episodes=1))
    assert not load_agent(str(plain)).unstuck and "unstuck" not in json.loads((plain / "meta.json").read_text())


def test_a_per_seat_export_plays_each_seat_s_own_best_response(sp_run, tmp_path):
    """`--seat-run` per seat: seat s acts with run s's learner (one run trained at seat 0 only), the card and
    meta.json name each run's recipe, and wrong inputs are refused before anything is written."""
    def best_response(name: str, **flags) -> Path:
        config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=1,
                                    rollout_steps=50, total_env_steps=150, hidden=16, minibatch=50, epochs=1,
                                    run_dir=str(tmp_path / name), progress=False, **flags)
        return train(config)[0]

    runs = [best_response("seat0", seat=0, seed=1), best_response("any", seed=2, warmup_env_steps=150)]
    out = export(ExportConfig(seat_run=[str(r) for r in runs], out=str(tmp_path / "zoo" / "mep"), method="mep",
                              episodes=1))
    meta = json.loads((out / "meta.json").read_text())
    assert meta["actors"] == ["seat0", "seat1"] and [s["seed"] for s in meta["seats"]] == [1, 2]
    assert meta["env_steps"] == sum(s["env_steps"] for s in meta["seats"])
    assert meta["outside_the_paper"] == ["one best response per seat, each with its own recipe",
                                         "seat 1: its first 150 env-steps with uniformly random partners"]
    card = (out / "README.md").read_text()
    assert "Seat 0: Made by `training.algorithms.best_response --method mep`" in card
    assert "actor trained at seat 0" in card and "Seat 1: Made by" in card
    saved = load_file(str(out / "actor.safetensors"))
    for seat, run in enumerate(runs):  # seat s holds run s's learner, weight for weight
        learner = run_actors(run, 0, 2)["any"]
        assert all(torch.equal(saved[f"seat{seat}.{name}"], tensor) for name, tensor in learner.items())
    with pytest.raises(ValueError, match="either --run or one --seat-run"):
        export(ExportConfig(out=str(tmp_path / "x")))
    with pytest.raises(ValueError, match="2 seats, but 1 --seat-run"):
        export(ExportConfig(seat_run=[str(runs[0])], out=str(tmp_path / "x")))
    with pytest.raises(ValueError, match="best response's run"):
        export(ExportConfig(seat_run=[str(runs[0]), str(sp_run)], out=str(tmp_path / "x")))
    assert not (tmp_path / "x").exists()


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

    from training.algorithms import rollout

    seen = []

    def marked(rewards, seat):
        seen.append(seat.copy())
        return np.full(rewards.sparse.shape[0], 7.0, dtype=np.float32)

    monkeypatch.setattr(rollout, "learner_reward", marked)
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

    def record(self, scores, played=None) -> None:
        self.recorded.append(scores)

    def state_dict(self):
        return {"draws": self.draws}

    def load_state_dict(self, state) -> None:
        self.draws = state["draws"]


def test_random_warmup_plays_random_partners_until_an_episode_starts_after_the_warmup():
    from training.algorithms.partners import RandomWarmup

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
    from training.algorithms.partners import PoolPartners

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


class _Seats:
    """A stand-in pool for the scripted wrapper: every partner plays STAY (4), learner seats drawn per episode."""

    def __init__(self, slots: int, games_per_slot: int, n_agents: int, generator) -> None:
        self.slots, self.entries = slots, [f"e{k}" for k in range(slots)]
        self.games, self.n_agents, self.generator = slots * games_per_slot, n_agents, generator
        self.recorded, self.observed = [], 0
        self.draw()

    def draw(self) -> None:
        self.seat = torch.randint(0, self.n_agents, (self.games,), generator=self.generator)

    def act(self, obs, generator):
        return torch.full((self.games, self.n_agents), 4)

    def observe(self, joint, state) -> None:
        self.observed += 1

    def record(self, scores, played=None) -> None:
        self.recorded.append(played.copy())

    def state_dict(self):
        return {"seat": self.seat}

    def load_state_dict(self, state) -> None:
        self.seat = state["seat"]


class _Replay:
    """An agent that plays the actions a learner took, step by step."""

    def __init__(self, actions: list[int]) -> None:
        self.actions = actions

    def reset(self, *, layout, seat, n_agents, seed, rules) -> None:
        pass

    def act(self, history) -> int:
        return self.actions[len(history.actions)]


@pytest.mark.parametrize("spec", ["greedy", "persona:neurotic"])
def test_scripted_slots_play_what_the_agents_choose_in_agents_match(spec):
    """The wrapper's scripted seats act as `play_games` would: same agents, seeds, rules and learner actions."""
    from agents.match import play_games
    from overcooked.env import VectorEnv
    from training.algorithms.partners import ScriptedPartners

    layout, rules = LAYOUTS["forced_coordination_3"], RulesConfig(horizon=40)
    generator = torch.Generator().manual_seed(3)
    inner = _Seats(slots=2, games_per_slot=2, n_agents=3, generator=generator)
    partners = ScriptedPartners(inner, spec, 0.5, layout=layout, rules=rules, games_per_slot=2, generator=generator)
    env = VectorEnv(layout, 4, rules=rules, encoding="none")
    joints = []
    for _ in range(rules.horizon):
        joint = partners.act(None, generator)
        joint[torch.arange(4), partners.seat] = torch.randint(0, 6, (4,), generator=generator)  # the learner's
        env.step(joint.numpy())
        partners.observe(joint, env.state)
        joints.append(joint.clone())
    played = torch.stack(joints)  # (T, B, A)
    assert partners.scripted.sum() == 1 and len(partners.games) == 2 and inner.observed == rules.horizon
    lineups = []
    for g in partners.games:
        learner = int(partners.seat[g])
        lineups.append([_Replay(played[:, g, learner].tolist()) if s == learner else load_agent(spec)
                        for s in range(3)])
    results = play_games(layout, lineups, rules=rules, seeds=partners.seeds.tolist())
    for g, result in zip(partners.games, results, strict=True):
        assert result.history.actions == played[:, g].tolist()
    assert len(set(played[:, partners.games].flatten().tolist())) > 2  # the agents did more than stand still
    others = [g for g in range(4) if g not in partners.games]
    for g in others:  # the inner partners' slot is untouched
        seats = [s for s in range(3) if s != int(partners.seat[g])]
        assert (played[:, g, seats] == 4).all()


def test_scripted_mix_draws_its_number_of_slots_uniformly_and_keeps_them_from_the_inner_returns():
    import numpy as np

    from training.algorithms.partners import ScriptedPartners

    layout, generator = LAYOUTS["cramped_room"], torch.Generator().manual_seed(0)
    inner = _Seats(slots=9, games_per_slot=1, n_agents=2, generator=generator)
    partners = ScriptedPartners(inner, "greedy", 0.5, layout=layout, rules=RulesConfig(), games_per_slot=1,
                                generator=generator)
    assert partners.count == 5 and partners.entries == [f"e{k}" for k in range(9)] + ["scripted:greedy"]
    chosen = torch.zeros(9)
    for _ in range(180):
        partners.draw()
        assert int(partners.scripted.sum()) == 5 and len(partners.seated) == 5  # one partner seat per game
        chosen += partners.scripted
        partners.record(np.arange(9.0))
        assert (inner.recorded[-1] == ~partners.scripted.numpy()).all()  # the inner entries rank their own games
    assert chosen.min() > 70 and chosen.max() < 130  # each slot about 180 * 5 / 9 = 100 times
    assert partners.seen and 0 < partners.returns < 8
    for mix, count in ((0.01, 1), (1.0, 9)):
        assert ScriptedPartners(inner, "greedy", mix, layout=layout, rules=RulesConfig(), games_per_slot=1,
                                generator=generator).count == count
    twin = ScriptedPartners(_Seats(9, 1, 2, torch.Generator().manual_seed(1)), "greedy", 0.5, layout=layout,
                            rules=RulesConfig(), games_per_slot=1, generator=torch.Generator().manual_seed(1))
    again = ScriptedPartners(_Seats(9, 1, 2, torch.Generator().manual_seed(1)), "greedy", 0.5, layout=layout,
                             rules=RulesConfig(), games_per_slot=1, generator=torch.Generator().manual_seed(1))
    assert twin.scripted.tolist() == again.scripted.tolist() and twin.seeds.tolist() == again.seeds.tolist()


@pytest.mark.parametrize(("flags", "message"), [
    ({"scripted_partners": "greedy"}, "--scripted-partners 'greedy' needs --scripted-mix"),
    ({"scripted_mix": 0.5}, "--scripted-mix 0.5 needs --scripted-partners"),
    ({"scripted_partners": "greedy", "scripted_mix": 1.5}, r"--scripted-mix 1.5: must be in \[0, 1\]"),
    ({"scripted_partners": "greedy", "scripted_mix": -0.1}, r"--scripted-mix -0.1: must be in \[0, 1\]"),
    ({"scripted_partners": "nonsense", "scripted_mix": 0.5}, "--scripted-partners: unknown agent spec 'nonsense'"),
    ({"random_starts": 1.5}, r"--random-starts 1.5: a probability, in \(0, 1\]"),
    ({"random_starts": 0.3, "scripted_partners": "greedy", "scripted_mix": 0.5},
     "--random-starts 0.3 with --scripted-partners"),
    ({"counter_shuffle": 1.5}, r"--counter-shuffle 1.5: a probability a step, in \(0, 1\]"),
])
def test_bad_scripted_and_random_start_flags_are_refused(sp_run, tmp_path, flags, message):
    config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                rollout_steps=50, total_env_steps=300, hidden=16, run_dir=str(tmp_path / "bad"),
                                progress=False, **flags)
    with pytest.raises(ValueError, match=message):
        train(config)
    assert not (tmp_path / "bad").exists()


def test_scripted_best_response_trains_resumes_and_composes_with_the_warmup(sp_run, tmp_path, monkeypatch):
    from agents.scripted import GreedyAgent
    from training.algorithms.best_response import make_partners
    from training.algorithms.partners import RandomWarmup, ScriptedPartners

    calls = []
    real_act = GreedyAgent.act
    monkeypatch.setattr(GreedyAgent, "act", lambda self, history: calls.append(1) or real_act(self, history))
    config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                rollout_steps=50, total_env_steps=600, hidden=16, minibatch=100, epochs=1,
                                run_dir=str(tmp_path / "br"), progress=False, checkpoint_every=1, prioritized=True,
                                scripted_partners="greedy", scripted_mix=0.5)
    run, _, metrics = train(config)
    assert len(metrics) == 2 and len(calls) == 2 * 2 * 100  # 2 of 3 slots, 2 games each, 1 partner seat, 100 steps
    info = json.loads((run / "config.json").read_text())
    assert info["pool_entries"] == ["team0:final", "team1:final", "team2:final", "scripted:greedy"]
    assert info["config"]["scripted_partners"] == "greedy" and info["config"]["scripted_mix"] == 0.5
    saved = torch.load(run / "checkpoint.pt", weights_only=False)["partners"]
    assert set(saved) == {"inner", "scripted", "scripted_seeds", "scripted_return", "scripted_seen"}
    assert set(saved["inner"]) == {"entry", "seat", "returns", "seen"} and int(saved["scripted"].sum()) == 2
    calls.clear()
    _, _, rows = train(dataclasses.replace(config, total_env_steps=1200))  # continues from the checkpoint
    assert [int(r["update"]) for r in rows] == [3, 4] and len(calls) == 400

    warm = make_partners(dataclasses.replace(config, warmup_env_steps=100), LAYOUTS["cramped_room"],
                         torch.Generator().manual_seed(0))
    assert isinstance(warm, RandomWarmup) and isinstance(warm.inner, ScriptedPartners)  # warm-up outside
    calls.clear()
    warm.act(None, torch.Generator())
    assert not calls  # warming: random partners in every slot


def test_distillation_rolls_teachers_out_with_the_method_s_own_partners(monkeypatch):
    from training.algorithms import distill

    seen = []

    class Stop(Exception):
        pass

    def capture(config, layout, generator):
        seen.append(config)
        raise Stop

    teacher = BestResponseConfig(pool_run="pool", predictor="predictor", seat=0, warmup_env_steps=10,
                                 scripted_partners="greedy", scripted_mix=0.5, partner_noise=0.3)
    monkeypatch.setattr(distill, "load_teacher", lambda run: (teacher, None, {"layout": "cramped_room"}))
    monkeypatch.setattr(distill, "make_partners", capture)
    with pytest.raises(Stop):
        distill.demonstrations([Path("teacher")], episodes=1, seed=0)
    (own,) = seen
    assert (own.scripted_partners, own.scripted_mix, own.warmup_env_steps, own.partner_noise) == ("", 0.0, 0, 0.0)
    assert dataclasses.replace(own, scripted_partners="greedy", scripted_mix=0.5, warmup_env_steps=10,
                               partner_noise=0.3) == teacher
    seen.clear()
    copies = dataclasses.replace(teacher, self_play_share=0.25)
    monkeypatch.setattr(distill, "load_teacher", lambda run: (copies, None, {"layout": "cramped_room"}))
    with pytest.raises(Stop):
        distill.demonstrations([Path("teacher")], episodes=1, seed=0, training_partners=True)
    (met,) = seen  # the partners it trained with after its warm-up, less its own copies (there is no learner)
    assert dataclasses.replace(met, warmup_env_steps=10, self_play_share=0.25) == copies


def test_random_starts_train_from_drawn_states_resume_the_draws_and_say_so(sp_run, tmp_path, monkeypatch):
    from overcooked.state import RandomStarts
    from training.algorithms.best_response import outside_the_paper

    drawn = []
    real_call = RandomStarts.__call__
    monkeypatch.setattr(RandomStarts, "__call__", lambda self, n: drawn.append(real_call(self, n)) or drawn[-1])
    config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                rollout_steps=50, total_env_steps=600, hidden=16, minibatch=100, epochs=1,
                                run_dir=str(tmp_path / "br"), progress=False, checkpoint_every=1, random_starts=0.5)
    run, _, metrics = train(config)
    assert len(metrics) == 2 and len(drawn) == 1  # 100 steps a game: one episode, one draw
    assert (drawn[0].held != 0).any() or (drawn[0].pot_onions != 0).any()
    saved = torch.load(run / "checkpoint.pt", weights_only=False)["starts"]
    info = json.loads((run / "config.json").read_text())["config"]
    assert info["random_starts"] == 0.5
    assert outside_the_paper(info) == ["episodes start with items placed at random (probability 0.5)"]

    expected = RandomStarts(LAYOUTS["cramped_room"], 0.5, cook_time=RulesConfig().cook_time, seed=0)
    expected.load_state_dict(saved)
    drawn.clear()
    _, _, rows = train(dataclasses.replace(config, total_env_steps=1200))  # resumes, and its episodes start anew
    assert [int(r["update"]) for r in rows] == [3, 4]
    resumed = drawn[-1]  # drawn at construction from the seed, then again from the restored generator
    np.testing.assert_array_equal(resumed.held, expected(resumed.batch_size).held)


def test_counter_shuffle_moves_items_in_training_resumes_its_draws_and_says_so(sp_run, tmp_path, monkeypatch):
    from overcooked.state import CounterShuffle
    from training.algorithms.best_response import outside_the_paper

    moves = []
    real_call = CounterShuffle.__call__

    def watch(self, state):
        after = real_call(self, state)
        moves.append(int((after.counter != state.counter).any(axis=1).sum()))
        return after

    monkeypatch.setattr(CounterShuffle, "__call__", watch)
    config = BestResponseConfig(threads=1, pool_run=str(sp_run), method="mep", pool_teams=3, games_per_slot=2,
                                rollout_steps=50, total_env_steps=600, hidden=16, minibatch=100, epochs=1,
                                run_dir=str(tmp_path / "br"), progress=False, checkpoint_every=1, counter_shuffle=0.5)
    run, _, metrics = train(config)
    assert len(metrics) == 2 and len(moves) == 100  # one call a step
    info = json.loads((run / "config.json").read_text())["config"]
    assert outside_the_paper(info) == ["items on hand-off counters moved to another free one (probability 0.5 a step)"]
    saved = torch.load(run / "checkpoint.pt", weights_only=False)["shuffle"]
    resumed = {}
    real_load = CounterShuffle.load_state_dict
    monkeypatch.setattr(CounterShuffle, "load_state_dict",
                        lambda self, payload: resumed.update(payload) or real_load(self, payload))
    _, _, rows = train(dataclasses.replace(config, total_env_steps=1200))  # resumes with the saved generator
    assert [int(r["update"]) for r in rows] == [3, 4] and resumed["rng"] == saved["rng"]
