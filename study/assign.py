"""Counterbalancing of partner order, pure and seeded.

Each unit (a participant in `1h1a`, a team in `2h1a`) takes a *slot* 0, 1, 2, ...; slot k plays order
`orders[k % len(orders)]` of a seeded shuffle of all k! orders. A new unit takes the lowest slot no live
unit holds, so a unit that dropped out frees its order for the next one (backfill). With slots 0..n-1
held, the counts of any two orders differ by at most one, and over each complete cycle every partner
holds every position equally often.

Examples:
    >>> orders = partner_orders(("MEP", "GAMMA", "IBTS"), seed=0, condition="1h1a")
    >>> len(orders), next_slot([0, 1, 3])
    (6, 2)
"""

from __future__ import annotations

import itertools
import random
import secrets
from collections.abc import Iterable

CODE_ALPHABET = "ABCDEFGHJKLMNPQRSTUVWXYZ23456789"
"""Participant codes avoid look-alike characters (0/O, 1/I)."""


def partner_orders(labels: tuple[str, ...], *, seed: int, condition: str) -> list[tuple[str, ...]]:
    """Every order of `labels`, shuffled by (seed, condition): the cycle slots walk through."""
    orders = list(itertools.permutations(labels))
    random.Random(f"{seed}:{condition}").shuffle(orders)
    return orders


def next_slot(held: Iterable[int]) -> int:
    """The lowest slot that no live unit holds (the backfill rule)."""
    taken = set(held)
    return next(slot for slot in itertools.count() if slot not in taken)


def order_for_slot(orders: list[tuple[str, ...]], slot: int) -> tuple[str, ...]:
    return orders[slot % len(orders)]


def shown_names(order: tuple[str, ...]) -> dict[str, str]:
    """What the participants call each partner: by block position, so names never reveal the method."""
    return {label: f"Partner {chr(ord('A') + i)}" for i, label in enumerate(order)}


def new_code(length: int = 8) -> str:
    """A pseudonymous participant code."""
    return "".join(secrets.choice(CODE_ALPHABET) for _ in range(length))
