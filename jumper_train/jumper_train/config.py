"""The trainer's typed, frozen configuration (config/train/stage{0,1,2,3}.yaml); unknown keys fail at start-up."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import pathlib
from typing import Any

from .configio import ConfigError, from_dict, load_yaml, to_dict
from .curriculum import CurriculumConfig
from .jumpstart import JumpStartConfig
from .networks import NetworkConfig
from .ppo import PPOConfig
from .terms import TermConfig, TerminationConfig, validate_terms


@dataclasses.dataclass(frozen=True)
class ObsTermConfig:
    """One observation term of the contract; its size follows from the registry (joints, grids)."""

    name: str
    scale: float = 1.0
    clip: float | None = None
    history: int = 1
    params: dict[str, float] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class GridConfig:
    rows: int
    cols: int
    resolution_m: float
    offset_x_m: float = 0.0
    offset_y_m: float = 0.0


@dataclasses.dataclass(frozen=True)
class EnvelopeConfig:
    """Written into the contract for the controller's supervisor (see jumper_policy.contract.SafetyEnvelope)."""

    max_roll_rad: float = 1.0
    min_pitch_rad: float = -0.5
    max_pitch_rad: float = 2.2
    min_base_height_m: float = 0.08
    max_base_height_m: float = 1.0


@dataclasses.dataclass(frozen=True)
class CommandConfig:
    """Velocity commands (heading frame) or goals. zero_fraction of the envs get a zero command (T1 balancing)."""

    type: str = "velocity"
    zero_fraction: float = 1.0
    lin_vel_x_mps: tuple[float, float] = (0.0, 0.0)
    lin_vel_y_mps: tuple[float, float] = (0.0, 0.0)
    ang_vel_z_radps: tuple[float, float] = (0.0, 0.0)
    resample_s: float = 10.0
    goal_speed_mps: float = 0.5          # v_cmd of the goal reward; also the speed of the guide's velocity command
    heading_gain: float = 1.0            # guide's yaw-rate command = gain * yaw error to the goal (goal mode)
    # goal mode: per episode the goal region moves U(lo, hi) m along +x from the course's goal strip (kept on the
    # playground), so that the goal's distance no longer tells where the gaps are; (0, 0): the strip itself
    goal_offset_x_m: tuple[float, float] = (0.0, 0.0)
    # heading control (velocity mode, IsaacLab's heading command): each resample draws a world heading from
    # heading_rad, and every step the yaw-rate command is clip(heading_stiffness * heading error, ang_vel_z_radps)
    heading_control: bool = False
    heading_rad: tuple[float, float] = (0.0, 0.0)
    heading_stiffness: float = 0.5

    def __post_init__(self):
        if self.type not in ("velocity", "goal"):
            raise ConfigError(f"commands.type {self.type!r} must be 'velocity' or 'goal'")
        if not 0.0 <= self.zero_fraction <= 1.0:
            raise ConfigError("commands.zero_fraction must be in [0, 1]")
        if self.heading_stiffness <= 0:
            raise ConfigError(f"commands.heading_stiffness must be > 0, got {self.heading_stiffness}")
        for name in ("lin_vel_x_mps", "lin_vel_y_mps", "ang_vel_z_radps", "heading_rad", "goal_offset_x_m"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ConfigError(f"commands.{name}: low {lo} > high {hi}")
        if self.resample_s <= 0 or self.goal_speed_mps <= 0:
            raise ConfigError("commands.resample_s and goal_speed_mps must be > 0")


@dataclasses.dataclass(frozen=True)
class TerrainConfig:
    """kinds empty: flat plane (stages 0, 1). Else a playground of tiles: rows = levels, columns = kinds."""

    kinds: tuple[str, ...] = ()
    seed: int = 0
    # paper Table IV's 2-D curriculum for T6_stones: stone size and gap spacing as separate axes (needs
    # curriculum.axes 2; jumper_train/stones2d.py)
    stones_2d: bool = False
    params: dict[str, Any] = dataclasses.field(default_factory=dict)  # passed to jumper_sim.terrain's config
    # share of the envs on each kind, in the order of kinds (e.g. [1, 1, 1, 2]: 40 % on the last); empty: equal
    kind_weights: tuple[float, ...] = ()

    def __post_init__(self):
        w = self.kind_weights
        if w and (len(w) != len(self.kinds) or not all(isinstance(v, (int, float)) and 0 < v < math.inf for v in w)):
            raise ConfigError(f"env.terrain.kind_weights {list(w)}: one weight > 0 per kind of {list(self.kinds)}")


@dataclasses.dataclass(frozen=True)
class InitConfig:
    joint_noise_rad: float = 0.05     # Playground: initial joints +- 0.05
    yaw_range_rad: float = math.pi    # heading drawn from U(-r, r)
    xy_noise_m: float = 0.0
    # Spread the first episodes over the episode length so that time-outs do not arrive in lock-step (rsl_rl).
    # Guided stages keep it off: the guide's patches count from a real reset (the stand-up).
    random_initial_episode_step: bool = True
    # Share of episodes that start as the controller hands the robot over: standing settled after its STAND phase
    # (settle_s of PD at the default pose with the STAND gains, config/controller.yaml), instead of the default pose
    # dropped at standing height. The stage-1 policy trained on dropped starts only brushed a rear calf in its
    # kick-up from the settled hand-over at zero command delay (models/policies/stage1/card.md).
    settled_stand_fraction: float = 0.0
    settle_s: float = 2.0
    settle_kp: float = 40.0
    settle_kd: float = 1.0

    def __post_init__(self):
        if not 0.0 <= self.settled_stand_fraction <= 1.0:
            raise ConfigError(f"init.settled_stand_fraction must be in [0, 1], got {self.settled_stand_fraction}")
        if self.settle_s <= 0.0 or self.settle_kp < 0.0 or self.settle_kd < 0.0:
            raise ConfigError("init.settle_s must be > 0 and init.settle_kp/settle_kd >= 0")


@dataclasses.dataclass(frozen=True)
class RandomizationConfig:
    """Playground Go1 Handstand's domain randomisation, per env through BatchedSim's per-env model fields."""

    enabled: bool = True
    floor_friction: tuple[float, float] = (0.4, 1.0)
    link_mass_scale: tuple[float, float] = (0.9, 1.1)
    torso_mass_add_kg: tuple[float, float] = (-1.0, 1.0)
    armature_scale: tuple[float, float] = (1.0, 1.05)
    frictionloss_scale: tuple[float, float] = (0.9, 1.1)
    # base CoM moved by U(+-r) per axis (sim_node's sim2real draws +-5 cm). 0 in the shipped runs: the stage-1
    # policy held 30 of 30 sim2sim starts with sim2real's noise alone, its +10 ms alone, or its randomisation
    # without the CoM draw; 10 of 30 with that randomisation at +-5 cm, 23 of 30 at +-2 cm
    base_com_offset_m: float = 0.0

    def __post_init__(self):
        if not 0.0 <= self.base_com_offset_m < 0.2:
            raise ConfigError(f"randomization.base_com_offset_m must be in [0, 0.2) m, got {self.base_com_offset_m}")

    def ranges(self) -> Any:
        """These ranges as jumper_sim.randomize.RandomizationRanges, as sim_node's DomainRandomizationConfig."""
        from jumper_sim.randomize import RandomizationRanges

        return RandomizationRanges(friction=self.floor_friction, link_mass_scale=self.link_mass_scale,
                                   base_mass_add_kg=self.torso_mass_add_kg, armature_scale=self.armature_scale,
                                   frictionloss_scale=self.frictionloss_scale, base_com_offset_m=self.base_com_offset_m)


@dataclasses.dataclass(frozen=True)
class MetricsConfig:
    """Parameters of the paper Table II metrics (see eval.py for the definitions)."""

    rear_target_height_m: float = 0.5
    front_target_height_m: float = 0.15
    min_progress_fraction: float = 0.5   # velocity stages: success needs this share of the commanded distance
    # stage 0 (handstand prior) success, issue 6's bar: the handstand is held over the episode's last hold_window_s:
    # both rear feet off the ground and the body "up" (its long axis closer to vertical than to horizontal: the body
    # x axis at least hold_min_pitch_deg below the horizon), every step
    hold_window_s: float = 5.0
    hold_min_pitch_deg: float = 45.0


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    n_envs: int = 512
    n_threads: int = 2
    backend: str = "mujoco"
    episode_length_s: float = 10.0
    physics: dict[str, Any] = dataclasses.field(default_factory=dict)  # jumper_sim.config.PhysicsConfig keys
    stance_leg: str = "FL"
    action_scale: float = 0.3
    action_clip: float = 10.0
    observation: tuple[ObsTermConfig, ...] = ()
    privileged_critic: bool = True
    height_grid_body: GridConfig | None = None
    height_grid_foot: GridConfig | None = None
    rewards: tuple[TermConfig, ...] = ()
    terminations: tuple[TerminationConfig, ...] = ()
    commands: CommandConfig = CommandConfig()
    terrain: TerrainConfig = TerrainConfig()
    curriculum: CurriculumConfig = CurriculumConfig()
    init: InitConfig = InitConfig()
    randomization: RandomizationConfig = RandomizationConfig()
    envelope: EnvelopeConfig = EnvelopeConfig()
    metrics: MetricsConfig = MetricsConfig()
    # Action latency (s), drawn per env and episode, uniform over the whole physics substeps in [low, high]: the
    # first k substeps of every control step still run the previous targets. A ROS loop or a robot delivers the
    # command a few ms after the sensors it came from; a policy trained at zero latency may never have seen that.
    action_latency_s: tuple[float, float] = (0.0, 0.0)
    # True: the latency is drawn afresh at every control step instead, so that each action holds for a period +-
    # the change of latency: the ROS loop's controller ticks late by 0-8 ms on a busy machine (`make demo`: periods
    # 12-28 ms at p1-p99), which a per-episode latency never shows (`jumper-train sim2sim --tick-delay-ms`)
    action_latency_per_step: bool = False

    def __post_init__(self):
        low, high = self.action_latency_s
        if not (math.isfinite(high) and 0.0 <= low <= high):
            raise ConfigError(f"env.action_latency_s {list(self.action_latency_s)}: need finite 0 <= low <= high")
        if self.n_envs < 1 or self.n_threads < 1:
            raise ConfigError("env.n_envs and env.n_threads must be >= 1")
        if self.stance_leg not in ("FR", "FL", "RR", "RL"):
            raise ConfigError(f"env.stance_leg {self.stance_leg!r} must be one of FR, FL, RR, RL")
        if not self.observation:
            raise ConfigError("env.observation: at least one observation term is required")
        validate_terms(self.rewards, self.terminations)
        if self.terrain.stones_2d and (self.curriculum.axes != 2 or "T6_stones" not in self.terrain.kinds):
            raise ConfigError("env.terrain.stones_2d needs curriculum.axes: 2 and T6_stones among terrain.kinds")


@dataclasses.dataclass(frozen=True)
class TrainConfig:
    stage: int
    iterations: int = 1000
    seed: int = 1
    env: EnvConfig = EnvConfig(observation=(ObsTermConfig("projected_gravity"),))
    ppo: PPOConfig = PPOConfig()
    network: NetworkConfig = NetworkConfig()
    jumpstart: JumpStartConfig = JumpStartConfig()
    checkpoint_every_s: float = 300.0
    # every K iterations the learner's deterministic policy is also exported to <out>/snapshots/policy_itNNNNN.onnx
    # (contract inside, ~0.2 MB) beside a resumable checkpoint_itNNNNN.pt (12-42 MB); 0 = off. Checkpoints that
    # train equally well can differ in sim2sim (stage 1: 5022 passed, 5221 and 5821 failed at 3.5-5 ms latency), so
    # the pick needs more than the last checkpoint.
    snapshot_every_iterations: int = 0
    # > 0: the trainer also keeps an exponential moving average of the actor's weights, updated once per iteration
    # with this decay (0.99: a ~100-iteration window), saved in every checkpoint and exported beside each snapshot
    # as policy_itNNNNN_ema.onnx (`export --ema`, `card --ema` ship it). It never acts in training. 0 = off.
    actor_ema_decay: float = 0.0
    # torch intra-op threads for inference and the PPO update. 1 by default: on 2 shared cores OpenMP threads that
    # spin between ops fight MuJoCo's worker threads and other processes; measured 2.6 s per stage-0 update with
    # 1 thread vs 10.6 s with 2 while a second process was running (bench/RESULTS.md).
    torch_threads: int = 1
    baseline: str = "jumper"  # jumper | scratch | pretrained | dense | dense-pretrained (see cli --help)
    dense_rewards: tuple[TermConfig, ...] = ()  # added to env.rewards by the dense baselines

    def __post_init__(self):
        if self.stage not in (0, 1, 2, 3):
            raise ConfigError(f"stage must be 0..3, got {self.stage}")
        if self.baseline not in BASELINES:
            raise ConfigError(f"baseline {self.baseline!r} not in {BASELINES}")
        validate_terms(self.dense_rewards, ())
        if not 0.0 <= self.actor_ema_decay < 1.0:
            raise ConfigError(f"actor_ema_decay {self.actor_ema_decay}: need 0 <= decay < 1 (0 = off)")

    def hash(self) -> str:
        return hashlib.sha256(json.dumps(to_dict(self), sort_keys=True).encode()).hexdigest()[:16]


BASELINES = ("jumper", "scratch", "pretrained", "dense", "dense-pretrained")


def load_train_config(path: str | pathlib.Path) -> TrainConfig:
    return load_yaml(TrainConfig, path)


def train_config_from_dict(data: dict) -> TrainConfig:
    return from_dict(TrainConfig, data)


def with_overrides(cfg: TrainConfig, *, n_envs: int | None = None, iterations: int | None = None,
                   seed: int | None = None, baseline: str | None = None,
                   jump_interval: int | None = None, final_patch_decay: int | None = None) -> TrainConfig:
    env = cfg.env if n_envs is None else dataclasses.replace(cfg.env, n_envs=n_envs)
    js = cfg.jumpstart if jump_interval is None else dataclasses.replace(cfg.jumpstart,
                                                                         interval_iterations=jump_interval)
    if final_patch_decay is not None:
        js = dataclasses.replace(js, final_patch_decay_iterations=final_patch_decay)
    return dataclasses.replace(cfg, env=env, iterations=cfg.iterations if iterations is None else iterations,
                               seed=cfg.seed if seed is None else seed, jumpstart=js,
                               baseline=cfg.baseline if baseline is None else baseline)
