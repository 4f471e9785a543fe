"""The rule constants of a game, in one frozen config (old overcooked-ai dynamics, onion soups only)."""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any


class UnsupportedRulesError(ValueError):
    """Reference parameters this engine does not implement (new dynamics, tomatoes, other orders)."""


@dataclass(frozen=True)
class RulesConfig:
    """Constants of the game. Defaults are the project's scheme (paper appendix A.1)."""

    cook_time: int = 20
    """Steps from the 3rd onion (that step counted) until the soup is ready [steps]."""
    horizon: int = 400
    """Steps per game; the game is done when its timestep reaches this [steps]."""
    delivery_reward: int = 20
    """Sparse reward to the agent that delivers a soup."""
    onion_in_pot_reward: int = 3
    """Shaped reward to the agent that puts an onion into a pot (PLACEMENT_IN_POT_REW)."""
    soup_pickup_reward: int = 5
    """Shaped reward to the agent that takes a ready soup from a pot with a dish (SOUP_PICKUP_REWARD)."""
    dish_pickup_reward: int = 0
    """Shaped reward for a "useful" dish pickup from a dispenser (DISH_PICKUP_REWARD; 2 agents only)."""

    def to_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


_ONION_SOUP = ["onion", "onion", "onion"]
_SHAPING_KEYS = {
    "PLACEMENT_IN_POT_REW": "onion_in_pot_reward",
    "SOUP_PICKUP_REWARD": "soup_pickup_reward",
    "DISH_PICKUP_REWARD": "dish_pickup_reward",
}
_UNUSED_SHAPING = ("DISH_DISP_DISTANCE_REW", "POT_DISTANCE_REW", "SOUP_DISTANCE_REW")
_IGNORED_KEYS = {"layout_name"}


def rules_from_mdp_params(params: dict[str, Any], *, horizon: int = 400) -> RulesConfig:
    """Translate overcooked-ai `OvercookedGridworld` kwargs into a `RulesConfig`, or refuse them.

    Raises `UnsupportedRulesError` naming the first parameter this engine cannot honour.
    """
    # overcooked-ai's own defaults (BASE_REW_SHAPING_PARAMS) apply to what the params leave out.
    values: dict[str, int] = {"horizon": horizon, "dish_pickup_reward": 3}
    for key, value in params.items():
        if key in _IGNORED_KEYS:
            continue
        if key == "old_dynamics":
            if value is not True:
                raise UnsupportedRulesError("old_dynamics must be true: new dynamics (cook on interact) unsupported")
        elif key == "start_all_orders":
            orders = [sorted(order.get("ingredients", [])) for order in value]
            if orders not in ([], [_ONION_SOUP]):  # [] means every recipe counts
                raise UnsupportedRulesError(f"start_all_orders must be exactly one 3-onion order, got {orders}")
        elif key == "start_bonus_orders":
            if value:
                raise UnsupportedRulesError(f"bonus orders are not supported, got {value}")
        elif key == "rew_shaping_params":
            for name, amount in (value or {}).items():
                if name in _SHAPING_KEYS:
                    values[_SHAPING_KEYS[name]] = int(amount)
                elif name in _UNUSED_SHAPING:
                    if amount:
                        raise UnsupportedRulesError(f"distance shaping {name}={amount} is not supported")
                else:
                    raise UnsupportedRulesError(f"unknown reward shaping parameter {name!r}")
        elif key in ("cook_time", "delivery_reward"):
            values[key] = int(value)
        else:
            raise UnsupportedRulesError(f"unsupported mdp parameter {key!r}={value!r}")
    if "old_dynamics" not in params:
        raise UnsupportedRulesError("old_dynamics is not set: only old dynamics (auto-cook at 3 onions) are supported")
    return RulesConfig(**values)
