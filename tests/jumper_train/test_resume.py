import json
import shutil
import signal
import subprocess
import sys
import time

import pytest
import torch


def _params(runner):
    return {k: v.clone() for k, v in runner.policy.state_dict().items()}


def test_resume_reproduces_the_next_iteration(repo_root, tmp_path, small_config):
    from jumper_train.runner import Runner

    cfg = small_config(repo_root, 0, n_envs=6, iterations=2, patch_len=6)
    a = Runner(cfg, tmp_path / "a", progress=False)
    ckpt = a.learn()
    saved = tmp_path / "saved.pt"
    shutil.copy(ckpt, saved)
    a.cfg = small_config(repo_root, 0, n_envs=6, iterations=3, patch_len=6)
    a.learn()

    b = Runner(small_config(repo_root, 0, n_envs=6, iterations=3, patch_len=6), tmp_path / "b", resume=str(saved),
               progress=False)
    assert b.iteration == 2
    b.learn()
    pa, pb = _params(a), _params(b)
    for k in pa:
        assert torch.equal(pa[k], pb[k]), f"{k} differs after resuming"
    ha, hb = a.logger.history[-1], b.logger.history[-1]
    for key in ("reward/total", "loss/value", "loss/surrogate", "train/learning_rate"):
        assert ha[key] == hb[key], key
    assert [r["iteration"] for r in b.logger.history] == [1, 2, 3]


def test_resume_keeps_the_actor_ema_or_starts_it_at_the_resumed_weights(repo_root, tmp_path, small_config, capsys):
    import dataclasses

    from jumper_train.runner import Runner

    cfg = dataclasses.replace(small_config(repo_root, 0, n_envs=6, iterations=2, patch_len=6), actor_ema_decay=0.9)
    a = Runner(cfg, tmp_path / "a", progress=False)
    ckpt = a.learn()
    b = Runner(cfg, tmp_path / "b", resume=str(ckpt), progress=False)
    for key, value in a.actor_ema.state_dict().items():
        assert torch.equal(b.actor_ema.state_dict()[key], value), key
    assert any(not torch.equal(v, b.policy.policy_module().state_dict()[k])
               for k, v in b.actor_ema.state_dict().items())  # an average, not the learner
    # a checkpoint of a run without it: the average starts from the learner it resumes
    plain = Runner(small_config(repo_root, 0, n_envs=6, iterations=2, patch_len=6), tmp_path / "c",
                   progress=False).learn()
    c = Runner(cfg, tmp_path / "d", resume=str(plain), progress=False)
    for key, value in c.policy.policy_module().state_dict().items():
        assert torch.equal(c.actor_ema.state_dict()[key], value), key
    assert "no actor EMA; it starts from the resumed weights" in capsys.readouterr().out
    # the other way round: a run resumed without the average from a checkpoint that has one says it drops it
    off = Runner(dataclasses.replace(cfg, actor_ema_decay=0.0), tmp_path / "e", resume=str(ckpt), progress=False)
    assert off.actor_ema is None and "moving average of the actor is dropped" in capsys.readouterr().out
    from jumper_train.config import ConfigError
    for bad in (1.0, -0.1):
        with pytest.raises(ConfigError, match="actor_ema_decay"):
            dataclasses.replace(cfg, actor_ema_decay=bad)


