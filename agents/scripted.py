"""Scripted agents: `random`, and `greedy` (fetch onion -> pot -> dish -> soup -> serve, with hand-offs).

The greedy agent works at any seat of any layout. It divides the floor into connected regions; two
regions are linked by a counter both can reach. For each station kind (onion dispenser, pot, dish
dispenser, serving cell) it knows how many hand-offs separate every region from that kind. An item
that its holder's region cannot take to its destination goes onto a free counter shared with a region
one hand-off closer (one counter of each hand-off stays free for the way back, except for a soup); an
item lying on a counter is picked up only by the region closest to its destination, so items flow one
way and never ping-pong. What a seat wants is a pure function of the snapshot, so every greedy seat can
work out what every other one wants.

Navigation is prioritized planning in space and time: seats are ranked (busy before waiting before
idle, then by seat), and each plans a path over the next `window` steps that keeps out of the cells and
moves reserved by the plans ranked above it; a seat ranked below is only avoided on the first step, and
must clear any cell a higher plan enters one step before it is entered. Every seat computes the plans
ranked above its own, exactly as their owners do, so a team of greedy agents moves without collisions
and agrees on a direction in rings. A teammate whose actions keep differing from its predicted plan
(a person, or a random agent) is left out of the ranking and treated as an obstacle. A seat that has
not moved for a while short of its goal tries seeded random moves.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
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
_CONFLICT_COST = 6  # path cost of entering a reserved cell or move: take a detour unless it is much longer
_BLOCK_COST = 20  # path cost, per step, of a cell whose seat cannot get out of the way
_OBSTACLE_COST = 2  # path cost, per step, of standing where an unpredictable teammate stands
_DISTRUST = 6  # a teammate who did not do as predicted this often in the last 10 steps is treated as an obstacle
_DISH_LEAD = 8  # steps before a soup is ready when fetching its dish comes before loading onions
_STUCK_STEPS = 4  # steps without moving, short of the goal, before random moves are tried
_URGENT, _BUSY, _WAITING, _IDLE = range(4)  # planning ranks: a soup on its way first, idle seats last


class RandomAgent:
    """Uniformly random actions from a seeded generator."""

    def reset(self, *, layout: Layout, seat: int, n_agents: int, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, history: History) -> int:
        return int(self.rng.integers(len(Action)))


@dataclass(frozen=True)
class _Kitchen:
    """What every seat's decision reads from one snapshot."""

    held: list[str | None]
    regions: list[int]
    loose: dict[Pos, str]
    pots: dict[Pos, dict[str, Any]]
    onions_wanted: int
    """Onions the pots that are not full still take."""
    busy: int
    """Pots cooking or ready: each needs a dish."""
    urgent: int
    """Pots ready or about to be: each needs a dish now."""
    soon: int
    """Pots one onion short of cooking: each will need a dish."""

    def carried(self, name: str, but: int) -> int:
        """Items `name` held by seats other than `but`."""
        return sum(item == name for seat, item in enumerate(self.held) if seat != but)

    def supplied(self, name: str) -> int:
        """Items `name` held by any seat or lying on a counter."""
        return self.held.count(name) + list(self.loose.values()).count(name)


