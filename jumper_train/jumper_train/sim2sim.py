"""`jumper-train sim2sim`: an exported policy in the deployment's closed loop, without ROS, under command latency.

`jumper-train eval` runs a policy in the trainer's env (4 ms physics, the observation built from the physics state,
actions applied at once). The deployment differs: the controller node's core (jumper_policy.core.ControllerCore:
PASSIVE -> STAND -> POLICY by autostart, supervisor, envelope, staleness checks) drives sim_node's physics
(jumper_sim.physics.RobotSim, config/sim.yaml: 2 ms steps) from sensor messages, and each JointCommand arrives a few
ms after the sensors it was computed from. This harness runs exactly those two cores, configured from
config/controller.yaml (autostart forced on, the given policy) and config/sim.yaml (`sim_node: ros__parameters:`,
the sensor rates and command timeout included), with the latency emulated, so that a policy can be judged before the
ROS loop or a robot. It never imports rclpy.

Event model, at sim time t = k dt before physics step k (dt: sim.physics.timestep_s):
  1. sensors: sim_node publishes after its k-th step when k % every_n == 0 (every_n from the *_rate_hz, rounded to
     whole steps): joint states and IMU (500 Hz), odometry and the body/foot heightmaps (50 Hz, heightmaps only when
     the policy observes a grid: the core ignores the others). They reach the core at once, received at t.
  2. ticks: the controller ticks at phase + n period (period: the policy's contract, phase ~ U[0, period) per
     episode; grid_ticks: phase 0, every tick on a physics step, as lockstep sim_node runs it, so that with 0 ms a
     command acts from the instant of its sensors); a tick at tau in [t, t + dt) sees the sensors of step 1. Its command is sent with a latency
     L_n ~ U[L (1 - jitter), L (1 + jitter)] and arrives at max(tau + L_n, previous arrival): one ordered link, as a
     reliable DDS reader delivers one writer's samples. tick_delay_s > 0: each tick runs late by D_n ~ U[0,
     tick_delay_s), as the ROS loop's controller does on a busy machine (its deadlines stay on the grid, so the next
     tick is not moved): it sees the sensors of its late instant, and its command holds for period + D_{n+1} - D_n
     (`make demo` on the 2 cores: periods 12-28 ms at p1-p99, i.e. ticks up to ~8 ms late). Drawn from their own
     stream: the phase and the latencies of episode i stay those without the delays.
  3. commands that have arrived by t are applied (sim_node applies a JointCommand between two physics steps), so a
     command acts from the first step starting at or after its arrival; a command older than command_timeout_s
     switches the sim to damping, as in sim_node.
  4. one physics step; the episode status is checked every STATUS_CHECK_STEPS steps, as sim_node does.

Outcome of an episode (episode_s of sim time): it fails at a sim termination (fall, forbidden contact, out of
bounds), at a supervisor trip (DAMPING), or when POLICY is never entered; time_in_policy_s is then the time from
entering POLICY to the failure. Success: stage 0 uses eval.py's stage-0 definition (H_hold = 1 and the full
episode run): the handstand is held at every control tick of the episode's last metrics.hold_window_s (5 s): both
rear feet off the ground (no contact in any physics step since the previous tick, as the trainer's foot contact is
any substep of a control step) and the body x axis >= metrics.hold_min_pitch_deg (45) below the horizon; goal
policies on a terrain with a goal: the goal region reached and held for --goal-hold-s, else for the contract's
goal_hold_s (the rule it trained under), else config/sim.yaml's termination.goal_hold_s (the controller goes on
running the policy there, as it does on a robot); velocity stages >= 1: survived, and no foot but the
stance foot on the ground at any tick after the trainer's monopedal grace (non_stance_foot_contact grace_steps,
counted from entering POLICY). Episode i of a sweep uses seed
seed + i at every latency (phase, latency draws and the sim's reset), so the rows compare the same episodes.
"""
from __future__ import annotations

import dataclasses
import json
import math
import pathlib
import statistics
from typing import Any, Callable, Sequence

import numpy as np
import yaml