def test_sigterm_writes_a_checkpoint_that_resumes(repo_root, tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "jumper_train.cli", "stage", "0", "--envs", "4", "--iterations", "100000",
           "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=repo_root, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60
        metrics = out / "metrics.jsonl"
        while time.monotonic() < deadline and not (metrics.exists() and metrics.read_text().count("\n") >= 1):
            time.sleep(0.2)
        assert metrics.exists(), "training never logged an iteration"
        proc.send_signal(signal.SIGTERM)
        output, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, output.decode()
    ckpt = torch.load(out / "checkpoint.pt", weights_only=False)
    assert 1 <= ckpt["iteration"] < 100000
    done = ckpt["iteration"]
    resumed = subprocess.run([sys.executable, "-m", "jumper_train.cli", "stage", "0", "--resume",
                              str(out / "checkpoint.pt"), "--iterations", str(done + 1), "--out", str(out),
                              "--no-progress", "--no-video"], cwd=repo_root, capture_output=True, text=True, timeout=120)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    assert torch.load(out / "checkpoint.pt", weights_only=False)["iteration"] == done + 1
    rows = [json.loads(line)["iteration"] for line in (out / "metrics.jsonl").read_text().splitlines()]
    assert rows == list(range(1, done + 2))  # the log continues where the checkpoint was, without repeats
    assert (out / "policy.onnx").is_file()


def test_resume_with_a_kind_added_reassigns_the_kinds(repo_root, small_config):
    """A stage-2 run resumed with T5_gap added to its kinds: env i goes to kind i mod 4 from its next episode, its
    running episode finishes where it is, and the note says so; the same kinds resume untouched."""
    import dataclasses

    import numpy as np

    from jumper_train.env import JumperEnv

    cfg = small_config(repo_root, 2, n_envs=8)
    env_cfg = dataclasses.replace(cfg.env, curriculum=dataclasses.replace(cfg.env.curriculum, n_levels=2,
                                                                          init_max_level=1),
                                  terrain=dataclasses.replace(cfg.env.terrain,
                                                              kinds=("T3_rough", "T4_slope", "T4_stairs"),
                                                              kind_weights=()))
    old = JumperEnv(env_cfg, 2, seed=0)
    old.reset()
    state = old.state_dict()
    same = JumperEnv(env_cfg, 2, seed=0)
    same.load_state_dict(state)
    assert same.resume_note is None and same.kind_ids.tolist() == old.kind_ids.tolist()
    kinds = env_cfg.terrain.kinds + ("T5_gap",)
    grown = JumperEnv(dataclasses.replace(env_cfg, terrain=dataclasses.replace(env_cfg.terrain, kinds=kinds)), 2, 0)
    grown.load_state_dict(state)
    assert grown.kind_ids.tolist() == [i % 4 for i in range(8)]
    assert "T5_gap" in grown.resume_note and "reassigned" in grown.resume_note
    np.testing.assert_array_equal(grown.origin_w, old.origin_w)  # running episodes stay on their tiles
    for level in range(2):  # the old kinds' tiles did not move
        np.testing.assert_array_equal(grown.playground.origins_xy_m[level, :3], old.playground.origins_xy_m[level])
    legacy = {**state, "terrain_kinds": None}  # a checkpoint from before the field: judged by the kinds' count
    again = JumperEnv(dataclasses.replace(env_cfg, terrain=dataclasses.replace(env_cfg.terrain, kinds=kinds)), 2, 0)
    again.load_state_dict(legacy)
    assert again.kind_ids.tolist() == [i % 4 for i in range(8)] and "3 kinds" in again.resume_note


def test_resume_with_a_reward_term_replaced(repo_root, small_config):
    """A checkpoint whose config had a reward term that the new config replaced (stage 2: track_lin_vel_exp ->
    track_path_vel_exp) resumes: the old term's running sums are dropped, the new term's start from 0."""
    import numpy as np

    from jumper_train.env import JumperEnv

    cfg = small_config(repo_root, 1, n_envs=4)
    env = JumperEnv(cfg.env, 1, seed=0)
    env.reset()
    state = env.state_dict()
    state["episode_sums"] = {**state["episode_sums"], "track_lin_vel_exp_old": np.ones(4)}
    again = JumperEnv(cfg.env, 1, seed=0)
    again.load_state_dict(state)
    assert "track_lin_vel_exp_old" not in again.episode_sums


def _four_kinds(repo_root, small_config, n_levels: int, init_max_level: int):
    """A 10-env stage-2 env config on the four stage-2 kinds, equal shares."""
    import dataclasses

    cfg = small_config(repo_root, 2, n_envs=10)
    terrain = dataclasses.replace(cfg.env.terrain, kinds=("T3_rough", "T4_slope", "T4_stairs", "T5_gap"),
                                  kind_weights=())
    return dataclasses.replace(cfg.env, terrain=terrain, curriculum=dataclasses.replace(
        cfg.env.curriculum, n_levels=n_levels, init_max_level=init_max_level))


def test_resume_with_kind_weights_gives_each_kind_its_share(repo_root, small_config):
    """terrain.kind_weights: a resumed run with the last kind weighted 2 puts ~40 % of the envs on it, spread over
    the env indices; the note names the shares."""
    import dataclasses

    import numpy as np

    from jumper_train.env import JumperEnv, assign_kinds

    env_cfg = _four_kinds(repo_root, small_config, n_levels=2, init_max_level=1)
    terrain = env_cfg.terrain
    old = JumperEnv(env_cfg, 2, seed=0)
    old.reset()
    weighted = dataclasses.replace(env_cfg, terrain=dataclasses.replace(terrain, kind_weights=(1.0, 1.0, 1.0, 2.0)))
    env = JumperEnv(weighted, 2, seed=0)
    env.load_state_dict(old.state_dict())
    assert np.bincount(env.kind_ids, minlength=4).tolist() == [2, 2, 2, 4]
    assert "weights [] -> [1.0, 1.0, 1.0, 2.0]" in env.resume_note and "T5_gap 40%" in env.resume_note
    env.reset()
    again = JumperEnv(weighted, 2, seed=0)
    again.load_state_dict(env.state_dict())
    assert again.resume_note is None  # same kinds, same weights

    big = assign_kinds(512, 4, (1.0, 1.0, 1.0, 2.0))
    assert np.abs(np.bincount(big) - np.array([102.4, 102.4, 102.4, 204.8])).max() <= 2
    assert max(len(run) for run in np.split(big, np.flatnonzero(np.diff(big)) + 1)) <= 2  # interleaved, no block
    assert assign_kinds(8, 4).tolist() == [0, 1, 2, 3, 0, 1, 2, 3]  # equal shares: env i on kind i mod K


def test_kind_weights_must_match_the_kinds():
    import pytest

    from jumper_train.config import ConfigError, TerrainConfig

    with pytest.raises(ConfigError, match="one weight > 0 per kind"):
        TerrainConfig(kinds=("T3_rough", "T4_slope"), kind_weights=(1.0,))
    with pytest.raises(ConfigError, match="one weight > 0 per kind"):
        TerrainConfig(kinds=("T3_rough", "T4_slope"), kind_weights=(1.0, 0.0))


def test_an_env_moved_to_another_kind_on_resume_starts_its_curriculum_afresh(repo_root, small_config):
    """Kinds reassigned on resume: an env now on another kind starts there at levels 0..init_max_level with no
    streak (a slope level is no gap level); an env that kept its kind keeps its level and streaks."""
    import dataclasses

    import numpy as np

    from jumper_train.env import JumperEnv

    env_cfg = _four_kinds(repo_root, small_config, n_levels=10, init_max_level=0)
    terrain = env_cfg.terrain
    old = JumperEnv(env_cfg, 2, seed=0)
    old.reset()
    old.curriculum.levels[:] = 6
    old.curriculum.success_streak[:] = 1
    weighted = dataclasses.replace(env_cfg, terrain=dataclasses.replace(terrain, kind_weights=(1.0, 1.0, 1.0, 2.0)))
    env = JumperEnv(weighted, 2, seed=0)
    env.load_state_dict(old.state_dict())
    moved = env.kind_ids != old.kind_ids
    assert moved.any() and (~moved).any()
    assert (env.curriculum.levels[moved] == 0).all() and (env.curriculum.success_streak[moved] == 0).all()
    assert (env.curriculum.levels[~moved] == 6).all() and (env.curriculum.success_streak[~moved] == 1).all()
    assert f"{int(moved.sum())} envs on a new kind" in env.resume_note


def test_stage3_resumed_with_kind_weights_moves_envs_onto_the_stones(repo_root, small_config):
    """stones_2d (stage 3): kind weights [1, 2] on resume put ~2/3 of the envs on T6 (7 of 12). An env moved onto the
    stones gets the stone size axis and starts both axes afresh; one moved off them loses the axis; the next
    episode of each starts on its new kind's tile. Changing the kinds themselves is refused (the 2-D playground's
    columns follow them)."""
    import dataclasses

    import numpy as np
    import pytest

    from jumper_train.env import JumperEnv

    cfg = small_config(repo_root, 3, n_envs=12)
    env_cfg = dataclasses.replace(cfg.env, randomization=dataclasses.replace(cfg.env.randomization, enabled=False),
                                  terrain=dataclasses.replace(cfg.env.terrain, kind_weights=()))
    assert env_cfg.terrain.stones_2d and env_cfg.terrain.kinds == ("T5_gap", "T6_stones")
    old = JumperEnv(env_cfg, 3, seed=0)
    old.reset()
    stones = old._stones_kind
    old.curriculum.levels[:] = np.where(old.kind_ids[:, None] == stones, [[7, 6]], [[8, 0]])
    state = old.state_dict()

    weighted = dataclasses.replace(env_cfg, terrain=dataclasses.replace(env_cfg.terrain, kind_weights=(1.0, 2.0)))
    env = JumperEnv(weighted, 3, seed=0)
    env.load_state_dict(state)
    assert np.bincount(env.kind_ids, minlength=2).tolist() == [5, 7]
    assert env.resume_note.startswith("terrain kind weights changed on resume (weights [] -> [1.0, 2.0])")
    assert "T6_stones 58%" in env.resume_note
    np.testing.assert_array_equal(env.curriculum.active[:, 1], env.kind_ids == stones)
    moved = env.kind_ids != old.kind_ids
    kept = ~moved
    assert moved.any()
    init = env_cfg.curriculum.init_max_level
    assert (env.curriculum.levels[moved] <= init).all()
    assert (env.curriculum.levels[moved & (env.kind_ids != stones), 1] == 0).all()  # off the stones: no size axis
    np.testing.assert_array_equal(env.curriculum.levels[kept], old.curriculum.levels[kept])
    env.reset()
    rows, cols = env._tiles(np.arange(env.n))
    on_stones = cols >= env._first_stones_column
    np.testing.assert_array_equal(on_stones, env.kind_ids == stones)
    np.testing.assert_array_equal(env.origin_w[:, :2], env.playground.origins_xy_m[rows, cols])

    grown = dataclasses.replace(env_cfg, terrain=dataclasses.replace(env_cfg.terrain, kinds=("T5_gap", "T6_stones",
                                                                                              "T3_rough")))
    with pytest.raises(ValueError, match="not supported with stones_2d"):
        JumperEnv(grown, 3, seed=0).load_state_dict(state)
