"""JumperEnv: the action latency drawn per env and episode (env.action_latency_s); velocity progress."""
import dataclasses

import numpy as np
import pytest

from jumper_train.config import ConfigError, load_train_config
from jumper_train.env import JumperEnv, progress_along_command


def _env(repo_root, small_config, latency, n_envs=16):
    cfg = small_config(repo_root, 0, n_envs=n_envs, action_latency_s=latency)
    return JumperEnv(dataclasses.replace(cfg.env, randomization=dataclasses.replace(cfg.env.randomization,
                                                                                     enabled=False)), 0, seed=3)


def test_latency_is_drawn_per_env_over_whole_substeps_and_redrawn_on_reset(repo_root, small_config):
    env = _env(repo_root, small_config, (0.0, 0.008))  # 4 ms substeps: 0, 1 or 2 substeps late
    env.reset()
    first = env.latency_substeps.copy()
    assert set(first.tolist()) <= {0, 1, 2} and len(set(first.tolist())) > 1
    env._reset_envs(np.arange(env.n))
    assert not np.array_equal(first, env.latency_substeps)


def test_latency_per_step_is_drawn_afresh_at_every_control_step(repo_root, small_config):
    """env.action_latency_per_step: each step its own latency (the ROS loop's tick jitter); off, one per episode."""
    draws = {}
    for per_step in (False, True):
        cfg = small_config(repo_root, 0, n_envs=16, action_latency_s=(0.0, 0.008))
        env = JumperEnv(dataclasses.replace(cfg.env, action_latency_per_step=per_step), 0, seed=3)
        env.reset()
        seen = []
        for _ in range(6):
            env.step(np.zeros((env.n, 12)))
            seen.append(env.latency_substeps.copy())
        draws[per_step] = np.array(seen)
        assert set(draws[per_step].ravel().tolist()) <= {0, 1, 2}
    episode_long = draws[False][:, draws[False].min(axis=0) == draws[False].max(axis=0)]
    assert episode_long.shape[1] >= 14  # the same latency at every step (but an env that reset meanwhile)
    assert (np.ptp(draws[True], axis=0) > 0).mean() > 0.8  # changes within the episode in nearly every env


def test_latency_changes_the_motion_and_zero_latency_does_not(repo_root, small_config):
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, size=(10, 16, 12))
    runs = {}
    for name, latency in (("none", (0.0, 0.0)), ("zero", (0.0, 0.001)), ("late", (0.012, 0.012))):
        env = _env(repo_root, small_config, latency)
        env.reset()
        for a in actions:
            env.step(a)
        runs[name] = env.backend.qpos
    np.testing.assert_array_equal(runs["none"], runs["zero"])  # rounds to 0 substeps: identical physics
    assert np.abs(runs["late"] - runs["none"]).max() > 1e-3


def test_latency_of_a_whole_control_period_is_rejected(repo_root, small_config):
    with pytest.raises(ConfigError, match="control period"):
        _env(repo_root, small_config, (0.0, 0.02))
    for bad in ((0.008, 0.004), (0.0, float("inf")), (float("nan"), 0.004)):
        with pytest.raises(ConfigError, match="low <= high"):
            small_config(repo_root, 0, action_latency_s=bad)


def test_progress_follows_the_commanded_direction_on_a_turning_path():
    """A robot tracking (0.4 m/s forward, 0.5 rad/s yaw) perfectly for 10 s drives a 5 rad arc: its straight-line
    displacement is a quarter of the commanded distance, its progress along the commanded path all of it."""
    dt, steps = 0.02, 500
    cmd = np.array([[0.4, 0.0, 0.5], [0.4, 0.0, 0.5], [0.3, -0.3, 0.0], [0.0, 0.0, 0.0]])
    along = commanded = 0.0
    yaw = np.zeros(4)        # the robots' headings: they turn as commanded
    path_yaw = np.zeros(4)   # the commanded heading
    xy = np.zeros(2)
    for _ in range(steps):
        vel_h = np.array([[0.4, 0.0], [-0.4, 0.0], [0.3, 0.0], [0.2, 0.1]])  # tracked, backwards, half sideways, idle
        c, s = np.cos(yaw), np.sin(yaw)
        vel_w = np.column_stack((c * vel_h[:, 0] - s * vel_h[:, 1], s * vel_h[:, 0] + c * vel_h[:, 1]))
        a, m = progress_along_command(vel_w, cmd[:, :2], path_yaw, dt)
        along, commanded = along + a, commanded + m
        xy += dt * vel_w[0]
        yaw += dt * cmd[:, 2]
        path_yaw += dt * cmd[:, 2]
    np.testing.assert_allclose(commanded, [4.0, 4.0, 0.3 * np.sqrt(2) * 10, 0.0], rtol=1e-9)
    np.testing.assert_allclose(along, [4.0, -4.0, 0.5 * 0.3 * np.sqrt(2) * 10, 0.0], rtol=1e-9, atol=1e-9)
    assert np.linalg.norm(xy) < 0.25 * commanded[0]  # what a displacement rule would have compared


