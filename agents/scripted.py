"""Scripted agents: `random`, and `greedy` (fetch onion -> pot -> dish -> soup -> serve, with hand-offs).

The greedy agent works at any seat of any layout. It divides the floor into connected regions; two
regions are linked by a counter both can reach. For each station kind (onion dispenser, pot, dish
dispenser, serving cell) it knows how many hand-offs separate every region from that kind. An item
that its holder's region cannot take to its destination goes onto a free counter shared with a region
one hand-off closer; an item lying on a counter is picked up only by the region closest to its
destination, so items flow one way and never ping-pong. It paths around teammates and breaks
deadlocks with seeded random moves.
"""

from __future__ import annotations

import heapq
from collections import deque
from typing import Any

import numpy as np

from agents.policy import History
from overcooked.enums import Action, Tile
from overcooked.layouts import Layout, floor_regions, region_tiles

Pos = tuple[int, int]
_MOVES = {Action.NORTH: (0, -1), Action.SOUTH: (0, 1), Action.EAST: (1, 0), Action.WEST: (-1, 0)}
_ORIENT_VECTOR = [(0, -1), (0, 1), (1, 0), (-1, 0)]
_KINDS = {"onion": Tile.ONION_DISPENSER, "dish": Tile.DISH_DISPENSER, "pot": Tile.POT, "serve": Tile.SERVING}
_UNREACHABLE = 10**6
_OCCUPIED_COST = 8  # path cost of a cell a teammate stands on: go around unless it is much shorter


class RandomAgent:
    """Uniformly random actions from a seeded generator."""

    def reset(self, *, layout: Layout, seat: int, n_agents: int, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, history: History) -> int:
        return int(self.rng.integers(len(Action)))


