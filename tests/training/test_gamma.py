import dataclasses
import json

import numpy as np
import pytest
import torch

from agents.match import play_game
from agents.networks import StackedMLP
from agents.specs import load_agent
from overcooked.enums import Action
from overcooked.layouts import LAYOUTS, get_layout
from overcooked.observe import vector_size
from training.algorithms.best_response import BestResponseConfig, train
from training.algorithms.export import ExportConfig, export
from training.algorithms.gamma import (
    ChunkEncoder,
    GammaConfig,
    VaeShape,
    decode_logits,
    evaluate_vae,
    fit,
    kl_weight,
    load_decoder,
    main,
    make_chunks,
    make_decoder,
    pool_trajectories,
    split_episodes,
)
from training.algorithms.partners import GammaPartners, Pool

LAYOUT = "cramped_room"
FAVOURITES = (Action.NORTH, Action.INTERACT)
"""Team k of the scripted pool plays FAVOURITES[k] at 90% and anything else uniformly."""


def scripted_pool(n_agents: int) -> StackedMLP:
    """Two teams with clearly different habits: a 1-layer "MLP" whose output is a fixed bias."""
    size = vector_size(get_layout(LAYOUT))
    actors = StackedMLP(2 * n_agents, [size, 6])
    with torch.no_grad():
        actors.weights[0].zero_()
        actors.biases[0].zero_()
        for team, favourite in enumerate(FAVOURITES):
            actors.biases[0][team * n_agents : (team + 1) * n_agents, 0, favourite] = np.log(0.9 / 0.1 * 5)
    return actors


@pytest.fixture(scope="module")
def pool_run(tmp_path_factory):
    """A fake MEP pool run (config.json + checkpoint.pt) holding the scripted teams."""
    run = tmp_path_factory.mktemp("pool") / "mep_pool"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"config": {"layout": LAYOUT, "teams": 2}}))
    torch.save({"actors": scripted_pool(2).state_dict()}, run / "checkpoint.pt")
    return run


SMOKE = dict(episodes=4, chunk=20, z_dim=4, hidden=32, epochs=12, anneal_epochs=6, batch=32, heldout=0.25, lr=3e-3)


@pytest.fixture(scope="module")
def vae_dir(pool_run, tmp_path_factory):
    out = tmp_path_factory.mktemp("vae") / "vae"
    assert main(GammaConfig(pool_run=str(pool_run), out=str(out), **SMOKE)) == 0
    return out


def test_kl_weight_anneals_linearly_then_holds():
    config = GammaConfig(pool_run="-", kl_start=0.01, kl_end=1.0, anneal_epochs=10)
    assert kl_weight(0, config) == pytest.approx(0.01)
    assert kl_weight(5, config) == pytest.approx(0.505)
    assert kl_weight(10, config) == pytest.approx(1.0)
    assert kl_weight(50, config) == pytest.approx(1.0)
    assert kl_weight(3, dataclasses.replace(config, anneal_epochs=0)) == 1.0


def test_chunks_keep_seats_apart_and_split_by_episode():
    actions = np.arange(2 * 3 * 2 * 40).reshape(2, 3, 2, 40)  # (K, E, A, T)
    obs = actions[..., None].astype(np.float32).repeat(5, -1)
    data = make_chunks(obs, actions, chunk=20)
    assert data.obs.shape == (2 * 3 * 2 * 2, 20, 5)
    np.testing.assert_array_equal(data.actions[0], np.arange(20))  # team 0, episode 0, seat 0, first half
    np.testing.assert_array_equal(data.actions[2], np.arange(40, 60))  # seat 1 of the same episode
    assert data.team.tolist() == [0] * 12 + [1] * 12
    train_index, held = split_episodes(data, heldout=0.34, seed=0)
    assert not set(data.episode[train_index]) & set(data.episode[held])
    assert set(data.team[held]) == {0, 1}
    with pytest.raises(ValueError, match="divide"):
        make_chunks(obs, actions, chunk=30)


