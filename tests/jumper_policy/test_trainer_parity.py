"""Trainer side vs controller side: the same robot state gives the same observation vector.

The trainer's env (jumper_train) builds observations from its batched physics state; the controller gets that state
as ROS-shaped values (JointState by name in a driver's order, IMU/odometry quaternions x, y, z, w, a goal pose in
the world frame, heightmap arrays) and rebuilds the vector itself. Stage 3 exercises every conversion: goal_b in the
heading frame, heightmaps around body and stance foot, joint order, quaternion order, last action.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("torch")
env_module = pytest.importorskip("jumper_train.env")
config_module = pytest.importorskip("jumper_train.config")

from jumper_policy.config import ControllerConfig  # noqa: E402
from jumper_policy.core import ControllerCore  # noqa: E402


@pytest.fixture(scope="module")
def stepped_env(repo_root_module):
    cfg = config_module.with_overrides(
        config_module.load_train_config(repo_root_module / "config" / "train" / "stage3.yaml"), n_envs=3, iterations=1)
    env = env_module.JumperEnv(dataclasses.replace(cfg.env, n_threads=1), 3, seed=1)
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(4):  # move away from the start pose so every term is non-trivial
        env.step(rng.normal(size=(3, 12)) * 0.5)
    return env


@pytest.fixture(scope="module")
def repo_root_module():
    import pathlib

    return pathlib.Path(__file__).resolve().parents[2]


def test_stage3_observation_is_identical(stepped_env, tmp_path, linear_policy_writer):
    env = stepped_env
    contract = env.contract
    inputs = env.observation_inputs()
    trainer_obs = env.builder.build(inputs, env.history)

    path = tmp_path / "stage3.onnx"
    linear_policy_writer(path, contract)
    core = ControllerCore(ControllerConfig(), path)
    assert core.policy_problems == []

    b, i, now = env.backend, 1, 5.0
    names = list(reversed(contract.joint_names))  # a driver's own order
    order = [contract.joint_names.index(n) for n in names]
    w, x, y, z = b.base_quat_wxyz[i]
    assert core.on_joint_state(names, b.joint_pos[i][order], b.joint_vel[i][order], now) is None
    assert core.on_imu((x, y, z, w), b.base_ang_vel_b[i], now) is None
    assert core.on_odom(b.base_pos_w[i], (x, y, z, w), b.base_lin_vel_b[i], now) is None
    assert core.on_goal(*env.goal_w[i]) is None
    for region, grid, values in (("height_body", contract.height_grid_body, inputs.height_body[i]),
                                 ("height_foot", contract.height_grid_foot, inputs.height_foot[i])):
        # what sim_node sends: the trainer's and the simulator's heightmaps come from the same jumper_sim sampler
        assert core.on_heightmap(region, grid.rows, grid.cols, grid.resolution_m, (grid.offset_x_m, grid.offset_y_m),
                                 values.tolist(), now) is None
    core.last_action = np.array(env.action[i])  # the controller's own previous output in deployment

    controller_obs = core.builder.build(core.observation_inputs())
    assert controller_obs.shape == (1, contract.obs_dim)
    np.testing.assert_allclose(controller_obs[0], trainer_obs[i], rtol=0, atol=2e-6)
    assert np.abs(trainer_obs[i] - trainer_obs[0]).max() > 1e-3  # the envs differ: the comparison is not vacuous


def test_a_goal_policy_waits_for_its_goal(stepped_env, tmp_path, linear_policy_writer):
    """Stage 3's episodes all ran towards a goal and ended on reaching it: POLICY is refused until one arrives."""
    env = stepped_env
    contract = env.contract
    path = tmp_path / "stage3.onnx"
    linear_policy_writer(path, contract)
    config = ControllerConfig()
    core = ControllerCore(config, path)
    b, i = env.backend, 0
    w, x, y, z = b.base_quat_wxyz[i]
    inputs = env.observation_inputs()

    def feed(now):
        assert core.on_joint_state(list(contract.joint_names), b.joint_pos[i], b.joint_vel[i], now) is None
        assert core.on_imu((x, y, z, w), b.base_ang_vel_b[i], now) is None
        assert core.on_odom(b.base_pos_w[i], (x, y, z, w), b.base_lin_vel_b[i], now) is None
        for region, grid, values in (("height_body", contract.height_grid_body, inputs.height_body[i]),
                                     ("height_foot", contract.height_grid_foot, inputs.height_foot[i])):
            assert core.on_heightmap(region, grid.rows, grid.cols, grid.resolution_m,
                                     (grid.offset_x_m, grid.offset_y_m), values.tolist(), now) is None

    feed(1.0)
    assert core.request_mode("stand", 1.0).ok
    now = 1.0 + config.stand_duration_s + 0.01
    feed(now)
    refused = core.request_mode("policy", now)
    assert not refused.ok and "needs a goal first" in refused.message
    assert core.on_goal(*env.goal_w[i]) is None
    assert core.request_mode("policy", now).ok
