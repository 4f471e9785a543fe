"""The pieces every trainer shares: the rollout buffer, episode scores, the partners and the training loop."""

import csv
import json

import numpy as np
import pytest
import torch

from agents.networks import StackedMLP
from training.algorithms.gamma import VaeShape, make_decoder
from training.algorithms.loop import Iteration, LoopPlan, train_loop
from training.algorithms.partners import GammaPartners, Partners, Pool, PoolPartners
from training.algorithms.ppo import Population, PPOSettings, ValueNorm, entropy_coef
from training.algorithms.rollout import N_ACTIONS, EpisodeTracker, Rollout


def test_rollout_buffer_has_the_stated_shapes_and_keeps_each_step():
    rollout = Rollout.empty(steps=3, members=4, games=2, obs_size=5, critics=2, global_size=7)
    assert rollout.obs.shape == (3, 4, 2, 5) and rollout.global_obs.shape == (3, 2, 2, 7)
    assert rollout.actions.dtype == torch.int64 and rollout.rewards.dtype == torch.float32
    assert rollout.next_values.shape == (4, 2) and rollout.scores == [] and rollout.deliveries == []
    step = {"obs": torch.ones(4, 2, 5), "global_obs": torch.full((2, 2, 7), 2.0),
            "actions": torch.full((4, 2), 5), "logp": torch.full((4, 2), -1.0), "values": torch.full((4, 2), 3.0),
            "rewards": torch.full((4, 2), 4.0), "dones": torch.ones(4, 2)}
    rollout.store(1, **step)
    for name, value in step.items():
        stored = getattr(rollout, name)
        assert torch.equal(stored[1], value) and not stored[0].any() and not stored[2].any(), name


def test_episode_tracker_reports_finished_games_and_restarts_them():
    episodes = EpisodeTracker.zeros(3)
    no_end = np.zeros(3, dtype=bool)
    episodes.step(np.array([1.0, 2.0, 3.0]), np.array([0, 1, 0]), no_end)
    scores, deliveries = episodes.step(np.array([10.0, 0.0, 1.0]), np.array([1, 0, 0]), np.array([True, False, True]))
    assert scores.tolist() == [11.0, 4.0] and deliveries.tolist() == [1.0, 0.0]
    assert episodes.score.tolist() == [0.0, 2.0, 0.0] and episodes.deliveries.tolist() == [0.0, 1.0, 0.0]


def test_entropy_coefficient_falls_linearly_over_the_updates():
    settings = PPOSettings(entropy_start=0.3, entropy_end=0.1)
    assert [entropy_coef(settings, i, 5) for i in (0, 2, 4)] == pytest.approx([0.3, 0.2, 0.1])
    assert entropy_coef(settings, 0, 1) == 0.3  # a single update keeps the start value


def _partners(index: int, pool: Pool, decoder: StackedMLP) -> Partners:
    return [PoolPartners(pool, 2, games_per_slot=2, seat=-1, prioritized=True, priority_alpha=1.0,
                         generator=torch.Generator().manual_seed(0)),
            GammaPartners(decoder, 3, slots=3, games_per_slot=2, n_agents=2, seat=-1,
                          generator=torch.Generator().manual_seed(0))][index]


@pytest.mark.parametrize("index", [0, 1])
def test_partners_act_for_every_game_and_resume_their_episode(index):
    pool = Pool(StackedMLP(3 * 2, [4, N_ACTIONS]), ["a", "b", "c"])
    decoder = make_decoder(VaeShape(layout="x", n_agents=2, obs_size=4, z_dim=3, hidden=8))
    partners = _partners(index, pool, decoder)
    partners.record(np.arange(6, dtype=np.float64))
    partners.draw()
    saved = partners.state_dict()
    fresh = _partners(index, pool, decoder)
    fresh.load_state_dict(saved)
    assert torch.equal(fresh.seat, partners.seat) and fresh.seat.shape == (6,)
    assert {key: str(value) for key, value in fresh.state_dict().items()} == {
        key: str(value) for key, value in saved.items()}
    obs = torch.randn(6, 2, 4)
    actions = partners.act(obs, torch.Generator().manual_seed(1))
    assert actions.shape == (6, 2) and int(actions.max()) < N_ACTIONS
    assert torch.equal(fresh.act(obs, torch.Generator().manual_seed(1)), actions)
    assert partners.slots == 3 and len(partners.entries) >= 1