def test_vae_fits_two_behaviour_sources_and_z_tells_them_apart(pool_run):
    layout = get_layout(LAYOUT)
    obs, actions, _ = pool_trajectories(scripted_pool(2), layout, teams=2, episodes=4, seed=0)
    assert obs.shape == (2, 4, 2, 400, vector_size(layout)) and actions.shape == (2, 4, 2, 400)
    assert (actions[0] == FAVOURITES[0]).mean() > 0.85 and (actions[1] == FAVOURITES[1]).mean() > 0.85
    data = make_chunks(obs, actions, chunk=20)
    shape = VaeShape(layout=LAYOUT, n_agents=2, obs_size=vector_size(layout), z_dim=4, hidden=32)
    config = GammaConfig(pool_run=str(pool_run), **SMOKE)
    encoder, decoder, report = fit(data, shape, config)
    # A decoder that must fit both habits at once can reach 0.45 accuracy at most; with z it reaches ~0.9.
    assert report["heldout"]["accuracy"] > 0.8
    assert report["heldout"]["logp"] > report["untrained_heldout"]["logp"] + 0.5
    assert report["heldout"]["kl"] <= config.max_kl
    assert report["heldout_team_accuracy"] > 0.95
    _, held = split_episodes(data, config.heldout, config.seed)
    with torch.no_grad():
        mean, _ = encoder(torch.from_numpy(data.obs[held]), torch.from_numpy(data.actions[held]))
    team = data.team[held]
    centroids = torch.stack([mean[team == k].mean(0) for k in (0, 1)])
    nearest = torch.cdist(mean, centroids).argmin(-1).numpy()
    assert (nearest == team).mean() > 0.95


def test_vae_directory_is_written_and_checked(vae_dir, tmp_path):
    meta = json.loads((vae_dir / "vae.json").read_text())
    assert meta["layout"] == LAYOUT and meta["shape"]["z_dim"] == 4
    assert {"logp", "accuracy", "kl", "prior_logp"} <= set(meta["report"]["heldout"])
    decoder, _ = load_decoder(vae_dir, get_layout(LAYOUT))
    assert decoder.sizes[0] == vector_size(get_layout(LAYOUT)) + 4
    with pytest.raises(ValueError, match="VAE trained for 'cramped_room'"):
        load_decoder(vae_dir, get_layout("forced_coordination"))
    with pytest.raises(FileNotFoundError, match="no vae.json"):
        load_decoder(tmp_path / "nothing", get_layout(LAYOUT))


@pytest.mark.parametrize("n_agents", [2, 3])
def test_partners_draw_a_z_per_game_and_seat_every_episode(n_agents):
    shape = VaeShape(layout="x", n_agents=n_agents, obs_size=7, z_dim=4, hidden=8)
    generator = torch.Generator().manual_seed(0)
    partners = GammaPartners(make_decoder(shape), 4, slots=3, games_per_slot=2, n_agents=n_agents, seat=-1,
                             generator=generator)
    assert partners.z.shape == (6, n_agents, 4) and partners.seat.shape == (6,)
    assert partners.entry.tolist() == [-1, -1, -1]
    flat = partners.z.reshape(-1, 4)
    assert torch.cdist(flat, flat).add(torch.eye(len(flat))).min() > 0  # every game and seat its own z
    before = partners.z.clone()
    actions = partners.act(torch.randn(6, n_agents, 7), generator)
    assert actions.shape == (6, n_agents) and actions.dtype == torch.long
    assert torch.equal(partners.z, before)  # held within the episode
    partners.draw()
    assert not torch.isclose(partners.z, before).any()
    partners.record(np.arange(6.0))
    assert partners.seen.tolist() == [1.0] and partners.returns[0] == pytest.approx(2.5)
    state = {k: (v.clone() if isinstance(v, torch.Tensor) else v.copy()) for k, v in partners.state_dict().items()}
    partners.draw()
    partners.load_state_dict(state)
    assert torch.equal(partners.z, state["z"])


def test_partners_mix_in_pool_teams():
    generator = torch.Generator().manual_seed(1)
    shape = VaeShape(layout="x", n_agents=2, obs_size=vector_size(get_layout(LAYOUT)), z_dim=4, hidden=8)
    pool = scripted_pool(2)
    partners = GammaPartners(make_decoder(shape), 4, slots=40, games_per_slot=3, n_agents=2, seat=0,
                             generator=generator, pool=Pool(pool, ["team0:final", "team1:final"]),
                             pool_mix=0.5)
    assert partners.entries == ["gamma:z~N(0,I)", "team0:final", "team1:final"]
    assert 5 < int((partners.entry >= 0).sum()) < 35 and set(partners.entry.tolist()) == {-1, 0, 1}
    obs = torch.zeros(120, 2, shape.obs_size)
    actions = torch.stack([partners.act(obs, generator) for _ in range(20)]).reshape(20, 40, 3, 2)
    for slot, entry in enumerate(partners.entry.tolist()):
        if entry >= 0:  # the scripted team's habit, at every seat of the slot's games
            assert (actions[:, slot] == FAVOURITES[entry]).float().mean() > 0.7
    assert (partners.seat == 0).all()
    with pytest.raises(ValueError, match="pool's actors"):
        GammaPartners(make_decoder(shape), 4, slots=2, games_per_slot=1, n_agents=2, seat=0, generator=generator,
                      pool_mix=0.5)


