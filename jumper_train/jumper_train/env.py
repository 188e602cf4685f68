"""The batched training env: N Go2s on a `Backend`, observations through jumper_policy's builder (the same function
the controller calls), rewards and terminations from the term tables, terrain curriculum, vectorised over N.

Heading frame: a handstand has its body x axis vertical, where the usual yaw (body x projected on the ground)
is undefined. We use the heading of (body_x + body_z) projected on the ground: it equals the usual yaw when
standing, stays continuous while the robot pitches nose-down, and is the direction its back faces in the
handstand. Commands, goal_b and the heightmap grids are expressed in this frame.
"""
from __future__ import annotations

import copy
import dataclasses
import math
from typing import Any, Sequence

import numpy as np

from jumper_policy.contract import (CONTRACT_VERSION, GridSpec, HeadingControl, ObservationTerm, PolicyContract,
                                    Provenance, SafetyEnvelope)
from jumper_policy.observations import TERMS as OBS_TERMS
from jumper_policy.observations import ObservationBuilder, ObservationInputs, TermContext, action_to_joint_targets
from jumper_sim import robot, rotations
from jumper_sim.config import PhysicsConfig, from_mapping
from jumper_sim.heightmap import sample_grid_relative

from .backend import make_backend
from .config import ConfigError, EnvConfig, GridConfig
from .curriculum import Curriculum
from .terms import EnvState, RewardManager, TerminationManager, track_lin_vel_exp

LEGS = robot.LEG_NAMES
REAR_FEET = np.array([LEGS.index("RR"), LEGS.index("RL")])
N_PRIVILEGED = 3 + 1 + 4 + 4  # base_lin_vel_b, base height, foot contacts, foot heights


def heading_yaw(quat_wxyz: np.ndarray) -> np.ndarray:
    """The heading shared with sim_node and the controller (see the module docstring)."""
    return rotations.heading_yaw(quat_wxyz)


def _grid(cfg: GridConfig | None) -> GridSpec | None:
    return None if cfg is None else GridSpec(cfg.rows, cfg.cols, cfg.resolution_m, cfg.offset_x_m, cfg.offset_y_m)


