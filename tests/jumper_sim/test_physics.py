"""RobotSim (sim_node's core): command validation, hold/damping, episode status, resets, sim-to-real options."""

import dataclasses

import numpy as np
import pytest

from jumper_sim import heightmap, robot, rotations
from jumper_sim.config import ConfigError, SimConfig, Sim2RealConfig, TerminationConfig
from jumper_sim.physics import CommandError, RobotSim, StartPose, Termination, validate_command

NAMES = list(robot.JOINT_NAMES)
HOME = robot.DEFAULT_JOINT_POS


def _command(q=HOME, kp=35.0, kd=0.5, names=NAMES, n=12):
    return dict(names=names, q=list(q)[:n], dq=[0.0] * n, kp=[kp] * n, kd=[kd] * n, tau_ff=[0.0] * n)


@pytest.fixture(scope="module")
def plane_sim():
    return RobotSim(SimConfig())


@pytest.mark.parametrize("mutate, reason", [
    (lambda c: c.update(names=c["names"][:-1] + ["FR_toe_joint"]), r"unknown joint names \['FR_toe_joint'\]"),
    (lambda c: c.update(names=c["names"][:-1] + ["FR_hip_joint"]), "duplicate joint names"),
    (lambda c: c.update(q=c["q"][:-1]), "position has 11 entries for 12 joint names"),
    (lambda c: c.update(kd=[0.5] * 13), "kd has 13 entries for 12 joint names"),
    (lambda c: c.update(q=[np.nan] + c["q"][1:]), "position contains NaN or Inf"),
    (lambda c: c.update(tau_ff=[np.inf] + c["tau_ff"][1:]), "effort contains NaN or Inf"),
    (lambda c: c.update(kp=[-1.0] + c["kp"][1:]), "kp has negative gains"),
    (lambda c: c.update(kd=[1e6] + c["kd"][1:]), "kd above 100, beyond any motor driver's range"),
])
def test_bad_commands_are_rejected_with_a_reason(mutate, reason):
    command = _command()
    mutate(command)
    with pytest.raises(CommandError, match=reason):
        validate_command(command["names"], command["q"], command["dq"], command["kp"], command["kd"],
                         command["tau_ff"])


def test_missing_names_are_rejected():
    with pytest.raises(CommandError, match=r"missing joint names \['RL_calf_joint'\]"):
        validate_command(NAMES[:-1], HOME[:-1], [0.0] * 11, [1.0] * 11, [1.0] * 11, [0.0] * 11)


def test_rejected_command_keeps_the_previous_one_and_the_robot_standing(plane_sim):
    sim = plane_sim
    sim.reset()
    sim.apply_command(**_command())
    before = sim.rejected_commands
    bad = _command()
    bad["kp"][0] = -5.0
    with pytest.raises(CommandError):
        sim.apply_command(**bad)
    assert sim.rejected_commands == before + 1
    sim.step(500)
    assert sim.base_state()["pos_w"][2] > 0.19
    assert sim.status().termination == Termination.NONE


def test_command_is_applied_by_name_whatever_the_order(plane_sim):
    sim = plane_sim
    sim.reset(start_pose=StartPose(0.0, 0.0, height_m=1.0))  # in the air: torque = kp (q* - q) exactly
    q_now = sim.sensors().joint_pos
    target = q_now.copy()
    target[robot.JOINT_NAMES.index("RL_thigh_joint")] += 0.2
    order = np.arange(12)[::-1]
    command = _command(q=target[order], kp=20.0, kd=0.0, names=[NAMES[i] for i in order])
    sim.apply_command(**command)
    sim.step()
    torque = sim.sensors().joint_torque
    assert torque[robot.JOINT_NAMES.index("RL_thigh_joint")] == pytest.approx(20.0 * 0.2, rel=1e-6)
    others = np.delete(torque, robot.JOINT_NAMES.index("RL_thigh_joint"))
    assert np.abs(others).max() < 1e-9


def test_start_pose_is_held_and_damping_lets_the_robot_sink(plane_sim):
    sim = plane_sim
    sim.reset()
    sim.step(500)
    standing = sim.base_state()["pos_w"][2]
    assert standing > 0.19
    sim.set_damping()
    sim.step(1000)
    assert sim.base_state()["pos_w"][2] < standing - 0.05
    assert np.abs(sim.sensors().joint_torque).max() < 5.0  # kd only: small torques once the robot has settled


