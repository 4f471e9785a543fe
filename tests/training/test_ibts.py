"""IBTS stage 3: steering reward, teachers, distillation and the deployable bundle, end to end on smoke runs."""

import dataclasses
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
import tyro

from agents.ibts import IBTSAgent
from agents.match import play_game
from agents.predictor import windows
from agents.specs import AgentSpecError, load_agent
from overcooked.features import predictor_features
from overcooked.layouts import LAYOUTS
from overcooked.observe import vector_size
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot
from training.algorithms.best_response import BestResponseConfig, outside_the_paper, train
from training.algorithms.distill import TRAINING_SHUFFLE_NOTE, DistillConfig, distill
from training.algorithms.export import UNSTUCK_NOTE
from training.algorithms.mappo import PRESETS, MappoConfig
from training.algorithms.mappo import train as train_mappo
from training.algorithms.predictor import PredictorConfig
from training.algorithms.predictor import main as train_predictor
from training.algorithms.steering import steering_rewards
from training.experiments.experiment import parse

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "experiments" / "smoke.toml"


def test_steering_reward_on_a_hand_made_quality_sequence():
    # Two games; Q(h_{t+1}) after each of 6 steps; delta 2; the episode's steps are 0..5 (horizon 6).
    q_after = torch.tensor([[0.1, 0.9], [0.2, 0.8], [0.5, 0.7], [0.4, 0.6], [0.9, 0.5], [1.0, 0.4]])
    q0 = torch.tensor([0.0, 1.0])
    step = torch.arange(6)[:, None].expand(6, 2)
    r = steering_rewards(q_after, q0, step, delta=2, horizon=6)
    # t = 0, 1 have fewer than delta completed steps (invalid h_t); t = 5 looks past the episode end.
    # t = 2: Q(h_4) - Q(h_2) = q_after[3] - q_after[1]; t = 3: q_after[4] - q_after[2]; t = 4: q_after[5] - q_after[3]
    expected_game0 = [0, 0, 0.4 - 0.2, 0.9 - 0.5, 1.0 - 0.4, 0]
    assert r[:, 0].tolist() == pytest.approx(expected_game0)
    assert r[:, 1].tolist() == pytest.approx([0] * 6)  # quality only falls: no reward, never negative
    # The same rollout starting at step 6 of a 10-step episode: h_t is valid from the first step on (the
    # carried-over window q0 is Q(h_0)), and only steps 6..8 see t + delta within the episode.
    late = steering_rewards(q_after[:4], q0, step[:4] + 6, delta=2, horizon=10)
    assert late[:, 0].tolist() == pytest.approx([0.2 - 0.0, 0.5 - 0.1, 0.4 - 0.2, 0])


def test_the_unclamped_steering_reward_pays_a_swinging_belief_nothing():
    """--no-steer-clamp: the signed rise of Q, with the same valid windows; up-and-down sums to the net change."""
    swing = torch.tensor([0.0, 1.0] * 10)[:, None]  # Q jumps between a bad and a good team every step
    step = torch.arange(20)[:, None]
    clamped = steering_rewards(swing, torch.tensor([1.0]), step, delta=1, horizon=20)
    signed = steering_rewards(swing, torch.tensor([1.0]), step, delta=1, horizon=20, clamp=False)
    # valid steps t = 1..19 (t = 0 has an empty window): each earns Q(h_{t+1}) - Q(h_t) = q_after[t] - q_after[t-1]
    assert clamped[1:, 0].sum() == pytest.approx(10.0)  # the paper's reward pays every rise of the swing
    assert signed[1:, 0].tolist() == pytest.approx([(swing[t] - swing[t - 1]).item() for t in range(1, 20)])
    assert signed.sum() == pytest.approx((swing[19] - swing[0]).item())  # telescopes: the net change alone
    q_after = torch.tensor([[0.1, 0.9], [0.2, 0.8], [0.5, 0.7], [0.4, 0.6], [0.9, 0.5], [1.0, 0.4]])
    falls = steering_rewards(q_after, torch.tensor([0.0, 1.0]), torch.arange(6)[:, None].expand(6, 2), delta=2,
                             horizon=6, clamp=False)
    assert falls[:, 1].tolist() == pytest.approx([0, 0, 0.6 - 0.8, 0.5 - 0.7, 0.4 - 0.6, 0])  # negative now


