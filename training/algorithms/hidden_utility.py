"""Hidden-utility partners in the style of HSP (Yu et al., ICLR 2023): each team values the events its own way.

A pool of such teams holds many conventions of *where* and *how* the work is done. An agent's step is
described by event counts φ (E,):
* the soup chain's sub-steps: onions and dishes taken from a dispenser, onions potted, soups taken from a pot
  and delivered;
* hand-offs by item: an onion, dish or soup that the agent put on a counter and *another* agent then took;
* hand-offs by cell: the same, one event per counter cell a cook can reach.

A hand-off is credited to the agent that put the item down, at the step its partner takes it. Taking back
one's own item is no hand-off, so no agent earns by putting things down and picking them up again, and a
negative weight only steers hand-offs away from a cell or an item. A team k draws its weights w_k (E,) once,
from the run's seed: each sub-step's from {0, 1}, each hand-off's from {-1, 0, 1}, times a scale. An agent of
team k then earns r_env + w_k · φ at each step, where HSP's biased policy earns w · φ alone: ours keeps the
task reward, so that every partner still cooks and only its habits differ (docs/partners.md).

`HiddenUtility` is a rollout `Observer` that follows each game's counters (who put what where) from rollout to
rollout and writes each step's hidden reward of every seat of every game; `add_hidden_utility` adds those to a
rollout's rewards (members are team-major, as in `training.algorithms.rollout.TeamPlay`).
"""

from __future__ import annotations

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
TAKEN = {"onion": Interaction.ONION_FROM_COUNTER, "dish": Interaction.DISH_FROM_COUNTER,
         "soup": Interaction.SOUP_FROM_COUNTER}
"""Taking each item from a counter: where a partner's put-down becomes a hand-off."""
PUT_DOWN = (Interaction.ONION_TO_COUNTER, Interaction.DISH_TO_COUNTER, Interaction.SOUP_TO_COUNTER)
NOBODY = -1


def reachable_counters(layout: Layout) -> np.ndarray:
    """Flat cells of the counters next to a floor cell, in cell order: the only ones a cook can put things on."""
    cells = np.flatnonzero(layout.terrain_flat == Tile.COUNTER)
    floor = layout.is_floor.reshape(-1)
    w, n = layout.width, floor.size
    near = [c for c in cells if any(0 <= c + d < n and floor[c + d] for d in (-w, w, 1, -1))]
    return np.array(near, dtype=np.int64)


def event_names(layout: Layout) -> list[str]:
    """The names of φ's entries: sub-steps, hand-offs by item, then 'hand-off at (x, y)' per reachable counter."""
    cells = [f"hand-off at ({c % layout.width}, {c // layout.width})" for c in reachable_counters(layout)]
    return [*SUB_STEPS, *(f"{item} handed off" for item in TAKEN), *cells]


class HandOffs:
    """Follows who put each item on each counter of B games, and counts every agent's events of each step."""

    def __init__(self, layout: Layout, games: int) -> None:
        self.layout = layout
        self.counters = reachable_counters(layout)
        self.column = np.full(layout.height * layout.width, -1, dtype=np.int64)
        self.column[self.counters] = np.arange(len(self.counters))
        self.putter = np.full((games, layout.height * layout.width), NOBODY, dtype=np.int64)
        """(B, N) the seat whose item lies on each cell, NOBODY where none does (or it was there from the start)."""

    def step(self, before: State, events: Events, ended: np.ndarray | None = None) -> np.ndarray:
        """(B, A, E) float32 events of one step, from the state the agents acted in and the step's events.

        INTERACT never moves an agent, so the cell it faced is read from `before`. Agents act in seat order (as
        the engine resolves them), so an item put down and taken in the same step is followed. `ended` (B,) bool
        marks the games whose episode the step ended: their counters start empty.
        """
        b, a = before.cell.shape
        codes = events.interaction
        faced = before.cell + self.layout.move_offset[before.facing]  # (B, A)
        games = np.arange(b)
        phi = np.zeros((b, a, len(SUB_STEPS) + len(TAKEN) + len(self.counters)), dtype=np.float32)
        for e, code in enumerate(SUB_STEPS.values()):
            phi[..., e] = codes == code
        for seat in range(a):
            cell = faced[:, seat]
            for item, (code, put) in enumerate(zip(TAKEN.values(), PUT_DOWN, strict=True)):
                taken = np.flatnonzero(codes[:, seat] == code)
                giver = self.putter[taken, cell[taken]]
                handed = taken[(giver != NOBODY) & (giver != seat)]
                givers = self.putter[handed, cell[handed]]
                phi[handed, givers, len(SUB_STEPS) + item] += 1
                phi[handed, givers, len(SUB_STEPS) + len(TAKEN) + self.column[cell[handed]]] += 1
                self.putter[taken, cell[taken]] = NOBODY
                placed = codes[:, seat] == put
                self.putter[games[placed], cell[placed]] = seat
        if ended is not None:
            self.putter[ended] = NOBODY
        return phi


def sample_weights(layout: Layout, teams: int, seed: int, scale: float) -> np.ndarray:
    """(K, E) float32 weights of each team, drawn from the seed (`numpy.random.default_rng`): see the module doc."""
    rng = np.random.default_rng(seed)
    steps = rng.integers(0, 2, size=(teams, len(SUB_STEPS)))
    hand_offs = rng.integers(-1, 2, size=(teams, len(TAKEN) + len(reachable_counters(layout))))
    return (scale * np.concatenate([steps, hand_offs], axis=1)).astype(np.float32)


class HiddenUtility:
    """An `Observer` writing every seat's hidden reward w_team · φ of each step of a rollout (`begin` starts one).

    `weights` (K, E) are the teams'; the env's games are K equal consecutive blocks, one per team. `gate` (K,)
    bool, where given, says which teams earn it in this rollout (`training.algorithms.mappo`'s `shaping_after_score`).
    """

    def __init__(self, layout: Layout, weights: np.ndarray, games: int) -> None:
        teams = weights.shape[0]
        if games % teams:
            raise ValueError(f"{games} games do not split into {teams} equal teams")
        self.layout, self.weights, self.games = layout, weights, games
        self.hand_offs = HandOffs(layout, games)
        self.rewards = np.zeros((0, games, layout.n_agents), dtype=np.float32)
        self._per_game = np.repeat(weights, games // teams, axis=0)  # (B, E)
        self._t = 0

    def begin(self, steps: int, gate: np.ndarray | None = None) -> None:
        """Start a rollout of `steps` steps; `gate` (K,) bool: the teams that earn their weights in it."""
        weights = self.weights if gate is None else self.weights * gate[:, None]
        self._per_game = np.repeat(weights, self.games // self.weights.shape[0], axis=0)
        self.rewards = np.zeros((steps, self.games, self.layout.n_agents), dtype=np.float32)
        self._t = 0

    def observe(self, before: State, joint: np.ndarray, out: Transition) -> None:
        phi = self.hand_offs.step(before, out.events, out.truncated)  # (B, A, E)
        self.rewards[self._t] = np.einsum("bae,be->ba", phi, self._per_game)
        self._t += 1


def add_hidden_utility(rewards: torch.Tensor, hidden: np.ndarray, teams: int) -> None:
    """Add `hidden` (T, B, A) to `rewards` (T, K*A, Bm) in place: member k*A + a plays seat a of team k's games."""
    t, b, a = hidden.shape
    per_member = torch.from_numpy(hidden).reshape(t, teams, b // teams, a).permute(0, 1, 3, 2).reshape(t, teams * a, -1)
    rewards += per_member.to(rewards.device)
