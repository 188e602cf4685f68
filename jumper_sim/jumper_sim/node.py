"""`sim_node`: the ROS 2 face of jumper_sim.physics.RobotSim (the only module of jumper_sim that imports rclpy).

It declares the parameters (config/sim.yaml), converts messages to arrays for the core and back, and runs the
physics in its own thread: every physics step, then the publications that are due at their sim-time rates. The
executor thread only handles subscriptions and services; both threads share the core under one lock.

Publishes (stamped with sim time): JointState and Imu (SensorData QoS), HeightMap body + foot, Odometry (ground
truth: pose in world_frame, twist in base_frame), /clock, EpisodeStatus (at its rate, and at once on a termination
or reset), the measured real-time factor (std_msgs/Float64, 1 Hz of wall time). Subscribes JointCommand (one
stamped in sim time before the last reset was computed from the old episode and is ignored). Services: ResetSim,
pause (std_srvs/SetBool: true pauses) and step (std_srvs/Trigger: `step_count` physics steps while paused).
"""

from __future__ import annotations

import array
import os
import sys
import threading
import time

# MuJoCo picks its GL backend once, at import: without a display only EGL can render offscreen (video_path).
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from jumper_msgs.msg import EpisodeStatus, HeightMap, JointCommand  # noqa: E402
from jumper_msgs.srv import ResetSim  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from jumper_sim import robot  # noqa: E402
from jumper_sim.config import ConfigError, SimNodeConfig, flatten, from_mapping, unflatten  # noqa: E402
from jumper_sim.physics import CommandError, RobotSim, StartPose, Termination  # noqa: E402
from jumper_sim.pacing import RealtimePacer  # noqa: E402

NODE_NAME = "sim_node"
# parameters rclpy declares by itself
BUILTIN_PARAMETERS = {"use_sim_time", "start_type_description_service"}
REALTIME_MAX_LAG_STEPS = 2  # realtime: physics steps the sim may fall behind the wall clock before it gives them up
# lockstep: while waiting for an episode's first command, /clock goes out again this often (wall s)
LOCKSTEP_CLOCK_REPEAT_S = 0.1


def _stamp(seconds: float) -> Time:
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


class _Throttle:
    """Log the 1st, 2nd, 4th, 8th ... occurrence: visible without flooding at the command rate."""

    def __init__(self) -> None:
        self.count = 0

    def __call__(self) -> bool:
        self.count += 1
        return self.count & (self.count - 1) == 0


