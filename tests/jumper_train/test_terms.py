import dataclasses

import numpy as np
import pytest

from jumper_train.config import train_config_from_dict
from jumper_train.configio import ConfigError
from jumper_train.terms import RewardManager, TermConfig, TerminationConfig, TerminationManager


def test_unknown_reward_name_fails_at_start_up():
    with pytest.raises(ValueError, match="unknown reward term 'tracking_lin_vel'"):
        RewardManager((TermConfig("tracking_lin_vel", 1.0),))


def test_unknown_parameter_fails_at_start_up():
    with pytest.raises(ValueError, match=r"unknown params \['sigma'\]"):
        RewardManager((TermConfig("track_lin_vel_exp", 1.0, {"sigma": 0.5}),))


def test_unknown_termination_fails_at_start_up():
    with pytest.raises(ValueError, match="unknown termination term 'fell'"):
        TerminationManager((TerminationConfig("fell"),))


def test_config_rejects_unknown_keys_and_terms(repo_root):
    import yaml

    data = yaml.safe_load((repo_root / "config/train/stage0.yaml").read_text())
    bad = dict(data, env=dict(data["env"], n_env=3))
    with pytest.raises(ConfigError, match="unknown key.*n_env"):
        train_config_from_dict(bad)
    bad = dict(data, env=dict(data["env"], rewards=data["env"]["rewards"] + [{"name": "no_such_term"}]))
    with pytest.raises(ValueError, match="no_such_term"):
        train_config_from_dict(bad)


def make_env(repo_root, small_config, **changes):
    from jumper_train.env import JumperEnv

    cfg = small_config(repo_root, 0, n_envs=6, **changes)
    return JumperEnv(cfg.env, 0, seed=3)


def test_total_reward_is_the_sum_of_weighted_dt_scaled_terms(repo_root, small_config):
    env = make_env(repo_root, small_config)
    env.reset()
    rng = np.random.default_rng(0)
    for _ in range(5):
        result = env.step(rng.normal(size=(6, 12)))
    total = sum(result.reward_terms.values())
    assert np.allclose(result.reward, total)
    # each logged part is weight * raw term * dt: recompute one by hand from the state
    state = env._state()
    raw = np.sum(np.square(state.action - state.last_action), axis=1)
    assert np.allclose(result.reward_terms["action_rate_l2"], -0.01 * raw * env.dt)


def test_weight_zero_disables_a_term(repo_root, small_config):
    from jumper_train.config import load_train_config

    cfg = load_train_config(repo_root / "config/train/stage0.yaml")
    rewards = tuple(dataclasses.replace(t, weight=0.0) if t.name == "collision_count" else t
                    for t in cfg.env.rewards)
    manager = RewardManager(rewards)
    assert "collision_count" not in manager.names and "action_rate_l2" in manager.names


def test_flipped_robot_terminates_with_the_termination_penalty(repo_root, small_config):
    env = make_env(repo_root, small_config)
    env.reset()
    qpos = env.backend.qpos
    ix = env.backend.index
    qpos[0, ix.root_qpos + 2] = 0.6
    qpos[0, ix.root_qpos + 3:ix.root_qpos + 7] = (0.0, 1.0, 0.0, 0.0)  # rolled upside down: up vector z = -1
    env.backend.set_state(np.array([0]), qpos[:1])
    result = env.step(np.zeros((6, 12)))
    assert result.done[0] and not result.time_out[0]
    assert result.reward_terms["termination"][0] == pytest.approx(-200.0 * env.dt)
    assert result.episodes and result.episodes[0]["failed"]
    assert env.episode_step[0] == 0  # it was reset


def test_time_out_is_not_a_failure(repo_root, small_config):
    env = make_env(repo_root, small_config, episode_length_s=0.1)
    env.reset()
    env.episode_step[:] = 0
    env.initial_episode_step[:] = 0
    for _ in range(4):
        result = env.step(np.zeros((6, 12)))
        assert not result.done.any()
    result = env.step(np.zeros((6, 12)))
    assert result.time_out.all() and result.done.all()
    assert result.reward_terms["termination"].sum() == 0.0


