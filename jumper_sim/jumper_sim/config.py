"""Frozen, typed configuration of the simulator, loaded from YAML (unknown keys are errors).

`from_mapping(cls, data)` builds any of these dataclasses from a nested dict: unknown keys raise ConfigError naming
the key and the allowed keys, wrong types name the expected type, and each class validates its values in
__post_init__. The same loader serves the trainer (plain YAML) and sim_node (ROS parameters, see node.py).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import types
import typing
from typing import Any, Mapping, TypeVar

import yaml

from jumper_sim import robot

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value or key is wrong; the message names the key and what is allowed."""


def _require(condition: bool, key: str, message: str) -> None:
    if not condition:
        raise ConfigError(f"{key}: {message}")


def _choice(value: str, key: str, allowed: tuple[str, ...]) -> None:
    _require(value in allowed, key, f"{value!r} is not allowed; allowed: {', '.join(allowed)}")


@dataclasses.dataclass(frozen=True)
class PhysicsConfig:
    """MuJoCo model options and the PD law. Defaults are the training defaults, chosen with bench/bench_sim.py:

    pyramidal cones, impratio 1, foot condim 3 were the fastest setting (about 2x Menagerie's elliptic / impratio
    100 / condim 6) and the only stable family at dt 4 ms under a violent leg-swing stress gait: Menagerie's setting
    launched robots to ~0.9 m and raised NaN accelerations there (it is fine at dt 2 ms). The price is softer
    friction: standing feet creep ~3.6 mm/s and the base sags to ~0.21 m instead of ~0.23 m at kp 35.
    implicitfast integrates the PD damping implicitly (stable for any kd at this dt).
    foot_solimp is Menagerie's soft foot (dmin 0.015 rising to 1 over 31 mm): standing feet sink ~16 mm into the
    ground; MuJoCo's default (0.9, 0.95, 0.001) sinks < 1 mm at the same speed and stability (bench notes).

    timestep_s * decimation is the control period (0.004 s * 5 = 50 Hz). kp/kd apply to every joint: the PD
    actuators are built with them; sim_node overrides them per JointCommand.
    """

    timestep_s: float = 0.004
    decimation: int = 5
    kp: float = 35.0
    kd: float = 0.5
    integrator: str = "implicitfast"
    cone: str = "pyramidal"
    solver: str = "Newton"
    iterations: int = 10
    ls_iterations: int = 6
    impratio: float = 1.0
    foot_condim: int = 3
    foot_friction: float = 0.8
    foot_solimp: tuple[float, float, float] = (0.015, 1.0, 0.031)
    floor_friction: float = 1.0

    def __post_init__(self) -> None:
        _require(0.0 < self.timestep_s <= 0.02, "timestep_s", f"{self.timestep_s} must be in (0, 0.02]")
        _require(self.decimation >= 1, "decimation", f"{self.decimation} must be >= 1")
        _require(self.kp >= 0.0 and math.isfinite(self.kp), "kp", f"{self.kp} must be finite and >= 0")
        _require(self.kd >= 0.0 and math.isfinite(self.kd), "kd", f"{self.kd} must be finite and >= 0")
        _choice(self.integrator, "integrator", ("Euler", "implicit", "implicitfast", "RK4"))
        _choice(self.cone, "cone", ("pyramidal", "elliptic"))
        _choice(self.solver, "solver", ("Newton", "CG", "PGS"))
        _require(self.iterations >= 1, "iterations", f"{self.iterations} must be >= 1")
        _require(self.ls_iterations >= 1, "ls_iterations", f"{self.ls_iterations} must be >= 1")
        _require(self.impratio >= 1.0, "impratio", f"{self.impratio} must be >= 1")
        _require(self.foot_condim in (1, 3, 4, 6), "foot_condim", f"{self.foot_condim} not in 1, 3, 4, 6")
        _require(self.foot_friction > 0.0, "foot_friction", f"{self.foot_friction} must be > 0")
        d0, d1, width = self.foot_solimp
        _require(0.0 < d0 <= d1 < 1.0 + 1e-12 and width > 0.0, "foot_solimp",
                 f"{list(self.foot_solimp)}: need 0 < dmin <= dmax <= 1 and width > 0")
        _require(self.floor_friction > 0.0, "floor_friction", f"{self.floor_friction} must be > 0")

    @property
    def control_period_s(self) -> float:
        return self.timestep_s * self.decimation


