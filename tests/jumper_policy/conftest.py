"""Shared fixtures for the jumper_policy tests: a complete Go2 contract like the trainer's exporter writes."""

from __future__ import annotations

import math

import pytest

from jumper_policy.contract import (
    CONTRACT_VERSION,
    GridSpec,
    ObservationTerm,
    PolicyContract,
    Provenance,
    SafetyEnvelope,
)

GO2_JOINTS = tuple(f"{leg}_{part}_joint" for leg in ("FR", "FL", "RR", "RL") for part in ("hip", "thigh", "calf"))
GO2_DEFAULT = (0.0, 0.9, -1.8) * 4
GO2_LOWER = (-1.0472, -1.5708, -2.7227) * 2 + (-1.0472, -0.5236, -2.7227) * 2
GO2_UPPER = (1.0472, 3.4907, -0.83776) * 2 + (1.0472, 4.5379, -0.83776) * 2
GO2_TORQUE = (23.7, 23.7, 45.43) * 4


def make_contract(**overrides) -> PolicyContract:
    body = GridSpec(rows=3, cols=2, resolution_m=0.1, offset_x_m=0.05, offset_y_m=0.0)
    foot = GridSpec(rows=2, cols=2, resolution_m=0.05)
    fields = dict(
        version=CONTRACT_VERSION,
        stage=2,
        command_type="velocity",
        stance_leg="FL",
        observation_terms=(
            ObservationTerm("base_ang_vel", 3, scale=0.25),
            ObservationTerm("projected_gravity", 3),
            ObservationTerm("velocity_command", 3),
            ObservationTerm("joint_pos_rel", 12),
            ObservationTerm("joint_vel", 12, scale=0.05),
            ObservationTerm("last_action", 12),
            ObservationTerm("height_body", body.n_points, clip=1.0, params=(("offset_m", 0.5),)),
            ObservationTerm("height_foot", foot.n_points, clip=1.0),
        ),
        joint_names=GO2_JOINTS,
        default_joint_pos=GO2_DEFAULT,
        action_scale=(0.25,) * 12,
        action_offset=GO2_DEFAULT,
        action_clip=100.0,
        kp=(35.0,) * 12,
        kd=(0.5,) * 12,
        control_period_s=0.02,
        height_grid_body=body,
        height_grid_foot=foot,
        envelope=SafetyEnvelope(
            max_roll_rad=math.radians(60.0), min_pitch_rad=math.radians(-30.0), max_pitch_rad=math.radians(120.0),
            min_base_height_m=0.12, max_base_height_m=0.8,
        ),
        provenance=Provenance(config_hash="abc123", iteration=1500, env_steps=36_000_000, created_utc="2026-12-14T03:00:00Z"),
    )
    fields.update(overrides)
    return PolicyContract(**fields)


def go2_expected() -> dict:
    c = make_contract()
    return dict(
        joint_names=GO2_JOINTS,
        control_period_s=0.02,
        height_grid_body=c.height_grid_body,
        height_grid_foot=c.height_grid_foot,
        stance_leg="FL",
        command_type="velocity",
        joint_lower_rad=GO2_LOWER,
        joint_upper_rad=GO2_UPPER,
    )


@pytest.fixture
def contract() -> PolicyContract:
    return make_contract()


@pytest.fixture
def contract_factory():
    return make_contract


@pytest.fixture
def expected() -> dict:
    return go2_expected()


@pytest.fixture
def go2_limits() -> dict:
    return dict(joint_names=GO2_JOINTS, lower=GO2_LOWER, upper=GO2_UPPER, torque=GO2_TORQUE)


def write_linear_policy(path, contract: PolicyContract, obs_dim: int | None = None, n_out: int = 12,
                        input_name: str = "obs", seed: int = 0):
    """A small real ONNX graph, actions = tanh(obs @ W + b), carrying `contract`; returns (W, b).

    Used where a test needs an ONNX file but not a trained policy (the exporter's own output is tested in jumper_train).
    """
    import numpy as np
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    from jumper_policy.contract import write_to_onnx

    d = contract.obs_dim if obs_dim is None else obs_dim
    rng = np.random.default_rng(seed)
    w = (rng.normal(size=(d, n_out)) * 0.1).astype(np.float32)
    b = (rng.normal(size=(n_out,)) * 0.1).astype(np.float32)
    graph = helper.make_graph(
        [helper.make_node("MatMul", [input_name, "W"], ["h"]), helper.make_node("Add", ["h", "b"], ["z"]),
         helper.make_node("Tanh", ["z"], ["actions"])],
        "linear_policy",
        [helper.make_tensor_value_info(input_name, TensorProto.FLOAT, ["batch", d])],
        [helper.make_tensor_value_info("actions", TensorProto.FLOAT, ["batch", n_out])],
        initializer=[numpy_helper.from_array(w, "W"), numpy_helper.from_array(b, "b")],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 9
    write_to_onnx(model, contract)
    onnx.save(model, str(path))
    return w, b


@pytest.fixture
def linear_policy_writer():
    return write_linear_policy
