"""BatchedSim: standing under PD, equality with a plain mj_step loop, contact flags, partial resets."""

import mujoco
import numpy as np
import pytest

from jumper_sim import robot, rotations
from jumper_sim.batch import BatchedSim
from jumper_sim.config import PhysicsConfig
from jumper_sim.model import ModelIndex, build_model, home_qpos

PHYSICS = PhysicsConfig()


@pytest.fixture(scope="module")
def model():
    return build_model(PHYSICS)


def _quat_about_x(angle):
    return np.array([np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0])


def test_home_pose_holds_under_pd_for_two_seconds(model):
    sim = BatchedSim(model, n_envs=2, n_threads=2, decimation=PHYSICS.decimation)
    target = np.tile(robot.DEFAULT_JOINT_POS, (2, 1))
    steps_per_s = int(round(1.0 / sim.control_dt_s))
    heights = []
    for _ in range(2 * steps_per_s):
        sim.step(target)
        heights.append(sim.base_pos_w[:, 2].copy())
    heights = np.array(heights)
    # the PD sags under the robot's weight (kp 35: up to ~0.3 rad at the rear calves, base 0.27 -> 0.21 m, a few
    # degrees nose-up), then holds still
    assert np.all(heights > 0.19), heights.min()
    assert np.ptp(heights[steps_per_s:], axis=0).max() < 0.003
    up_z = rotations.quat_rotate(sim.base_quat_wxyz, np.array([0.0, 0.0, 1.0]))[:, 2]
    assert np.all(up_z > 0.98)
    assert np.abs(sim.joint_pos - robot.DEFAULT_JOINT_POS).max() < 0.35
    assert np.abs(sim.joint_vel).max() < 0.05
    assert sim.foot_contact.all() and not sim.forbidden_contact.any() and not sim.unstable.any()
    # the four feet carry the robot's weight
    weight = mujoco.mj_getTotalmass(model) * 9.81
    np.testing.assert_allclose(sim.foot_force_w[..., 2].sum(axis=1), weight, rtol=0.01)
    assert np.all(sim.foot_force_n >= sim.foot_force_w[..., 2])


@pytest.mark.parametrize("decimation", [1, PHYSICS.decimation])
def test_batch_equals_a_plain_mj_step_loop(model, decimation):
    n_envs, n_control_steps = 3, 30
    rng = np.random.default_rng(0)
    targets = robot.DEFAULT_JOINT_POS + rng.uniform(-0.4, 0.4, size=(n_control_steps, n_envs, 12))
    tau_ff = rng.uniform(-2.0, 2.0, size=(n_control_steps, n_envs, 12))
    sim = BatchedSim(model, n_envs=n_envs, n_threads=2, decimation=decimation)
    start = np.tile(home_qpos(model), (n_envs, 1))
    start[:, 0] = [0.0, 0.5, -0.5]
    sim.set_state(np.arange(n_envs), start)
    batched = []
    for k in range(n_control_steps):
        sim.step(targets[k], tau_ff=tau_ff[k])
        batched.append(sim.qpos)
    index = ModelIndex.of(model)
    for env in range(n_envs):
        data = mujoco.MjData(model)
        data.qpos[:] = start[env]
        for k in range(n_control_steps):
            data.ctrl[index.pd_ctrl] = targets[k, env]
            data.ctrl[index.ff_ctrl] = tau_ff[k, env]
            for _ in range(decimation):
                mujoco.mj_step(model, data)
            np.testing.assert_array_equal(batched[k][env], data.qpos, err_msg=f"env {env} control step {k}")
        np.testing.assert_array_equal(sim.joint_torque[env], data.sensordata[index.torque])


def test_delayed_targets_equal_a_plain_loop_that_switches_late(model):
    """Action latency: env i keeps the previous targets for its first delay[i] substeps of every control step."""
    n_envs, n_control_steps, decimation = 3, 20, PHYSICS.decimation
    delays = np.array([0, 2, decimation - 1])
    rng = np.random.default_rng(1)
    targets = robot.DEFAULT_JOINT_POS + rng.uniform(-0.4, 0.4, size=(n_control_steps, n_envs, 12))
    tau_ff = rng.uniform(-2.0, 2.0, size=(n_control_steps, n_envs, 12))
    sim = BatchedSim(model, n_envs=n_envs, n_threads=2, decimation=decimation)
    start = np.tile(home_qpos(model), (n_envs, 1))
    sim.set_state(np.arange(n_envs), start)
    batched = []
    for k in range(n_control_steps):
        sim.step(targets[k], tau_ff=tau_ff[k], delay_substeps=delays)
        batched.append(sim.qpos)
    index = ModelIndex.of(model)
    for env in range(n_envs):
        data = mujoco.MjData(model)
        data.qpos[:] = start[env]
        previous_q, previous_ff = start[env, index.joint_qpos], np.zeros(12)  # the reset pose is held at first
        for k in range(n_control_steps):
            for substep in range(decimation):
                late = substep < delays[env]
                data.ctrl[index.pd_ctrl] = previous_q if late else targets[k, env]
                data.ctrl[index.ff_ctrl] = previous_ff if late else tau_ff[k, env]
                mujoco.mj_step(model, data)
            previous_q, previous_ff = targets[k, env], tau_ff[k, env]
            np.testing.assert_array_equal(batched[k][env], data.qpos, err_msg=f"env {env} control step {k}")
    # the delay changes the motion: a latency that were ignored would make envs 1 and 2 equal to env 0's plain run
    assert not np.array_equal(batched[-1][1], batched[-1][0])


