"""config/sim.yaml is exactly SimNodeConfig's defaults, and bad values fail with the key named (no ROS needed)."""

import pathlib

import pytest
import yaml

from jumper_sim.config import ConfigError, SimNodeConfig, flatten, from_mapping, unflatten

SIM_YAML = pathlib.Path(__file__).resolve().parents[2] / "config" / "sim.yaml"


def test_sim_yaml_equals_the_defaults():
    params = yaml.safe_load(SIM_YAML.read_text())["sim_node"]["ros__parameters"]
    assert from_mapping(SimNodeConfig, params) == SimNodeConfig()
    assert set(flatten(from_mapping(SimNodeConfig, params))) == set(flatten(SimNodeConfig()))


def test_flatten_round_trip_and_bad_values():
    flat = flatten(SimNodeConfig())
    assert flat["sim.physics.timestep_s"] == 0.002 and flat["topics.joint_command"] == "/joint_command"
    assert from_mapping(SimNodeConfig, unflatten(flat)) == SimNodeConfig()
    flat["clock_mode"] = "fast"
    with pytest.raises(ConfigError, match="clock_mode: 'fast' is not allowed; allowed: realtime, lockstep"):
        from_mapping(SimNodeConfig, unflatten(flat))
    with pytest.raises(ConfigError, match=r"imu_rate_hz: 1000.0 must be in \(0, 500\]"):
        from_mapping(SimNodeConfig, {"imu_rate_hz": 1000.0})
    with pytest.raises(ConfigError, match=r"sim.physics.kpp: unknown key for PhysicsConfig"):
        from_mapping(SimNodeConfig, unflatten({"sim.physics.kpp": 1.0}))
