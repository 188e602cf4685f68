"""`controller`: the ROS 2 node around ControllerCore (the only module of jumper_policy that imports rclpy).

It declares the parameters (config/controller.yaml), converts messages to plain values for the core, and runs the
control tick in its own thread against deadlines: rclpy wall timers slip here (~470 Hz asked 500), and a loop that
sleeps to the next deadline holds the rate. Under use_sim_time the deadlines are on the ROS clock (/clock).
"""

from __future__ import annotations

import array
import functools
import json
import os
import pathlib
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Twist
from jumper_msgs.msg import ControllerStatus, EpisodeStatus, HeightMap, JointCommand
from jumper_msgs.srv import SetMode
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool

from jumper_policy.config import NODE_NAME, ROS_PARAMETERS, config_from_flat, defaults_flat
from jumper_policy.core import ControllerCore, find_default_policy
from jumper_policy.modes import Mode
from jumper_policy.stopping import init_with_stop_flag, spin_until

REPO_POLICIES = pathlib.Path(__file__).resolve().parents[2] / "models" / "policies"
BUILTIN_PARAMETERS = ROS_PARAMETERS | {"start_type_description_service"}
# The control thread shares the GIL with the executor thread, which takes ~1500 sensor and /clock messages a second.
# At CPython's default switch interval (5 ms) a tick that is due waits up to that long for the GIL while callbacks
# run: `make demo`'s command periods spread over 12-28 ms (p1-p99). A shorter interval hands it over sooner.
GIL_SWITCH_INTERVAL_S = 0.0005


def _guarded(callback):
    """Subscription/service callbacks never take the node down: an unexpected error is logged and counted."""

    @functools.wraps(callback)  # keeps the signature: rclpy passes MessageInfo to a callback that takes it
    def run(self, *args, **kwargs):
        try:
            return callback(self, *args, **kwargs)
        except Exception as exc:  # the core rejects bad input itself; this is for what nobody foresaw
            self._callback_errors += 1
            n = self._callback_errors
            if n & (n - 1) == 0:
                self.get_logger().error(f"{callback.__name__} failed ({n} so far): {type(exc).__name__}: {exc}")
            if args and isinstance(args[-1], SetMode.Response):  # a service still answers, with the reason
                args[-1].success, args[-1].message = False, f"internal error: {type(exc).__name__}: {exc}"
                return args[-1]
            return None

    return run


def _policy_roots() -> list[pathlib.Path]:
    roots = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            roots.append(pathlib.Path(get_package_share_directory("jumper_policy")) / "models" / "policies")
        except PackageNotFoundError:
            pass
    except ImportError:
        pass
    roots.append(REPO_POLICIES)  # running from the repository's venv without the colcon install space
    return roots


def _policy_id(path: pathlib.Path | None, core: ControllerCore) -> str:
    if core.policy is None or path is None:
        return ""
    card = path.parent / "card.json"
    try:
        return str(json.loads(card.read_text())["id"])
    except (OSError, ValueError, KeyError, TypeError):
        c = core.policy.contract
        return f"{path.parent.name}/{path.name}@{c.provenance.config_hash}:{c.provenance.iteration}"


