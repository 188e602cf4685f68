"""Config loading: defaults, YAML, unknown keys and bad values fail with the key named."""

import pytest

from jumper_sim.config import ConfigError, PhysicsConfig, TerminationConfig, from_mapping, load_yaml, to_mapping


def test_defaults_are_the_training_defaults():
    physics = from_mapping(PhysicsConfig, {})
    assert physics.timestep_s == 0.004 and physics.decimation == 5
    assert physics.control_period_s == pytest.approx(0.02)


def test_unknown_key_names_key_and_allowed_keys():
    with pytest.raises(ConfigError, match=r"timestep: unknown key for PhysicsConfig; allowed: timestep_s, decimation"):
        from_mapping(PhysicsConfig, {"timestep": 0.002})


def test_wrong_type_and_bad_value_are_named():
    with pytest.raises(ConfigError, match=r"decimation: expected an integer"):
        from_mapping(PhysicsConfig, {"decimation": 2.5})
    with pytest.raises(ConfigError, match=r"cone: 'round' is not allowed; allowed: pyramidal, elliptic"):
        from_mapping(PhysicsConfig, {"cone": "round"})
    with pytest.raises(ConfigError, match=r"stance_leg: 'XX' is not allowed"):
        from_mapping(TerminationConfig, {"stance_leg": "XX"})


def test_yaml_round_trip(tmp_path):
    path = tmp_path / "physics.yaml"
    path.write_text("physics:\n  timestep_s: 0.002\n  kp: 20\n  cone: elliptic\n")
    physics = load_yaml(path, PhysicsConfig, section="physics")
    assert physics.timestep_s == 0.002 and physics.kp == 20.0 and physics.cone == "elliptic"
    assert from_mapping(PhysicsConfig, to_mapping(physics)) == physics
    with pytest.raises(ConfigError, match="no section 'sim'"):
        load_yaml(path, PhysicsConfig, section="sim")
