import dataclasses

import numpy as np
import pytest
import torch

from jumper_train.jumpstart import JumpStartConfig, JumpStartSchedule


def test_schedule_matches_the_paper_formula_with_env_scaled_interval():
    s = JumpStartSchedule(JumpStartConfig(n0_patches=2, patch_len=25, m_paper_iterations=300, n_paper_envs=4096), 512)
    # m = 300 * 4096 / 512 = 2400: the env steps between drops equal the paper's 300 * 4096 * 25
    assert s.interval_iterations == 2400
    assert [s.n_guide_patches(it) for it in (0, 2399, 2400, 4799, 4800, 10**6)] == [2, 2, 1, 1, 0, 0]
    paper = JumpStartSchedule(JumpStartConfig(), 4096)
    assert paper.interval_iterations == 300
    short = JumpStartSchedule(JumpStartConfig(interval_iterations=50), 512)
    assert [short.n_guide_patches(it) for it in (49, 50, 100)] == [2, 1, 0]


def test_guide_mask_follows_the_patch_index_within_the_episode():
    s = JumpStartSchedule(JumpStartConfig(n0_patches=2, patch_len=25, m_paper_iterations=1, n_paper_envs=1), 1)
    steps = np.array([0, 24, 25, 49, 50, 499])
    assert s.guide_mask(0, steps).tolist() == [True, True, True, True, False, False]
    assert s.guide_mask(1, steps).tolist() == [True, True, False, False, False, False]
    assert not s.guide_mask(2, steps).any()


def test_guided_rollout_executes_guide_actions_in_the_first_patches(repo_root, tmp_path, stage0_policy, small_config):
    import onnxruntime as ort

    from jumper_train.runner import Runner

    patch = 5
    cfg = small_config(repo_root, 1, n_envs=6, iterations=3, patch_len=patch)
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(  # every episode from its first step
        cfg.env, init=dataclasses.replace(cfg.env.init, random_initial_episode_step=False)))
    n0 = cfg.jumpstart.n0_patches
    runner = Runner(cfg, tmp_path, guide=stage0_policy, progress=False)
    assert n0 >= 2 and runner.schedule.n_guide_patches(0) == n0
    guide = ort.InferenceSession(stage0_policy, providers=["CPUExecutionProvider"])
    start = 0
    for term in runner.env.contract.observation_terms:
        if term.name == "velocity_command":
            command = slice(start, start + term.dim)
        start += term.dim
    for iteration in range(3):
        runner.iteration = iteration
        start_steps = runner.env.episode_step.copy()
        runner.collect()
        s = runner.storage
        for t in range(patch):
            step_in_episode = start_steps + t  # no episode ends this early: the stand-up cannot fail in 15 steps
            guided = step_in_episode < n0 * patch
            assert (s.learner_mask[t].numpy() == (~guided)).all(), f"iteration {iteration} step {t}"
            guide_obs = s.obs[t].numpy().copy()
            guide_obs[:, command] = 0.0  # a stage-0 guide is given a zero command (it never saw another)
            want = guide.run(["actions"], {"obs": guide_obs})[0]
            got = s.actions[t].numpy()
            if guided.any():
                assert np.allclose(got[guided], want[guided], atol=1e-5), "guide actions were not executed"
            if (~guided).any():
                assert not np.allclose(got[~guided], want[~guided], atol=1e-2), "learner steps used the guide"
        s.clear()


def test_stage1_without_guide_fails_clearly(repo_root, tmp_path, small_config):
    from jumper_train.runner import Runner

    with pytest.raises(ValueError, match="needs --guide"):
        Runner(small_config(repo_root, 1), tmp_path, progress=False)


def test_guide_with_other_gains_is_refused(repo_root, tmp_path, stage0_policy, small_config):
    from jumper_train.runner import Runner

    cfg = small_config(repo_root, 1, physics={"timestep_s": 0.004, "decimation": 5, "kp": 20.0, "kd": 0.5})
    with pytest.raises(ValueError, match="PD gains"):
        Runner(cfg, tmp_path, guide=stage0_policy, progress=False)


