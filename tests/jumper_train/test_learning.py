import numpy as np


def test_short_stage0_run_improves_its_return(repo_root, tmp_path, small_config):
    """40 iterations of 32 envs (32k env steps, ~15 s): the mean reward per env step must clearly rise.

    Per-step reward rather than episode return: episodes get longer as the policy learns to stay up, which makes
    the episode return of a still-negative reward fall while the policy improves.
    """
    from jumper_train.runner import Runner

    runner = Runner(small_config(repo_root, 0, n_envs=32, iterations=40, patch_len=25), tmp_path, progress=False)
    runner.learn()
    rewards = np.array([row["reward/total"] for row in runner.logger.history])
    first, last = rewards[:10].mean(), rewards[-10:].mean()
    assert last > first + 0.3 * abs(first), f"mean reward per step {first:.4f} -> {last:.4f}"
    assert (tmp_path / "training_curves.png").stat().st_size > 10_000
    assert (tmp_path / "tb").is_dir()