def test_status_fall_and_forbidden_contact_and_latching(plane_sim):
    sim = plane_sim
    flipped = (0.0, 1.0, 0.0, 0.0)  # roll 180 deg
    sim.reset(start_pose=StartPose(0.0, 0.0, height_m=0.3, quat_wxyz=flipped))
    sim.step(300)
    status = sim.status()
    assert status.termination == Termination.FALL and "up z" in status.reason
    sim.reset(start_pose=StartPose(0.0, 0.0, height_m=0.155, quat_wxyz=(np.cos(-np.pi / 4), np.sin(-np.pi / 4),
                                                                        0.0, 0.0)))
    sim.step()
    status = sim.status()
    assert status.termination == Termination.FORBIDDEN_CONTACT and "FL_thigh" in status.reason
    sim.reset()
    sim.step(10)
    assert sim.status().termination == Termination.NONE


def test_status_out_of_bounds_time_out_and_disallowed_foot():
    config = SimConfig(termination=TerminationConfig(bounds_m=0.5, time_out_s=0.1, allowed_feet=("FL",)))
    sim = RobotSim(config)
    sim.step()
    assert sim.status().termination == Termination.FORBIDDEN_CONTACT  # standing on all four, only FL allowed
    sim = RobotSim(dataclasses.replace(config, termination=TerminationConfig(bounds_m=0.5, time_out_s=0.1)))
    sim.step(40)
    assert sim.status().termination == Termination.NONE
    sim.step(20)
    assert sim.status().termination == Termination.TIME_OUT
    sim.reset(start_pose=StartPose(0.8, 0.0))  # bounds are measured from the start pose
    sim.step()
    assert sim.status().termination == Termination.NONE
    moved = sim.sim.qpos
    moved[0, 0] += 0.6
    sim.sim.set_state(np.array([0]), moved)
    assert sim.status().termination == Termination.OUT_OF_BOUNDS


def test_disallowed_feet_count_only_after_the_grace():
    rules = TerminationConfig(allowed_feet=("FL",), allowed_feet_grace_s=0.1)
    sim = RobotSim(SimConfig(termination=rules))
    sim.step(45)  # 0.09 s standing on four feet: still in the grace
    assert sim.status().termination == Termination.NONE
    sim.step(10)
    status = sim.status()
    assert status.termination == Termination.FORBIDDEN_CONTACT and "FR" in status.reason and "FL" not in status.reason
    sim.reset()  # the grace starts again with the episode
    sim.step(5)
    assert sim.status().termination == Termination.NONE
    with pytest.raises(ConfigError, match="allowed_feet_grace_s"):
        TerminationConfig(allowed_feet_grace_s=-1.0)


def test_goal_region_of_the_terrain_ends_the_episode():
    sim = RobotSim(SimConfig(), kind="T1_balancing", level=0, seed=0)
    status = sim.status()
    assert status.termination == Termination.NONE and np.isfinite(status.distance_to_goal_m)
    goal = sim.terrain.goal
    sim.reset(start_pose=StartPose(*goal.centre_xy_m))
    sim.step()
    status = sim.status()
    assert status.termination == Termination.GOAL_REACHED and status.distance_to_goal_m < 0.01


def test_with_a_goal_hold_the_goal_counts_once_the_robot_has_stayed():
    sim = RobotSim(SimConfig(termination=TerminationConfig(goal_hold_s=0.1)), kind="T1_balancing", level=0, seed=0)
    goal = sim.terrain.goal
    sim.reset(start_pose=StartPose(*goal.centre_xy_m))
    hold_steps = round(0.1 / sim.timestep_s)
    sim.step()
    assert sim.status().termination == Termination.NONE  # entered (as status() saw it), not yet held
    sim.step(hold_steps - 1)  # one step short of 0.1 s since
    assert sim.status().termination == Termination.NONE
    sim.step(1)
    status = sim.status()
    assert status.termination == Termination.GOAL_REACHED and "held 0.1 s" in status.reason
    sim.reset(start_pose=StartPose(*goal.centre_xy_m))  # the hold starts again with the episode
    sim.step()
    assert sim.status().termination == Termination.NONE
    moved = sim.sim.qpos
    moved[0, 0] -= goal.half_extents_xy_m[0] + 0.5  # out of the goal region: the hold starts again on return
    sim.sim.set_state(np.array([0]), moved)
    sim.step(hold_steps)
    assert sim.status().termination == Termination.NONE
    with pytest.raises(ConfigError, match="goal_hold_s"):
        TerminationConfig(goal_hold_s=-1.0)


