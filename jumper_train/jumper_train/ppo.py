"""PPO with rsl_rl's semantics, plus per-sample learner masks for jump-start guide steps.

Guide actions are off-policy for the learner (they come from a different, frozen policy), so their importance
ratios are meaningless: guide-step samples are excluded from the clipped surrogate, the entropy bonus, the KL
estimate and the advantage statistics. Their returns are still real returns of the mixed policy's states, so the
critic may learn from them (`critic_on_guide_steps`).

Ours, not the paper's: `guide_imitation_coef` > 0 adds a behaviour-cloning term on the guide-step samples, the
mean squared difference (per action dim) between the learner's action mean and the guide's executed action. Plain
JumpER trains the actor only on its own steps, so the first steps of an episode (the guide's start) reach the actor
only as the guide's window shrinks onto them; the stage-2 run lost a start made of a few large, precise kicks that
way (models/policies/stage2, card). Cloning them while the guide still does them hands the start over with it.
"""
from __future__ import annotations

import dataclasses

import torch
from torch import nn
from torch.distributions import Normal

from .networks import ActorCritic
from .storage import RolloutStorage


@dataclasses.dataclass(frozen=True)
class PPOConfig:
    n_epochs: int = 5
    n_minibatches: int = 4
    clip: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_coef: float = 1.0
    clipped_value_loss: bool = True
    entropy_coef: float = 0.01
    learning_rate: float = 1e-3
    schedule: str = "adaptive"  # "adaptive" (KL-driven, rsl_rl) or "fixed"
    desired_kl: float = 0.01
    lr_min: float = 1e-5
    lr_max: float = 1e-2
    max_grad_norm: float = 1.0
    normalize_advantages: bool = True
    critic_on_guide_steps: bool = True
    guide_imitation_coef: float = 0.0  # behaviour cloning on guide steps (module docstring); 0 = the paper's JumpER
    # Run the update's matrix products in bfloat16 (CPU autocast; AMX/AVX512-BF16 make it ~1.7x faster here).
    # Off by default: it keeps rsl_rl's fp32 numerics. On, the new-policy means carry ~0.4 % relative error, i.e.
    # importance ratios of 1 +- ~0.01 at the first epoch, well inside the 0.2 clip. Only on a CPU with native
    # bfloat16 products (native_bf16_cpu): elsewhere it is emulated, and the update ran 8x slower (an AMD EPYC
    # with AVX2 only, session 12: 15-17 s instead of 1.9 s per update), so there the update stays in fp32.
    bf16_autocast: bool = False

    def __post_init__(self):
        if self.schedule not in ("adaptive", "fixed"):
            raise ValueError(f"ppo.schedule {self.schedule!r} must be 'adaptive' or 'fixed'")
        if self.n_epochs < 1 or self.n_minibatches < 1:
            raise ValueError("ppo.n_epochs and ppo.n_minibatches must be >= 1")
        if not 0 < self.gamma <= 1 or not 0 <= self.lam <= 1:
            raise ValueError("ppo.gamma must be in (0, 1] and ppo.lam in [0, 1]")
        if self.guide_imitation_coef < 0.0:
            raise ValueError(f"ppo.guide_imitation_coef must be >= 0, got {self.guide_imitation_coef}")


def native_bf16_cpu(cpuinfo: str | None = None) -> bool:
    """Whether this CPU multiplies bfloat16 natively (x86 AMX-BF16 or AVX512-BF16 in /proc/cpuinfo's flags)."""
    if cpuinfo is None:
        try:
            with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
                cpuinfo = f.read()
        except OSError:  # not Linux: no way to tell, keep fp32
            return False
    for line in cpuinfo.splitlines():
        if line.startswith("flags"):
            flags = set(line.partition(":")[2].split())
            return bool(flags & {"amx_bf16", "avx512_bf16"})
    return False


def masked_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    return (x * mask).sum() / mask.sum().clamp(min=1.0)


def gaussian_kl(mean_old, std_old, mean_new, std_new) -> torch.Tensor:
    """KL(old || new) of diagonal Gaussians, summed over action dims, per sample."""
    return torch.sum(torch.log(std_new / std_old)
                     + (std_old.square() + (mean_old - mean_new).square()) / (2.0 * std_new.square()) - 0.5, dim=-1)


