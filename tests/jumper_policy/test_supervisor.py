"""Every supervisor trip (stale, NaN, limits, envelope, e-stop) and the input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jumper_policy.contract import GridSpec, SafetyEnvelope
from jumper_policy.inputs import InputRejected, JointStateMapper, heightmap_values, imu_quaternion_wxyz
from jumper_policy.observations import projected_gravity
from jumper_policy.supervisor import JointLimits, Supervisor, SupervisorConfig, roll_pitch_from_gravity


@pytest.fixture
def sup(go2_limits):
    limits = JointLimits(go2_limits["joint_names"], go2_limits["lower"], go2_limits["upper"], go2_limits["torque"])
    return Supervisor(SupervisorConfig(), limits)


def test_stale_joint_states_and_imu(sup):
    period = 0.02
    fresh = {"joint_states": 1.0, "imu": 1.0}
    assert sup.check_stale(1.05, fresh, ["joint_states", "imu"], period) is None
    trip = sup.check_stale(1.07, {"joint_states": 1.0, "imu": 1.05}, ["joint_states", "imu"], period)
    assert trip.check == "stale" and "joint_states 70.0 ms old (limit 60.0 ms)" in trip.reason and "imu" not in trip.reason
    trip = sup.check_stale(1.0, {"joint_states": 1.0}, ["joint_states", "imu"], period)
    assert "imu never received" in trip.reason


def test_stale_heightmap_uses_its_own_threshold(sup):
    rx = {"joint_states": 1.0, "imu": 1.0, "height_body": 0.85}
    assert sup.check_stale(1.0, rx, ["joint_states", "imu", "height_body"], 0.02) is None  # 150 ms < 200 ms
    rx["height_body"] = 0.75
    assert "height_body" in sup.check_stale(1.0, rx, ["joint_states", "imu", "height_body"], 0.02).reason
    assert sup.check_stale(1.0, rx, ["joint_states", "imu"], 0.02) is None  # not needed by this policy


def test_non_finite(sup):
    assert sup.check_finite("action", np.zeros(12)) is None
    for bad in (np.nan, np.inf, -np.inf):
        v = np.zeros(12)
        v[5] = bad
        trip = sup.check_finite("action", v)
        assert trip.check == "non_finite" and "index 5" in trip.reason and "action" in trip.reason


def test_joint_target_clamped_to_range(sup, go2_limits):
    q = np.array([0.0, 0.9, -1.8] * 4)
    target = q.copy()
    target[2] = -3.5  # below the calf's -2.7227
    target[1] = 4.0  # above the front thigh's 3.4907
    out = sup.limit_command(target, q, np.zeros(12), np.zeros(12), np.zeros(12))  # kp 0: only the range applies
    assert out.n_position_clamped == 2 and out.n_torque_clamped == 0
    assert out.position[2] == pytest.approx(go2_limits["lower"][2]) and out.position[1] == pytest.approx(go2_limits["upper"][1])
    assert sup.position_clamp_count == 2


def test_target_may_press_a_joint_against_its_stop_up_to_the_motor_limit(sup, go2_limits):
    """A target past the range presses the joint against its stop (what the trainer's PD does); at most as far
    as the motor's reach, torque limit / kp."""
    kp, kd = np.full(12, 35.0), np.full(12, 0.5)
    q = np.array(go2_limits["lower"], dtype=float)  # every joint at its lower stop
    reach = np.asarray(go2_limits["torque"]) / kp
    pressing = q - 0.5 * reach
    out = sup.limit_command(pressing, q, np.zeros(12), kp, kd)
    assert out.n_position_clamped == 0 and out.n_torque_clamped == 0
    np.testing.assert_allclose(out.position, pressing)
    too_far = q - 3.0 * reach
    out = sup.limit_command(too_far, q, np.zeros(12), kp, kd)
    assert out.n_position_clamped == 12
    np.testing.assert_allclose(out.position, q - reach)
    torque = kp * (out.position - q)
    np.testing.assert_allclose(np.abs(torque), go2_limits["torque"])


def test_predicted_torque_clamped_to_motor_limit(sup):
    q = np.array([0.0, 0.9, -1.8] * 4)
    dq = np.zeros(12)
    dq[5] = 2.0
    kp, kd = np.full(12, 35.0), np.full(12, 0.5)
    target = q.copy()
    target[0] += 1.0  # 35 Nm > 23.7 Nm (hip)
    target[5] += 0.9  # 31.5 - 1.0 = 30.5 Nm < 45.43 Nm (calf): untouched
    out = sup.limit_command(target, q, dq, kp, kd)
    assert out.n_torque_clamped == 1 and sup.torque_clamp_count == 1
    tau = kp * (out.position - q) - kd * dq
    assert tau[0] == pytest.approx(23.7) and out.position[5] == pytest.approx(target[5])
    assert np.all(np.abs(tau) <= np.array([23.7, 23.7, 45.43] * 4) + 1e-9)


def _gravity_at_pitch(pitch):
    half = pitch / 2.0
    return projected_gravity(np.array([math.cos(half), 0.0, math.sin(half), 0.0]))


def test_roll_pitch_conventions():
    assert roll_pitch_from_gravity(np.array([0.0, 0.0, -1.0])) == pytest.approx((0.0, 0.0))
    assert roll_pitch_from_gravity(_gravity_at_pitch(math.radians(80)))[1] == pytest.approx(math.radians(80))
    assert roll_pitch_from_gravity(np.array([0.0, 1.0, 0.0]))[0] == pytest.approx(math.pi / 2)
    assert abs(roll_pitch_from_gravity(np.array([0.0, 0.0, 1.0]))[1]) == pytest.approx(math.pi)


def test_envelope_follows_the_stage(sup):
    handstand = SafetyEnvelope(math.radians(45), math.radians(-20), math.radians(110), 0.1, 0.8)
    trot = SafetyEnvelope(math.radians(45), math.radians(-45), math.radians(45), 0.15, 0.5)
    nose_down = _gravity_at_pitch(math.radians(85))
    assert sup.check_envelope(handstand, nose_down, 0.4) is None  # the skill's posture is allowed
    trip = sup.check_envelope(trot, nose_down, 0.4)
    assert trip.check == "envelope" and "pitch 85.0 deg outside [-45.0, 45.0]" in trip.reason
    assert "roll" in sup.check_envelope(handstand, np.array([0.0, -0.9, -0.436]), 0.4).reason
    assert "base height 0.050 m" in sup.check_envelope(handstand, nose_down, 0.05).reason
    assert sup.check_envelope(handstand, nose_down, None) is None  # no height estimate: attitude only
    off = Supervisor(SupervisorConfig(enforce_envelope=False), sup.limits)
    assert off.check_envelope(trot, nose_down, 0.0) is None


def test_estop_latches_until_reset(sup):
    assert not sup.estop_latched
    trip = sup.trigger_estop("/estop")
    assert trip.check == "estop" and sup.estop_latched
    sup.trigger_estop("another")
    assert sup.estop_latched
    sup.reset()
    assert not sup.estop_latched


def test_trip_bookkeeping(sup):
    sup.record(sup.check_finite("obs", np.array([np.nan])))
    assert sup.trip_count == 1 and "obs" in str(sup.last_trip)


def test_joint_state_mapping_by_name(go2_limits):
    names = go2_limits["joint_names"]
    mapper = JointStateMapper(names)
    order = list(reversed(range(12)))
    q, dq = mapper.map([names[i] for i in order], [float(i) for i in order], [10.0 + i for i in order])
    assert np.array_equal(q, np.arange(12.0)) and np.array_equal(dq, 10.0 + np.arange(12.0))
    extra = list(names) + ["head_joint"]
    q, _ = mapper.map(extra, list(range(13)), [0.0] * 13)
    assert np.array_equal(q, np.arange(12.0))
    with pytest.raises(InputRejected, match=r"lacks joints \['RL_calf_joint'\]"):
        mapper.map(names[:11], [0.0] * 11, [0.0] * 11)
    with pytest.raises(InputRejected, match="12 names but 11 positions"):
        mapper.map(names, [0.0] * 11, [0.0] * 12)
    with pytest.raises(InputRejected, match="12 names but 0 velocities"):
        mapper.map(names, [0.0] * 12, [])
    with pytest.raises(InputRejected, match="non-finite"):
        mapper.map(names, [np.nan] + [0.0] * 11, [0.0] * 12)
    with pytest.raises(InputRejected, match="repeat"):
        mapper.map(list(names[:11]) + [names[0]], [0.0] * 12, [0.0] * 12)


def test_imu_quaternion_normalised_or_rejected():
    q = imu_quaternion_wxyz(0.0, 0.0, 0.0, 1.02, tolerance=0.05)
    assert np.allclose(q, [1.0, 0.0, 0.0, 0.0])
    q = imu_quaternion_wxyz(0.1, 0.2, 0.3, 0.9, tolerance=0.05)
    assert np.isclose(np.linalg.norm(q), 1.0) and q[0] > 0.89  # reordered to w, x, y, z
    with pytest.raises(InputRejected, match="norm 0.5000"):
        imu_quaternion_wxyz(0.0, 0.0, 0.0, 0.5, tolerance=0.05)
    with pytest.raises(InputRejected, match="not finite"):
        imu_quaternion_wxyz(np.nan, 0.0, 0.0, 1.0, tolerance=0.05)


def test_heightmap_geometry_must_match():
    grid = GridSpec(3, 2, 0.1, 0.05, 0.0)
    assert heightmap_values(3, 2, 0.1, (0.05, 0.0), [-0.3] * 6, grid).shape == (6,)
    with pytest.raises(InputRejected, match="3x3"):
        heightmap_values(3, 3, 0.1, (0.05, 0.0), [-0.3] * 9, grid)
    with pytest.raises(InputRejected, match="resolution"):
        heightmap_values(3, 2, 0.2, (0.05, 0.0), [-0.3] * 6, grid)
    with pytest.raises(InputRejected, match="offset"):
        heightmap_values(3, 2, 0.1, (0.0, 0.0), [-0.3] * 6, grid)
    assert heightmap_values(3, 2, 0.1, None, [-0.3] * 6, grid).shape == (6,)  # foot grid: centre not checked
    with pytest.raises(InputRejected, match="5 values"):
        heightmap_values(3, 2, 0.1, (0.05, 0.0), [-0.3] * 5, grid)