def test_reset_without_a_kind_keeps_kind_and_level():
    sim = RobotSim(SimConfig(), kind="T4_stairs", level=3, seed=1)
    sim.reset(None, 0, seed=1)
    assert (sim.kind, sim.level, sim.episode_index) == ("T4_stairs", 3, 1)
    sim.reset("", None, seed=1)
    assert (sim.kind, sim.level, sim.episode_index) == ("T4_stairs", 3, 2)


def test_reset_errors_keep_the_episode(plane_sim):
    sim = plane_sim
    sim.reset()
    with pytest.raises(ValueError, match="unknown terrain kind 'T9_lava'"):
        sim.reset("T9_lava", 0, 0)
    assert sim.kind == "plane"
    terrain_sim = RobotSim(SimConfig(), kind="T3_rough", level=5, seed=3)
    with pytest.raises(ValueError, match="outside the terrain"):
        terrain_sim.reset(start_pose=StartPose(100.0, 0.0))
    with pytest.raises(ValueError, match="outside the terrain"):  # onto another terrain: nothing changes either
        terrain_sim.reset("T6_stones", 2, 0, start_pose=StartPose(100.0, 0.0))
    terrain_sim.step()
    assert terrain_sim.kind == "T3_rough" and terrain_sim.status().termination == Termination.NONE


def test_start_height_is_above_the_terrain_and_heightmaps_follow_the_terrain():
    sim = RobotSim(SimConfig(), kind="T3_rough", level=9, seed=2)
    x, y = sim.terrain.start_xy_m[0] + 2.5, sim.terrain.start_xy_m[1]  # past the start platform: rough ground
    sim.reset(start_pose=StartPose(x, y, height_m=0.3))
    ground = float(sim.terrain.height_field.sample(np.array([x, y])))
    assert sim.base_state()["pos_w"][2] == pytest.approx(ground + 0.3)
    body_spec = heightmap.GridSpec(rows=17, cols=11, resolution_m=0.1)
    foot_spec = heightmap.GridSpec(rows=5, cols=5, resolution_m=0.05)
    body, foot = sim.heightmaps(body_spec, foot_spec)
    base = sim.base_state()
    yaw = rotations.heading_yaw(base["quat_wxyz"][None])
    points = heightmap.grid_points_world(base["pos_w"][None, :2], yaw, body_spec)[0]
    expected = sim.terrain.height_field.sample(points) - base["pos_w"][2]
    np.testing.assert_allclose(body, expected, atol=1e-6)
    assert body.shape == (187,) and foot.shape == (25,) and np.ptp(body) > 0.02
    # the foot grid's centre in the yaw frame, mapped back to the world, is the stance foot the foot grid samples
    cx, cy = sim.foot_grid_centre()
    c, s = np.cos(yaw[0]), np.sin(yaw[0])
    foot_xy = base["pos_w"][:2] + np.array([c * cx - s * cy, s * cx + c * cy])
    np.testing.assert_allclose(foot_xy, sim.sim.foot_pos_w[0, robot.leg_index("FL"), :2], atol=1e-9)
    points = heightmap.grid_points_world(foot_xy[None], yaw, foot_spec)[0]
    np.testing.assert_allclose(foot, sim.terrain.height_field.sample(points) - base["pos_w"][2], atol=1e-6)