class CountingAlgorithm:
    """An algorithm whose update nudges one weight: enough to see what the loop writes and restores."""

    def __init__(self, pop: Population) -> None:
        self.pop, self.begun, self.seen, self.snapshots = pop, 0, 0.0, []

    def begin_run(self) -> None:
        self.begun += 1

    def iterate(self, env_steps: int, entropy: float) -> Iteration:
        with torch.no_grad():
            self.pop.actors.biases[0] += 1.0
        self.seen += 1
        return Iteration(scores=[float(env_steps)], deliveries=[], columns={"entropy_coef": entropy},
                         seconds={"env": 0.0}, late_columns={"late": self.seen}, counters={"seen": self.seen})

    def after_update(self, update_index: int, row: dict[str, float], is_last: bool) -> None:
        self.snapshots.append((update_index, is_last))

    def state_dict(self) -> dict:
        return {"extra": {"seen": self.seen}}

    def load_state_dict(self, payload: dict) -> None:
        self.seen = payload["extra"]["seen"]


def _population() -> Population:
    actors, critics = StackedMLP(1, [2, N_ACTIONS]), StackedMLP(1, [2, 1])
    optimizer = torch.optim.Adam([*actors.parameters(), *critics.parameters()])
    return Population(actors, critics, optimizer, ValueNorm(1))


def test_the_loop_logs_checkpoints_and_resumes_where_the_checkpoint_stands(tmp_path):
    settings = PPOSettings(entropy_start=0.2, entropy_end=0.0, checkpoint_every=2, progress=False)
    pop, generator = _population(), torch.Generator().manual_seed(0)
    algorithm = CountingAlgorithm(pop)
    rows = train_loop(settings, LoopPlan(tmp_path, updates=3, env_steps_per_update=10, teams=2), pop, generator,
                      algorithm)
    assert algorithm.begun == 1 and algorithm.snapshots == [(1, False), (2, False), (3, True)]
    assert [row["score"] for row in rows] == [0.0, 10.0, 20.0]  # the algorithm sees the env-steps so far
    with (tmp_path / "metrics.csv").open() as handle:
        header = next(csv.reader(handle))
    assert header == ["update", "env_steps", "score", "deliveries", "entropy_coef", "env_steps_per_s", "share_env",
                      "wall_time", "late"]
    payload = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    assert set(payload) == {"actors", "critics", "optimizer", "value_norm", "generator", "extra", "counters"}
    assert (payload["counters"]["update"], payload["counters"]["env_steps"], payload["counters"]["seen"]) == (3, 30, 3)
    done = json.loads((tmp_path / "done.json").read_text())
    assert done["update"] == done["updates"] == 3 and done["env_steps"] == 30

    # A run killed after update 3 of 5, its last checkpoint at update 2: resumed, it redoes update 3.
    payload["counters"] = {"update": 2, "env_steps": 20, "wall_time": 0.0}
    payload["extra"] = {"seen": 2.0}
    torch.save(payload, tmp_path / "checkpoint.pt")
    pop, resumed = _population(), CountingAlgorithm(_population())
    resumed.pop = pop
    rows = train_loop(settings, LoopPlan(tmp_path, updates=5, env_steps_per_update=10, teams=2), pop,
                      torch.Generator(), resumed)
    assert resumed.begun == 0 and [int(row["update"]) for row in rows] == [3, 4, 5]
    assert rows[0]["late"] == 3.0 and float(pop.actors.biases[0].detach().mean()) == pytest.approx(6.0)
    with (tmp_path / "metrics.csv").open() as handle:
        assert [int(row["update"]) for row in csv.DictReader(handle)] == [1, 2, 3, 4, 5]
