"""The controller core end to end without ROS: autostart, every trip reaching DAMPING, refusals, identical obs."""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np
import pytest

from jumper_policy.config import ControllerConfig, load_config
from jumper_policy.core import ControllerCore, find_default_policy, goal_in_yaw_frame
from jumper_policy.modes import Mode
from jumper_policy.observations import ObservationBuilder, ObservationInputs

REPO = pathlib.Path(__file__).resolve().parents[2]
PERIOD = 0.02


class Robot:
    """Feeds the core the way the node does: JointState order of a driver (not the contract's), ROS xyzw quaternions."""

    def __init__(self, core: ControllerCore, contract) -> None:
        self.core = core
        self.names = list(reversed(contract.joint_names))
        self.q = np.asarray(contract.default_joint_pos) + 0.01 * np.arange(12)
        self.dq = 0.1 * np.arange(12)
        self.quat_xyzw = (0.0, 0.0, 0.0, 1.0)
        self.body = np.full(contract.height_grid_body.n_points, -0.3)
        self.foot = np.linspace(-0.35, -0.25, contract.height_grid_foot.n_points)
        self.grids = (contract.height_grid_body, contract.height_grid_foot)

    def publish(self, now_s: float, imu: bool = True, heights: bool = True, stamp_s: float | None = None) -> None:
        order = [self.core.config.robot.joint_names.index(n) for n in self.names]
        assert self.core.on_joint_state(self.names, self.q[order], self.dq[order], now_s, stamp_s=stamp_s) is None
        if imu:
            assert self.core.on_imu(self.quat_xyzw, (0.1, -0.2, 0.3), now_s, stamp_s=stamp_s) is None
        if heights:
            for region, values, g in (("height_body", self.body, self.grids[0]), ("height_foot", self.foot, self.grids[1])):
                assert self.core.on_heightmap(region, g.rows, g.cols, g.resolution_m, (g.offset_x_m, g.offset_y_m),
                                              values, now_s) is None


@pytest.fixture
def setup(tmp_path, contract, linear_policy_writer):
    path = tmp_path / "policy.onnx"
    linear_policy_writer(path, contract)
    config = dataclasses.replace(ControllerConfig(), autostart=True, stand_duration_s=0.1)
    core = ControllerCore(config, path)
    assert core.policy_problems == []
    return core, Robot(core, contract)


def run(core, robot, t0, steps, **publish):
    results = []
    for k in range(steps):
        t = t0 + k * PERIOD
        robot.publish(t, **publish)
        results.append(core.tick(t))
    return results


def test_shipped_yaml_loads_and_matches_defaults():
    assert load_config(REPO / "config" / "controller.yaml") == ControllerConfig()


