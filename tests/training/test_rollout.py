"""The one rollout loop: who acts where, what observers see, and that every trainer and collector plays through it."""

import ast
import dataclasses
from pathlib import Path

import numpy as np
import torch

from agents.networks import StackedMLP
from overcooked.env import VectorEnv
from overcooked.layouts import LAYOUTS
from overcooked.observe import global_vector_size, vector_size
from overcooked.rules import RulesConfig
from training.algorithms import best_response, distill, gamma, mappo, predictor, rollout
from training.algorithms.ppo import Population, ValueNorm
from training.algorithms.rollout import EpisodeTracker, SeatPlay, TeamPlay, play, team_scores

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = LAYOUTS["forced_coordination_3"]


def habit_actors(members: int, obs_size: int, actions: list[int]) -> StackedMLP:
    """Member m almost always plays actions[m]: a zero first layer and a large bias on that action."""
    net = StackedMLP(members, [obs_size, 4, 6])
    with torch.no_grad():
        for weight in net.weights:
            weight.zero_()
        for bias in net.biases:
            bias.zero_()
        for m, action in enumerate(actions):
            net.biases[-1][m, 0, action] = 30.0
    return net.requires_grad_(False)


class JointLog:
    def __init__(self) -> None:
        self.joints: list[np.ndarray] = []
        self.times: list[int] = []

    def observe(self, before, joint, out) -> None:
        self.joints.append(joint.copy())
        self.times.append(int(before.t[0]))


class Fixed:
    """Partners that play action 4 (STAY) everywhere; the learner's seat is 2, then 0 after each draw."""

    slots, entries, warming = 2, ["x", "y"], False
    own = torch.ones(2, dtype=torch.bool)

    def __init__(self, games: int) -> None:
        self.games, self.draws, self.recorded = games, 0, []
        self.seat = torch.full((games,), 2)

    def draw(self) -> None:
        self.draws += 1
        self.seat = torch.zeros(self.games, dtype=torch.long)

    def act(self, obs, generator):
        return torch.full((self.games, 3), 4)

    def observe(self, joint, state) -> None:
        pass

    def record(self, scores, played=None) -> None:
        self.recorded.append(np.asarray(scores).copy())


def test_a_team_population_plays_every_seat_of_its_own_team_s_games():
    teams, games, a = 2, 3, LAYOUT.n_agents
    actors = habit_actors(teams * a, vector_size(LAYOUT), [0, 1, 2, 3, 5, 0])  # member k*A + seat
    env = VectorEnv(LAYOUT, teams * games, RulesConfig(horizon=4), encoding="none")
    log = JointLog()
    played = play(env, TeamPlay(actors, teams, a, games, obs_size=vector_size(LAYOUT)), 6, torch.Generator(),
                  EpisodeTracker.zeros(env.num_games), observers=(log,))
    assert log.times == [0, 1, 2, 3, 0, 1]  # observers see every step, through the autoreset
    for joint in log.joints:
        assert joint[:games].tolist() == [[0, 1, 2]] * games and joint[games:].tolist() == [[3, 5, 0]] * games
    assert played.obs.shape == (6, teams * a, games, vector_size(LAYOUT))
    assert played.actions[:, :, 0].tolist() == [[0, 1, 2, 3, 5, 0]] * 6
    assert played.global_obs.shape[1] == 0 and played.ends[3].all() and not played.ends[2].any()
    assert sorted(played.score_games) == list(range(teams * games))  # every game finished one episode
    assert [len(scores) for scores in team_scores(played, teams)] == [games, games]


def test_a_seat_learner_acts_at_the_drawn_seat_and_partners_redraw_when_the_episode_ends():
    games, a = 4, LAYOUT.n_agents
    env = VectorEnv(LAYOUT, games, RulesConfig(horizon=3), encoding="none")
    partners = Fixed(games)
    actors = habit_actors(1, vector_size(LAYOUT), [5])
    critics = StackedMLP(1, [global_vector_size(LAYOUT) + a, 4, 1])
    pop = Population(actors, critics, torch.optim.Adam(critics.parameters()), ValueNorm(1))
    learner = SeatPlay(actors, partners, a, games, pop=pop, obs_size=vector_size(LAYOUT),
                       global_size=global_vector_size(LAYOUT))
    log = JointLog()
    played = play(env, learner, 5, torch.Generator(), EpisodeTracker.zeros(games), partners=partners,
                  observers=(log,))
    assert [j[0].tolist() for j in log.joints] == [[4, 4, 5]] * 3 + [[5, 4, 4]] * 2  # seat 2, then seat 0
    assert partners.draws == 1 and len(partners.recorded) == 1 and partners.recorded[0].shape == (games,)
    assert played.global_obs.shape == (5, 1, games, global_vector_size(LAYOUT) + a)
    assert played.global_obs[0, 0, :, -a:].argmax(-1).tolist() == [2] * games  # the critic sees the seat
    assert played.global_obs[4, 0, :, -a:].argmax(-1).tolist() == [0] * games
    assert played.dones[:, 0, 0].tolist() == [0, 0, 1, 0, 0]


def _entry_point_calls(tmp_path, monkeypatch) -> list[str]:
    """Run every trainer and data collector briefly, with `play` spied on in each module; return the callers."""
    calls: list[str] = []
    for module in (mappo, best_response, distill, gamma, predictor):
        def spy(*args, _name=module.__name__, **kwargs):
            calls.append(_name)
            return rollout.play(*args, **kwargs)

        monkeypatch.setattr(module, "play", spy)
    pool = tmp_path / "pool"
    mappo.train(dataclasses.replace(mappo.PRESETS["smoke"][1], run_dir=str(pool), teams=2, total_env_steps=400))
    actors = StackedMLP.from_state_dict(torch.load(pool / "checkpoint.pt", weights_only=False)["actors"])
    gamma.pool_trajectories(actors, LAYOUTS["cramped_room"], teams=2, episodes=1, seed=0)
    predictor.main(predictor.PredictorConfig(pool_run=str(pool), out=str(tmp_path / "predictor"), episodes=3,
                                             max_epochs=1, threads=1))
    teacher = best_response.BestResponseConfig(
        pool_run=str(pool), method="mep", pool_teams=2, games_per_slot=1, rollout_steps=50, total_env_steps=100,
        hidden=8, minibatch=50, epochs=1, threads=1, progress=False, seat=0, predictor=str(tmp_path / "predictor"),
        run_dir=str(tmp_path / "teacher"))
    best_response.train(teacher)
    distill.demonstrations([tmp_path / "teacher"], episodes=1, seed=0)
    return calls


def test_every_trainer_and_data_collector_plays_through_the_one_loop(tmp_path, monkeypatch):
    calls = _entry_point_calls(tmp_path, monkeypatch)
    assert set(calls) == {"training.algorithms.mappo", "training.algorithms.best_response",
                          "training.algorithms.distill", "training.algorithms.gamma",
                          "training.algorithms.predictor"}


def test_no_other_module_of_training_steps_an_environment():
    """Only `training.algorithms.rollout` calls `<env>.step(...)`: a new loop elsewhere would fork what `play` does."""
    stepping = []
    for path in sorted((ROOT / "training").rglob("*.py")):
        if path.name == "rollout.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "step"
                    and "env" in ast.unparse(node.func.value).lower()):
                stepping.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not stepping, f"environment stepped outside training.algorithms.rollout.play: {stepping}"
