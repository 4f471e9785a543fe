"""Team movement planning for scripted cooks: prioritized planning in space and time.

A `Planner` is built from a layout and, each step, turns every seat's position, goals and rank into the
whole team's next actions (`Planner.plan_team`). Seats are ranked by the caller's rank (`URGENT`: a soup
on its way, `BUSY`, `WAITING`, `IDLE`), then by seat; each plans the next `window` steps around the cells
and moves reserved by the plans above it, avoids the seats below it on the first step, and clears any cell
a higher plan enters a step early. When a seat is held up by one above it, two more team plans are tried
(that seat planned just above the other; or the higher seats planning around it as a wall) and the
cheapest, weighted by rank, is played; stepping back to the cell just left costs a little, so plans do not
flip. A seat with no goal keeps out of the higher plans' way. Unpredictable seats are not ranked: they are
planned around as walls, seats with no goal give them room, and they are planned last only to predict them.

The team plan is a pure function of its inputs, so every seat that computes it, as its teammates do, gets
the same one: such teams move without collisions and pass each other in rings and corridors.

Cells are indexed `y * width + x`; a reservation of `cell` at step `t` is keyed `t * cells + cell`.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from overcooked.enums import Action
from overcooked.layouts import Layout, floor_regions

Pos = tuple[int, int]
MOVES = {Action.NORTH: (0, -1), Action.SOUTH: (0, 1), Action.EAST: (1, 0), Action.WEST: (-1, 0)}
"""The movement actions and their (dx, dy)."""
URGENT, BUSY, WAITING, IDLE = range(4)  # planning ranks: a soup on its way first, idle seats last
_RANK_WEIGHT = (2.0, 1.0, 0.2, 0.1)  # what a step of a seat's time is worth, by rank, in team plan costs
_ORIENT_VECTOR = [(0, -1), (0, 1), (1, 0), (-1, 0)]
_UNREACHABLE = 10**6
_CONFLICT_COST = 30  # path cost of entering a reserved cell or move
_REVERSE_COST = 4  # path cost of stepping back to the cell left on the last step
_HELD_UP = 5  # steps a plan takes over a free path before other team plans are tried
_BLOCK_COST = 20  # path cost, per step, of a cell whose seat cannot get out of the way


class SeatState(NamedTuple):
    """What the planner needs to know of one seat.

    Attributes:
        pos: Its (x, y) cell.
        orient: The direction it faces, an index into north, south, east, west.
        came_from: The cell index it stood on one step earlier (its own cell if it did not move).
        goals: Tiles it wants to interact with (none: it only keeps out of the way).
        rank: Its planning rank, `URGENT` .. `IDLE`.
    """

    pos: Pos
    orient: int
    came_from: int
    goals: set[Pos]
    rank: int


class _Plan(NamedTuple):
    """One seat's plan: next action, cell at each step, cost, cost over a free path, seat in its way."""

    action: Action
    path: list[int]
    cost: int
    delay: int
    blocker: int | None


@dataclass
class _TeamPlan:
    """Every seat's next action and plan, the rank-weighted cost, and (seat, seat in its way) if one is held up."""

    actions: dict[int, Action]
    plans: dict[int, _Plan]
    cost: float
    held_up: tuple[int, int] | None


