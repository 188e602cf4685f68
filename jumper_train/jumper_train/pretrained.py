"""The 'PPO (pretrained)' baselines: initialise a learner from the previous stage's checkpoint.

Observation terms are matched by name, so stage 2's learner (which adds heightmaps) inherits every weight of the
stage-1 policy that reads a term both have; first-layer columns of new terms start at zero, so the initial
policy equals the pretrained one on the shared terms.
"""
from __future__ import annotations

import pathlib

import torch

from jumper_policy.contract import PolicyContract, contract_from_dict

from .checkpoint import actor_critic_from_checkpoint, load_checkpoint
from .networks import ActorCritic
from .normalizer import EmpiricalNormalizer


def _columns(contract: PolicyContract, with_history: bool = True) -> dict[str, slice]:
    """Column range of each term; the critic sees every term once (history 1), hence with_history=False."""
    out, start = {}, 0
    for t in contract.observation_terms:
        width = t.dim if with_history else t.size
        out[t.name] = slice(start, start + width)
        start += width
    return out


def _shared(cols_d: dict[str, slice], cols_s: dict[str, slice]) -> list[tuple[slice, slice]]:
    return [(cols_d[k], cols_s[k]) for k in cols_d
            if k in cols_s and cols_d[k].stop - cols_d[k].start == cols_s[k].stop - cols_s[k].start]


def _copy_mlp(dst: torch.nn.Sequential, src: torch.nn.Sequential, col_map: list[tuple[slice, slice]], what: str):
    dst_lin = [m for m in dst if isinstance(m, torch.nn.Linear)]
    src_lin = [m for m in src if isinstance(m, torch.nn.Linear)]
    if len(dst_lin) != len(src_lin) or any(a.out_features != b.out_features for a, b in zip(dst_lin, src_lin)):
        raise ValueError(f"pretrained {what} has hidden sizes {[m.out_features for m in src_lin]}, "
                         f"this learner {[m.out_features for m in dst_lin]}: they must match")
    with torch.no_grad():
        first_d, first_s = dst_lin[0], src_lin[0]
        first_d.weight.zero_()
        for d, s in col_map:
            first_d.weight[:, d] = first_s.weight[:, s]
        first_d.bias.copy_(first_s.bias)
        for a, b in zip(dst_lin[1:], src_lin[1:]):
            a.weight.copy_(b.weight)
            a.bias.copy_(b.bias)


def _copy_normalizer(dst: EmpiricalNormalizer, src: EmpiricalNormalizer, col_map: list[tuple[slice, slice]]):
    with torch.no_grad():
        for d, s in col_map:
            dst.mean[d] = src.mean[s]
            dst.var[d] = src.var[s]
        dst.count.copy_(src.count)


def init_from_pretrained(policy: ActorCritic, contract: PolicyContract, path: str | pathlib.Path) -> None:
    if not str(path).endswith(".pt"):
        raise ValueError(f"pretrained init needs a jumper_train checkpoint (.pt) with the critic, got {path}")
    ckpt = load_checkpoint(path)
    src = actor_critic_from_checkpoint(ckpt)
    src_contract = contract_from_dict(ckpt["contract"])
    shared = _shared(_columns(contract), _columns(src_contract))
    if not shared:
        raise ValueError(f"pretrained policy {path} shares no observation term with this learner")
    _copy_mlp(policy.actor, src.actor, shared, "actor")
    _copy_normalizer(policy.actor_normalizer, src.actor_normalizer, shared)
    # critic: the shared terms plus the privileged tail when both critics have the same one
    cd, cs = _columns(contract, False), _columns(src_contract, False)
    critic_map = _shared(cd, cs)
    end_d = max(c.stop for c in cd.values())
    end_s = max(c.stop for c in cs.values())
    if policy.critic_obs_dim - end_d == src.critic_obs_dim - end_s > 0:
        critic_map.append((slice(end_d, policy.critic_obs_dim), slice(end_s, src.critic_obs_dim)))
    _copy_mlp(policy.critic, src.critic, critic_map, "critic")
    _copy_normalizer(policy.critic_normalizer, src.critic_normalizer, critic_map)
    with torch.no_grad():
        policy.log_std.copy_(src.log_std)