@pytest.fixture(scope="module")
def ibts_runs(tmp_path_factory):
    """A smoke pool -> predictor -> two seat teachers on cramped_room."""
    root = tmp_path_factory.mktemp("ibts")
    pool = root / "pool"
    train_mappo(dataclasses.replace(PRESETS["smoke"][1], run_dir=str(pool), teams=3, total_env_steps=800,
                                    mep_lambda=0.01, influence_lambda=5.0))
    predictor = root / "predictor"
    train_predictor(PredictorConfig(pool_run=str(pool), out=str(predictor), episodes=3, max_epochs=2, threads=1))
    teachers = []
    for seat in (0, 1):
        config = BestResponseConfig(threads=1, pool_run=str(pool), method="mep", pool_teams=3, games_per_slot=2,
                                    rollout_steps=50, total_env_steps=600, hidden=16, minibatch=100, epochs=2,
                                    run_dir=str(root / f"seat{seat}"), progress=False, checkpoint_every=1,
                                    seat=seat, predictor=str(predictor))
        teachers.append((config, *train(config)))
    return root, pool, predictor, teachers


def test_teachers_train_on_their_seat_with_the_context_and_resume(ibts_runs):
    root, pool, predictor, teachers = ibts_runs
    config, run, actors, metrics = teachers[0]
    assert actors.sizes[0] == vector_size(LAYOUTS["cramped_room"]) + 64  # ego obs + c_t
    # r_steer is the positive part of Q(h_{t+delta}) - Q(h_t): zero only if the predictor's quality never rises
    assert len(metrics) == 2 and all(row["steer_reward"] > 0 for row in metrics), [r["steer_reward"] for r in metrics]
    _, _, rows = train(dataclasses.replace(config, total_env_steps=1200))  # continues from the checkpoint
    assert [int(r["update"]) for r in rows] == [3, 4]
    with pytest.raises(ValueError, match="needs a fixed --seat"):
        train(dataclasses.replace(config, seat=-1, run_dir=str(root / "bad")))
    with pytest.raises(ValueError, match="seats 0..1"):
        train(dataclasses.replace(config, seat=2, run_dir=str(root / "bad")))


def test_a_teacher_without_the_clamp_logs_the_signed_steering_reward(ibts_runs):
    """--no-steer-clamp reaches the reward: the same teacher's first update logs a smaller mean r_steer."""
    root, _, _, teachers = ibts_runs
    config, _, _, metrics = teachers[0]
    signed = dataclasses.replace(config, steer_clamp=False, total_env_steps=300, run_dir=str(root / "signed"))
    _, _, rows = train(signed)
    # the same seed, weights and first rollout: the clamped mean is the signed one plus the falls it drops
    assert rows[0]["steer_reward"] < metrics[0]["steer_reward"]
    assert json.loads((root / "signed" / "config.json").read_text())["config"]["steer_clamp"] is False


def test_no_steering_reward_while_the_warmups_random_partners_play_when_asked(ibts_runs):
    """--no-steer-in-warmup: r_steer is 0 in the warm-up's rollouts, then the paper's once the pool plays."""
    root, _, _, teachers = ibts_runs
    # 9 updates of 50 steps: the first 400-step episode is the warm-up's (it switches at the next episode)
    config = dataclasses.replace(teachers[0][0], total_env_steps=2700, warmup_env_steps=300)
    _, _, rows = train(dataclasses.replace(config, steer_in_warmup=False, run_dir=str(root / "quiet")))
    assert [r["steer_reward"] for r in rows[:8]] == [0.0] * 8 and rows[8]["steer_reward"] > 0
    _, _, kept = train(dataclasses.replace(config, run_dir=str(root / "steered")))
    assert all(r["steer_reward"] > 0 for r in kept[:8])  # the default: the warm-up's rollouts are steered too


def test_no_steering_reward_with_partners_from_outside_the_pool_when_asked(ibts_runs):
    """--no-steer-with-strangers: the slots a second pool plays earn no r_steer; the pool's own slots still do."""
    root, pool, _, teachers = ibts_runs
    mixed = dataclasses.replace(teachers[0][0], total_env_steps=600, mix_pool_run=str(pool), mix_pool_teams=3)
    _, _, every = train(dataclasses.replace(mixed, mix_pool_share=1.0, steer_with_strangers=False,
                                            run_dir=str(root / "strangers_only")))
    assert [r["steer_reward"] for r in every] == [0.0, 0.0]  # every slot is a stranger's
    _, _, kept = train(dataclasses.replace(mixed, mix_pool_share=1.0, run_dir=str(root / "strangers_steered")))
    assert all(r["steer_reward"] > 0 for r in kept)  # the default steers every slot
    _, _, half = train(dataclasses.replace(mixed, mix_pool_share=0.5, steer_with_strangers=False,
                                           run_dir=str(root / "half_strangers")))
    assert all(r["steer_reward"] > 0 for r in half)  # the pool's own slots still earn it
    record = json.loads((root / "half_strangers" / "config.json").read_text())["config"]
    assert "no steering reward in the slots of partners from outside the pool" in outside_the_paper(record)


@pytest.fixture(scope="module")
def bundle(ibts_runs):
    root, _, _, teachers = ibts_runs
    out = distill(DistillConfig(teacher=[str(t[1]) for t in teachers], out=str(root / "zoo" / "ibts"), episodes=1,
                                epochs=3, hidden=16, threads=1, eval_episodes=1, unstuck=True))
    return out


def test_distillation_writes_a_bundle_that_plays_any_seat(bundle):
    meta = json.loads((bundle / "meta.json").read_text())
    assert meta["method"] == "ibts" and meta["context_size"] == 64 and len(meta["predictor"]["quality"]) == 3
    d = meta["distillation"]
    assert d["samples"] == 2 * 3 * 2 * 400  # two teachers, 3 slots x 2 games, one horizon each
    # one held-out game (400 steps) per teacher: the overall accuracy is the mean of the two, well above chance (1/6)
    by_teacher = d["heldout_accuracy_by_teacher"]
    assert d["heldout_games"] == 2 and set(by_teacher) == {"0", "1"}
    assert d["heldout_accuracy"] == pytest.approx((by_teacher["0"] + by_teacher["1"]) / 2)
    assert d["heldout_accuracy"] > 1 / 6, d
    assert set(meta["evaluation"]["partners"]) == {"itself", "greedy", "random"}
    assert meta["unstuck"] and UNSTUCK_NOTE in meta["outside_the_paper"] and load_agent(str(bundle)).unstuck
    layout = LAYOUTS["cramped_room"]
    for seat in (0, 1):
        seats = [load_agent("greedy"), load_agent("greedy")]
        seats[seat] = load_agent(str(bundle))
        assert isinstance(seats[seat], IBTSAgent)
        result = play_game(layout, seats, rules=RulesConfig(horizon=60), seed=seat)
        assert len(result.history.actions) == 60


def test_a_student_can_learn_from_the_games_with_the_teacher_s_variant_partners(ibts_runs, monkeypatch):
    """`--training-partners`: the teacher's demonstrations are played with the partners it trained with."""
    from training.algorithms import distill as distill_module

    root, pool, predictor, teachers = ibts_runs
    config = dataclasses.replace(teachers[0][0], scripted_partners="random", scripted_mix=1.0,
                                 run_dir=str(root / "random_partners"))
    run = train(config)[0]
    partners = []
    make = distill_module.make_partners
    monkeypatch.setattr(distill_module, "make_partners", lambda *a, **k: partners.append(make(*a, **k)) or partners[-1])
    own, _ = distill_module.demonstrations([run], episodes=1, seed=0)
    met, _ = distill_module.demonstrations([run], episodes=1, seed=0, training_partners=True)
    assert [type(p).__name__ for p in partners] == ["PoolPartners", "ScriptedPartners"]
    assert own.inputs.shape == met.inputs.shape and not torch.equal(own.inputs, met.inputs)
    plain = teachers[0][1]  # a teacher with its pool alone: the same games either way, draw for draw
    same = [distill_module.demonstrations([plain], episodes=1, seed=0, training_partners=flag)[0]
            for flag in (False, True)]
    assert torch.equal(same[0].inputs, same[1].inputs) and torch.equal(same[0].probs, same[1].probs)
    out = distill(DistillConfig(teacher=[str(run)], out=str(root / "zoo" / "ibts_met"), episodes=1, epochs=1,
                                hidden=16, threads=1, eval_episodes=1, training_partners=True))
    meta = json.loads((out / "meta.json").read_text())
    assert "the student distilled from its teachers' games with the partners they trained with" in (
        meta["outside_the_paper"])
    assert meta["distillation"]["config"]["training_partners"]


def test_a_student_can_learn_from_the_teacher_s_shuffled_games(ibts_runs, monkeypatch):
    """`--training-shuffle`: the demonstrations are played under the teacher's counter shuffle; else as before."""
    from overcooked.state import CounterShuffle
    from training.algorithms import distill as distill_module

    root, pool, predictor, teachers = ibts_runs
    run = train(dataclasses.replace(teachers[0][0], counter_shuffle=1.0, run_dir=str(root / "shuffled")))[0]
    calls = []
    real_call = CounterShuffle.__call__
    monkeypatch.setattr(CounterShuffle, "__call__", lambda self, state: calls.append(1) or real_call(self, state))
    still, _ = distill_module.demonstrations([run], episodes=1, seed=0)
    assert not calls
    moved, _ = distill_module.demonstrations([run], episodes=1, seed=0, training_shuffle=True)
    assert len(calls) == 400  # one call a step of the one episode
    assert still.inputs.shape == moved.inputs.shape
    plain = teachers[0][1]  # a teacher that never shuffled: the same games either way
    same = [distill_module.demonstrations([plain], episodes=1, seed=0, training_shuffle=flag)[0]
            for flag in (False, True)]
    assert torch.equal(same[0].inputs, same[1].inputs)
    out = distill(DistillConfig(teacher=[str(run)], out=str(root / "zoo" / "ibts_shuffled"), episodes=1, epochs=1,
                                hidden=16, threads=1, eval_episodes=1, training_shuffle=True))
    meta = json.loads((out / "meta.json").read_text())
    assert TRAINING_SHUFFLE_NOTE in meta["outside_the_paper"]


def test_the_agent_sees_the_same_window_as_training(bundle):
    """The student's c_t, rebuilt incrementally from the history, equals the predictor on `windows`."""
    layout, rules = LAYOUTS["cramped_room"], RulesConfig(horizon=45)
    result = play_game(layout, [load_agent(str(bundle)), load_agent("random")], rules=rules, seed=3)
    history = result.history
    features = np.stack([predictor_features(layout, from_snapshot(layout, s, rules), np.array([a]))[0]
                         for s, a in zip(history.snapshots, history.actions, strict=False)])
    probe = load_agent(str(bundle))
    probe.reset(layout=layout, seat=0, n_agents=2, seed=0, rules=rules)
    # Step by step, then a jump (a server rebuilding mid-game hands over a long history at once).
    for steps in [*range(0, 12), 40, 44]:
        got, _ = probe.context(type(history)(history.snapshots[: steps + 1], history.actions[:steps]))
        f, valid = windows(features[: steps + 1])  # window `steps` holds steps steps-20 .. steps-1
        with torch.no_grad():
            expected, _ = probe.predictor(torch.from_numpy(f[steps : steps + 1]).long(),
                                          torch.from_numpy(valid[steps : steps + 1]))
        assert torch.allclose(got, expected, atol=1e-5), steps