class GreedyAgent:
    """A scripted cook usable at any seat on every layout (see the module docstring)."""

    def __init__(self, random_move_prob: float = 0.3) -> None:
        self.random_move_prob = random_move_prob

    def reset(self, *, layout: Layout, seat: int, n_agents: int, seed: int) -> None:
        self.layout, self.seat = layout, seat
        self.rng = np.random.default_rng(seed)
        self.labels = floor_regions(layout)
        regions = int(self.labels.max()) + 1
        self.tiles = [region_tiles(layout, self.labels, r) for r in range(regions)]
        self.counter_regions: dict[Pos, set[int]] = {}
        for r, tiles in enumerate(self.tiles):
            for x, y in tiles:
                if layout.terrain[y, x] == Tile.COUNTER:
                    self.counter_regions.setdefault((x, y), set()).add(r)
        self.hops = {kind: self._hops(tile) for kind, tile in _KINDS.items()}
        self.last_pos: Pos | None = None
        self.still = 0

    def _hops(self, kind: Tile) -> list[int]:
        """Hand-offs from each region to the nearest region that touches a tile of `kind`."""
        hops = [_UNREACHABLE] * len(self.tiles)
        queue = deque()
        for r, tiles in enumerate(self.tiles):
            if any(self.layout.terrain[y, x] == kind for x, y in tiles):
                hops[r] = 0
                queue.append(r)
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
        me = snap["players"][self.seat]
        pos: Pos = (me["pos"][0], me["pos"][1])
        self.still = self.still + 1 if pos == self.last_pos else 0
        self.last_pos = pos
        goals = self._goals(snap, pos, me["held"]["name"] if me["held"] else None)
        if not goals:
            return int(self._random_move()) if self.still > 8 and self.rng.random() < 0.2 else int(Action.STAY)
        return int(self._navigate(snap, pos, me["orient"], goals))

    def _goals(self, snap: dict[str, Any], pos: Pos, held: str | None) -> set[Pos]:
        """The tiles this agent wants to interact with now."""
        region = int(self.labels[pos[1], pos[0]])
        reach = self.tiles[region]
        loose = {(o["pos"][0], o["pos"][1]): o["name"] for o in snap["counter_objects"]}
        pots = {(p["pos"][0], p["pos"][1]): p for p in snap["pots"] if (p["pos"][0], p["pos"][1]) in reach}
        others = [p["held"]["name"] if p["held"] else None for i, p in enumerate(snap["players"]) if i != self.seat]
        all_pots = snap["pots"]
        busy = [p for p in all_pots if p["status"] in ("cooking", "ready")]
        onions_wanted = sum(3 - p["num_onions"] for p in all_pots if p["status"] in ("empty", "idle"))
        onions_supplied = others.count("onion") + list(loose.values()).count("onion")
        dishes_supplied = others.count("dish") + list(loose.values()).count("dish")
        in_flight = onions_supplied + (held == "onion")
        # A pot with 2 onions will need a dish soon, but only once an onion is on its way.
        soon = [p for p in all_pots if p["status"] == "idle" and p["num_onions"] >= 2] if in_flight else []
        dish_demand = len(busy) + len(soon)
        if held == "soup":
            return self._deliver_or_pass(region, "serve", loose)
        if held == "onion":
            if self.hops["pot"][region] > 0:
                return self._deliver_or_pass(region, "pot", loose)
            open_pots = {q for q, p in pots.items() if p["status"] in ("empty", "idle")}
            if open_pots:
                most = max(pots[q]["num_onions"] for q in open_pots)
                return {q for q in open_pots if pots[q]["num_onions"] == most}
            if len(busy) > dishes_supplied and self.hops["dish"][region] == 0:
                return self._free_counters(reach, loose)  # put the onion down to fetch a dish
            return set(pots)
        if held == "dish":
            if self.hops["pot"][region] > 0:
                return self._deliver_or_pass(region, "pot", loose)
            ready = {q for q, p in pots.items() if p["status"] == "ready"}
            cooking = {q for q, p in pots.items() if p["status"] == "cooking"}
            if ready or cooking:
                return ready or cooking
            waiting = any(
                name == "onion" and spot in reach and self._closest(region, spot, "pot") for spot, name in loose.items()
            )
            can_fetch = self.hops["onion"][region] == 0 and not dish_demand
            if onions_wanted > 0 and (waiting or can_fetch) and (waiting or onions_wanted > onions_supplied):
                return self._free_counters(reach, loose)  # nothing to serve soon: free the hands for onions
            return {q for q, p in pots.items() if p["num_onions"] > 0} or set(pots)
        # Empty-handed: take a loose item this region is closest to delivering, else fetch what is missing.
        for spot, name in loose.items():
            if spot in reach and self._closest(region, spot, {"soup": "serve", "onion": "pot", "dish": "pot"}[name]):
                useful = (
                    name == "soup"
                    or (name == "onion" and onions_wanted > others.count("onion"))
                    or (name == "dish" and dish_demand > others.count("dish"))
                )
                if useful:
                    return {spot}
        can_pot = self.hops["pot"][region] < _UNREACHABLE
        can_dish = can_pot and self.hops["dish"][region] == 0
        if can_dish and len(busy) > dishes_supplied:
            return self._stations(reach, Tile.DISH_DISPENSER)
        if can_pot and self.hops["onion"][region] == 0 and onions_wanted > onions_supplied:
            return self._stations(reach, Tile.ONION_DISPENSER)
        if can_dish and dish_demand > dishes_supplied:
            return self._stations(reach, Tile.DISH_DISPENSER)
        return set()

    def _closest(self, region: int, spot: Pos, kind: str) -> bool:
        hops = self.hops[kind]
        best = min(hops[r] for r in self.counter_regions[spot])
        return hops[region] == best < _UNREACHABLE

    def _deliver_or_pass(self, region: int, kind: str, loose: dict[Pos, str]) -> set[Pos]:
        """Tiles of `kind` if this region reaches them, else free counters toward a closer region."""
        hops = self.hops[kind]
        if hops[region] == 0:
            return self._stations(self.tiles[region], _KINDS[kind])
        if hops[region] == _UNREACHABLE:
            return set()
        return {
            spot for spot, regions in self.counter_regions.items()
            if region in regions and spot not in loose and any(hops[r] == hops[region] - 1 for r in regions)
        }

    def _stations(self, reach: set[Pos], tile: Tile) -> set[Pos]:
        return {(x, y) for x, y in reach if self.layout.terrain[y, x] == tile}

    def _free_counters(self, reach: set[Pos], loose: dict[Pos, str]) -> set[Pos]:
        return {q for q in self._stations(reach, Tile.COUNTER) if q not in loose}

    def _navigate(self, snap: dict[str, Any], pos: Pos, orient: int, goals: set[Pos]) -> Action:
        """Walk to a floor cell next to a goal tile, face it, interact."""
        for goal in goals:
            if (goal[0] - pos[0], goal[1] - pos[1]) == _ORIENT_VECTOR[orient]:
                return Action.INTERACT
        for action, (dx, dy) in _MOVES.items():
            if (pos[0] + dx, pos[1] + dy) in goals:
                return action  # turn in place towards the adjacent goal
        if self.still > 2 and self.rng.random() < self.random_move_prob:
            return self._random_move()
        others = {(p["pos"][0], p["pos"][1]) for i, p in enumerate(snap["players"]) if i != self.seat}
        first = self._first_step(pos, goals, others)
        return first if first is not None else Action.STAY

    def _first_step(self, start: Pos, goals: set[Pos], occupied: set[Pos]) -> Action | None:
        """First move of a cheapest path to a cell adjacent to a goal; a teammate's cell costs extra."""
        terrain = self.layout.terrain
        best: dict[Pos, int] = {start: 0}
        queue: list[tuple[int, int, Pos, Action | None]] = [(0, 0, start, None)]
        order = 0
        while queue:
            cost, _, cell, first = heapq.heappop(queue)
            if cost > best.get(cell, cost):
                continue
            if cell != start and any((cell[0] + dx, cell[1] + dy) in goals for dx, dy in _MOVES.values()):
                return first
            for action, (dx, dy) in _MOVES.items():
                nxt = (cell[0] + dx, cell[1] + dy)
                if terrain[nxt[1], nxt[0]] != Tile.FLOOR:
                    continue
                step_cost = cost + (_OCCUPIED_COST if nxt in occupied else 1)
                if step_cost < best.get(nxt, _UNREACHABLE):
                    best[nxt] = step_cost
                    order += 1
                    heapq.heappush(queue, (step_cost, order, nxt, first if first is not None else action))
        return None

    def _random_move(self) -> Action:
        return Action(int(self.rng.integers(4)))
