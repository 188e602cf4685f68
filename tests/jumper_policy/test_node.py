"""The controller node over real DDS, between processes, with this test standing in for the robot.

Commands come at the contract's rate, the node stands up and runs the policy by itself (autostart), goes to
DAMPING when the sensors stop, and a bad model is refused (the node stays up, POLICY is unavailable, and says why).
"""

from __future__ import annotations

import math
import sys
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
try:
    from jumper_msgs.msg import ControllerStatus, JointCommand
    from jumper_msgs.srv import SetMode
except ImportError:  # outside the ROS environment `jumper_msgs` is only the source folder
    pytest.skip("jumper_msgs not built/sourced: run through scripts/with_ros.sh (make test)", allow_module_level=True)
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402

from jumper_policy.contract import ObservationTerm  # noqa: E402


@pytest.fixture
def launcher(repo_root, tmp_path, ros_domain_id):
    sys.path.insert(0, str(repo_root / "scripts"))
    from jumper_launch import Launcher

    with Launcher(domain_id=ros_domain_id, log_dir=tmp_path / "logs") as launcher:
        yield launcher
    sys.path.remove(str(repo_root / "scripts"))


def _flat_contract(contract_factory, **overrides):
    """A stage-1 style contract (no heightmaps), like the trainer's flat-ground policies."""
    terms = (
        ObservationTerm("base_ang_vel", 3, scale=0.25), ObservationTerm("projected_gravity", 3),
        ObservationTerm("velocity_command", 3), ObservationTerm("joint_pos_rel", 12),
        ObservationTerm("joint_vel", 12, scale=0.05), ObservationTerm("last_action", 12),
    )
    return contract_factory(stage=1, observation_terms=terms, height_grid_body=None, height_grid_foot=None, **overrides)


