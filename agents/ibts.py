"""The deployable IBTS policy: shared student + trajectory predictor + quality scores, as one bundle.

    agents/zoo/<layout>/ibts/
        meta.json              method "ibts", layout, n_agents, encoder, context_size (64), the
                               predictor's shape and quality scores S(m), sha256 of both weight files
        actor.safetensors      the student pi(a | o, c) ("any.": it plays any seat)
        predictor.safetensors  the trajectory predictor
        README.md

At every step the agent pushes the steps it has not seen yet (normally one) into a one-game
`OnlinePredictor`, so c_t comes from the last 20 completed steps of all agents, exactly as in training;
then the student acts on (its ego observation, c_t). A bundle with a missing or damaged part, or one
made for another layout or agent count, fails with `PolicyError` naming the problem.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file

from agents.checkpoints import MLPPolicyAgent, PolicyError, encode_seats, fingerprint, load_actors, read_meta
from agents.networks import StackedMLP
from agents.policy import History
from agents.predictor import PREDICTOR_FILE, OnlinePredictor, PredictorShape, TokenTable, TrajectoryPredictor
from overcooked.features import predictor_features
from overcooked.layouts import Layout
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot
from overcooked.state import State


def load_bundle(directory: Path) -> tuple[dict[str, Any], StackedMLP, TrajectoryPredictor]:
    """Verify and load an IBTS bundle: (meta, student, predictor in eval mode)."""
    meta, actors = load_actors(directory)
    if "any" not in actors:
        raise PolicyError(f"{directory}: an IBTS bundle needs the seat-agnostic student ('any.'), has {sorted(actors)}")
    if PREDICTOR_FILE not in meta["sha256"]:
        raise PolicyError(f"{directory}: meta.json lists no {PREDICTOR_FILE}; the bundle lacks its predictor")
    try:
        shape = PredictorShape(**meta["predictor"]["shape"])
        quality = meta["predictor"]["quality"]
    except (KeyError, TypeError) as error:
        raise PolicyError(f"{directory}: meta.json has no usable predictor shape and quality: {error!r}") from error
    if shape.n_agents != meta["n_agents"] or len(quality) != shape.n_teams:
        raise PolicyError(f"{directory}: predictor for {shape.n_agents} agents and {shape.n_teams} teams does not fit "
                          f"a {meta['n_agents']}-agent bundle with {len(quality)} quality scores")
    if meta.get("context_size") != shape.d_model:
        raise PolicyError(f"{directory}: student context size {meta.get('context_size')} != predictor width "
                          f"{shape.d_model}")
    predictor = TrajectoryPredictor(shape)
    try:
        predictor.load_state_dict(load_file(str(directory / PREDICTOR_FILE)))
    except (SafetensorError, OSError, RuntimeError) as error:
        raise PolicyError(f"{directory}: cannot load {PREDICTOR_FILE}: {error}") from error
    return meta, actors["any"], predictor.eval().requires_grad_(False)


@lru_cache(maxsize=32)
def _cached_bundle(directory: str,
                   fingerprint: str) -> tuple[dict[str, Any], StackedMLP, TrajectoryPredictor, TokenTable]:
    """A bundle loaded once per content (`fingerprint`), with its predictor's token table."""
    meta, student, predictor = load_bundle(Path(directory))
    return meta, student, predictor, TokenTable(predictor)


