"""Reward and termination terms as tables: small pure functions over the batched env state, registered by name.

YAML gives each term's weight and parameters. Unknown names or parameters fail at start-up, weight 0 disables a
term, every term is logged as reward/<name>, and rewards are scaled by the control period dt in exactly one place
(`RewardManager.compute`), so YAML weights are per-second rates as in IsaacLab / Playground / paper Table I.
Kernel suffixes: _l2 squared norm, _l1 absolute sum, _exp exponential kernel, _count a number of events.
"""
from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable
from typing import Any

import numpy as np

LEGS = ("FR", "FL", "RR", "RL")


@dataclasses.dataclass
class EnvState:
    """Everything terms may read, batched over N envs (numpy). Frames: w world, b base, h heading."""

    dt: float
    episode_step: np.ndarray        # (N,) env steps since reset, after this step
    base_pos_w: np.ndarray          # (N, 3)
    base_quat_wxyz: np.ndarray      # (N, 4)
    base_lin_vel_w: np.ndarray      # (N, 3)
    base_ang_vel_w: np.ndarray      # (N, 3)
    base_lin_vel_h: np.ndarray      # (N, 3) in the heading frame (see env.heading_frame)
    heading_yaw: np.ndarray         # (N,) rad
    gravity_b: np.ndarray           # (N, 3) unit gravity direction in the base frame
    body_x_w: np.ndarray            # (N, 3) base x axis in world
    body_z_w: np.ndarray            # (N, 3) base z axis (up vector) in world
    base_height_m: np.ndarray       # (N,) base z minus the terrain height below it
    joint_pos: np.ndarray           # (N, 12)
    joint_vel: np.ndarray           # (N, 12)
    joint_acc: np.ndarray           # (N, 12) finite difference over one control step
    joint_torque: np.ndarray        # (N, 12) applied
    default_joint_pos: np.ndarray   # (12,)
    joint_lower: np.ndarray         # (12,)
    joint_upper: np.ndarray         # (12,)
    action: np.ndarray              # (N, 12) executed this step
    last_action: np.ndarray         # (N, 12)
    last_last_action: np.ndarray    # (N, 12)
    foot_pos_w: np.ndarray          # (N, 4, 3)
    foot_height_m: np.ndarray       # (N, 4) above the terrain below each foot
    foot_contact: np.ndarray        # (N, 4) bool, any substep
    contact_groups: tuple[str, ...]  # names of forbidden_contact's columns
    forbidden_contact: np.ndarray   # (N, G) bool, any substep
    foot_force_w: np.ndarray        # (N, 4, 3) ground force on each foot, world frame
    stance_foot: int                # index into LEGS
    command: np.ndarray             # (N, 3) vx, vy (heading frame, m/s), wz (rad/s)
    # (N,) rad, world: the commanded path's heading (the spawn yaw integrating the yaw-rate command, or heading
    # control's target); the velocity command is along it (env.progress_along_command)
    command_heading: np.ndarray
    goal_w: np.ndarray              # (N, 2) world xy of the goal centre
    goal_half_extents: np.ndarray   # (N, 2) half size of the goal region (a strip across the tile's far end)
    goal_speed: np.ndarray          # (N,) desired speed towards the goal, m/s
    # (N,) consecutive steps, up to and including this one, with the base inside the goal region (0 outside)
    goal_steps: np.ndarray
    origin_w: np.ndarray            # (N, 3) tile origin (where the episode started)
    terminated: np.ndarray          # (N,) bool: failure termination this step
    succeeded: np.ndarray           # (N,) bool: success termination this step (goal / terrain bound reached)
    edge_height_m: np.ndarray       # (N, 4) largest height change within each foot's edge radius
    # (N,) distance from the base (xy) to the nearest edge of the terrain's height field, negative outside it;
    # inf on the plane, which has no edge
    terrain_margin_m: np.ndarray


@dataclasses.dataclass(frozen=True)
class TermConfig:
    """name: the log name (reward/<name>); term: the registered function, defaults to name (lets one function
    appear twice, e.g. a strong rear-leg pose term and a weak all-leg joint deviation)."""

    name: str
    weight: float = 1.0
    params: dict[str, Any] = dataclasses.field(default_factory=dict)
    term: str | None = None

    @property
    def function(self) -> str:
        return self.term or self.name


@dataclasses.dataclass(frozen=True)
class TerminationConfig:
    name: str
    params: dict[str, Any] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class _Registered:
    fn: Callable
    defaults: dict[str, Any]
    kind: str = "reward"  # terminations: "failure", "success" or "time_out" (ends the episode, bootstrapped)


