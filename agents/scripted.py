"""Scripted agents: `random`, and `greedy` (fetch onion -> pot -> dish -> soup -> serve, with hand-offs).

The greedy agent works at any seat of any layout. Wants: the floor splits into connected regions, linked
by counters both sides reach; for each station kind every region knows how many hand-offs away it is.
An item its holder's region cannot take to its destination goes onto a free counter shared with a region
one hand-off closer (one such counter stays free where items also come the other way); an item on a
counter is taken only by the region closest to its destination, so items never ping-pong. A seat with
empty hands takes a soup to serve, else a dish for a soup that is due, else onions the pots still take,
else a dish for a later soup; a held item that is not needed now is put down when that frees the hands
for something that is. A teammate's dish or onion counts as on its way only where that teammate is no more
hand-offs from the pots than the seat itself: one that must pass it over a counter first does not keep the seat
from taking a loose one. What a seat wants is a pure function of the snapshot.

Moves: every seat works out the whole team's next moves, exactly as its teammates do, with the
space-time planner of `agents.planning`, from every seat's goals and rank (a soup on its way, busy,
waiting, idle), so greedy teams move without collisions and pass each other in rings and corridors. A
teammate that keeps acting otherwise (a person, a random agent) is left out of the ranking and planned
around as a wall; stations it stands in front of are not counted on, and idle seats give it room. A seat
stuck short of its goal for a while tries seeded random moves. Team plans are memoized, so greedy
teammates in one process compute each step's plan once.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.planning import BUSY, IDLE, MOVES, URGENT, WAITING, Planner, Pos, SeatState
from agents.policy import History
from overcooked.enums import Action, Tile
from overcooked.layouts import Layout, floor_regions, region_tiles
from overcooked.rules import RulesConfig

Wants = dict[int, tuple[set[Pos], int]]  # seat -> (tiles it wants to interact with, planning rank)
_KINDS = {"onion": Tile.ONION_DISPENSER, "dish": Tile.DISH_DISPENSER, "pot": Tile.POT, "serve": Tile.SERVING}
_UNREACHABLE = 10**6  # hand-offs to a station kind a region cannot get items to
_DISTRUST = 6  # a teammate who did not move as predicted this often in the last 10 times is an obstacle
_DISH_LEAD = 8  # steps before a soup is ready when fetching its dish comes before loading onions
_STUCK_STEPS = 4  # steps without moving, short of the goal, before random moves are tried

_TEAM_PLANS: dict[tuple[Any, ...], tuple[Wants, dict[int, Action]]] = {}
"""Team plans by everything they are computed from, so that greedy teammates in one process plan a step once."""


def _state_key(snap: dict[str, Any]) -> tuple[Any, ...]:
    """What a team plan reads from a snapshot, hashable."""
    return (
        tuple((p["pos"][0], p["pos"][1], p["orient"], p["held"] and p["held"]["name"]) for p in snap["players"]),
        tuple((o["pos"][0], o["pos"][1], o["name"]) for o in snap["counter_objects"]),
        tuple((p["status"], p["num_onions"], p["cooking_tick"]) for p in snap["pots"]),
    )


class RandomAgent:
    """Uniformly random actions from a seeded generator."""

    def reset(self, *, layout: Layout, seat: int, n_agents: int, seed: int, rules: RulesConfig) -> None:
        self.rules = rules
        self.rng = np.random.default_rng(seed)

    def act(self, history: History) -> int:
        return int(self.rng.integers(len(Action)))


@dataclass(frozen=True)
class _Kitchen:
    """What every seat's wants read from one snapshot."""

    held: list[str | None]
    regions: list[int]
    loose: dict[Pos, str]
    blocked: set[Pos]  # tiles that cannot be used: unpredictable seats stand on all their access cells
    pots: dict[Pos, dict[str, Any]]
    onions_wanted: int  # onions the pots that are not full still take
    busy: int  # pots cooking or ready: each needs a dish
    urgent: int  # pots ready or about to be: each needs a dish now
    soon: int  # pots one onion short: each will need a dish

    def supplied(self, name: str) -> int:
        """Items `name` held by any seat or lying on a counter."""
        return self.held.count(name) + list(self.loose.values()).count(name)


