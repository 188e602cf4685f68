import json

import pytest

from jumper_train.snapshots import Row, evaluate_snapshots, find_snapshots, parse_row, write_summary


def test_rows_parse_with_an_optional_goal_offset_and_bad_ones_name_the_format():
    assert parse_row("T5_gap:9") == Row("T5_gap", 9, None)
    assert parse_row("T5_gap:5:2") == Row("T5_gap", 5, 2.0)
    assert parse_row("T5_gap:5:2").label == "T5_gap L5 goal +2 m"
    assert parse_row("T6_stones:0").slug == "T6_stones_L0"
    for bad in ("T5_gap", "T5_gap:x", ":3", "T5_gap:10", "T5_gap:5:-1", "T5_gap:5:inf", "a:1:2:3"):
        with pytest.raises(ValueError, match="row"):
            parse_row(bad)


def _fake_run(tmp_path, names):
    snaps = tmp_path / "run" / "snapshots"
    snaps.mkdir(parents=True)
    for name in names:
        (snaps / name).write_bytes(b"")
    return tmp_path / "run"


def test_snapshots_are_found_oldest_first_learner_before_its_average(tmp_path):
    run = _fake_run(tmp_path, ["policy_it00250_ema.onnx", "policy_it00250.onnx", "policy_it00125.onnx",
                               "checkpoint_it00125.pt", "policy_in_training.onnx", "notes.md"])
    assert [(i, k, p.name) for i, k, p in find_snapshots(run)] == [
        (125, "learner", "policy_it00125.onnx"), (250, "learner", "policy_it00250.onnx"),
        (250, "ema", "policy_it00250_ema.onnx")]
    assert [i for i, _, _ in find_snapshots(run, first_iteration=200, weights=("learner",))] == [250]
    with pytest.raises(FileNotFoundError, match="no snapshots"):
        evaluate_snapshots(run, [Row("flat", 0)], tmp_path / "out", first_iteration=300, evaluate=lambda *a, **k: {})
    with pytest.raises(FileNotFoundError, match="kept no snapshots"):
        find_snapshots(tmp_path)


def test_kept_results_are_reused_only_when_asked_for_the_same_way(tmp_path):
    run = _fake_run(tmp_path, ["policy_it00100.onnx", "policy_it00200.onnx", "policy_it00200_ema.onnx"])
    calls = []

    def stand_in(path, terrain, level, episodes, config, seed, goal_offset_m, latency_ms):
        calls.append((path.name, terrain, level, goal_offset_m, seed))
        pct = {"policy_it00100.onnx": 50.0, "policy_it00200.onnx": 70.0}.get(path.name, 90.0) + level
        return {"success_pct": {"mean": pct}, "action_latency_ms": [0.0, 8.0], "per_episode": [1, 2]}

    rows = [Row("T5_gap", 9), Row("T5_gap", 5, 2.0)]
    out = tmp_path / "out"
    records = evaluate_snapshots(run, rows, out, episodes=10, seed=7, latency_ms=(0.0, 8.0), evaluate=stand_in)
    assert len(calls) == 6 and ("policy_it00200_ema.onnx", "T5_gap", 5, 2.0, 7) in calls
    assert [(r["iteration"], r["weights"], r["success_pct"]["T5_gap L9"]) for r in records] == [
        (100, "learner", 59.0), (200, "learner", 79.0), (200, "ema", 99.0)]
    kept = json.loads((out / "policy_it00200_ema" / "T5_gap_L5_goal+2m.json").read_text())
    assert "per_episode" not in kept and kept["asked"]["latency_ms"] == [0.0, 8.0]
    # again, as training goes on: nothing is evaluated twice; a new snapshot is
    (run / "snapshots" / "policy_it00300.onnx").write_bytes(b"")
    calls.clear()
    again = evaluate_snapshots(run, rows, out, episodes=10, seed=7, latency_ms=(0.0, 8.0), evaluate=stand_in)
    assert [c[0] for c in calls] == ["policy_it00300.onnx"] * 2 and again[:3] == records
    # another seed (or latency, episodes, config) is another result
    calls.clear()
    evaluate_snapshots(run, rows, out, episodes=10, seed=8, latency_ms=(0.0, 8.0), evaluate=stand_in)
    assert len(calls) == 8

    md, js, png = write_summary(again, rows, out, "jumper-train snapshots run --rows T5_gap:9 T5_gap:5:2", 7, 10)
    text = md.read_text()
    assert "| iteration | weights | T5_gap L9 | T5_gap L5 goal +2 m | mean |" in text
    assert "| 200 | ema | **99** | **95** | 97.0 |" in text and "| 100 | learner | 59 | 55 | 57.0 |" in text
    assert "jumper-train snapshots run" in text and json.loads(js.read_text())["seed"] == 7
    assert png.stat().st_size > 1000