from jumper_policy.config import load_config
from jumper_policy.core import HEIGHTMAP_REGION_IDS, ControllerCore, TickResult
from jumper_policy.modes import Mode
from jumper_sim import robot, rotations
from jumper_sim.config import SimNodeConfig, from_mapping
from jumper_sim.physics import CommandError, RobotSim, Termination

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
CONTROLLER_YAML = REPO_ROOT / "config" / "controller.yaml"
SIM_YAML = REPO_ROOT / "config" / "sim.yaml"
STATUS_CHECK_STEPS = 10  # sim_node (node.py) evaluates the episode status every 10 physics steps
REAR_FEET = tuple(robot.leg_index(leg) for leg in ("RR", "RL"))
FAILURES = (Termination.FALL, Termination.FORBIDDEN_CONTACT, Termination.OUT_OF_BOUNDS)
CONTROLLER_DAMPING = "CONTROLLER_DAMPING"  # outcome.termination when the supervisor tripped
NO_POLICY = "NO_POLICY"  # outcome.termination when autostart never reached POLICY
_EPS = 1e-9  # s: tolerance of the event times (multiples of dt in floating point)
TICK_DELAY_STREAM = 7  # the tick delays' random stream: np.random.default_rng([seed, TICK_DELAY_STREAM])


@dataclasses.dataclass(frozen=True)
class Sim2SimConfig:
    """episode_s: sim time per episode (STAND included); jitter: latency spread, a fraction of the latency.
    physics_dt_s / terrain / level: None takes config/sim.yaml's."""

    episode_s: float = 12.0
    jitter: float = 0.5
    physics_dt_s: float | None = None
    terrain: str | None = None
    cmd_vel: tuple[float, float, float] = (0.0, 0.0, 0.0)  # velocity policies: vx, vy (m/s), wz (rad/s) on /cmd_vel
    grid_ticks: bool = False  # True: ticks on the physics grid (phase 0) instead of a random phase per episode
    tick_delay_s: float = 0.0  # > 0: each tick late by U[0, tick_delay_s) (the ROS loop's scheduling), < the period
    level: int | None = None
    # True: RobotSim's sim-to-real emulation (config/sim.yaml sim.sim2real: sensor noise, its own action latency on
    # top of the emulated link's, per-episode domain randomisation), the harder test before a robot
    sim2real: bool = False
    goal_hold_s: float | None = None  # None: the contract's goal_hold_s where > 0, else config/sim.yaml's
    controller_config_path: pathlib.Path = CONTROLLER_YAML
    sim_config_path: pathlib.Path = SIM_YAML

    def __post_init__(self) -> None:
        if not (math.isfinite(self.episode_s) and self.episode_s > 0.0):
            raise ValueError(f"episode length must be > 0 s, got {self.episode_s}")
        if not 0.0 <= self.jitter <= 1.0:
            raise ValueError(f"--jitter must be in [0, 1], got {self.jitter}")
        if self.physics_dt_s is not None and not 0.0 < self.physics_dt_s <= 0.02:
            raise ValueError(f"--physics-dt-s must be in (0, 0.02], got {self.physics_dt_s}")
        if self.level is not None and self.level < 0:
            raise ValueError(f"--level must be >= 0, got {self.level}")
        if self.goal_hold_s is not None and not (math.isfinite(self.goal_hold_s) and self.goal_hold_s >= 0.0):
            raise ValueError(f"--goal-hold-s must be >= 0, got {self.goal_hold_s}")
        if not (math.isfinite(self.tick_delay_s) and self.tick_delay_s >= 0.0):
            raise ValueError(f"--tick-delay-ms must be >= 0, got {self.tick_delay_s * 1e3:g}")


@dataclasses.dataclass(frozen=True)
class EpisodeOutcome:
    """One episode. Times are sim seconds since the episode's reset."""

    seed: int
    latency_s: float
    phase_s: float  # first controller tick
    modes: tuple[str, ...]  # the controller's modes in the order entered, e.g. (PASSIVE, STAND, POLICY)
    policy_start_s: float | None  # when POLICY was entered (None: never)
    survived: bool
    termination: str  # "" when survived, else a jumper_sim Termination name, CONTROLLER_DAMPING or NO_POLICY
    reason: str
    end_s: float
    time_in_policy_s: float | None  # end_s - policy_start_s
    success: bool
    commands_sent: int
    commands_applied: int
    mean_latency_s: float  # drawn latencies (before the ordering and the step quantisation)
    final_pitch_deg: float  # body x axis below the horizon (90: nose straight down, the handstand)
    hold_ticks: int | None  # stage 0: ticks in the last hold window ...
    hold_ok_ticks: int | None  # ... and those with the handstand held
    handstand_held: bool | None  # stage 0: hold_ok_ticks == hold_ticks > 0 (and survived)
    mono_ticks: int | None = None  # stages >= 1: ticks after the monopedal grace (counted from entering POLICY) ...
    mono_violation_ticks: int | None = None  # ... and those with a foot but the stance foot on the ground
    # base displacement from POLICY entry to the end along the heading the robot had at POLICY entry (m): what a
    # straight velocity command made good (None: POLICY never entered)
    progress_m: float | None = None


