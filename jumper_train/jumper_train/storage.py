"""Rollout buffer: one patch (T = patch_len env steps) of every one of the N envs per iteration."""
from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import torch


@dataclass
class Minibatch:
    obs: torch.Tensor
    critic_obs: torch.Tensor
    actions: torch.Tensor
    old_log_prob: torch.Tensor
    old_mean: torch.Tensor
    old_std: torch.Tensor
    old_values: torch.Tensor
    advantages: torch.Tensor
    returns: torch.Tensor
    learner_mask: torch.Tensor  # 1 where the learner acted (surrogate/entropy/KL), 0 on guide steps


class RolloutStorage:
    def __init__(self, n_steps: int, n_envs: int, obs_dim: int, critic_obs_dim: int, action_dim: int):
        self.n_steps, self.n_envs = n_steps, n_envs
        z = lambda *shape: torch.zeros(n_steps, n_envs, *shape)  # noqa: E731
        self.obs = z(obs_dim)
        self.critic_obs = z(critic_obs_dim)
        self.actions = z(action_dim)
        self.mean = z(action_dim)
        self.std = z(action_dim)
        self.log_prob = z()
        self.values = z()
        self.rewards = z()
        self.dones = z()
        self.timeout_values = z()
        self.learner_mask = z()
        self.advantages = z()
        self.returns = z()
        self.step = 0

    def clear(self) -> None:
        self.step = 0

    def add(self, *, obs, critic_obs, actions, mean, std, log_prob, values, rewards, dones, timeout_values,
            learner_mask) -> None:
        if self.step >= self.n_steps:
            raise RuntimeError(f"rollout storage is full ({self.n_steps} steps); call clear() after the update")
        t = self.step
        self.obs[t] = obs
        self.critic_obs[t] = critic_obs
        self.actions[t] = actions
        self.mean[t] = mean
        self.std[t] = std
        self.log_prob[t] = log_prob
        self.values[t] = values
        self.rewards[t] = rewards
        self.dones[t] = dones
        self.timeout_values[t] = timeout_values
        self.learner_mask[t] = learner_mask
        self.step += 1

    def minibatches(self, n_minibatches: int, n_epochs: int, generator: torch.Generator) -> Iterator[Minibatch]:
        """Every epoch shuffles all T*N samples and splits them into n_minibatches (rsl_rl's generator)."""
        if self.step != self.n_steps:
            raise RuntimeError(f"rollout storage holds {self.step} of {self.n_steps} steps")
        flat = lambda x: x.reshape(self.n_steps * self.n_envs, *x.shape[2:])  # noqa: E731
        data = [flat(x) for x in (self.obs, self.critic_obs, self.actions, self.log_prob, self.mean, self.std,
                                  self.values, self.advantages, self.returns, self.learner_mask)]
        total = self.n_steps * self.n_envs
        size = total // n_minibatches
        for _ in range(n_epochs):
            perm = torch.randperm(total, generator=generator)
            for k in range(n_minibatches):
                idx = perm[k * size:(k + 1) * size]
                yield Minibatch(*(x[idx] for x in data))