class GreedyAgent:
    """A scripted cook usable at any seat on every layout (see the module docstring)."""

    def __init__(self, random_move_prob: float = 0.3, window: int = 10, patience: int = _STUCK_STEPS) -> None:
        self.random_move_prob = random_move_prob
        self.window = window
        self.patience = patience
        """Steps it waits short of its goal before it tries a random move."""

    def reset(self, *, layout: Layout, seat: int, n_agents: int, seed: int, rules: RulesConfig) -> None:
        # The plan reads cook times from the snapshot (`cook_time_remaining`), which the game's rules wrote.
        self.layout, self.seat, self.n_agents, self.rules = layout, seat, n_agents, rules
        self.rng = np.random.default_rng(seed)
        self.labels = floor_regions(layout)
        self.tiles = [region_tiles(layout, self.labels, r) for r in range(int(self.labels.max()) + 1)]
        self.tile_cells = {t: {(int(x), int(y)) for y, x in np.argwhere(layout.terrain == t)} for t in Tile}
        self.counter_regions: dict[Pos, set[int]] = {}
        for r, tiles in enumerate(self.tiles):
            for spot in tiles & self.tile_cells[Tile.COUNTER]:
                self.counter_regions.setdefault(spot, set()).add(r)
        self.hops = {kind: self._hops(tile) for kind, tile in _KINDS.items()}
        self.planner = Planner(layout, self.window)
        w, floor = layout.width, self.planner.adj
        self.access = {  # the floor cells from which each tile can be used
            (x, y): [c for c in (y * w + x - w, y * w + x + w, y * w + x + 1, y * w + x - 1) if c in floor]
            for tiles in self.tiles for x, y in tiles
        }
        self.misses = [deque[bool](maxlen=10) for _ in range(n_agents)]
        self.predicted: dict[int, int] = {}
        self.came_from: list[int] = []
        self.last_pos = -1
        self.still = 0

    def _hops(self, kind: Tile) -> list[int]:
        """Hand-offs from each region to the nearest region that touches a tile of `kind`."""
        hops = [_UNREACHABLE] * len(self.tiles)
        queue = deque(r for r, tiles in enumerate(self.tiles) if tiles & self.tile_cells[kind])
        for r in queue:
            hops[r] = 0
        while queue:
            r = queue.popleft()
            for regions in self.counter_regions.values():
                if r in regions:
                    for other in regions:
                        if hops[other] == _UNREACHABLE:
                            hops[other] = hops[r] + 1
                            queue.append(other)
        return hops

    def act(self, history: History) -> int:
        snap = history.snapshots[-1]
        if history.actions:
            for seat, action in self.predicted.items():
                if action != Action.STAY:  # staying put as predicted tells little: a seat that never moves matches
                    self.misses[seat].append(history.actions[-1][seat] != action)
        players, planner = snap["players"], self.planner
        cells = [planner.cell(p["pos"]) for p in players]
        before = history.snapshots[-2]["players"] if len(history.snapshots) > 1 else players
        self.came_from = [planner.cell(p["pos"]) for p in before]
        trusted = tuple(s for s in range(self.n_agents) if s == self.seat or sum(self.misses[s]) < _DISTRUST)
        key = (type(self), self.layout.grid, self.window, tuple(self.came_from), trusted, _state_key(snap))
        team = _TEAM_PLANS.get(key)
        if team is None:
            kitchen = self._kitchen(snap, {cells[s] for s in range(self.n_agents) if s not in trusted})
            wants = {s: self._goals(kitchen, s) for s in range(self.n_agents)}
            seats = [
                SeatState((p["pos"][0], p["pos"][1]), p["orient"], self.came_from[s], *wants[s])
                for s, p in enumerate(players)
            ]
            team = wants, planner.plan_team(seats, unpredictable=[s for s in wants if s not in trusted])
            if len(_TEAM_PLANS) > 64:
                _TEAM_PLANS.clear()
            _TEAM_PLANS[key] = team
        wants, actions = team
        self.predicted = {seat: int(action) for seat, action in actions.items() if seat != self.seat}
        action, cell = actions[self.seat], cells[self.seat]
        waiting = action in (Action.STAY, *MOVES) and bool(wants[self.seat][0])
        self.still = self.still + 1 if cell == self.last_pos and waiting else 0
        self.last_pos = cell
        if self.still > self.patience and self.rng.random() < self.random_move_prob:
            free = [c for c in planner.adj[cell] if c not in cells]
            if free:
                return int(planner.step_action[free[int(self.rng.integers(len(free)))] - cell])
        return int(action)

    def _kitchen(self, snap: dict[str, Any], obstacles: set[int]) -> _Kitchen:
        players, pots = snap["players"], snap["pots"]
        blocked = {t for t, cells in self.access.items() if obstacles.issuperset(cells)} if obstacles else set()
        open_pots = [p for p in pots if p["status"] in ("empty", "idle")]
        return _Kitchen(
            held=[p["held"]["name"] if p["held"] else None for p in players],
            regions=[int(self.labels[p["pos"][1], p["pos"][0]]) for p in players],
            loose={(o["pos"][0], o["pos"][1]): o["name"] for o in snap["counter_objects"]},
            blocked=blocked,
            pots={(p["pos"][0], p["pos"][1]): p for p in pots},
            onions_wanted=sum(3 - p["num_onions"] for p in open_pots),
            busy=sum(p["status"] in ("cooking", "ready") for p in pots),
            urgent=sum(p["status"] == "ready" or (p["cook_time_remaining"] or 99) <= _DISH_LEAD for p in pots),
            soon=sum(p["num_onions"] == 2 for p in open_pots),
        )

    def _goals(self, k: _Kitchen, seat: int) -> tuple[set[Pos], int]:
        """The tiles `seat` wants to interact with now, and its rank (`URGENT` .. `IDLE`)."""
        held, region = k.held[seat], k.regions[seat]
        if held == "soup":
            goals = self._deliver_or_pass(k, region, "serve")
            return goals, URGENT if goals else IDLE
        if held is not None and self.hops["pot"][region] > 0:
            goals = self._deliver_or_pass(k, region, "pot")
            return goals, BUSY if goals else IDLE
        pots = {q: p for q, p in k.pots.items() if q in self.tiles[region] and q not in k.blocked}
        if held == "onion":
            open_pots = {q: p["num_onions"] for q, p in pots.items() if p["status"] in ("empty", "idle")}
            if open_pots:
                most = max(open_pots.values())
                return {q for q, n in open_pots.items() if n == most}, BUSY
            if self._empty_handed_goals(k, seat, holding="onion")[1] in ("dish", "soup"):
                return self._drop_spots(k, region), BUSY  # the pots are full: free the hands
            return set(pots), WAITING
        if held == "dish":
            ready = {q for q, p in pots.items() if p["status"] == "ready"}
            if ready:
                return ready, URGENT
            if self._empty_handed_goals(k, seat, holding="dish")[1] in ("onion", "soup"):
                return self._drop_spots(k, region), BUSY  # no soup is due: free the hands
            cooking = {q for q, p in pots.items() if p["status"] == "cooking"}
            return cooking or {q for q, p in pots.items() if p["num_onions"] > 0} or set(pots), WAITING
        goals = self._empty_handed_goals(k, seat)[0]
        return goals, BUSY if goals else IDLE

    def _empty_handed_goals(self, k: _Kitchen, seat: int, holding: str | None = None) -> tuple[set[Pos], str | None]:
        """What `seat` fetches with empty hands, and its kind; `holding`: an item it holds, as if put down nearby.

        Order: a soup to serve; a dish for a soup that is due; onions for the pots; a dish for a later soup.
        """
        region = k.regions[seat]
        reach = self.tiles[region] - k.blocked

        def loose(name: str, destination: str) -> set[Pos]:
            return {
                spot for spot, item in k.loose.items()
                if item == name and spot in reach and self._closest(region, spot, destination)
            }

        def carried(name: str) -> int:  # held by a teammate no farther from the pots than this seat: on their way
            return sum(item == name and self.hops["pot"][k.regions[s]] <= self.hops["pot"][region]
                       for s, item in enumerate(k.held) if s != seat)

        soups = loose("soup", "serve")
        if soups or holding == "soup":
            return soups, "soup"
        can_pot = self.hops["pot"][region] < _UNREACHABLE
        can_dish = can_pot and self.hops["dish"][region] == 0
        soon = k.soon if k.supplied("onion") else 0  # a pot one onion short needs a dish once an onion comes
        for demand in (k.urgent, k.busy + soon):
            dishes = loose("dish", "pot")
            if (dishes or holding == "dish") and demand > carried("dish"):
                return dishes, "dish"
            if can_dish and demand > k.supplied("dish"):
                return reach & self.tile_cells[Tile.DISH_DISPENSER], "dish"
            if demand == k.urgent:
                onions = loose("onion", "pot")
                if onions and k.onions_wanted > carried("onion"):
                    return onions, "onion"
                if can_pot and self.hops["onion"][region] == 0 and k.onions_wanted > k.supplied("onion"):
                    return reach & self.tile_cells[Tile.ONION_DISPENSER], "onion"
        return set(), None

    def _closest(self, region: int, spot: Pos, kind: str) -> bool:
        hops = self.hops[kind]
        return hops[region] == min(hops[r] for r in self.counter_regions[spot]) < _UNREACHABLE

    def _deliver_or_pass(self, k: _Kitchen, region: int, kind: str) -> set[Pos]:
        """Tiles of `kind` if this region reaches them, else free counters toward a closer region.

        Where items also come the other way over those counters, a pass other than a soup leaves one free.
        """
        hops = self.hops[kind]
        if hops[region] == 0:
            return (self.tiles[region] - k.blocked) & self.tile_cells[_KINDS[kind]]
        if hops[region] == _UNREACHABLE:
            return set()
        closer = {r for r in range(len(self.tiles)) if hops[r] == hops[region] - 1}
        free = {
            spot for spot, regions in self.counter_regions.items()
            if region in regions and spot not in k.loose and spot not in k.blocked and regions & closer
        }
        back = any(self.hops[d][region] + 1 == self.hops[d][r] for d in ("pot", "serve") for r in closer)
        return free if kind == "serve" or not back or len(free) > 1 else set()

    def _drop_spots(self, k: _Kitchen, region: int) -> set[Pos]:
        """Free counters to put an item down on: this region's own ones, else shared ones but the last."""
        free = {q for q in (self.tiles[region] - k.blocked) & self.tile_cells[Tile.COUNTER] if q not in k.loose}
        private = {q for q in free if self.counter_regions[q] == {region}}
        return private or (free if len(free) > 1 else set())