@dataclasses.dataclass(frozen=True)
class TerminationConfig:
    """Episode status rules shared by sim_node and anyone else using jumper_sim.physics.

    fall: base height above the terrain under it below min_base_height_m, or the body up-vector's world z below
    min_up_z (Playground handstand: -0.25 ends an episode; 0.0 = lying on its side), or the base more than
    max_drop_below_start_m below the start ground (a robot that lands on its feet in a T5/T6 pit; 0 disables).
    forbidden contact (if forbidden_contact): a group of robot.CONTACT_GROUP_NAMES touching the ground, or a foot
    not in allowed_feet once the episode is allowed_feet_grace_s old (the trainer's monopedal rule has a grace: the
    robot starts on four feet); with stance_leg_may_touch the stance leg's hip, thigh and calf are not forbidden (the
    paper's rule: any contact but the designated leg's ends the episode). out of bounds: the base leaves the terrain's
    height field, or |x| or |y| from the start pose exceeds bounds_m (0 disables). goal reached: the base inside
    the terrain's goal region, and for goal_hold_s without leaving it (0: on entering, the paper's rule; the stage-3
    trainer asks for a stop at the goal, its config says how long). time out: episode time >= time_out_s (0
    disables). stance_leg: the designated stance foot (the foot heightmap is centred on it).
    """

    stance_leg: str = "FL"
    allowed_feet: tuple[str, ...] = ("FR", "FL", "RR", "RL")
    allowed_feet_grace_s: float = 0.0
    min_base_height_m: float = 0.08
    min_up_z: float = -0.25  # the trainer's rule in every stage: a handstand has the up axis horizontal (z ~ 0)
    forbidden_contact: bool = True
    stance_leg_may_touch: bool = False
    bounds_m: float = 0.0
    time_out_s: float = 0.0
    max_drop_below_start_m: float = 0.3
    goal_hold_s: float = 0.0

    def __post_init__(self) -> None:
        _require(self.max_drop_below_start_m >= 0.0, "max_drop_below_start_m",
                 f"{self.max_drop_below_start_m} must be >= 0 (0 disables)")
        _require(self.time_out_s >= 0.0, "time_out_s", f"{self.time_out_s} must be >= 0 (0 disables)")
        _require(self.goal_hold_s >= 0.0, "goal_hold_s", f"{self.goal_hold_s} must be >= 0 (0: on entering)")
        _require(self.allowed_feet_grace_s >= 0.0, "allowed_feet_grace_s", f"{self.allowed_feet_grace_s} must be >= 0")
        _choice(self.stance_leg, "stance_leg", robot.LEG_NAMES)
        for leg in self.allowed_feet:
            _choice(leg, "allowed_feet", robot.LEG_NAMES)
        _require(-1.0 <= self.min_up_z <= 1.0, "min_up_z", f"{self.min_up_z} must be in [-1, 1]")
        _require(self.bounds_m >= 0.0, "bounds_m", f"{self.bounds_m} must be >= 0")


def _range(value: tuple[float, float], key: str, low: float = -math.inf) -> None:
    _require(value[0] <= value[1], key, f"{list(value)}: low must be <= high")
    _require(value[0] >= low, key, f"{list(value)}: values must be >= {low}")


@dataclasses.dataclass(frozen=True)
class DomainRandomizationConfig:
    """Per-reset randomisation (MuJoCo Playground Go1 ranges, notes/method.md), drawn per env.

    friction: foot and terrain sliding friction ~ U(range) (the feet have geom priority, so theirs is used);
    joint frictionloss and armature scaled by U(range); base centre of mass shifted by U(+-offset) per axis; link
    masses scaled by U(range); base mass + U(+-offset) kg; initial joint angles + U(+-noise) rad.
    """

    friction: tuple[float, float] = (0.4, 1.0)
    frictionloss_scale: tuple[float, float] = (0.9, 1.1)
    armature_scale: tuple[float, float] = (1.0, 1.05)
    base_com_offset_m: float = 0.05
    link_mass_scale: tuple[float, float] = (0.9, 1.1)
    base_mass_offset_kg: float = 1.0
    init_joint_noise_rad: float = 0.05

    def __post_init__(self) -> None:
        _range(self.friction, "friction", 0.0)
        _range(self.frictionloss_scale, "frictionloss_scale", 0.0)
        _range(self.armature_scale, "armature_scale", 0.0)
        _range(self.link_mass_scale, "link_mass_scale", 0.0)
        for key in ("base_com_offset_m", "base_mass_offset_kg", "init_joint_noise_rad"):
            _require(getattr(self, key) >= 0.0, key, f"{getattr(self, key)} must be >= 0")

    def ranges(self) -> Any:
        """These ranges as jumper_sim.randomize.RandomizationRanges (the base mass offset is symmetric here)."""
        from jumper_sim.randomize import RandomizationRanges

        return RandomizationRanges(friction=self.friction, link_mass_scale=self.link_mass_scale,
                                   base_mass_add_kg=(-self.base_mass_offset_kg, self.base_mass_offset_kg),
                                   armature_scale=self.armature_scale, frictionloss_scale=self.frictionloss_scale,
                                   base_com_offset_m=self.base_com_offset_m)


