import numpy as np
import pytest
import torch

from jumper_policy.contract import read_from_onnx


def test_export_matches_torch_and_carries_the_contract(repo_root, tmp_path, small_config):
    from jumper_train.export import export_policy, verify_parity
    from jumper_train.runner import Runner

    runner = Runner(small_config(repo_root, 0, n_envs=4, iterations=1, patch_len=5), tmp_path, progress=False)
    runner.learn()
    module = runner.policy.policy_module()
    # a non-trivial normaliser so that the test would notice if it were left out of the graph
    with torch.no_grad():
        module.normalizer.mean.uniform_(-1, 1)
        module.normalizer.var.uniform_(0.5, 4.0)
    contract = runner.export_contract()
    path = export_policy(module, contract, tmp_path / "policy.onnx")
    err = verify_parity(path, module, contract.obs_dim, seed=7)
    assert err <= 1e-5
    read = read_from_onnx(path)
    assert read.obs_dim == contract.obs_dim == 45
    assert read.observation_terms == contract.observation_terms
    assert read.provenance.iteration == 1

    import onnx
    model = onnx.load(str(path))
    assert model.opset_import[0].version >= 17
    assert [i.name for i in model.graph.input] == ["obs"] and [o.name for o in model.graph.output] == ["actions"]


def test_parity_check_catches_a_different_graph(repo_root, tmp_path, small_config):
    from jumper_train.export import ExportParityError, export_policy, verify_parity
    from jumper_train.runner import Runner

    runner = Runner(small_config(repo_root, 0, n_envs=4, iterations=1, patch_len=5), tmp_path, progress=False)
    module = runner.policy.policy_module()
    path = export_policy(module, runner.export_contract(), tmp_path / "policy.onnx")
    with torch.no_grad():
        module.actor[0].bias.add_(0.1)  # the torch side drifts from what was written
    with pytest.raises(ExportParityError):
        verify_parity(path, module, 45)


def test_snapshots_export_the_policy_of_their_iteration(repo_root, tmp_path, small_config):
    import dataclasses

    import onnxruntime as ort

    from jumper_train.export import export_run
    from jumper_train.runner import Runner

    cfg = dataclasses.replace(small_config(repo_root, 0, n_envs=4, iterations=4, patch_len=5),
                              snapshot_every_iterations=2)
    runner = Runner(cfg, tmp_path, progress=False)
    checkpoint = runner.learn()
    snaps = sorted((tmp_path / "snapshots").glob("*.onnx"))
    assert [p.name for p in snaps] == ["policy_it00002.onnx", "policy_it00004.onnx"]
    assert [read_from_onnx(p).provenance.iteration for p in snaps] == [2, 4]
    assert sorted(p.name for p in (tmp_path / "snapshots").glob("*.pt")) == ["checkpoint_it00002.pt",
                                                                              "checkpoint_it00004.pt"]
    import torch
    assert torch.load(tmp_path / "snapshots" / "checkpoint_it00002.pt", weights_only=False)["iteration"] == 2
    # the last snapshot is the policy the final checkpoint holds; the first one is an older, different policy
    final = export_run(checkpoint, tmp_path / "final.onnx")
    obs = np.random.default_rng(3).standard_normal((16, read_from_onnx(final).obs_dim)).astype(np.float32)

    def act(path):
        return ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(["actions"], {"obs": obs})[0]

    np.testing.assert_allclose(act(snaps[-1]), act(final), atol=1e-6)
    assert np.abs(act(snaps[0]) - act(final)).max() > 1e-4
    assert runner.policy.training  # exporting a snapshot leaves the learner's modules as they were


def test_a_snapshot_that_fails_its_parity_check_does_not_end_the_run(repo_root, tmp_path, small_config, monkeypatch,
                                                                       capsys):
    import dataclasses

    from jumper_train import export
    from jumper_train.runner import Runner

    def drifting_export(module, contract, path):
        raise export.ExportParityError(f"{path}: ONNX differs from torch by 2e-05 at an action of 0.5")

    monkeypatch.setattr(export, "export_policy", drifting_export)
    cfg = dataclasses.replace(small_config(repo_root, 0, n_envs=4, iterations=2, patch_len=5),
                              snapshot_every_iterations=1)
    runner = Runner(cfg, tmp_path, progress=False)
    checkpoint = runner.learn()
    assert runner.iteration == 2 and checkpoint.is_file()
    assert not list((tmp_path / "snapshots").glob("*.onnx"))
    # the iteration's checkpoint is kept, and the log says why its ONNX is missing
    assert sorted(p.name for p in (tmp_path / "snapshots").glob("*.pt")) == ["checkpoint_it00001.pt",
                                                                              "checkpoint_it00002.pt"]
    assert "snapshot 1: no ONNX written, training goes on" in capsys.readouterr().err


