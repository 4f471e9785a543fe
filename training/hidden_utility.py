"""Hidden-utility partners in the style of HSP (Yu et al., ICLR 2023): each team values the events its own way.

A pool of such teams holds many conventions of *where* and *how* the work is done.

Every agent's step is described by event counts φ (E,): the soup chain's sub-steps (onions and dishes taken
from a dispenser, onions potted, soups taken from a pot and delivered), hand-offs by item (onions, dishes and
soups put on or taken from a counter), and one put-down event per counter cell that a cook can reach (any item
put on that cell). A team k draws its weights w_k (E,) once, from the run's seed: each sub-step's from
{0, 1}, each hand-off's and each cell's from {-1, 0, 1}, times a scale. An agent of team k then earns
r_env + w_k · φ at each step, where HSP's biased policy earns w · φ alone: ours keeps the task reward, so that
every partner still cooks and only its habits differ (docs/partners.md).

`HiddenUtility` is a rollout `Observer`: it writes each step's hidden reward of every seat of every game, which
`add_hidden_utility` adds to the rollout's rewards (members are team-major, as in `training.rollout.TeamPlay`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from overcooked.dynamics import Events
from overcooked.enums import Interaction, Tile
from overcooked.env import Transition
from overcooked.layouts import Layout
from overcooked.state import State

SUB_STEPS = {"onion from dispenser": Interaction.ONION_FROM_DISPENSER,
             "dish from dispenser": Interaction.DISH_FROM_DISPENSER, "onion potted": Interaction.ONION_POTTED,
             "soup from pot": Interaction.SOUP_FROM_POT, "soup delivered": Interaction.SOUP_DELIVERED}
"""Events of the soup chain, whose weights are drawn from {0, 1}: a partner may ignore a step, never shun it."""
HAND_OFFS = {"onion to counter": Interaction.ONION_TO_COUNTER, "dish to counter": Interaction.DISH_TO_COUNTER,
             "soup to counter": Interaction.SOUP_TO_COUNTER, "onion from counter": Interaction.ONION_FROM_COUNTER,
             "dish from counter": Interaction.DISH_FROM_COUNTER, "soup from counter": Interaction.SOUP_FROM_COUNTER}
"""Hand-off events by item, weights from {-1, 0, 1}."""
PUT_DOWN = (Interaction.ONION_TO_COUNTER, Interaction.DISH_TO_COUNTER, Interaction.SOUP_TO_COUNTER)


def reachable_counters(layout: Layout) -> np.ndarray:
    """Flat cells of the counters next to a floor cell, in cell order: the only ones a cook can put things on."""
    cells = np.flatnonzero(layout.terrain_flat == Tile.COUNTER)
    floor = layout.is_floor.reshape(-1)
    w, n = layout.width, floor.size
    near = [c for c in cells if any(0 <= c + d < n and floor[c + d] for d in (-w, w, 1, -1))]
    return np.array(near, dtype=np.int64)


def event_names(layout: Layout) -> list[str]:
    """The names of φ's entries: sub-steps, hand-offs, then 'put down on (x, y)' for every reachable counter."""
    cells = [f"put down on ({c % layout.width}, {c // layout.width})" for c in reachable_counters(layout)]
    return [*SUB_STEPS, *HAND_OFFS, *cells]


def event_counts(layout: Layout, before: State, events: Events) -> np.ndarray:
    """(B, A, E) float32: each agent's events of one step, from the state it acted in and the step's events.

    A put-down's cell is the one the agent faced: INTERACT never moves it, so `before` gives the cell.
    """
    codes = events.interaction
    kinds = [*SUB_STEPS.values(), *HAND_OFFS.values()]
    typed = np.stack([codes == code for code in kinds], axis=-1)
    counters = reachable_counters(layout)
    faced = before.cell + layout.move_offset[before.facing]
    put = np.isin(codes, PUT_DOWN)
    on_cell = put[..., None] & (faced[..., None] == counters)
    return np.concatenate([typed, on_cell], axis=-1).astype(np.float32)


def sample_weights(layout: Layout, teams: int, seed: int, scale: float) -> np.ndarray:
    """(K, E) float32 weights of each team, drawn from the seed (`numpy.random.default_rng`): see the module doc.

    A cook must not earn by putting an item down and taking it back: each item's pick-up weight is lowered, where
    needed, to minus (its put-down weight + the best cell's), so that no such cycle pays anyone.
    """
    rng = np.random.default_rng(seed)
    cells = len(reachable_counters(layout))
    steps = rng.integers(0, 2, size=(teams, len(SUB_STEPS)))
    rest = rng.integers(-1, 2, size=(teams, len(HAND_OFFS) + cells))
    weights = np.concatenate([steps, rest], axis=1)
    put, take, best_cell = len(SUB_STEPS), len(SUB_STEPS) + len(PUT_DOWN), weights[:, -cells:].max(axis=1)
    for item in range(len(PUT_DOWN)):  # HAND_OFFS lists the three put-downs, then the three pick-ups, by item
        cycle = weights[:, put + item] + best_cell
        weights[:, take + item] = np.minimum(weights[:, take + item], -cycle)
    return (scale * weights).astype(np.float32)


@dataclass
class HiddenUtility:
    """An `Observer` writing every seat's hidden reward w_team · φ of each step of a rollout.

    `weights` (K, E) are the teams'; the env's games are K equal consecutive blocks, one per team.
    """

    layout: Layout
    weights: np.ndarray
    steps: int
    games: int

    def __post_init__(self) -> None:
        teams = self.weights.shape[0]
        if self.games % teams:
            raise ValueError(f"{self.games} games do not split into {teams} equal teams")
        self.per_game = np.repeat(self.weights, self.games // teams, axis=0)  # (B, E)
        self.rewards = np.zeros((self.steps, self.games, self.layout.n_agents), dtype=np.float32)
        self.t = 0

    def observe(self, before: State, joint: np.ndarray, out: Transition) -> None:
        phi = event_counts(self.layout, before, out.events)  # (B, A, E)
        self.rewards[self.t] = np.einsum("bae,be->ba", phi, self.per_game)
        self.t += 1


def add_hidden_utility(rewards: torch.Tensor, hidden: np.ndarray, teams: int) -> None:
    """Add `hidden` (T, B, A) to `rewards` (T, K*A, Bm) in place: member k*A + a plays seat a of team k's games."""
    t, b, a = hidden.shape
    per_member = torch.from_numpy(hidden).reshape(t, teams, b // teams, a).permute(0, 1, 3, 2).reshape(t, teams * a, -1)
    rewards += per_member.to(rewards.device)