def _seconds(stamp) -> float:
    """A builtin_interfaces/Time in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec

class ControllerNode(Node):
    def __init__(self, start_loop: bool = True, **node_kwargs) -> None:
        """start_loop=False leaves the ticking to the caller (the benchmark times _tick() itself)."""
        super().__init__(NODE_NAME, automatically_declare_parameters_from_overrides=True, **node_kwargs)
        self.config = self._read_parameters()
        cfg = self.config
        path = pathlib.Path(cfg.policy_path) if cfg.policy_path else find_default_policy(_policy_roots())
        self.core = ControllerCore(cfg, path)
        self.policy_id = _policy_id(path, self.core)
        if self.core.policy_problems:
            self.get_logger().error(
                "policy refused, POLICY mode unavailable: " + " | ".join(self.core.policy_problems)
            )
        else:
            c = self.core.contract
            self.get_logger().info(
                f"policy {path} (stage {c.stage}, {c.command_type}, {c.obs_dim} obs, "
                f"{1.0 / c.control_period_s:.0f} Hz) loaded and validated"
            )
        self._lock = threading.Lock()
        self._callback_errors = 0
        self._sim_time = bool(self.get_parameter("use_sim_time").value)

        t = cfg.topics
        self.cmd_pub = self.create_publisher(JointCommand, t.joint_command, QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.status_pub = self.create_publisher(ControllerStatus, t.controller_status, 10)
        self.diag_pub = self.create_publisher(DiagnosticArray, t.diagnostics, 10)
        sensor = qos_profile_sensor_data  # their callbacks take the MessageInfo too: see _received_s
        self.sensor_subscriptions = [
            self.create_subscription(JointState, t.joint_states, self._on_joint_state, sensor),
            self.create_subscription(Imu, t.imu, self._on_imu, sensor),
            self.create_subscription(HeightMap, t.height_body, functools.partial(self._on_heightmap, region="height_body"),
                                     sensor),
            self.create_subscription(HeightMap, t.height_foot, functools.partial(self._on_heightmap, region="height_foot"),
                                     sensor),
            self.create_subscription(Odometry, t.odom, self._on_odom, sensor),
        ]
        self.create_subscription(Twist, t.cmd_vel, self._on_cmd_vel, 10)
        self.create_subscription(PoseStamped, t.goal_pose, self._on_goal, 10)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.create_subscription(Bool, t.estop, self._on_estop, latched)
        self.create_subscription(EpisodeStatus, t.episode_status, self._on_episode, 10)
        self.create_service(SetMode, t.set_mode, self._on_set_mode)

        self._cmd = JointCommand()
        self._cmd.joint_names = list(cfg.robot.joint_names)
        self._last_tick_s: float | None = None
        self._period_ms = 0.0
        self._compute_us = 0.0
        self._missed = 0
        self._last_status_s = -1e9
        self._last_mode = self.core.modes.mode
        self._reject_logged: dict[str, int] = {}
        self._last_refusal = ""
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="control_loop", daemon=True)
        if start_loop:
            self._thread.start()

    # -- parameters ---------------------------------------------------------------------------------------------------
    def _read_parameters(self):
        defaults = defaults_flat()
        for name, value in defaults.items():
            if not self.has_parameter(name):
                self.declare_parameter(name, list(value) if isinstance(value, tuple) else value)
        values = {}
        unknown = []
        for name in self.list_parameters([], 0).names:
            if name in BUILTIN_PARAMETERS or name.startswith("qos_overrides."):
                continue
            if name not in defaults:
                unknown.append(name)
                continue
            v = self.get_parameter(name).value
            values[name] = list(v) if isinstance(v, (array.array, list, tuple)) else v
        if unknown:
            raise ValueError(f"unknown controller parameters {sorted(unknown)}")
        return config_from_flat(values)

    # -- time ------------------------------------------------------------------------------------------------------------
    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _received_s(self, info) -> float:
        """When the middleware received a sensor message, on the node's clock: what staleness is measured from.

        The callback's own time would make a message that waited in the queue look fresh: a controller whose
        Python threads stalled for a second behind a sensor source that died meanwhile then ran the policy on that
        second-old state for one more staleness limit (seen in CI when sim_node was killed). On the wall clock
        the middleware's receipt stamp (system clock, the same clock) is used as it is. Under use_sim_time it is
        not: the ROS clock stops and runs with the simulator, a wall-time wait does not map onto it, and a dead
        simulator stops the clock, which trips the controller by itself (sim_clock_timeout_s).
        """
        now = self._now_s()
        received_ns = info.get("received_timestamp", 0) if isinstance(info, dict) else 0
        if self._sim_time or not received_ns:
            return now
        return now - max(0.0, (time.time_ns() - received_ns) * 1e-9)

    # -- subscriptions ------------------------------------------------------------------------------------------------
    def _log_rejection(self, source: str, reason: str | None) -> None:
        if reason is None:
            return
        n = self._reject_logged.get(source, 0) + 1
        self._reject_logged[source] = n
        if n & (n - 1) == 0:  # 1st, 2nd, 4th, 8th ...: visible without flooding at the sensor rate
            self.get_logger().warning(f"rejected input ({n} so far from {source}): {reason}")

    @_guarded
    def _on_joint_state(self, msg: JointState, info: dict) -> None:
        with self._lock:
            reason = self.core.on_joint_state(msg.name, msg.position, msg.velocity, self._received_s(info),
                                              stamp_s=_seconds(msg.header.stamp))
        self._log_rejection("joint_states", reason)

    @_guarded
    def _on_imu(self, msg: Imu, info: dict) -> None:
        o, w = msg.orientation, msg.angular_velocity
        with self._lock:
            reason = self.core.on_imu((o.x, o.y, o.z, o.w), (w.x, w.y, w.z), self._received_s(info),
                                      stamp_s=_seconds(msg.header.stamp))
        self._log_rejection("imu", reason)

    @_guarded
    def _on_heightmap(self, msg: HeightMap, info: dict, region: str) -> None:
        p = msg.origin.position
        with self._lock:
            reason = self.core.on_heightmap(
                region, msg.rows, msg.cols, msg.resolution, (p.x, p.y), msg.heights, self._received_s(info), msg.region
            )
        self._log_rejection(region, reason)

    @_guarded
    def _on_odom(self, msg: Odometry, info: dict) -> None:
        p, o, v = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear
        with self._lock:  # nav_msgs/Odometry's twist is in child_frame_id (the base): already body frame
            reason = self.core.on_odom((p.x, p.y, p.z), (o.x, o.y, o.z, o.w), (v.x, v.y, v.z), self._received_s(info))
        self._log_rejection("odom", reason)

    @_guarded
    def _on_cmd_vel(self, msg: Twist) -> None:
        with self._lock:
            clipped = self.core.cmd_vel_clipped
            reason = self.core.on_cmd_vel(msg.linear.x, msg.linear.y, msg.angular.z)
            n, note = self.core.cmd_vel_clipped, self.core.last_cmd_vel_clip
        self._log_rejection("cmd_vel", reason)
        if n > clipped and n & (n - 1) == 0:  # 1st, 2nd, 4th ...
            self.get_logger().warning(f"{note} ({n} so far)")

    @_guarded
    def _on_goal(self, msg: PoseStamped) -> None:
        with self._lock:
            reason = self.core.on_goal(msg.pose.position.x, msg.pose.position.y)
        self._log_rejection("goal_pose", reason)

    @_guarded
    def _on_estop(self, msg: Bool) -> None:
        with self._lock:
            result = self.core.on_estop(bool(msg.data), self._now_s())
        if result:
            self.get_logger().error(f"E-STOP: {result}")

    @_guarded
    def _on_episode(self, msg: EpisodeStatus) -> None:
        with self._lock:
            result = self.core.on_episode(msg.episode_index, self._now_s(),
                                          started_at_s=_seconds(msg.header.stamp) - msg.sim_time)
        if result:
            self.get_logger().info(f"episode {msg.episode_index}: {result}")

    @_guarded
    def _on_set_mode(self, request: SetMode.Request, response: SetMode.Response) -> SetMode.Response:
        with self._lock:
            result = self.core.request_mode(request.mode, self._now_s())
        response.success, response.message = bool(result.ok), result.message
        # separate call sites: rclpy refuses one call site logging at two severities
        if result.ok:
            self.get_logger().info(f"set_mode {request.mode!r}: {result.message}")
        else:
            self.get_logger().warning(f"set_mode {request.mode!r} refused: {result.message}")
        return response

    # -- the control loop ------------------------------------------------------------------------------------------
    def _sleep_until_sim(self, deadline_s: float) -> bool:
        """Wait for the ROS clock to reach deadline_s; False if it jumped back (the simulator restarted its clock).

        A clock that stops (the simulator died or was paused) would stop the ticks, and with them every staleness
        check: after sim_clock_timeout_s of wall time without the clock moving, the controller trips to DAMPING and
        sends the damping command.
        """
        start = self._now_s()
        last_moved, last_value, tripped = time.monotonic(), start, False
        timeout = self.config.sim_clock_timeout_s
        while self._running:
            now = self._now_s()
            if now >= deadline_s:
                return True
            if now < start - 1e-9:
                return False
            if now != last_value:
                last_moved, last_value = time.monotonic(), now
            elif timeout > 0.0 and not tripped and time.monotonic() - last_moved > timeout:
                tripped = True
                self._on_clock_stopped(time.monotonic() - last_moved)
            # wall sleep of the remaining sim time: right when the sim runs in real time, re-checked when slower
            time.sleep(min(max(deadline_s - now, 2e-4), 0.002))
        return False

    def _on_clock_stopped(self, stalled_s: float) -> None:
        from .supervisor import Trip

        with self._lock:
            mode = self.core.modes.mode
            if mode.name in ("STAND", "POLICY"):
                trip = self.core.supervisor.record(
                    Trip("stale", f"the ROS clock (/clock) stopped for {stalled_s:.2f} s of wall time"))
                self.core.modes.trip(str(trip), self._now_s())
        if mode.name in ("STAND", "POLICY"):
            self.get_logger().error(f"safety trip -> damping: /clock stopped for {stalled_s:.2f} s (wall)")
            self._tick()  # publishes the damping command and the status at once

    def _set_priority(self) -> None:
        prio = self.config.realtime_priority
        if prio <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))  # 0: this (the control) thread
            self.get_logger().info(f"control thread runs SCHED_FIFO priority {prio}")
        except (OSError, AttributeError) as exc:
            self.get_logger().warning(f"realtime_priority {prio} not granted ({exc}); normal scheduling")

    def _loop(self) -> None:
        self._set_priority()
        period = self.core.control_period_s
        if self._sim_time:
            deadline = self._now_s() + period
        else:
            deadline = time.monotonic() + period
        while self._running and rclpy.ok(context=self.context):
            if self._sim_time:
                if not self._sleep_until_sim(deadline):
                    deadline = self._now_s() + period
                    continue
                wall_now = self._now_s()
            else:
                delay = deadline - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                wall_now = time.monotonic()
            try:
                self._tick()
            except Exception as exc:  # a bug must not stop the commands: damping, and say what happened
                if not (self._running and rclpy.ok(context=self.context)):
                    break  # shutting down: the publishers are gone
                self.get_logger().error(f"control tick failed: {type(exc).__name__}: {exc}")
                with self._lock:
                    self.core.modes.trip(f"internal: {type(exc).__name__}: {exc}", self._now_s())
            deadline += period
            if wall_now - deadline > period:  # overran by more than a period: skip ahead instead of bursting
                missed = int((wall_now - deadline) // period)
                self._missed += missed
                # a stall this long lets a robot's (or sim_node's) command timeout fire: say so, with its size
                self.get_logger().warning(f"control loop stalled: {1e3 * (wall_now - deadline + period):.0f} ms "
                                          f"since the tick was due, {missed} tick(s) skipped", throttle_duration_sec=1.0)
                deadline = wall_now + period

    def _tick(self) -> None:
        stamp = self.get_clock().now()  # one clock read: the tick's time and the command's stamp
        now = stamp.nanoseconds * 1e-9
        with self._lock:
            result = self.core.tick(now)
        cmd = result.command
        if cmd is None:  # PASSIVE before the first joint state: nothing to command yet
            return
        msg = self._cmd
        msg.header.stamp = stamp.to_msg()
        msg.position = cmd.position.tolist()  # lists convert faster than array.array(ndarray) here
        msg.velocity = cmd.velocity.tolist()
        msg.kp = cmd.kp.tolist()
        msg.kd = cmd.kd.tolist()
        msg.effort = cmd.effort.tolist()
        self.cmd_pub.publish(msg)
        if self._last_tick_s is not None:
            self._period_ms = 1e3 * (now - self._last_tick_s)
        self._last_tick_s = now
        self._compute_us = 1e6 * result.compute_s
        for text in result.transitions:
            self.get_logger().info(text)
        # the reason text carries ages in ms that change every tick: compare up to the first "(" to log changes only
        refusal_kind = result.refusal.split("(")[0]
        if result.refusal and refusal_kind != self._last_refusal:
            self.get_logger().warning(f"autostart: POLICY refused: {result.refusal}")
        self._last_refusal = refusal_kind
        if result.trip is not None:
            self.get_logger().error(f"safety trip -> damping: {result.trip}")
        # half a control period of slack: five 0.02 s ticks sum to just under 0.1 s in floating point
        due = now - self._last_status_s >= self.config.status_period_s - 0.5 * self.core.control_period_s
        if result.mode != self._last_mode or due:
            self._last_mode = result.mode
            self._last_status_s = now
            self._publish_status()

    def _publish_status(self) -> None:
        core = self.core
        sup = core.supervisor
        s = ControllerStatus()
        s.header.stamp = self.get_clock().now().to_msg()
        s.mode = int(core.modes.mode)
        s.last_trip_reason = "" if sup.last_trip is None else str(sup.last_trip)
        s.trip_count = sup.trip_count
        s.policy_id = self.policy_id
        s.stage = -1 if core.contract is None else int(core.contract.stage)
        s.tick_period_ms = float(self._period_ms)
        s.tick_compute_us = float(self._compute_us)
        s.clamp_count = core.action_clip_ticks
        self.status_pub.publish(s)

        d = DiagnosticStatus()
        d.name = f"{NODE_NAME}: mode and safety"
        d.hardware_id = "jumper_policy"
        mode = core.modes.mode
        if core.policy_problems or mode == Mode.DAMPING:
            d.level = DiagnosticStatus.ERROR
        elif core.rejected or sup.torque_clamp_count or self._missed:
            d.level = DiagnosticStatus.WARN
        else:
            d.level = DiagnosticStatus.OK
        d.message = mode.label + (f" ({core.modes.damping_reason})" if mode == Mode.DAMPING else "")
        values = {
            "mode": mode.label,
            "policy": self.policy_id or "none",
            "policy_problems": " | ".join(core.policy_problems),
            "trip_count": sup.trip_count,
            "last_trip": "" if sup.last_trip is None else str(sup.last_trip),
            "estop_latched": sup.estop_latched,
            "position_clamps": sup.position_clamp_count,
            "torque_clamps": sup.torque_clamp_count,
            "action_clip_ticks": core.action_clip_ticks,
            "cmd_vel_clipped": core.cmd_vel_clipped,
            "rejected_inputs": json.dumps(core.rejected, sort_keys=True),
            "last_rejection": core.last_rejection,
            "tick_period_ms": f"{self._period_ms:.3f}",
            "tick_compute_us": f"{self._compute_us:.1f}",
            "missed_deadlines": self._missed,
            "callback_errors": self._callback_errors,
            "use_sim_time": self._sim_time,
        }
        d.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray()
        arr.header.stamp = s.header.stamp
        arr.status = [d]
        self.diag_pub.publish(arr)

    def destroy_node(self) -> None:
        self._running = False
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout=1.0)
        super().destroy_node()


def main(args=None) -> None:
    sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
    stop = init_with_stop_flag(args)  # SIGINT/SIGTERM only set a flag (jumper_policy/stopping.py says why)
    try:
        node = ControllerNode()
    except ValueError as exc:  # bad parameters: one clear start-up error, no traceback
        rclpy.logging.get_logger(NODE_NAME).fatal(f"cannot start: {exc}")
        rclpy.try_shutdown()
        raise SystemExit(2) from None
    try:
        spin_until(node, stop)
    finally:
        node.get_logger().info("stopping")
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