def test_bad_delays_are_rejected(model):
    sim = BatchedSim(model, n_envs=2, n_threads=1, decimation=PHYSICS.decimation)
    target = np.tile(robot.DEFAULT_JOINT_POS, (2, 1))
    for bad, match in ((np.array([0, PHYSICS.decimation]), "decimation"), (np.array([0, -1]), r"\[0, 5\)"),
                       (np.array([0.0, 1.0]), "integers"), (np.array([1]), "integers")):
        with pytest.raises(ValueError, match=match):
            sim.step(target, delay_substeps=bad)


def test_base_on_the_floor_sets_the_base_flag_only(model):
    sim = BatchedSim(model, n_envs=2, n_threads=1, decimation=PHYSICS.decimation)
    upside_down = home_qpos(model, z=0.05)  # box half-height 0.057: the (now lower) top face 7 mm in the floor
    upside_down[3:7] = _quat_about_x(np.pi)
    sim.set_state(np.array([1]), upside_down[None])
    assert sim.forbidden_contact[1, robot.CONTACT_GROUP_NAMES.index("base")]
    assert not sim.foot_contact[1].any()
    assert not sim.forbidden_contact[0].any() and sim.foot_contact[0].all()
    sim.step(np.tile(robot.DEFAULT_JOINT_POS, (2, 1)))
    assert sim.forbidden_contact[1, 0] and not sim.forbidden_contact[0].any()


def test_lying_on_the_left_side_flags_left_thighs_and_calves_only(model):
    sim = BatchedSim(model, n_envs=2, n_threads=1, decimation=PHYSICS.decimation)
    on_left_side = home_qpos(model, z=0.155)
    # roll -90 deg: body +y (left) points down; the left thighs (capsule r 0.016 at y 0.142) and calves touch
    on_left_side[3:7] = _quat_about_x(-np.pi / 2)
    sim.set_state(np.array([0]), on_left_side[None])
    touching = {name for name, flag in zip(robot.CONTACT_GROUP_NAMES, sim.forbidden_contact[0]) if flag}
    assert touching == {"FL_thigh", "FL_calf", "RL_thigh", "RL_calf"}
    assert list(sim.foot_contact[0]) == [False, True, False, True]


def test_a_lifted_foot_reads_no_contact(model):
    sim = BatchedSim(model, n_envs=1, n_threads=1, decimation=PHYSICS.decimation)
    lifted = robot.DEFAULT_JOINT_POS.copy()
    lifted[robot.JOINT_NAMES.index("FR_thigh_joint")] = 0.0
    lifted[robot.JOINT_NAMES.index("FR_calf_joint")] = -2.6
    # 0.1 s: long enough to lift the foot, before the robot tips onto the unsupported FR corner
    for _ in range(5):
        sim.step(lifted[None])
    assert list(sim.foot_contact[0]) == [False, True, True, True]


def test_set_state_resets_only_the_given_envs(model):
    sim = BatchedSim(model, n_envs=3, n_threads=2, decimation=PHYSICS.decimation)
    rng = np.random.default_rng(1)
    for _ in range(5):
        sim.step(robot.DEFAULT_JOINT_POS + rng.uniform(-0.3, 0.3, size=(3, 12)))
    before = sim.qpos
    fresh = home_qpos(model, xy=(1.0, 2.0))
    sim.set_state(np.array([1]), fresh[None])
    after = sim.qpos
    np.testing.assert_array_equal(after[[0, 2]], before[[0, 2]])
    np.testing.assert_allclose(after[1], fresh)
    np.testing.assert_allclose(sim.base_pos_w[1], [1.0, 2.0, robot.DEFAULT_BASE_HEIGHT_M])
    assert sim.time_s[1] == 0.0 and sim.time_s[0] > 0.0


def test_per_env_gains_change_the_applied_torque(model):
    sim = BatchedSim(model, n_envs=2, n_threads=1, decimation=1)
    flying = np.tile(home_qpos(model, z=1.0), (2, 1))
    sim.set_state(np.arange(2), flying)
    sim.set_gains(kp=[10.0] * 12, kd=0.0, env_ids=np.array([1]))
    sim.step(np.tile(robot.DEFAULT_JOINT_POS + 0.1, (2, 1)))
    hip = robot.JOINT_NAMES.index("FR_hip_joint")
    # the sensor reads the torque applied in the (first) substep, from the reset pose: kp * 0.1
    assert sim.joint_torque[0, hip] == pytest.approx(PHYSICS.kp * 0.1, rel=1e-6)
    assert sim.joint_torque[1, hip] == pytest.approx(10.0 * 0.1, rel=1e-6)
    with pytest.raises(ValueError, match="kp and kd must be >= 0"):
        sim.set_gains(kp=-1.0, kd=0.5)