class Planner:
    """Plans a team's moves on one layout over the next `window` steps (see the module docstring).

    Attributes:
        width: The layout's width, to index cells as `y * width + x`.
        cells: The number of cells of the layout.
        window: Steps each seat plans ahead.
        labels: The layout's connected floor regions (`overcooked.layouts.floor_regions`).
        adj: Each floor cell's floor neighbours, itself last.
        step_action: The movement action for each cell index difference.
    """

    def __init__(self, layout: Layout, window: int = 10) -> None:
        self.window = window
        self.labels = floor_regions(layout)
        w = self.width = layout.width
        self.cells = layout.width * layout.height
        floor = {int(c) for c in np.flatnonzero(layout.is_floor)}
        self.adj = {c: [n for n in (c - w, c + w, c + 1, c - 1) if n in floor] + [c] for c in floor}
        self.step_action = {-w: Action.NORTH, w: Action.SOUTH, 1: Action.EAST, -1: Action.WEST}
        self.dist_cache: dict[tuple[int, frozenset[Pos]], list[int]] = {}

    def cell(self, pos: Pos) -> int:
        """The cell index of an (x, y) position."""
        return pos[1] * self.width + pos[0]

    def plan_team(self, seats: Sequence[SeatState], unpredictable: Collection[int] = ()) -> dict[int, Action]:
        """Next actions of all seats: the cheapest of up to three team plans.

        1. Plan in rank order. If a seat is held up by a higher seat in its way, also try: 2. the held-up
        seat planned just above that seat; 3. rank order, the higher seats planning around the held-up
        seat as if it were a wall.

        Args:
            seats: Every seat's state, by seat.
            unpredictable: Seats not expected to follow the plan: obstacles to the others, planned last
                only to predict them.

        Returns:
            Each seat's next action.
        """
        ranked = sorted((s for s in range(len(seats)) if s not in unpredictable), key=lambda s: (seats[s].rank, s))
        others = [s for s in range(len(seats)) if s in unpredictable]
        cells = [self.cell(s.pos) for s in seats]
        obstacles = {cells[s] for s in others}
        first = self._plan_all(seats, cells, ranked + others, obstacles, set())
        if first.held_up is None:
            return first.actions
        seat, above = first.held_up
        swapped = [s for s in ranked if s != seat]
        swapped.insert(swapped.index(above), seat)
        same = {s: first.plans[s] for s in ranked[:ranked.index(above)]}  # planned as before the swap
        tries = [first, self._plan_all(seats, cells, swapped + others, obstacles, set(), same)]
        if tries[1].held_up is not None or tries[1].cost >= first.cost:
            tries.append(self._plan_all(seats, cells, ranked + others, obstacles, {cells[seat]}))
        return min(tries, key=lambda team: team.cost).actions

    def _plan_all(
        self, seats: Sequence[SeatState], cells: list[int], order: list[int], obstacles: set[int],
        blocking: set[int], reuse: dict[int, _Plan] | None = None,
    ) -> _TeamPlan:
        """Every seat's plan, in `order` (taken from `reuse` where given); the seat most held up, and by whom."""
        reserved: dict[int, int] = {}
        moves: dict[int, int] = {}
        team = _TeamPlan({}, {}, 0.0, None)
        worst = _HELD_UP
        for i, seat in enumerate(order):
            plan = reuse.get(seat) if reuse else None
            if plan is None:
                first_step = dict.fromkeys([cells[s] for s in order[i + 1:]] + list(obstacles), _CONFLICT_COST)
                came_from = seats[seat].came_from
                if came_from != cells[seat]:  # turning back costs a little, so that plans do not flip
                    first_step.setdefault(came_from, _REVERSE_COST)
                avoid = dict.fromkeys(obstacles | blocking, _BLOCK_COST)
                avoid.pop(cells[seat], None)
                plan = self._plan(seats[seat], reserved, moves, first_step, avoid)
            team.actions[seat], team.plans[seat] = plan.action, plan
            self._reserve(seat, plan.path, reserved, moves)
            if cells[seat] not in obstacles:
                rank = seats[seat].rank
                team.cost += plan.cost * _RANK_WEIGHT[rank]
                if rank < WAITING and plan.delay > worst and plan.blocker is not None:
                    worst, team.held_up = plan.delay, (seat, plan.blocker)
        return team

    def _plan(
        self, seat: SeatState, reserved: dict[int, int], moves: dict[int, int], first_step: dict[int, int],
        avoid: dict[int, int],
    ) -> _Plan:
        """One seat's plan over the window, given the plans ranked above it.

        Args:
            seat: The seat's state.
            reserved: `t * cells + cell` held by higher plans, to the seat holding it.
            moves: `(t * cells + from) * cells + to` moves of higher plans between t and t + 1, to the seat.
            first_step: Extra cost of a cell on the first step: where seats ranked below (or unpredictable)
                stand, and where the seat came from.
            avoid: Cost per step of standing on a cell: where unpredictable seats, or seats that cannot get out
                of the way, stand (planned around as walls where that leaves a way).
        """
        goals = seat.goals
        x, y = seat.pos
        start, region, w, n = y * self.width + x, int(self.labels[y, x]), self.width, self.cells
        if goals:
            key = (region, frozenset(goals))
            if key not in self.dist_cache:
                if len(self.dist_cache) > 512:
                    self.dist_cache.clear()
                self.dist_cache[key] = self.distances(
                    c for c in self.adj if self.labels[c // w, c % w] == region
                    and any((c % w + dx, c // w + dy) in goals for dx, dy in MOVES.values())
                )
            dist = self.dist_cache[key]
            walls = set(avoid)
            if walls:  # plan around seats that cannot get out of the way, as if they were walls
                detour = self.distances((c for c in self.adj if dist[c] == 0 and c not in walls), walls)
                dist = detour if detour[start] < _UNREACHABLE else dist
        else:  # keep out of the higher plans' way, and give unpredictable seats room
            horizon = range(1, self.window + 1)
            crowded = {c for cell in avoid for c in self.adj[cell]}
            safe = [c for c in self.adj if c not in crowded and all(t * n + c not in reserved for t in horizon)]
            if start in safe:
                return _Plan(Action.STAY, [start] * (self.window + 1), 0, 0, None)
            dist = self.distances(safe)
        path, cost = self._search(start, dist, reserved, moves, first_step, avoid)
        delay = cost - dist[start] if goals else 0
        blocker = self._in_the_way(start, dist, reserved) if delay > _HELD_UP else None
        if path[1] != start:
            return _Plan(self.step_action[path[1] - start], path, cost, delay, blocker)
        action = Action.STAY
        if goals and dist[start] == 0:
            dx, dy = _ORIENT_VECTOR[seat.orient]
            turns = [a for a, (ax, ay) in MOVES.items() if (x + ax, y + ay) in goals]
            action = Action.INTERACT if (x + dx, y + dy) in goals else turns[0]
        return _Plan(action, path, cost, delay, blocker)

    def _in_the_way(self, start: int, dist: list[int], reserved: dict[int, int]) -> int | None:
        """The first higher seat met on a shortest path to the goal, whenever it is met."""
        n, cell = self.cells, start
        for _ in range(self.window):
            for t in range(1, self.window + 1):
                if t * n + cell in reserved:
                    return reserved[t * n + cell]
            if dist[cell] == 0:
                break
            cell = min(self.adj[cell], key=lambda c: dist[c])
        return None

    def distances(self, sources: Iterable[int], walls: set[int] | None = None) -> list[int]:
        """Steps from every floor cell to the nearest of `sources`, ignoring teammates, not through `walls`.

        Cells that cannot reach a source (and non-floor cells) get a large number (at least a million).
        """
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
        self, start: int, dist: list[int], reserved: dict[int, int], moves: dict[int, int],
        first_step: dict[int, int], avoid: dict[int, int],
    ) -> tuple[list[int], int]:
        """A* over (cell, step) to a goal cell free on the next step, or to the window's end: cells per step, cost."""
        n, window, adj, push, pop = self.cells, self.window, self.adj, heapq.heappush, heapq.heappop
        best = {start: 0}
        parent: dict[int, int] = {}
        queue = [(dist[start], dist[start], start)]
        while queue:
            f, h, key = pop(queue)
            cost = f - h
            if cost > best[key]:
                continue
            t, cell = divmod(key, n)
            if t == window or (h == 0 and key + n not in reserved):
                break
            for nxt in adj[cell]:
                to_go = dist[nxt]
                if to_go >= _UNREACHABLE:
                    continue
                nxt_key = key + n - cell + nxt
                step = cost + 1 + (_CONFLICT_COST if nxt_key in reserved else 0) + (avoid.get(nxt, 0) if avoid else 0)
                if nxt != cell:
                    if moves and (t * n + nxt) * n + cell in moves:
                        step += _CONFLICT_COST
                    if t == 0:
                        step += first_step.get(nxt, 0)
                if step < best.get(nxt_key, _UNREACHABLE):
                    best[nxt_key] = step
                    parent[nxt_key] = key
                    push(queue, (step + to_go, to_go, nxt_key))
        path = [cell]
        while key in parent:
            key = parent[key]
            path.append(key % n)
        path.reverse()
        return path + [cell] * (window + 1 - len(path)), f

    def _reserve(self, seat: int, path: list[int], reserved: dict[int, int], moves: dict[int, int]) -> None:
        """Add a planned path; its cell two steps ahead is also held one step earlier, to be cleared in time."""
        n = self.cells
        reserved.setdefault(n + path[2], seat)
        reserved.update((t * n + cell, seat) for t, cell in enumerate(path) if t > 0)
        steps = enumerate(zip(path, path[1:], strict=False))
        moves.update(((t * n + a) * n + b, seat) for t, (a, b) in steps if a != b)