def test_damaged_or_mismatched_bundles_fail_clearly(bundle, tmp_path):
    layout = LAYOUTS["forced_coordination"]
    agent = load_agent(str(bundle))
    with pytest.raises(ValueError, match="trained for 'cramped_room'"):
        agent.reset(layout=layout, seat=0, n_agents=2, seed=0, rules=RulesConfig())
    broken = tmp_path / "no_predictor"
    shutil.copytree(bundle, broken)
    (broken / "predictor.safetensors").unlink()
    with pytest.raises(AgentSpecError, match="missing weight file predictor.safetensors"):
        load_agent(str(broken))
    truncated = tmp_path / "truncated"
    shutil.copytree(bundle, truncated)
    data = (truncated / "predictor.safetensors").read_bytes()
    (truncated / "predictor.safetensors").write_bytes(data[: len(data) // 2])
    with pytest.raises(AgentSpecError, match="corrupt or truncated"):
        load_agent(str(truncated))
    unlisted = tmp_path / "unlisted"
    shutil.copytree(bundle, unlisted)
    meta = json.loads((unlisted / "meta.json").read_text())
    del meta["sha256"]["predictor.safetensors"]
    (unlisted / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(AgentSpecError, match="lacks its predictor"):
        load_agent(str(unlisted))


def test_the_sweep_builds_ibts_stage_by_stage_and_skips_what_finished(tmp_path):
    """experiments/smoke.toml's IBTS nodes, each run as the sweep's Ray task runs it (`run_node`), one at a time.

    `--only predictor/...` stops after the pool and the predictor; `--only export/.../ibts` then trains the
    teachers, distils the bundle and copies it into the zoo, and a rerun redoes nothing.
    """
    from training.experiments.experiment import load, select
    from training.experiments.sweep import finished, run_node, status

    experiment = load(SMOKE, runs=tmp_path)
    setting = "forced_coordination"

    def sweep(pattern: str) -> list[str]:
        """The unfinished nodes of `--only pattern`, run in the graph's order; returns their ids."""
        ran = []
        for node in select(experiment, [pattern]):
            if not finished(node):
                run_node(node, str(ROOT), False)
                ran.append(node.id)
        return ran

    nodes = experiment.nodes
    assert sweep(f"predictor/{setting}") == [f"ibts_pool/{setting}", f"predictor/{setting}"]
    assert (nodes[f"predictor/{setting}"].run_dir / "predictor.json").exists()
    assert not (experiment.runs / "teacher").exists()
    teachers = [f"teacher/{setting}/seat{seat}" for seat in (0, 1)]
    assert sweep(f"export/{setting}/ibts") == [*teachers, f"distill/{setting}", f"export/{setting}/ibts"]
    bundle = experiment.zoo / setting / "ibts"
    meta = json.loads((bundle / "meta.json").read_text())
    assert meta["method"] == "ibts" and meta["teachers"] == [str(nodes[t].run_dir) for t in teachers]
    assert meta["env_steps"] == 2 * 600  # two teachers, two updates of 3 slots x 2 games x 50 steps each
    assert meta["seeds"]["train"] == 201  # smoke.toml's teacher seed; seat 1 trains with 202
    assert json.loads((nodes[teachers[1]].run_dir / "config.json").read_text())["config"]["seed"] == 202
    assert isinstance(load_agent(str(bundle)), IBTSAgent)
    assert f"Reproduce: `python -m training.experiments.sweep experiments/smoke.toml --only export/{setting}/ibts`" in (
        bundle / "README.md").read_text()
    result = json.loads((nodes[f"distill/{setting}"].run_dir / "result.json").read_text())
    assert result["env_steps"] == meta["distillation"]["samples"] == 2 * 3 * 2 * 400  # its rollouts
    written = (bundle / "meta.json").stat().st_mtime_ns
    assert sweep(f"export/{setting}/ibts") == []  # all done: nothing is redone
    assert (bundle / "meta.json").stat().st_mtime_ns == written
    assert status(nodes[f"distill/{setting}"], set()) == "done"


def test_the_papers_late_diversity_start_is_a_flag_of_the_file(tmp_path):
    """The pool's diversity term starting after 5M env-steps per team (the paper's first round-robin cycle) is
    written in the experiments file, beside the paper preset, and reaches the pool's command; the study keeps 0."""
    text = """
name = "paper"
[stages.ibts_pool]
preset = "paper"
mep_start = 5_000_000
[settings.cramped_room]
env_steps = 30_000_000
methods = ["ibts"]
[settings.pipeline]
methods = ["ibts"]
[settings.pipeline.ibts_pool]
preset = "study"
mep_start = 0
"""
    nodes = parse(text, Path("paper.toml"), runs=tmp_path).nodes
    pools = {}
    for setting in ("cramped_room", "pipeline"):
        argv = nodes[f"ibts_pool/{setting}"].argv
        pools[setting] = tyro.cli(MappoConfig, default=PRESETS[argv[0]][1], args=list(argv[1:]))
    paper, study = pools["cramped_room"], pools["pipeline"]
    assert (paper.mep_start, paper.total_env_steps, paper.lr) == (5_000_000, 30_000_000, PRESETS["paper"][1].lr)
    assert (study.mep_start, study.lr) == (0, PRESETS["study"][1].lr)
