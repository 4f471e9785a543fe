"""Deployable policy directories: `meta.json` + safetensors weights + a model card.

    agents/zoo/<layout>/<method>[-<tag>]/
        meta.json          method, layout, n_agents, encoder name/version/size, preset, budget, seeds,
                           evaluation scores, "seats" (which actor plays which seat), "trained_horizons"
                           (the game horizons it was trained at), sha256 of each file
        actor.safetensors  one MLP per key prefix ("any." for a seat-agnostic best response,
                           "seat0." ... for per-seat self-play actors)
        README.md          how it was made and how well it plays

`load_policy` checks every hash and shape before anything plays, so a corrupt, truncated or mismatched
(layout, agent count, encoder version) policy fails with `PolicyError` naming the problem. This module
does not import `training`.

The agent observes with the rules `reset` gives it (the game's horizon and cook time), never defaults. A
game whose horizon is not among the policy's `trained_horizons` is played, with a `HorizonWarning` (the
study's demo deliberately plays short games with partners trained at 400 steps); it is not refused. A
meta.json without the field was written before it existed: every such policy (the whole shipped zoo) was
trained at horizon 400, so a missing field reads as `DEFAULT_TRAINED_HORIZONS`. The shipped meta.json
files are left as they are.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from agents.networks import StackedMLP
from agents.policy import History, HorizonWarning
from overcooked.layouts import Layout
from overcooked.observe import VECTOR_ENCODER_VERSION, encode_vector, vector_size
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot
from overcooked.state import State, stack

FORMAT_VERSION = 1
WEIGHTS_FILE = "actor.safetensors"
DEFAULT_TRAINED_HORIZONS = (400,)
"""The horizons [steps] of a policy whose meta.json has no "trained_horizons": all trained at 400."""


class PolicyError(ValueError):
    """A policy directory that cannot be played; the message names the directory and the problem."""


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_policy(directory: Path, actors: dict[str, dict[str, torch.Tensor]], meta: dict[str, Any],
                card: str, extra_files: tuple[str, ...] = ()) -> None:
    """Write a policy directory. `actors` maps a prefix ("any" or "seat0", ...) to one MLP's weights.

    `extra_files` are other files already in the directory (an IBTS bundle's predictor) whose hashes
    meta.json records too.
    """
    directory.mkdir(parents=True, exist_ok=True)
    tensors = {f"{prefix}.{name}": t.contiguous() for prefix, member in actors.items() for name, t in member.items()}
    save_file(tensors, str(directory / WEIGHTS_FILE))
    meta = {**meta, "format": FORMAT_VERSION, "actors": sorted(actors),
            "sha256": {name: sha256(directory / name) for name in (WEIGHTS_FILE, *extra_files)}}
    (directory / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    (directory / "README.md").write_text(card)


def read_meta(directory: Path) -> dict[str, Any]:
    try:
        meta = json.loads((directory / "meta.json").read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise PolicyError(f"{directory}: unreadable meta.json: {error}") from error
    for key in ("method", "layout", "n_agents", "encoder", "actors", "sha256"):
        if key not in meta:
            raise PolicyError(f"{directory}: meta.json lacks {key!r}")
    return meta


def trained_horizons(meta: dict[str, Any]) -> tuple[int, ...]:
    """The game horizons [steps] a policy was trained at, from its meta (`DEFAULT_TRAINED_HORIZONS` if unstated).

    Examples:
        >>> trained_horizons({"trained_horizons": [60, 400]}), trained_horizons({})
        ((60, 400), (400,))
    """
    value = meta.get("trained_horizons", DEFAULT_TRAINED_HORIZONS)
    if not isinstance(value, list | tuple) or not value or not all(
            isinstance(h, int) and not isinstance(h, bool) and h > 0 for h in value):
        raise PolicyError(f"trained_horizons must be a non-empty list of positive step counts, got {value!r}")
    return tuple(value)


def horizon_warning(directory: Path, meta: dict[str, Any], horizon: int) -> str | None:
    """Why playing `horizon` steps is outside the policy's training (None when it was trained at it)."""
    horizons = trained_horizons(meta)
    if horizon in horizons:
        return None
    return (f"{directory}: trained at horizon(s) {list(horizons)}, playing a {horizon}-step game: it observes "
            "this game's time left (t / horizon, the ending-soon flag) but never learned to act on it at this horizon")


def load_actors(directory: Path) -> tuple[dict[str, Any], dict[str, StackedMLP]]:
    """Verify and load a policy directory's meta and actors (each a one-member StackedMLP)."""
    meta = read_meta(directory)
    encoder = meta["encoder"]
    if encoder.get("name") != "vector" or encoder.get("version") != VECTOR_ENCODER_VERSION:
        raise PolicyError(f"{directory}: encoder {encoder} does not match this engine's vector encoder "
                          f"version {VECTOR_ENCODER_VERSION}")
    try:
        trained_horizons(meta)
    except PolicyError as error:
        raise PolicyError(f"{directory}: meta.json {error}") from None
    for name, digest in meta["sha256"].items():
        path = directory / name
        if not path.is_file():
            raise PolicyError(f"{directory}: missing weight file {name}")
        if sha256(path) != digest:
            raise PolicyError(f"{directory}: {name} is corrupt or truncated (sha256 mismatch)")
    try:
        tensors = load_file(str(directory / WEIGHTS_FILE))
    except (SafetensorError, OSError) as error:
        raise PolicyError(f"{directory}: cannot read {WEIGHTS_FILE}: {error}") from error
    actors = {}
    inputs = encoder.get("size", 0) + meta.get("context_size", 0)  # IBTS students also take the predictor's c_t
    for prefix in meta["actors"]:
        member = {key.split(".", 1)[1]: t for key, t in tensors.items() if key.startswith(prefix + ".")}
        if not member or member["weight_0"].shape[0] != inputs:
            raise PolicyError(f"{directory}: actor {prefix!r} is missing or does not take {inputs} inputs")
        actors[prefix] = StackedMLP.from_members([member])
    return meta, actors


@lru_cache(maxsize=64)
def _cached_actors(directory: str, fingerprint: str) -> tuple[dict[str, Any], dict[str, StackedMLP]]:
    """Loaded policies by directory and file fingerprint: each game gets its own agent, the weights are shared.

    The fingerprint covers meta.json and the size and modification time of the weights, so a file that
    changes on disk is verified (and refused if damaged) again.
    """
    return load_actors(Path(directory))


def fingerprint(directory: Path) -> str:
    """meta.json and the size and modification time of every weight file: what the load caches key on."""
    stats = [(p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(directory.glob("*.safetensors"))]
    return json.dumps([(directory / "meta.json").read_text(), stats])


STUCK_STEPS = 3
"""The unstuck rule's window: an agent whose position and facing were the same in its last STUCK_STEPS + 1 states."""


class MLPPolicyAgent:
    """A trained actor played through the agent interface: snapshot -> vector features -> sampled action.

    The unstuck rule (meta.json `unstuck`: on for the behaviour-cloned models, off unless a card says so for every
    trained policy; the `unstuck` argument overrides it): an agent whose position and facing were the same in its
    last `STUCK_STEPS` + 1 states does not repeat any action it took in those steps, and samples from the rest of
    its distribution. It is our reading of the rule of Carroll et al.'s BC agent, which otherwise walks into a wall
    or presses INTERACT at a counter forever when its partner does not do what it expects.
    """

    unstuck_default = False
    """The rule where meta.json does not say (`agents.bc.BCAgent`: on)."""

    def __init__(self, directory: Path, deterministic: bool = False, unstuck: bool | None = None) -> None:
        self.directory = directory
        read_meta(directory)  # a clear error for a missing or broken meta.json
        self.meta, self.actors = _cached_actors(str(directory.resolve()), fingerprint(directory))
        self.deterministic = deterministic
        self.unstuck = self.unstuck_rule(unstuck)

    def unstuck_rule(self, unstuck: bool | None) -> bool:
        """Whether it plays by the unstuck rule: `unstuck` if given, else meta.json's, else the class default."""
        return bool(self.meta.get("unstuck", self.unstuck_default)) if unstuck is None else unstuck

    def reset(self, *, layout: Layout, seat: int, n_agents: int, seed: int, rules: RulesConfig) -> None:
        """Take `seat` of a game played under `rules`; warn (`HorizonWarning`) outside the trained horizons.

        A horizon the policy was not trained at is played, not refused, because the demo study deliberately
        plays 60-step games with partners trained at 400: observations use the game's own horizon, and
        `rules_warning` keeps the message for a server to log once per game.
        """
        if layout.name != self.meta["layout"] or n_agents != self.meta["n_agents"]:
            raise PolicyError(
                f"{self.directory}: trained for {self.meta['layout']!r} with {self.meta['n_agents']} agents, "
                f"asked to play {layout.name!r} with {n_agents}"
            )
        if vector_size(layout) != self.meta["encoder"]["size"]:
            raise PolicyError(f"{self.directory}: layout {layout.name!r} gives {vector_size(layout)} features, "
                              f"the policy takes {self.meta['encoder']['size']}")
        prefix = "any" if "any" in self.actors else f"seat{seat}"
        if prefix not in self.actors:
            raise PolicyError(f"{self.directory}: no actor for seat {seat} (has {sorted(self.actors)})")
        self.actor, self.layout, self.seat, self.rules = self.actors[prefix], layout, seat, rules
        self.generator = torch.Generator().manual_seed(seed)
        self.recent: list[tuple[int, int, int]] = []  # (x, y, facing) of this agent, oldest first (unstuck rule)
        self.taken: list[int] = []
        self.rules_warning = self.horizon_note(rules)
        if self.rules_warning is not None:
            warnings.warn(self.rules_warning, HorizonWarning, stacklevel=2)

    def horizon_note(self, rules: RulesConfig) -> str | None:
        """Why this game's horizon is outside the policy's training, or None.

        A subclass whose features do not depend on the horizon has nothing to say.
        """
        return horizon_warning(self.directory, self.meta, rules.horizon)

    def act(self, history: History) -> int:
        return type(self).act_batch([self], [history])[0]

    def batch_key(self) -> tuple[object, ...]:
        """Agents playing the same actor network share a forward pass (`agents.policy.act_many`)."""
        return ("mlp", id(self.actor))

    def observe(self, history: History) -> torch.Tensor:
        """The actor's input (F,) for the history's current state."""
        return type(self).observe_batch([self], [history])[0]

    @classmethod
    def observe_batch(cls, agents: Sequence[MLPPolicyAgent], histories: Sequence[History]) -> torch.Tensor:
        """The inputs (N, F) of agents of this class, each in its own game's current state."""
        states = [from_snapshot(agent.layout, history.snapshots[-1], agent.rules)
                  for agent, history in zip(agents, histories, strict=True)]
        return torch.from_numpy(encode_seats(agents, states))

    def choose(self, logits: torch.Tensor) -> int:
        """An action from this agent's logits (6,): the argmax, or a draw from its own generator."""
        if self.deterministic:
            return int(logits.argmax())
        return int(torch.multinomial(torch.softmax(logits, -1), 1, generator=self.generator))

    @staticmethod
    def act_batch(agents: list[MLPPolicyAgent], histories: list[History]) -> list[int]:
        """Actions of agents with one `batch_key`, each in its own game: one forward pass for all."""
        obs = type(agents[0]).observe_batch(agents, histories)
        with torch.no_grad():
            logits = agents[0].actor(obs[None])[0]  # (1, N, F) -> (N, 6)
        return [agent.decide(row, history) for agent, row, history in zip(agents, logits, histories, strict=True)]

    def stuck_actions(self) -> set[int]:
        """The actions not to repeat now: those of the last `STUCK_STEPS` steps, if the agent did not move or turn."""
        if not self.unstuck or len(self.recent) <= STUCK_STEPS or len(set(self.recent[-STUCK_STEPS - 1:])) > 1:
            return set()
        return set(self.taken[-STUCK_STEPS:])

    def decide(self, logits: torch.Tensor, history: History) -> int:
        """This agent's action from its logits (6,) in its game: `choose`, under the unstuck rule where it is on."""
        if not self.unstuck:
            return self.choose(logits)
        me = history.snapshots[-1]["players"][self.seat]
        self.recent.append((int(me["pos"][0]), int(me["pos"][1]), int(me["orient"])))
        banned = self.stuck_actions()
        if banned and len(banned) < logits.shape[-1]:
            logits = logits.clone()
            logits[sorted(banned)] = -torch.inf
        action = self.choose(logits)
        self.taken.append(action)
        return action


def encode_seats(agents: Sequence[MLPPolicyAgent], states: Sequence[State]) -> np.ndarray:
    """(N, F) float32 vector features of each agent's seat in its one-game state.

    Games that share a layout and rules (the usual case: one policy in many games) are encoded in one
    `encode_vector` call; the rows equal encoding each game alone.
    """
    first = agents[0]
    if all(a.layout is first.layout and a.rules == first.rules for a in agents):
        features = encode_vector(first.layout, stack(list(states)), first.rules)
        return np.ascontiguousarray(features[np.arange(len(agents)), [a.seat for a in agents]])
    return np.stack([encode_vector(a.layout, s, a.rules)[0, a.seat] for a, s in zip(agents, states, strict=True)])


def load_policy(directory: Path) -> MLPPolicyAgent:
    """The `agents.specs` loader for trained MLP policies."""
    return MLPPolicyAgent(directory)
