"""Terrain curriculum over a tiled playground (paper Sec. V-A): promote on consistent success, demote on repeated
failure. 1-D: every env keeps its terrain kind (a column) and moves along the difficulty rows. 2-D (stepping stones,
paper Table IV): two difficulty axes (stone size, stone gap) stepped one at a time.
"""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class CurriculumConfig:
    enabled: bool = False
    n_levels: int = 10            # paper: ten difficulty levels per terrain
    axes: int = 1                 # 1: levels; 2: two independent difficulty axes of n_levels each (stepping stones)
    init_max_level: int = 0       # envs start uniformly in [0, init_max_level] on each axis
    promote_after: int = 2        # consecutive successful episodes that promote one step
    demote_after: int = 2         # consecutive failed episodes that demote one step
    # an env promoted again at the top level (every active axis at n_levels - 1) moves to a random level on each
    # active axis, as IsaacLab's terrain curriculum sends the robots that solved the hardest row. False: it stays.
    solved_to_random_level: bool = False

    def __post_init__(self):
        if self.n_levels < 1 or self.axes not in (1, 2):
            raise ValueError("curriculum: n_levels >= 1 and axes in {1, 2}")
        if not 0 <= self.init_max_level < self.n_levels:
            raise ValueError("curriculum.init_max_level must be in [0, n_levels)")
        if self.promote_after < 1 or self.demote_after < 1:
            raise ValueError("curriculum.promote_after and demote_after must be >= 1")


class Curriculum:
    """Per-env difficulty indices `levels` (N, axes) with success/failure streak counters.

    An episode that neither succeeded nor failed (e.g. it survived but did not travel far enough to count as a
    success) resets both streaks, so only *consecutive* outcomes move an env.
    """

    def __init__(self, cfg: CurriculumConfig, n_envs: int, rng: np.random.Generator,
                 active_axes: np.ndarray | None = None):
        self.cfg = cfg
        self.rng = rng  # the env's generator (its state is the env's to save and restore, in place)
        # (N, axes) bool: which axes an env's terrain has (2-D stones next to 1-D kinds use only axis 0)
        self.active = np.ones((n_envs, cfg.axes), dtype=bool) if active_axes is None else np.asarray(active_axes)
        if self.active.shape != (n_envs, cfg.axes) or not self.active[:, 0].all():
            raise ValueError(f"active_axes must be (n_envs, {cfg.axes}) bool with axis 0 always active")
        self.levels = np.zeros((n_envs, cfg.axes), dtype=np.int64)
        self.success_streak = np.zeros(n_envs, dtype=np.int64)
        self.failure_streak = np.zeros(n_envs, dtype=np.int64)
        self.restart(np.arange(n_envs))

    def restart(self, env_ids: np.ndarray) -> None:
        """These envs start afresh: a level in [0, init_max_level] on each active axis, no streak."""
        env_ids = np.asarray(env_ids)
        self.levels[env_ids] = self.rng.integers(0, self.cfg.init_max_level + 1,
                                                 size=(env_ids.size, self.cfg.axes)) * self.active[env_ids]
        self.success_streak[env_ids] = 0
        self.failure_streak[env_ids] = 0

    @property
    def level(self) -> np.ndarray:
        """Scalar difficulty per env in [0, n_levels - 1]: the level (1-D) or the mean of its active axes (2-D)."""
        return (self.levels * self.active).sum(axis=1) / self.active.sum(axis=1)

    def update(self, env_ids: np.ndarray, success: np.ndarray, failure: np.ndarray) -> np.ndarray:
        """Record finished episodes; returns the env ids whose level changed (their terrain origin must move)."""
        env_ids = np.asarray(env_ids)
        success = np.asarray(success, dtype=bool)
        failure = np.asarray(failure, dtype=bool) & ~success
        if not self.cfg.enabled or env_ids.size == 0:
            return np.zeros(0, dtype=np.int64)
        self.success_streak[env_ids] = np.where(success, self.success_streak[env_ids] + 1, 0)
        self.failure_streak[env_ids] = np.where(failure, self.failure_streak[env_ids] + 1, 0)
        promote = env_ids[self.success_streak[env_ids] >= self.cfg.promote_after]
        demote = env_ids[self.failure_streak[env_ids] >= self.cfg.demote_after]
        top = self.cfg.n_levels - 1
        for i in promote:
            lv, act = self.levels[i], self.active[i]
            if self.cfg.solved_to_random_level and (lv[act] == top).all():
                lv[:] = self.rng.integers(0, self.cfg.n_levels, size=lv.size) * act
                continue
            # 2-D: raise the easier active axis first (ties: axis 0), so the two difficulties grow together.
            axis = int(np.argmin(np.where(act, lv, np.iinfo(np.int64).max)))
            if lv[axis] < top:
                lv[axis] += 1
        for i in demote:
            lv, act = self.levels[i], self.active[i]
            masked = np.where(act, lv, -1)[::-1]
            axis = len(lv) - 1 - int(np.argmax(masked))  # ties: lower the last-raised axis first
            if lv[axis] > 0:
                lv[axis] -= 1
        self.success_streak[promote] = 0
        self.failure_streak[demote] = 0
        return np.union1d(promote, demote).astype(np.int64)

    def state_dict(self) -> dict:
        return {"levels": self.levels.copy(), "active": self.active.copy(), "success_streak": self.success_streak.copy(),
                "failure_streak": self.failure_streak.copy()}

    def load_state_dict(self, state: dict) -> None:
        if np.asarray(state["levels"]).shape != self.levels.shape:
            raise ValueError(f"curriculum state has shape {np.asarray(state['levels']).shape}, "
                             f"this run has {self.levels.shape} (different --envs?)")
        self.levels = np.asarray(state["levels"]).copy()
        self.active = np.asarray(state.get("active", self.active)).copy()
        self.success_streak = np.asarray(state["success_streak"]).copy()
        self.failure_streak = np.asarray(state["failure_streak"]).copy()