REWARDS: dict[str, _Registered] = {}
TERMINATIONS: dict[str, _Registered] = {}


def _defaults(fn: Callable) -> dict[str, Any]:
    sig = inspect.signature(fn)
    params = list(sig.parameters.values())
    if not params or params[0].name != "s":
        raise TypeError(f"term {fn.__name__} must take the state `s` first")
    return {p.name: p.default for p in params[1:]}


def reward(name: str):
    def deco(fn):
        if name in REWARDS:
            raise ValueError(f"reward term {name!r} registered twice")
        REWARDS[name] = _Registered(fn, _defaults(fn))
        return fn
    return deco


TERMINATION_KINDS = ("failure", "success", "time_out")


def termination(name: str, kind: str = "failure"):
    if kind not in TERMINATION_KINDS:
        raise ValueError(f"termination {name!r}: kind {kind!r} not in {TERMINATION_KINDS}")

    def deco(fn):
        if name in TERMINATIONS:
            raise ValueError(f"termination term {name!r} registered twice")
        TERMINATIONS[name] = _Registered(fn, _defaults(fn), kind)
        return fn
    return deco


def _resolve(registry: dict[str, _Registered], what: str, name: str, params: dict[str, Any]) -> dict[str, Any]:
    if name not in registry:
        raise ValueError(f"unknown {what} term {name!r}; known: {sorted(registry)}")
    reg = registry[name]
    unknown = sorted(set(params) - set(reg.defaults))
    if unknown:
        raise ValueError(f"{what} term {name!r}: unknown params {unknown}; allowed: {sorted(reg.defaults)}")
    missing = sorted(k for k, v in reg.defaults.items() if v is inspect.Parameter.empty and k not in params)
    if missing:
        raise ValueError(f"{what} term {name!r}: missing params {missing}")
    return {**{k: v for k, v in reg.defaults.items() if v is not inspect.Parameter.empty}, **params}


def _group_mask(s: EnvState, groups: tuple[str, ...] | list[str]) -> np.ndarray:
    unknown = sorted(set(groups) - set(s.contact_groups))
    if unknown:
        raise ValueError(f"unknown contact groups {unknown}; the model has {list(s.contact_groups)}")
    return np.isin(np.asarray(s.contact_groups), list(groups))


class RewardManager:
    """Weighted sum of the configured reward terms; the single place where rewards are scaled by dt."""

    def __init__(self, terms: tuple[TermConfig, ...]):
        names = [t.name for t in terms]
        if len(set(names)) != len(names):
            raise ValueError(f"reward terms repeat: {names}")
        resolved = [(t.name, float(t.weight), REWARDS[t.function].fn if t.function in REWARDS else None,
                     _resolve(REWARDS, "reward", t.function, t.params)) for t in terms]
        # weight 0 disables a term, but its name and params were still checked above
        self.terms = [r for r in resolved if r[1] != 0.0]
        self.names = [t[0] for t in self.terms]

    def compute(self, s: EnvState) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Total reward (N,) and each term's weighted, dt-scaled contribution (they sum to the total)."""
        n = s.base_pos_w.shape[0]
        total = np.zeros(n)
        parts = {}
        for name, weight, fn, params in self.terms:
            value = np.asarray(fn(s, **params), dtype=np.float64)
            if value.shape != (n,):
                raise RuntimeError(f"reward term {name!r} returned shape {value.shape}, expected ({n},)")
            contrib = weight * value * s.dt
            parts[name] = contrib
            total += contrib
        return total, parts


class TerminationManager:
    """OR of the configured termination terms, split into failures, successes and time-outs (the episode is cut,
    not ended by the policy: its value is bootstrapped, as at the env's own time limit)."""

    def __init__(self, terms: tuple[TerminationConfig, ...]):
        self.terms = []
        for t in terms:
            params = _resolve(TERMINATIONS, "termination", t.name, t.params)  # clear error on unknown names first
            self.terms.append((t.name, TERMINATIONS[t.name].kind, TERMINATIONS[t.name].fn, params))
        self.names = [t[0] for t in self.terms]

    def compute(self, s: EnvState) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """(failed, succeeded, timed_out, hits per term); a failure wins over a success, both over a time-out."""
        n = s.base_pos_w.shape[0]
        out = {kind: np.zeros(n, dtype=bool) for kind in TERMINATION_KINDS}
        parts = {}
        for name, kind, fn, params in self.terms:
            hit = np.asarray(fn(s, **params), dtype=bool)
            parts[name] = hit
            out[kind] |= hit
        failed = out["failure"]
        succeeded = out["success"] & ~failed
        return failed, succeeded, out["time_out"] & ~failed & ~succeeded, parts


def validate_terms(rewards: tuple[TermConfig, ...], terminations: tuple[TerminationConfig, ...]) -> None:
    """Fail at start-up on unknown names or parameters (the managers do the same; this names the config)."""
    for t in rewards:
        _resolve(REWARDS, "reward", t.function, t.params)
    for t in terminations:
        _resolve(TERMINATIONS, "termination", t.name, t.params)


# --------------------------------------------------------------------------------------------------------------
# Task terms (paper Table I)

def _one_sided(v: np.ndarray, cmd: np.ndarray) -> np.ndarray:
    """min(v, v_cmd) in the command's direction: moving faster than commanded is not punished; zero command is
    tracked both ways."""
    sign = np.sign(cmd)
    capped = sign * np.minimum(sign * v, np.abs(cmd))
    return np.where(sign == 0, v, capped)


@reward("track_lin_vel_exp")
def track_lin_vel_exp(s: EnvState, std: float = 0.5):
    """exp(-||min(v, v_cmd) - v_cmd||^2 / std^2), heading-frame xy; std 0.5 gives Table I's /0.25."""
    v = _one_sided(s.base_lin_vel_h[:, :2], s.command[:, :2])
    return np.exp(-np.sum(np.square(v - s.command[:, :2]), axis=1) / std**2)


@reward("track_path_vel_exp")
def track_path_vel_exp(s: EnvState, std: float = 0.5):
    """track_lin_vel_exp with the world velocity measured along the commanded path (the command turned by
    command_heading) instead of in the robot's heading frame: a robot that turned away from its path earns nothing
    for hopping at its commanded speed elsewhere. In the heading frame it kept most of the term (the yaw-rate term
    was all it lost): stage 2 with gap tiles learned to turn away from the pits, and flat-ground success fell from
    100 % to 19 % within 250 iterations (stage-2 card)."""
    c, sn = np.cos(s.command_heading), np.sin(s.command_heading)
    v = s.base_lin_vel_w
    v_path = np.column_stack((c * v[:, 0] + sn * v[:, 1], -sn * v[:, 0] + c * v[:, 1]))
    v_path = _one_sided(v_path, s.command[:, :2])
    return np.exp(-np.sum(np.square(v_path - s.command[:, :2]), axis=1) / std**2)


@reward("track_ang_vel_exp")
def track_ang_vel_exp(s: EnvState, std: float = 0.5):
    return np.exp(-np.square(s.base_ang_vel_w[:, 2] - s.command[:, 2]) / std**2)


@reward("termination")
def termination_penalty(s: EnvState):
    """1 on a failure termination (Table I weight -200)."""
    return s.terminated.astype(np.float64)


@reward("out_bound")
def out_bound(s: EnvState):
    """1 when the goal on the terrain bound is reached (Table I weight +200)."""
    return s.succeeded.astype(np.float64)


@reward("out_platform")
def out_platform(s: EnvState, distance_m: float = 3.0):
    """Dense baseline term 1{|x| > 3}: the robot has left its start platform (x from the tile origin)."""
    return (np.abs(s.base_pos_w[:, 0] - s.origin_w[:, 0]) > distance_m).astype(np.float64)


@reward("goal_proximity_exp")
def goal_proximity_exp(s: EnvState):
    """Dense baseline term exp(-||x_goal - x||). Table I prints weight -0.5 but the text describes it as a
    continuous positive reward for approaching the goal, so our dense config uses +0.5."""
    return np.exp(-np.linalg.norm(s.goal_w - s.base_pos_w[:, :2], axis=1))


@reward("goal_velocity")
def goal_velocity(s: EnvState, full_in_goal: bool = False):
    """Extreme-parkour goal reward: min(<v_xy, unit vector to goal>, v_cmd) / v_cmd.

    full_in_goal: 1 inside the goal region, where there is nothing left to approach (a policy that must hold at
    its goal is not paid to keep running at the goal's centre)."""
    d = s.goal_w - s.base_pos_w[:, :2]
    u = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-6)
    along = np.sum(s.base_lin_vel_w[:, :2] * u, axis=1)
    r = np.minimum(along, s.goal_speed) / np.maximum(s.goal_speed, 1e-6)
    return np.where(s.goal_steps > 0, 1.0, r) if full_in_goal else r


@reward("goal_still_exp")
def goal_still_exp(s: EnvState, std_mps: float = 0.5):
    """Inside the goal region: exp(-|v_xy|^2 / std^2), the robot staying where its goal is; 0 outside."""
    v2 = np.sum(np.square(s.base_lin_vel_w[:, :2]), axis=1)
    return np.where(s.goal_steps > 0, np.exp(-v2 / std_mps ** 2), 0.0)


@reward("goal_heading_exp")
def goal_heading_exp(s: EnvState, full_in_goal: bool = False):
    """exp(-|yaw error|) between the heading and the direction to the goal; full_in_goal: 1 inside the goal
    region (past its centre the direction to the goal turns round)."""
    d = s.goal_w - s.base_pos_w[:, :2]
    err = np.angle(np.exp(1j * (np.arctan2(d[:, 1], d[:, 0]) - s.heading_yaw)))
    r = np.exp(-np.abs(err))
    return np.where(s.goal_steps > 0, 1.0, r) if full_in_goal else r


# --------------------------------------------------------------------------------------------------------------
# Posture terms

@reward("lin_vel_z_l2")
def lin_vel_z_l2(s: EnvState):
    return np.square(s.base_lin_vel_w[:, 2])


@reward("ang_vel_xy_l2")
def ang_vel_xy_l2(s: EnvState):
    """World-frame roll/pitch rates: tumbling, whatever the nominal posture (the handstand's body x is vertical)."""
    return np.sum(np.square(s.base_ang_vel_w[:, :2]), axis=1)


@reward("orientation_l2")
def orientation_l2(s: EnvState, gravity_target: tuple = (1.0, 0.0, 0.0)):
    """||g_b - g_target||^2; nose-down handstand: gravity along +x of the base, g_target = (1, 0, 0)."""
    return np.sum(np.square(s.gravity_b - np.asarray(gravity_target, dtype=np.float64)), axis=1)


@reward("handstand_orientation_sq")
def handstand_orientation_sq(s: EnvState):
    """Playground Handstand: (0.5 * (x_body . -z_world) + 0.5)^2, 1 with the nose pointing straight down."""
    return np.square(0.5 * (-s.body_x_w[:, 2]) + 0.5)


@reward("base_height_exp")
def base_height_exp(s: EnvState, target_m: float = 0.55):
    """Playground Handstand: exp(-(h* - min(h, h*))), base height above the terrain."""
    return np.exp(-(target_m - np.minimum(s.base_height_m, target_m)))


# --------------------------------------------------------------------------------------------------------------
# Smoothness and contact terms

@reward("joint_torques_l2")
def joint_torques_l2(s: EnvState):
    return np.sum(np.square(s.joint_torque), axis=1)


@reward("action_rate_l2")
def action_rate_l2(s: EnvState):
    return np.sum(np.square(s.action - s.last_action), axis=1)


@reward("action_smoothness_l2")
def action_smoothness_l2(s: EnvState):
    return np.sum(np.square(s.action - 2.0 * s.last_action + s.last_last_action), axis=1)


@reward("joint_power_l1")
def joint_power_l1(s: EnvState):
    return np.sum(np.abs(s.joint_torque * s.joint_vel), axis=1)


@reward("joint_acc_l2")
def joint_acc_l2(s: EnvState):
    return np.sum(np.square(s.joint_acc), axis=1)


def _joint_mask(legs) -> np.ndarray:
    unknown = sorted(set(legs) - set(LEGS))
    if unknown:
        raise ValueError(f"unknown legs {unknown}; legs are {LEGS}")
    return np.repeat(np.isin(np.asarray(LEGS), list(legs)), 3)


@reward("joint_deviation_l2")
def joint_deviation_l2(s: EnvState, legs: tuple = LEGS):
    """sum_j (q_j - q_j^default)^2 over the joints of `legs` (Playground's "rear pose" is legs [RR, RL])."""
    m = _joint_mask(legs)
    return np.sum(np.square(s.joint_pos - s.default_joint_pos)[:, m], axis=1)


@reward("joint_limits_l1")
def joint_limits_l1(s: EnvState, soft_factor: float = 0.95):
    """How far joints are outside the soft range (the hard range shrunk about its middle by soft_factor)."""
    mid = 0.5 * (s.joint_lower + s.joint_upper)
    half = 0.5 * (s.joint_upper - s.joint_lower) * soft_factor
    lo, hi = mid - half, mid + half
    return np.sum(np.clip(lo - s.joint_pos, 0.0, None) + np.clip(s.joint_pos - hi, 0.0, None), axis=1)