@dataclasses.dataclass(frozen=True)
class LatencyRow:
    latency_ms: float
    episodes: int
    survived_pct: float
    success_pct: float
    median_fall_s: float | None  # median time_in_policy_s over the failed episodes that entered POLICY
    failures: dict[str, int]  # termination -> episodes
    median_progress_m: float | None = None  # median progress_m over the episodes that entered POLICY


def parse_latency_ms(text: str) -> tuple[float, ...]:
    """'0,3,6' -> (0.0, 3.0, 6.0) ms; ValueError naming the bad item."""
    items = [item.strip() for item in str(text).split(",")]
    if not text or any(not item for item in items):
        raise ValueError(f"--latency-ms: expected comma-separated milliseconds such as 0,3,6, got {text!r}")
    values = []
    for item in items:
        try:
            value = float(item)
        except ValueError:
            raise ValueError(f"--latency-ms: {item!r} is not a number (in {text!r})") from None
        if not (math.isfinite(value) and 0.0 <= value <= 1000.0):
            raise ValueError(f"--latency-ms: {item!r} must be in [0, 1000] ms")
        values.append(value)
    return tuple(values)


def load_sim_node_config(path: pathlib.Path, physics_dt_s: float | None = None, terrain: str | None = None,
                         level: int | None = None) -> SimNodeConfig:
    """sim_node's parameters from its ROS parameter file (what `--params-file config/sim.yaml` gives the node).

    A physics step longer than a sensor period publishes that sensor every step (sim_node refuses such rates)."""
    path = pathlib.Path(path)
    try:
        params = yaml.safe_load(path.read_text())["sim_node"]["ros__parameters"]
    except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
        raise ValueError(f"cannot read sim_node parameters from {path}: {type(exc).__name__}: {exc}") from None
    cfg = from_mapping(SimNodeConfig, params)
    if physics_dt_s is not None:
        physics = dataclasses.replace(cfg.sim.physics, timestep_s=physics_dt_s)
        rate = 1.0 / physics_dt_s
        rates = {f"{name}_rate_hz": min(getattr(cfg, f"{name}_rate_hz"), rate)
                 for name in ("joint_state", "imu", "heightmap", "odom", "clock", "episode_status")}
        cfg = dataclasses.replace(cfg, sim=dataclasses.replace(cfg.sim, physics=physics), **rates)
    if terrain is not None:
        cfg = dataclasses.replace(cfg, terrain=terrain, level=0 if level is None else level)
    elif level is not None:
        cfg = dataclasses.replace(cfg, level=level)
    return cfg


def body_pitch_deg(quat_wxyz: np.ndarray) -> float:
    """Angle of the body x axis below the horizon (deg): 0 standing, 90 nose straight down."""
    x_z = float(rotations.quat_rotate(np.asarray(quat_wxyz, dtype=np.float64), np.array([1.0, 0.0, 0.0]))[2])
    return math.degrees(math.asin(max(-1.0, min(1.0, -x_z))))


def handstand_sample(quat_wxyz: np.ndarray, foot_touched: np.ndarray, min_pitch_deg: float) -> bool:
    """eval.py's stage-0 per-step test: both rear feet off the ground and the body x >= min_pitch_deg down."""
    return body_pitch_deg(quat_wxyz) >= min_pitch_deg and not bool(np.any(foot_touched[list(REAR_FEET)]))


