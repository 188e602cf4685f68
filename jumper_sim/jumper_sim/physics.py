"""RobotSim: the single-robot simulator core behind sim_node (pure: no rclpy).

It is a BatchedSim with one env and decimation 1 (same model building, PD law, sensors and contact groups as the
trainer's batch; no second implementation), plus what a stand-in for the real robot needs:
- JointCommand-like commands by joint name, validated (unknown/missing/duplicate names, wrong lengths, NaN/Inf,
  negative gains are rejected with a reason; the previous command stays in force);
- damping (kp = 0, kd only) for a stale command, and a PD hold of the start pose after a reset until the first
  command arrives (`SimConfig.hold_start_pose`: the robot starts standing, as the policies' stages assume);
- episode status: fall, forbidden contact, out of bounds, goal reached, time out (latched until the next reset;
  contact flags are OR-ed over every physics step since the previous check, so a brief touch is not missed);
- reset(kind, level, seed, start pose) on the terrains of jumper_sim.terrain ("plane": an infinite MuJoCo plane);
- optional sim-to-real emulation (SimConfig.sim2real, off by default): sensor noise, action latency, domain
  randomisation at every reset (jumper_sim.randomize, the trainer's implementation too).
"""

from __future__ import annotations

import collections
import dataclasses
import enum
import math
from typing import Any, Sequence

import numpy as np

from jumper_sim import robot, rotations
from jumper_sim.batch import BatchedSim
from jumper_sim.config import SimConfig
from jumper_sim.model import build_model, home_qpos
from jumper_sim.randomize import jitter_joints, randomize_envs

PLANE = "plane"
# Gains beyond these are input errors, not control choices (Go2 policies use kp 20-60, kd 0.5-2): they would
# only overflow the PD force (kp q* - kp q of two huge terms) into NaN.
MAX_KP = 1000.0
MAX_KD = 100.0


class Termination(enum.IntEnum):
    """Same values as jumper_msgs/EpisodeStatus TERMINATION_*."""

    NONE = 0
    FALL = 1
    FORBIDDEN_CONTACT = 2
    OUT_OF_BOUNDS = 3
    GOAL_REACHED = 4
    TIME_OUT = 5


class CommandError(ValueError):
    """A joint command was rejected; the message says why."""


@dataclasses.dataclass(frozen=True)
class JointTargets:
    """A validated command in robot.JOINT_NAMES order, each (12,) float64."""

    q: np.ndarray
    dq: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    tau_ff: np.ndarray


def validate_command(names: Sequence[str], q: Sequence[float], dq: Sequence[float], kp: Sequence[float],
                     kd: Sequence[float], tau_ff: Sequence[float]) -> JointTargets:
    """Reorder a by-name command into contract order, or raise CommandError naming the problem."""
    names = list(names)
    unknown = [n for n in names if n not in robot.JOINT_NAMES]
    if unknown:
        raise CommandError(f"unknown joint names {unknown}")
    if len(set(names)) != len(names):
        raise CommandError(f"duplicate joint names in {names}")
    missing = [n for n in robot.JOINT_NAMES if n not in names]
    if missing:
        raise CommandError(f"missing joint names {missing}")
    order = np.array([names.index(n) for n in robot.JOINT_NAMES])
    fields = {"position": q, "velocity": dq, "kp": kp, "kd": kd, "effort": tau_ff}
    arrays = {}
    for field, values in fields.items():
        array = np.asarray(values, dtype=np.float64).reshape(-1)
        if array.size != len(names):
            raise CommandError(f"{field} has {array.size} entries for {len(names)} joint names")
        if not np.all(np.isfinite(array)):
            raise CommandError(f"{field} contains NaN or Inf")
        arrays[field] = array[order]
    for gain, limit in (("kp", MAX_KP), ("kd", MAX_KD)):
        if np.any(arrays[gain] < 0.0):
            raise CommandError(f"{gain} has negative gains")
        if np.any(arrays[gain] > limit):
            raise CommandError(f"{gain} above {limit:g}, beyond any motor driver's range")
    return JointTargets(arrays["position"], arrays["velocity"], arrays["kp"], arrays["kd"], arrays["effort"])


@dataclasses.dataclass(frozen=True)
class StartPose:
    """Base start pose: world x, y (m), height above the terrain at (x, y) (m), orientation (w, x, y, z)."""

    x: float
    y: float
    height_m: float = robot.DEFAULT_BASE_HEIGHT_M
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class EpisodeState:
    termination: Termination
    reason: str  # human-readable detail, "" while running
    sim_time_s: float  # since the episode started
    distance_to_goal_m: float  # NaN without a goal

    @property
    def done(self) -> bool:
        return self.termination != Termination.NONE


@dataclasses.dataclass(frozen=True)
class SensorReading:
    """What the robot's own sensors report (with sim-to-real noise when enabled)."""

    joint_pos: np.ndarray
    joint_vel: np.ndarray
    joint_torque: np.ndarray
    imu_quat_wxyz: np.ndarray
    imu_gyro_b: np.ndarray
    imu_accel_b: np.ndarray


def _damping(kd: float) -> JointTargets:
    zeros = np.zeros(robot.N_JOINTS)
    return JointTargets(zeros, zeros, zeros, np.full(robot.N_JOINTS, kd), zeros)


class RobotSim:
    """One Go2 in MuJoCo, stepped one physics step (config.physics.timestep_s) at a time."""

    def __init__(self, config: SimConfig = SimConfig(), terrain_config: Any = None, kind: str = PLANE,
                 level: int = 0, seed: int = 0):
        self.config = config
        self._terrain_config = terrain_config
        self._terrain: Any = None
        self._terrain_key: tuple[str, int, int] | None = None
        self.kind, self.level, self.seed = PLANE, 0, 0
        self.episode_index = -1
        self.sim: BatchedSim
        self._layout_model = build_model(config.physics)
        self.rejected_commands = 0
        self.reset(kind, level, seed)

    # ---------------------------------------------------------------------------------------------- episode
    @property
    def terrain(self) -> Any:
        """The jumper_sim.terrain.Terrain of this episode, None on the plane."""
        return self._terrain

    def reset(self, kind: str | None = None, level: int | None = None, seed: int = 0,
              start_pose: StartPose | None = None) -> str:
        """New episode; kind None/"" keeps the current kind and level (ResetSim's rule), level None means 0.
        Returns a one-line summary.

        Raises ValueError (unknown kind, bad level, start pose off the terrain) and keeps the old episode then.
        """
        if not kind:
            kind, level = self.kind, self.level
        level = 0 if level is None else level
        key = (kind, int(level), int(seed) if kind != PLANE else 0)  # the plane is the same for every seed
        terrain, sim = self._terrain, getattr(self, "sim", None)
        if key != self._terrain_key:
            terrain = None
            if kind != PLANE:
                from jumper_sim import terrain as terrain_module

                terrain = terrain_module.make_terrain(kind, level, seed, self._terrain_config)
            elif level != 0:
                raise ValueError(f"terrain {PLANE!r} has no levels; got level {level}")
            sim = None
        # validated against the new terrain before anything of the old episode changes
        qpos = self._start_qpos(start_pose, terrain)
        if sim is None:
            sim = BatchedSim(build_model(self.config.physics, terrain), n_envs=1, n_threads=1, decimation=1)
        self.sim, self._terrain, self._terrain_key = sim, terrain, key
        self.kind, self.level = kind, int(level)
        self.seed = int(seed)
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, self.episode_index + 1]))
        self._rng = rng
        s2r = self.config.sim2real
        if s2r.enabled and s2r.domain_randomization:
            randomize_envs(self.sim, np.array([0]), rng, s2r.randomization.ranges())
            qpos = jitter_joints(qpos[None], self.sim, rng, s2r.randomization.init_joint_noise_rad)[0]
        self.sim.set_state(np.array([0]), qpos[None])
        self._reset_qpos = qpos
        self._start_time = float(self.sim.time_s[0])
        self._start_xy = qpos[:2].copy()
        self._start_ground_z = float(self._ground_height(qpos[:2]))
        self._pending: collections.deque[tuple[float, JointTargets]] = collections.deque()
        if self.config.hold_start_pose:
            physics = self.config.physics
            joints = qpos[self.sim.index.joint_qpos]
            zeros = np.zeros(robot.N_JOINTS)
            self._active = JointTargets(joints, zeros, np.full(robot.N_JOINTS, physics.kp),
                                        np.full(robot.N_JOINTS, physics.kd), zeros)
        else:
            self._active = _damping(self.config.damping_kd)
        self._apply_gains(self._active)
        self._touch_groups = self.sim.forbidden_contact[0].copy()
        self._touch_feet = self.sim.foot_contact[0].copy()
        self._status = EpisodeState(Termination.NONE, "", 0.0, self._distance_to_goal())
        self._in_goal_since_s: float | None = None  # episode time the base last entered the goal region
        self.episode_index += 1
        return (f"episode {self.episode_index}: {self.kind} level {self.level} seed {self.seed}, base at "
                f"({qpos[0]:.2f}, {qpos[1]:.2f}, {qpos[2]:.3f})")

    def _ground_height(self, xy: np.ndarray, terrain: Any = None) -> np.ndarray:
        """Terrain height under world xy (..., 2) of this episode's terrain, or of `terrain` when given."""
        xy = np.asarray(xy, dtype=np.float64)
        terrain = self._terrain if terrain is None else terrain
        if terrain is None:
            return np.zeros(xy.shape[:-1])
        return terrain.height_field.sample(xy)

    def _start_qpos(self, start_pose: StartPose | None, terrain: Any) -> np.ndarray:
        if start_pose is None:
            xy = (0.0, 0.0) if terrain is None else tuple(terrain.start_xy_m)
            start_pose = StartPose(float(xy[0]), float(xy[1]))
        values = [start_pose.x, start_pose.y, start_pose.height_m, *start_pose.quat_wxyz]
        if not all(math.isfinite(v) for v in values):
            raise ValueError("start pose contains NaN or Inf")
        xy = np.array([start_pose.x, start_pose.y])
        if terrain is not None and not bool(terrain.height_field.contains(xy)):
            raise ValueError(f"start pose ({start_pose.x}, {start_pose.y}) is outside the terrain "
                             f"{terrain.height_field.bounds_xy_m}")
        ground = float(self._ground_height(xy, terrain)) if terrain is not None else 0.0
        # the home pose's qpos layout is the robot's, the same in every model built from go2.xml
        qpos = home_qpos(self._layout_model, xy=(start_pose.x, start_pose.y), z=ground + start_pose.height_m)
        quat = np.asarray(start_pose.quat_wxyz, dtype=np.float64)
        qpos[3:7] = rotations.normalize(quat)
        return qpos

    # ---------------------------------------------------------------------------------------------- control
    def apply_command(self, names: Sequence[str], q: Sequence[float], dq: Sequence[float], kp: Sequence[float],
                      kd: Sequence[float], tau_ff: Sequence[float]) -> None:
        """Queue a command (takes effect now, or after the sim-to-real latency). Raises CommandError."""
        try:
            targets = validate_command(names, q, dq, kp, kd, tau_ff)
        except CommandError:
            self.rejected_commands += 1
            raise
        latency = self.config.sim2real.action_latency_s if self.config.sim2real.enabled else 0.0
        self._pending.append((self.time_s + latency, targets))
        if latency == 0.0:
            self._activate_due()

    def set_damping(self) -> None:
        """Stale command: zero targets, kd only (config.damping_kd). Pending commands are dropped."""
        self._pending.clear()
        self._active = _damping(self.config.damping_kd)
        self._apply_gains(self._active)

    def _apply_gains(self, targets: JointTargets) -> None:
        self.sim.set_gains(targets.kp[None], targets.kd[None], np.array([0]))

    def _activate_due(self) -> None:
        now = self.time_s
        due = None
        while self._pending and self._pending[0][0] <= now + 1e-12:
            due = self._pending.popleft()[1]
        if due is not None:
            self._active = due
            self._apply_gains(due)

    def step(self, n_steps: int = 1) -> None:
        """Advance n physics steps under the active command."""
        for _ in range(n_steps):
            self._activate_due()
            active = self._active
            self.sim.step(active.q[None], tau_ff=active.tau_ff[None], dq_target=active.dq[None])
            if self.sim.unstable[0]:
                # MuJoCo flagged diverging accelerations: end the episode and restart the state, never crash
                self.sim.set_state(np.array([0]), self._reset_qpos[None])
                self._start_time = self.time_s
                self._status = EpisodeState(Termination.FALL, "MuJoCo reported an unstable simulation; state reset "
                                            "to the start pose", self.episode_time_s, self._distance_to_goal())
            self._touch_groups |= self.sim.forbidden_contact[0]
            self._touch_feet |= self.sim.foot_contact[0]

    # --------------------------------------------------------------------------------------------- readouts
    @property
    def time_s(self) -> float:
        return float(self.sim.time_s[0])

    @property
    def episode_time_s(self) -> float:
        return self.time_s - self._start_time

    @property
    def timestep_s(self) -> float:
        return float(self.sim.model.opt.timestep)

    def sensors(self) -> SensorReading:
        sim = self.sim
        quat = sim.imu_quat_wxyz[0]
        reading = SensorReading(sim.joint_pos[0], sim.joint_vel[0], sim.joint_torque[0], quat, sim.imu_gyro_b[0],
                                sim.imu_accel_b[0])
        s2r = self.config.sim2real
        if not s2r.enabled:
            return reading
        rng = self._rng
        axis_angle = rng.normal(0.0, s2r.quat_noise_rad, size=3)
        angle = float(np.linalg.norm(axis_angle))
        if angle > 0.0:
            delta = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis_angle / angle])
            quat = rotations.quat_multiply(quat, delta)
        return SensorReading(
            reading.joint_pos + rng.normal(0.0, s2r.joint_pos_noise_rad, robot.N_JOINTS),
            reading.joint_vel + rng.normal(0.0, s2r.joint_vel_noise_rad_s, robot.N_JOINTS),
            reading.joint_torque,
            quat / np.linalg.norm(quat),
            reading.imu_gyro_b + rng.normal(0.0, s2r.gyro_noise_rad_s, 3),
            reading.imu_accel_b + rng.normal(0.0, s2r.accel_noise_m_s2, 3),
        )

    def base_state(self) -> dict[str, np.ndarray]:
        """Ground truth (never noisy): pos_w, quat_wxyz, lin_vel_w, lin_vel_b, ang_vel_b."""
        sim = self.sim
        return {"pos_w": sim.base_pos_w[0].copy(), "quat_wxyz": sim.base_quat_wxyz[0].copy(),
                "lin_vel_w": sim.base_lin_vel_w[0].copy(), "lin_vel_b": sim.base_lin_vel_b[0].copy(),
                "ang_vel_b": sim.base_ang_vel_b[0].copy()}

    def heightmaps(self, body_spec: Any, foot_spec: Any) -> tuple[np.ndarray, np.ndarray]:
        """(body, foot) terrain height minus base height on yaw-aligned grids (jumper_sim.heightmap), float32.

        The grids turn with rotations.heading_yaw (the trainer's heading) and the foot grid is centred on the
        designated stance foot (config.termination.stance_leg)."""
        from jumper_sim import heightmap

        sim = self.sim
        yaw = rotations.heading_yaw(sim.base_quat_wxyz)
        base_xy = sim.base_pos_w[:, :2]
        base_z = sim.base_pos_w[:, 2]
        foot_xy = sim.foot_pos_w[:, robot.leg_index(self.config.termination.stance_leg), :2]
        out = []
        for spec, centre in ((body_spec, base_xy), (foot_spec, foot_xy)):
            if self._terrain is None:
                out.append(np.full((1, spec.rows * spec.cols), -base_z[0], dtype=np.float32)[0])
            else:
                out.append(heightmap.sample_grid_relative(self._terrain.height_field, centre, yaw, base_z, spec)[0])
        return out[0], out[1]

    def foot_grid_centre(self) -> tuple[float, float]:
        """Centre of the foot heightmap (the stance foot) in the yaw-aligned base frame: R(-yaw) (foot - base), the
        foot HeightMap message's origin before its grid offset."""
        sim = self.sim
        yaw = float(rotations.heading_yaw(sim.base_quat_wxyz[0]))
        dx, dy = sim.foot_pos_w[0, robot.leg_index(self.config.termination.stance_leg), :2] - sim.base_pos_w[0, :2]
        return (math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy)

    def _distance_to_goal(self) -> float:
        if self._terrain is None:
            return math.nan
        centre = np.asarray(self._terrain.goal.centre_xy_m, dtype=np.float64)
        return float(np.linalg.norm(self.sim.base_pos_w[0, :2] - centre))

    def status(self) -> EpisodeState:
        """Episode status; the first termination latches until reset()."""
        if self._status.done:
            return dataclasses.replace(self._status, distance_to_goal_m=self._distance_to_goal())
        rules = self.config.termination
        sim = self.sim
        pos = sim.base_pos_w[0]
        up_z = float(rotations.quat_rotate(sim.base_quat_wxyz[0], np.array([0.0, 0.0, 1.0]))[2])
        height = float(pos[2] - self._ground_height(pos[:2]))
        termination, reason = Termination.NONE, ""
        may_touch = robot.leg_contact_groups(rules.stance_leg) if rules.stance_leg_may_touch else frozenset()
        touching = [g for g, flag in zip(robot.CONTACT_GROUP_NAMES, self._touch_groups) if flag and g not in may_touch]
        feet = [leg for leg, flag in zip(robot.LEG_NAMES, self._touch_feet) if flag and leg not in rules.allowed_feet]
        if self.episode_time_s < rules.allowed_feet_grace_s:
            feet = []  # still in the grace: the other feet may touch down
        drop = self._start_ground_z - float(pos[2])
        if height < rules.min_base_height_m or up_z < rules.min_up_z:
            termination, reason = Termination.FALL, f"base height {height:.3f} m, up z {up_z:.2f}"
        elif rules.max_drop_below_start_m > 0.0 and drop > rules.max_drop_below_start_m:
            termination, reason = Termination.FALL, f"base {drop:.2f} m below the start ground (in a pit)"
        elif rules.forbidden_contact and (touching or feet):
            termination, reason = Termination.FORBIDDEN_CONTACT, f"ground contact of {', '.join(touching + feet)}"
        elif self._out_of_bounds(pos[:2]):
            termination, reason = Termination.OUT_OF_BOUNDS, f"base at ({pos[0]:.2f}, {pos[1]:.2f})"
        elif self._goal_held(pos[:2]):
            held = f", held {rules.goal_hold_s:g} s" if rules.goal_hold_s > 0.0 else ""
            termination, reason = Termination.GOAL_REACHED, f"base at ({pos[0]:.2f}, {pos[1]:.2f}){held}"
        elif rules.time_out_s > 0.0 and self.episode_time_s >= rules.time_out_s:
            termination, reason = Termination.TIME_OUT, f"{self.episode_time_s:.2f} s"
        self._touch_groups = sim.forbidden_contact[0].copy()
        self._touch_feet = sim.foot_contact[0].copy()
        self._status = EpisodeState(termination, reason, self.episode_time_s, self._distance_to_goal())
        return self._status

    def _goal_held(self, xy: np.ndarray) -> bool:
        """The base is in the goal region, and has been since goal_hold_s ago (as sampled by status())."""
        if self._terrain is None or not bool(self._terrain.goal.contains(xy)):
            self._in_goal_since_s = None
            return False
        if self._in_goal_since_s is None:
            self._in_goal_since_s = self.episode_time_s
        return self.episode_time_s - self._in_goal_since_s >= self.config.termination.goal_hold_s - 1e-9

    def _out_of_bounds(self, xy: np.ndarray) -> bool:
        bounds = self.config.termination.bounds_m
        if bounds > 0.0 and np.any(np.abs(xy - self._start_xy) > bounds):
            return True
        return self._terrain is not None and not bool(self._terrain.height_field.contains(xy))