def test_progress_is_not_fooled_by_a_drifting_heading():
    """Told to go straight (no yaw rate), a robot that tracks the speed in its own heading frame while its heading
    drifts 0.5 rad/s hops in circles: in its heading frame it made good all 10 m, along the commanded path ~0."""
    dt, steps = 0.02, 1000
    along = commanded = 0.0
    yaw = np.zeros(1)
    for _ in range(steps):
        vel_w = 0.5 * np.column_stack((np.cos(yaw), np.sin(yaw)))
        a, m = progress_along_command(vel_w, np.array([[0.5, 0.0]]), np.zeros(1), dt)
        along, commanded = along + a, commanded + m
        yaw = yaw + 0.5 * dt
    assert commanded[0] == pytest.approx(10.0)
    assert abs(along[0]) < 0.1 * commanded[0]


def test_heading_control_steers_the_yaw_rate_command_towards_the_target(repo_root, small_config):
    """commands.heading_control: the yaw-rate command is stiffness x heading error, clipped to the yaw-rate range,
    redone every step; standing (zero-command) envs keep a zero command; a checkpoint round-trips the target."""
    cfg = small_config(repo_root, 2, n_envs=6)
    commands = dataclasses.replace(cfg.env.commands, heading_control=True, heading_rad=(0.5, 0.5),
                                   heading_stiffness=0.5, ang_vel_z_radps=(-0.2, 0.2), zero_fraction=0.0)
    env = JumperEnv(dataclasses.replace(cfg.env, commands=commands, init=dataclasses.replace(
        cfg.env.init, random_initial_episode_step=False, yaw_range_rad=0.0)), 2, seed=3)
    env.reset()
    np.testing.assert_allclose(env.command_heading, 0.5)
    np.testing.assert_allclose(env.command[:, 2], 0.2)      # 0.5 * 0.5 rad = 0.25, clipped to 0.2
    env.command_heading[:] = 0.1 + env.heading()
    env.command_standing[0] = True
    env.step(np.zeros((6, 12)))
    err = np.angle(np.exp(1j * (env.command_heading - env.heading())))
    np.testing.assert_allclose(env.command[1:, 2], 0.5 * err[1:], atol=1e-9)
    assert env.command[0, 2] == 0.0
    state = env.state_dict()
    other = JumperEnv(dataclasses.replace(cfg.env, commands=commands), 2, seed=9)
    other.load_state_dict(state)
    np.testing.assert_array_equal(other.command_heading, env.command_heading)
    with pytest.raises(ConfigError, match="heading_stiffness"):
        dataclasses.replace(commands, heading_stiffness=0.0)


