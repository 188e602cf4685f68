"""Atomic checkpoints (tmp file + os.replace: a kill never leaves a half-written file) and loading helpers."""
from __future__ import annotations

import os
import pathlib
from typing import Any

import torch

from .networks import ActorCritic, NetworkConfig, PolicyModule
from .configio import from_dict


def save_atomic(obj: Any, path: str | pathlib.Path) -> pathlib.Path:
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    torch.save(obj, tmp)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def load_checkpoint(path: str | pathlib.Path) -> dict[str, Any]:
    path = pathlib.Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # torch raises several types for truncated or foreign files
        raise ValueError(f"checkpoint {path} is not a readable jumper_train checkpoint: {exc}") from exc
    for key in ("policy", "dims", "network", "contract"):
        if key not in ckpt:
            raise ValueError(f"checkpoint {path} lacks '{key}': not written by jumper_train")
    return ckpt


def actor_critic_from_checkpoint(ckpt: dict[str, Any]) -> ActorCritic:
    obs_dim, critic_dim, act_dim = ckpt["dims"]
    policy = ActorCritic(obs_dim, critic_dim, act_dim, from_dict(NetworkConfig, ckpt["network"]))
    policy.load_state_dict(ckpt["policy"])
    policy.eval()
    return policy


def policy_from_checkpoint(path: str | pathlib.Path, ema: bool = False) -> tuple[PolicyModule, dict[str, Any]]:
    """The deterministic exported policy (normaliser -> actor -> mean) and its contract (plain dict); ema: the
    moving average of the actor's weights that the run kept (actor_ema_decay > 0) instead of the learner's."""
    ckpt = load_checkpoint(path)
    module = actor_critic_from_checkpoint(ckpt).policy_module().eval()
    if ema:
        if ckpt.get("actor_ema") is None:
            raise ValueError(f"checkpoint {path} has no actor EMA: its run trained with actor_ema_decay 0")
        module.load_state_dict(ckpt["actor_ema"])
    return module, ckpt["contract"]
