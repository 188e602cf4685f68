"""The policy contract: everything a controller must agree on with the training that produced a policy.

It travels inside the exported ONNX file (metadata_props key ``jumper_contract``, JSON) and is checked by
``validate`` against what the controller knows about the robot and its own parameters before a policy may act.
Pure module: numpy and the standard library at import time; ``onnx`` only inside the two ONNX helpers.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

CONTRACT_VERSION = 1
METADATA_KEY = "jumper_contract"
COMMAND_TYPES = ("velocity", "goal")
LEG_NAMES = ("FR", "FL", "RR", "RL")


class ContractError(ValueError):
    """A contract that is malformed or that cannot be used; the message names every cause."""


class ContractVersionError(ContractError):
    """The contract was written by a version of this module that this one does not read."""


def _fail(problems: Sequence[str], what: str) -> None:
    if problems:
        raise ContractError(f"{what}: " + "; ".join(problems))


@dataclass(frozen=True)
class GridSpec:
    """A yaw-aligned heightmap grid: row-major, x along rows (forward), y along cols, centred at its anchor plus offset."""

    rows: int
    cols: int
    resolution_m: float
    offset_x_m: float = 0.0
    offset_y_m: float = 0.0

    def __post_init__(self) -> None:
        problems = []
        if int(self.rows) != self.rows or self.rows < 1:
            problems.append(f"rows must be a positive integer, got {self.rows!r}")
        if int(self.cols) != self.cols or self.cols < 1:
            problems.append(f"cols must be a positive integer, got {self.cols!r}")
        if not (self.resolution_m > 0.0 and math.isfinite(self.resolution_m)):
            problems.append(f"resolution_m must be > 0, got {self.resolution_m!r}")
        _fail(problems, "GridSpec")

    @property
    def n_points(self) -> int:
        return int(self.rows) * int(self.cols)

    def matches(self, other: GridSpec) -> bool:
        return (
            self.rows == other.rows
            and self.cols == other.cols
            and math.isclose(self.resolution_m, other.resolution_m, rel_tol=1e-6, abs_tol=1e-9)
            and math.isclose(self.offset_x_m, other.offset_x_m, rel_tol=1e-6, abs_tol=1e-9)
            and math.isclose(self.offset_y_m, other.offset_y_m, rel_tol=1e-6, abs_tol=1e-9)
        )


@dataclass(frozen=True)
class ObservationTerm:
    """One entry of the ordered observation: out = clip(scale * raw, -clip, clip), stacked over `history` steps."""

    name: str
    size: int
    scale: float = 1.0
    clip: float | None = None
    history: int = 1
    # Term parameters (e.g. the heightmap offset) as sorted (key, value) pairs so the dataclass stays hashable.
    params: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        problems = []
        if not isinstance(self.name, str) or not self.name:
            problems.append(f"name must be a non-empty string, got {self.name!r}")
        if int(self.size) != self.size or self.size < 1:
            problems.append(f"size must be a positive integer, got {self.size!r}")
        if not math.isfinite(self.scale):
            problems.append(f"scale must be finite, got {self.scale!r}")
        if self.clip is not None and not (self.clip > 0.0):
            problems.append(f"clip must be > 0 or null, got {self.clip!r}")
        if int(self.history) != self.history or self.history < 1:
            problems.append(f"history must be an integer >= 1, got {self.history!r}")
        object.__setattr__(self, "params", tuple(sorted((str(k), float(v)) for k, v in dict(self.params).items())))
        _fail(problems, f"observation term {self.name!r}")

    @property
    def dim(self) -> int:
        """Width of this term in the observation vector (size times history)."""
        return int(self.size) * int(self.history)

    def param(self, key: str, default: float) -> float:
        return dict(self.params).get(key, default)


@dataclass(frozen=True)
class SafetyEnvelope:
    """Attitude and height limits for the skill a policy was trained for (checked by the controller's supervisor).

    With g_b the gravity direction in the base frame: roll = asin(|g_b.y|) (the base rolling onto its side) and
    pitch = atan2(g_b.x, -g_b.z) (0 standing, +pi/2 nose straight down, -pi/2 nose straight up, +-pi upside down).
    A handstand or a one-leg hop on a front foot pitches the nose down past 60-90 deg and the stage starts from
    standing, so each stage gives its own pitch range instead of one fixed tilt rule. Base height is above the
    terrain under the base (from the body heightmap when there is one, else odometry z over flat ground).
    """

    max_roll_rad: float
    min_pitch_rad: float
    max_pitch_rad: float
    min_base_height_m: float
    max_base_height_m: float

    def __post_init__(self) -> None:
        problems = []
        if not (0.0 < self.max_roll_rad <= math.pi / 2):
            problems.append(f"max_roll_rad must be in (0, pi/2], got {self.max_roll_rad!r}")
        if not (-math.pi <= self.min_pitch_rad < self.max_pitch_rad <= math.pi):
            problems.append(
                f"need -pi <= min_pitch_rad < max_pitch_rad <= pi, got [{self.min_pitch_rad}, {self.max_pitch_rad}]"
            )
        if not (self.min_base_height_m < self.max_base_height_m):
            problems.append(
                f"min_base_height_m ({self.min_base_height_m}) must be below max_base_height_m ({self.max_base_height_m})"
            )
        _fail(problems, "SafetyEnvelope")


@dataclass(frozen=True)
class HeadingControl:
    """How a velocity policy's yaw-rate command was made in training (IsaacLab's heading command): a feedback on the
    heading error, wz = clip(stiffness * wrapped(heading target - heading), +-max_yaw_rate_radps), not a free rate.
    A controller holding a heading feeds the policy the same feedback (ControllerCore.policy_velocity_command)."""

    stiffness: float
    max_yaw_rate_radps: float

    def __post_init__(self) -> None:
        problems = [f"{name} must be > 0 and finite, got {getattr(self, name)!r}"
                    for name in ("stiffness", "max_yaw_rate_radps")
                    if not (isinstance(getattr(self, name), (int, float)) and 0.0 < getattr(self, name) < math.inf)]
        _fail(problems, "HeadingControl")

    def yaw_rate(self, target_heading: np.ndarray | float, heading: np.ndarray | float) -> np.ndarray:
        """The yaw-rate command (rad/s) that steers from heading towards target_heading (rad, world; scalars or
        arrays): the one law both the trainer's env and the controller use."""
        error = np.angle(np.exp(1j * (np.asarray(target_heading, dtype=float) - heading)))  # wrapped to +-pi
        return np.clip(self.stiffness * error, -self.max_yaw_rate_radps, self.max_yaw_rate_radps)


