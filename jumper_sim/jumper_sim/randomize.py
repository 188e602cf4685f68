"""Domain randomisation of BatchedSim envs (MuJoCo Playground Go1 ranges) for sim_node's optional sim-to-real mode
(and `jumper-train sim2sim --sim2real`). Values are drawn per env from the nominal model, so repeated resets do not
compound. The trainer draws its own (jumper_train/backend.py MujocoBackend.randomize: the mass scale on every body
and a torso mass offset, the base CoM only with randomization.base_com_offset_m), once per env."""

from __future__ import annotations

import numpy as np

from jumper_sim import robot
from jumper_sim.batch import BatchedSim
from jumper_sim.config import DomainRandomizationConfig


def randomize_envs(sim: BatchedSim, env_ids: np.ndarray, rng: np.random.Generator,
                   cfg: DomainRandomizationConfig) -> None:
    """Draw friction, joint frictionloss/armature, base CoM, base and link masses for envs `env_ids`."""
    ids = np.atleast_1d(np.asarray(env_ids, dtype=np.int64))
    if ids.size == 0:
        return
    k = ids.size
    nominal = sim.model
    index = sim.index
    dofs = index.joint_dof
    friction = sim.model_field("geom_friction")
    mu = rng.uniform(*cfg.friction, size=k)
    friction[ids[:, None], index.foot_geoms[None, :], 0] = mu[:, None]
    friction[ids[:, None], index.terrain_geoms[None, :], 0] = mu[:, None]  # every terrain geom (boxes mode)
    frictionloss = sim.model_field("dof_frictionloss")
    frictionloss[ids[:, None], dofs[None, :]] = nominal.dof_frictionloss[dofs] * rng.uniform(
        *cfg.frictionloss_scale, size=(k, dofs.size))
    armature = sim.model_field("dof_armature")
    armature[ids[:, None], dofs[None, :]] = nominal.dof_armature[dofs] * rng.uniform(*cfg.armature_scale,
                                                                                     size=(k, dofs.size))
    base = index.base_body
    ipos = sim.model_field("body_ipos")
    ipos[ids, base] = nominal.body_ipos[base] + rng.uniform(-cfg.base_com_offset_m, cfg.base_com_offset_m, size=(k, 3))
    mass = sim.model_field("body_mass")
    links = np.array([b for b in range(1, nominal.nbody) if b != base and nominal.body_mass[b] > 0.0])
    mass[ids[:, None], links[None, :]] = nominal.body_mass[links] * rng.uniform(*cfg.link_mass_scale,
                                                                               size=(k, links.size))
    mass[ids, base] = nominal.body_mass[base] + rng.uniform(-cfg.base_mass_offset_kg, cfg.base_mass_offset_kg, size=k)
    # masses and inertias feed mj_setConst's derived constants (subtree masses, invweights)
    sim.apply_model_fields(ids)


def jitter_joints(qpos: np.ndarray, sim: BatchedSim, rng: np.random.Generator, noise_rad: float) -> np.ndarray:
    """qpos (k, nq) with U(+-noise_rad) added to the joint angles, clipped to the joint ranges."""
    out = np.array(qpos, dtype=np.float64, copy=True)
    joints = sim.index.joint_qpos
    out[:, joints] = np.clip(out[:, joints] + rng.uniform(-noise_rad, noise_rad, size=(out.shape[0], joints.size)),
                             robot.JOINT_LOWER_RAD, robot.JOINT_UPPER_RAD)
    return out
