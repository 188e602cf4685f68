import os
import sys
import pathlib

import pytest

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")  # before torch loads OpenMP (see jumper_train/cli.py)
import torch  # noqa: E402

_ROOT = pathlib.Path(__file__).resolve().parents[2]
for sub in ("jumper_train", "jumper_sim", "jumper_policy"):
    p = str(_ROOT / sub)
    if p not in sys.path:
        sys.path.insert(0, p)

torch.set_num_threads(1)
os.environ.setdefault("OMP_NUM_THREADS", "1")


@pytest.fixture
def repo_root() -> pathlib.Path:
    return _ROOT


def _small_config(repo_root: pathlib.Path, stage: int, n_envs: int = 8, iterations: int = 2, patch_len: int | None = None,
                 **env_changes):
    """A stage config from config/train with few envs and small networks, for fast real runs."""
    import dataclasses

    from jumper_train.config import load_train_config, with_overrides
    from jumper_train.networks import NetworkConfig

    cfg = with_overrides(load_train_config(repo_root / "config" / "train" / f"stage{stage}.yaml"), n_envs=n_envs,
                         iterations=iterations)
    env = dataclasses.replace(cfg.env, n_threads=1, **env_changes)
    js = cfg.jumpstart if patch_len is None else dataclasses.replace(cfg.jumpstart, patch_len=patch_len)
    return dataclasses.replace(cfg, env=env, jumpstart=js, checkpoint_every_s=1e9,
                               network=NetworkConfig(actor_hidden=(64, 64), critic_hidden=(64, 64)))


@pytest.fixture
def small_config():
    return _small_config


@pytest.fixture(scope="session")
def stage0_policy(tmp_path_factory):
    """A real (briefly trained) stage-0 policy exported to ONNX, to serve as a guide."""
    from jumper_train.export import export_run
    from jumper_train.runner import Runner

    out = tmp_path_factory.mktemp("stage0")
    runner = Runner(_small_config(_ROOT, 0, n_envs=4, iterations=1, patch_len=5), out, progress=False)
    return str(export_run(runner.learn(), out / "policy.onnx"))
