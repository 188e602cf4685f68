"""The Go2 model: names/order from robot.py, Menagerie masses, the PD + feed-forward torque clamp."""

import mujoco
import numpy as np
import pytest

from jumper_sim import robot
from jumper_sim.config import PhysicsConfig
from jumper_sim.model import ModelIndex, build_model, home_qpos


@pytest.fixture(scope="module")
def model():
    return build_model(PhysicsConfig())


def test_joint_order_ranges_and_mass(model):
    index = ModelIndex.of(model)
    names = [model.joint(int(j)).name for j in range(1, model.njnt)]
    assert tuple(names) == robot.JOINT_NAMES
    joint_ids = [model.joint(n).id for n in robot.JOINT_NAMES]
    np.testing.assert_allclose(model.jnt_range[joint_ids, 0], robot.JOINT_LOWER_RAD)
    np.testing.assert_allclose(model.jnt_range[joint_ids, 1], robot.JOINT_UPPER_RAD)
    np.testing.assert_allclose(model.jnt_actfrcrange[joint_ids, 1], robot.TORQUE_LIMITS_NM)
    # Menagerie: base 6.921 kg + 4 x (hip 0.678 + thigh 1.152 + calf 0.241352); visual geoms add no mass
    assert mujoco.mj_getTotalmass(model) == pytest.approx(6.921 + 4 * (0.678 + 1.152 + 0.241352))
    np.testing.assert_allclose(model.dof_damping[index.joint_dof], 2.0)
    np.testing.assert_allclose(model.dof_armature[index.joint_dof], 0.01)
    np.testing.assert_allclose(model.dof_frictionloss[index.joint_dof], 0.2)
    np.testing.assert_allclose(model.geom_size[index.foot_geoms, 0], 0.022)


def test_physics_config_reaches_the_model():
    physics = PhysicsConfig(timestep_s=0.002, kp=20.0, kd=0.7, cone="elliptic", impratio=10.0, foot_condim=6,
                            foot_solimp=(0.9, 0.95, 0.001))
    model = build_model(physics)
    index = ModelIndex.of(model)
    assert model.opt.timestep == 0.002 and model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.impratio == 10.0
    np.testing.assert_allclose(model.actuator_gainprm[index.pd_ctrl, 0], 20.0)
    np.testing.assert_allclose(model.actuator_biasprm[index.pd_ctrl, :3], np.tile([0.0, -20.0, -0.7], (12, 1)))
    np.testing.assert_array_equal(model.geom_condim[index.foot_geoms], 6)
    np.testing.assert_allclose(model.geom_solimp[index.foot_geoms, :3], np.tile([0.9, 0.95, 0.001], (4, 1)))


def _joint_torque_after_forward(model, q_target, tau_ff):
    """Applied joint torque (sensor and qfrc_actuator) with the robot pinned in the air at the home pose."""
    index = ModelIndex.of(model)
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model, z=1.0)
    data.ctrl[index.pd_ctrl] = q_target
    data.ctrl[index.ff_ctrl] = tau_ff
    mujoco.mj_forward(model, data)
    return data.sensordata[index.torque], data.qfrc_actuator[index.joint_dof]


def test_torque_clamp_applies_to_the_sum_of_pd_and_feed_forward(model):
    kp = PhysicsConfig().kp
    limits = robot.TORQUE_LIMITS_NM
    home = robot.DEFAULT_JOINT_POS
    # PD alone far beyond the limit, both signs: clamped to exactly +-limit
    sensed, qfrc = _joint_torque_after_forward(model, home + 3.0, 0.0)
    np.testing.assert_allclose(sensed, limits)
    np.testing.assert_allclose(qfrc, limits)
    sensed, _ = _joint_torque_after_forward(model, home - 3.0, 0.0)
    np.testing.assert_allclose(sensed, -limits)
    # PD alone over the limit but cancelled by feed-forward: the clamp acts on the sum, so nothing is clipped
    pd_torque = kp * 1.0
    sensed, _ = _joint_torque_after_forward(model, home + 1.0, -(pd_torque - 5.0))
    np.testing.assert_allclose(sensed, 5.0, atol=1e-9)
    # feed-forward alone beyond the limit is clamped too
    sensed, _ = _joint_torque_after_forward(model, home, 100.0)
    np.testing.assert_allclose(sensed, limits)
    # within the limits the law is exact: kp (q* - q) + tau_ff (dq = 0 here)
    sensed, _ = _joint_torque_after_forward(model, home + 0.1, 1.5)
    np.testing.assert_allclose(sensed, kp * 0.1 + 1.5, atol=1e-9)