class _CommandLink:
    """Commands in flight: sent at tau with a drawn latency, delivered in order."""

    def __init__(self, latency_s: float, jitter: float, rng: np.random.Generator) -> None:
        self.low, self.high = latency_s * (1.0 - jitter), latency_s * (1.0 + jitter)
        self.rng = rng
        self.queue: list[tuple[float, Any]] = []
        self.last_arrival = -math.inf
        self.drawn: list[float] = []

    def send(self, tau_s: float, command: Any) -> None:
        latency = float(self.rng.uniform(self.low, self.high)) if self.high > 0.0 else 0.0
        self.drawn.append(latency)
        self.last_arrival = max(tau_s + latency, self.last_arrival)
        self.queue.append((self.last_arrival, command))

    def arrived(self, t_s: float) -> list[Any]:
        n = 0
        while n < len(self.queue) and self.queue[n][0] <= t_s + _EPS:
            n += 1
        out, self.queue = [c for _, c in self.queue[:n]], self.queue[n:]
        return out


class Sim2Sim:
    """The two cores of the deployment for one policy; run_episode() as often as wanted (the sim is reused)."""

    def __init__(self, policy_path: str | pathlib.Path, config: Sim2SimConfig = Sim2SimConfig()) -> None:
        from jumper_sim import heightmap, terrain

        self.config = config
        self.policy_path = pathlib.Path(policy_path)
        if not self.policy_path.is_file():
            raise FileNotFoundError(f"policy {self.policy_path} not found")
        controller = load_config(config.controller_config_path)
        self.controller_config = dataclasses.replace(controller, autostart=True, policy_path=str(self.policy_path))
        probe = self.new_core()
        if probe.policy_problems:
            raise ValueError("policy refused by the controller: " + " | ".join(probe.policy_problems))
        self.contract = probe.contract
        if config.tick_delay_s >= self.contract.control_period_s:
            raise ValueError(f"--tick-delay-ms {config.tick_delay_s * 1e3:g} must be below the policy's control period "
                             f"({self.contract.control_period_s * 1e3:g} ms): the ticks would leave their order")
        self.needed = tuple(probe.needed)
        self._observes_heightmaps = bool({"height_body", "height_foot"} & set(self.needed))
        self.node_config = load_sim_node_config(config.sim_config_path, config.physics_dt_s, config.terrain,
                                                config.level)
        if config.sim2real:
            s2r = dataclasses.replace(self.node_config.sim.sim2real, enabled=True)
            self.node_config = dataclasses.replace(self.node_config,
                                                   sim=dataclasses.replace(self.node_config.sim, sim2real=s2r))
        # judge its episodes by the rules it trained under (its contract): the contact rule, and the goal hold
        # (--goal-hold-s over the contract's, the contract's over sim.yaml's)
        rules = {}
        if self.contract.stance_leg_may_touch:
            rules["stance_leg_may_touch"] = True
        hold = config.goal_hold_s if config.goal_hold_s is not None else (self.contract.goal_hold_s or None)
        if hold is not None:
            rules["goal_hold_s"] = hold
        if rules:
            termination = dataclasses.replace(self.node_config.sim.termination, **rules)
            self.node_config = dataclasses.replace(self.node_config, sim=dataclasses.replace(
                self.node_config.sim, termination=termination))
        node = self.node_config
        self.heightmap_config = heightmap.load_heightmap_config(node.heightmap_config_path or None)
        # sim.yaml's "" = the course file of the policy's stage (stage 3: its 4 m start platforms), as `make demo`
        terrain_config = terrain.load_terrain_config(node.terrain_config_path
                                                     or terrain.course_config_path(self.contract.stage))
        self.sim = RobotSim(node.sim, terrain_config, kind=node.terrain, level=node.level, seed=node.seed)
        self.dt_s = self.sim.timestep_s
        self.every = {name: node.every_n_steps(getattr(node, f"{name}_rate_hz"))
                      for name in ("joint_state", "imu", "heightmap", "odom")}
        self.metrics = None
        self.monopedal: tuple[int, float] | None = None  # (stance foot index, grace s after entering POLICY)
        from .config import load_train_config
        from .env import mc_grace
        from .eval import CONFIG_DIR

        stage_env = load_train_config(CONFIG_DIR / f"stage{self.contract.stage}.yaml").env
        if self.contract.stage == 0:
            self.metrics = stage_env.metrics
        else:
            # the trainer's monopedal rule: any foot but the stance foot touching after the grace ends the episode;
            # the grace counts from the standing start there, from entering POLICY (the STAND end pose) here
            self.monopedal = (robot.leg_index(self.contract.stance_leg),
                              mc_grace(stage_env) * self.contract.control_period_s)

    def new_core(self) -> ControllerCore:
        """A fresh controller, as `ros2 run jumper_policy controller` starts one."""
        return ControllerCore(self.controller_config, self.policy_path)

    # ------------------------------------------------------------------------------------------------- sensors
    def _publish_sensors(self, core: ControllerCore, k: int, t: float) -> None:
        """What sim_node publishes after its k-th physics step, delivered to the core as the node does."""
        sim = self.sim
        if k % self.every["joint_state"] == 0 or k % self.every["imu"] == 0:
            reading = sim.sensors()
            if k % self.every["joint_state"] == 0:
                core.on_joint_state(robot.JOINT_NAMES, reading.joint_pos, reading.joint_vel, t)
            if k % self.every["imu"] == 0:
                w, x, y, z = reading.imu_quat_wxyz
                core.on_imu((x, y, z, w), reading.imu_gyro_b, t)
        if k % self.every["odom"] == 0:
            base = sim.base_state()
            w, x, y, z = base["quat_wxyz"]
            core.on_odom(base["pos_w"], (x, y, z, w), base["lin_vel_b"], t)
        if k % self.every["heightmap"] == 0 and self._observes_heightmaps:
            self._publish_heightmaps(core, t)

    def _publish_heightmaps(self, core: ControllerCore, t: float) -> None:
        specs = self.heightmap_config
        body, foot = self.sim.heightmaps(specs.body, specs.foot)
        foot_centre = self.sim.foot_grid_centre()  # as sim_node's message origin
        for region, spec, values, centre in (("height_body", specs.body, body, (0.0, 0.0)),
                                             ("height_foot", specs.foot, foot, foot_centre)):
            origin = (centre[0] + spec.offset_x_m, centre[1] + spec.offset_y_m)
            core.on_heightmap(region, spec.rows, spec.cols, spec.resolution_m, origin,
                              np.asarray(values, dtype=np.float32), t, region_id=HEIGHTMAP_REGION_IDS[region])

    def _apply(self, command) -> bool:
        try:
            self.sim.apply_command(self.controller_config.robot.joint_names, command.position, command.velocity,
                                   command.kp, command.kd, command.effort)
        except CommandError:
            return False  # sim_node keeps the previous command (RobotSim counts the rejection)
        return True

    # ------------------------------------------------------------------------------------------------- episode
    def run_episode(self, seed: int, latency_s: float) -> EpisodeOutcome:
        cfg, node, sim, dt = self.config, self.node_config, self.sim, self.dt_s
        rng = np.random.default_rng(seed)
        sim.reset(node.terrain, node.level, seed)
        core = self.new_core()
        if self.contract.command_type == "velocity" and any(cfg.cmd_vel):
            refused = core.on_cmd_vel(*cfg.cmd_vel)
            if refused:
                raise ValueError(f"--cmd-vel {list(cfg.cmd_vel)}: {refused}")
        if self.contract.command_type == "goal" and sim.terrain is not None:
            core.on_goal(*(float(v) for v in sim.terrain.goal.centre_xy_m))  # what a user sends on /goal_pose
        period = core.control_period_s
        phase = float(rng.uniform(0.0, period))  # drawn either way: episode i keeps its other draws
        if cfg.grid_ticks:
            phase = 0.0
        link = _CommandLink(latency_s, cfg.jitter, rng)
        delays = np.random.default_rng([seed, TICK_DELAY_STREAM])
        delay = float(delays.uniform(0.0, cfg.tick_delay_s)) if cfg.tick_delay_s > 0.0 else 0.0
        tracker = _EpisodeTracker(self.metrics, cfg.episode_s, core.modes.mode, self.monopedal)
        n_steps = int(round(cfg.episode_s / dt))
        n_ticks, last_command_s, damping, applied = 0, None, False, 0
        foot_touched = np.zeros(len(robot.LEG_NAMES), dtype=bool)
        state, end_s = sim.status(), n_steps * dt
        for k in range(n_steps):
            t = k * dt
            if k > 0:
                self._publish_sensors(core, k, t)
            while (tau := phase + n_ticks * period + delay) < t + dt - _EPS and not tracker.stopped:
                result = core.tick(tau)
                tracker.on_tick(tau, result, sim.sim.base_quat_wxyz[0], foot_touched, sim.sim.base_pos_w[0, :2])
                foot_touched[:] = False
                if result.command is not None:
                    link.send(tau, result.command)
                n_ticks += 1
                if cfg.tick_delay_s > 0.0:
                    delay = float(delays.uniform(0.0, cfg.tick_delay_s))
            if tracker.stopped:
                end_s = tracker.stop_s
                break
            for command in link.arrived(t):
                if self._apply(command):
                    applied, last_command_s, damping = applied + 1, t, False
            if not damping and last_command_s is not None and t - last_command_s > node.command_timeout_s:
                sim.set_damping()
                damping = True
            sim.step()
            foot_touched |= sim.sim.foot_contact[0]
            if (k + 1) % STATUS_CHECK_STEPS == 0 or k + 1 == n_steps:
                state = sim.status()
                if state.done:
                    end_s = (k + 1) * dt
                    break
        return tracker.outcome(seed, latency_s, phase, state, end_s, link, applied,
                               body_pitch_deg(sim.sim.base_quat_wxyz[0]), self.contract.command_type)

    def sweep(self, latencies_ms: Sequence[float], episodes: int, seed: int = 0,
              progress: bool = True) -> list[tuple[LatencyRow, list[EpisodeOutcome]]]:
        if episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {episodes}")
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(latencies_ms) * episodes, desc="sim2sim", dynamic_ncols=True)
        out = []
        try:
            for latency_ms in latencies_ms:
                outcomes = []
                for i in range(episodes):
                    outcomes.append(self.run_episode(seed + i, latency_ms * 1e-3))
                    if bar is not None:
                        bar.update(1)
                        bar.set_postfix({"latency_ms": f"{latency_ms:g}",
                                         "up": f"{sum(o.survived for o in outcomes)}/{len(outcomes)}"}, refresh=False)
                out.append((summarise(latency_ms, outcomes), outcomes))
        finally:
            if bar is not None:
                bar.close()
        return out


