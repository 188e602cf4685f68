"""The controller's logic without ROS: latest sensor data in, one joint command per tick out.

The node converts messages to the plain values these methods take and publishes what tick() returns; everything
that decides something (modes, safety, observations, inference) happens here so it is testable without DDS.
Not thread-safe by itself: the node serialises calls with one lock.
"""

from __future__ import annotations

import math
import pathlib
import re
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from jumper_policy.config import ControllerConfig
from jumper_policy.contract import PolicyContract
from jumper_policy.inputs import InputRejected, JointStateMapper, finite_vector, heightmap_values, imu_quaternion_wxyz
from jumper_policy.modes import Mode, ModeMachine, Transition
from jumper_policy.observations import ActionMap, ObservationBuilder, ObservationInputs, projected_gravity_one
from jumper_policy.onnx_runner import OnnxPolicy, PolicyLoadError
from jumper_policy.supervisor import JointLimits, Supervisor, Trip

SHIPPED_STAGE = 3
HEIGHTMAP_REGION_IDS = {"height_body": 0, "height_foot": 1}  # jumper_msgs/HeightMap REGION_BODY, REGION_FOOT


def find_default_policy(roots: Sequence[pathlib.Path]) -> pathlib.Path | None:
    """The shipped stage-3 policy, else the highest stage found: <root>/stageN/policy.onnx, first root first."""
    for root in roots:
        found = {}
        for path in pathlib.Path(root).glob("stage*/policy.onnx"):
            m = re.fullmatch(r"stage(\d+)", path.parent.name)
            if m:
                found[int(m.group(1))] = path
        if found:
            return found.get(SHIPPED_STAGE, found[max(found)])
    return None


def expected_from_config(config: ControllerConfig) -> dict:
    """What the controller can hold a policy's contract to (see contract.validate)."""
    expected = {
        "joint_names": config.robot.joint_names,
        "stance_leg": config.stance_leg,
        "joint_lower_rad": config.robot.joint_lower_rad,
        "joint_upper_rad": config.robot.joint_upper_rad,
    }
    if config.control_period_s > 0.0:
        expected["control_period_s"] = config.control_period_s
    if config.expected_stage >= 0:
        expected["stage"] = config.expected_stage
    if config.expected_command_type:
        expected["command_type"] = config.expected_command_type
    return expected


def heading_yaw(quat_wxyz) -> float:
    """The heading of the yaw-aligned frame (goal_b, heightmaps), the same definition as the simulator and trainer.

    atan2 of the world-xy projection of (body x + body z): the usual yaw when standing, and still defined through a
    nose-down handstand, where body x points at the ground and its projection vanishes.
    """
    w, x, y, z = (float(v) for v in quat_wxyz)
    dx = 1.0 - 2.0 * (y * y + z * z) + 2.0 * (x * z + w * y)  # R[0, 0] + R[0, 2]
    dy = 2.0 * (x * y + w * z) + 2.0 * (y * z - w * x)  # R[1, 0] + R[1, 2]
    return math.atan2(dy, dx)


def goal_in_yaw_frame(goal_xy_w: np.ndarray, base_xy_w: np.ndarray, base_quat_wxyz: np.ndarray) -> np.ndarray:
    """[dx, dy, distance]: the goal relative to the base, rotated into the heading frame (see heading_yaw)."""
    yaw = heading_yaw(base_quat_wxyz)
    d = np.asarray(goal_xy_w, dtype=np.float64) - np.asarray(base_xy_w, dtype=np.float64)
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = c * d[0] + s * d[1], -s * d[0] + c * d[1]
    return np.array([dx, dy, math.hypot(dx, dy)])


@dataclass
class Command:
    position: np.ndarray
    velocity: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    effort: np.ndarray


@dataclass
class TickResult:
    command: Command | None  # None: nothing to send (PASSIVE before the first joint state)
    mode: Mode
    compute_s: float
    trip: Trip | None = None
    transitions: list[str] = field(default_factory=list)
    refusal: str = ""  # why autostart could not enter POLICY this tick


@dataclass
class _Latest:
    rx_s: dict = field(default_factory=dict)  # source -> receipt time on the controller's clock
    joint_pos: np.ndarray | None = None
    joint_vel: np.ndarray | None = None
    quat_wxyz: np.ndarray | None = None
    ang_vel_b: np.ndarray | None = None
    height_body: np.ndarray | None = None
    height_foot: np.ndarray | None = None
    base_height_map_m: float | None = None  # base height above the terrain from the body heightmap
    base_pos_w: np.ndarray | None = None
    base_quat_odom: np.ndarray | None = None
    lin_vel_b: np.ndarray | None = None
    velocity_command: np.ndarray = field(default_factory=lambda: np.zeros(3))
    goal_xy_w: np.ndarray | None = None
    episode_index: int | None = None