class PPO:
    def __init__(self, policy: ActorCritic, cfg: PPOConfig):
        self.policy = policy
        self.cfg = cfg
        self.bf16 = cfg.bf16_autocast and native_bf16_cpu()
        if cfg.bf16_autocast and not self.bf16:
            print("ppo: bf16_autocast asked for, but this CPU has no native bfloat16 (amx_bf16 / avx512_bf16): "
                  "the update runs in fp32")
        self.learning_rate = cfg.learning_rate
        # fused Adam: one kernel for all parameters, ~10 % off a CPU update (bench/bench_train.py)
        self.optimizer = torch.optim.Adam(policy.parameters(), lr=cfg.learning_rate, fused=True)

    def normalize_advantages(self, storage: RolloutStorage) -> None:
        """Normalise with learner-sample statistics only: guide steps take no part in the surrogate."""
        if not self.cfg.normalize_advantages:
            return
        mask = storage.learner_mask
        n = mask.sum()
        if n < 2:
            return
        mean = (storage.advantages * mask).sum() / n
        var = ((storage.advantages - mean).square() * mask).sum() / (n - 1)
        storage.advantages.sub_(mean).div_(var.sqrt() + 1e-8)

    def update(self, storage: RolloutStorage, generator: torch.Generator) -> dict[str, float]:
        cfg = self.cfg
        self.normalize_advantages(storage)
        sums = {"loss/surrogate": 0.0, "loss/value": 0.0, "loss/entropy": 0.0, "loss/kl": 0.0,
                "train/learning_rate_mean": 0.0}
        if cfg.guide_imitation_coef > 0.0:
            sums["loss/guide_imitation"] = 0.0
        n_updates = 0
        for mb in storage.minibatches(cfg.n_minibatches, cfg.n_epochs, generator):
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=self.bf16):
                mean = self.policy.action_mean(mb.obs)
                values = self.policy.value(mb.critic_obs)
            mean, values = mean.float(), values.float()  # distribution, ratios and losses in fp32
            dist = Normal(mean, self.policy.log_std.exp().expand_as(mean))
            log_prob = dist.log_prob(mb.actions).sum(-1)
            entropy = dist.entropy().sum(-1)
            mask = mb.learner_mask
            new_mean, new_std = dist.mean, dist.stddev

            with torch.no_grad():
                kl = masked_mean(gaussian_kl(mb.old_mean, mb.old_std, new_mean, new_std), mask)
            if cfg.schedule == "adaptive" and mask.sum() > 0:
                if kl > 2.0 * cfg.desired_kl:
                    self.learning_rate = max(cfg.lr_min, self.learning_rate / 1.5)
                elif 0.0 < kl < 0.5 * cfg.desired_kl:
                    self.learning_rate = min(cfg.lr_max, self.learning_rate * 1.5)
                for group in self.optimizer.param_groups:
                    group["lr"] = self.learning_rate

            ratio = torch.exp(log_prob - mb.old_log_prob)
            surr = -torch.min(ratio * mb.advantages,
                              torch.clamp(ratio, 1.0 - cfg.clip, 1.0 + cfg.clip) * mb.advantages)
            surrogate_loss = masked_mean(surr, mask)

            if cfg.clipped_value_loss:
                v_clipped = mb.old_values + (values - mb.old_values).clamp(-cfg.clip, cfg.clip)
                v_err = torch.max((values - mb.returns).square(), (v_clipped - mb.returns).square())
            else:
                v_err = (values - mb.returns).square()
            critic_mask = torch.ones_like(mask) if cfg.critic_on_guide_steps else mask
            value_loss = masked_mean(v_err, critic_mask)
            entropy_mean = masked_mean(entropy, mask)

            loss = surrogate_loss + cfg.value_coef * value_loss - cfg.entropy_coef * entropy_mean
            if cfg.guide_imitation_coef > 0.0:
                guide_mask = 1.0 - mask
                imitation = masked_mean((new_mean - mb.actions).square().mean(-1), guide_mask)
                loss = loss + cfg.guide_imitation_coef * imitation
                sums["loss/guide_imitation"] += imitation.item()
            self.optimizer.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(self.policy.parameters(), cfg.max_grad_norm)
            self.optimizer.step()

            sums["loss/surrogate"] += surrogate_loss.item()
            sums["loss/value"] += value_loss.item()
            sums["loss/entropy"] += entropy_mean.item()
            sums["loss/kl"] += float(kl)
            # the adaptive schedule moves the rate every minibatch; the final value alone hides where it sat
            sums["train/learning_rate_mean"] += self.learning_rate
            n_updates += 1
        out = {k: v / max(n_updates, 1) for k, v in sums.items()}
        out["train/learning_rate"] = self.learning_rate
        out["train/action_std"] = self.policy.log_std.detach().exp().mean().item()
        return out

    def state_dict(self) -> dict:
        return {"optimizer": self.optimizer.state_dict(), "learning_rate": self.learning_rate}

    def load_state_dict(self, state: dict) -> None:
        self.optimizer.load_state_dict(state["optimizer"])
        self.learning_rate = float(state["learning_rate"])
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate
