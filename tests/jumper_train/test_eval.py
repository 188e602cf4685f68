import dataclasses
import json

import pytest


def test_eval_writes_paper_metrics_in_range(tmp_path, stage0_policy):
    from jumper_train.eval import evaluate, write_report

    result = evaluate(stage0_policy, terrain="flat", level=0, episodes=3)
    assert result["episodes"] == 3 and result["stage"] == 0
    for key in ("R_rear", "R_front", "P_base", "T_vel", "H_hold"):
        assert 0.0 <= result["metrics"][key]["mean"] <= 1.0, key
    assert result["metrics"]["P_mono"] is None and result["metrics"]["T_reach"] is None  # not applied at stage 0
    assert 0.0 <= result["success_pct"]["mean"] <= 100.0
    assert sum(result["ended_by"].values()) == 3  # every episode's ending counted once
    assert result["action_latency_ms"] == pytest.approx([0.0, 8.0])  # stage0.yaml's range
    json_path, md_path = write_report(result, tmp_path)
    assert json.loads(json_path.read_text())["level"] == 0
    assert "| 0 | flat |" in md_path.read_text()
    assert "Episodes ended by: " in md_path.read_text()


def test_eval_refuses_a_policy_of_another_stage_config(repo_root, stage0_policy):
    from jumper_train.eval import evaluate

    with pytest.raises(ValueError, match="does not match"):
        evaluate(stage0_policy, episodes=1, config=repo_root / "config/train/stage2.yaml")


def test_stage0_success_is_the_handstand_held_over_the_last_5_s(repo_root, small_config):
    """Issue 6's stage-0 bar: a full episode whose last 5 s all have the rear feet up and the body pitched down."""
    import numpy as np

    from jumper_train.env import JumperEnv

    env = JumperEnv(small_config(repo_root, 0, n_envs=3).env, 0, seed=3)
    env.reset()
    window = round(env.cfg.metrics.hold_window_s / env.dt)
    env.metric_sums["hold_steps"][:] = window
    env.metric_sums["hold_ok"][:] = [window, window - 1, window]
    ids = np.arange(3)
    time_out = np.array([True, True, False])
    records = env._finish_episodes(ids, ~time_out, np.zeros(3, bool), time_out, env._state(), {})
    assert [r["success"] for r in records] == [True, False, False]  # held / one step down / fell before the end
    assert records[0]["H_hold"] == 1.0 and records[1]["H_hold"] < 1.0


def test_t1_evaluates_zero_commands_and_t2_moving_ones(repo_root, small_config):
    import numpy as np

    from jumper_train.env import JumperEnv
    from jumper_train.eval import task_commands

    cfg = small_config(repo_root, 1, n_envs=32).env
    assert 0.0 < cfg.commands.zero_fraction < 1.0  # the training mix
    speeds = {}
    for task in ("T1_balancing", "T2_hopping", "flat"):
        env = JumperEnv(dataclasses.replace(cfg, commands=task_commands(cfg.commands, task)), 1, seed=5)
        env.reset()
        speeds[task] = np.linalg.norm(env.command, axis=1)
    assert np.all(speeds["T1_balancing"] == 0.0)
    assert np.all(speeds["T2_hopping"] > 0.0)
    assert np.any(speeds["flat"] == 0.0) and np.any(speeds["flat"] > 0.0)


def test_stage2_terrains_evaluate_moving_commands_on_their_own_ground(repo_root, small_config):
    import numpy as np

    from jumper_train.env import JumperEnv
    from jumper_train.eval import task_commands, terrain_kinds

    cfg = small_config(repo_root, 2, n_envs=32).env
    assert cfg.commands.zero_fraction > 0.0  # stage 2 trains with some standing episodes
    for task in ("T3_rough", "T4_slope", "T4_stairs", "T5_gap"):
        assert terrain_kinds(task) == (task,)
        env_cfg = dataclasses.replace(cfg, commands=task_commands(cfg.commands, task),
                                      terrain=dataclasses.replace(cfg.terrain, kinds=terrain_kinds(task),
                                                                  kind_weights=()))
        env = JumperEnv(env_cfg, 2, seed=5)
        env.reset()
        assert np.all(env.command[:, 0] >= 0.2), task  # every episode is asked to move forward
    assert terrain_kinds("flat") == terrain_kinds("T1_balancing") == terrain_kinds("T2_hopping") == ()


def test_levels_parse_lists_and_ranges_and_name_a_bad_one():
    from jumper_train.eval import parse_levels

    assert parse_levels("3") == (3,) and parse_levels(4) == (4,)
    assert parse_levels("6,0,3,3") == (0, 3, 6)
    assert parse_levels("0-4") == (0, 1, 2, 3, 4) and parse_levels("0-2,7") == (0, 1, 2, 7)
    for bad in ("0-12", "x", "5-2", "-1", ""):
        with pytest.raises(ValueError, match="--level"):
            parse_levels(bad)


def test_level_reached_is_the_top_of_the_unbroken_run_of_passing_levels():
    from jumper_train.eval import level_reached, levels_markdown

    def res(level, pct):
        return {"level": level, "success_pct": {"mean": pct}, "policy": "p.onnx", "terrain": "T3_rough",
                "episodes": 100, "seed": 10_000, "mean_episode_length_s": 12.0}

    assert level_reached([res(0, 90), res(3, 60), res(6, 40), res(9, 70)], 50.0) == 3  # 9 passes, 6 below it not
    assert level_reached([res(6, 10), res(0, 95)], 50.0) == 0  # sorted by level, not by order given
    assert level_reached([res(0, 49)], 50.0) is None
    table = levels_markdown([res(0, 90), res(3, 20)], 50.0)
    assert "level reached (success >= 50 % there and at every level below): 0" in table
    assert "| 3 | 20% | 12.0 s | - |" in table  # no goal_entry: a velocity policy (or an older report)


def test_entry_times_count_the_late_arrivals_that_ran_out_of_time_in_the_hold():
    from jumper_train.eval import entry_times, entry_words, levels_markdown

    def rec(entry, success=False, time_out=False):
        return {"goal_entry_s": entry, "success": success, "time_out": time_out}

    records = [rec(10.0, success=True), rec(12.0, success=True), rec(16.0, time_out=True), rec(None, time_out=True),
               rec(None), rec(14.0, time_out=True)]  # the last entered in time but left the strip again
    entry = entry_times(records, episode_s=20.0, hold_s=5.0)
    assert entry["entered"] == 4 and entry["median_s"] == pytest.approx(13.0)
    assert entry["latest_in_time_s"] == 15.0
    assert entry["time_outs_entered_late"] == 1 and entry["time_outs_never_entered"] == 1
    words = entry_words(entry, 6)
    assert words.startswith("Goal region entered in 4 of 6 episodes, 13.0 s after the start")
    assert "Time-outs: 1 entered too late, 1 never." in words
    assert entry_words(entry_times([rec(None)], 20.0, 5.0), 1) == "Goal region entered in 0 of 1 episodes."
    row = {"level": 0, "success_pct": {"mean": 50.0}, "policy": "p.onnx", "terrain": "T5_gap", "episodes": 6,
           "seed": 1, "mean_episode_length_s": 15.0, "goal_entry": entry}
    assert "| 0 | 50% | 15.0 s | 4 at 13.0 s |" in levels_markdown([row], 50.0)


def test_eval_cli_sweeps_levels(repo_root, tmp_path, stage0_policy):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "jumper_train.cli", "eval", stage0_policy, "--level", "0,1",
                          "--episodes", "2", "--out", str(tmp_path)], cwd=repo_root, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in tmp_path.glob("*.json")) == ["eval_stage0_flat_L0.json", "eval_stage0_flat_L1.json"]
    assert out.stdout.count("level reached") == 1 and "Level sweep of" in out.stdout  # said once, in the table
    bad = subprocess.run([sys.executable, "-m", "jumper_train.cli", "eval", stage0_policy, "--level", "0-12",
                          "--out", str(tmp_path)], cwd=repo_root, capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "levels must be in 0..9" in bad.stderr


def test_eval_video_shows_the_evaluated_terrain(repo_root, tmp_path, stage0_policy):
    """eval --video records on the evaluated terrain at the last level (not the stage's first kind), --video-s long."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "jumper_train.cli", "eval", stage0_policy, "--terrain", "T5_gap",
                          "--level", "3", "--episodes", "1", "--video", "--video-s", "0.4", "--out", str(tmp_path)],
                         cwd=repo_root, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    if "no video" in out.stdout:
        pytest.skip(out.stdout.strip().splitlines()[-1])
    from PIL import Image

    with Image.open(tmp_path / "eval_stage0_T5_gap_L3.gif") as gif:
        assert gif.n_frames == 10  # 25 fps for 0.4 s


def test_probe_guide_runs_an_earlier_policy_alone_in_a_later_stage(repo_root, stage0_policy):
    """A stage-0 policy in the stage-2 env on a gap tile: every episode is accounted for by how it ended."""
    from jumper_train.eval import probe_guide

    r = probe_guide(stage0_policy, 2, "T5_gap", level=6, episodes=3)
    assert r["episodes"] == 3 and sum(r["ended_by"].values()) == 3
    assert 0.0 <= r["success_pct"] <= 100.0 and r["tile_features"]["gap_m"] > 0.1  # stage 2: 5 cm at 0, 10 at 1-5
    q = r["x_max_m_quantiles"]
    assert q[0.1] <= q[0.5] <= q[0.9]
    with pytest.raises(ValueError, match="episodes"):
        probe_guide(stage0_policy, 2, "T5_gap", episodes=0)


def test_probe_guide_cli_probes_each_listed_level(repo_root, stage0_policy):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "jumper_train.cli", "probe-guide", stage0_policy, "--stage", "2",
                          "--terrain", "T5_gap", "--level", "0,6", "--episodes", "2"], cwd=repo_root,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    heads = [line for line in out.stdout.splitlines() if "alone in the stage-2 env" in line]
    assert len(heads) == 2 and "T5_gap level 0," in heads[0] and "T5_gap level 6," in heads[1]
    widths = [line for line in out.stdout.splitlines() if line.strip().startswith("tile: gap_m")]
    assert widths[0].startswith("  tile: gap_m 0.05,") and not widths[1].startswith("  tile: gap_m 0.05,")
    bad = subprocess.run([sys.executable, "-m", "jumper_train.cli", "probe-guide", stage0_policy, "--stage", "2",
                          "--level", "3-1"], cwd=repo_root, capture_output=True, text=True, timeout=120)
    assert bad.returncode != 0 and "level" in bad.stderr


def test_eval_records_the_config_and_the_tile_it_ran_on(repo_root, tmp_path):
    """A level means what its config says: a report names the config and the tile's realised features."""
    from jumper_train.eval import evaluate, write_report

    import yaml

    config = yaml.safe_load((repo_root / "config/train/stage2.yaml").read_text())
    config["env"]["terrain"]["params"]["gap"]["gap_m"] = [[0, 0.30], [9, 0.60]]
    wide = tmp_path / "stage2_wide_gaps.yaml"
    wide.write_text(yaml.safe_dump(config))
    policy = repo_root / "models/policies/stage2/policy.onnx"
    default = evaluate(policy, terrain="T5_gap", level=0, episodes=1, seed=7)
    custom = evaluate(policy, terrain="T5_gap", level=0, episodes=1, seed=7, config=wide)
    assert default["config"] == "config/train/stage2.yaml" and custom["config"] == str(wide.resolve())
    assert default["tile_features"]["gap_m"] == pytest.approx(0.05)
    assert custom["tile_features"]["gap_m"] == pytest.approx(0.30)
    _, md_path = write_report(custom, tmp_path / "eval")
    text = md_path.read_text()
    assert str(wide.resolve()) in text and "gap_m 0.3" in text
    # both rows in one folder: the other config's report carries its name
    default_json, _ = write_report(default, tmp_path / "eval")
    assert md_path.name == "eval_stage2_T5_gap_L0_stage2_wide_gaps.md"
    assert default_json.name == "eval_stage2_T5_gap_L0.json" and md_path.exists()


def test_endings_count_the_terminations_and_name_an_illegal_contacts_bodies():
    from jumper_train.eval import endings, endings_words

    records = [{"ended_by": ["illegal_contact"], "forbidden_contacts": ["FL_calf"]},
               {"ended_by": ["illegal_contact"], "forbidden_contacts": ["FL_calf"]},
               {"ended_by": ["illegal_contact", "non_stance_foot_contact"], "forbidden_contacts": ["base", "FR_calf"]},
               {"ended_by": ["goal_reached"], "forbidden_contacts": []},
               {"ended_by": ["illegal_contact"]},  # a record from before the bodies were recorded
               {"ended_by": []}]
    counts = endings(records)
    assert counts == {"illegal_contact (FL_calf)": 2, "?": 1, "goal_reached": 1, "illegal_contact": 1,
                      "illegal_contact (base, FR_calf)+non_stance_foot_contact": 1}
    assert list(counts)[0] == "illegal_contact (FL_calf)"  # most frequent first
    assert endings_words({"goal_reached": 3, "?": 1}) == "goal_reached 3, ? 1"


def test_the_paper_ramps_eval_config_is_the_shipped_policys_without_our_ramps(repo_root):
    """eval/paper/stage3_paper_ramps_it17250.yaml (the paper rows of the card) is the config the shipped stage-3
    checkpoint trained under with the paper's Table IV levels: only the trench ramps and the stones' ramps are
    dropped. (config/train/stage3.yaml goes on ahead of the shipped policy while training continues.)"""
    import dataclasses

    import torch

    from jumper_train.config import load_train_config, train_config_from_dict

    ckpt = torch.load(repo_root / "models/policies/stage3/checkpoint.pt", map_location="cpu", weights_only=False)
    ours = train_config_from_dict(ckpt["config"])
    paper = load_train_config(repo_root / "models/policies/stage3/eval/paper/stage3_paper_ramps_it17250.yaml")
    mine = dict(ours.env.terrain.params)
    mine["gap"] = {"start_platform_m": mine["gap"]["start_platform_m"]}
    mine["stones"] = {"start_platform_m": mine["stones"]["start_platform_m"]}
    assert paper.env.terrain.params == mine
    same_terrain = dataclasses.replace(ours.env.terrain, params=paper.env.terrain.params)
    assert paper.env == dataclasses.replace(ours.env, terrain=same_terrain)
    assert paper.ppo == ours.ppo and paper.network == ours.network


def test_eval_goals_sit_at_the_strip_unless_an_offset_is_asked_for(repo_root, small_config):
    """Training draws the goal 0-2 m past the strip (stage3.yaml); eval puts it at the strip's centre, or exactly
    --goal-offset-m past it with the next level's tile built, so that the goal region has ground under it."""
    import numpy as np

    from jumper_train.env import JumperEnv
    from jumper_train.eval import markdown, task_env_config

    cfg = small_config(repo_root, 3, n_envs=4).env
    for offset, rows in ((None, 6), (1.5, 7)):
        env = JumperEnv(task_env_config(cfg, "T5_gap", 5, 10_000, 4, goal_offset_m=offset), 3, seed=0)
        env.curriculum.levels[:] = 5
        env.reset()
        assert env.playground.n_levels == rows
        strip, half = env.playground.goals_for(np.full(4, 5), np.zeros(4, dtype=np.int64))
        np.testing.assert_allclose(env.goal_w[:, 0] - strip[:, 0], 0.0 if offset is None else offset)
        # the moved region ends on the next tile's start platform, inside the playground
        assert np.all(env.goal_w[:, 0] + half[:, 0] <= rows * env.playground.tile_size_xy_m[0])
    with pytest.raises(ValueError, match="level must be <= 8"):
        task_env_config(cfg, "T5_gap", 9, 10_000, 4, goal_offset_m=1.0)
    with pytest.raises(ValueError, match="must be >= 0"):
        task_env_config(cfg, "T5_gap", 5, 10_000, 4, goal_offset_m=-1.0)
    result = {"policy": "p.onnx", "stage": 3, "terrain": "T5_gap", "level": 5, "seed": 1, "episodes": 1,
              "config": "config/train/stage3.yaml", "goal_offset_m": 1.5, "mean_episode_length_s": 1.0,
              "success_pct": {"mean": 0.0, "std": 0.0}, "metrics": {k: None for k in (
                  "R_rear", "R_front", "P_base", "P_mono", "T_vel", "T_reach", "H_hold")}}
    assert "the goal 1.5 m past the strip's centre" in markdown(result)


def test_a_shipped_policy_is_evaluated_under_its_cards_config_once_the_stage_config_moved_on(repo_root, tmp_path,
                                                                                               capsys, monkeypatch):
    """The stage config trains on, e.g. with a goal_command parameter the shipped policy's contract does not have
    (stage3.yaml did so from 11290 while 10604 was shipped): eval then takes the config from the card beside the
    policy (and says so); without a card it refuses, naming the field. Here the stage config moves on in a copy."""
    import shutil

    from jumper_train import eval as eval_module
    from jumper_train.eval import evaluate, write_report

    moved_on = tmp_path / "config"
    moved_on.mkdir()
    text = (repo_root / "config/train/stage3.yaml").read_text()
    assert "{name: goal_command, params: {max_distance_m: 10.0}}" in text
    (moved_on / "stage3.yaml").write_text(text.replace("max_distance_m: 10.0}", "max_distance_m: 12.0}"))
    monkeypatch.setattr(eval_module, "CONFIG_DIR", moved_on)

    shipped = repo_root / "models/policies/stage3"
    r = evaluate(shipped / "policy.onnx", terrain="T5_gap", level=5, episodes=1, seed=3)
    assert r["config"] == "models/policies/stage3/card.json"
    assert "has moved on" in capsys.readouterr().out
    json_path, _ = write_report(r, tmp_path)
    assert json_path.name == "eval_stage3_T5_gap_L5_card.json"
    bare = tmp_path / "bare"
    bare.mkdir()
    shutil.copy(shipped / "policy.onnx", bare / "policy.onnx")
    with pytest.raises(ValueError, match="observation_terms differ"):
        evaluate(bare / "policy.onnx", terrain="T5_gap", level=5, episodes=1, seed=3)


def test_eval_latency_is_the_configs_unless_asked_for_and_the_report_says_which(repo_root, small_config):
    """Training's latency range moves (stage3.yaml: 0-8 ms, then 0-12 ms from 13875); --latency-ms pins the rows to
    one range so that they stay comparable, and the report names the range it ran under."""
    import argparse
    import math

    from jumper_train.cli import _latency_range
    from jumper_train.config import ConfigError
    from jumper_train.env import JumperEnv
    from jumper_train.eval import markdown, task_env_config

    cfg = small_config(repo_root, 3, n_envs=8).env
    assert task_env_config(cfg, "T5_gap", 5, 10_000, 8).action_latency_s == cfg.action_latency_s
    pinned = task_env_config(cfg, "T5_gap", 5, 10_000, 8, latency_ms=(0.0, 8.0))
    assert pinned.action_latency_s == (0.0, 0.008)
    env = JumperEnv(task_env_config(cfg, "T5_gap", 5, 10_000, 8, latency_ms=(8.0, 8.0)), 3, seed=0)
    env.reset()
    assert env.latency_range_substeps == (2, 2) and (env.latency_substeps == 2).all()  # 4 ms physics steps
    rounded = JumperEnv(task_env_config(cfg, "T5_gap", 5, 10_000, 8, latency_ms=(3.0, 3.0)), 3, seed=0)
    assert rounded.latency_range_substeps == (1, 1)  # 3 ms runs as one 4 ms step: the report says 4
    for bad in ((8.0, 4.0), (-1.0, 2.0), (0.0, math.inf)):
        with pytest.raises(ConfigError, match="action_latency_s"):
            task_env_config(cfg, "T5_gap", 5, 10_000, 8, latency_ms=bad)
    assert _latency_range("0,8") == (0.0, 8.0) and _latency_range("6") == (6.0, 6.0)
    for bad in ("8,4", "a,b", "1,2,3", "-1"):
        with pytest.raises(argparse.ArgumentTypeError, match="LOW,HIGH"):
            _latency_range(bad)
    result = {"policy": "p.onnx", "stage": 3, "terrain": "T5_gap", "level": 5, "seed": 1, "episodes": 1,
              "config": "config/train/stage3.yaml", "action_latency_ms": [0.0, 8.0], "mean_episode_length_s": 1.0,
              "success_pct": {"mean": 0.0, "std": 0.0}, "metrics": {k: None for k in (
                  "R_rear", "R_front", "P_base", "P_mono", "T_vel", "T_reach", "H_hold")}}
    assert "command latency 0-8 ms (drawn per episode)" in markdown(result)