def test_yaml_rejects_unknown_keys(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("controller:\n  ros__parameters:\n    autostrat: true\n    supervisor:\n      stale_imu: 2.0\n")
    with pytest.raises(ValueError) as err:
        load_config(bad)
    assert "autostrat" in str(err.value) and "supervisor.stale_imu" in str(err.value)
    bad.write_text("controller:\n  ros__parameters:\n    autostart: 1\n")
    with pytest.raises(ValueError, match="autostart must be true or false"):
        load_config(bad)


def test_autostart_passive_stand_policy(setup):
    core, robot = setup
    results = run(core, robot, 0.0, 12)
    modes = [r.mode for r in results]
    assert modes[0] == Mode.STAND  # first tick with a joint state: STAND at once, from the measured pose
    assert np.allclose(results[0].command.kp, 40.0) and np.allclose(results[0].command.position, robot.q)
    assert Mode.POLICY in modes and modes[-1] == Mode.POLICY
    stand = results[1].command  # one period into a 0.1 s stand-up: 20 % of the way from the measured pose
    default = np.asarray(core.config.robot.default_joint_pos)
    assert np.allclose(stand.kp, 40.0) and np.allclose(stand.position, 0.8 * robot.q + 0.2 * default, atol=1e-9)
    policy = results[-1].command
    assert np.allclose(policy.kp, 35.0) and np.allclose(policy.kd, 0.5)
    assert not np.allclose(policy.position, core.contract.default_joint_pos)  # the policy moves the targets


def test_nothing_is_commanded_before_the_first_joint_state(setup):
    """A simulator holds its start pose until the first command: a damping command before STAND would drop it."""
    core, robot = setup
    silent = [core.tick(k * PERIOD) for k in range(5)]
    assert all(r.command is None and r.mode == Mode.PASSIVE for r in silent)
    first = run(core, robot, 5 * PERIOD, 1)[0]
    assert first.command is not None and first.mode == Mode.STAND


def test_observation_controller_side_equals_trainer_side(setup, contract):
    """The node's path (JointState by name, ROS xyzw, heightmap messages) gives the trainer's batched observation."""
    core, robot = setup
    robot.quat_xyzw = (0.1, 0.6, 0.05, 0.79)
    robot.publish(0.0)
    core.on_cmd_vel(0.4, -0.1, 0.2)
    controller_obs = core.builder.build(core.observation_inputs())
    x, y, z, w = robot.quat_xyzw
    q = np.array([w, x, y, z]) / np.linalg.norm([w, x, y, z])
    other = np.random.default_rng(0)
    batch = ObservationInputs(  # robot of interest at index 1 among 3 training envs
        base_ang_vel_b=np.stack([other.normal(size=3), [0.1, -0.2, 0.3], other.normal(size=3)]),
        base_quat_wxyz=np.stack([[1, 0, 0, 0], q, [0, 1, 0, 0]]),
        joint_pos=np.stack([np.zeros(12), robot.q, np.ones(12)]),
        joint_vel=np.stack([np.zeros(12), robot.dq, np.ones(12)]),
        last_action=np.zeros((3, 12)),
        velocity_command=np.stack([np.zeros(3), [0.4, -0.1, 0.2], np.ones(3)]),
        height_body=np.stack([np.zeros(6), robot.body, np.ones(6)]),
        height_foot=np.stack([np.zeros(4), robot.foot, np.ones(4)]),
    )
    trainer_obs = ObservationBuilder.from_contract(contract).build(batch)
    assert np.allclose(controller_obs[0], trainer_obs[1], atol=1e-6)


@pytest.fixture
def heading_setup(tmp_path, contract, linear_policy_writer):
    from jumper_policy.contract import HeadingControl

    with_heading = dataclasses.replace(contract, heading_control=HeadingControl(stiffness=0.5, max_yaw_rate_radps=0.5))
    path = tmp_path / "heading.onnx"
    linear_policy_writer(path, with_heading)
    core = ControllerCore(dataclasses.replace(ControllerConfig(), autostart=True, stand_duration_s=0.1), path)
    assert core.policy_problems == []
    return core, Robot(core, with_heading)


def _yaw_quat_xyzw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def test_a_heading_trained_policy_holds_the_heading_of_a_straight_command(heading_setup):
    """Trained with heading control, the policy knows wz only as a feedback on its heading error: /cmd_vel with
    wz = 0 holds the heading the robot had, through the trainer's clip(stiffness * error, +-max)."""
    core, robot = heading_setup
    run(core, robot, 0.0, 12)
    assert core.modes.mode == Mode.POLICY
    core.on_cmd_vel(0.3, 0.0, 0.0)
    run(core, robot, 0.24, 1)  # the heading now (yaw 0) is held
    robot.quat_xyzw = _yaw_quat_xyzw(0.4)  # the robot turned 0.4 rad left
    run(core, robot, 0.26, 1)
    np.testing.assert_allclose(core.policy_velocity_command(), [0.3, 0.0, -0.2])  # 0.5 * -0.4
    robot.quat_xyzw = _yaw_quat_xyzw(-2.0)  # far right: the feedback saturates at the trained limit
    robot.publish(0.28)
    np.testing.assert_allclose(core.policy_velocity_command(), [0.3, 0.0, 0.5])
    core.on_cmd_vel(0.3, 0.0, -0.3)  # a turn: passed on as it is, the held heading follows the robot
    np.testing.assert_allclose(core.policy_velocity_command(), [0.3, 0.0, -0.3])
    core.on_cmd_vel(0.3, 0.0, 0.0)
    np.testing.assert_allclose(core.policy_velocity_command(), [0.3, 0.0, 0.0])  # holds yaw -2.0 from here
    core.on_cmd_vel(0.0, 0.0, 0.0)
    np.testing.assert_allclose(core.policy_velocity_command(), [0.0, 0.0, 0.0])  # standing still: no feedback
    # and the observation the policy gets carries the feedback, not the raw /cmd_vel
    core.on_cmd_vel(0.3, 0.0, 0.0)
    robot.quat_xyzw = _yaw_quat_xyzw(-1.8)
    r = run(core, robot, 0.30, 1)[0]
    assert r.mode == Mode.POLICY
    offset = 3 + 3  # base_ang_vel, projected_gravity, then velocity_command
    np.testing.assert_allclose(core.policy.obs_buffer.ravel()[offset:offset + 3], [0.3, 0.0, -0.1], atol=1e-6)


def test_wz_inside_the_deadband_keeps_the_heading_hold(heading_setup):
    """A joystick at rest sends wz of a few hundredths: that must not read as a turn (which would drop the hold and
    let the heading drift); a wz past the deadband is a turn."""
    core, robot = heading_setup
    run(core, robot, 0.0, 12)
    assert core.modes.mode == Mode.POLICY
    assert core.on_cmd_vel(0.3, 0.0, 0.03) is None  # below the default 0.05 rad/s
    np.testing.assert_allclose(core.latest.velocity_command, [0.3, 0.0, 0.0])
    run(core, robot, 0.24, 1)  # held: yaw 0
    robot.quat_xyzw = _yaw_quat_xyzw(0.4)
    core.on_cmd_vel(0.3, 0.0, -0.04)
    run(core, robot, 0.26, 1)
    np.testing.assert_allclose(core.policy_velocity_command(), [0.3, 0.0, -0.2])  # still the feedback on yaw 0
    core.on_cmd_vel(0.3, 0.0, -0.06)  # past it: a turn, passed on
    np.testing.assert_allclose(core.policy_velocity_command(), [0.3, 0.0, -0.06])


def test_cmd_vel_deadband_must_be_three_entries_at_least_zero():
    with pytest.raises(ValueError, match="cmd_vel_deadband"):
        ControllerConfig(cmd_vel_deadband=(0.0, 0.0, -0.1))
    with pytest.raises(ValueError, match="cmd_vel_deadband"):
        ControllerConfig(cmd_vel_deadband=(0.0, 0.05))


def test_cmd_vel_is_kept_inside_the_policys_training_range(tmp_path, contract, linear_policy_writer):
    """A stage-2 policy trained at vx 0.2-0.5 (and standing), vy 0: a 1 m/s sideways-drifting command reaches it as
    (0.5, 0, wz), counted, and the note names both limits."""
    ranged = dataclasses.replace(contract, velocity_command_range=((0.0, 0.5), (0.0, 0.0), (-0.5, 0.5)))
    path = tmp_path / "ranged.onnx"
    linear_policy_writer(path, ranged)
    core = ControllerCore(ControllerConfig(), path)
    assert core.on_cmd_vel(0.3, 0.0, -0.2) is None and core.cmd_vel_clipped == 0
    np.testing.assert_allclose(core.latest.velocity_command, [0.3, 0.0, -0.2])
    assert core.on_cmd_vel(1.0, 0.2, 0.1) is None  # clipped, not refused: the robot still gets a command
    np.testing.assert_allclose(core.latest.velocity_command, [0.5, 0.0, 0.1])
    assert core.cmd_vel_clipped == 1
    assert "training range [[0.0, 0.5], [0.0, 0.0], [-0.5, 0.5]]" in core.last_cmd_vel_clip
    assert core.on_cmd_vel(-0.4, 0.0, 0.0) is None  # backwards: never trained, held at 0
    np.testing.assert_allclose(core.latest.velocity_command, [0.0, 0.0, 0.0])


def test_without_heading_control_cmd_vel_reaches_the_policy_as_it_is(setup):
    core, robot = setup
    run(core, robot, 0.0, 12)
    core.on_cmd_vel(0.3, 0.0, 0.0)
    robot.quat_xyzw = _yaw_quat_xyzw(0.4)
    run(core, robot, 0.24, 1)
    np.testing.assert_allclose(core.policy_velocity_command(), [0.3, 0.0, 0.0])


def test_stale_joint_states_go_to_damping_and_stay(setup):
    core, robot = setup
    run(core, robot, 0.0, 12)
    assert core.modes.mode == Mode.POLICY
    t = 12 * PERIOD + 4 * PERIOD  # joint states stop for 4 periods (> 3)
    r = core.tick(t)
    assert r.mode == Mode.DAMPING and r.trip.check == "stale" and "joint_states" in r.trip.reason
    assert r.command.kp.max() == 0.0 and np.allclose(r.command.kd, core.config.damping_kd)
    later = run(core, robot, t + PERIOD, 5)  # sensors come back: still latched
    assert all(x.mode == Mode.DAMPING for x in later)
    assert core.request_mode("reset", t + 1).ok and core.modes.mode == Mode.PASSIVE


def test_stale_imu_and_heightmap(setup):
    core, robot = setup
    run(core, robot, 0.0, 12)
    r = run(core, robot, 12 * PERIOD, 5, imu=False)[-1]
    assert r.mode == Mode.DAMPING and "imu" in core.supervisor.last_trip.reason
    core.request_mode("reset", 1.0)
    run(core, robot, 1.0, 12)
    assert core.modes.mode == Mode.POLICY
    r = run(core, robot, 1.24, 12, heights=False)[-1]  # 240 ms > 200 ms heightmap limit
    assert r.mode == Mode.DAMPING and "height_body" in core.supervisor.last_trip.reason


def test_nan_action_is_never_published(tmp_path, contract, linear_policy_writer):
    path = tmp_path / "nan.onnx"
    linear_policy_writer(path, contract)
    import onnx
    from onnx import numpy_helper

    model = onnx.load(str(path))
    w = numpy_helper.to_array(model.graph.initializer[0]).copy()
    w[0, 3] = np.nan
    model.graph.initializer[0].CopyFrom(numpy_helper.from_array(w, "W"))
    onnx.save(model, str(path))
    core = ControllerCore(dataclasses.replace(ControllerConfig(), autostart=True, stand_duration_s=0.1), path)
    robot = Robot(core, contract)
    results = run(core, robot, 0.0, 12)
    tripped = [r for r in results if r.trip is not None]
    assert tripped and tripped[0].trip.check == "non_finite" and "action" in tripped[0].trip.reason
    assert all(np.all(np.isfinite(r.command.position)) for r in results)
    assert results[-1].mode == Mode.DAMPING


def test_non_finite_observation_trips(setup):
    core, robot = setup
    run(core, robot, 0.0, 12)
    robot.publish(0.3)
    core.latest.joint_vel = np.full(12, np.inf)  # what a broken estimator upstream would hand over
    r = core.tick(0.3)
    assert r.trip.check == "non_finite" and "observation" in r.trip.reason and r.mode == Mode.DAMPING


def test_envelope_trip_when_upside_down(setup):
    core, robot = setup
    run(core, robot, 0.0, 12)
    robot.quat_xyzw = (1.0, 0.0, 0.0, 0.0)  # rolled 180 deg
    r = run(core, robot, 0.3, 1)[0]
    assert r.mode == Mode.DAMPING and r.trip.check == "envelope"
    assert core.supervisor.last_trip is r.trip and core.supervisor.trip_count == 1


def test_estop_latches_through_false(setup):
    core, robot = setup
    run(core, robot, 0.0, 12)
    core.on_estop(True, 0.3)
    core.on_estop(False, 0.31)
    r = run(core, robot, 0.32, 3)[-1]
    assert r.mode == Mode.DAMPING and "e-stop" in core.modes.damping_reason
    assert not core.request_mode("stand", 0.4).ok
    assert core.request_mode("passive", 0.5).ok and not core.supervisor.estop_latched


def test_targets_clamped_to_torque_limit_and_counted(setup):
    core, robot = setup
    run(core, robot, 0.0, 12)
    robot.q = robot.q.copy()
    robot.q[2] += 1.0  # calf pushed 1 rad off its target: 35 Nm/rad * 1 rad is within 45 Nm; hip next
    robot.q[0] += 0.9  # hip 0.9 rad off: ~31 Nm > 23.7 Nm
    r = run(core, robot, 0.3, 1)[0]
    tau = r.command.kp * (r.command.position - robot.q) - r.command.kd * robot.dq
    assert np.all(np.abs(tau) <= np.asarray(core.config.robot.torque_limits_nm) + 1e-6)
    assert core.supervisor.torque_clamp_count >= 1


def test_bad_model_is_refused_with_every_reason(tmp_path, contract, linear_policy_writer):
    path = tmp_path / "p.onnx"
    linear_policy_writer(path, dataclasses.replace(contract, stance_leg="RR", control_period_s=0.005))
    core = ControllerCore(dataclasses.replace(ControllerConfig(), control_period_s=0.02, autostart=True,
                                              stand_duration_s=0.1), path)
    assert len(core.policy_problems) == 2
    robot = Robot(core, contract)
    results = run(core, robot, 0.0, 20)
    assert all(r.mode != Mode.POLICY for r in results) and results[-1].mode == Mode.STAND  # stands, never runs
    assert "stance_leg" in results[-1].refusal  # autostart says why it cannot go on
    refused = core.request_mode("policy", 1.0)
    assert not refused.ok and "stance_leg" in refused.message and "control_period_s" in refused.message


def test_missing_policy_is_refused(tmp_path):
    core = ControllerCore(ControllerConfig(), tmp_path / "absent.onnx")
    assert "does not exist" in core.policy_problems[0]
    core2 = ControllerCore(ControllerConfig(), None)
    assert "no policy file" in core2.policy_problems[0]


def test_rejected_inputs_are_counted_not_raised(setup):
    core, _ = setup
    assert "lacks joints" in core.on_joint_state(["FR_hip_joint"], [0.0], [0.0], 0.0)
    assert "norm" in core.on_imu((0.0, 0.0, 0.0, 3.0), (0, 0, 0), 0.0)
    assert "3x3" in core.on_heightmap("height_body", 3, 3, 0.1, (0.05, 0.0), [0.0] * 9, 0.0)
    assert "region 1" in core.on_heightmap("height_body", 3, 2, 0.1, (0.05, 0.0), [0.0] * 6, 0.0, region_id=1)
    # the foot grid's centre follows the stance foot: any origin is fine, the shape and resolution are not
    assert core.on_heightmap("height_foot", 2, 2, 0.05, (0.21, 0.13), [0.0] * 4, 0.0, region_id=1) is None
    assert "resolution" in core.on_heightmap("height_foot", 2, 2, 0.1, (0.21, 0.13), [0.0] * 4, 0.0)
    assert core.rejected == {"joint_states": 1, "imu": 1, "height_body": 2, "height_foot": 1}
    assert "joint_states" not in core.latest.rx_s


def test_new_episode_goes_back_through_stand(setup):
    core, robot = setup
    core.on_episode(0, 0.0)
    run(core, robot, 0.0, 12)
    assert core.modes.mode == Mode.POLICY
    core.on_episode(1, 0.23)
    assert core.modes.mode == Mode.STAND


FALLEN_Q = np.array([0.4, 2.2, -2.7] * 4)  # legs folded, as after a fall onto the back
HOME_Q = np.array([0.0, 0.9, -1.8] * 4) + 0.02 * np.cos(np.arange(12))  # the reset pose, with a little joint noise


def _stand_targets_from(core, robot, t, pose):
    """The STAND command of the tick at t starts at `pose`, and one period later is 20 % of the way to default."""
    default = np.asarray(core.config.robot.default_joint_pos)
    first, second = run(core, robot, t, 2)
    assert first.mode == Mode.STAND and np.allclose(first.command.kp, core.config.stand_kp)
    assert np.allclose(first.command.position, pose, atol=1e-9), "STAND did not start at the post-reset pose"
    assert np.allclose(second.command.position, 0.8 * pose + 0.2 * default, atol=1e-9)


@pytest.mark.parametrize("order", ["episode-joints-tick", "episode-tick-joints-tick", "joints-episode-tick-joints"])
def test_rearm_after_a_fall_stands_from_the_post_reset_pose(setup, order):
    """Fallen -> DAMPING -> new episode (robot back in its home pose): STAND starts at the home pose, whatever the
    order in which the EpisodeStatus, the first post-reset JointState and the next tick arrive."""
    core, robot = setup
    core.config = dataclasses.replace(core.config, rearm_on_new_episode=True)
    core.on_episode(0, 0.0)
    run(core, robot, 0.0, 12)
    robot.q, robot.quat_xyzw = FALLEN_Q, (1.0, 0.0, 0.0, 0.0)  # on its back
    assert run(core, robot, 0.24, 1)[0].mode == Mode.DAMPING
    robot.q, robot.quat_xyzw = HOME_Q, (0.0, 0.0, 0.0, 1.0)  # the simulator reset the robot
    t = 0.26
    if order.startswith("joints"):  # a post-reset JointState before the EpisodeStatus: not known to be post-reset
        robot.publish(0.25)
    assert core.on_episode(1, 0.255) == "damping -> passive (reset)"
    if "tick-joints" in order:
        r = core.tick(t)  # nothing heard since the reset: nothing is sent (the simulator holds its start pose)
        assert r.command is None and r.mode == Mode.PASSIVE
        t += PERIOD
    _stand_targets_from(core, robot, t, HOME_Q)


def test_a_pre_reset_joint_state_delivered_after_the_new_episode_is_recognised_by_its_stamp(setup):
    """The simulator reset at sim time 5.0; a JointState it published before (the fallen pose, stamped 4.998) reaches
    the controller after the EpisodeStatus of the new episode: STAND must not start from it."""
    core, robot = setup
    core.config = dataclasses.replace(core.config, rearm_on_new_episode=True)
    core.on_episode(0, 0.0, started_at_s=0.0)
    run(core, robot, 0.0, 12)
    robot.q, robot.quat_xyzw = FALLEN_Q, (1.0, 0.0, 0.0, 0.0)
    assert run(core, robot, 0.24, 1)[0].mode == Mode.DAMPING
    assert core.on_episode(1, 0.255, started_at_s=5.0) == "damping -> passive (reset)"
    robot.publish(0.256, stamp_s=4.998)  # late, pre-reset: dropped
    r = core.tick(0.26)
    assert r.command is None and r.mode == Mode.PASSIVE, "a pre-reset state counted as post-reset"
    robot.q, robot.quat_xyzw = HOME_Q, (0.0, 0.0, 0.0, 1.0)
    robot.publish(0.265, stamp_s=5.002)  # the first post-reset state
    r = core.tick(0.27)
    assert r.mode == Mode.STAND and np.allclose(r.command.position, HOME_Q, atol=1e-9)


@pytest.mark.parametrize("from_mode", [Mode.STAND, Mode.POLICY], ids=lambda m: m.label)
@pytest.mark.parametrize("tick_before_joints", [False, True])
def test_new_episode_restarts_stand_from_the_post_reset_pose(setup, from_mode, tick_before_joints):
    core, robot = setup
    core.on_episode(0, 0.0)
    run(core, robot, 0.0, 12 if from_mode == Mode.POLICY else 2)
    assert core.modes.mode == from_mode
    pre_reset_q = robot.q.copy()
    said = core.on_episode(1, 0.25)
    assert said is not None and "stand" in said and core.modes.stand_pending, "the new episode did not restart STAND"
    robot.q = HOME_Q
    t = 0.26
    if tick_before_joints:
        r = core.tick(t)
        assert r.command is None and r.mode == Mode.STAND, "sent a command computed from pre-reset data"
        assert not core.request_mode("policy", t).ok  # the stand-up has not started
        t += PERIOD
    _stand_targets_from(core, robot, t, HOME_Q)
    later = run(core, robot, t + 2 * PERIOD, 10)  # the whole stand-up (0.1 s from t), then POLICY by autostart
    first_policy = next(k for k, r in enumerate(later) if r.mode == Mode.POLICY)
    assert (2 + first_policy) * PERIOD >= core.config.stand_duration_s - 1e-9  # timed from the post-reset pose
    assert not any(np.allclose(r.command.position, pre_reset_q) for r in later)


def test_no_joint_state_after_a_new_episode_trips_to_damping(setup):
    core, robot = setup
    core.on_episode(0, 0.0)
    run(core, robot, 0.0, 12)
    pre_reset_q = robot.q.copy()
    core.on_episode(1, 0.25)
    silent = [core.tick(0.26 + k * PERIOD) for k in range(3)]  # up to 3 periods (the joint staleness limit)
    assert all(r.command is None and r.mode == Mode.STAND for r in silent)
    r = core.tick(0.32)
    assert r.mode == Mode.DAMPING and r.trip.check == "stale" and "since the new episode" in r.trip.reason
    assert r.command.kp.max() == 0.0 and not np.allclose(r.command.position, pre_reset_q)


def test_new_episode_without_rearm_keeps_damping(setup):
    core, robot = setup
    core.on_episode(0, 0.0)
    run(core, robot, 0.0, 12)
    robot.q = FALLEN_Q
    core.request_mode("damping", 0.25)
    run(core, robot, 0.25, 1)
    assert core.on_episode(1, 0.26) is None
    r = core.tick(0.27)  # still latched: damping goes on, without the pre-reset pose in it
    assert r.mode == Mode.DAMPING and r.command.kp.max() == 0.0 and not np.allclose(r.command.position, FALLEN_Q)
    robot.q = HOME_Q
    assert np.allclose(run(core, robot, 0.28, 1)[0].command.position, HOME_Q)


def test_cmd_vel_clipped_and_goal_frame(setup):
    core, _ = setup
    core.on_cmd_vel(5.0, -5.0, 0.1)
    assert np.allclose(core.latest.velocity_command, [1.0, -0.5, 0.1])
    yaw = math.pi / 2  # base faces +y: a goal 1 m along +y is straight ahead
    g = goal_in_yaw_frame(np.array([2.0, 1.0]), np.array([2.0, 0.0]), np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]))
    assert np.allclose(g, [1.0, 0.0, 1.0])