def test_parity_tolerance_grows_with_the_action(repo_root, tmp_path, small_config):
    """float32 rounding scales with the action: 1e-5 + 1e-5 |action|, so a large action may differ by more than
    1e-5, a small one may not."""
    from jumper_train import export
    from jumper_train.runner import Runner

    runner = Runner(small_config(repo_root, 0, n_envs=4, iterations=1, patch_len=5), tmp_path, progress=False)
    module = runner.policy.policy_module()
    path = export.export_policy(module, runner.export_contract(), tmp_path / "policy.onnx")
    with torch.no_grad():
        module.actor[-1].bias.add_(100.0)      # actions ~100: the tolerance is ~1e-3 ...
    with pytest.raises(export.ExportParityError, match="at an action of"):
        export.verify_parity(path, module, 45)  # ... and 100 off is still caught
    path = export.export_policy(module, runner.export_contract(), tmp_path / "large.onnx")
    with torch.no_grad():
        module.actor[-1].bias.add_(5e-4)       # 5e-4 off on actions ~100: rounding-sized, accepted
    assert 4e-4 < export.verify_parity(path, module, 45) < 6e-4
    with torch.no_grad():
        module.actor[-1].bias.add_(-100.0 - 5e-4)
    path = export.export_policy(module, runner.export_contract(), tmp_path / "small.onnx")
    with torch.no_grad():
        module.actor[-1].bias.add_(5e-4)       # the same 5e-4 on actions near 0: refused
    with pytest.raises(export.ExportParityError):
        export.verify_parity(path, module, 45)


def test_the_actor_ema_is_exported_beside_each_snapshot_and_shipped_on_request(repo_root, tmp_path, small_config):
    import dataclasses
    import json

    import onnxruntime as ort

    from jumper_train.card import make_card
    from jumper_train.export import export_run
    from jumper_train.runner import Runner

    cfg = dataclasses.replace(small_config(repo_root, 0, n_envs=4, iterations=4, patch_len=5),
                              snapshot_every_iterations=2, actor_ema_decay=0.5)
    runner = Runner(cfg, tmp_path / "run", progress=False)
    checkpoint = runner.learn()
    snaps = tmp_path / "run" / "snapshots"
    assert sorted(p.name for p in snaps.glob("*.onnx")) == ["policy_it00002.onnx", "policy_it00002_ema.onnx",
                                                            "policy_it00004.onnx", "policy_it00004_ema.onnx"]
    saved = torch.load(checkpoint, weights_only=False)["actor_ema"]
    for key, value in runner.actor_ema.state_dict().items():
        assert torch.equal(saved[key], value), key
    obs = np.random.default_rng(3).standard_normal((16, runner.env.obs_dim)).astype(np.float32)

    def act(path):
        return ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(["actions"], {"obs": obs})[0]

    ema = export_run(checkpoint, tmp_path / "ema.onnx", ema=True)
    np.testing.assert_allclose(act(ema), act(snaps / "policy_it00004_ema.onnx"), atol=1e-6)
    assert np.abs(act(ema) - act(snaps / "policy_it00004.onnx")).max() > 1e-4  # not the learner's weights
    card = make_card(tmp_path / "run", tmp_path / "card", [], "jumper-train stage 0 ...", in_training=True, ema=True)
    assert "moving average of the actor's weights (decay 0.5)" in card.read_text()
    assert json.loads((tmp_path / "card" / "card.json").read_text())["policy_weights"].startswith("moving average")
    np.testing.assert_allclose(act(tmp_path / "card" / "policy_in_training.onnx"), act(ema), atol=1e-6)

    plain = Runner(small_config(repo_root, 0, n_envs=4, iterations=1, patch_len=5), tmp_path / "plain",
                   progress=False).learn()
    assert torch.load(plain, weights_only=False)["actor_ema"] is None
    with pytest.raises(ValueError, match="has no actor EMA"):
        export_run(plain, tmp_path / "none.onnx", ema=True)
