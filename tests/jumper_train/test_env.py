"""JumperEnv: the action latency drawn per env and episode (env.action_latency_s)."""
import dataclasses

import numpy as np
import pytest

from jumper_train.config import ConfigError
from jumper_train.env import JumperEnv


def _env(repo_root, small_config, latency, n_envs=16):
    cfg = small_config(repo_root, 0, n_envs=n_envs, action_latency_s=latency)
    return JumperEnv(dataclasses.replace(cfg.env, randomization=dataclasses.replace(cfg.env.randomization,
                                                                                     enabled=False)), 0, seed=3)


def test_latency_is_drawn_per_env_over_whole_substeps_and_redrawn_on_reset(repo_root, small_config):
    env = _env(repo_root, small_config, (0.0, 0.008))  # 4 ms substeps: 0, 1 or 2 substeps late
    env.reset()
    first = env.latency_substeps.copy()
    assert set(first.tolist()) <= {0, 1, 2} and len(set(first.tolist())) > 1
    env._reset_envs(np.arange(env.n))
    assert not np.array_equal(first, env.latency_substeps)


def test_latency_changes_the_motion_and_zero_latency_does_not(repo_root, small_config):
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, size=(10, 16, 12))
    runs = {}
    for name, latency in (("none", (0.0, 0.0)), ("zero", (0.0, 0.001)), ("late", (0.012, 0.012))):
        env = _env(repo_root, small_config, latency)
        env.reset()
        for a in actions:
            env.step(a)
        runs[name] = env.backend.qpos
    np.testing.assert_array_equal(runs["none"], runs["zero"])  # rounds to 0 substeps: identical physics
    assert np.abs(runs["late"] - runs["none"]).max() > 1e-3


def test_latency_of_a_whole_control_period_is_rejected(repo_root, small_config):
    with pytest.raises(ConfigError, match="control period"):
        _env(repo_root, small_config, (0.0, 0.02))
    with pytest.raises(ConfigError, match="low <= high"):
        small_config(repo_root, 0, action_latency_s=(0.008, 0.004))