class _EpisodeTracker:
    """Modes, the POLICY entry, supervisor trips and the stage-0 hold samples of one episode, tick by tick."""

    def __init__(self, metrics: Any, episode_s: float, initial_mode: Mode,
                 monopedal: tuple[int, float] | None = None) -> None:
        self.metrics = metrics
        self.monopedal = monopedal
        self.mono_ticks = self.mono_violation_ticks = 0
        self.hold_from_s = None if metrics is None else episode_s - metrics.hold_window_s
        self.modes: list[str] = [initial_mode.name]
        self.policy_start_s: float | None = None
        self.trip = ""
        self.stopped = False
        self.stop_s = math.nan
        self.hold_ticks = self.hold_ok_ticks = 0
        self.start_xy: np.ndarray | None = None  # base xy and heading direction at POLICY entry, last base xy
        self.start_dir = np.zeros(2)
        self.last_xy: np.ndarray | None = None

    def on_tick(self, tau_s: float, result: TickResult, quat_wxyz: np.ndarray, foot_touched: np.ndarray,
                base_xy: np.ndarray | None = None) -> None:
        mode = result.mode
        if self.modes[-1] != mode.name:
            self.modes.append(mode.name)
        if mode == Mode.POLICY and self.policy_start_s is None:
            self.policy_start_s = tau_s
            if base_xy is not None:
                yaw = float(rotations.heading_yaw(np.asarray(quat_wxyz)[None])[0])
                self.start_xy, self.start_dir = np.array(base_xy, dtype=float), np.array([math.cos(yaw), math.sin(yaw)])
        if base_xy is not None:
            self.last_xy = np.array(base_xy, dtype=float)
        if mode == Mode.DAMPING:  # a supervisor trip: the controller now only damps, the run is lost
            self.trip = str(result.trip) if result.trip is not None else "controller in DAMPING"
            self.stopped, self.stop_s = True, tau_s
        if (self.monopedal is not None and self.policy_start_s is not None
                and tau_s > self.policy_start_s + self.monopedal[1] + _EPS):
            others = np.delete(foot_touched, self.monopedal[0])
            self.mono_ticks += 1
            self.mono_violation_ticks += bool(others.any())
        if self.hold_from_s is not None and tau_s > self.hold_from_s + _EPS:
            self.hold_ticks += 1
            self.hold_ok_ticks += handstand_sample(quat_wxyz, foot_touched, self.metrics.hold_min_pitch_deg)

    def outcome(self, seed: int, latency_s: float, phase_s: float, state, end_s: float, link: _CommandLink,
                applied: int, final_pitch_deg: float, command_type: str) -> EpisodeOutcome:
        if self.stopped:
            termination, reason = CONTROLLER_DAMPING, self.trip
        elif state.done and state.termination in FAILURES:
            termination, reason = state.termination.name, state.reason
        elif self.policy_start_s is None:
            termination, reason = NO_POLICY, f"POLICY not entered in {end_s:.2f} s (modes {', '.join(self.modes)})"
        else:
            termination, reason = "", state.reason if state.done else ""
        survived = termination == ""
        held = None
        if self.metrics is not None:
            held = survived and self.hold_ticks > 0 and self.hold_ok_ticks == self.hold_ticks
            success = held
        elif command_type == "goal" and state.termination == Termination.GOAL_REACHED:
            success = True
        else:
            success = survived and command_type != "goal"
            if self.monopedal is not None:  # stages >= 1: on the stance foot alone after the grace
                success = success and self.mono_ticks > 0 and self.mono_violation_ticks == 0
        return EpisodeOutcome(
            seed=seed, latency_s=latency_s, phase_s=phase_s, modes=tuple(self.modes),
            policy_start_s=self.policy_start_s, survived=survived, termination=termination, reason=reason,
            end_s=end_s, time_in_policy_s=None if self.policy_start_s is None else end_s - self.policy_start_s,
            success=bool(success), commands_sent=len(link.drawn), commands_applied=applied,
            mean_latency_s=float(np.mean(link.drawn)) if link.drawn else 0.0, final_pitch_deg=final_pitch_deg,
            hold_ticks=None if self.metrics is None else self.hold_ticks,
            hold_ok_ticks=None if self.metrics is None else self.hold_ok_ticks, handstand_held=held,
            mono_ticks=None if self.monopedal is None else self.mono_ticks,
            mono_violation_ticks=None if self.monopedal is None else self.mono_violation_ticks,
            progress_m=(None if self.start_xy is None or self.last_xy is None
                        else float((self.last_xy - self.start_xy) @ self.start_dir)))


