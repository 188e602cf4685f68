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
            gravity_b_nominal=(1.0, 0.0, 0.0), max_attitude_error_rad=math.radians(60.0),
            min_base_height_m=0.15, max_base_height_m=0.8,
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
