"""IBTS stage 3: the steering reward of a teacher, with the trajectory predictor stepping in the rollout.

Q(h_t) = sum_m p_t(m) S(m) is the quality of the pool team the recent history h_t looks like;
r_steer_t = max(Q(h_{t+delta}) - Q(h_t), 0) rewards an action at t for moving the team, within delta
steps, towards histories of better teams. Both windows must be valid: h_t needs at least `delta`
completed steps of its episode (an emptier window says little about the team), and t + delta must not
pass the episode's end. Credit for the last `delta` steps of a rollout whose episode goes on into the
next rollout is dropped; with rollouts of whole episodes (the `study` preset) nothing is lost.

One forward pass of the predictor per step serves both the teacher's input c_t (the window h_t as
stands before acting) and Q: after step t is pushed the window is h_{t+1}.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from agents.predictor import OnlinePredictor, load_predictor
from overcooked.env import Transition
from overcooked.features import predictor_features
from overcooked.layouts import Layout
from overcooked.state import State


def steering_rewards(q_after: torch.Tensor, q_before_first: torch.Tensor, episode_step: torch.Tensor,
                     delta: int, horizon: int, clamp: bool = True) -> torch.Tensor:
    """r_steer of every step of a rollout (before the factor alpha).

    With `clamp` (the paper) a step earns the rise of Q only, so a belief that swings up and down pays on
    every rise; without it (a named variant outside the paper) it earns the signed difference, whose sum over
    an episode's steps telescopes to about delta times Q's net change.

    Args:
        q_after: (T, B) Q(h_{t+1}), the quality of the window once step t is pushed.
        q_before_first: (B,) Q(h_0) of the rollout's first step (the window carried over).
        episode_step: (T, B) the step's index within its episode (the state's t before stepping).
        delta: look-ahead in steps.
        horizon: episode length.
        clamp: keep the positive part only (the paper); False for the signed difference.

    Returns:
        (T, B) max(Q(h_{t+delta}) - Q(h_t), 0), or the difference itself without `clamp`, zero where either
        window is invalid.
    """
    t_len = q_after.shape[0]
    q_before = torch.cat([q_before_first[None], q_after[:-1]])  # Q(h_t)
    ahead = torch.zeros_like(q_after)
    if t_len >= delta:
        ahead[: t_len - delta + 1] = q_after[delta - 1 :]  # Q(h_{t+delta}) = q_after[t + delta - 1]
    inside = (torch.arange(t_len) <= t_len - delta)[:, None]
    valid = inside & (episode_step >= delta) & (episode_step + delta <= horizon)
    rise = ahead - q_before
    return torch.where(valid, rise.clamp(min=0) if clamp else rise, torch.zeros_like(q_after))


class Steering:
    """The frozen predictor over B games: the teacher's context c_t and the rollout's steering rewards."""

    def __init__(self, directory: Path, layout: Layout, games: int, delta: int) -> None:
        model, quality, meta = load_predictor(directory)
        if meta.get("layout") != layout.name or model.shape.n_agents != layout.n_agents:
            raise ValueError(f"{directory}: predictor of {meta.get('layout')!r} with {model.shape.n_agents} agents, "
                             f"asked for {layout.name!r} with {layout.n_agents}")
        self.model, self.layout, self.delta = model.requires_grad_(False), layout, delta
        self.quality = torch.tensor(quality, dtype=torch.float32)
        self.online = OnlinePredictor(model, games)
        self.context, probs = self.online.current()  # every window empty
        self.q = probs @ self.quality
        self.empty_context, self.empty_q = self.context[:1].clone(), self.q[:1].clone()
        """c and Q of an empty window (a frozen predictor: the same at every episode start)."""
        self.seconds = 0.0
        """Wall time spent in the predictor (for the benchmark's share)."""
        self.last_mean = 0.0
        """Mean r_steer of the last rollout (logged)."""
        self.begin()

    @property
    def context_size(self) -> int:
        return self.model.shape.d_model

    def begin(self) -> None:
        """Start a rollout: the carried-over window's Q is Q(h_0) of its first step."""
        self.q_first = self.q.clone()
        self.q_after: list[torch.Tensor] = []
        self.episode_step: list[torch.Tensor] = []

    def observe(self, state: State, joint: np.ndarray, out: Transition) -> None:
        """Push a step (the pre-step `state` and the joint action); games whose episode ended start an empty window.

        A `training.algorithms.rollout.Observer`: `play` shows it every step.
        """
        began = time.perf_counter()
        ended = out.truncated
        self.episode_step.append(torch.from_numpy(state.t.astype(np.int64)))
        self.online.push(predictor_features(self.layout, state, joint))
        c, probs = self.online.current()
        q = probs @ self.quality
        self.q_after.append(q)
        if ended.any():
            self.online.reset(np.flatnonzero(ended))
            c = torch.where(torch.from_numpy(ended)[:, None], self.empty_context, c)
            q = torch.where(torch.from_numpy(ended), self.empty_q, q)
        self.seconds += time.perf_counter() - began
        self.context, self.q = c, q

    def state_dict(self) -> dict[str, torch.Tensor]:
        """The rolling windows and the current context, for resumable training."""
        return {"features": self.online.features, "valid": self.online.valid, "context": self.context, "q": self.q}

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        self.online.features, self.online.valid = state["features"], state["valid"]
        self.online.sync()
        self.context, self.q = state["context"], state["q"]

    def rewards(self, horizon: int, clamp: bool = True) -> torch.Tensor:
        """(T, B) r_steer of the rollout since `begin` (`steering_rewards`)."""
        return steering_rewards(torch.stack(self.q_after), self.q_first, torch.stack(self.episode_step),
                                self.delta, horizon, clamp)
