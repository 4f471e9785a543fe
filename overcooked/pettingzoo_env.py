"""PettingZoo `ParallelEnv` adapter for one game (needs the optional `pettingzoo` extra).

Agents are named `seat_0`, `seat_1`, ...; observations are the lossless grid planes (C, H, W) uint8;
actions are `Discrete(6)` in overcooked-ai's index order. The game is cooperative: every agent's reward
is the step's team total (all sparse + shaped rewards); per-agent parts are in `infos`. Episodes end by
truncation at the horizon.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from overcooked.dynamics import step
from overcooked.layouts import Layout
from overcooked.observe import encode_grid, grid_channels
from overcooked.render import render_text
from overcooked.rewards import compute_rewards
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot
from overcooked.state import State, reset


class OvercookedParallelEnv(ParallelEnv):
    """One Overcooked game as a PettingZoo parallel environment."""

    metadata = {"name": "overcooked_ibts_v0", "render_modes": ["ansi"]}

    def __init__(self, layout: Layout, rules: RulesConfig | None = None, render_mode: str | None = None) -> None:
        self.layout, self.rules, self.render_mode = layout, rules or RulesConfig(), render_mode
        self.possible_agents = [f"seat_{i}" for i in range(layout.n_agents)]
        self.agents: list[str] = []
        shape = (grid_channels(layout.n_agents), layout.height, layout.width)
        self._obs_space = spaces.Box(0, 255, shape, dtype=np.uint8)
        self._action_space = spaces.Discrete(6)
        self.state: State = reset(layout, 1)

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Discrete:
        return self._action_space

    def _observations(self) -> dict[str, np.ndarray]:
        obs = encode_grid(self.layout, self.state, self.rules)[0]
        return {agent: obs[i] for i, agent in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        """Start a game; `options={"snapshot": ...}` starts from a given JSON snapshot."""
        snapshot = (options or {}).get("snapshot")
        self.state = reset(self.layout, 1) if snapshot is None else from_snapshot(self.layout, snapshot, self.rules)
        self.agents = list(self.possible_agents)
        return self._observations(), {agent: {} for agent in self.agents}

    def step(self, actions: dict[str, int]) -> tuple[dict, dict, dict, dict, dict]:
        joint = np.array([[int(actions[agent]) for agent in self.possible_agents]], dtype=np.int64)
        self.state, events = step(self.layout, self.state, joint, self.rules)
        rewards = compute_rewards(events, self.rules)
        team = float(rewards.team_total[0])
        done = bool(self.state.t[0] >= self.rules.horizon)
        observations = self._observations()
        infos = {
            agent: {"sparse_reward": int(rewards.sparse[0, i]), "shaped_reward": int(rewards.shaped[0, i])}
            for i, agent in enumerate(self.possible_agents)
        }
        agents = self.agents
        if done:
            self.agents = []
        return (
            observations,
            {agent: team for agent in agents},
            {agent: False for agent in agents},
            {agent: done for agent in agents},
            infos,
        )

    def render(self) -> str | None:
        return render_text(self.layout, self.state, self.rules) if self.render_mode == "ansi" else None