class IBTSAgent(MLPPolicyAgent):
    """The IBTS student playing one seat; the predictor's window is rebuilt incrementally from the history."""

    def __init__(self, directory: Path, deterministic: bool = False, unstuck: bool | None = None) -> None:
        self.directory = directory
        read_meta(directory)
        self.meta, student, self.predictor, self.token_table = _cached_bundle(str(directory.resolve()),
                                                                              fingerprint(directory))
        self.actors = {"any": student}
        self.deterministic = deterministic
        self.unstuck = self.unstuck_rule(unstuck)

    def reset(self, *, layout: Layout, seat: int, n_agents: int, seed: int, rules: RulesConfig) -> None:
        """Take `seat` of a game under `rules` (as `MLPPolicyAgent.reset`) with an empty predictor window."""
        super().reset(layout=layout, seat=seat, n_agents=n_agents, seed=seed, rules=rules)
        self.online = OnlinePredictor(self.predictor, games=1)
        self.seen = 0  # steps of the history already pushed into the window
        self.last: State | None = None  # the state parsed at the previous call (snapshot `seen`)

    def batch_key(self) -> tuple[object, ...]:
        """Agents of one bundle share the predictor's and the student's forward passes."""
        return ("ibts", id(self.predictor), id(self.actor))

    def unseen(self, history: History) -> np.ndarray:
        """Predictor features (K, A, 5) of the history's steps not yet in the window (normally K = 1)."""
        steps = len(history.actions)
        if steps < self.seen:  # a different (restarted) game: start over
            self.online.reset()
            self.seen, self.last = 0, None
        rows = []
        for t in range(max(self.seen, steps - self.predictor.shape.window), steps):
            before = self.last if (t == self.seen and self.last is not None) else \
                from_snapshot(self.layout, history.snapshots[t], self.rules)
            rows.append(predictor_features(self.layout, before, np.array([history.actions[t]]))[0])
        return np.stack(rows) if rows else np.zeros((0, self.predictor.shape.n_agents, 5), dtype=np.int64)

    def advance(self, history: History, tokens: torch.Tensor | None = None,
                features: np.ndarray | None = None) -> State:
        """Push the steps of the history not yet in the predictor's window; the current state.

        `features` (K, A, 5) = `unseen(history)` and their step `tokens` (K, d_model), when the caller computed them.
        """
        features = self.unseen(history) if features is None else features
        for k, row in enumerate(features):
            self.online.push(row[None], None if tokens is None else tokens[k:k + 1])
        self.seen = len(history.actions)
        self.last = from_snapshot(self.layout, history.snapshots[-1], self.rules)
        return self.last

    def context(self, history: History) -> tuple[torch.Tensor, State]:
        """c_t (1, d_model) for the history's current state, and that state."""
        state = self.advance(history)
        c, _ = self.online.current()
        return c, state

    def act(self, history: History) -> int:
        return type(self).act_batch([self], [history])[0]

    @staticmethod
    def act_batch(agents: list[IBTSAgent], histories: list[History]) -> list[int]:  # type: ignore[override]
        """Actions of agents of one bundle, each in its own game: one predictor and one student pass for all."""
        first = agents[0]
        pairs = list(zip(agents, histories, strict=True))
        unseen = [agent.unseen(history) for agent, history in pairs]  # every game's new steps (normally one)
        features = np.concatenate(unseen)
        with torch.no_grad():  # their step tokens in one pass, then each game's window moves on
            new_tokens = first.token_table(torch.as_tensor(features, dtype=torch.long)) if len(features) else None
        bounds = np.cumsum([0] + [len(u) for u in unseen])
        states = [agent.advance(history, None if new_tokens is None else new_tokens[bounds[i]:bounds[i + 1]],
                                unseen[i]) for i, (agent, history) in enumerate(pairs)]
        tokens = torch.cat([agent.online.tokens for agent in agents])  # (N, window, d_model)
        valid = torch.cat([agent.online.valid for agent in agents])  # (N, window)
        with torch.no_grad():
            c, _ = first.predictor.encode(tokens, valid)  # (N, d_model)
            obs = torch.from_numpy(encode_seats(agents, states))
            logits = first.actor(torch.cat([obs, c], dim=1)[None])[0]  # (1, N, F + d_model) -> (N, 6)
        return [agent.decide(row, history) for agent, row, history in zip(agents, logits, histories, strict=True)]


def load_ibts(directory: Path) -> IBTSAgent:
    """The `agents.specs` loader for IBTS bundles."""
    return IBTSAgent(directory)