def summarise(latency_ms: float, outcomes: Sequence[EpisodeOutcome]) -> LatencyRow:
    n = len(outcomes)
    falls = [o.time_in_policy_s for o in outcomes if not o.survived and o.time_in_policy_s is not None]
    failures: dict[str, int] = {}
    for o in outcomes:
        if not o.survived:
            failures[o.termination] = failures.get(o.termination, 0) + 1
    progress = [o.progress_m for o in outcomes if o.progress_m is not None]
    return LatencyRow(latency_ms=float(latency_ms), episodes=n,
                      survived_pct=100.0 * sum(o.survived for o in outcomes) / n,
                      success_pct=100.0 * sum(o.success for o in outcomes) / n,
                      median_fall_s=statistics.median(falls) if falls else None,
                      failures=dict(sorted(failures.items())),
                      median_progress_m=statistics.median(progress) if progress else None)


def _sim2real_words(s2r: Any) -> str:
    r = s2r.randomization
    return (f"sim2real on (sensor noise, +{s2r.action_latency_s * 1e3:g} ms action latency, friction "
            f"{r.friction[0]:g}-{r.friction[1]:g}, base CoM +-{r.base_com_offset_m * 100:g} cm, base mass "
            f"+-{r.base_mass_offset_kg:g} kg per episode)")