def test_action_latency_delays_commands():
    config = SimConfig(sim2real=Sim2RealConfig(enabled=True, action_latency_s=0.01, domain_randomization=False))
    sim = RobotSim(config)
    sim.reset(start_pose=StartPose(0.0, 0.0, height_m=1.0))
    hip = robot.JOINT_NAMES.index("FR_hip_joint")
    target = sim.sim.joint_pos[0].copy()
    target[hip] += 0.5
    sim.apply_command(**_command(q=target, kp=30.0, kd=0.0))
    sim.step(4)  # 8 ms < 10 ms: still holding the start pose
    assert abs(sim.sim.joint_torque[0, hip]) < 1.0
    sim.step(2)
    assert sim.sim.joint_torque[0, hip] > 10.0


def test_noise_and_domain_randomization_are_off_by_default_and_seeded_when_on(plane_sim):
    plane_sim.reset()
    truth = plane_sim.sim.joint_pos[0]
    np.testing.assert_array_equal(plane_sim.sensors().joint_pos, truth)
    config = SimConfig(sim2real=Sim2RealConfig(enabled=True))
    masses = []
    for seed in (1, 1, 2):
        sim = RobotSim(config)
        sim.reset(seed=seed)
        masses.append(sim.sim.model_field("body_mass")[0].copy())
        reading = sim.sensors()
        assert not np.array_equal(reading.joint_pos, sim.sim.joint_pos[0])
        assert np.abs(reading.joint_pos - sim.sim.joint_pos[0]).max() < 0.1
    np.testing.assert_array_equal(masses[0], masses[1])
    assert not np.array_equal(masses[0], masses[2])
    base = robot.BASE_BODY_NAME
    nominal = plane_sim.sim.model.body(base).mass[0]
    assert abs(masses[2][plane_sim.sim.model.body(base).id] - nominal) <= 1.0


def test_an_unstable_simulation_ends_the_episode_instead_of_crashing():
    sim = RobotSim(SimConfig())
    # the torque clamp keeps commands from blowing the model up: make the joints' damping hugely negative instead
    sim.sim.model_field("dof_damping")[0, sim.sim.index.joint_dof] = -1e6
    sim.step()
    status = sim.status()
    assert status.termination == Termination.FALL and "unstable" in status.reason
    assert np.isfinite(sim.sim.qpos).all() and np.abs(sim.sim.qvel).max() < 1e3
    sim.step(10)  # keeps running
    assert sim.status().termination == Termination.FALL


def test_landing_on_the_feet_in_a_pit_is_a_fall():
    sim = RobotSim(SimConfig(), kind="T5_gap", level=9, seed=0)
    heights = sim.terrain.height_field
    # find a pit cell along the track (well below the tops at z 0) and drop the robot in, standing
    xs = np.arange(0.5, 6.0, 0.05)
    ground = heights.sample(np.stack([xs, np.zeros_like(xs)], axis=-1))
    x_pit = float(xs[np.argmin(ground)])
    assert ground.min() < -0.5
    sim.reset(start_pose=StartPose(0.0, 0.0))
    sim.step()
    assert sim.status().termination == Termination.NONE
    moved = sim.sim.qpos
    moved[0, 0] = x_pit
    moved[0, 2] = float(heights.sample(np.array([x_pit, 0.0]))) + 0.27
    sim.sim.set_state(np.array([0]), moved)
    status = sim.status()
    assert status.termination == Termination.FALL and "pit" in status.reason


def test_the_papers_rule_lets_the_stance_legs_links_touch_and_no_other_leg():
    """stance_leg_may_touch: any contact but the designated leg's ends the episode (the paper's Sec. III-B)."""
    on_left_side = StartPose(0.0, 0.0, height_m=0.155, quat_wxyz=(np.cos(-np.pi / 4), np.sin(-np.pi / 4), 0.0, 0.0))
    reasons = {}
    for stance, may_touch in (("FL", False), ("FL", True), ("FR", True)):
        sim = RobotSim(SimConfig(termination=TerminationConfig(stance_leg=stance, stance_leg_may_touch=may_touch)))
        sim.reset(start_pose=on_left_side)
        sim.step()
        status = sim.status()
        reasons[stance, may_touch] = status.reason if status.termination == Termination.FORBIDDEN_CONTACT else ""
    assert "FL_thigh" in reasons["FL", False]  # the default: only the stance foot
    assert "FL_" not in reasons["FL", True]  # FL's hip, thigh and calf are the stance leg's
    assert "FL_thigh" in reasons["FR", True]  # another leg's links stay forbidden
