"""Contract round-trips (JSON, ONNX metadata) and validation that lists every disagreement."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from jumper_policy.contract import (
    METADATA_KEY,
    ContractError,
    ContractVersionError,
    GridSpec,
    HeadingControl,
    contract_from_dict,
    contract_from_json,
    contract_to_dict,
    contract_to_json,
    read_from_onnx,
    validate,
    write_to_onnx,
)


def _identity_model(dim: int) -> onnx.ModelProto:
    graph = helper.make_graph(
        [helper.make_node("Identity", ["obs"], ["actions"])],
        "g",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", dim])],
        [helper.make_tensor_value_info("actions", TensorProto.FLOAT, ["batch", dim])],
    )
    return helper.make_model(graph)


def test_json_round_trip_is_exact(contract):
    again = contract_from_json(contract_to_json(contract))
    assert again == contract
    assert again.obs_dim == 3 + 3 + 3 + 12 + 12 + 12 + 6 + 4


def test_heading_control_is_a_clipped_feedback_on_the_wrapped_heading_error():
    import math

    law = HeadingControl(stiffness=0.5, max_yaw_rate_radps=0.4)
    assert law.yaw_rate(0.3, 0.1) == pytest.approx(0.1)
    assert law.yaw_rate(3.0, 0.0) == pytest.approx(0.4) and law.yaw_rate(0.0, 3.0) == pytest.approx(-0.4)  # clipped
    # the short way round: from 3.0 rad to -3.0 rad is +0.28 rad, not -6.0
    assert law.yaw_rate(-3.0, 3.0) == pytest.approx(0.5 * (math.tau - 6.0))
    np.testing.assert_allclose(law.yaw_rate(np.array([0.2, -0.2, 2.0]), np.zeros(3)), [0.1, -0.1, 0.4])


def test_heading_control_round_trips_and_an_older_contract_without_it_reads_as_none(contract):
    with_heading = dataclasses.replace(contract, heading_control=HeadingControl(0.5, 0.5))
    assert contract_from_json(contract_to_json(with_heading)) == with_heading
    older = contract_to_dict(contract)
    del older["heading_control"]  # exported before the field existed (the stage-0/1 policies of sessions 1-6)
    assert contract_from_dict(older).heading_control is None


def test_the_contact_rule_round_trips_an_older_contract_reads_as_the_strict_one_and_a_non_bool_is_refused(contract):
    papers = dataclasses.replace(contract, stance_leg_may_touch=True)
    assert contract_from_json(contract_to_json(papers)) == papers
    older = contract_to_dict(papers)
    del older["stance_leg_may_touch"]  # exported before the field existed (every policy up to session 10)
    assert contract_from_dict(older).stance_leg_may_touch is False
    with pytest.raises(ContractError, match="stance_leg_may_touch must be true or false, got 'yes'"):
        contract_from_dict(dict(older, stance_leg_may_touch="yes"))


def test_the_goal_hold_round_trips_an_older_contract_reads_as_none_and_bad_values_are_refused(contract):
    goal = dataclasses.replace(contract, command_type="goal", goal_hold_s=5.0)
    assert contract_from_json(contract_to_json(goal)) == goal
    older = contract_to_dict(goal)
    del older["goal_hold_s"]  # exported before the field existed (stage 3 up to session 11: on entering)
    assert contract_from_dict(older).goal_hold_s == 0.0
    for bad, words in ((-1.0, "goal_hold_s must be a number >= 0"), (float("nan"), "goal_hold_s must be a number"),
                       (True, "goal_hold_s must be a number")):
        with pytest.raises(ContractError, match=words):
            contract_from_dict(dict(older, goal_hold_s=bad))
    with pytest.raises(ContractError, match="goal_hold_s needs command_type 'goal'"):
        dataclasses.replace(contract, command_type="velocity", goal_hold_s=2.0)


def test_velocity_command_range_round_trips_and_is_checked(contract):
    ranged = dataclasses.replace(contract, velocity_command_range=[[0.0, 0.5], [0, 0], [-0.5, 0.5]])
    assert ranged.velocity_command_range == ((0.0, 0.5), (0.0, 0.0), (-0.5, 0.5))
    assert contract_from_json(contract_to_json(ranged)) == ranged
    with pytest.raises(ContractError, match="3 finite \\[low, high\\] pairs"):
        dataclasses.replace(contract, velocity_command_range=((0.5, 0.0), (0.0, 0.0), (-0.5, 0.5)))
    with pytest.raises(ContractError, match="velocity_command_range needs command_type 'velocity'"):
        dataclasses.replace(contract, command_type="goal", velocity_command_range=((0, 1), (0, 0), (0, 0)))


def test_heading_control_is_checked(contract):
    with pytest.raises(ContractError, match="stiffness must be > 0"):
        HeadingControl(0.0, 0.5)
    with pytest.raises(ContractError, match="needs command_type 'velocity'"):
        dataclasses.replace(contract, command_type="goal", heading_control=HeadingControl(0.5, 0.5))
    data = contract_to_dict(dataclasses.replace(contract, heading_control=HeadingControl(0.5, 0.5)))
    data["heading_control"]["gain"] = 1.0
    with pytest.raises(ContractError, match="heading_control: unknown keys \\['gain'\\]"):
        contract_from_dict(data)


def test_onnx_round_trip_replaces_an_older_contract(contract, tmp_path):
    model = _identity_model(4)
    model.metadata_props.add(key="other", value="kept")
    write_to_onnx(model, dataclasses.replace(contract, stage=1))
    write_to_onnx(model, contract)
    keys = [p.key for p in model.metadata_props]
    assert keys.count(METADATA_KEY) == 1 and "other" in keys
    path = tmp_path / "p.onnx"
    onnx.save(model, str(path))
    assert read_from_onnx(path) == contract


def test_unknown_version_is_a_clear_error(contract):
    data = contract_to_dict(contract)
    data["version"] = 2
    with pytest.raises(ContractVersionError, match="version 2 is not supported"):
        contract_from_dict(data)


def test_unknown_and_missing_keys_are_rejected(contract):
    data = contract_to_dict(contract)
    data["actoin_scale"] = data.pop("action_scale")
    with pytest.raises(ContractError) as err:
        contract_from_dict(data)
    assert "actoin_scale" in str(err.value) and "action_scale" in str(err.value)
    data = contract_to_dict(contract)
    data["observation_terms"][0]["sclae"] = 1.0
    with pytest.raises(ContractError, match="sclae"):
        contract_from_dict(data)


def test_malformed_contracts_name_each_cause(contract_factory):
    with pytest.raises(ContractError) as err:
        contract_factory(kp=(35.0,) * 11, command_type="run", stance_leg="XX", control_period_s=0.0)
    text = str(err.value)
    for cause in ("kp has 11 entries", "command_type", "stance_leg", "control_period_s"):
        assert cause in text


def test_missing_metadata_and_corrupt_files(tmp_path):
    bare = tmp_path / "bare.onnx"
    onnx.save(_identity_model(3), str(bare))
    with pytest.raises(ContractError, match="no 'jumper_contract' metadata"):
        read_from_onnx(bare)
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"\x00not an onnx file at all\xff" * 10)
    with pytest.raises(ContractError, match="not a readable ONNX"):
        read_from_onnx(junk)
    with pytest.raises(ContractError, match="does not exist"):
        read_from_onnx(tmp_path / "absent.onnx")
    with pytest.raises(ContractError, match="not valid JSON"):
        contract_from_json("{broken")


def test_matching_contract_validates_clean(contract, expected):
    assert validate(contract, {**expected, "obs_dim": contract.obs_dim}) == []


def test_validation_lists_every_disagreement(contract, expected):
    swapped = list(expected["joint_names"])
    swapped[0], swapped[1] = swapped[1], swapped[0]
    robot = {
        **expected,
        "joint_names": swapped,
        "control_period_s": 0.005,
        "height_grid_body": GridSpec(17, 11, 0.1),
        "height_grid_foot": None,
        "stance_leg": "FR",
        "command_type": "goal",
        "stage": 3,
        "obs_dim": 45,
    }
    problems = validate(contract, robot)
    joined = "\n".join(problems)
    for key in ("joint_names: order differs", "control_period_s", "height_grid_body", "height_grid_foot",
                "stance_leg", "command_type", "stage", "obs_dim"):
        assert key in joined, f"{key} not reported in:\n{joined}"
    assert len(problems) == 8


def test_validation_reports_missing_joints_and_bad_terms(contract_factory, expected):
    robot = dict(expected)
    robot["joint_names"] = list(expected["joint_names"][:11]) + ["RL_knee_joint"]
    c = contract_factory(default_joint_pos=(0.0, 0.9, -1.8) * 3 + (0.0, 5.0, -1.8))
    problems = validate(c, robot)
    joined = "\n".join(problems)
    assert "missing from the policy: ['RL_knee_joint']" in joined
    assert "the robot does not have: ['RL_calf_joint']" in joined
    assert "RL_thigh_joint = 5.0 rad is outside" in joined

    terms = list(c.observation_terms)
    terms[0] = dataclasses.replace(terms[0], name="base_angular_velocity")
    terms[1] = dataclasses.replace(terms[1], size=4)
    c2 = dataclasses.replace(c, observation_terms=tuple(terms), height_grid_foot=None)
    problems = validate(c2, {})
    joined = "\n".join(problems)
    assert "unknown observation term 'base_angular_velocity'" in joined and "projected_gravity" in joined
    assert "'projected_gravity': size 4 declared, 3 expected" in joined
    assert "'height_foot' needs height_grid_foot" in joined


def test_validate_rejects_unknown_expected_keys(contract):
    with pytest.raises(ValueError, match="controll_period_s"):
        validate(contract, {"controll_period_s": 0.02})


def test_json_is_plain_data(contract):
    data = json.loads(contract_to_json(contract))
    assert data["version"] == 1 and data["observation_terms"][6]["params"] == {"offset_m": 0.5}
    assert np.allclose(data["default_joint_pos"], contract.default_joint_pos)