def table(harness: Sim2Sim, rows: Sequence[LatencyRow], seed: int) -> str:
    cfg, node = harness.config, harness.node_config
    if harness.contract.stage == 0:
        success = "handstand held (eval.py stage 0)"
    elif harness.contract.command_type == "goal":
        hold = node.sim.termination.goal_hold_s
        success = ("success: the goal region reached within the episode"
                   + (f" and held {hold:g} s" if hold > 0.0 else ""))
    else:
        success = "success: survived on the stance foot alone after the trainer's grace (counted from POLICY)"
    head = (f"sim2sim of `{harness.policy_path}` (stage {harness.contract.stage}): ControllerCore -> RobotSim, "
            f"{harness.dt_s * 1e3:g} ms physics, {node.terrain} level {node.level}, {cfg.episode_s:g} s episodes "
            f"(STAND included), latency jitter +-{cfg.jitter * 100:.0f} %, "
            f"{'ticks on the physics grid' if cfg.grid_ticks else 'random tick phase'}, "
            f"{f'ticks late by U[0, {cfg.tick_delay_s * 1e3:g}) ms, ' if cfg.tick_delay_s > 0.0 else ''}"
            f"{_sim2real_words(node.sim.sim2real) if cfg.sim2real else 'no sensor noise or randomisation'}, "
            f"seeds {seed}..; {success}\n\n"
            "| latency ms | episodes | survived | success | median time to fall in POLICY (s) | failures "
            "| median made good in POLICY (m) |\n"
            "|---|---|---|---|---|---|---|\n")
    lines = []
    for r in rows:
        fall = "-" if r.median_fall_s is None else f"{r.median_fall_s:.2f}"
        failures = ", ".join(f"{k} {v}" for k, v in r.failures.items()) or "-"
        made_good = "-" if r.median_progress_m is None else f"{r.median_progress_m:.2f}"
        lines.append(f"| {r.latency_ms:g} | {r.episodes} | {r.survived_pct:.0f}% | {r.success_pct:.0f}% | {fall} "
                     f"| {failures} | {made_good} |")
    return head + "\n".join(lines) + "\n"