def test_the_command_evaluates_a_real_runs_snapshots(repo_root, tmp_path, small_config, capsys):
    import dataclasses

    from jumper_train.cli import main
    from jumper_train.runner import Runner

    cfg = dataclasses.replace(small_config(repo_root, 0, n_envs=4, iterations=2, patch_len=5),
                              snapshot_every_iterations=2, actor_ema_decay=0.9)
    Runner(cfg, tmp_path / "run", progress=False).learn()
    assert main(["snapshots", str(tmp_path / "run"), "--rows", "flat:0", "--episodes", "2", "--seed", "3"]) == 0
    printed = capsys.readouterr().out
    assert "policy_it00002_ema.onnx flat L0:" in printed
    summary = json.loads((tmp_path / "run" / "snapshot_eval" / "snapshots.json").read_text())
    assert [(s["iteration"], s["weights"]) for s in summary["snapshots"]] == [(2, "learner"), (2, "ema")]
    assert all(0.0 <= s["success_pct"]["flat L0"] <= 100.0 for s in summary["snapshots"])
    assert summary["command"] == "jumper-train snapshots " + str(tmp_path / "run") + \
        " --rows flat:0 --episodes 2 --seed 3"
    assert main(["snapshots", str(tmp_path / "run"), "--rows", "flat:0", "--episodes", "2", "--seed", "3",
                 "--ema-only"]) == 0
    summary = json.loads((tmp_path / "run" / "snapshot_eval" / "snapshots.json").read_text())
    assert [(s["iteration"], s["weights"]) for s in summary["snapshots"]] == [(2, "ema")]
    capsys.readouterr()
    assert main(["snapshots", str(tmp_path / "run"), "--rows", "flat"]) == 2
    assert "expected TERRAIN:LEVEL" in capsys.readouterr().err


def test_a_kept_result_is_evaluated_again_when_the_configs_env_changed(tmp_path, repo_root):
    """The same --config path with a terrain ramp edited is another eval; a comment or the training's kind
    weights edited are not (eval replaces those)."""
    import re
    import shutil

    run = _fake_run(tmp_path, ["policy_it00100.onnx"])
    config = tmp_path / "stage3.yaml"
    shutil.copyfile(repo_root / "config" / "train" / "stage3.yaml", config)
    calls = []

    def stand_in(path, terrain, level, episodes, config, seed, goal_offset_m, latency_ms):
        calls.append(path.name)
        return {"success_pct": {"mean": 50.0}}

    def run_once():
        evaluate_snapshots(run, [Row("T6_stones", 0)], tmp_path / "out", episodes=4, config=str(config),
                           evaluate=stand_in)

    run_once()
    text = config.read_text()
    config.write_text("# a comment\n" + re.sub(r"kind_weights: \[[^]]*\]", "kind_weights: [3, 1]", text))
    run_once()
    assert len(calls) == 1
    edited = re.sub(r"stone_size_m: \[\[0, [0-9.]+\]", "stone_size_m: [[0, 0.77]", text)
    assert edited != text
    config.write_text(edited)
    run_once()
    assert len(calls) == 2
    # without --config: the stage's default config, the stage read from the run's config.json
    from jumper_train.snapshots import env_fingerprint

    row = Row("T6_stones", 0)
    assert env_fingerprint(run, None, row, 1, 4, None) is None
    (run / "config.json").write_text(json.dumps({"stage": 3}))
    default = str(repo_root / "config" / "train" / "stage3.yaml")
    assert env_fingerprint(run, None, row, 1, 4, None) == env_fingerprint(run, default, row, 1, 4, None)
    assert env_fingerprint(run, default, row, 1, 4, None) != env_fingerprint(run, str(config), row, 1, 4, None)
    assert env_fingerprint(run, default, row, 1, 4, None) != env_fingerprint(run, default, row, 2, 4, None)


def test_a_field_added_to_the_env_config_keeps_the_fingerprints_at_its_default(repo_root, tmp_path):
    """Results kept before EnvConfig grew a field (action_latency_per_step) stay valid while it is off; set, it
    changes the env and so the fingerprint."""
    import dataclasses
    import hashlib

    from jumper_train.config import load_train_config
    from jumper_train.eval import task_env_config
    from jumper_train.snapshots import FIELDS_SINCE_FINGERPRINTS, Row, env_fingerprint

    default = repo_root / "config" / "train" / "stage3.yaml"
    row = Row("T5_gap", 5)
    env = task_env_config(load_train_config(default).env, "T5_gap", 5, 1, 4)
    before = {k: v for k, v in dataclasses.asdict(env).items() if k not in FIELDS_SINCE_FINGERPRINTS}
    old_sha = hashlib.sha256(json.dumps(before, sort_keys=True, default=str).encode()).hexdigest()[:16]
    assert env_fingerprint(tmp_path, str(default), row, 1, 4, None) == old_sha
    on = tmp_path / "per_step.yaml"
    on.write_text(default.read_text().replace("env:\n", "env:\n  action_latency_per_step: true\n", 1))
    assert load_train_config(on).env.action_latency_per_step is True
    assert env_fingerprint(tmp_path, str(on), row, 1, 4, None) != old_sha