def test_bad_inputs_are_rejected(model):
    sim = BatchedSim(model, n_envs=2, n_threads=1, decimation=1)
    with pytest.raises(ValueError, match=r"q_target: shape \(3, 12\) does not broadcast to \(2, 12\)"):
        sim.step(np.zeros((3, 12)))
    bad = np.tile(robot.DEFAULT_JOINT_POS, (2, 1))
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="q_target: contains NaN or Inf"):
        sim.step(bad)


def test_heading_yaw_matches_yaw_when_standing_and_is_continuous_nose_down():
    yaw = 0.7
    standing = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    assert rotations.heading_yaw(standing) == pytest.approx(yaw)
    assert rotations.yaw_of(standing) == pytest.approx(yaw)
    # pitch nose-down by 90 deg about body y, then yaw: heading stays the yaw
    pitch = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0])
    combined = rotations.quat_multiply(standing, pitch)
    assert rotations.heading_yaw(combined) == pytest.approx(yaw)
    np.testing.assert_allclose(rotations.quat_rotate(combined, np.array([1.0, 0.0, 0.0])), [0.0, 0.0, -1.0],
                               atol=1e-12)
    np.testing.assert_allclose(rotations.cross(np.eye(3)[0], np.eye(3)[1]), np.eye(3)[2])


def test_contacts_and_standing_on_a_heightfield_terrain():
    from jumper_sim import terrain

    tile = terrain.make_terrain("T4_stairs", 5, 0, cfg=terrain.TerrainConfig(collision="hfield"))
    hf_model = build_model(PHYSICS, tile)
    assert hf_model.geom("terrain").type == mujoco.mjtGeom.mjGEOM_HFIELD
    sim = BatchedSim(hf_model, n_envs=1, n_threads=1, decimation=PHYSICS.decimation)
    start = home_qpos(hf_model, xy=tile.start_xy_m, z=tile.start_z_m + robot.DEFAULT_BASE_HEIGHT_M)
    sim.set_state(np.array([0]), start[None])
    for _ in range(50):
        sim.step(robot.DEFAULT_JOINT_POS[None])
    assert sim.foot_contact.all() and not sim.forbidden_contact.any()
    ground = tile.height_field.sample(sim.base_pos_w[:, :2])
    assert sim.base_pos_w[0, 2] - ground[0] > 0.19
    # on the flat start platform the hfield holds the feet as the plane does: same sinkage into the soft contact
    # within 2 mm (a foot meets several hfield prisms, i.e. several contacts, so it sinks ~1.5 mm less)
    feet_ground = tile.height_field.sample(sim.foot_pos_w[0, :, :2])
    plane = BatchedSim(build_model(PHYSICS), n_envs=1, n_threads=1, decimation=PHYSICS.decimation)
    for _ in range(50):
        plane.step(robot.DEFAULT_JOINT_POS[None])
    np.testing.assert_allclose(sim.foot_pos_w[0, :, 2] - feet_ground, plane.foot_pos_w[0, :, 2], atol=0.002)


def test_the_imu_reads_the_state_after_the_step_as_the_base_does(model):
    """sim_node's IMU (orientation, gyro) is the state the joints are read at, not MuJoCo's sensordata of the
    step's start: the trainer observes qpos/qvel, and a controller fed a 2 ms older IMU saw another robot."""
    sim = BatchedSim(model, 2, n_threads=1, decimation=5)
    qvel = np.zeros((2, model.nv))
    qvel[:, 3:6] = (1.5, -2.0, 0.7)  # a tumbling base: orientation and rate change within one physics step
    qpos = np.tile(home_qpos(model), (2, 1))
    qpos[:, 2] = 1.0
    sim.set_state(np.arange(2), qpos, qvel)
    sim.step(np.tile(robot.DEFAULT_JOINT_POS, (2, 1)))
    assert np.array_equal(sim.imu_quat_wxyz, sim.base_quat_wxyz)
    assert np.array_equal(sim.imu_gyro_b, sim.base_ang_vel_b)
    # MuJoCo's own sensors agree with them one physics step earlier (a plain loop on the same start)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos[0], qvel[0]
    data.ctrl[:] = sim._ctrl[0]
    for _ in range(5):
        mujoco.mj_step(model, data)
    gyro = data.sensordata[sim.index.gyro]
    assert not np.allclose(gyro, sim.imu_gyro_b[0], atol=1e-4)  # sensordata: the state before the last step
    mujoco.mj_forward(model, data)
    assert np.allclose(data.sensordata[sim.index.gyro], sim.imu_gyro_b[0], atol=1e-6)
    assert np.allclose(data.sensordata[sim.index.imu_quat], sim.imu_quat_wxyz[0], atol=1e-6)
