"""Actor and critic MLPs ([512, 256, 128] ELU as IsaacLab's Go2 config), each behind its own observation normaliser.

The critic may see privileged observations (a longer vector); the actor sees exactly the contract observation that
the controller builds, so `ActorCritic.policy_module()` is what gets exported.
"""
from __future__ import annotations

import dataclasses

import torch
from torch import nn
from torch.distributions import Normal

from .normalizer import EmpiricalNormalizer

_ACTIVATIONS = {"elu": nn.ELU, "relu": nn.ReLU, "tanh": nn.Tanh}


@dataclasses.dataclass(frozen=True)
class NetworkConfig:
    actor_hidden: tuple[int, ...] = (512, 256, 128)
    critic_hidden: tuple[int, ...] = (512, 256, 128)
    activation: str = "elu"
    # rsl_rl's default; the std is a free parameter (state independent), learnt by the surrogate only.
    init_noise_std: float = 1.0

    def __post_init__(self):
        if self.activation not in _ACTIVATIONS:
            raise ValueError(f"network.activation {self.activation!r} not in {sorted(_ACTIVATIONS)}")
        if self.init_noise_std <= 0:
            raise ValueError("network.init_noise_std must be > 0")


def mlp(n_in: int, hidden: tuple[int, ...], n_out: int, activation: str) -> nn.Sequential:
    layers: list[nn.Module] = []
    last = n_in
    for h in hidden:
        layers += [nn.Linear(last, h), _ACTIVATIONS[activation]()]
        last = h
    layers.append(nn.Linear(last, n_out))
    return nn.Sequential(*layers)


class PolicyModule(nn.Module):
    """normaliser -> actor MLP -> mean action: the deterministic policy that is exported and used as a guide."""

    def __init__(self, normalizer: EmpiricalNormalizer, actor: nn.Sequential):
        super().__init__()
        self.normalizer = normalizer
        self.actor = actor

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.actor(self.normalizer(obs))


@torch.no_grad()
def average_actor(average: PolicyModule, current: PolicyModule, decay: float) -> None:
    """Exponential moving average of the actor's weights (Polyak averaging), in place:
    average <- decay * average + (1 - decay) * current. The normaliser is copied, not averaged: its statistics move
    slowly late in a run, and they are the ones the current weights were trained against."""
    for avg, cur in zip(average.actor.parameters(), current.actor.parameters(), strict=True):
        avg.lerp_(cur, 1.0 - decay)
    average.normalizer.load_state_dict(current.normalizer.state_dict())


class ActorCritic(nn.Module):
    def __init__(self, obs_dim: int, critic_obs_dim: int, action_dim: int, cfg: NetworkConfig):
        super().__init__()
        self.obs_dim, self.critic_obs_dim, self.action_dim = obs_dim, critic_obs_dim, action_dim
        self.actor_normalizer = EmpiricalNormalizer(obs_dim)
        self.critic_normalizer = EmpiricalNormalizer(critic_obs_dim)
        self.actor = mlp(obs_dim, cfg.actor_hidden, action_dim, cfg.activation)
        self.critic = mlp(critic_obs_dim, cfg.critic_hidden, 1, cfg.activation)
        self.log_std = nn.Parameter(torch.full((action_dim,), float(torch.log(torch.tensor(cfg.init_noise_std)))))

    def policy_module(self) -> PolicyModule:
        return PolicyModule(self.actor_normalizer, self.actor)

    def action_mean(self, obs: torch.Tensor) -> torch.Tensor:
        return self.actor(self.actor_normalizer(obs))

    def distribution(self, obs: torch.Tensor) -> Normal:
        mean = self.action_mean(obs)
        return Normal(mean, self.log_std.exp().expand_as(mean))

    def value(self, critic_obs: torch.Tensor) -> torch.Tensor:
        return self.critic(self.critic_normalizer(critic_obs)).squeeze(-1)

    @torch.no_grad()
    def update_normalizers(self, obs: torch.Tensor, critic_obs: torch.Tensor) -> None:
        self.actor_normalizer.update(obs)
        self.critic_normalizer.update(critic_obs)