class SimNode(Node):
    def __init__(self, **node_kwargs) -> None:
        super().__init__(NODE_NAME, automatically_declare_parameters_from_overrides=True, **node_kwargs)
        self.config = self._read_parameters()
        cfg = self.config
        from jumper_sim import heightmap, terrain

        terrain_config = terrain.load_terrain_config(cfg.terrain_config_path or None)
        self._heightmap_config = heightmap.load_heightmap_config(cfg.heightmap_config_path or None)
        self.core = RobotSim(cfg.sim, terrain_config, kind=cfg.terrain, level=cfg.level, seed=cfg.seed)
        self._dt = self.core.timestep_s
        self._lock = threading.Lock()
        self._command_arrived = threading.Condition(self._lock)

        t = cfg.topics
        sensor = qos_profile_sensor_data
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.joint_pub = self.create_publisher(JointState, t.joint_states, sensor)
        self.imu_pub = self.create_publisher(Imu, t.imu, sensor)
        self.height_body_pub = self.create_publisher(HeightMap, t.height_body, sensor)
        self.height_foot_pub = self.create_publisher(HeightMap, t.height_foot, sensor)
        self.odom_pub = self.create_publisher(Odometry, t.odom, sensor)
        self.clock_pub = self.create_publisher(Clock, "/clock",
                                               QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.status_pub = self.create_publisher(EpisodeStatus, t.episode_status, reliable)
        self.goal_pub = self.create_publisher(PoseStamped, t.goal_pose, reliable) if cfg.publish_course_goal else None
        self.rtf_pub = self.create_publisher(Float64, t.real_time_factor, reliable)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._diag_rejected = 0
        self.create_subscription(JointCommand, t.joint_command, self._on_command,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.create_service(ResetSim, t.reset_service, self._on_reset)
        self.create_service(SetBool, t.pause_service, self._on_pause)
        self.create_service(Trigger, t.step_service, self._on_step)

        self._every = {name: cfg.every_n_steps(getattr(cfg, f"{name}_rate_hz"))
                       for name in ("joint_state", "imu", "heightmap", "odom", "clock", "episode_status")}
        self._clock_s = 0.0  # monotonic sim time across episodes (MuJoCo's time restarts at every reset)
        self._reset_clock_s = 0.0  # _clock_s at the last reset: commands stamped before it are stale
        self.stale_commands = 0
        self._step_index = 0
        self._paused = cfg.start_paused
        self._steps_requested = 0
        self._last_command_clock: float | None = None
        self._command_seq = 0
        self._boundary_seq = 0
        # lockstep: sim time of the controller's next tick (last command stamp + period); before the first command,
        # the first period boundary
        self._next_tick_s = cfg.lockstep_period_s
        self._must_wait = False
        self._damping = False
        self._reject_log = _Throttle()
        self._stale_log = _Throttle()
        self._last_termination = Termination.NONE
        self._lockstep = cfg.clock_mode == "lockstep" and cfg.lockstep_period_s > 0.0
        self._rtf = 0.0
        # realtime: behind by more than REALTIME_MAX_LAG_STEPS physics steps, the sim gives the time up (pacing.py)
        self._pacer = RealtimePacer(self.config.real_time_factor,
                                    REALTIME_MAX_LAG_STEPS * self._dt / self.config.real_time_factor)
        self._viewer = self._video = None
        self.failed = False
        self._open_outputs()

        # messages published at the physics rate are built once and refilled: constructing them costs more than
        # the physics step
        self._joint_msg = JointState()
        self._joint_msg.name = list(robot.JOINT_NAMES)
        self._imu_msg = Imu()
        self._imu_msg.header.frame_id = cfg.imu_frame
        s2r = cfg.sim.sim2real
        if s2r.enabled:
            for covariance, sigma in ((self._imu_msg.orientation_covariance, s2r.quat_noise_rad),
                                      (self._imu_msg.angular_velocity_covariance, s2r.gyro_noise_rad_s),
                                      (self._imu_msg.linear_acceleration_covariance, s2r.accel_noise_m_s2)):
                covariance[0] = covariance[4] = covariance[8] = sigma * sigma
        self._clock_msg = Clock()
        self._odom_msg = Odometry()
        self._odom_msg.header.frame_id = cfg.world_frame
        self._odom_msg.child_frame_id = cfg.base_frame
        self._height_msgs = {}
        for region, spec in ((HeightMap.REGION_BODY, self._heightmap_config.body),
                             (HeightMap.REGION_FOOT, self._heightmap_config.foot)):
            msg = HeightMap()
            msg.header.frame_id = cfg.heightmap_frame
            msg.region = region
            msg.rows, msg.cols, msg.resolution = spec.rows, spec.cols, float(spec.resolution_m)
            msg.origin.orientation.w = 1.0
            self._height_msgs[region] = msg
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="physics", daemon=True)
        self._thread.start()
        self.get_logger().info(
            f"{self.core.kind} level {self.core.level}, dt {self._dt * 1e3:g} ms, "
            f"{cfg.clock_mode} clock{' (paused)' if self._paused else ''}; rates (Hz): "
            + ", ".join(f"{k} {1.0 / (n * self._dt):g}" for k, n in self._every.items()))

    # -- parameters ---------------------------------------------------------------------------------------------
    def _read_parameters(self) -> SimNodeConfig:
        defaults = flatten(SimNodeConfig())
        for name, value in defaults.items():
            if not self.has_parameter(name):
                self.declare_parameter(name, value)
        values, unknown = {}, []
        for name in self.list_parameters([], 0).names:
            if name in BUILTIN_PARAMETERS or name.startswith("qos_overrides."):
                continue
            if name not in defaults:
                unknown.append(name)
                continue
            value = self.get_parameter(name).value
            values[name] = list(value) if isinstance(value, (array.array, list, tuple)) else value
        if unknown:
            raise ConfigError(f"unknown sim_node parameters {sorted(unknown)}; config/sim.yaml lists the allowed ones")
        return from_mapping(SimNodeConfig, unflatten(values))

    def _open_outputs(self) -> None:
        cfg = self.config
        if cfg.viewer:
            if not os.environ.get("DISPLAY"):
                self.get_logger().warning("viewer asked for but there is no DISPLAY: running headless")
            else:
                import mujoco.viewer

                self._viewer_data = self.core.sim.get_data(0)
                self._viewer = mujoco.viewer.launch_passive(self.core.sim.model, self._viewer_data)

    # -- subscriptions and services -----------------------------------------------------------------------------
    def _on_command(self, msg: JointCommand) -> None:
        with self._lock:
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            if 0.0 < stamp < self._reset_clock_s - 1e-9:
                # computed (on /clock) before the last reset, from the previous episode's state: applying it would
                # end the new episode's start-pose hold with a target meant for another pose
                self.stale_commands += 1
                if self._stale_log():
                    self.get_logger().info(f"JointCommand stamped {stamp:.3f} s, before the reset at "
                                           f"{self._reset_clock_s:.3f} s: ignored ({self.stale_commands} so far)")
                return
            try:
                self.core.apply_command(msg.joint_names, msg.position, msg.velocity, msg.kp, msg.kd, msg.effort)
            except CommandError as exc:
                if self._reject_log():
                    self.get_logger().warning(f"JointCommand rejected ({self.core.rejected_commands} so far), "
                                              f"keeping the previous command: {exc}")
                return
            self._last_command_clock = self._clock_s
            # the controller's next tick: its command's stamp (sim time, as it runs on /clock) plus one period;
            # an unstamped or implausible stamp counts as computed now
            if not 0.0 < stamp <= self._clock_s + 1e-9:
                stamp = self._clock_s
            self._next_tick_s = stamp + self.config.lockstep_period_s
            self._command_seq += 1
            if self._damping:
                self.get_logger().info("JointCommand stream back: leaving damping")
            self._damping = False
            self._command_arrived.notify_all()

    def _on_reset(self, request: ResetSim.Request, response: ResetSim.Response) -> ResetSim.Response:
        pose = request.start_pose
        o = pose.orientation
        start = None
        if any(v != 0.0 for v in (o.x, o.y, o.z, o.w)):
            height = pose.position.z if pose.position.z > 0.0 else robot.DEFAULT_BASE_HEIGHT_M
            start = StartPose(pose.position.x, pose.position.y, height, (o.w, o.x, o.y, o.z))
        with self._lock:
            try:
                summary = self.core.reset(request.terrain_type or None, int(request.level), int(request.seed), start)
            except (ValueError, ConfigError) as exc:
                response.success, response.message = False, f"reset refused: {exc}"
                self.get_logger().warning(response.message)
                return response
            self._last_command_clock = None
            self._reset_clock_s = self._clock_s
            self._damping = False
            self._last_termination = Termination.NONE
            if self._viewer is not None:
                self.get_logger().info("the viewer keeps the first episode's model: not updated after a reset")
            self._publish_status()
        response.success, response.message = True, summary
        self.get_logger().info(summary)
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        with self._lock:
            self._paused = bool(request.data)
            self._steps_requested = 0
        response.success, response.message = True, "paused" if request.data else "running"
        return response

    def _on_step(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        with self._lock:
            if not self._paused:
                response.success, response.message = False, "not paused: pause first (SetBool true on pause)"
                return response
            self._steps_requested += self.config.step_count
        response.success = True
        response.message = f"stepping {self.config.step_count} physics steps ({self.config.step_count * self._dt:g} s)"
        return response

    # -- physics loop -------------------------------------------------------------------------------------------
    def _loop(self) -> None:
        try:
            if self.config.video_path:
                self._open_video()  # here: the GL context belongs to the thread that renders
            self._run()
        except Exception as exc:
            if not self._running or not rclpy.ok():
                return  # shutting down: rclpy's signal handler invalidated the context under a publish
            # a crash of the physics thread must not leave a node that publishes nothing: stop the process
            self.failed = True
            self.get_logger().fatal(f"physics loop stopped: {type(exc).__name__}: {exc}")
            rclpy.try_shutdown()
        finally:
            self._close_video()

    def _open_video(self) -> None:
        from jumper_sim.render import RenderError, VideoRecorder

        try:
            self._video = VideoRecorder(self.core.sim.model, self.config.video_path, fps=self.config.video_fps)
        except RenderError as exc:
            self.get_logger().error(f"no video: {exc}")

    def _capture(self) -> None:
        try:
            self._video.maybe_capture(self.core.sim.model, self.core.sim.get_data(0), self._clock_s)
        except Exception as exc:  # rendering is optional: losing it must not stop the physics
            self.get_logger().error(f"video stopped: {type(exc).__name__}: {exc}")
            self._close_video()

    def _close_video(self) -> None:
        video, self._video = self._video, None
        if video is None:
            return
        try:
            path = video.close()
        except Exception as exc:
            self.get_logger().error(f"video not written: {type(exc).__name__}: {exc}")
            return
        if path is not None:
            self.get_logger().info(f"video written to {path}")

    def _publish_diagnostics(self) -> None:
        """Once a second of wall time: real-time factor, episode, rejected commands, command-timeout damping."""
        rejected = self.core.rejected_commands
        status = DiagnosticStatus(name="jumper_sim: sim_node", hardware_id="mujoco")
        if self._damping or rejected > self._diag_rejected:
            status.level = DiagnosticStatus.WARN
            status.message = "damping: no fresh JointCommand" if self._damping else "JointCommands rejected"
        else:
            status.level, status.message = DiagnosticStatus.OK, "running"
        self._diag_rejected = rejected
        values = {"real_time_factor": f"{self._rtf:.3f}", "clock_mode": self.config.clock_mode,
                  "sim_time_s": f"{self._clock_s:.3f}", "terrain": self.core.kind, "level": str(self.core.level),
                  "episode_index": str(self.core.episode_index), "rejected_commands": str(rejected),
                  "realtime_lag_resets": str(self._pacer.lag_resets),
                  "command_timeout_damping": str(self._damping).lower()}
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = _stamp(self._clock_s)
        self.diag_pub.publish(msg)

    def _run(self) -> None:
        cfg = self.config
        self._pacer.restart(time.perf_counter(), self._clock_s)
        rtf_wall, rtf_clock = time.perf_counter(), self._clock_s
        rtf_windows = 0
        while self._running and rclpy.ok():
            with self._lock:
                if self._paused and self._steps_requested == 0:
                    runnable = False
                else:
                    runnable = True
                    if self._paused:
                        self._steps_requested -= 1
                    self._physics_step()
            if not runnable:
                time.sleep(0.001)
                self._pacer.restart(time.perf_counter(), self._clock_s)  # pacing restarts after a pause
                continue
            now = time.perf_counter()
            if now - rtf_wall >= 1.0:
                self._rtf = (self._clock_s - rtf_clock) / (now - rtf_wall)
                self.rtf_pub.publish(Float64(data=self._rtf))
                self._publish_diagnostics()
                rtf_wall, rtf_clock = now, self._clock_s
                rtf_windows += 1
                if rtf_windows % 30 == 1:
                    self.get_logger().info(f"sim time {self._clock_s:.1f} s, real-time factor {self._rtf:.2f}, "
                                           f"{self._pacer.lag_resets} stall(s) not caught up")
            if cfg.clock_mode == "realtime":
                wait = self._pacer.wait_s(time.perf_counter(), self._clock_s)
                if wait > 0.0:
                    time.sleep(wait)
            elif self._must_wait:
                self._wait_for_command()

    def _wait_for_command(self) -> None:
        """Lockstep: the clock reached the controller's next tick; wait (bounded) for the command it computes
        there, i.e. one that arrived after that /clock went out."""
        with self._lock:
            self._must_wait = False
            seq = self._boundary_seq
            deadline = time.monotonic() + self.config.lockstep_timeout_s
            while True:
                left = deadline - time.monotonic()
                answered = left > 0.0 and self._command_arrived.wait_for(
                    lambda: self._command_seq != seq or not self._running, timeout=min(left, LOCKSTEP_CLOCK_REPEAT_S))
                if answered or time.monotonic() >= deadline:
                    break
                if self._last_command_clock is None:
                    # no command yet this episode: the same time again, as a controller that joined after this
                    # /clock went out (one starting while the sim waits at its first boundary) learns the time
                    # only from /clock. Once commands flow, /clock goes out once per time, as at every rate
                    self.clock_pub.publish(self._clock_msg)
            if not answered:  # a controller that stopped: run one period on before asking again
                self._next_tick_s = self._clock_s + self.config.lockstep_period_s

    def _physics_step(self) -> None:
        cfg = self.config
        if (not self._damping and self._last_command_clock is not None
                and self._clock_s - self._last_command_clock > cfg.command_timeout_s):
            self.core.set_damping()
            self._damping = True
            self.get_logger().warning(f"no JointCommand for {cfg.command_timeout_s:g} s: damping "
                                      f"(kp 0, kd {cfg.sim.damping_kd:g})")
        self.core.step()
        self._clock_s += self._dt
        self._step_index += 1
        k = self._step_index
        stamp = _stamp(self._clock_s)
        if self._lockstep and self._clock_s >= self._next_tick_s - 1e-9:
            # marked before /clock goes out: a fast controller's answer must count even if it beats the wait. Also
            # before the first command (and after a reset): a controller still starting, or one slow to answer
            # from the new episode's state, finds the sim where it left it instead of seconds of sim time on
            self._boundary_seq = self._command_seq
            self._must_wait = True
        publish_joints = k % self._every["joint_state"] == 0
        publish_imu = k % self._every["imu"] == 0
        if publish_joints or publish_imu:
            reading = self.core.sensors()
            if publish_joints:
                self._publish_joints(reading, stamp)
            if publish_imu:
                self._publish_imu(reading, stamp)
        if k % self._every["odom"] == 0:
            self._publish_odom(stamp)
        if k % self._every["heightmap"] == 0:
            self._publish_heightmaps(stamp)
        # /clock after the sensor messages of the same instant: a use_sim_time controller that ticks when the clock
        # reaches its deadline has then been sent the data stamped with that time
        if k % self._every["clock"] == 0:
            self._clock_msg.clock = stamp
            self.clock_pub.publish(self._clock_msg)
        # checked every 10 physics steps (contact flags accumulate in between), published at its rate and at
        # once when the termination changes
        status_due = k % self._every["episode_status"] == 0
        if status_due or k % 10 == 0:
            state = self.core.status()
            if status_due or state.termination != self._last_termination:
                self._publish_status(state)
        if self._video is not None and self._video.due(self._clock_s):
            self._capture()
        if self._viewer is not None and k % max(1, int(round(1 / (30 * self._dt)))) == 0:
            self._sync_viewer()

    def _sync_viewer(self) -> None:
        if not self._viewer.is_running():
            self._viewer = None
            return
        data = self.core.sim.get_data(0)
        self._viewer_data.qpos[:] = data.qpos
        self._viewer_data.qvel[:] = data.qvel
        import mujoco

        mujoco.mj_forward(self.core.sim.model, self._viewer_data)
        self._viewer.sync()

    # -- publications -------------------------------------------------------------------------------------------
    def _publish_joints(self, reading, stamp: Time) -> None:
        msg = self._joint_msg
        msg.header.stamp = stamp
        msg.position = reading.joint_pos.tolist()
        msg.velocity = reading.joint_vel.tolist()
        msg.effort = reading.joint_torque.tolist()
        self.joint_pub.publish(msg)

    def _publish_imu(self, reading, stamp: Time) -> None:
        msg = self._imu_msg
        msg.header.stamp = stamp
        q = reading.imu_quat_wxyz.tolist()
        o = msg.orientation
        o.w, o.x, o.y, o.z = q
        g, a = msg.angular_velocity, msg.linear_acceleration
        g.x, g.y, g.z = reading.imu_gyro_b.tolist()
        a.x, a.y, a.z = reading.imu_accel_b.tolist()
        self.imu_pub.publish(msg)

    def _publish_odom(self, stamp: Time) -> None:
        base = self.core.base_state()
        msg = self._odom_msg
        msg.header.stamp = stamp
        p, o = msg.pose.pose.position, msg.pose.pose.orientation
        p.x, p.y, p.z = base["pos_w"].tolist()
        o.w, o.x, o.y, o.z = base["quat_wxyz"].tolist()
        v, w = msg.twist.twist.linear, msg.twist.twist.angular
        v.x, v.y, v.z = base["lin_vel_b"].tolist()  # nav_msgs: twist in child_frame_id
        w.x, w.y, w.z = base["ang_vel_b"].tolist()
        self.odom_pub.publish(msg)

    def _publish_heightmaps(self, stamp: Time) -> None:
        specs = self._heightmap_config
        body, foot = self.core.heightmaps(specs.body, specs.foot)
        foot_local = self.core.foot_grid_centre()
        for publisher, region, spec, values, centre in (
                (self.height_body_pub, HeightMap.REGION_BODY, specs.body, body, (0.0, 0.0)),
                (self.height_foot_pub, HeightMap.REGION_FOOT, specs.foot, foot, foot_local)):
            msg = self._height_msgs[region]
            msg.header.stamp = stamp
            msg.origin.position.x = float(centre[0] + spec.offset_x_m)
            msg.origin.position.y = float(centre[1] + spec.offset_y_m)
            heights = array.array("f")
            heights.frombytes(np.ascontiguousarray(values, dtype=np.float32).tobytes())
            msg.heights = heights
            publisher.publish(msg)

    def _publish_status(self, state=None) -> None:
        state = self.core.status() if state is None else state
        msg = EpisodeStatus()
        msg.header.stamp = _stamp(self._clock_s)
        msg.header.frame_id = self.config.world_frame
        msg.terrain_type = self.core.kind
        msg.level = self.core.level
        msg.seed = self.core.seed
        msg.sim_time = state.sim_time_s
        msg.distance_to_goal = state.distance_to_goal_m
        msg.termination = int(state.termination)
        msg.termination_reason = state.reason if state.done else ""
        msg.episode_index = self.core.episode_index
        msg.foot_contact = [bool(c) for c in self.core.sim.foot_contact[0]]
        self.status_pub.publish(msg)
        if self.goal_pub is not None and self.core.terrain is not None:
            goal = PoseStamped()
            goal.header = msg.header
            goal.pose.position.x, goal.pose.position.y = (float(v) for v in self.core.terrain.goal.centre_xy_m)
            goal.pose.orientation.w = 1.0
            self.goal_pub.publish(goal)
        if state.termination != self._last_termination and state.done:
            self.get_logger().info(f"episode {self.core.episode_index} ended: {state.termination.name} "
                                   f"({state.reason})")
        self._last_termination = state.termination

    def shutdown(self) -> None:
        self._running = False
        with self._lock:
            self._command_arrived.notify_all()
        if self._thread.is_alive():
            self._thread.join(timeout=30.0)  # the physics thread writes the video on its way out
        if self._viewer is not None:
            self._viewer.close()


def main(args=None) -> None:
    rclpy.init(args=args)
    try:
        node = SimNode()
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        # bad YAML / parameters / terrain: one clear line, a non-zero exit, no traceback
        print(f"sim_node: configuration error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(2)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.shutdown()
        failed = node.failed
        node.destroy_node()
        rclpy.try_shutdown()
    if failed:
        sys.exit(1)


if __name__ == "__main__":
    main()