def test_settled_stand_starts_where_the_controller_hands_over(repo_root, small_config):
    """settled_stand_fraction 1: every episode starts from the settled stand (joints under load, base lower than the
    dropped start, at rest), with the drawn yaw; fraction 0 keeps the dropped default pose."""
    from jumper_sim import robot, rotations

    cfg = small_config(repo_root, 0, n_envs=8)
    env_cfg = dataclasses.replace(cfg.env, randomization=dataclasses.replace(cfg.env.randomization, enabled=False),
                                  init=dataclasses.replace(cfg.env.init, settled_stand_fraction=1.0,
                                                           joint_noise_rad=0.0))
    env = JumperEnv(env_cfg, 0, seed=3)
    env.reset()
    settled = env.settled
    assert settled is not None and settled.base_height_m < robot.DEFAULT_BASE_HEIGHT_M - 0.005
    # under load the PD sags (rear calves ~0.23 rad at kp 40): a different start from the dropped default pose
    assert 0.05 < np.abs(settled.joint_pos - np.asarray(robot.DEFAULT_JOINT_POS)).max() < 0.4
    b = env.backend
    np.testing.assert_allclose(b.joint_pos, np.broadcast_to(settled.joint_pos, (8, 12)), atol=1e-9)
    np.testing.assert_allclose(b.base_pos_w[:, 2], settled.base_height_m, atol=1e-9)
    yaw = rotations.heading_yaw(b.base_quat_wxyz)
    assert np.ptp(yaw) > 0.5  # headings drawn per env, the settled attitude kept
    # standing still from there: one control step of default targets barely moves the base
    z0 = b.base_pos_w[:, 2].copy()
    env.step(np.zeros((8, 12)))
    assert np.abs(b.base_pos_w[:, 2] - z0).max() < 0.003
    dropped = JumperEnv(dataclasses.replace(env_cfg, init=dataclasses.replace(env_cfg.init,
                                                                              settled_stand_fraction=0.0)), 0, seed=3)
    dropped.reset()
    assert dropped.settled is None
    np.testing.assert_allclose(dropped.backend.base_pos_w[:, 2], robot.DEFAULT_BASE_HEIGHT_M, atol=1e-9)


def test_settled_stand_fraction_is_checked():
    from jumper_train.config import InitConfig

    with pytest.raises(ConfigError, match="settled_stand_fraction"):
        InitConfig(settled_stand_fraction=1.5)


def test_leaving_the_terrain_cuts_the_episode_as_a_time_out(repo_root, small_config):
    """Near the playground's edge the episode is cut (bootstrapped), not failed: past it the robot would fall
    for the rest of its episode."""
    cfg = small_config(repo_root, 2, n_envs=4)
    assert "out_of_terrain" in [t.name for t in cfg.env.terminations]
    env = JumperEnv(dataclasses.replace(cfg.env, init=dataclasses.replace(
        cfg.env.init, random_initial_episode_step=False, settled_stand_fraction=0.0)), 2, seed=3)
    env.reset()
    x0, y0, x1, y1 = env.height_field.bounds_xy_m
    qpos = env.backend.qpos
    root = env.backend.index.root_qpos
    qpos[0, root:root + 2] = (x0 + 0.2, 0.5 * (y0 + y1))  # inside the 0.3 m margin of the x edge
    qpos[0, root + 2] = env.terrain_height(qpos[0, root:root + 2][None])[0] + 0.3
    env.backend.set_state(np.array([0]), qpos[[0]])
    assert env.terrain_margin(env.backend.base_pos_w[:, :2])[0] == pytest.approx(0.2, abs=0.05)
    result = env.step(np.zeros((4, 12)))
    assert result.time_out[0] and not result.done[1:].any()  # the spawns (1 m from the edge) are not cut
    (record,) = result.episodes
    assert record["time_out"] and not record["failed"] and "out_of_terrain" in record["ended_by"]
    assert record["terms"]["termination"] == 0.0  # no failure penalty for being cut
    flat = JumperEnv(small_config(repo_root, 1, n_envs=2).env, 1, seed=0)
    assert np.isinf(flat.terrain_margin(np.zeros((2, 2)))).all()  # the plane has no edge


def test_stage3_spawns_keep_the_first_pit_out_of_the_guides_view(repo_root, small_config):
    """Stage 3's first guide was a stage-2 policy that never saw a pit (T3/T4): its kick-up failed whenever one was in
    its body heightmap. From every stage-3 spawn the ground stays flat for the grid's reach (half its length) plus
    the 1 m the guide moves during its window, and a pit as deep as the tile's does lie beyond that."""
    cfg = small_config(repo_root, 3, n_envs=8)
    env = JumperEnv(dataclasses.replace(cfg.env, init=dataclasses.replace(
        cfg.env.init, random_initial_episode_step=False)), 3, seed=0)
    grid = cfg.env.height_grid_body
    reach = 0.5 * (grid.rows - 1) * grid.resolution_m + 1.0
    half_width = 0.5 * (grid.cols - 1) * grid.resolution_m
    checked = 0
    for kind in range(len(cfg.env.terrain.kinds)):
        for level in range(cfg.env.curriculum.n_levels):
            env.kind_ids[:] = kind
            env.curriculum.levels[:] = level
            env._reset_envs(np.arange(env.n))
            spawn = env.origin_w[0, :2]
            xs, ys = np.meshgrid(np.arange(-0.8, reach, 0.025), np.arange(-half_width, half_width + 1e-9, 0.025))
            near = env.terrain_height(np.stack([spawn[0] + xs, spawn[1] + ys], -1))
            assert near.min() > -0.05, (cfg.env.terrain.kinds[kind], level, near.min())
            ahead = env.terrain_height(np.stack([spawn[0] + np.arange(reach, 4.0, 0.025),
                                                 np.full(int(np.ceil((4.0 - reach) / 0.025)), spawn[1])], -1))
            row, column = env._tiles(np.arange(1))
            depth = env.playground.tiles[int(row[0])][int(column[0])].features["pit_depth_m"]
            assert depth >= 0.05 and ahead.min() == pytest.approx(-depth, abs=1e-6)  # a trench at the easy levels
            checked += 1
    assert checked == 2 * cfg.env.curriculum.n_levels


