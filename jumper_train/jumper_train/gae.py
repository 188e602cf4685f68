"""Generalised advantage estimation with time-out bootstrapping (a free function, tested against hand values)."""
from __future__ import annotations

import torch


def compute_gae(
    rewards: torch.Tensor,
    values: torch.Tensor,
    dones: torch.Tensor,
    timeout_values: torch.Tensor,
    last_values: torch.Tensor,
    gamma: float,
    lam: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Advantages and returns for a (T, N) patch of N envs.

    rewards[t]        r_t received for the transition s_t -> s_{t+1}
    values[t]         V(s_t)
    dones[t]          1 where the episode ended at step t (terminated or timed out); the env was reset and
                      values[t+1] belongs to a new episode
    timeout_values[t] V(s_{t+1}^terminal) where the episode was cut by the time limit, else 0. A time-out is not a
                      real end of the task, so the value of the state it stopped in is bootstrapped (rsl_rl adds
                      gamma * V to the reward; we use the value of the true final state instead of V(s_t)).
    last_values       V(s_T), the state after the patch

        delta_t = r_t + gamma * timeout_values[t] + gamma * (1 - done_t) * V(s_{t+1}) - V(s_t)
        A_t     = delta_t + gamma * lam * (1 - done_t) * A_{t+1},    returns = A + V
    """
    n_steps = rewards.shape[0]
    advantages = torch.zeros_like(rewards)
    next_adv = torch.zeros_like(last_values)
    next_values = last_values
    for t in reversed(range(n_steps)):
        not_done = 1.0 - dones[t].to(rewards.dtype)
        delta = rewards[t] + gamma * timeout_values[t] + gamma * not_done * next_values - values[t]
        next_adv = delta + gamma * lam * not_done * next_adv
        advantages[t] = next_adv
        next_values = values[t]
    return advantages, advantages + values