def progress_along_command(vel_w_xy: np.ndarray, cmd_xy: np.ndarray, path_yaw: np.ndarray,
                           dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One step of a velocity episode's progress: (distance made good along the commanded path, commanded
    distance); (N, 2) world velocity and heading-frame command, (N,) path_yaw, (N,) outputs.

    The commanded path is where a robot that tracked its command exactly would go: the heading-frame command turned
    to the world by path_yaw, the commanded heading (the spawn yaw integrating the yaw-rate command, or the target
    of heading control). Velocity success compares the sums rather than the straight-line displacement, which a
    yaw-rate command makes meaningless (0.5 rad/s over 10 s turns the path through a 5 rad arc, whose chord is 0.24
    of its length); and it measures in the world rather than in the robot's own heading frame, where a robot whose
    heading drifts (one that hops in circles) still makes good every metre of a forward command."""
    c, s = np.cos(path_yaw), np.sin(path_yaw)
    cmd_w = np.column_stack((c * cmd_xy[:, 0] - s * cmd_xy[:, 1], s * cmd_xy[:, 0] + c * cmd_xy[:, 1]))
    speed = np.linalg.norm(cmd_xy, axis=1)
    along = np.sum(vel_w_xy * cmd_w, axis=1) / np.maximum(speed, 1e-9)
    return along * dt, speed * dt


@dataclasses.dataclass(frozen=True)
class SettledStand:
    """The robot standing settled on flat ground: joints, base height above the ground, base attitude (no yaw)."""

    joint_pos: np.ndarray
    base_height_m: float
    base_quat_wxyz: np.ndarray


def settled_stand(physics: PhysicsConfig, settle_s: float, kp: float, kd: float) -> SettledStand:
    """Drop the Go2 at the default pose onto a plane and PD-hold that pose (kp, kd) for settle_s: the state a
    controller hands to the policy after its STAND phase. One env, computed once per JumperEnv."""
    from jumper_sim.batch import BatchedSim
    from jumper_sim.model import build_model, home_qpos

    model = build_model(physics, None)
    sim = BatchedSim(model, 1, n_threads=1, decimation=physics.decimation)
    sim.set_state(np.array([0]), home_qpos(model)[None])
    sim.set_gains(kp, kd)
    target = np.asarray(robot.DEFAULT_JOINT_POS, dtype=np.float64)[None]
    for _ in range(max(1, round(settle_s / sim.control_dt_s))):
        sim.step(target)
    quat = sim.base_quat_wxyz[0].copy()
    yaw = float(rotations.heading_yaw(quat))
    unyaw = np.array([math.cos(-yaw / 2), 0.0, 0.0, math.sin(-yaw / 2)])
    return SettledStand(sim.joint_pos[0].copy(), float(sim.base_pos_w[0, 2]),
                        rotations.normalize(rotations.quat_multiply(unyaw, quat)))


@dataclasses.dataclass
class StepResult:
    obs: np.ndarray               # (N, D) after resets
    critic_obs: np.ndarray        # (N, Dc) after resets
    reward: np.ndarray            # (N,)
    done: np.ndarray              # (N,) bool: episode ended this step (any reason)
    time_out: np.ndarray          # (N,) bool: ended by the time limit only (bootstrap)
    terminal_critic_obs: np.ndarray  # (N, Dc) critic obs of the state the episode ended in (before reset)
    reward_terms: dict[str, np.ndarray]
    episodes: list[dict[str, Any]]  # one record per finished episode


def assign_kinds(n_envs: int, n_kinds: int, weights: Sequence[float] = ()) -> np.ndarray:
    """(N,) each env's terrain kind. Equal shares: env i on kind i mod K. Weighted: env i on the kind whose share
    of [0, 1) holds frac(i * golden ratio), a low-discrepancy sequence, so each kind gets its share to within a
    few envs and is spread over the env indices (and the threads that step them), not bunched in one block."""
    if n_kinds <= 1:
        return np.zeros(n_envs, dtype=np.int64)
    if not weights:
        return np.arange(n_envs) % n_kinds
    edges = np.cumsum(np.asarray(weights, dtype=np.float64))
    u = (np.arange(n_envs) * 0.6180339887498949) % 1.0
    return np.minimum(np.searchsorted(edges / edges[-1], u, side="right"), n_kinds - 1).astype(np.int64)


class JumperEnv:
    def __init__(self, cfg: EnvConfig, stage: int, seed: int):
        self.cfg = cfg
        self.stage = stage
        self.n = cfg.n_envs
        self.rng = np.random.default_rng(seed)
        self.physics: PhysicsConfig = from_mapping(PhysicsConfig, cfg.physics)
        self.stance_foot = LEGS.index(cfg.stance_leg)
        self.grid_body = _grid(cfg.height_grid_body)
        self.grid_foot = _grid(cfg.height_grid_foot)

        self.playground = None
        height_field = None
        if cfg.terrain.kinds:
            from jumper_sim.terrain import TerrainConfig as SimTerrainConfig, make_playground

            tcfg = from_mapping(SimTerrainConfig, cfg.terrain.params)
            if cfg.terrain.stones_2d:
                from .stones2d import make_stones_2d_playground

                self.playground = make_stones_2d_playground(cfg.terrain.kinds, cfg.curriculum.n_levels,
                                                            cfg.terrain.seed, tcfg)
            else:
                self.playground = make_playground(cfg.terrain.kinds, cfg.curriculum.n_levels, cfg.terrain.seed, tcfg)
            height_field = self.playground.height_field
        self.height_field = height_field
        self.backend = make_backend(cfg.backend, self.physics, height_field, self.n, cfg.n_threads)
        self.dt = self.backend.control_dt_s
        self.max_episode_steps = int(round(cfg.episode_length_s / self.dt))
        if cfg.randomization.enabled:
            self.backend.randomize(self.rng, cfg.randomization)
        init = cfg.init
        self.settled = (settled_stand(self.physics, init.settle_s, init.settle_kp, init.settle_kd)
                        if init.settled_stand_fraction > 0.0 else None)
        self.latency_range_substeps = self._latency_range(cfg.action_latency_s)
        self.latency_substeps = np.zeros(self.n, dtype=np.int64)  # this episode's action latency per env

        self.contract = self._make_contract()
        self.builder = ObservationBuilder.from_contract(self.contract)
        self.history = self.builder.make_history(self.n) if self.builder.needs_history else None
        # the critic sees the current values of the same terms (no history) plus privileged state
        critic_terms = tuple(dataclasses.replace(t, history=1) for t in self.contract.observation_terms)
        self.critic_builder = ObservationBuilder(critic_terms, self.contract.default_joint_pos,
                                                 self.grid_body, self.grid_foot)
        self.obs_dim = self.builder.obs_dim
        self.critic_obs_dim = self.critic_builder.obs_dim + (N_PRIVILEGED if cfg.privileged_critic else 0)

        self.rewards = RewardManager(cfg.rewards)
        self.terminations = TerminationManager(cfg.terminations)
        self.kind_ids = assign_kinds(self.n, len(cfg.terrain.kinds), cfg.terrain.kind_weights)  # index into kinds
        self.resume_note: str | None = None  # set by load_state_dict when the terrain kinds changed
        active = None
        if cfg.terrain.stones_2d:
            # playground columns: the other kinds in order, then one T6 column per stone size level (axis 1)
            others = [k for k in cfg.terrain.kinds if k != "T6_stones"]
            self._stones_kind = cfg.terrain.kinds.index("T6_stones")
            self._kind_column = np.array([others.index(k) if k in others else -1 for k in cfg.terrain.kinds])
            self._first_stones_column = len(others)
            active = np.column_stack((np.ones(self.n, dtype=bool), self.kind_ids == self._stones_kind))
        self.curriculum = Curriculum(cfg.curriculum, self.n, self.rng, active)

        j = robot.N_JOINTS
        self.default_joint_pos = np.asarray(robot.DEFAULT_JOINT_POS, dtype=np.float64)
        self.episode_step = np.zeros(self.n, dtype=np.int64)
        self.action = np.zeros((self.n, j))
        self.last_action = np.zeros((self.n, j))
        self.last_last_action = np.zeros((self.n, j))
        self.prev_joint_vel = np.zeros((self.n, j))
        self.command = np.zeros((self.n, 3))
        self.command_timer = np.zeros(self.n)
        # the commanded heading (rad, world): integrates the yaw-rate command, or holds heading control's target
        self.command_heading = np.zeros(self.n)
        self.command_standing = np.zeros(self.n, dtype=bool)  # this command is a zero command (T1-style stand)
        self.origin_w = np.zeros((self.n, 3))
        self.goal_w = np.zeros((self.n, 2))
        self.goal_half = np.zeros((self.n, 2))
        self.goal_start_dist = np.ones(self.n)
        self.goal_steps = np.zeros(self.n, dtype=np.int64)  # consecutive steps with the base in the goal region
        self.episode_sums = {name: np.zeros(self.n) for name in self.rewards.names}
        self.episode_return = np.zeros(self.n)
        self.metric_sums = {k: np.zeros(self.n) for k in ("rear_air", "front_air", "base_contact", "mono_contact",
                                                          "mono_steps", "track_vel", "progress_m", "commanded_m",
                                                          "hold_steps", "hold_ok", "in_goal_steps", "before_goal")}
        self.initial_episode_step = np.zeros(self.n, dtype=np.int64)

    # ----------------------------------------------------------------------------------------------- set-up
    def _make_contract(self) -> PolicyContract:
        cfg = self.cfg
        ctx = TermContext(n_joints=robot.N_JOINTS, grid_body=self.grid_body, grid_foot=self.grid_foot)
        terms = []
        for t in cfg.observation:
            if t.name not in OBS_TERMS:
                raise ValueError(f"env.observation: unknown term {t.name!r}; known: {sorted(OBS_TERMS)}")
            size = OBS_TERMS[t.name].size(ctx)
            if size is None:
                raise ValueError(f"env.observation: term {t.name!r} needs {OBS_TERMS[t.name].needs}")
            terms.append(ObservationTerm(t.name, size, t.scale, t.clip, t.history, tuple(t.params.items())))
        e = cfg.envelope
        return PolicyContract(
            version=CONTRACT_VERSION, stage=self.stage, command_type=cfg.commands.type, stance_leg=cfg.stance_leg,
            observation_terms=tuple(terms), joint_names=robot.JOINT_NAMES,
            default_joint_pos=tuple(robot.DEFAULT_JOINT_POS), action_scale=(cfg.action_scale,) * robot.N_JOINTS,
            action_offset=tuple(robot.DEFAULT_JOINT_POS), action_clip=cfg.action_clip,
            kp=(self.physics.kp,) * robot.N_JOINTS, kd=(self.physics.kd,) * robot.N_JOINTS,
            control_period_s=self.physics.control_period_s, height_grid_body=self.grid_body,
            height_grid_foot=self.grid_foot,
            envelope=SafetyEnvelope(e.max_roll_rad, e.min_pitch_rad, e.max_pitch_rad, e.min_base_height_m,
                                    e.max_base_height_m),
            provenance=Provenance(config_hash="", iteration=0, env_steps=0, created_utc=""),
            heading_control=self._heading_control_contract(), velocity_command_range=self._command_range_contract(),
            stance_leg_may_touch=self._stance_leg_may_touch(), goal_hold_s=self._goal_hold_s())

    def _goal_hold_s(self) -> float:
        """goal_reached's hold_s (0: the goal counted on entering, or no goal termination)."""
        holds = [float(t.params.get("hold_s", 0.0)) for t in self.cfg.terminations if t.name == "goal_reached"]
        return max(holds, default=0.0)

    def _stance_leg_may_touch(self) -> bool:
        """The paper's contact rule: no illegal_contact termination lists a link of the stance leg."""
        links = robot.leg_contact_groups(self.cfg.stance_leg)
        for t in self.cfg.terminations:
            if t.name == "illegal_contact" and links & set(t.params.get("groups", ("base",))):
                return False
        return True

    def _command_range_contract(self) -> tuple[tuple[float, float], ...] | None:
        """Per axis the commands drawn in training, with 0 where zero commands were drawn too; with heading
        control the yaw rate is its feedback, within ang_vel_z_radps all the same."""
        c = self.cfg.commands
        if c.type != "velocity":
            return None
        box = []
        for lo, hi in (c.lin_vel_x_mps, c.lin_vel_y_mps, c.ang_vel_z_radps):
            if c.zero_fraction > 0.0:
                lo, hi = min(lo, 0.0), max(hi, 0.0)
            box.append((float(lo), float(hi)))
        return tuple(box)

    def _heading_control_contract(self) -> HeadingControl | None:
        c = self.cfg.commands
        if c.type != "velocity" or not c.heading_control:
            return None
        low, high = c.ang_vel_z_radps
        if low != -high:
            raise ConfigError(f"env.commands.ang_vel_z_radps {[low, high]}: heading control needs a range symmetric "
                              "about 0 (the contract carries one yaw-rate limit)")
        return HeadingControl(c.heading_stiffness, high)

    def terrain_height(self, xy: np.ndarray) -> np.ndarray:
        if self.height_field is None:
            return np.zeros(xy.shape[:-1])
        return self.height_field.sample(xy)

    # ----------------------------------------------------------------------------------------------- resets
    def _latency_range(self, latency_s: tuple[float, float]) -> tuple[int, int]:
        """(low, high) whole physics substeps of action latency; high must stay below one control period."""
        timestep = self.physics.timestep_s
        low, high = (int(round(v / timestep)) for v in latency_s)
        if high >= self.physics.decimation:
            raise ConfigError(f"env.action_latency_s {list(latency_s)}: {high} substeps of {timestep} s reach the "
                              f"control period ({self.physics.decimation} substeps); keep it below {self.dt} s")
        return low, high

    def reset(self) -> tuple[np.ndarray, np.ndarray]:
        """Reset every env; returns (obs, critic_obs)."""
        ids = np.arange(self.n)
        self._reset_envs(ids)
        if self.cfg.init.random_initial_episode_step:
            self.episode_step[:] = self.rng.integers(0, self.max_episode_steps, size=self.n)
        self.initial_episode_step = self.episode_step.copy()
        if self.history is not None:
            self.history.reset()
        return self._observe()

    def _offset_goals(self, goal_xy: np.ndarray, goal_half: np.ndarray) -> np.ndarray:
        """commands.goal_offset_x_m: the goal centres moved along +x, the regions at most to the playground's far
        edge (at the last level there is no next tile's start platform to stop on). Drawn only when configured:
        other runs keep their random stream."""
        lo, hi = self.cfg.commands.goal_offset_x_m
        if self.cfg.commands.type != "goal" or (lo == 0.0 and hi == 0.0):
            return goal_xy
        offset = self.rng.uniform(lo, hi, size=goal_xy.shape[0])
        far_edge_x = self.playground.n_levels * self.playground.tile_size_xy_m[0]
        room = far_edge_x - (goal_xy[:, 0] + goal_half[:, 0])
        moved = goal_xy.copy()
        moved[:, 0] += np.where(np.all(goal_half > 0.0, axis=1), np.minimum(offset, room), 0.0)
        return moved

    def _reset_envs(self, ids: np.ndarray) -> None:
        if ids.size == 0:
            return
        k = ids.size
        init = self.cfg.init
        if self.playground is not None:
            row, col = self._tiles(ids)
            xy = self.playground.origins_for(row, col)
            goal_xy, goal_half = self.playground.goals_for(row, col)
            goal_xy = self._offset_goals(goal_xy, goal_half)
        else:
            xy = np.zeros((k, 2))
            goal_xy, goal_half = np.zeros((k, 2)), np.zeros((k, 2))
        xy = xy + self.rng.uniform(-init.xy_noise_m, init.xy_noise_m, size=(k, 2))
        ground = self.terrain_height(xy)
        self.origin_w[ids] = np.column_stack((xy, ground))
        # tiles run along +x, so terrain stages configure a small yaw range; flat stages any heading
        yaw = self.rng.uniform(-init.yaw_range_rad, init.yaw_range_rad, size=k)
        qpos = np.tile(self.backend.home_qpos(), (k, 1))
        ix = self.backend.index
        qpos[:, ix.root_qpos:ix.root_qpos + 2] = xy
        qpos[:, ix.root_qpos + 2] = ground + robot.DEFAULT_BASE_HEIGHT_M
        yaw_quat = np.column_stack((np.cos(yaw / 2), np.zeros(k), np.zeros(k), np.sin(yaw / 2)))
        qpos[:, ix.root_qpos + 3:ix.root_qpos + 7] = yaw_quat
        qpos[:, ix.joint_qpos] = self.default_joint_pos + self.rng.uniform(
            -init.joint_noise_rad, init.joint_noise_rad, size=(k, robot.N_JOINTS))
        if self.settled is not None:  # drawn only when configured: other runs keep their random stream
            settled = np.flatnonzero(self.rng.uniform(size=k) < init.settled_stand_fraction)
            qpos[np.ix_(settled, ix.joint_qpos)] = self.settled.joint_pos
            qpos[settled, ix.root_qpos + 2] = ground[settled] + self.settled.base_height_m
            qpos[settled, ix.root_qpos + 3:ix.root_qpos + 7] = rotations.quat_multiply(
                yaw_quat[settled], np.broadcast_to(self.settled.base_quat_wxyz, (settled.size, 4)))
        self.backend.set_state(ids, qpos)
        low, high = self.latency_range_substeps
        if high > 0:  # drawn only when configured: zero-latency runs keep their random stream
            self.latency_substeps[ids] = self.rng.integers(low, high + 1, size=k)
        self.episode_step[ids] = 0
        self.action[ids] = 0.0
        self.last_action[ids] = 0.0
        self.last_last_action[ids] = 0.0
        self.prev_joint_vel[ids] = 0.0
        self.goal_w[ids] = goal_xy
        self.goal_half[ids] = goal_half
        self.goal_start_dist[ids] = np.maximum(np.linalg.norm(goal_xy - xy, axis=1), 1e-6)
        self.goal_steps[ids] = 0
        self.command_heading[ids] = yaw
        self._resample_commands(ids)
        for v in self.episode_sums.values():
            v[ids] = 0.0
        for v in self.metric_sums.values():
            v[ids] = 0.0
        self.episode_return[ids] = 0.0
        self.initial_episode_step[ids] = 0
        if self.history is not None:
            self.history.reset(ids)

    def _tiles(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Playground (row, column) of each env's tile: row = level (2-D stones: gap level), column = kind (2-D
        stones: the column of the env's stone size level)."""
        if not self.cfg.terrain.stones_2d:
            return np.round(self.curriculum.level[ids]).astype(np.int64), self.kind_ids[ids]
        lv = self.curriculum.levels[ids]
        kinds = self.kind_ids[ids]
        col = np.where(kinds == self._stones_kind, self._first_stones_column + lv[:, 1], self._kind_column[kinds])
        return lv[:, 0].astype(np.int64), col.astype(np.int64)

    def _resample_commands(self, ids: np.ndarray) -> None:
        c = self.cfg.commands
        k = ids.size
        if c.type == "velocity":
            cmd = np.column_stack((self.rng.uniform(*c.lin_vel_x_mps, size=k), self.rng.uniform(*c.lin_vel_y_mps, size=k),
                                   self.rng.uniform(*c.ang_vel_z_radps, size=k)))
            standing = self.rng.random(k) < c.zero_fraction
            cmd[standing] = 0.0
            self.command[ids] = cmd
            self.command_standing[ids] = standing
            if c.heading_control:
                self.command_heading[ids] = self.rng.uniform(*c.heading_rad, size=k)
                self._heading_control(ids)
        self.command_timer[ids] = c.resample_s

    def _heading_control(self, ids: np.ndarray) -> None:
        """Heading control (IsaacLab's heading command): the yaw-rate command steers towards the commanded heading,
        wz = clip(stiffness * wrapped heading error, ang_vel_z range); standing envs keep a zero command."""
        # the law the contract carries to the controller (ControllerCore.policy_velocity_command)
        law = self.contract.heading_control
        wz = law.yaw_rate(self.command_heading[ids], heading_yaw(self.backend.base_quat_wxyz[ids]))
        self.command[ids, 2] = np.where(self.command_standing[ids], 0.0, wz)

    # ------------------------------------------------------------------------------------------------- step
    def heading(self) -> np.ndarray:
        return heading_yaw(self.backend.base_quat_wxyz)

    def _goal_b(self, yaw: np.ndarray) -> np.ndarray:
        d = self.goal_w - self.backend.base_pos_w[:, :2]
        c, s = np.cos(yaw), np.sin(yaw)
        return np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], np.linalg.norm(d, axis=1)))

    def _guide_velocity_command(self, goal_b: np.ndarray) -> np.ndarray:
        """Goal mode: the velocity command a velocity-tracking guide gets, towards the goal at goal_speed."""
        c = self.cfg.commands
        direction = goal_b[:, :2] / np.maximum(goal_b[:, 2:3], 1e-6)
        yaw_err = np.arctan2(goal_b[:, 1], goal_b[:, 0])
        wz = np.clip(c.heading_gain * yaw_err, *c.ang_vel_z_radps) if c.ang_vel_z_radps != (0.0, 0.0) else 0 * yaw_err
        return np.column_stack((c.goal_speed_mps * direction, wz))

    def heightmap(self, grid: GridSpec, anchor_xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """(N, P) terrain height minus base height around anchor_xy (jumper_sim.heightmap, what sim_node sends)."""
        base_z = self.backend.base_pos_w[:, 2]
        if self.height_field is None:
            return np.broadcast_to(-base_z[:, None], (self.n, grid.n_points)).astype(np.float32)
        return sample_grid_relative(self.height_field, anchor_xy, yaw, base_z, grid)

    def observation_inputs(self, grid_body: GridSpec | None = None, grid_foot: GridSpec | None = None
                           ) -> ObservationInputs:
        """Raw state for an observation builder; heightmaps sampled on the given grids (default: the learner's)."""
        b = self.backend
        yaw = self.heading()
        grid_body = grid_body or self.grid_body
        grid_foot = grid_foot or self.grid_foot
        goal_b = self._goal_b(yaw)
        command = self.command if self.cfg.commands.type == "velocity" else self._guide_velocity_command(goal_b)
        return ObservationInputs(
            base_ang_vel_b=b.base_ang_vel_b, base_quat_wxyz=b.base_quat_wxyz, base_lin_vel_b=b.base_lin_vel_b,
            joint_pos=b.joint_pos, joint_vel=b.joint_vel, last_action=self.action, velocity_command=command,
            goal_b=goal_b,
            height_body=None if grid_body is None else self.heightmap(grid_body, b.base_pos_w[:, :2], yaw),
            height_foot=None if grid_foot is None else self.heightmap(
                grid_foot, b.foot_pos_w[:, self.stance_foot, :2], yaw))

    def _privileged(self) -> np.ndarray:
        b = self.backend
        base_h = b.base_pos_w[:, 2] - self.terrain_height(b.base_pos_w[:, :2])
        foot_h = b.foot_pos_w[:, :, 2] - self.terrain_height(b.foot_pos_w[:, :, :2])
        return np.column_stack((b.base_lin_vel_b, base_h, b.foot_contact.astype(np.float64), foot_h))

    def _observe(self) -> tuple[np.ndarray, np.ndarray]:
        inputs = self.observation_inputs()
        self.last_obs = self.builder.build(inputs, self.history)
        self.last_critic_obs = self._critic_obs(inputs)
        return self.last_obs, self.last_critic_obs

    def _critic_obs(self, inputs: ObservationInputs) -> np.ndarray:
        critic = self.critic_builder.build(inputs)
        if self.cfg.privileged_critic:
            critic = np.concatenate((critic, self._privileged().astype(np.float32)), axis=1)
        return critic

    def _state(self) -> EnvState:
        b = self.backend
        quat = b.base_quat_wxyz
        yaw = heading_yaw(quat)
        c, s = np.cos(yaw), np.sin(yaw)
        v = b.base_lin_vel_w
        v_h = np.column_stack((c * v[:, 0] + s * v[:, 1], -s * v[:, 0] + c * v[:, 1], v[:, 2]))
        ones = np.ones(self.n)
        zeros = np.zeros(self.n)
        body_x = rotations.quat_rotate(quat, np.column_stack((ones, zeros, zeros)))
        body_z = rotations.quat_rotate(quat, np.column_stack((zeros, zeros, ones)))
        foot_h = b.foot_pos_w[:, :, 2] - self.terrain_height(b.foot_pos_w[:, :, :2])
        return EnvState(
            dt=self.dt, episode_step=self.episode_step, base_pos_w=b.base_pos_w, base_quat_wxyz=quat,
            base_lin_vel_w=v, base_ang_vel_w=rotations.quat_rotate(quat, b.base_ang_vel_b), base_lin_vel_h=v_h,
            heading_yaw=yaw, gravity_b=rotations.projected_gravity(quat), body_x_w=body_x, body_z_w=body_z,
            base_height_m=b.base_pos_w[:, 2] - self.terrain_height(b.base_pos_w[:, :2]),
            joint_pos=b.joint_pos, joint_vel=b.joint_vel, joint_acc=(b.joint_vel - self.prev_joint_vel) / self.dt,
            joint_torque=b.joint_torque, default_joint_pos=self.default_joint_pos,
            joint_lower=robot.JOINT_LOWER_RAD, joint_upper=robot.JOINT_UPPER_RAD, action=self.action,
            last_action=self.last_action, last_last_action=self.last_last_action, foot_pos_w=b.foot_pos_w,
            foot_height_m=foot_h, foot_contact=b.foot_contact, contact_groups=robot.CONTACT_GROUP_NAMES,
            forbidden_contact=b.forbidden_contact, foot_force_w=b.foot_force_w, stance_foot=self.stance_foot,
            command=self.command, command_heading=self.command_heading, goal_w=self.goal_w,
            goal_half_extents=self.goal_half,
            goal_speed=np.full(self.n, self.cfg.commands.goal_speed_mps), goal_steps=self.goal_steps,
            origin_w=self.origin_w,
            terminated=np.zeros(self.n, dtype=bool), succeeded=np.zeros(self.n, dtype=bool),
            edge_height_m=self._edge_heights(b.foot_pos_w), terrain_margin_m=self.terrain_margin(b.base_pos_w[:, :2]))

    def terrain_margin(self, xy: np.ndarray) -> np.ndarray:
        """(N,) distance from xy to the nearest edge of the height field (negative outside; inf on the plane)."""
        if self.height_field is None:
            return np.full(xy.shape[0], np.inf)
        return self.height_field.edge_distance(xy)

    def _edge_heights(self, foot_pos_w: np.ndarray) -> np.ndarray:
        """Largest |h(p + r e) - h(p)| over four probes at r = 5 cm around each foot: an edge under the foot."""
        if self.height_field is None:
            return np.zeros(foot_pos_w.shape[:2])
        xy = foot_pos_w[:, :, :2]
        centre = self.terrain_height(xy)
        probes = np.array([[0.05, 0.0], [-0.05, 0.0], [0.0, 0.05], [0.0, -0.05]])
        around = self.terrain_height(xy[:, :, None, :] + probes[None, None])
        return np.max(np.abs(around - centre[:, :, None]), axis=2)

    def step(self, actions: np.ndarray) -> StepResult:
        actions = np.asarray(actions, dtype=np.float64)
        self.last_last_action[:] = self.last_action
        self.last_action[:] = self.action
        self.action[:] = actions
        self.prev_joint_vel[:] = self.backend.joint_vel
        low, high = self.latency_range_substeps
        if self.cfg.action_latency_per_step and high > 0:
            self.latency_substeps[:] = self.rng.integers(low, high + 1, size=self.n)
        self.backend.step(action_to_joint_targets(self.contract, actions),
                          self.latency_substeps if self.latency_range_substeps[1] > 0 else None)
        self.episode_step += 1
        in_goal = (np.all(np.abs(self.backend.base_pos_w[:, :2] - self.goal_w) <= self.goal_half, axis=1)
                   & np.all(self.goal_half > 0.0, axis=1))  # flat stages have no goal (zero extents)
        self.goal_steps[:] = np.where(in_goal, self.goal_steps + 1, 0)

        state = self._state()
        failed, succeeded, cut, term_hits = self.terminations.compute(state)
        failed |= self.backend.unstable
        succeeded &= ~failed
        time_out = ((self.episode_step >= self.max_episode_steps) | cut) & ~failed & ~succeeded
        state.terminated, state.succeeded = failed, succeeded
        reward, parts = self.rewards.compute(state)
        unstable = self.backend.unstable
        if unstable.any():
            # a diverged simulation (NaN/Inf state, MuJoCo warning) says nothing about the policy: no reward, no
            # penalty, no NaN reaching the returns; the env is reset below like any ended episode
            reward = np.where(unstable, 0.0, reward)
            parts = {k: np.where(unstable, 0.0, v) for k, v in parts.items()}
        done = failed | succeeded | time_out

        self.episode_return += reward
        for name, v in parts.items():
            self.episode_sums[name] += v
        self._accumulate_metrics(state)
        if unstable.any():
            for v in self.metric_sums.values():
                np.nan_to_num(v, copy=False)

        # only time-outs bootstrap from the state they ended in; skip the extra observation build otherwise
        terminal_critic = (np.nan_to_num(self._critic_obs(self.observation_inputs())) if time_out.any()
                           else np.zeros((self.n, self.critic_obs_dim), dtype=np.float32))
        term_hits = dict(term_hits, unstable=self.backend.unstable.copy(), time_out=time_out)
        episodes = self._finish_episodes(np.flatnonzero(done), failed, succeeded, time_out, state, term_hits)

        self.command_timer -= self.dt
        due = np.flatnonzero(self.command_timer <= 0.0)
        self._resample_commands(due)
        if self.cfg.commands.type == "velocity":
            if self.cfg.commands.heading_control:
                self._heading_control(np.arange(self.n))
            else:
                self.command_heading += self.command[:, 2] * self.dt
        obs, critic_obs = self._observe()
        return StepResult(obs, critic_obs, reward, done, time_out, terminal_critic, parts, episodes)

    # ---------------------------------------------------------------------------------------------- metrics
    def _accumulate_metrics(self, s: EnvState) -> None:
        mc = self.cfg.metrics
        m = self.metric_sums
        air = ~s.foot_contact
        rear = air[:, REAR_FEET] * np.minimum(1.0, np.maximum(s.foot_height_m[:, REAR_FEET], 0.0)
                                              / mc.rear_target_height_m)
        m["rear_air"] += rear.mean(axis=1)
        other_front = LEGS.index("FR") if self.stance_foot == LEGS.index("FL") else LEGS.index("FL")
        m["front_air"] += air[:, other_front] * np.minimum(
            1.0, np.maximum(s.foot_height_m[:, other_front], 0.0) / mc.front_target_height_m)
        m["base_contact"] += np.any(s.forbidden_contact, axis=1)
        others = np.arange(4) != self.stance_foot
        after_grace = self.episode_step > mc_grace(self.cfg)
        m["mono_contact"] += after_grace & np.any(s.foot_contact[:, others], axis=1)
        m["mono_steps"] += after_grace
        m["track_vel"] += track_lin_vel_exp(s)
        in_window = self.episode_step > self.max_episode_steps - round(mc.hold_window_s / self.dt)
        pitched = s.body_x_w[:, 2] <= -np.sin(np.radians(mc.hold_min_pitch_deg))
        m["hold_steps"] += in_window
        m["hold_ok"] += in_window & pitched & np.all(air[:, REAR_FEET], axis=1)
        along, commanded = progress_along_command(s.base_lin_vel_w[:, :2], s.command[:, :2], self.command_heading,
                                                  self.dt)
        m["progress_m"] += along
        m["commanded_m"] += commanded
        # when the goal region was first entered: the steps before it (a late arrival times out during the hold)
        m["before_goal"] += m["in_goal_steps"] == 0
        m["in_goal_steps"] += s.goal_steps > 0

    def _finish_episodes(self, ids, failed, succeeded, time_out, s: EnvState,
                         term_hits: dict[str, np.ndarray]) -> list[dict[str, Any]]:
        if ids.size == 0:
            return []
        steps = np.maximum(self.episode_step[ids] - self.initial_episode_step[ids], 1)
        mc = self.cfg.metrics
        window = round(mc.hold_window_s / self.dt)
        held = (time_out[ids] & (self.metric_sums["hold_steps"][ids] >= window)
                & (self.metric_sums["hold_ok"][ids] >= self.metric_sums["hold_steps"][ids]))
        if self.stage == 0:
            success = held  # the handstand prior: reached and held over the last hold_window_s
        elif self.cfg.commands.type == "velocity":
            # (a checkpoint from before these sums resumes with them at 0: its running episodes count from then)
            progressed = self.metric_sums["progress_m"][ids] >= mc.min_progress_fraction * self.metric_sums[
                "commanded_m"][ids]
            success = time_out[ids] & progressed
        else:
            success = succeeded[ids]
        failure = failed[ids] | (time_out[ids] & ~success)
        final_dist = np.linalg.norm(self.goal_w[ids] - s.base_pos_w[ids, :2], axis=1)
        reach = np.clip(1.0 - final_dist / self.goal_start_dist[ids], 0.0, 1.0)
        level = self.curriculum.level[ids].copy()
        records = []
        m = self.metric_sums
        for k, i in enumerate(ids):
            records.append({
                "return": float(self.episode_return[i]), "length": int(steps[k]), "level": float(level[k]),
                "kind": (self.cfg.terrain.kinds[self.kind_ids[i]] if self.cfg.terrain.kinds else "flat"),
                "success": bool(success[k]), "failed": bool(failed[i]), "time_out": bool(time_out[i]),
                "reached": bool(succeeded[i]),
                "R_rear": float(m["rear_air"][i] / steps[k]), "R_front": float(m["front_air"][i] / steps[k]),
                "P_base": float(m["base_contact"][i] / steps[k]),
                "P_mono": float(m["mono_contact"][i] / max(m["mono_steps"][i], 1.0)),
                "T_vel": float(m["track_vel"][i] / steps[k]), "T_reach": float(reach[k]),
                "progress_m": float(m["progress_m"][i]), "commanded_m": float(m["commanded_m"][i]),
                "command": [float(v) for v in self.command[i]], "standing": bool(self.command_standing[i]),
                "H_hold": float(m["hold_ok"][i] / max(m["hold_steps"][i], 1.0)), "handstand_held": bool(held[k]),
                # seconds from the episode's start to its first step in the goal region (None: never entered)
                "goal_entry_s": float(m["before_goal"][i] * self.dt) if m["in_goal_steps"][i] > 0 else None,
                "terms": {name: float(v[i]) for name, v in self.episode_sums.items()},
                "ended_by": [name for name, hit in term_hits.items() if hit[i]],
                # which forbidden bodies touched on the last step (the illegal_contact ending's culprits)
                "forbidden_contacts": [g for g, hit in zip(s.contact_groups, s.forbidden_contact[i]) if hit],
            })
        self.curriculum.update(ids, success, failure)
        self._reset_envs(ids)
        return records

    # ------------------------------------------------------------------------------------------ checkpoints
    _BUFFERS = ("episode_step", "initial_episode_step", "action", "last_action", "last_last_action",
                "prev_joint_vel", "command", "command_timer", "origin_w", "goal_w", "goal_half", "goal_start_dist",
                "episode_return", "kind_ids", "latency_substeps", "command_heading", "command_standing",
                "goal_steps")

    def state_dict(self) -> dict[str, Any]:
        """Everything --resume needs to continue exactly: physics state, episode buffers, curriculum, RNG."""
        return {
            "qpos": self.backend.qpos, "qvel": self.backend.qvel,
            "buffers": {k: getattr(self, k).copy() for k in self._BUFFERS},
            "episode_sums": {k: v.copy() for k, v in self.episode_sums.items()},
            "metric_sums": {k: v.copy() for k, v in self.metric_sums.items()},
            "history": self.history, "curriculum": self.curriculum.state_dict(),
            "rng": self.rng.bit_generator.state, "terrain_kinds": list(self.cfg.terrain.kinds),
            "terrain_kind_weights": list(self.cfg.terrain.kind_weights),
            # the observation the runner holds: a restored run must act on exactly it (the history was pushed)
            "obs": self.last_obs.copy(), "critic_obs": self.last_critic_obs.copy(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        """Restore a state_dict; returns (obs, critic_obs) of the restored state.

        set_state clears MuJoCo's solver warm start, so the uninterrupted run restores its own snapshot right after
        writing a checkpoint as well (runner): a resumed run then repeats the original bit for bit.
        """
        if np.asarray(state["qpos"]).shape[0] != self.n:
            raise ValueError(f"checkpoint holds {np.asarray(state['qpos']).shape[0]} envs, this run has {self.n}")
        self.backend.set_state(np.arange(self.n), state["qpos"], state["qvel"])
        for k, v in state["buffers"].items():
            getattr(self, k)[...] = v
        old_kind_ids = self.kind_ids.copy()
        self.resume_note = self._reassign_kinds(state)
        for k, v in state["episode_sums"].items():
            if k in self.episode_sums:  # a reward term replaced on resume: running episodes sum the new one from 0
                self.episode_sums[k][...] = v
        for k, v in state["metric_sums"].items():
            if k in self.metric_sums:  # a checkpoint from before a metric was replaced (e.g. "distance") resumes
                self.metric_sums[k][...] = v
        self.history = copy.deepcopy(state["history"])
        self.curriculum.load_state_dict(state["curriculum"])
        self.rng.bit_generator.state = state["rng"]
        if self.resume_note is not None:
            if self.cfg.terrain.stones_2d:
                # the stone size axis is active on the T6 envs only (the saved mask is the old kinds')
                self.curriculum.active[:, 1] = self.kind_ids == self._stones_kind
            self._restart_levels_of_moved_envs(state.get("terrain_kinds"), old_kind_ids)
        return state["obs"].copy(), state["critic_obs"].copy()

    def _restart_levels_of_moved_envs(self, saved_kinds: list[str] | None, old_kind_ids: np.ndarray) -> None:
        """An env whose kind changed on resume starts its new kind's curriculum as a fresh env would (a level in
        [0, init_max_level], no streak): a slope level of 6 is no gap level of 6 (session 7: envs moved from slope
        level 6 to gap level 6 took ~1000 iterations to be demoted)."""
        kinds = list(self.cfg.terrain.kinds)
        if saved_kinds is None:  # a checkpoint without kind names: the old kinds are a prefix of the new ones
            saved_kinds = kinds
        old = np.array([saved_kinds[k] if k < len(saved_kinds) else "" for k in old_kind_ids])
        moved = np.flatnonzero(old != np.array(kinds)[self.kind_ids])
        self.curriculum.restart(moved)
        if moved.size:
            self.resume_note += (f"; {moved.size} envs on a new kind start its curriculum at levels "
                                 f"0-{self.curriculum.cfg.init_max_level}")

    def _reassign_kinds(self, state: dict[str, Any]) -> str | None:
        """A run resumed with other terrain kinds (a kind added to the config) or other kind weights: every env
        gets its kind anew (assign_kinds). Running episodes finish where they are, on their old tiles (new kinds go
        last, so the old tiles keep their places); an env on a new kind starts its curriculum there afresh
        (_restart_levels_of_moved_envs). None when kinds and weights are the checkpoint's."""
        kinds, weights = list(self.cfg.terrain.kinds), list(self.cfg.terrain.kind_weights)
        saved = state.get("terrain_kinds")
        saved_weights = state.get("terrain_kind_weights") or []
        if saved is None:  # checkpoints before "terrain_kinds": the kinds' count is all they tell
            n_saved = len(np.unique(state["buffers"]["kind_ids"]))
            if n_saved == max(len(kinds), 1) and not weights:
                return None
            saved, kinds_changed = f"{n_saved} kinds", True
        elif list(saved) == kinds and list(saved_weights) == weights:
            return None
        else:
            kinds_changed = list(saved) != kinds
        if self.cfg.terrain.stones_2d and kinds_changed:
            # the 2-D playground's columns follow the kinds; a new kind would move the stone columns
            raise ValueError(f"terrain kinds changed on resume ({saved} -> {kinds}): not supported with stones_2d "
                             "(kind_weights may change)")
        self.kind_ids[:] = assign_kinds(self.n, len(kinds), self.cfg.terrain.kind_weights)
        shares = ", ".join(f"{k} {np.mean(self.kind_ids == i):.0%}" for i, k in enumerate(kinds))
        changed = [f"{saved} -> {kinds}"] if kinds_changed else []
        if saved_weights != weights:
            changed.append(f"weights {saved_weights} -> {weights}")
        what = "kinds" if kinds_changed else "kind weights"
        return (f"terrain {what} changed on resume ({', '.join(changed)}): kinds reassigned ({shares}); running "
                f"episodes finish on their old tiles")


def mc_grace(cfg: EnvConfig) -> int:
    """Steps after reset excluded from P_mono: the grace of the non_stance_foot_contact termination, if any."""
    for t in cfg.terminations:
        if t.name == "non_stance_foot_contact":
            return int(t.params.get("grace_steps", 50))
    return 50  # the termination's own default