def write_json(path: str | pathlib.Path, harness: Sim2Sim, results, seed: int) -> pathlib.Path:
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cfg = harness.config
    doc = {"policy": str(harness.policy_path), "stage": harness.contract.stage, "seed": seed,
           "physics_dt_s": harness.dt_s, "terrain": harness.node_config.terrain, "level": harness.node_config.level,
           "episode_s": cfg.episode_s, "jitter": cfg.jitter, "tick_delay_s": cfg.tick_delay_s,
           "goal_hold_s": harness.node_config.sim.termination.goal_hold_s,
           "rows": [dataclasses.asdict(row) for row, _ in results],
           "episodes": [dataclasses.asdict(o) for _, outcomes in results for o in outcomes]}
    path.write_text(json.dumps(doc, indent=1))
    return path


def comparison(rows_by_policy: Sequence[tuple[str, Sequence[LatencyRow]]]) -> str:
    """One line per policy: its success at each latency and the worst of them (for picking a snapshot)."""
    latencies = [r.latency_ms for r in rows_by_policy[0][1]]
    head = ("| policy | " + " | ".join(f"success @ {v:g} ms" for v in latencies) + " | worst |\n"
            + "|---|" + "---|" * (len(latencies) + 1) + "\n")
    lines = []
    for policy, rows in rows_by_policy:
        worst = min(r.success_pct for r in rows)
        lines.append(f"| `{policy}` | " + " | ".join(f"{r.success_pct:.0f}%" for r in rows) + f" | {worst:.0f}% |")
    return head + "\n".join(lines) + "\n"


def run_cli(policy: str | Sequence[str], latency_ms: str, episodes: int, seed: int, config: Sim2SimConfig,
            json_path: str | None, progress: bool, echo: Callable[[str], None] = print) -> int:
    """`jumper-train sim2sim`: ValueError / FileNotFoundError for bad inputs (the CLI prints one line, exit 2).
    Several policies (e.g. a run's snapshots) are run one after another on the same seeds, then compared; their
    JSON files are <json stem>_<policy stem>.json."""
    policies = [policy] if isinstance(policy, (str, pathlib.Path)) else list(policy)
    latencies = parse_latency_ms(latency_ms)
    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    if seed < 0:
        raise ValueError(f"--seed must be >= 0, got {seed}")
    missing = [str(p) for p in policies if not pathlib.Path(p).is_file()]
    if missing:
        raise FileNotFoundError(f"policy not found: {', '.join(missing)}")
    compared = []
    for path in policies:
        harness = Sim2Sim(path, config)
        results = harness.sweep(latencies, episodes, seed=seed, progress=progress)
        rows = [row for row, _ in results]
        echo(table(harness, rows, seed))
        compared.append((str(path), rows))
        if json_path:
            out = pathlib.Path(json_path)
            if len(policies) > 1:
                out = out.with_name(f"{out.stem}_{pathlib.Path(path).stem}{out.suffix or '.json'}")
            echo(f"wrote {write_json(out, harness, results, seed)}")
    if len(policies) > 1:
        echo(comparison(compared))
    return 0