class FakeRobot:
    """Publishes JointState and Imu at 200 Hz (names in a driver's own order) and records what comes back."""

    def __init__(self, joint_names, sim_speed: float | None = None) -> None:
        rclpy.init()
        self.node = rclpy.create_node("fake_robot")
        self.sim_speed = sim_speed  # publish /clock at this fraction of real time (None: no sim clock)
        self.sim_speed_stopped = False  # True: /clock stops, as when a simulator dies
        self.sim_time_s = 0.0
        if sim_speed is not None:
            from rosgraph_msgs.msg import Clock

            self.clock_pub = self.node.create_publisher(Clock, "/clock", 10)
        self.names = list(reversed(joint_names))
        self.q = np.array([0.0, 0.9, -1.8] * 4)[::-1].copy()
        self.js_pub = self.node.create_publisher(JointState, "/joint_states", qos_profile_sensor_data)
        self.imu_pub = self.node.create_publisher(Imu, "/imu", qos_profile_sensor_data)
        self.commands: list[tuple[float, JointCommand]] = []
        self.status: list[ControllerStatus] = []
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(JointCommand, "/joint_command", self._on_cmd, reliable)
        self.node.create_subscription(ControllerStatus, "/controller_status", self.status.append, 10)
        self.set_mode = self.node.create_client(SetMode, "/controller/set_mode")
        from diagnostic_msgs.msg import DiagnosticArray

        self.diagnostics: list = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, 10)
        self.sending = True
        self._stop = False
        self._executor = rclpy.executors.SingleThreadedExecutor()
        self._executor.add_node(self.node)
        self._spin = threading.Thread(target=self._spin_loop, daemon=True)
        self._spin.start()
        self._pub = threading.Thread(target=self._publish_loop, daemon=True)
        self._pub.start()

    def _spin_loop(self) -> None:
        # spin_once with a stop flag instead of executor.spin(): close() ends the loop before it shuts rclpy down
        # (a spin() still running on a shut-down context busy-looped with the GIL and stalled the test's teardown)
        while not self._stop:
            self._executor.spin_once(timeout_sec=0.05)

    def _on_cmd(self, msg: JointCommand) -> None:
        self.commands.append((time.monotonic(), msg))

    def _publish_loop(self) -> None:
        deadline = time.monotonic()
        while not self._stop:
            deadline += 0.005
            time.sleep(max(0.0, deadline - time.monotonic()))
            if self.sim_speed is not None and not self.sim_speed_stopped:
                from rosgraph_msgs.msg import Clock

                self.sim_time_s += 0.005 * self.sim_speed
                sec = int(self.sim_time_s)
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = sec, int(round((self.sim_time_s - sec) * 1e9))
                self.clock_pub.publish(msg)
            if not self.sending:
                continue
            js = JointState(name=self.names, position=self.q.tolist(), velocity=[0.0] * 12)
            js.header.stamp = self.node.get_clock().now().to_msg()
            imu = Imu()
            imu.orientation.w = 1.0
            imu.header.stamp = js.header.stamp
            self.js_pub.publish(js)
            self.imu_pub.publish(imu)

    def wait(self, predicate, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return
            time.sleep(0.02)
        raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")

    def mode(self) -> int | None:
        return self.status[-1].mode if self.status else None

    def call_set_mode(self, mode: str) -> SetMode.Response:
        assert self.set_mode.wait_for_service(timeout_sec=10.0), "set_mode service never appeared"
        future = self.set_mode.call_async(SetMode.Request(mode=mode))
        self.wait(future.done, 5.0, f"set_mode {mode} reply")
        return future.result()

    def close(self) -> None:
        self._stop = True
        self._pub.join(timeout=1.0)
        self._spin.join(timeout=2.0)
        self._executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown()


@pytest.fixture
def robot(contract):
    r = FakeRobot(contract.joint_names)
    yield r
    r.close()


def test_use_sim_time_ticks_on_the_sim_clock(launcher, contract, tmp_path, contract_factory, linear_policy_writer):
    """With /clock at half real time, commands are 20 ms apart in sim time and come at 25 Hz of wall time."""
    path = tmp_path / "policy.onnx"
    linear_policy_writer(path, _flat_contract(contract_factory))
    robot = FakeRobot(contract.joint_names, sim_speed=0.5)
    try:
        proc = launcher.start("jumper_policy", "controller", params={
            "policy_path": str(path), "autostart": True, "stand_duration_s": 0.2, "use_sim_time": True})
        robot.wait(lambda: robot.mode() == ControllerStatus.MODE_POLICY, 20.0, f"POLICY mode\n{proc.tail()}")
        start = len(robot.commands)
        time.sleep(2.0)
        window = [m for _, m in robot.commands[start:]]
        # the rate is read off the stamps (sim time); the count shows the ticks follow the sim clock, not the wall's
        # (at wall rate: ~100), and that commands keep coming: a starved 2-core machine (training, evals and the
        # test suite at once) delivered 17 of the 50
        assert 10 <= len(window) <= 60, f"{len(window)} commands in 2 s of wall time at half speed"
        stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in window])
        assert abs(np.median(np.diff(stamps)) - 0.02) < 0.002
        assert stamps[-1] <= robot.sim_time_s + 0.05  # stamped with sim time, not wall time
        launcher.check_alive()
    finally:
        robot.close()