def test_find_default_policy(tmp_path):
    assert find_default_policy([tmp_path]) is None
    for stage in (0, 2):
        (tmp_path / f"stage{stage}").mkdir()
        (tmp_path / f"stage{stage}" / "policy.onnx").write_bytes(b"x")
    assert find_default_policy([tmp_path]).parent.name == "stage2"
    (tmp_path / "stage3").mkdir()
    (tmp_path / "stage3" / "policy.onnx").write_bytes(b"x")
    assert find_default_policy([tmp_path / "none", tmp_path]).parent.name == "stage3"


def test_clock_jumping_back_keeps_input_ages(setup):
    core, robot = setup
    run(core, robot, 100.0, 12)
    assert core.modes.mode == Mode.POLICY
    core.tick(100.3)  # last inputs at 100.22: 80 ms old -> stale trip either way, here it must still be seen
    assert core.modes.mode == Mode.DAMPING
    core.request_mode("reset", 100.3)
    run(core, robot, 100.4, 12)
    assert core.modes.mode == Mode.POLICY
    core.tick(1.0)  # /clock restarted near zero with no new sensor data since: inputs keep their age
    assert core.modes.mode == Mode.POLICY
    core.tick(1.1)  # and then go stale in sim time as they should
    assert core.modes.mode == Mode.DAMPING and "stale" in core.modes.damping_reason