def test_sim_nodes_stage3_course_file_is_the_trainers(repo_root):
    """config/terrain_stage3.yaml (what sim_node and `make demo` load for a stage-3 policy) builds the terrain the
    stage-3 trainer builds, so a policy meets in the ROS loop the course it trained on."""
    from jumper_sim.config import from_mapping
    from jumper_sim.terrain import TerrainConfig, load_terrain_config

    from jumper_train.config import load_train_config

    trainer = load_train_config(repo_root / "config" / "train" / "stage3.yaml").env.terrain.params
    assert load_terrain_config(repo_root / "config" / "terrain_stage3.yaml") == from_mapping(TerrainConfig, trainer)


def test_the_contract_says_whether_the_yaw_rate_was_a_heading_feedback(repo_root):
    """Stage 2 trains with heading control (the controller must then hold a heading); stage 1 with free yaw rates."""
    from jumper_policy.contract import HeadingControl
    from jumper_train.eval import task_env_config

    boxes = {1: ((-0.5, 0.5), (-0.3, 0.3), (-0.5, 0.5)),  # stage 1: its draws, zero inside
             2: ((0.0, 0.5), (0.0, 0.0), (-0.5, 0.5))}  # stage 2: vx 0.2-0.5 and a quarter standing still
    for stage, expected in ((1, None), (2, HeadingControl(stiffness=0.5, max_yaw_rate_radps=0.5))):
        cfg = load_train_config(repo_root / f"config/train/stage{stage}.yaml")
        env = JumperEnv(task_env_config(cfg.env, "flat", 0, 10_000, 1, n_threads=1), stage, 0)
        assert env.contract.heading_control == expected
        assert env.contract.velocity_command_range == boxes[stage]


def test_base_com_randomisation_moves_the_base_com_per_env_and_only_when_asked(repo_root, small_config):
    cfg = small_config(repo_root, 0, n_envs=8)
    nominal = None
    for offset in (0.0, 0.03):
        rand = dataclasses.replace(cfg.env.randomization, enabled=True, base_com_offset_m=offset)
        env = JumperEnv(dataclasses.replace(cfg.env, randomization=rand), 0, seed=3)
        b = env.backend
        ipos = b._sim.model_field("body_ipos")[:, b.index.base_body]
        nominal = b.model.body_ipos[b.index.base_body]
        moved = np.abs(ipos - nominal)
        if offset == 0.0:
            assert moved.max() == 0.0
        else:
            assert 0.0 < moved.max() <= offset and len({tuple(np.round(row, 9)) for row in ipos}) == 8
    with pytest.raises(ConfigError, match="base_com_offset_m"):
        dataclasses.replace(cfg.env.randomization, base_com_offset_m=-0.01)