def test_final_patch_decays_one_step_at_a_time_from_when_n_t_reaches_one():
    cfg = JumpStartConfig(n0_patches=3, patch_len=25, interval_iterations=100, final_patch_decay_iterations=50)
    s = JumpStartSchedule(cfg, n_envs=512)
    # the staircase until n_t = 1 (it 200), then 25 -> 0 steps over 50 iterations: one step per 2 iterations
    assert [s.guide_steps(it) for it in (0, 99, 100, 199, 200, 201, 202, 225, 248, 249, 250, 10**6)] == \
        [75, 75, 50, 50, 25, 25, 24, 13, 1, 1, 0, 0]
    assert [s.n_guide_patches(it) for it in (199, 200, 225, 249, 250)] == [2, 1, 1, 1, 0]
    steps = np.arange(30)
    assert s.guide_mask(225, steps).tolist() == [True] * 13 + [False] * 17
    # without the option the last patch goes at once, at n0 * m
    plain = JumpStartSchedule(dataclasses.replace(cfg, final_patch_decay_iterations=None), n_envs=512)
    assert [plain.guide_steps(it) for it in (249, 299, 300)] == [25, 25, 0]


def test_final_patch_decay_rejects_non_positive_iterations():
    with pytest.raises(ValueError, match="final_patch_decay_iterations"):
        JumpStartConfig(final_patch_decay_iterations=0)


def test_stage2_guide_with_heightmaps_drives_a_stage3_goal_learner(repo_root, tmp_path, small_config):
    """The stage 2 -> 3 hand-over: the guide sees its own heightmaps and a velocity command made from the goal."""
    from jumper_policy.contract import read_from_onnx
    from jumper_train.export import export_run
    from jumper_train.runner import Runner

    cfg2 = dataclasses.replace(small_config(repo_root, 2, n_envs=2, iterations=1, patch_len=3), baseline="scratch")
    guide = export_run(Runner(cfg2, tmp_path / "s2", progress=False).learn(), tmp_path / "s2" / "policy.onnx")
    names = [t.name for t in read_from_onnx(guide).observation_terms]
    assert "height_body" in names and "velocity_command" in names and "goal_command" not in names

    patch = 3
    cfg3 = small_config(repo_root, 3, n_envs=2, iterations=1, patch_len=patch)
    cfg3 = dataclasses.replace(cfg3, env=dataclasses.replace(
        cfg3.env, init=dataclasses.replace(cfg3.env.init, random_initial_episode_step=False)))
    runner = Runner(cfg3, tmp_path / "s3", guide=str(guide), progress=False)
    assert [t.name for t in runner.env.contract.observation_terms].count("goal_command") == 1
    inputs = runner.env.observation_inputs(*(runner.guide.contract.height_grid_body,
                                             runner.guide.contract.height_grid_foot))
    # the goal lies ahead along +x at the start: the guide is asked to go forward at about goal_speed_mps
    assert (inputs.velocity_command[:, 0] > 0.1).all()
    runner.collect()
    assert (runner.storage.learner_mask.numpy() == 0.0).all()  # every step of the first patches is the guide's
    assert np.isfinite(runner.storage.actions.numpy()).all()


def test_guide_actions_beyond_the_clip_stay_raw_where_the_targets_agree(stage0_policy):
    """A policy driven through GuidePolicy sees its raw last action beyond the clip, as the env and the controller
    give it (a stage-3 learner probed alone fell at every level-0 trench when fed its clipped last action)."""
    from jumper_policy.contract import read_from_onnx
    from jumper_policy.observations import action_to_joint_targets
    from jumper_train.jumpstart import GuidePolicy

    own = read_from_onnx(stage0_policy)
    clip = own.action_clip
    actions = np.array([[0.5, -clip - 1.5, clip + 2.0] + [0.0] * 9])
    same = GuidePolicy(stage0_policy, own)
    np.testing.assert_allclose(same.to_learner_actions(actions), actions)
    np.testing.assert_allclose(same.to_guide_actions(actions), actions)
    # a learner with twice the action scale: the guide's clipped targets are kept, beyond its clip too
    wide = dataclasses.replace(own, action_scale=tuple(2.0 * s for s in own.action_scale), action_clip=clip)
    other = GuidePolicy(stage0_policy, wide)
    np.testing.assert_allclose(action_to_joint_targets(wide, other.to_learner_actions(actions)),
                               action_to_joint_targets(own, actions), atol=1e-9)
    inside = np.linspace(-clip, clip, 12)[None]  # within the guide's clip the two maps invert each other
    np.testing.assert_allclose(other.to_guide_actions(other.to_learner_actions(inside)), inside)