@dataclass(frozen=True)
class Provenance:
    """Where a policy came from, so a deployed file can be traced to its training run."""

    config_hash: str
    iteration: int
    env_steps: int
    created_utc: str


@dataclass(frozen=True)
class PolicyContract:
    """What an exported policy expects. Targets: q* = action_offset + action_scale * clip(action, +-action_clip)."""

    version: int
    stage: int
    command_type: str
    stance_leg: str
    observation_terms: tuple[ObservationTerm, ...]
    joint_names: tuple[str, ...]
    default_joint_pos: tuple[float, ...]
    action_scale: tuple[float, ...]
    action_offset: tuple[float, ...]
    action_clip: float
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    control_period_s: float
    height_grid_body: GridSpec | None
    height_grid_foot: GridSpec | None
    envelope: SafetyEnvelope
    provenance: Provenance
    # velocity policies trained with heading control; None: the yaw rate was a free command (and every goal policy)
    heading_control: HeadingControl | None = None
    # velocity policies: [low, high] of vx (m/s), vy (m/s), wz (rad/s) as trained (0 included where the trainer also
    # drew zero commands); the controller keeps /cmd_vel inside. None: not recorded (policies before the field)
    velocity_command_range: tuple[tuple[float, float], ...] | None = None
    # the episode rule it was trained under: True = the paper's (any contact but the designated leg's ends an
    # episode: that leg's hip, thigh and calf may touch); False = only its foot may (policies before the field). Not
    # a controller input: simulators that judge its episodes (sim2sim, `make demo`) apply the same rule
    stance_leg_may_touch: bool = False
    # goal policies: how long the base had to stay in the goal region before its training episode counted the goal
    # (s); 0 = on entering (the paper's rule, and policies before the field). Not a controller input, as above
    goal_hold_s: float = 0.0

    def __post_init__(self) -> None:
        if self.version != CONTRACT_VERSION:
            raise ContractVersionError(
                f"policy contract version {self.version!r} is not supported (this controller reads version "
                f"{CONTRACT_VERSION}); re-export the policy with a matching jumper_policy"
            )
        for name in ("observation_terms", "joint_names", "default_joint_pos", "action_scale", "action_offset", "kp", "kd"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        for name in ("default_joint_pos", "action_scale", "action_offset", "kp", "kd"):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        problems = []
        n = len(self.joint_names)
        if n == 0:
            problems.append("joint_names is empty")
        if len(set(self.joint_names)) != n:
            problems.append(f"joint_names has duplicates: {list(self.joint_names)}")
        for name in ("default_joint_pos", "action_scale", "action_offset", "kp", "kd"):
            values = getattr(self, name)
            if len(values) != n:
                problems.append(f"{name} has {len(values)} entries but there are {n} joints")
            if not all(math.isfinite(v) for v in values):
                problems.append(f"{name} has non-finite entries")
        if any(v < 0.0 for v in self.kp + self.kd):
            problems.append("kp and kd must be >= 0")
        if self.command_type not in COMMAND_TYPES:
            problems.append(f"command_type must be one of {COMMAND_TYPES}, got {self.command_type!r}")
        if self.stance_leg not in LEG_NAMES:
            problems.append(f"stance_leg must be one of {LEG_NAMES}, got {self.stance_leg!r}")
        if not (self.control_period_s > 0.0 and math.isfinite(self.control_period_s)):
            problems.append(f"control_period_s must be > 0, got {self.control_period_s!r}")
        if not (self.action_clip > 0.0):
            problems.append(f"action_clip must be > 0, got {self.action_clip!r}")
        if not self.observation_terms:
            problems.append("observation_terms is empty")
        if self.heading_control is not None and self.command_type != "velocity":
            problems.append(f"heading_control needs command_type 'velocity', got {self.command_type!r}")
        if not isinstance(self.stance_leg_may_touch, bool):
            problems.append(f"stance_leg_may_touch must be true or false, got {self.stance_leg_may_touch!r}")
        if not (isinstance(self.goal_hold_s, (int, float)) and not isinstance(self.goal_hold_s, bool)
                and math.isfinite(self.goal_hold_s) and self.goal_hold_s >= 0.0):
            problems.append(f"goal_hold_s must be a number >= 0, got {self.goal_hold_s!r}")
        elif self.goal_hold_s > 0.0 and self.command_type != "goal":
            problems.append(f"goal_hold_s needs command_type 'goal', got {self.command_type!r}")
        if self.velocity_command_range is not None:
            box = tuple(tuple(float(v) for v in axis) for axis in self.velocity_command_range)
            object.__setattr__(self, "velocity_command_range", box)
            if self.command_type != "velocity":
                problems.append(f"velocity_command_range needs command_type 'velocity', got {self.command_type!r}")
            if len(box) != 3 or any(len(a) != 2 or not (math.isfinite(a[0]) and math.isfinite(a[1]) and a[0] <= a[1])
                                    for a in box):
                problems.append(f"velocity_command_range must be 3 finite [low, high] pairs (vx, vy, wz), got {box}")
        names = [t.name for t in self.observation_terms]
        if len(set(names)) != len(names):
            problems.append(f"observation term names repeat: {names}")
        _fail(problems, "policy contract")

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def obs_dim(self) -> int:
        return sum(t.dim for t in self.observation_terms)

    @property
    def control_rate_hz(self) -> float:
        return 1.0 / self.control_period_s


# ---------------------------------------------------------------------------------------------------------------
# (de)serialisation: strict, so a typo in a hand-edited file or a field added by a newer exporter is never ignored

def _strict_fields(cls: type, data: Mapping[str, Any], where: str) -> dict[str, Any]:
    if not isinstance(data, Mapping):
        raise ContractError(f"{where} must be a JSON object, got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    required = {n for n, f in fields.items() if f.default is dataclasses.MISSING}
    unknown = sorted(set(data) - set(fields))
    missing = sorted(required - set(data))
    problems = []
    if unknown:
        problems.append(f"unknown keys {unknown} (allowed: {sorted(fields)})")
    if missing:
        problems.append(f"missing keys {missing}")
    _fail(problems, where)
    return dict(data)


def _grid_from(data: Any, where: str) -> GridSpec | None:
    if data is None:
        return None
    if isinstance(data, GridSpec):
        return data
    return GridSpec(**_strict_fields(GridSpec, data, where))


def contract_from_dict(data: Mapping[str, Any]) -> PolicyContract:
    """Build a contract from plain data (parsed JSON). Checks the version before anything else."""
    if not isinstance(data, Mapping):
        raise ContractError(f"policy contract must be a JSON object, got {type(data).__name__}")
    if "version" not in data:
        raise ContractError("policy contract has no 'version' key")
    if data["version"] != CONTRACT_VERSION:
        raise ContractVersionError(
            f"policy contract version {data['version']!r} is not supported (this controller reads version "
            f"{CONTRACT_VERSION}); re-export the policy with a matching jumper_policy"
        )
    d = _strict_fields(PolicyContract, data, "policy contract")
    terms = []
    for i, t in enumerate(d["observation_terms"]):
        td = _strict_fields(ObservationTerm, t, f"observation_terms[{i}]")
        if "params" in td:
            if not isinstance(td["params"], Mapping):
                raise ContractError(f"observation_terms[{i}].params must be an object")
            td["params"] = tuple(td["params"].items())
        terms.append(ObservationTerm(**td))
    d["observation_terms"] = tuple(terms)
    d["height_grid_body"] = _grid_from(d["height_grid_body"], "height_grid_body")
    d["height_grid_foot"] = _grid_from(d["height_grid_foot"], "height_grid_foot")
    env = _strict_fields(SafetyEnvelope, d["envelope"], "envelope")
    d["envelope"] = SafetyEnvelope(**env)
    d["provenance"] = Provenance(**_strict_fields(Provenance, d["provenance"], "provenance"))
    if d.get("heading_control") is not None:
        d["heading_control"] = HeadingControl(**_strict_fields(HeadingControl, d["heading_control"], "heading_control"))
    try:
        return PolicyContract(**d)
    except TypeError as exc:  # a wrongly typed value, e.g. a string where a list belongs
        raise ContractError(f"policy contract: {exc}") from exc


def contract_to_dict(contract: PolicyContract) -> dict[str, Any]:
    d = dataclasses.asdict(contract)
    d["observation_terms"] = [
        {**dataclasses.asdict(t), "params": dict(t.params)} for t in contract.observation_terms
    ]
    for key in ("joint_names", "default_joint_pos", "action_scale", "action_offset", "kp", "kd"):
        d[key] = list(d[key])
    if contract.velocity_command_range is not None:
        d["velocity_command_range"] = [list(axis) for axis in contract.velocity_command_range]
    return d


def contract_to_json(contract: PolicyContract) -> str:
    return json.dumps(contract_to_dict(contract), sort_keys=True)


def contract_from_json(text: str) -> PolicyContract:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ContractError(f"policy contract is not valid JSON: {exc}") from exc
    return contract_from_dict(data)


def write_to_onnx(model: Any, contract: PolicyContract) -> Any:
    """Store the contract in an onnx.ModelProto's metadata_props (replacing an earlier one); returns the model."""
    keep = [p for p in model.metadata_props if p.key != METADATA_KEY]
    del model.metadata_props[:]
    for p in keep:
        model.metadata_props.add(key=p.key, value=p.value)
    model.metadata_props.add(key=METADATA_KEY, value=contract_to_json(contract))
    return model


def contract_from_metadata(metadata: Mapping[str, str], source: str) -> PolicyContract:
    if METADATA_KEY not in metadata:
        raise ContractError(f"{source} carries no '{METADATA_KEY}' metadata: it was not exported by jumper_train")
    return contract_from_json(metadata[METADATA_KEY])


def read_from_onnx(path: str | pathlib.Path) -> PolicyContract:
    """Read the contract of an ONNX file on disk."""
    import onnx  # only here: the rest of this module is needed where onnx is not

    path = pathlib.Path(path)
    if not path.is_file():
        raise ContractError(f"policy file {path} does not exist")
    try:
        model = onnx.load(str(path), load_external_data=False)
    except Exception as exc:  # onnx raises DecodeError and others for a damaged file
        raise ContractError(f"policy file {path} is not a readable ONNX model: {exc}") from exc
    return contract_from_metadata({p.key: p.value for p in model.metadata_props}, str(path))


# ---------------------------------------------------------------------------------------------------------------
# validation against what the controller knows

EXPECTED_KEYS = (
    "joint_names",
    "control_period_s",
    "height_grid_body",
    "height_grid_foot",
    "stance_leg",
    "command_type",
    "stage",
    "obs_dim",
    "joint_lower_rad",
    "joint_upper_rad",
)


def _close(a: float, b: float) -> bool:
    return math.isclose(float(a), float(b), rel_tol=1e-6, abs_tol=1e-9)


def _grid_text(g: GridSpec | None) -> str:
    if g is None:
        return "none"
    return f"{g.rows}x{g.cols} @ {g.resolution_m} m offset ({g.offset_x_m}, {g.offset_y_m})"


def validate(contract: PolicyContract, expected: Mapping[str, Any]) -> list[str]:
    """Every disagreement between a policy's contract and the controller/robot, one readable line each.

    `expected` holds any of EXPECTED_KEYS (what is absent is not compared). The observation terms are always checked
    against the term registry (names, sizes, parameters, grids). An empty list means the policy may run.
    """
    from jumper_policy.observations import check_terms  # lazy: observations imports this module's types

    unknown = sorted(set(expected) - set(EXPECTED_KEYS))
    if unknown:
        raise ValueError(f"validate(): unknown expected keys {unknown} (allowed: {list(EXPECTED_KEYS)})")
    problems: list[str] = []

    if "joint_names" in expected:
        robot = tuple(expected["joint_names"])
        policy = contract.joint_names
        if robot != policy:
            if len(robot) != len(policy):
                problems.append(f"joint_names: policy has {len(policy)} joints, robot has {len(robot)}")
            missing = [n for n in robot if n not in policy]
            extra = [n for n in policy if n not in robot]
            if missing:
                problems.append(f"joint_names: robot joints missing from the policy: {missing}")
            if extra:
                problems.append(f"joint_names: policy joints the robot does not have: {extra}")
            if not missing and not extra:
                order = [f"{i}: policy {p} vs robot {r}" for i, (p, r) in enumerate(zip(policy, robot)) if p != r]
                problems.append(f"joint_names: order differs ({', '.join(order)})")

    if "control_period_s" in expected and not _close(contract.control_period_s, expected["control_period_s"]):
        problems.append(
            f"control_period_s: policy trained at {contract.control_period_s} s, "
            f"controller runs at {float(expected['control_period_s'])} s"
        )

    for key in ("height_grid_body", "height_grid_foot"):
        if key in expected:
            want = _grid_from(expected[key], key)
            have = getattr(contract, key)
            same = (want is None and have is None) or (want is not None and have is not None and have.matches(want))
            if not same:
                problems.append(f"{key}: policy expects {_grid_text(have)}, controller provides {_grid_text(want)}")

    for key in ("stance_leg", "command_type", "stage"):
        if key in expected and getattr(contract, key) != expected[key]:
            problems.append(f"{key}: policy has {getattr(contract, key)!r}, controller expects {expected[key]!r}")

    if "obs_dim" in expected and int(expected["obs_dim"]) != contract.obs_dim:
        problems.append(
            f"obs_dim: observation terms add up to {contract.obs_dim}, the model's input takes {int(expected['obs_dim'])}"
        )

    if "joint_lower_rad" in expected and "joint_upper_rad" in expected and "joint_names" in expected:
        lower = dict(zip(expected["joint_names"], expected["joint_lower_rad"]))
        upper = dict(zip(expected["joint_names"], expected["joint_upper_rad"]))
        for name, q in zip(contract.joint_names, contract.default_joint_pos):
            if name in lower and not (lower[name] <= q <= upper[name]):
                problems.append(
                    f"default_joint_pos: {name} = {q} rad is outside the robot's range [{lower[name]}, {upper[name]}]"
                )

    problems.extend(
        check_terms(contract.observation_terms, contract.n_joints, contract.height_grid_body, contract.height_grid_foot)
    )
    if contract.command_type == "goal" and any(t.name == "velocity_command" for t in contract.observation_terms):
        problems.append("observation_terms: a goal-reaching policy observes velocity_command")
    if contract.command_type == "velocity" and any(t.name == "goal_command" for t in contract.observation_terms):
        problems.append("observation_terms: a velocity-tracking policy observes goal_command")
    return problems
