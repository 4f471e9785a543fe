"""Generalized advantage estimation, batched over any trailing dimensions."""

from __future__ import annotations

import torch


def compute_gae(
    rewards: torch.Tensor, values: torch.Tensor, next_values: torch.Tensor, dones: torch.Tensor,
    gamma: float, lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Advantages and returns for a rollout of T steps.

    Args:
        rewards: (T, ...) reward of each step.
        values: (T, ...) V(s_t).
        next_values: (...) V(s_T), the value after the last step.
        dones: (T, ...) 1.0 where the episode ended at step t: nothing is bootstrapped across it.
        gamma: discount.
        lam: GAE lambda.

    Returns:
        (advantages, returns), both (T, ...), returns = advantages + values.
    """
    advantages = torch.zeros_like(rewards)
    running = torch.zeros_like(next_values)
    following = next_values
    for t in range(rewards.shape[0] - 1, -1, -1):
        alive = 1.0 - dones[t]
        delta = rewards[t] + gamma * following * alive - values[t]
        running = delta + gamma * lam * alive * running
        advantages[t] = running
        following = values[t]
    return advantages, advantages + values
