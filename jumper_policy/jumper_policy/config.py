"""The controller's configuration: frozen dataclasses read from config/controller.yaml, unknown keys rejected.

The YAML is a ROS 2 parameter file (`controller: ros__parameters: ...`, nested keys become dotted parameter names),
so the same file configures the node through --params-file and the pure core in tests and benchmarks.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from dataclasses import dataclass, field
from typing import Any, Mapping

import yaml

from jumper_policy.supervisor import SupervisorConfig

NODE_NAME = "controller"
ROS_PARAMETERS = frozenset({"use_sim_time"})  # rclpy's own parameters, allowed in the file and not ours to check


@dataclass(frozen=True)
class RobotConfig:
    """What the controller knows about the robot itself (Go2 here; jumper_sim/robot.py holds the same numbers)."""

    joint_names: tuple[str, ...] = tuple(
        f"{leg}_{part}_joint" for leg in ("FR", "FL", "RR", "RL") for part in ("hip", "thigh", "calf")
    )
    joint_lower_rad: tuple[float, ...] = (-1.0472, -1.5708, -2.7227) * 2 + (-1.0472, -0.5236, -2.7227) * 2
    joint_upper_rad: tuple[float, ...] = (1.0472, 3.4907, -0.83776) * 2 + (1.0472, 4.5379, -0.83776) * 2
    torque_limits_nm: tuple[float, ...] = (23.7, 23.7, 45.43) * 4
    default_joint_pos: tuple[float, ...] = (0.0, 0.9, -1.8) * 4  # the STAND target (Menagerie home keyframe)


@dataclass(frozen=True)
class TopicConfig:
    joint_states: str = "/joint_states"
    imu: str = "/imu"
    height_body: str = "/heightmap/body"
    height_foot: str = "/heightmap/foot"
    odom: str = "/odom"
    cmd_vel: str = "/cmd_vel"
    goal_pose: str = "/goal_pose"
    estop: str = "/estop"
    episode_status: str = "/episode_status"
    joint_command: str = "/joint_command"
    controller_status: str = "/controller_status"
    diagnostics: str = "/diagnostics"
    set_mode: str = "/controller/set_mode"


@dataclass(frozen=True)
class ControllerConfig:
    policy_path: str = ""  # empty: the shipped stage-3 policy, else the highest stage under models/policies/
    control_period_s: float = 0.0  # 0: run at the policy's period; otherwise it must agree with the policy's
    autostart: bool = False  # PASSIVE -> STAND -> POLICY by itself once sensors are fresh (demo, tests)
    stand_duration_s: float = 2.0
    stand_kp: float = 40.0
    stand_kd: float = 1.0
    damping_kd: float = 1.0  # PASSIVE and DAMPING: kp = 0, this kd, zero torque feed-forward
    status_period_s: float = 0.1
    sim_clock_timeout_s: float = 3.0  # use_sim_time: wall s without /clock moving -> DAMPING (0: never)
    expected_stage: int = -1  # -1: any stage
    expected_command_type: str = ""  # "": either
    stance_leg: str = "FL"
    rearm_on_new_episode: bool = False  # simulation only: a new sim episode counts as the reset out of DAMPING
    cmd_vel_limits: tuple[float, float, float] = (1.0, 0.5, 1.0)  # |vx| m/s, |vy| m/s, |wz| rad/s
    # |component| below its deadband reads as 0 (a joystick's rest noise): a wz of 0.01 rad/s would otherwise turn
    # the heading hold off and the heading drift
    cmd_vel_deadband: tuple[float, float, float] = (0.0, 0.0, 0.05)
    realtime_priority: int = 0  # 1..99: SCHED_FIFO for the control thread (needs CAP_SYS_NICE); 0: normal
    robot: RobotConfig = field(default_factory=RobotConfig)
    supervisor: SupervisorConfig = field(default_factory=SupervisorConfig)
    topics: TopicConfig = field(default_factory=TopicConfig)

    def __post_init__(self) -> None:
        n = len(self.robot.joint_names)
        for name in ("joint_lower_rad", "joint_upper_rad", "torque_limits_nm", "default_joint_pos"):
            if len(getattr(self.robot, name)) != n:
                raise ValueError(f"robot.{name} has {len(getattr(self.robot, name))} entries, robot has {n} joints")
        if self.control_period_s < 0.0:
            raise ValueError("control_period_s must be >= 0")
        if self.sim_clock_timeout_s < 0.0:
            raise ValueError(f"sim_clock_timeout_s must be >= 0, got {self.sim_clock_timeout_s}")
        if self.stand_duration_s <= 0.0 or self.status_period_s <= 0.0:
            raise ValueError("stand_duration_s and status_period_s must be > 0")
        if not 0 <= self.realtime_priority <= 99:
            raise ValueError(f"realtime_priority must be 0..99, got {self.realtime_priority}")
        if len(self.cmd_vel_limits) != 3:
            raise ValueError("cmd_vel_limits needs 3 entries (vx, vy, wz)")
        if len(self.cmd_vel_deadband) != 3 or not all(math.isfinite(d) and d >= 0.0 for d in self.cmd_vel_deadband):
            raise ValueError(f"cmd_vel_deadband needs 3 finite entries >= 0 (vx, vy, wz), got {self.cmd_vel_deadband}")


def _flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{name}."))
        else:
            out[name] = value
    return out


def _coerce(value: Any, template: Any, name: str) -> Any:
    if isinstance(template, bool):
        if not isinstance(value, bool):
            raise ValueError(f"{name} must be true or false, got {value!r}")
        return value
    if isinstance(template, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{name} must be a number, got {value!r}")
        return float(value)
    if isinstance(template, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{name} must be an integer, got {value!r}")
        return value
    if isinstance(template, str):
        if not isinstance(value, str):
            raise ValueError(f"{name} must be a string, got {value!r}")
        return value
    if isinstance(template, tuple):
        if not isinstance(value, (list, tuple)):
            raise ValueError(f"{name} must be a list, got {value!r}")
        inner = template[0] if template else value[0] if value else 0.0
        return tuple(_coerce(v, inner, f"{name}[{i}]") for i, v in enumerate(value))
    raise TypeError(f"{name}: unsupported type {type(template).__name__}")


def defaults_flat() -> dict[str, Any]:
    """Every parameter name (dotted) and its default: what the node declares."""
    return _flatten(_to_nested(ControllerConfig()))


def _to_nested(cfg: Any) -> dict[str, Any]:
    return {f.name: (_to_nested(v) if dataclasses.is_dataclass(v := getattr(cfg, f.name)) else v) for f in dataclasses.fields(cfg)}


def config_from_flat(values: Mapping[str, Any]) -> ControllerConfig:
    """Build the config from dotted names (ROS parameters or a flattened YAML); unknown names are an error."""
    defaults = defaults_flat()
    unknown = sorted(set(values) - set(defaults))
    if unknown:
        raise ValueError(f"unknown controller parameters {unknown} (known: {sorted(defaults)})")
    merged = {k: _coerce(values[k], defaults[k], k) if k in values else defaults[k] for k in defaults}
    groups: dict[str, dict[str, Any]] = {}
    top: dict[str, Any] = {}
    for key, value in merged.items():
        if "." in key:
            group, name = key.split(".", 1)
            groups.setdefault(group, {})[name] = value
        else:
            top[key] = value
    return ControllerConfig(
        **top,
        robot=RobotConfig(**groups["robot"]),
        supervisor=SupervisorConfig(**groups["supervisor"]),
        topics=TopicConfig(**groups["topics"]),
    )


def load_config(path: str | pathlib.Path) -> ControllerConfig:
    path = pathlib.Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"cannot read controller config {path}: {exc}") from exc
    if not isinstance(doc, Mapping) or set(doc) != {NODE_NAME} or set(doc[NODE_NAME] or {}) != {"ros__parameters"}:
        raise ValueError(f"{path}: expected a ROS parameter file with exactly '{NODE_NAME}: ros__parameters:'")
    params = _flatten(doc[NODE_NAME]["ros__parameters"] or {})
    return config_from_flat({k: v for k, v in params.items() if k not in ROS_PARAMETERS})