def test_rate_autostart_and_damping_when_sensors_stop(launcher, robot, tmp_path, contract_factory, linear_policy_writer):
    path = tmp_path / "policy.onnx"
    linear_policy_writer(path, _flat_contract(contract_factory))
    # staleness limits of 10 periods (default 3): this test's robot publishes from a Python thread of the pytest
    # process, which paused for 75 ms once in CI (a 60 ms limit tripped in the 2 s window); sim_loss does the same
    proc = launcher.start("jumper_policy", "controller", params={
        "policy_path": str(path), "autostart": True, "stand_duration_s": 0.3,
        "supervisor.stale_joint_periods": 10.0, "supervisor.stale_imu_periods": 10.0})
    robot.wait(lambda: robot.mode() == ControllerStatus.MODE_POLICY, 20.0, f"POLICY mode\n{proc.tail()}")
    assert robot.status[-1].stage == 1 and robot.status[-1].policy_id != ""

    start = len(robot.commands)
    time.sleep(2.0)
    window = robot.commands[start:]
    # the rate is read off the command stamps (the controller's own clock); the count only shows that commands keep
    # coming (a starved 2-core machine delivers fewer than 100 in 2 s of wall time, never more than ~110)
    assert 40 <= len(window) <= 110, f"{len(window)} commands in 2 s at 50 Hz"
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in window])
    assert abs(np.median(np.diff(stamps)) - 0.02) < 0.002, np.diff(stamps)
    last = window[-1][1]
    assert list(last.joint_names) == list(contract_factory().joint_names)
    assert np.allclose(last.kp, 35.0), robot.status[-1].last_trip_reason  # still in POLICY
    assert all(math.isfinite(v) for v in last.position)

    robot.sending = False  # the robot's sensors stop
    robot.wait(lambda: robot.mode() == ControllerStatus.MODE_DAMPING, 3.0, "DAMPING after sensors stopped")
    assert "stale" in robot.status[-1].last_trip_reason
    n = len(robot.commands)
    time.sleep(0.3)
    assert len(robot.commands) > n  # still commanding, damping only
    assert max(robot.commands[-1][1].kp) == 0.0 and min(robot.commands[-1][1].kd) > 0.0

    robot.sending = True  # latched: fresh sensors alone do not leave damping
    time.sleep(0.3)
    assert robot.mode() == ControllerStatus.MODE_DAMPING
    reply = robot.call_set_mode("stand")
    assert not reply.success and "latched" in reply.message
    reply = robot.call_set_mode("reset")
    assert reply.success, reply.message
    robot.wait(lambda: robot.mode() == ControllerStatus.MODE_POLICY, 10.0, "autostart back to POLICY after reset")

    # any node can latch the e-stop (std_msgs/Bool, transient local); false does not release it
    from rclpy.qos import DurabilityPolicy
    from std_msgs.msg import Bool

    estop = robot.node.create_publisher(Bool, "/estop", QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    estop.publish(Bool(data=True))
    robot.wait(lambda: robot.mode() == ControllerStatus.MODE_DAMPING, 5.0, "DAMPING after /estop")
    assert "e-stop" in robot.status[-1].last_trip_reason
    estop.publish(Bool(data=False))
    time.sleep(0.3)
    assert robot.mode() == ControllerStatus.MODE_DAMPING
    assert max(robot.commands[-1][1].kp) == 0.0
    launcher.check_alive()


def test_bad_models_are_refused(launcher, robot, tmp_path, contract_factory, linear_policy_writer):
    wrong = tmp_path / "wrong.onnx"
    linear_policy_writer(wrong, _flat_contract(contract_factory, stance_leg="RR"))
    proc = launcher.start("jumper_policy", "controller", name="wrong_model", params={
        "policy_path": str(wrong), "stand_duration_s": 0.2})
    corrupt = tmp_path / "corrupt.onnx"
    corrupt.write_bytes(b"\x08\x01garbage" * 64)
    bad = launcher.start("jumper_policy", "controller", name="corrupt_model", params={
        "policy_path": str(corrupt), "topics.set_mode": "/other/set_mode", "topics.joint_command": "/other/joint_command",
        "topics.controller_status": "/other/controller_status"})
    robot.wait(lambda: robot.status, 20.0, f"controller status\n{proc.tail()}")
    assert robot.status[-1].stage == -1 and robot.status[-1].policy_id == ""
    reply = robot.call_set_mode("stand")
    assert reply.success, reply.message
    time.sleep(0.4)
    reply = robot.call_set_mode("policy")
    assert not reply.success and "stance_leg: policy has 'RR', controller expects 'FL'" in reply.message
    assert robot.mode() == ControllerStatus.MODE_STAND
    time.sleep(0.5)
    launcher.check_alive()  # both refused models leave the node running (commanding PASSIVE/STAND)

    # malformed sensor messages are rejected and counted, never a crash
    bad_js = [JointState(name=robot.names[:11], position=[0.0] * 11, velocity=[0.0] * 11),
              JointState(name=robot.names, position=[0.0] * 12, velocity=[0.0] * 3),
              JointState(name=robot.names, position=[float("nan")] * 12, velocity=[0.0] * 12)]
    imu = Imu()
    imu.orientation.w = 0.5
    for msg in bad_js:
        robot.js_pub.publish(msg)
    robot.imu_pub.publish(imu)
    time.sleep(0.5)

    def rejected():
        for arr in reversed(robot.diagnostics):
            for st in arr.status:
                values = {kv.key: kv.value for kv in st.values}
                if "rejected_inputs" in values and values["rejected_inputs"] != "{}":
                    return values["rejected_inputs"]
        return None
    robot.wait(lambda: rejected() is not None and "joint_states" in rejected() and "imu" in rejected(), 5.0,
               "diagnostics counting rejected inputs")
    launcher.check_alive()
    assert "policy refused" in proc.tail(200)
    assert "not a loadable ONNX model" in bad.tail(200)


def test_unknown_parameter_is_one_clear_startup_error(launcher, tmp_path):
    proc = launcher.start("jumper_policy", "controller", params={"autostrat": True, "supervisor.stale_imu": 2.0})
    proc.popen.wait(timeout=30)
    assert proc.popen.returncode == 2
    log = proc.tail(50)
    assert "cannot start: unknown controller parameters ['autostrat', 'supervisor.stale_imu']" in log
    assert "Traceback" not in log


def test_use_sim_time_damps_when_the_sim_clock_stops(launcher, contract, tmp_path, contract_factory,
                                                     linear_policy_writer):
    """A dead simulator stops /clock, and with it the ticks: the wall-clock watchdog still goes to DAMPING."""
    path = tmp_path / "policy.onnx"
    linear_policy_writer(path, _flat_contract(contract_factory))
    robot = FakeRobot(contract.joint_names, sim_speed=1.0)
    try:
        proc = launcher.start("jumper_policy", "controller", params={
            "policy_path": str(path), "autostart": True, "stand_duration_s": 0.2, "use_sim_time": True,
            "sim_clock_timeout_s": 0.5})
        robot.wait(lambda: robot.mode() == ControllerStatus.MODE_POLICY, 20.0, f"POLICY mode\n{proc.tail()}")
        robot.sim_speed_stopped = True
        robot.sending = False
        robot.wait(lambda: robot.mode() == ControllerStatus.MODE_DAMPING, 10.0, f"DAMPING\n{proc.tail()}")
        assert "clock" in robot.status[-1].last_trip_reason
        last = robot.commands[-1][1]
        assert max(last.kp) == 0.0  # the damping command went out although no tick was due
        launcher.check_alive()
    finally:
        robot.close()


def test_a_message_that_waited_in_the_queue_is_as_old_as_its_receipt(robot, tmp_path, contract_factory,
                                                                     linear_policy_writer):
    """Staleness counts from when the middleware received a sensor message, not from when its callback ran.

    The controller's Python threads stall (here: nobody spins it) while the robot publishes and then goes quiet;
    the middleware has queued the last messages meanwhile. When the callbacks run, that state is as old as the
    stall, and the first tick trips stale instead of running the policy on it (CI saw ten POLICY commands from a
    sim killed one second before, after such a stall).
    """
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.subscription import Subscription

    from jumper_policy.node import ControllerNode

    path = tmp_path / "policy.onnx"
    linear_policy_writer(path, _flat_contract(contract_factory))
    node = ControllerNode(start_loop=False, parameter_overrides=[Parameter("policy_path", value=str(path))])
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        assert all(s._callback_type is Subscription.CallbackType.WithMessageInfo for s in node.sensor_subscriptions)
        deadline = time.monotonic() + 20.0
        while "imu" not in node.core.latest.rx_s or "joint_states" not in node.core.latest.rx_s:
            assert time.monotonic() < deadline, "no sensor message reached the controller within 20 s"
            executor.spin_once(timeout_sec=0.05)
        time.sleep(0.2)  # stalled: the robot's messages queue up
        robot.sending = False
        quiet_since = time.time()
        time.sleep(0.6)
        for _ in range(50):  # the stall ends: the queued messages are taken
            executor.spin_once(timeout_sec=0.0)
        now = node.get_clock().now().nanoseconds * 1e-9
        ages = {k: now - node.core.latest.rx_s[k] for k in ("joint_states", "imu")}
        # the last message may reach the middleware a little after the flag (a loaded machine): 0.25 s of slack
        assert all(age >= now - quiet_since - 0.25 for age in ages.values()), (ages, now - quiet_since)
        trip = node.core.supervisor.check_stale(now, node.core.latest.rx_s, ["joint_states", "imu"],
                                                node.core.control_period_s)
        assert trip is not None and "joint_states" in trip.reason and "imu" in trip.reason, trip
    finally:
        executor.shutdown()
        node.destroy_node()