@reward("collision_count")
def collision_count(s: EnvState, groups: tuple = ()):
    """sum_i 1{F_i > 0.1} over the forbidden contact groups (all groups when `groups` is empty)."""
    mask = _group_mask(s, groups) if groups else np.ones(len(s.contact_groups), dtype=bool)
    return np.sum(s.forbidden_contact[:, mask], axis=1).astype(np.float64)


@reward("feet_contact_count")
def feet_contact_count(s: EnvState, legs: tuple = ("RR", "RL")):
    """Number of the given feet touching the ground (Playground Handstand's rear-foot contact penalty)."""
    m = np.isin(np.asarray(LEGS), list(_legs(legs)))
    return np.sum(s.foot_contact[:, m], axis=1).astype(np.float64)


def _legs(legs):
    unknown = sorted(set(legs) - set(LEGS))
    if unknown:
        raise ValueError(f"unknown legs {unknown}; legs are {LEGS}")
    return legs


@reward("non_stance_contact_count")
def non_stance_contact_count(s: EnvState):
    """Feet other than the designated stance foot touching the ground (the monopedal contact penalty)."""
    m = np.arange(4) != s.stance_foot
    return np.sum(s.foot_contact[:, m], axis=1).astype(np.float64)


@reward("stumble")
def stumble(s: EnvState, ratio: float = 4.0):
    """1{exists foot with |F_xy| > ratio |F_z|}: a foot hitting a vertical surface."""
    f = s.foot_force_w
    return np.any(np.linalg.norm(f[..., :2], axis=-1) > ratio * np.abs(f[..., 2]), axis=1).astype(np.float64)


@reward("feet_edge")
def feet_edge(s: EnvState, threshold_m: float = 0.05):
    """sum_i c_i 1{edge under foot i}: a contact foot whose edge probe sees a height change above threshold."""
    return np.sum(s.foot_contact & (s.edge_height_m > threshold_m), axis=1).astype(np.float64)


# --------------------------------------------------------------------------------------------------------------
# Terminations

@termination("bad_orientation")
def bad_orientation(s: EnvState, min_up_z: float = -0.25):
    """The base's up vector points below min_up_z: past the nose-down vertical onto the back (Playground)."""
    return s.body_z_w[:, 2] < min_up_z


@termination("illegal_contact")
def illegal_contact(s: EnvState, groups: tuple = ("base",), grace_steps: int = 0):
    """Any of the given contact groups touches (after grace_steps of the episode)."""
    return (s.episode_step > grace_steps) & np.any(s.forbidden_contact[:, _group_mask(s, groups)], axis=1)


@termination("non_stance_foot_contact")
def non_stance_foot_contact(s: EnvState, grace_steps: int = 50):
    """Monopedal rule: any foot but the designated one touches, after the stand-up grace period."""
    m = np.arange(4) != s.stance_foot
    return (s.episode_step > grace_steps) & np.any(s.foot_contact[:, m], axis=1)


@termination("base_too_low")
def base_too_low(s: EnvState, min_height_m: float = 0.1, grace_steps: int = 0):
    return (s.episode_step > grace_steps) & (s.base_height_m < min_height_m)


@termination("fell_in_pit")
def fell_in_pit(s: EnvState, min_z_m: float = -0.3):
    """World base z below min_z_m: fallen into a gap or the stone pit (tops are at z 0), even if it landed on its
    feet on the pit floor where the height above the terrain looks normal."""
    return s.base_pos_w[:, 2] < min_z_m


@termination("out_of_terrain", kind="time_out")
def out_of_terrain(s: EnvState, margin_m: float = 0.3):
    """The base came within margin_m of the terrain's edge: the episode is cut as a time-out, as IsaacLab's
    terrain_out_of_bounds. Past the edge there is nothing to stand on; a robot that hopped off it fell for the rest
    of its episode (stage-2 session-4 run: falls at 100 m/s, lin_vel_z penalties of -1e4 per episode). Level-0
    tiles spawn 1 m from their -x edge, so the margin must stay well below that."""
    return s.terrain_margin_m < margin_m


@termination("goal_reached", kind="success")
def goal_reached(s: EnvState, hold_s: float = 0.0):
    """The base is inside the goal region at the terrain bound (paper: "reach terrain bound"), and has stayed inside
    for hold_s: 0 ends the episode on entering, as the paper; > 0 asks the policy to stop and stay there, which
    is what a robot must do at its goal (session 12: the paper's rule taught a dive into the goal region, and the
    robot fell 0.5 s after it in 8 of 8 sim2sim starts)."""
    return s.goal_steps >= max(1, int(np.ceil(hold_s / s.dt - 1e-9)))