class ControllerCore:
    def __init__(self, config: ControllerConfig, policy_path: str | pathlib.Path | None) -> None:
        self.config = config
        r = config.robot
        self.supervisor = Supervisor(
            config.supervisor, JointLimits(r.joint_names, r.joint_lower_rad, r.joint_upper_rad, r.torque_limits_nm)
        )
        self.modes = ModeMachine(r.default_joint_pos, config.stand_duration_s)
        self.mapper = JointStateMapper(r.joint_names)
        self.n_joints = len(r.joint_names)
        self.latest = _Latest()
        self.rejected: dict[str, int] = {}
        self.last_rejection = ""
        self.action_clip_ticks = 0
        self.cmd_vel_clipped = 0  # /cmd_vel messages moved into the policy's training range
        self.last_cmd_vel_clip = ""
        self.policy: OnnxPolicy | None = None
        self.policy_problems: list[str] = []
        self.needed = ["joint_states", "imu"]  # inputs the policy reads; heightmaps and odometry added per contract
        self._last_now = float("-inf")
        self._episode_rx_s: float | None = None  # when the current episode index arrived (controller clock)
        self._episode_start_stamp_s: float | None = None  # the simulator's reset time in its own stamps (sim time)
        self._held_heading: float | None = None  # rad, the heading a wz = 0 command holds (contract heading_control)
        self.policy_path = None if policy_path is None else pathlib.Path(policy_path)
        self._load_policy()

    # -- policy --------------------------------------------------------------------------------------------------
    def _load_policy(self) -> None:
        if self.policy_path is None:
            self.policy_problems = ["no policy file given and none found under models/policies/"]
            return
        try:
            self.policy = OnnxPolicy(self.policy_path, expected_from_config(self.config))
        except PolicyLoadError as exc:
            self.policy_problems = [f"{self.policy_path}: {p}" for p in exc.problems]
            return
        c = self.policy.contract
        self.builder = ObservationBuilder.from_contract(c)
        self.history = self.builder.make_history(1)
        names = {t.name for t in c.observation_terms}
        self.needed = ["joint_states", "imu"]
        self.needed += [n for n in ("height_body", "height_foot") if n in names]
        if names & {"base_lin_vel", "goal_command"}:
            self.needed.append("odom")
        self.last_action = np.zeros(c.n_joints)
        self.action_map = ActionMap(c)
        self._policy_kp = np.asarray(c.kp, dtype=np.float64)
        self._policy_kd = np.asarray(c.kd, dtype=np.float64)

    @property
    def contract(self) -> PolicyContract | None:
        return None if self.policy is None else self.policy.contract

    @property
    def control_period_s(self) -> float:
        if self.policy is not None:
            return self.policy.contract.control_period_s
        return self.config.control_period_s if self.config.control_period_s > 0.0 else 0.02

    # -- sensor input ----------------------------------------------------------------------------------------------
    def _reject(self, source: str, exc: InputRejected) -> str:
        self.rejected[source] = self.rejected.get(source, 0) + 1
        self.last_rejection = f"{source}: {exc}"
        return self.last_rejection

    def _before_episode(self, stamp_s: float | None) -> bool:
        """A message stamped (sim time) at or before the current episode's reset: it describes the old episode."""
        start = self._episode_start_stamp_s
        return stamp_s is not None and start is not None and 0.0 < stamp_s <= start + 1e-6

    def on_joint_state(self, names, position, velocity, now_s: float, stamp_s: float | None = None) -> str | None:
        """stamp_s: the message's header stamp (s), to recognise a pre-reset state delivered after the new episode's
        EpisodeStatus (dropped, see on_episode); None: not checked."""
        if self._before_episode(stamp_s):
            return None
        try:
            q, dq = self.mapper.map(names, position, velocity)
        except InputRejected as exc:
            return self._reject("joint_states", exc)
        self.latest.joint_pos, self.latest.joint_vel = q, dq
        self.latest.rx_s["joint_states"] = now_s
        return None

    def on_imu(self, quat_xyzw, ang_vel, now_s: float, stamp_s: float | None = None) -> str | None:
        if self._before_episode(stamp_s):
            return None
        try:
            q = imu_quaternion_wxyz(*quat_xyzw, tolerance=self.config.supervisor.quat_norm_tolerance)
            w = finite_vector(ang_vel, 3, "IMU angular velocity")
        except InputRejected as exc:
            return self._reject("imu", exc)
        self.latest.quat_wxyz, self.latest.ang_vel_b = q, w
        self.latest.rx_s["imu"] = now_s
        return None

    def on_heightmap(
        self, region: str, rows, cols, resolution_m, origin_xy_m, heights, now_s: float, region_id: int | None = None
    ) -> str | None:
        """region: "height_body" | "height_foot" (the topic); region_id: the message's REGION_* field, if any."""
        c = self.contract
        grid = None if c is None else (c.height_grid_body if region == "height_body" else c.height_grid_foot)
        if grid is None:
            return None  # the policy does not observe this grid: nothing to check it against, nothing to use it for
        try:
            want = HEIGHTMAP_REGION_IDS[region]
            if region_id is not None and int(region_id) != want:
                raise InputRejected(f"HeightMap on the {region} topic says region {region_id}, expected {want}")
            origin = origin_xy_m if region == "height_body" else None  # the foot grid moves with the foot
            values = heightmap_values(int(rows), int(cols), float(resolution_m), origin, heights, grid)
        except InputRejected as exc:
            return self._reject(region, exc)
        setattr(self.latest, region, values)
        if region == "height_body":
            # values are terrain - base; the median ignores a gap or a step under part of the grid. Computed here,
            # at the heightmap rate, rather than every control tick.
            k = values.size // 2
            self.latest.base_height_map_m = float(-np.partition(values, k)[k])
        self.latest.rx_s[region] = now_s
        return None

    def on_odom(self, position_xyz, quat_xyzw, lin_vel_b, now_s: float) -> str | None:
        try:
            p = finite_vector(position_xyz, 3, "odometry position")
            q = imu_quaternion_wxyz(*quat_xyzw, tolerance=self.config.supervisor.quat_norm_tolerance)
            v = finite_vector(lin_vel_b, 3, "odometry linear velocity")
        except InputRejected as exc:
            return self._reject("odom", exc)
        self.latest.base_pos_w, self.latest.base_quat_odom, self.latest.lin_vel_b = p, q, v
        self.latest.rx_s["odom"] = now_s
        return None

    def on_cmd_vel(self, vx: float, vy: float, wz: float) -> str | None:
        """[vx, vy] in the heading frame (heading_yaw, as trained), wz about world z.

        A policy trained with heading control (its contract's heading_control) saw wz only as a feedback on its
        heading error; for it a moving command with wz = 0 holds the heading (policy_velocity_command). Components
        inside cmd_vel_deadband read as 0, so a joystick's rest noise on wz keeps that hold."""
        try:
            v = finite_vector((vx, vy, wz), 3, "cmd_vel")
        except InputRejected as exc:
            return self._reject("cmd_vel", exc)
        v = np.where(np.abs(v) < np.asarray(self.config.cmd_vel_deadband), 0.0, v)
        lim = np.asarray(self.config.cmd_vel_limits)
        v_ok = np.clip(v, -lim, lim)  # the robot's limits (config), then the range the policy was trained on
        box = None if self.policy is None else self.policy.contract.velocity_command_range
        if box is not None:
            v_ok = np.clip(v_ok, [a[0] for a in box], [a[1] for a in box])
        if not np.array_equal(v_ok, v):
            self.cmd_vel_clipped += 1
            trained = "" if box is None else f", the policy's training range {[list(a) for a in box]}"
            self.last_cmd_vel_clip = (f"cmd_vel ({v[0]:g}, {v[1]:g}, {v[2]:g}) clipped to ({v_ok[0]:g}, {v_ok[1]:g}, "
                                      f"{v_ok[2]:g}): cmd_vel_limits {list(self.config.cmd_vel_limits)}{trained}")
        self.latest.velocity_command = v_ok
        return None

    def on_goal(self, x: float, y: float) -> str | None:
        try:
            self.latest.goal_xy_w = finite_vector((x, y), 2, "goal_pose")
        except InputRejected as exc:
            return self._reject("goal_pose", exc)
        return None

    def on_estop(self, asserted: bool, now_s: float, source: str = "/estop") -> str | None:
        if not asserted:
            return None  # latched: only reset() releases it
        trip = self.supervisor.record(self.supervisor.trigger_estop(source))
        return self.modes.trip(str(trip), now_s).message

    def on_episode(self, episode_index: int, now_s: float, started_at_s: float | None = None) -> str | None:
        """A new simulator episode: the robot was moved, so go back through STAND (and re-arm if configured).

        Everything measured so far describes the robot before the reset (typically fallen), so it is all dropped:
        the controller is then where it is at start-up, before the robot has been heard from, and no command is
        computed from pre-reset data. The operator's inputs (cmd_vel, goal) are kept. By mode:
        - STAND or POLICY: STAND again, its start pose the first joint state received from now on (tick). Until
          that arrives nothing is sent: the simulator PD-holds the start pose after a reset until the first command
          of the episode, so silence keeps the robot standing where a damping command would let it sag and a
          "hold" could only be computed from pre-reset data. It arrives within a period or so (the simulator
          publishes joint states at least at the control rate); none within the joint staleness limit
          (stale_joint_periods) is a stale trip to DAMPING, as in STAND at any other time.
        - DAMPING: with rearm_on_new_episode (and no e-stop latched) PASSIVE, and with autostart STAND from the first
          joint state received from now on; otherwise still latched, damping commands as before.
        - PASSIVE: nothing is sent until the next joint state (then damping, or with autostart STAND from it).
        The EpisodeStatus can come before or after the first post-reset JointState; one that came before it is
        dropped as well, which costs one joint-state period, never a stand-up from the old pose. A pre-reset
        JointState or IMU message delivered after it is recognised by its stamp when started_at_s (the episode's
        start in the simulator's stamps: EpisodeStatus stamp - sim_time) is given, and dropped too.
        """
        previous, episode = self.latest.episode_index, int(episode_index)
        if previous is None or previous == episode:
            self.latest.episode_index = episode
            return None
        self.latest = _Latest(velocity_command=self.latest.velocity_command, goal_xy_w=self.latest.goal_xy_w,
                              episode_index=episode)
        self._episode_rx_s = now_s
        self._episode_start_stamp_s = started_at_s
        if self.modes.mode == Mode.DAMPING and self.config.rearm_on_new_episode and not self.supervisor.estop_latched:
            return self.modes.reset(now_s).message
        if self.modes.mode in (Mode.STAND, Mode.POLICY):
            return self.modes.restart_stand(now_s).message
        return None

    # -- modes -------------------------------------------------------------------------------------------------------
    def _fresh_joint_pos(self, now_s: float) -> np.ndarray | None:
        if self.supervisor.check_stale(now_s, self.latest.rx_s, ["joint_states"], self.control_period_s) is not None:
            return None
        return self.latest.joint_pos

    def request_mode(self, name: str, now_s: float) -> Transition:
        name = name.strip().lower()
        if name == "reset" or (name == "passive" and self.modes.mode == Mode.DAMPING):
            self.supervisor.reset()
            return self.modes.reset(now_s)
        try:
            target = Mode.parse(name)
        except ValueError as exc:
            return Transition(False, str(exc))
        if target == Mode.DAMPING:
            return self.modes.request(Mode.DAMPING, now_s)
        if self.supervisor.estop_latched:
            return Transition(False, "e-stop is latched; reset first")
        if target == Mode.POLICY:
            problems = list(self.policy_problems)
            stale = self.policy is not None and self.supervisor.check_stale(
                now_s, self.latest.rx_s, self.needed, self.control_period_s
            )
            if stale:
                why = f"; last rejected input: {self.last_rejection}" if self.last_rejection else ""
                problems.append(f"inputs not fresh ({stale.reason}){why}")
            goal_policy = self.policy is not None and self.policy.contract.command_type == "goal"
            if goal_policy and self.latest.goal_xy_w is None:
                # a goal policy only ever ran towards a goal: its episodes ended on reaching it (never "be here")
                problems.append("a goal-reaching policy needs a goal first (publish a goal_pose)")
            result = self.modes.request(Mode.POLICY, now_s, policy_problems=problems)
            if result.ok and result.message != "already in policy":
                self._enter_policy()
            return result
        return self.modes.request(target, now_s, measured_pos=self._fresh_joint_pos(now_s))

    def _enter_policy(self) -> None:
        self.last_action = np.zeros(self.policy.contract.n_joints)
        self.history.reset()
        self._held_heading = None

    def policy_velocity_command(self) -> np.ndarray:
        """The velocity command the policy is fed. With the contract's heading control, a moving /cmd_vel with wz = 0
        holds the heading the robot had when POLICY began or wz was last non-zero, through the trainer's feedback
        wz = clip(stiffness * wrapped error, +-max_yaw_rate); a non-zero wz turns at that rate and carries the held
        heading along; a zero command stays zero (standing still, as in training). Otherwise /cmd_vel as it is."""
        v = self.latest.velocity_command
        hc = None if self.policy is None else self.policy.contract.heading_control
        if hc is None or self.latest.quat_wxyz is None:
            return v
        yaw = heading_yaw(self.latest.quat_wxyz)
        if v[2] != 0.0 or (v[0] == 0.0 and v[1] == 0.0) or self._held_heading is None:
            self._held_heading = yaw
            return v
        return np.array([v[0], v[1], float(hc.yaw_rate(self._held_heading, yaw))])

    # -- the control tick ----------------------------------------------------------------------------------------------
    def _damping(self) -> Command:
        n = self.n_joints
        q = self.latest.joint_pos if self.latest.joint_pos is not None else np.zeros(n)
        return Command(q.copy(), np.zeros(n), np.zeros(n), np.full(n, self.config.damping_kd), np.zeros(n))

    def _pd(self, target: np.ndarray, kp: np.ndarray, kd: np.ndarray) -> Command:
        lim = self.supervisor.limit_command(target, self.latest.joint_pos, self.latest.joint_vel, kp, kd)
        n = self.n_joints
        return Command(lim.position, np.zeros(n), kp, kd, np.zeros(n))

    def _pending_stand_waited_too_long(self, now_s: float) -> Trip | None:
        """A STAND restarted by a new episode with no joint state since: a stale trip once that is too long."""
        waited = math.inf if self._episode_rx_s is None else now_s - self._episode_rx_s
        limit = self.config.supervisor.stale_joint_periods * self.control_period_s
        if waited <= limit:
            return None
        return Trip("stale", f"no joint_states since the new episode {1e3 * waited:.1f} ms ago "
                             f"(limit {1e3 * limit:.1f} ms)")

    def _trip(self, trip: Trip, now_s: float, result: TickResult) -> Command:
        self.supervisor.record(trip)
        result.trip = trip
        result.transitions.append(self.modes.trip(str(trip), now_s).message)
        return self._damping()

    def _base_height(self) -> float | None:
        if self.latest.height_body is not None and "height_body" in self.needed:
            return self.latest.base_height_map_m
        t = self.latest.rx_s.get("odom")
        if t is not None and self.latest.base_pos_w is not None and self._last_now - t <= self.config.supervisor.stale_odom_s:
            return float(self.latest.base_pos_w[2])  # flat-ground stages: fresh odometry z is the height
        return None  # no fresh estimate: the envelope checks attitude only

    def observation_inputs(self, velocity_command: np.ndarray | None = None) -> ObservationInputs:
        """The latest inputs as the observation builder takes them; velocity_command: the one fed to the policy
        (default: /cmd_vel as received)."""
        lt = self.latest
        goal = None
        if lt.goal_xy_w is not None and lt.base_pos_w is not None:
            goal = goal_in_yaw_frame(lt.goal_xy_w, lt.base_pos_w[:2], lt.base_quat_odom)
        elif lt.base_pos_w is not None:
            goal = np.zeros(3)  # no goal yet (POLICY is refused without one): a defined input for diagnostics
        def row(a):  # (n,) -> (1, n) view: the controller is the N = 1 case of the trainer's batch
            return None if a is None else a[None]

        return ObservationInputs(
            base_ang_vel_b=row(lt.ang_vel_b),
            base_quat_wxyz=row(lt.quat_wxyz),
            base_lin_vel_b=row(lt.lin_vel_b),
            joint_pos=row(lt.joint_pos),
            joint_vel=row(lt.joint_vel),
            last_action=row(self.last_action),
            velocity_command=row(lt.velocity_command if velocity_command is None else velocity_command),
            goal_b=row(goal),
            height_body=row(lt.height_body),
            height_foot=row(lt.height_foot),
        )

    def _policy_command(self, now_s: float, result: TickResult) -> Command:
        c = self.policy.contract
        # written straight into the runner's bound input buffer: no copy between builder and onnxruntime
        obs = self.builder.build(self.observation_inputs(self.policy_velocity_command()), self.history,
                                 out=self.policy.obs_buffer)
        trip = self.supervisor.check_finite("observation", obs)
        if trip:
            return self._trip(trip, now_s, result)
        action = self.policy.act_buffered()
        trip = self.supervisor.check_finite("action", action)
        if trip:
            return self._trip(trip, now_s, result)
        trip = self.supervisor.check_envelope(c.envelope, projected_gravity_one(self.latest.quat_wxyz), self._base_height())
        if trip:
            return self._trip(trip, now_s, result)
        if np.abs(action).max() > c.action_clip:
            self.action_clip_ticks += 1
        self.last_action = action.astype(np.float64)
        return self._pd(self.action_map(action), self._policy_kp, self._policy_kd)

    def tick(self, now_s: float) -> TickResult:
        start = time.perf_counter()
        if now_s < self._last_now:
            # the clock jumped back (a simulator restarting /clock): keep every input's age, or data received
            # "in the future" would never count as stale
            shift = now_s - self._last_now
            self.latest.rx_s = {k: t + shift for k, t in self.latest.rx_s.items()}
            if self._episode_rx_s is not None:
                self._episode_rx_s += shift
        self._last_now = now_s
        result = TickResult(command=None, mode=self.modes.mode, compute_s=0.0)  # type: ignore[arg-type]
        if self.supervisor.estop_latched and self.modes.mode != Mode.DAMPING:
            result.transitions.append(self.modes.trip("estop: latched", now_s).message)
        if (self.modes.mode == Mode.PASSIVE and self.config.autostart and "joint_states" in self.latest.rx_s
                and not self.supervisor.estop_latched):
            # autostart: STAND from the first tick that has a joint state, commanded in this same tick (a damping
            # command first would let a simulator's held start pose sag until the next tick)
            t = self.request_mode("stand", now_s)
            if t.ok:
                result.transitions.append(t.message)
        mode = self.modes.mode
        command = None
        if self.modes.stand_pending and "joint_states" not in self.latest.rx_s:
            # a STAND restarted by a new episode, nothing heard since the reset: send nothing (see on_episode)
            trip = self._pending_stand_waited_too_long(now_s)
            if trip is None:
                return self._finish(result, None, start)
            command = self._trip(trip, now_s, result)
        elif mode in (Mode.STAND, Mode.POLICY):
            needed = self.needed if mode == Mode.POLICY else ["joint_states"]
            trip = self.supervisor.check_stale(now_s, self.latest.rx_s, needed, self.control_period_s)
            if trip:
                command = self._trip(trip, now_s, result)  # nothing is computed from stale inputs
        if command is None and self.modes.stand_pending:
            # the first joint state since the new episode (on_episode dropped the older ones), fresh (checked above)
            t = self.modes.start_pending_stand(self.latest.joint_pos, now_s)
            result.transitions.append(t.message)
            if not t.ok:
                command = self._trip(Trip("non_finite", f"joint_states after the reset: {t.message}"), now_s, result)
        if command is None and self.modes.mode == Mode.STAND:
            command = self._pd(
                self.modes.stand_target(now_s),
                np.full(self.n_joints, self.config.stand_kp),
                np.full(self.n_joints, self.config.stand_kd),
            )
            if self.config.autostart and self.modes.stand_remaining_s(now_s) == 0.0:
                t = self.request_mode("policy", now_s)
                if t.ok:
                    result.transitions.append(t.message)
                else:
                    result.refusal = t.message  # autostart keeps asking every tick; the node logs changes only
        elif command is None and self.modes.mode == Mode.POLICY:
            command = self._policy_command(now_s, result)
        if command is None and self.modes.mode == Mode.PASSIVE and "joint_states" not in self.latest.rx_s:
            # Nothing is sent before the robot has been heard from (at start-up and since a new episode): a
            # simulator holds its start pose until the first command, and a damping command then would let it
            # collapse before STAND could catch it.
            return self._finish(result, None, start)
        if command is None:
            command = self._damping()
            if self.modes.mode == Mode.PASSIVE and self.config.autostart:
                t = self.request_mode("stand", now_s)
                if t.ok:
                    result.transitions.append(t.message)
        return self._finish(result, command, start)

    def _finish(self, result: TickResult, command: Command | None, start_perf_s: float) -> TickResult:
        result.command = command
        result.mode = self.modes.mode
        result.compute_s = time.perf_counter() - start_perf_s
        return result