def test_an_illegal_contact_ending_names_the_bodies_that_touched(repo_root, small_config):
    """The episode record says which forbidden bodies touched on its last step (eval's 'illegal_contact (base)')."""
    cfg = small_config(repo_root, 3, n_envs=2)
    env = JumperEnv(dataclasses.replace(cfg.env, init=dataclasses.replace(
        cfg.env.init, random_initial_episode_step=False, settled_stand_fraction=0.0)), 3, seed=3)
    env.reset()
    env.step(np.zeros((2, 12)))  # past the first step (illegal_contact counts from episode step 1)
    qpos = env.backend.qpos
    root = env.backend.index.root_qpos
    qpos[0, root + 2] = env.terrain_height(qpos[0, root:root + 2][None])[0] + 0.02  # the base on the ground
    env.backend.set_state(np.array([0]), qpos[[0]])
    result = env.step(np.zeros((2, 12)))
    assert result.done[0] and not result.done[1]
    (record,) = result.episodes
    assert "illegal_contact" in record["ended_by"] and "base" in record["forbidden_contacts"], record["ended_by"]
    from jumper_sim.robot import CONTACT_GROUP_NAMES

    assert set(record["forbidden_contacts"]) <= set(CONTACT_GROUP_NAMES)


def test_the_contract_says_whether_the_stance_legs_links_may_touch(repo_root, small_config):
    """Stage 3 trains under the paper's contact rule, stages 0-2 forbid the stance leg's links (the contract
    carries it to sim2sim and `make demo`, which judge the episodes)."""
    rules = {stage: JumperEnv(small_config(repo_root, stage, n_envs=2).env, stage, seed=0).contract.stance_leg_may_touch
             for stage in (0, 2, 3)}
    assert rules == {0: False, 2: False, 3: True}
    assert JumperEnv(small_config(repo_root, 2, n_envs=2).env, 2, seed=0).contract.goal_hold_s == 0.0


def _stage3_env_with_robot_in_its_goal(repo_root, small_config):
    """A stage-3 env whose env 0 stands (held by set_state) 0.5 m into its goal strip, hovering above it."""
    cfg = small_config(repo_root, 3, n_envs=2)
    env = JumperEnv(dataclasses.replace(cfg.env, init=dataclasses.replace(
        cfg.env.init, random_initial_episode_step=False, settled_stand_fraction=0.0)), 3, seed=0)
    env.reset()
    return cfg, env


def _put_in_goal(env):
    qpos = env.backend.qpos
    root = env.backend.index.root_qpos
    qpos[0, root:root + 2] = (env.goal_w[0, 0] - env.goal_half[0, 0] + 0.5, env.goal_w[0, 1])
    qpos[0, root + 2] = env.terrain_height(qpos[0, root:root + 2][None])[0] + 0.32
    env.backend.set_state(np.array([0]), qpos[[0]])


def test_stage3_succeeds_only_after_holding_its_goal_for_hold_s(repo_root, small_config):
    """Stage 3 asks the robot to stay in the goal strip for goal_reached's hold_s (the paper ends on entering):
    the +200 and the success come on the step the hold completes, not before."""
    cfg, env = _stage3_env_with_robot_in_its_goal(repo_root, small_config)
    (rule,) = [t for t in cfg.env.terminations if t.name == "goal_reached"]
    hold_steps = round(rule.params["hold_s"] / env.dt)
    assert hold_steps == 250 and env.goal_half[0, 0] == pytest.approx(1.0)  # 5 s in a 2 m strip
    for step in range(1, hold_steps + 1):
        _put_in_goal(env)  # held in place: nothing falls while the steps count
        result = env.step(np.zeros((2, 12)))
        assert env.goal_steps[0] == (0 if result.done[0] else step)
        if step < hold_steps:
            assert not result.done[0], step
            assert result.reward_terms["out_bound"][0] == 0.0
            # inside the strip the approach terms pay in full: there is nothing left to approach
            assert result.reward_terms["goal_velocity"][0] == pytest.approx(1.5 * env.dt)
    assert result.done[0] and not result.time_out[0]
    assert env.contract.goal_hold_s == rule.params["hold_s"]  # carried to sim2sim and `make demo`
    (record,) = [r for r in result.episodes]
    assert record["success"] and record["reached"] and "goal_reached" in record["ended_by"]
    assert result.reward_terms["out_bound"][0] == pytest.approx(200.0 * env.dt)
    assert env.goal_steps[0] == 0  # the reset env starts counting again


def test_leaving_the_goal_strip_restarts_the_hold(repo_root, small_config):
    cfg, env = _stage3_env_with_robot_in_its_goal(repo_root, small_config)
    for _ in range(30):
        _put_in_goal(env)
        env.step(np.zeros((2, 12)))
    assert env.goal_steps[0] == 30
    qpos = env.backend.qpos
    root = env.backend.index.root_qpos
    qpos[0, root] = env.goal_w[0, 0] - env.goal_half[0, 0] - 0.3  # 30 cm short of the strip
    env.backend.set_state(np.array([0]), qpos[[0]])
    result = env.step(np.zeros((2, 12)))
    assert env.goal_steps[0] == 0 and not result.done[0]


