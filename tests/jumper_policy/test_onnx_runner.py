"""Loading policies with onnxruntime: real inference, and one clear error per kind of bad file."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from jumper_policy.contract import contract_to_json
from jumper_policy.onnx_runner import OnnxPolicy, PolicyLoadError


def test_runs_the_graph(tmp_path, contract, expected, linear_policy_writer):
    path = tmp_path / "p.onnx"
    w, b = linear_policy_writer(path, contract)
    policy = OnnxPolicy(path, expected)
    assert policy.contract == contract and policy.obs_dim == contract.obs_dim
    obs = np.random.default_rng(1).normal(size=(3, contract.obs_dim)).astype(np.float32)
    assert np.allclose(policy.act(obs), np.tanh(obs @ w + b), atol=1e-5)
    with pytest.raises(ValueError, match="policy takes"):
        policy.act(obs[:, :-1])


def test_missing_and_corrupt_files(tmp_path):
    with pytest.raises(PolicyLoadError, match="does not exist"):
        OnnxPolicy(tmp_path / "none.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"garbage" * 50)
    with pytest.raises(PolicyLoadError, match="not a loadable ONNX model"):
        OnnxPolicy(bad)


def test_truncated_file(tmp_path, contract, linear_policy_writer):
    path = tmp_path / "p.onnx"
    linear_policy_writer(path, contract)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(PolicyLoadError, match="refused"):
        OnnxPolicy(path)


def test_interface_mismatches_are_listed(tmp_path, contract, linear_policy_writer):
    path = tmp_path / "p.onnx"
    linear_policy_writer(path, contract, obs_dim=contract.obs_dim + 1, n_out=11, input_name="observations")
    with pytest.raises(PolicyLoadError) as err:
        OnnxPolicy(path)
    text = str(err.value)
    assert "inputs are ['observations']" in text and "width 11" in text


def test_contract_disagreements_refuse_the_model(tmp_path, contract, expected, linear_policy_writer):
    path = tmp_path / "p.onnx"
    linear_policy_writer(path, dataclasses.replace(contract, control_period_s=0.005, stance_leg="RR"))
    with pytest.raises(PolicyLoadError) as err:
        OnnxPolicy(path, expected)
    assert {p.split(":")[0] for p in err.value.problems} == {"control_period_s", "stance_leg"}


def test_obs_dim_disagreeing_with_terms(tmp_path, contract, linear_policy_writer):
    path = tmp_path / "p.onnx"
    linear_policy_writer(path, contract, obs_dim=45)
    with pytest.raises(PolicyLoadError, match="obs_dim: observation terms add up to 55, the model's input takes 45"):
        OnnxPolicy(path)


def test_bad_contract_json_in_metadata(tmp_path, contract, linear_policy_writer):
    import onnx

    path = tmp_path / "p.onnx"
    linear_policy_writer(path, contract)
    model = onnx.load(str(path))
    for p in model.metadata_props:
        if p.key == "jumper_contract":
            p.value = contract_to_json(contract).replace('"version": 1', '"version": 7')
    onnx.save(model, str(path))
    with pytest.raises(PolicyLoadError, match="version 7 is not supported"):
        OnnxPolicy(path)


def test_buffered_single_robot_path_equals_run(tmp_path, contract, linear_policy_writer):
    path = tmp_path / "p.onnx"
    w, b = linear_policy_writer(path, contract)
    policy = OnnxPolicy(path)
    rng = np.random.default_rng(2)
    for _ in range(3):
        obs = rng.normal(size=(1, contract.obs_dim)).astype(np.float32)
        policy.obs_buffer[...] = obs
        a = policy.act_buffered()
        assert a.shape == (12,) and np.array_equal(a, policy.act(obs)[0])
        assert np.allclose(a, np.tanh(obs @ w + b)[0], atol=1e-5)
