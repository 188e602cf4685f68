import dataclasses

import numpy as np
import torch


def test_pretrained_init_reproduces_the_previous_policy_on_shared_terms(repo_root, tmp_path, small_config,
                                                                        stage0_policy):
    """Stage 2 (adds heightmaps) initialised from a stage-1 checkpoint acts exactly like it, whatever the maps."""
    import dataclasses

    from jumper_train.runner import Runner

    s1 = Runner(small_config(repo_root, 1, n_envs=4, iterations=1, patch_len=5), tmp_path / "s1",
                guide=stage0_policy, progress=False)
    ckpt = s1.learn()
    cfg2 = dataclasses.replace(small_config(repo_root, 2, n_envs=4, iterations=1, patch_len=5), baseline="pretrained")
    s2 = Runner(cfg2, tmp_path / "s2", guide=str(ckpt), progress=False)
    assert s2.guide is None  # the pretrained baseline has no guide actions
    obs2 = torch.from_numpy(s2.obs.copy())
    # the stage-2 observation is stage 1's followed by the two heightmaps: give them any values
    d1 = s1.env.obs_dim
    assert [t.name for t in s2.env.contract.observation_terms][-2:] == ["height_body", "height_foot"]
    obs2[:, d1:] = torch.randn(obs2.shape[0], obs2.shape[1] - d1)
    with torch.no_grad():
        got = s2.policy.action_mean(obs2)
        want = s1.policy.action_mean(obs2[:, :d1])
    assert torch.allclose(got, want, atol=1e-6)
    assert torch.equal(s2.policy.log_std, s1.policy.log_std)


def test_checkpoint_works_as_a_guide(repo_root, tmp_path, small_config, stage0_policy):
    from jumper_train.runner import Runner

    s0 = Runner(small_config(repo_root, 0, n_envs=4, iterations=1, patch_len=5), tmp_path / "s0", progress=False)
    ckpt = s0.learn()
    cfg1 = small_config(repo_root, 1, n_envs=4, iterations=1, patch_len=5)
    cfg1 = dataclasses.replace(cfg1, env=dataclasses.replace(  # every episode from its first step
        cfg1.env, init=dataclasses.replace(cfg1.env.init, random_initial_episode_step=False)))
    s1 = Runner(cfg1, tmp_path / "s1", guide=str(ckpt), progress=False)
    s1.collect()
    assert (s1.storage.learner_mask == 0).all()  # every step of the first patch was the guide's
    with torch.no_grad():
        obs = s1.storage.obs[0].clone()
        start = 0
        for term in s1.env.contract.observation_terms:
            if term.name == "velocity_command":
                obs[:, start:start + term.dim] = 0.0  # a stage-0 guide gets a zero command
            start += term.dim
        want = s0.policy.action_mean(obs).numpy()
    assert np.allclose(s1.storage.actions[0].numpy(), want, atol=1e-5)