class GreedyAgent:
    """A scripted cook usable at any seat on every layout (see the module docstring)."""

    def __init__(self, random_move_prob: float = 0.3, window: int = 10) -> None:
        self.random_move_prob = random_move_prob
        self.window = window

    def reset(self, *, layout: Layout, seat: int, n_agents: int, seed: int) -> None:
        self.layout, self.seat, self.n_agents = layout, seat, n_agents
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
        w = self.width = layout.width
        self.cells = layout.width * layout.height
        floor = {int(c) for c in np.flatnonzero(layout.is_floor)}
        self.adj = {c: [n for n in (c - w, c + w, c + 1, c - 1) if n in floor] + [c] for c in floor}
        self.step_action = {-w: Action.NORTH, w: Action.SOUTH, 1: Action.EAST, -1: Action.WEST}
        self.dist_cache: dict[tuple[int, frozenset[Pos]], list[int]] = {}
        self.misses = [deque[bool](maxlen=10) for _ in range(n_agents)]
        self.predicted: dict[int, int] = {}
        self.last_pos: Pos | None = None
        self.still = 0

    def _hops(self, kind: Tile) -> list[int]:
        """Hand-offs from each region to the nearest region that touches a tile of `kind`."""
        hops = [_UNREACHABLE] * len(self.tiles)
        queue: deque[int] = deque()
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
        if history.actions:
            for seat, action in self.predicted.items():
                self.misses[seat].append(history.actions[-1][seat] != action)
        kitchen = self._kitchen(snap)
        players = snap["players"]
        cells = [p["pos"][1] * self.width + p["pos"][0] for p in players]
        wants = {s: self._goals(kitchen, s) for s in range(self.n_agents)}
        trusted = [s for s in range(self.n_agents) if s == self.seat or sum(self.misses[s]) < _DISTRUST]
        ranked = sorted(trusted, key=lambda s: (wants[s][1], s))
        actions = self._coordinate(players, ranked, [s for s in wants if s not in trusted], wants)
        self.predicted = {seat: int(action) for seat, action in actions.items() if seat != self.seat}
        action = actions[self.seat]
        pos: Pos = (players[self.seat]["pos"][0], players[self.seat]["pos"][1])
        waiting = action in (Action.STAY, *_MOVES) and bool(wants[self.seat][0])
        self.still = self.still + 1 if pos == self.last_pos and waiting else 0
        self.last_pos = pos
        if self.still > _STUCK_STEPS and self.rng.random() < self.random_move_prob:
            return int(self._random_move(cells[self.seat], set(cells)))
        return int(action)

    def _coordinate(
        self, players: list[dict[str, Any]], ranked: list[int], others: list[int],
        wants: dict[int, tuple[set[Pos], int]],
    ) -> dict[int, Action]:
        """Next actions of all seats, from the first of these plans in which no ranked seat clashes.

        The `others` (unpredictable seats) are obstacles to the ranked ones, and planned last only to
        predict them.

        1. Plan in rank order. 2. If a seat cannot keep out of a higher plan's way, plan it just above
        that seat. 3. Else plan in rank order again, the higher plans avoiding the clashing seat's cell.
        Failing all, the plan with the fewest clashing seats.
        """
        cells = [p["pos"][1] * self.width + p["pos"][0] for p in players]
        obstacles = {cells[s] for s in others}
        actions, clashes = self._plan_all(players, ranked + others, wants, obstacles, set())
        if not clashes:
            return actions
        seat, above = clashes[0]
        swapped = [s for s in ranked if s != seat]
        swapped.insert(swapped.index(above), seat)
        tries = [(actions, clashes)]
        tries.append(self._plan_all(players, swapped + others, wants, obstacles, set()))
        if tries[-1][1]:
            tries.append(self._plan_all(players, ranked + others, wants, obstacles, {cells[seat]}))
        return min(tries, key=lambda attempt: len(attempt[1]))[0]

    def _plan_all(
        self, players: list[dict[str, Any]], order: list[int], wants: dict[int, tuple[set[Pos], int]],
        obstacles: set[int], blocking: set[int],
    ) -> tuple[dict[int, Action], list[tuple[int, int]]]:
        """Every seat's next action, planned in `order`, and (seat, the higher seat it runs into) per clash."""
        cells = [p["pos"][1] * self.width + p["pos"][0] for p in players]
        reserved: dict[int, int] = {}
        moves: dict[int, int] = {}
        actions: dict[int, Action] = {}
        clashes: list[tuple[int, int]] = []
        for rank, seat in enumerate(order):
            below = {cells[s] for s in order[rank + 1:]} | obstacles
            avoid = dict.fromkeys(obstacles, _OBSTACLE_COST) | dict.fromkeys(blocking, _BLOCK_COST)
            avoid.pop(cells[seat], None)
            action, path = self._plan(players[seat], wants[seat][0], reserved, moves, below, avoid)
            above = self._clash(path, reserved, moves)
            if above is not None and cells[seat] not in obstacles:
                clashes.append((seat, above))
            actions[seat] = action
            self._reserve(seat, path, reserved, moves)
        return actions, clashes

    def _kitchen(self, snap: dict[str, Any]) -> _Kitchen:
        players = snap["players"]
        open_pots = [p for p in snap["pots"] if p["status"] in ("empty", "idle")]
        return _Kitchen(
            held=[p["held"]["name"] if p["held"] else None for p in players],
            regions=[int(self.labels[p["pos"][1], p["pos"][0]]) for p in players],
            loose={(o["pos"][0], o["pos"][1]): o["name"] for o in snap["counter_objects"]},
            pots={(p["pos"][0], p["pos"][1]): p for p in snap["pots"]},
            onions_wanted=sum(3 - p["num_onions"] for p in open_pots),
            busy=sum(p["status"] in ("cooking", "ready") for p in snap["pots"]),
            urgent=sum(p["status"] == "ready" or (p["cook_time_remaining"] or 99) <= _DISH_LEAD for p in snap["pots"]),
            soon=sum(p["num_onions"] == 2 for p in open_pots),
        )

    def _goals(self, k: _Kitchen, seat: int) -> tuple[set[Pos], int]:
        """The tiles `seat` wants to interact with now, and its rank (`_URGENT` .. `_IDLE`)."""
        held, region = k.held[seat], k.regions[seat]
        if held == "soup":
            goals = self._deliver_or_pass(region, "serve", k.loose)
            return goals, _URGENT if goals else _IDLE
        if held is not None and self.hops["pot"][region] > 0:
            goals = self._deliver_or_pass(region, "pot", k.loose)
            return goals, _BUSY if goals else _IDLE
        pots = {q: p for q, p in k.pots.items() if q in self.tiles[region]}
        if held == "onion":
            open_pots = {q: p["num_onions"] for q, p in pots.items() if p["status"] in ("empty", "idle")}
            if open_pots:
                most = max(open_pots.values())
                return {q for q, n in open_pots.items() if n == most}, _BUSY
            if k.urgent > k.supplied("dish") and self.hops["dish"][region] == 0:
                return self._drop_spots(region, k.loose), _BUSY  # put the onion down to fetch a dish
            return set(pots), _WAITING
        if held == "dish":
            ready = {q for q, p in pots.items() if p["status"] == "ready"}
            if ready:
                return ready, _URGENT
            if self._empty_handed_goals(k, seat, holding="dish")[1] in ("onion", "soup"):
                return self._drop_spots(region, k.loose), _BUSY  # no soup is due: free the hands
            cooking = {q for q, p in pots.items() if p["status"] == "cooking"}
            return cooking or {q for q, p in pots.items() if p["num_onions"] > 0} or set(pots), _WAITING
        goals = self._empty_handed_goals(k, seat)[0]
        return goals, _BUSY if goals else _IDLE

    def _empty_handed_goals(self, k: _Kitchen, seat: int, holding: str | None = None) -> tuple[set[Pos], str | None]:
        """What `seat` fetches with empty hands, and its kind; `holding`: an item it holds, as if put down nearby.

        Order: a soup to serve; a dish for a soup that is due; onions for the pots; a dish for a later soup.
        """
        region = k.regions[seat]
        reach = self.tiles[region]

        def loose(name: str, destination: str) -> set[Pos]:
            return {
                spot for spot, item in k.loose.items()
                if item == name and spot in reach and self._closest(region, spot, destination)
            }

        soups = loose("soup", "serve")
        if soups or holding == "soup":
            return soups, "soup"
        can_pot = self.hops["pot"][region] < _UNREACHABLE
        can_dish = can_pot and self.hops["dish"][region] == 0
        soon = k.soon if k.supplied("onion") else 0  # a pot one onion short needs a dish once an onion comes
        for demand in (k.urgent, k.busy + soon):
            dishes = loose("dish", "pot")
            if (dishes or holding == "dish") and demand > k.carried("dish", seat):
                return dishes, "dish"
            if can_dish and demand > k.supplied("dish"):
                return self._stations(reach, Tile.DISH_DISPENSER), "dish"
            if demand == k.urgent:
                onions = loose("onion", "pot")
                if onions and k.onions_wanted > k.carried("onion", seat):
                    return onions, "onion"
                if can_pot and self.hops["onion"][region] == 0 and k.onions_wanted > k.supplied("onion"):
                    return self._stations(reach, Tile.ONION_DISPENSER), "onion"
        return set(), None

    def _closest(self, region: int, spot: Pos, kind: str) -> bool:
        hops = self.hops[kind]
        best = min(hops[r] for r in self.counter_regions[spot])
        return hops[region] == best < _UNREACHABLE

    def _deliver_or_pass(self, region: int, kind: str, loose: dict[Pos, str]) -> set[Pos]:
        """Tiles of `kind` if this region reaches them, else free counters toward a closer region.

        Where items also come the other way over those counters, a pass other than a soup leaves one free.
        """
        hops = self.hops[kind]
        if hops[region] == 0:
            return self._stations(self.tiles[region], _KINDS[kind])
        if hops[region] == _UNREACHABLE:
            return set()
        closer = {r for r in range(len(self.tiles)) if hops[r] == hops[region] - 1}
        free = {
            spot for spot, regions in self.counter_regions.items()
            if region in regions and spot not in loose and regions & closer
        }
        back = any(self.hops[d][region] + 1 == self.hops[d][r] for d in ("pot", "serve") for r in closer)
        return free if kind == "serve" or not back or len(free) > 1 else set()

    def _drop_spots(self, region: int, loose: dict[Pos, str]) -> set[Pos]:
        """Free counters to put an item down on: this region's own ones, else shared ones but the last."""
        free = {q for q in self._stations(self.tiles[region], Tile.COUNTER) if q not in loose}
        private = {q for q in free if self.counter_regions[q] == {region}}
        return private or (free if len(free) > 1 else set())

    def _stations(self, reach: set[Pos], tile: Tile) -> set[Pos]:
        return {(x, y) for x, y in reach if self.layout.terrain[y, x] == tile}

    def _plan(
        self, player: dict[str, Any], goals: set[Pos], reserved: dict[int, int], moves: dict[int, int],
        below: set[int], avoid: dict[int, int],
    ) -> tuple[Action, list[int]]:
        """One seat's next action and its cells over the window, given the plans ranked above it.

        Args:
            player: The seat's snapshot entry.
            goals: Tiles it wants to interact with (none: it only keeps out of the way).
            reserved: `t * cells + cell` held by higher plans, to the seat holding it.
            moves: `(t * cells + from) * cells + to` moves of higher plans between t and t + 1, to the seat.
            below: Cells of seats ranked below (or unpredictable), avoided on the first step.
            avoid: Cost per step of standing on a cell: where unpredictable seats or blocked seats stand.
        """
        x, y = player["pos"]
        start, region = y * self.width + x, int(self.labels[y, x])
        if goals:
            key = (region, frozenset(goals))
            if key not in self.dist_cache:
                if len(self.dist_cache) > 512:
                    self.dist_cache.clear()
                self.dist_cache[key] = self._distances(
                    c for c in self.adj if self.labels[c // self.width, c % self.width] == region
                    and any((c % self.width + dx, c // self.width + dy) in goals for dx, dy in _MOVES.values())
                )
            dist = self.dist_cache[key]
            walls = {c for c, cost in avoid.items() if cost >= _BLOCK_COST}
            if walls:  # plan around a seat that cannot get out of the way, as if it were a wall
                detour = self._distances((c for c in self.adj if dist[c] == 0 and c not in walls), walls)
                dist = detour if detour[start] < _UNREACHABLE else dist
        else:
            horizon = range(1, self.window + 1)
            if all(t * self.cells + start not in reserved for t in horizon):
                return Action.STAY, [start] * (self.window + 1)
            dist = self._distances(c for c in self.adj if all(t * self.cells + c not in reserved for t in horizon))
        path = self._search(start, dist, reserved, moves, below, avoid)
        if path[1] != start:
            return self.step_action[path[1] - start], path
        if goals and dist[start] == 0:
            for goal in goals:
                if (goal[0] - x, goal[1] - y) == _ORIENT_VECTOR[player["orient"]]:
                    return Action.INTERACT, path
            return next(a for a, (dx, dy) in _MOVES.items() if (x + dx, y + dy) in goals), path  # turn to it
        return Action.STAY, path

    def _distances(self, sources: Iterable[int], walls: set[int] | None = None) -> list[int]:
        """Steps from every floor cell to the nearest of `sources`, ignoring teammates, not through `walls`."""
        dist = [_UNREACHABLE] * self.cells
        queue = deque(sources)
        for cell in queue:
            dist[cell] = 0
        while queue:
            cell = queue.popleft()
            for nxt in self.adj[cell]:
                if dist[nxt] == _UNREACHABLE and not (walls and nxt in walls):
                    dist[nxt] = dist[cell] + 1
                    queue.append(nxt)
        return dist

    def _search(
        self, start: int, dist: list[int], reserved: dict[int, int], moves: dict[int, int], below: set[int],
        avoid: dict[int, int],
    ) -> list[int]:
        """A* over (cell, step) to a goal cell free on the next step, or to the window's end; the cells per step."""
        n, window = self.cells, self.window
        best = {start: 0}
        parent: dict[int, int] = {}
        queue = [(dist[start], dist[start], start)]
        while queue:
            f, h, key = heapq.heappop(queue)
            t, cell = divmod(key, n)
            cost = f - h
            if cost > best[key]:
                continue
            if t == window or (h == 0 and (t + 1) * n + cell not in reserved):
                break
            for nxt in self.adj[cell]:
                if dist[nxt] >= _UNREACHABLE:
                    continue
                nxt_key = key + n - cell + nxt
                step = 1 + (_CONFLICT_COST if nxt_key in reserved else 0)
                if nxt != cell and ((t * n + nxt) * n + cell in moves or (t == 0 and nxt in below)):
                    step += _CONFLICT_COST
                step += avoid.get(nxt, 0)
                if cost + step < best.get(nxt_key, _UNREACHABLE):
                    best[nxt_key] = cost + step
                    parent[nxt_key] = key
                    heapq.heappush(queue, (cost + step + dist[nxt], dist[nxt], nxt_key))
        path = [cell]
        while key in parent:
            key = parent[key]
            path.append(key % n)
        path.reverse()
        return path + [cell] * (window + 1 - len(path))

    def _clash(self, path: list[int], reserved: dict[int, int], moves: dict[int, int]) -> int | None:
        """The higher seat whose reserved cell or move a path runs into first, if any."""
        n = self.cells
        for t, (a, b) in enumerate(zip(path, path[1:], strict=False)):
            owner = reserved.get((t + 1) * n + b)
            if owner is None and a != b:
                owner = moves.get((t * n + b) * n + a)
            if owner is not None:
                return owner
        return None

    def _reserve(self, seat: int, path: list[int], reserved: dict[int, int], moves: dict[int, int]) -> None:
        """Add a planned path; its cell two steps ahead is also held one step earlier, to be cleared in time."""
        n = self.cells
        reserved.setdefault(n + path[2], seat)
        reserved.update((t * n + cell, seat) for t, cell in enumerate(path) if t > 0)
        steps = enumerate(zip(path, path[1:], strict=False))
        moves.update(((t * n + a) * n + b, seat) for t, (a, b) in steps if a != b)

    def _random_move(self, cell: int, occupied: set[int]) -> Action:
        """A seeded random step into a free floor cell (STAY if there is none)."""
        free = [nxt for nxt in self.adj[cell] if nxt != cell and nxt not in occupied]
        if not free:
            return Action.STAY
        return self.step_action[free[int(self.rng.integers(len(free)))] - cell]