def test_episode_records_when_the_goal_region_was_first_entered(repo_root, small_config):
    """goal_entry_s: the time of the first step in the goal region (eval's late-arrival count reads it)."""
    cfg, env = _stage3_env_with_robot_in_its_goal(repo_root, small_config)
    root = env.backend.index.root_qpos
    for _ in range(10):  # held 30 cm short of the strip
        qpos = env.backend.qpos
        qpos[0, root] = env.goal_w[0, 0] - env.goal_half[0, 0] - 0.3
        env.backend.set_state(np.array([0]), qpos[[0]])
        env.step(np.zeros((2, 12)))
    assert env.goal_steps[0] == 0
    records = []
    for _ in range(260):
        _put_in_goal(env)
        result = env.step(np.zeros((2, 12)))
        records += [r for r, i in zip(result.episodes, np.flatnonzero(result.done)) if i == 0]
        if records:
            break
    (record,) = records
    assert record["success"]
    assert record["goal_entry_s"] == pytest.approx(11 * env.dt)  # the 11th step was the first in the strip
    assert env.metric_sums["before_goal"][0] == 0.0 and env.metric_sums["in_goal_steps"][0] == 0.0  # reset with it


def test_goal_offset_moves_the_goal_region_past_the_strip_within_the_playground(repo_root, small_config):
    """commands.goal_offset_x_m: each episode's goal region is the course's strip moved U(lo, hi) along +x, cut
    at the playground's far edge; the reward's start distance follows it. (0, 0) leaves the strip's centre."""
    cfg = small_config(repo_root, 3, n_envs=64)
    assert cfg.env.commands.goal_offset_x_m == (0.0, 2.0)  # stage3.yaml
    env = JumperEnv(cfg.env, 3, seed=0)
    env.reset()
    pg = env.playground
    row, col = env._tiles(np.arange(env.n))
    strip_xy, half = pg.goals_for(row, col)
    offset = env.goal_w[:, 0] - strip_xy[:, 0]
    np.testing.assert_allclose(env.goal_w[:, 1], strip_xy[:, 1])
    np.testing.assert_allclose(env.goal_half, half)
    room = pg.n_levels * pg.tile_size_xy_m[0] - (strip_xy[:, 0] + half[:, 0])
    assert np.all(offset >= 0.0) and np.all(offset <= np.minimum(2.0, room) + 1e-9)
    assert offset.std() > 0.3  # drawn per env, not one shift for all
    start = env.origin_w[:, :2]
    np.testing.assert_allclose(env.goal_start_dist, np.linalg.norm(env.goal_w - start, axis=1))
    # at the last level the region may not leave the playground
    last = np.full(env.n, pg.n_levels - 1)
    moved = env._offset_goals(*pg.goals_for(last, col))
    assert np.all(moved[:, 0] + half[:, 0] <= pg.n_levels * pg.tile_size_xy_m[0] + 1e-9)
    fixed = JumperEnv(dataclasses.replace(cfg.env, commands=dataclasses.replace(
        cfg.env.commands, goal_offset_x_m=(0.0, 0.0))), 3, seed=0)
    fixed.reset()
    np.testing.assert_allclose(fixed.goal_w, fixed.playground.goals_for(*fixed._tiles(np.arange(fixed.n)))[0])


def test_the_trainers_randomisation_is_jumper_sims_with_its_ranges():
    from jumper_sim.randomize import RandomizationRanges
    from jumper_train.config import RandomizationConfig

    cfg = RandomizationConfig(floor_friction=(0.3, 0.9), link_mass_scale=(0.8, 1.2), torso_mass_add_kg=(-0.5, 2.0),
                              armature_scale=(1.0, 1.1), frictionloss_scale=(0.7, 1.3), base_com_offset_m=0.02)
    assert cfg.ranges() == RandomizationRanges(friction=(0.3, 0.9), link_mass_scale=(0.8, 1.2),
                                               base_mass_add_kg=(-0.5, 2.0), armature_scale=(1.0, 1.1),
                                               frictionloss_scale=(0.7, 1.3), base_com_offset_m=0.02)
