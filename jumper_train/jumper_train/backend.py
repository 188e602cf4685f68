"""Physics backends behind the env. The RL code only sees the `Backend` protocol, so a MuJoCo Warp (GPU) backend
can be added by implementing it and registering a name in `BACKENDS`, without touching env, PPO or runner.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np


class Backend(Protocol):
    """N robots of one model; arrays are numpy (N, ...) read after step()/set_state() (see jumper_sim.batch)."""

    n_envs: int
    control_dt_s: float
    base_pos_w: np.ndarray
    base_quat_wxyz: np.ndarray
    base_lin_vel_w: np.ndarray
    base_lin_vel_b: np.ndarray
    base_ang_vel_b: np.ndarray
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    joint_torque: np.ndarray
    foot_pos_w: np.ndarray
    foot_contact: np.ndarray
    foot_force_w: np.ndarray
    forbidden_contact: np.ndarray
    unstable: np.ndarray

    def step(self, q_target: np.ndarray, delay_substeps: np.ndarray | None = None) -> None: ...

    def set_state(self, env_ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray | None = None) -> None: ...

    def home_qpos(self) -> np.ndarray: ...

    def randomize(self, rng: np.random.Generator, cfg: Any) -> None: ...


class MujocoBackend:
    """jumper_sim.batch.BatchedSim on CPU threads (mujoco.batch, GIL released, no Python per substep)."""

    def __init__(self, physics: Any, height_field: Any, n_envs: int, n_threads: int):
        import mujoco

        from jumper_sim.batch import BatchedSim
        from jumper_sim.model import build_model, home_qpos

        self.model = build_model(physics, height_field)
        self._sim = BatchedSim(self.model, n_envs, n_threads=n_threads, decimation=physics.decimation)
        self._home = home_qpos(self.model)
        self._mujoco = mujoco
        self.n_envs = n_envs
        self.control_dt_s = self._sim.control_dt_s
        self.index = self._sim.index

    def __getattr__(self, name: str):
        # readout arrays (base_pos_w, joint_pos, ...) are the BatchedSim's, refreshed by every step/set_state
        return getattr(self._sim, name)

    def step(self, q_target: np.ndarray, delay_substeps: np.ndarray | None = None) -> None:
        self._sim.step(q_target, delay_substeps=delay_substeps)

    def set_state(self, env_ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray | None = None) -> None:
        self._sim.set_state(env_ids, qpos, qvel)

    def home_qpos(self) -> np.ndarray:
        return self._home.copy()

    def randomize(self, rng: np.random.Generator, cfg: Any) -> None:
        """Per-env physical parameters (Playground Handstand's ranges, jumper_sim.randomize), drawn once per env."""
        from jumper_sim.randomize import randomize_envs

        randomize_envs(self._sim, np.arange(self.n_envs), rng, cfg.ranges())


BACKENDS: dict[str, Callable[..., Backend]] = {"mujoco": MujocoBackend}


def make_backend(name: str, physics: Any, height_field: Any, n_envs: int, n_threads: int) -> Backend:
    if name not in BACKENDS:
        raise ValueError(f"unknown physics backend {name!r}; available: {sorted(BACKENDS)}")
    return BACKENDS[name](physics, height_field, n_envs, n_threads)