def test_a_diverged_simulation_is_reset_without_reward_or_nan(repo_root, small_config):
    env = make_env(repo_root, small_config)
    env.reset()
    qvel = env.backend.qvel
    qvel[1, :] = 1e9  # blows up the integration of env 1
    env.backend.set_state(np.array([1]), env.backend.qpos[1:2], qvel[1:2])
    physics = env.backend.step
    seen = []

    def step_and_record(q, delay_substeps=None):
        physics(q, delay_substeps)
        seen.append(env.backend.unstable.copy())

    env.backend.step = step_and_record
    result = env.step(np.zeros((6, 12)))
    assert seen[0].tolist() == [False, True, False, False, False, False], "MuJoCo did not flag the divergence"
    assert result.done[1] and np.isfinite(result.reward).all() and result.reward[1] == 0.0
    assert np.isfinite(result.obs).all() and np.isfinite(result.critic_obs).all()
    assert all(np.isfinite(v) for e in result.episodes for k, v in e.items() if isinstance(v, float))


def test_path_velocity_tracking_pays_only_along_the_commanded_path(repo_root, small_config):
    from jumper_train.terms import track_lin_vel_exp, track_path_vel_exp

    env = make_env(repo_root, small_config)
    env.reset()
    base = env._state()
    n = env.n
    cmd = np.tile([0.4, 0.0, 0.0], (n, 1))
    path = np.full(n, 0.3)  # the commanded path heads 0.3 rad left of +x
    along = 0.4 * np.column_stack((np.cos(path), np.sin(path), np.zeros(n)))
    turned = 0.4 * np.column_stack((np.cos(path + 1.5), np.sin(path + 1.5), np.zeros(n)))  # 1.5 rad off the path
    on = dataclasses.replace(base, command=cmd, command_heading=path, base_lin_vel_w=along)
    off = dataclasses.replace(base, command=cmd, command_heading=path, base_lin_vel_w=turned,
                              base_lin_vel_h=np.tile([0.4, 0.0, 0.0], (n, 1)))  # "forward" in its own frame
    np.testing.assert_allclose(track_path_vel_exp(on, std=0.25), 1.0)
    expected = np.exp(-(np.square(0.4 * np.cos(1.5) - 0.4) + np.square(0.4 * np.sin(1.5))) / 0.25**2)
    np.testing.assert_allclose(track_path_vel_exp(off, std=0.25), expected)
    assert expected < 0.1 and np.allclose(track_lin_vel_exp(off, std=0.25), 1.0)  # the heading-frame term is fooled
    faster = dataclasses.replace(on, base_lin_vel_w=2.0 * along)
    np.testing.assert_allclose(track_path_vel_exp(faster, std=0.25), 1.0)  # one-sided: overspeed is not punished


def test_goal_reached_ends_on_entering_or_after_the_hold():
    from types import SimpleNamespace

    from jumper_train.terms import goal_reached

    s = SimpleNamespace(dt=0.02, goal_steps=np.array([0, 1, 99, 100, 250]))
    assert goal_reached(s).tolist() == [False, True, True, True, True]  # hold_s 0: the paper's rule
    assert goal_reached(s, hold_s=2.0).tolist() == [False, False, False, True, True]


def test_the_goal_approach_terms_pay_in_full_inside_the_goal_only_when_asked():
    from types import SimpleNamespace

    from jumper_train.terms import goal_heading_exp, goal_velocity

    # two robots past the goal's centre, moving and facing away from it: one inside the strip, one outside
    s = SimpleNamespace(goal_w=np.zeros((2, 2)), base_pos_w=np.array([[0.5, 0.0, 0.3], [0.5, 0.0, 0.3]]),
                        base_lin_vel_w=np.array([[0.4, 0.0, 0.0]] * 2), goal_speed=np.full(2, 0.5),
                        heading_yaw=np.zeros(2), goal_steps=np.array([7, 0]))
    assert goal_velocity(s).tolist() == pytest.approx([-0.8, -0.8])
    assert goal_velocity(s, full_in_goal=True).tolist() == pytest.approx([1.0, -0.8])
    assert goal_heading_exp(s).tolist() == pytest.approx([np.exp(-np.pi)] * 2)
    assert goal_heading_exp(s, full_in_goal=True).tolist() == pytest.approx([1.0, np.exp(-np.pi)])


def test_goal_still_pays_for_standing_still_inside_the_goal_only():
    from types import SimpleNamespace

    from jumper_train.terms import goal_still_exp

    s = SimpleNamespace(base_lin_vel_w=np.array([[0.0, 0.0, 0.3], [0.3, 0.4, 0.0], [0.0, 0.0, 0.0]]),
                        goal_steps=np.array([3, 3, 0]))
    assert goal_still_exp(s).tolist() == pytest.approx([1.0, np.exp(-1.0), 0.0])  # |v_xy| 0.5 = the std
