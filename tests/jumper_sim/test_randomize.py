"""Domain randomisation: per env, within the configured ranges, from the nominal model (no compounding)."""

import numpy as np
import pytest

from jumper_sim import robot
from jumper_sim.batch import BatchedSim
from jumper_sim.config import DomainRandomizationConfig, PhysicsConfig
from jumper_sim.model import build_model, home_qpos
from jumper_sim.randomize import jitter_joints, randomize_envs


@pytest.fixture(scope="module")
def model():
    return build_model(PhysicsConfig())


def test_ranges_targets_and_untouched_envs(model):
    cfg = DomainRandomizationConfig()
    sim = BatchedSim(model, n_envs=6, n_threads=1, decimation=1)
    ids = np.array([1, 2, 4])
    rng = np.random.default_rng(0)
    for _ in range(3):  # repeated draws start from the nominal model each time
        randomize_envs(sim, ids, rng, cfg.ranges())
    index = sim.index
    friction = sim.model_field("geom_friction")
    feet = friction[:, index.foot_geoms, 0]
    assert np.all((feet[ids] >= 0.4) & (feet[ids] <= 1.0))
    np.testing.assert_array_equal(feet[ids], np.repeat(friction[ids, index.terrain_geom, 0][:, None], 4, axis=1))
    untouched = np.array([0, 3, 5])
    np.testing.assert_array_equal(feet[untouched], np.full((3, 4), PhysicsConfig().foot_friction))
    mass = sim.model_field("body_mass")
    base = index.base_body
    assert np.all(np.abs(mass[ids, base] - model.body_mass[base]) <= 1.0)
    links = [b for b in range(1, model.nbody) if b != base]
    ratio = mass[ids][:, links] / model.body_mass[links]
    assert np.all((ratio >= 0.9) & (ratio <= 1.1)) and np.ptp(ratio) > 0.0
    com = sim.model_field("body_ipos")[ids, base] - model.body_ipos[base]
    assert np.all(np.abs(com) <= 0.05) and np.abs(com).max() > 0.0
    armature = sim.model_field("dof_armature")[ids][:, index.joint_dof] / model.dof_armature[index.joint_dof]
    assert np.all((armature >= 1.0) & (armature <= 1.05))
    # mj_setConst ran: the heavier/lighter robot's subtree mass follows its body masses
    subtree = sim._batch.get_model(int(ids[0])).body_subtreemass[0]
    assert subtree == pytest.approx(mass[ids[0]].sum())


def test_randomised_envs_stand_with_their_own_weight(model):
    sim = BatchedSim(model, n_envs=2, n_threads=1, decimation=5)
    randomize_envs(sim, np.array([1]), np.random.default_rng(3), DomainRandomizationConfig().ranges())
    sim.set_state(np.arange(2), np.tile(home_qpos(model), (2, 1)))
    for _ in range(50):
        sim.step(np.tile(robot.DEFAULT_JOINT_POS, (2, 1)))
    weights = sim.model_field("body_mass").sum(axis=1) * 9.81
    np.testing.assert_allclose(sim.foot_force_w[..., 2].sum(axis=1), weights, rtol=0.01)
    assert weights[0] != weights[1]


def test_jitter_joints_stays_within_noise_and_limits(model):
    sim = BatchedSim(model, n_envs=1, n_threads=1, decimation=1)
    qpos = np.tile(home_qpos(model), (100, 1))
    jittered = jitter_joints(qpos, sim, np.random.default_rng(0), 0.05)
    delta = jittered[:, sim.index.joint_qpos] - qpos[:, sim.index.joint_qpos]
    assert np.abs(delta).max() <= 0.05 and np.abs(delta).max() > 0.04
    np.testing.assert_array_equal(jittered[:, :7], qpos[:, :7])