@pytest.mark.parametrize("mix", [0.0, 0.5])
def test_gamma_best_response_trains_resumes_exports_and_plays(pool_run, vae_dir, tmp_path, mix):
    config = BestResponseConfig(threads=1, pool_run=str(pool_run), method="gamma", gamma_vae=str(vae_dir),
                                gamma_pool_mix=mix, pool_teams=2, games_per_slot=2, rollout_steps=50,
                                total_env_steps=400, hidden=16, minibatch=100, epochs=2,
                                run_dir=str(tmp_path / "br"), progress=False, checkpoint_every=1)
    run, _, metrics = train(config)
    assert len(metrics) == 400 // (2 * 2 * 50)
    saved = torch.load(run / "checkpoint.pt", weights_only=False)["partners"]
    assert saved["z"].shape == (4, 2, 4)
    _, _, rows = train(dataclasses.replace(config, total_env_steps=800))  # continues from the checkpoint
    assert [int(r["update"]) for r in rows] == [3, 4]
    entries = json.loads((run / "config.json").read_text())["pool_entries"]
    assert entries == (["gamma:z~N(0,I)"] + (["team0:final", "team1:final"] if mix else []))
    out = export(ExportConfig(run=str(run), out=str(tmp_path / "zoo" / "gamma"), method="gamma", episodes=1))
    meta = json.loads((out / "meta.json").read_text())
    assert meta["method"] == "gamma" and meta["actors"] == ["any"]
    assert meta["vae"]["report"]["heldout"]["accuracy"] > 0
    assert "VAE" in (out / "README.md").read_text()
    result = play_game(LAYOUTS[LAYOUT], [load_agent(str(out)), load_agent("greedy")], seed=3)
    assert len(result.history.actions) == 400


def test_gamma_best_response_refuses_a_missing_or_mismatched_vae(pool_run, vae_dir, tmp_path):
    config = BestResponseConfig(threads=1, pool_run=str(pool_run), method="gamma", pool_teams=2, games_per_slot=1,
                                rollout_steps=50, total_env_steps=100, hidden=16, run_dir=str(tmp_path / "br"),
                                progress=False)
    with pytest.raises(ValueError, match="needs --gamma-vae"):
        train(config)
    with pytest.raises(FileNotFoundError, match="no vae.json"):
        train(dataclasses.replace(config, gamma_vae=str(tmp_path / "missing")))
    other = tmp_path / "other_pool"
    other.mkdir()
    (other / "config.json").write_text(json.dumps({"config": {"layout": "forced_coordination"}}))
    with pytest.raises(ValueError, match="asked to play 'forced_coordination'"):
        train(dataclasses.replace(config, pool_run=str(other), gamma_vae=str(vae_dir)))


def test_encoder_reads_the_last_step_of_a_chunk():
    torch.manual_seed(0)
    encoder = ChunkEncoder(obs_size=3, z_dim=2, hidden=8)
    obs, actions = torch.randn(4, 5, 3), torch.randint(0, 6, (4, 5))
    mean, log_var = encoder(obs, actions)
    assert mean.shape == log_var.shape == (4, 2)
    changed = actions.clone()
    changed[:, -1] = (changed[:, -1] + 1) % 6
    assert not torch.allclose(encoder(obs, changed)[0], mean)
    shape = VaeShape(layout="x", n_agents=2, obs_size=3, z_dim=2, hidden=8)
    data = make_chunks(obs.numpy().reshape(1, 1, 1, 20, 3), actions.numpy().reshape(1, 1, 1, 20), chunk=5)
    np.testing.assert_array_equal(data.actions, actions.numpy())
    decoder = make_decoder(shape)
    figures = evaluate_vae(encoder, decoder, data, np.arange(4))
    with torch.no_grad():  # the per-step figures by hand: z = the posterior mean of each chunk
        chunks = torch.from_numpy(data.obs)
        z = encoder(chunks, actions)[0]
        logits = decode_logits(decoder, chunks, z[:, None].expand(-1, 5, -1))
    assert figures["accuracy"] == pytest.approx(float((logits.argmax(-1) == actions).float().mean()))
    logp = torch.log_softmax(logits, -1).gather(-1, actions[..., None])
    assert figures["logp"] == pytest.approx(float(logp.mean())) and figures["logp"] < 0
