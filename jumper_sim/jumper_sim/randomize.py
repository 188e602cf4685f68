"""Domain randomisation of BatchedSim envs, one implementation for the trainer (jumper_train/backend.py, once per
env) and sim_node's optional sim-to-real mode (every reset, also `jumper-train sim2sim --sim2real`). Values are drawn
per env from the nominal model, so repeated draws do not compound. The ranges are MuJoCo Playground's Go1 ranges; each
side keeps its own YAML keys and defaults (config/sim.yaml sim2real.randomization, the stage YAMLs' randomization)."""

from __future__ import annotations

import dataclasses

import numpy as np

from jumper_sim import robot
from jumper_sim.batch import BatchedSim


@dataclasses.dataclass(frozen=True)
class RandomizationRanges:
    """What randomize_envs draws, per env: foot and terrain sliding friction ~ U(friction) (the feet have geom
    priority, so theirs is the one MuJoCo uses); every body's mass scaled by U(link_mass_scale), then the base's set
    to nominal + U(base_mass_add_kg); joint armature and frictionloss scaled by U(range); the base centre of mass
    moved by U(+-base_com_offset_m) per axis (not drawn at 0)."""

    friction: tuple[float, float]
    link_mass_scale: tuple[float, float]
    base_mass_add_kg: tuple[float, float]
    armature_scale: tuple[float, float]
    frictionloss_scale: tuple[float, float]
    base_com_offset_m: float

    def __post_init__(self) -> None:
        for key in ("friction", "link_mass_scale", "base_mass_add_kg", "armature_scale", "frictionloss_scale"):
            lo, hi = getattr(self, key)
            if not lo <= hi:
                raise ValueError(f"randomization {key}: low {lo} above high {hi}")
        if self.base_com_offset_m < 0.0:
            raise ValueError(f"randomization base_com_offset_m must be >= 0, got {self.base_com_offset_m}")


def randomize_envs(sim: BatchedSim, env_ids: np.ndarray, rng: np.random.Generator, ranges: RandomizationRanges) -> None:
    """Draw the physical parameters of envs `env_ids` (RandomizationRanges) and apply them (mj_setConst).

    The draw order (friction, masses, base mass, armature, frictionloss, CoM) is the trainer's since its first
    runs, so a seed gives the shipped runs' envs."""
    ids = np.atleast_1d(np.asarray(env_ids, dtype=np.int64))
    if ids.size == 0:
        return
    k = ids.size
    nominal = sim.model
    index = sim.index
    dofs = index.joint_dof
    friction = sim.model_field("geom_friction")
    mu = rng.uniform(*ranges.friction, size=k)
    friction[ids[:, None], index.foot_geoms[None, :], 0] = mu[:, None]
    friction[ids[:, None], index.terrain_geoms[None, :], 0] = mu[:, None]  # every terrain geom (boxes mode)
    mass = sim.model_field("body_mass")
    mass[ids] = nominal.body_mass[None, :] * rng.uniform(*ranges.link_mass_scale, size=(k, nominal.nbody))
    base = index.base_body
    mass[ids, base] = nominal.body_mass[base] + rng.uniform(*ranges.base_mass_add_kg, size=k)
    armature = sim.model_field("dof_armature")
    armature[ids[:, None], dofs[None, :]] = nominal.dof_armature[dofs] * rng.uniform(*ranges.armature_scale,
                                                                                     size=(k, dofs.size))
    frictionloss = sim.model_field("dof_frictionloss")
    frictionloss[ids[:, None], dofs[None, :]] = nominal.dof_frictionloss[dofs] * rng.uniform(
        *ranges.frictionloss_scale, size=(k, dofs.size))
    if ranges.base_com_offset_m > 0.0:
        ipos = sim.model_field("body_ipos")
        offset = ranges.base_com_offset_m
        ipos[ids, base] = nominal.body_ipos[base] + rng.uniform(-offset, offset, size=(k, 3))
    # masses and inertias feed mj_setConst's derived constants (subtree masses, invweights)
    sim.apply_model_fields(ids)


def jitter_joints(qpos: np.ndarray, sim: BatchedSim, rng: np.random.Generator, noise_rad: float) -> np.ndarray:
    """qpos (k, nq) with U(+-noise_rad) added to the joint angles, clipped to the joint ranges."""
    out = np.array(qpos, dtype=np.float64, copy=True)
    joints = sim.index.joint_qpos
    out[:, joints] = np.clip(out[:, joints] + rng.uniform(-noise_rad, noise_rad, size=(out.shape[0], joints.size)),
                             robot.JOINT_LOWER_RAD, robot.JOINT_UPPER_RAD)
    return out