@dataclasses.dataclass(frozen=True)
class Sim2RealConfig:
    """Optional sim-to-real emulation for sim_node, all off unless `enabled`.

    Gaussian noise (standard deviations) on the published sensors, a fixed action latency (a JointCommand takes
    effect latency_s of sim time after it arrives), and domain randomisation at every reset.
    """

    enabled: bool = False
    joint_pos_noise_rad: float = 0.01
    joint_vel_noise_rad_s: float = 0.2
    gyro_noise_rad_s: float = 0.02
    accel_noise_m_s2: float = 0.1
    quat_noise_rad: float = 0.01
    action_latency_s: float = 0.01
    domain_randomization: bool = True
    randomization: DomainRandomizationConfig = DomainRandomizationConfig()

    def __post_init__(self) -> None:
        for key in ("joint_pos_noise_rad", "joint_vel_noise_rad_s", "gyro_noise_rad_s", "accel_noise_m_s2",
                    "quat_noise_rad", "action_latency_s"):
            value = getattr(self, key)
            _require(value >= 0.0 and math.isfinite(value), key, f"{value} must be finite and >= 0")


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Everything jumper_sim.physics.RobotSim needs (sim_node reads it from config/sim.yaml)."""

    physics: PhysicsConfig = PhysicsConfig(timestep_s=0.002, decimation=1)
    termination: TerminationConfig = TerminationConfig()
    sim2real: Sim2RealConfig = Sim2RealConfig()
    damping_kd: float = 1.0
    hold_start_pose: bool = True

    def __post_init__(self) -> None:
        _require(self.damping_kd >= 0.0, "damping_kd", f"{self.damping_kd} must be >= 0")


def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _convert(value: Any, tp: Any, key: str) -> Any:
    origin = typing.get_origin(tp)
    if _is_dataclass_type(tp):
        if not isinstance(value, Mapping):
            raise ConfigError(f"{key}: expected a mapping for {tp.__name__}, got {type(value).__name__}")
        return from_mapping(tp, value, prefix=f"{key}.")
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(item, args[0], f"{key}[{i}]") for i, item in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{key}: expected {len(args)} items, got {len(value)}")
        return tuple(_convert(item, arg, f"{key}[{i}]") for i, (item, arg) in enumerate(zip(value, args)))
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(value, args[0], key)
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true/false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    raise ConfigError(f"{key}: unsupported field type {tp!r}")


def from_mapping(cls: type[T], data: Mapping[str, Any] | None, prefix: str = "") -> T:
    """Build dataclass `cls` from a mapping; missing keys take the defaults, unknown keys are errors."""
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ConfigError(f"{prefix or cls.__name__}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    allowed = [f.name for f in dataclasses.fields(cls)]
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{prefix}{key}: unknown key for {cls.__name__}; allowed: {', '.join(allowed)}")
    kwargs = {name: _convert(data[name], hints[name], f"{prefix}{name}") for name in allowed if name in data}
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        raise ConfigError(f"{prefix}{exc}") from None


def to_mapping(config: Any) -> dict[str, Any]:
    """Plain nested dict of a config dataclass (tuples become lists), for YAML/ROS parameters and logs."""
    out: dict[str, Any] = {}
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        if dataclasses.is_dataclass(value):
            value = to_mapping(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[field.name] = value
    return out


def load_yaml(path: str | pathlib.Path, cls: type[T], section: str | None = None) -> T:
    """Load `cls` from a YAML file, optionally from one top-level section of it."""
    path = pathlib.Path(path)
    with path.open() as stream:
        data = yaml.safe_load(stream) or {}
    if section is not None:
        if section not in data:
            raise ConfigError(f"{path}: no section {section!r}; sections: {', '.join(map(str, data))}")
        data = data[section]
    try:
        return from_mapping(cls, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


@dataclasses.dataclass(frozen=True)
class SimTopics:
    joint_states: str = "/joint_states"
    imu: str = "/imu"
    height_body: str = "/heightmap/body"
    height_foot: str = "/heightmap/foot"
    odom: str = "/odom"
    episode_status: str = "/episode_status"
    goal_pose: str = "/goal_pose"
    joint_command: str = "/joint_command"
    real_time_factor: str = "/sim/real_time_factor"
    reset_service: str = "/sim/reset"
    pause_service: str = "/sim/pause"
    step_service: str = "/sim/step"


@dataclasses.dataclass(frozen=True)
class SimNodeConfig:
    """sim_node parameters (config/sim.yaml, `sim_node: ros__parameters:`; nested keys are dotted ROS names).

    clock_mode: "realtime" paces sim time to the wall clock (times real_time_factor; after a stall it goes on at that
    pace instead of catching up, so a slow machine shows a real-time factor below 1); "lockstep" runs as fast as
    it can and publishes /clock. With lockstep_period_s > 0 (the controller's period) it stops when the clock
    reaches the controller's next tick (last JointCommand stamp + period; unstamped: its arrival time) and waits
    for the command computed there (at most lockstep_timeout_s of wall time): a closed loop on use_sim_time then
    runs faster than real time and never lets the controller fall behind, whatever its phase. Before the first
    command it stops at each period boundary too, so a sim without a controller runs one period per
    lockstep_timeout_s. While it waits for an episode's first command, /clock goes out again every 0.1 s (a
    controller starting then learns the time). Rates are in sim time and rounded to whole physics steps.
    command_timeout_s: a JointCommand older than this (sim time) switches to damping (kp 0, sim.damping_kd); before
    the first command of an episode the start pose is held (sim.hold_start_pose).
    terrain: a jumper_sim.terrain kind (T1_balancing ... T6_stones) or "plane" (an infinite flat plane).
    terrain_config_path / heightmap_config_path: "" = config/terrain.yaml (installed copy when installed).
    video_path: "" = no video; *.gif or *.webp records offscreen at video_fps of sim time, written at shutdown.
    publish_course_goal: true publishes the course's goal (the centre of the terrain's goal strip, world_frame) on
    topics.goal_pose with each episode status, as an operator would send it to a goal-reaching controller; terrains
    without a goal (the plane) publish nothing. Off by default: on a real robot the goal comes from the operator.
    """

    sim: SimConfig = SimConfig()
    terrain: str = "plane"
    level: int = 0
    seed: int = 0
    terrain_config_path: str = ""
    heightmap_config_path: str = ""
    clock_mode: str = "realtime"
    real_time_factor: float = 1.0
    lockstep_period_s: float = 0.0
    lockstep_timeout_s: float = 1.0
    start_paused: bool = False
    step_count: int = 10
    command_timeout_s: float = 0.1
    joint_state_rate_hz: float = 500.0
    imu_rate_hz: float = 500.0
    heightmap_rate_hz: float = 50.0
    odom_rate_hz: float = 50.0
    clock_rate_hz: float = 500.0
    episode_status_rate_hz: float = 10.0
    world_frame: str = "odom"
    base_frame: str = "base"
    imu_frame: str = "imu"
    heightmap_frame: str = "base_yaw"
    topics: SimTopics = SimTopics()
    viewer: bool = False
    video_path: str = ""
    video_fps: float = 25.0
    publish_course_goal: bool = False

    def __post_init__(self) -> None:
        _choice(self.clock_mode, "clock_mode", ("realtime", "lockstep"))
        _require(self.real_time_factor > 0.0, "real_time_factor", f"{self.real_time_factor} must be > 0")
        _require(self.lockstep_period_s >= 0.0, "lockstep_period_s", f"{self.lockstep_period_s} must be >= 0")
        _require(self.lockstep_timeout_s > 0.0, "lockstep_timeout_s", f"{self.lockstep_timeout_s} must be > 0")
        _require(self.step_count >= 1, "step_count", f"{self.step_count} must be >= 1")
        _require(self.command_timeout_s > 0.0, "command_timeout_s", f"{self.command_timeout_s} must be > 0")
        _require(self.level >= 0, "level", f"{self.level} must be >= 0")
        _require(self.seed >= 0, "seed", f"{self.seed} must be >= 0")
        physics_rate = 1.0 / self.sim.physics.timestep_s
        for key in ("joint_state_rate_hz", "imu_rate_hz", "heightmap_rate_hz", "odom_rate_hz", "clock_rate_hz",
                    "episode_status_rate_hz"):
            rate = getattr(self, key)
            _require(0.0 < rate <= physics_rate * (1 + 1e-9), key,
                     f"{rate} must be in (0, {physics_rate:g}] (the physics rate 1 / sim.physics.timestep_s)")
        _require(self.video_fps > 0.0, "video_fps", f"{self.video_fps} must be > 0")

    def every_n_steps(self, rate_hz: float) -> int:
        """Physics steps between two publications at rate_hz."""
        return max(1, int(round(1.0 / (rate_hz * self.sim.physics.timestep_s))))


def flatten(config: Any, prefix: str = "") -> dict[str, Any]:
    """Dotted-name view of a config dataclass (ROS parameter names): {'sim.physics.timestep_s': 0.002, ...}."""
    out: dict[str, Any] = {}
    for key, value in to_mapping(config).items():
        if isinstance(value, dict):
            out.update(flatten(getattr(config, key), f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def unflatten(values: Mapping[str, Any]) -> dict[str, Any]:
    """Inverse of flatten: {'a.b': 1} -> {'a': {'b': 1}}."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        parts = name.split(".")
        node = out
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ConfigError(f"{name}: {'.'.join(parts[:-1])} is a value, not a group")
            node = child
        node[parts[-1]] = value
    return out
