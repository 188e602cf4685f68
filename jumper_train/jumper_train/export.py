"""ONNX export: normaliser -> actor MLP -> mean action, input `obs` [batch, D] float32, output `actions` [batch, 12];
the policy contract in metadata_props; verified against torch (onnxruntime, |error| <= 1e-5 + 1e-5 |action|) on
every write.
"""
from __future__ import annotations

import io
import os
import pathlib
import warnings

import numpy as np
import torch

from jumper_policy.contract import contract_from_dict, write_to_onnx

from .checkpoint import load_checkpoint, policy_from_checkpoint
from .networks import PolicyModule

OPSET = 17
# |onnx - torch| <= PARITY_ATOL + PARITY_RTOL * |torch| per action: float32 rounding grows with the action's size
# (a stage-3 snapshot at iteration 12000 differed by 1.14e-5 on random observations 2 std out, and an absolute
# 1e-5 alone ended the training run)
PARITY_ATOL = 1e-5
PARITY_RTOL = 1e-5


class ExportParityError(RuntimeError):
    """The ONNX graph does not reproduce the torch policy."""


def _onnx_bytes(module: PolicyModule, obs_dim: int) -> bytes:
    buf = io.BytesIO()
    example = torch.zeros(1, obs_dim)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(module, (example,), buf, input_names=["obs"], output_names=["actions"],
                          dynamic_axes={"obs": {0: "batch"}, "actions": {0: "batch"}}, opset_version=OPSET,
                          dynamo=False)
    return buf.getvalue()


def verify_parity(path: str | pathlib.Path, module: PolicyModule, obs_dim: int, n: int = 256, seed: int = 0) -> float:
    """Max abs difference between onnxruntime and torch on random observations (scaled like real ones)."""
    import onnxruntime as ort

    rng = np.random.default_rng(seed)
    mean = module.normalizer.mean.numpy()
    std = np.sqrt(module.normalizer.var.numpy() + module.normalizer.eps)
    obs = (mean + std * rng.standard_normal((n, obs_dim)) * 2.0).astype(np.float32)
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = session.run(["actions"], {"obs": obs})[0]
    with torch.no_grad():
        want = module(torch.from_numpy(obs)).numpy()
    diff = np.abs(got - want)
    excess = diff - (PARITY_ATOL + PARITY_RTOL * np.abs(want))
    if not np.all(excess <= 0.0):  # NaN fails too
        worst = np.unravel_index(np.argmax(np.nan_to_num(excess, nan=np.inf)), excess.shape)
        raise ExportParityError(f"{path}: ONNX differs from torch by {diff[worst]:.3g} at an action of "
                                f"{want[worst]:.3g} (tolerance {PARITY_ATOL:g} + {PARITY_RTOL:g} x |action|)")
    return float(np.max(diff))


def export_policy(module: PolicyModule, contract, path: str | pathlib.Path) -> pathlib.Path:
    import onnx

    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    module = module.eval()
    model = onnx.load_from_string(_onnx_bytes(module, contract.obs_dim))
    write_to_onnx(model, contract)
    onnx.checker.check_model(model)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    onnx.save(model, str(tmp))
    try:
        verify_parity(tmp, module, contract.obs_dim)
    except Exception:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
    return path


def export_run(checkpoint: str | pathlib.Path, path: str | pathlib.Path, ema: bool = False) -> pathlib.Path:
    """checkpoint.pt -> policy.onnx with the run's contract (provenance: config hash, iteration, env steps); ema: the
    run's moving average of the actor's weights instead of the learner's."""
    module, contract_dict = policy_from_checkpoint(checkpoint, ema=ema)
    return export_policy(module, contract_from_dict(contract_dict), path)


def checkpoint_contract(checkpoint: str | pathlib.Path):
    return contract_from_dict(load_checkpoint(checkpoint)["contract"])
