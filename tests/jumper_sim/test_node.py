"""sim_node over real DDS, between processes: this test is the controller's side (a probe node of its own).

One lockstep sim_node serves most checks (types, names, frames, sim-time rates, bad commands rejected while the
sim keeps running, command timeout -> damping, pause/step, reset); bad parameters are checked on short-lived ones.
"""

from __future__ import annotations

import collections
import math
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
try:
    from jumper_msgs.msg import EpisodeStatus, HeightMap, JointCommand
    from jumper_msgs.srv import ResetSim
except ImportError:  # outside the ROS environment jumper_msgs is only the source folder
    pytest.skip("jumper_msgs not built/sourced: run through scripts/with_ros.sh (make test)", allow_module_level=True)
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from jumper_sim import robot  # noqa: E402

DT = 0.002


def _seconds(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


@pytest.fixture
def launcher(repo_root, tmp_path, ros_domain_id):
    sys.path.insert(0, str(repo_root / "scripts"))
    from jumper_launch import Launcher

    with Launcher(domain_id=ros_domain_id, log_dir=tmp_path / "logs") as launcher:
        yield launcher
    sys.path.remove(str(repo_root / "scripts"))


class Probe:
    """Subscribes to everything sim_node publishes, records it, and holds the service clients."""

    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("sim_probe", context=self.context)
        self.lock = threading.Lock()
        self.msgs: dict[str, list] = collections.defaultdict(list)
        sensor = qos_profile_sensor_data
        reliable = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        for topic, kind, qos in (("/joint_states", JointState, sensor), ("/imu", Imu, sensor),
                                 ("/heightmap/body", HeightMap, sensor), ("/heightmap/foot", HeightMap, sensor),
                                 ("/odom", Odometry, sensor), ("/clock", Clock, reliable),
                                 ("/episode_status", EpisodeStatus, reliable)):
            self.node.create_subscription(kind, topic, lambda m, t=topic: self._record(t, m), qos)
        self.cmd_pub = self.node.create_publisher(JointCommand, "/joint_command",
                                                  QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))
        self.reset = self.node.create_client(ResetSim, "/sim/reset")
        self.pause = self.node.create_client(SetBool, "/sim/pause")
        self.step = self.node.create_client(Trigger, "/sim/step")
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = False
        self.thread = threading.Thread(target=self._spin_loop, daemon=True)
        self.thread.start()

    def _record(self, topic: str, msg) -> None:
        with self.lock:
            self.msgs[topic].append(msg)

    def take(self, topic: str) -> list:
        with self.lock:
            return list(self.msgs[topic])

    def clear(self) -> None:
        with self.lock:
            self.msgs.clear()

    def clock(self) -> float:
        clocks = self.take("/clock")
        return _seconds(clocks[-1].clock) if clocks else -1.0

    def call(self, client, request, timeout_s: float = 10.0):
        assert client.wait_for_service(timeout_sec=timeout_s), f"service {client.srv_name} not available"
        future = client.call_async(request)
        deadline = time.monotonic() + timeout_s
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        assert future.done(), f"no answer from {client.srv_name}"
        return future.result()

    def command(self, names=robot.JOINT_NAMES, q=robot.DEFAULT_JOINT_POS, kp=30.0, kd=1.0, n=12,
                stamp_s: float = 0.0) -> None:
        msg = JointCommand()
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), int(round((stamp_s % 1.0) * 1e9))
        msg.joint_names = list(names)
        msg.position = [float(v) for v in q][:n]
        msg.velocity = [0.0] * n
        msg.kp = [kp] * n
        msg.kd = [kd] * n
        msg.effort = [0.0] * n
        self.cmd_pub.publish(msg)

    def _spin_loop(self) -> None:
        # spin_once with a stop flag: close() ends the loop before rclpy shuts down (a spin() left running on a
        # shut-down context can busy-loop with the GIL and stall the teardown)
        while not self._stop:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self._stop = True
        self.thread.join(timeout=2.0)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def probe():
    p = Probe()
    yield p
    p.close()


def _wait(predicate, timeout_s: float, what: str, launcher=None) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        if launcher is not None:
            launcher.check_alive()
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def _check_spacing(stamps: list[float], period_s: float, what: str) -> None:
    """Sim-time stamps of a topic come on a grid of period_s; best-effort delivery may skip some, never add."""
    diffs = np.diff(np.array(stamps))
    assert diffs.size >= 5, f"too few {what} messages: {len(stamps)}"
    steps = diffs / period_s
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-6, err_msg=f"{what} stamps off the {period_s} s grid")
    assert np.min(np.round(steps)) == 1, f"{what}: no two consecutive messages {period_s} s apart"


def test_sim_node_topics_rates_commands_and_services(launcher, probe, repo_root):
    proc = launcher.start("jumper_sim", "sim_node", params_file=repo_root / "config" / "sim.yaml",
                          params={"clock_mode": "lockstep"})
    _wait(lambda: probe.take("/joint_states") and probe.take("/heightmap/foot") and probe.take("/odom")
          and probe.take("/episode_status"), 20.0, "sim_node's topics", launcher)

    # types as the graph reports them
    types = dict(probe.node.get_topic_names_and_types())
    expected = {"/joint_states": "sensor_msgs/msg/JointState", "/imu": "sensor_msgs/msg/Imu",
                "/heightmap/body": "jumper_msgs/msg/HeightMap", "/heightmap/foot": "jumper_msgs/msg/HeightMap",
                "/odom": "nav_msgs/msg/Odometry", "/clock": "rosgraph_msgs/msg/Clock",
                "/episode_status": "jumper_msgs/msg/EpisodeStatus", "/joint_command": "jumper_msgs/msg/JointCommand"}
    for topic, kind in expected.items():
        assert types.get(topic) == [kind], f"{topic}: {types.get(topic)}"

    # names, frames and sizes
    joint_state = probe.take("/joint_states")[-1]
    assert tuple(joint_state.name) == robot.JOINT_NAMES
    assert len(joint_state.position) == len(joint_state.velocity) == len(joint_state.effort) == 12
    imu = probe.take("/imu")[-1]
    assert imu.header.frame_id == "imu"
    assert math.isclose(sum(v * v for v in (imu.orientation.x, imu.orientation.y, imu.orientation.z,
                                            imu.orientation.w)), 1.0, rel_tol=1e-6)
    odom = probe.take("/odom")[-1]
    assert odom.header.frame_id == "odom" and odom.child_frame_id == "base"
    body, foot = probe.take("/heightmap/body")[-1], probe.take("/heightmap/foot")[-1]
    assert body.header.frame_id == foot.header.frame_id == "base_yaw"
    assert body.region == HeightMap.REGION_BODY and foot.region == HeightMap.REGION_FOOT
    assert len(body.heights) == body.rows * body.cols and len(foot.heights) == foot.rows * foot.cols
    # on the plane every sample is the ground (0) minus the base height
    np.testing.assert_allclose(body.heights, -odom.pose.pose.position.z, atol=0.03)
    status = probe.take("/episode_status")[-1]
    assert status.terrain_type == "plane" and status.termination == EpisodeStatus.TERMINATION_NONE

    # rates in sim time: joint states and IMU every physics step, odometry and heightmaps every 10
    probe.clear()
    _wait(lambda: len(probe.take("/odom")) > 20, 20.0, "odometry", launcher)
    _check_spacing([_seconds(m.header.stamp) for m in probe.take("/joint_states")], DT, "JointState")
    _check_spacing([_seconds(m.header.stamp) for m in probe.take("/imu")], DT, "Imu")
    _check_spacing([_seconds(m.header.stamp) for m in probe.take("/odom")], 10 * DT, "Odometry")
    _check_spacing([_seconds(m.header.stamp) for m in probe.take("/heightmap/body")], 10 * DT, "HeightMap")
    clocks = [_seconds(m.clock) for m in probe.take("/clock")]
    assert np.all(np.diff(clocks) > 0), "/clock must be monotonic"

    # bad commands: rejected, counted, logged with a throttle (1st, 2nd, 4th, ...), the sim keeps running
    bad = [dict(names=list(robot.JOINT_NAMES[:-1]) + ["FR_toe_joint"]),
           dict(q=[math.nan] + list(robot.DEFAULT_JOINT_POS[1:])), dict(kp=-1.0), dict(n=11)]
    def rejected_and_logged(command, message):
        # the subscription keeps the last command only, so a busy sim may never take one off its queue: resend
        # until it was taken (the 1st and 2nd rejections are logged), which counts it exactly once
        if message in proc.tail(200):
            return True
        probe.command(**command)
        time.sleep(0.1)
        return False

    for command, message in zip(bad[:2], ("unknown joint names", "position contains NaN or Inf")):
        _wait(lambda: rejected_and_logged(command, message), 10.0, f"the rejection {message!r}", launcher)
    for command in bad[2:]:
        probe.command(**command)
        time.sleep(0.1)

    def fourth_logged() -> bool:
        # a busy sim may take a command off its depth-1 queue after the next one replaced it: resend the last
        if "(4 so far)" in proc.tail(200):
            return True
        probe.command(**bad[-1])
        time.sleep(0.1)
        return False

    _wait(fourth_logged, 10.0, "the 4th rejection warning", launcher)
    before = probe.clock()
    _wait(lambda: probe.clock() > before + 0.5, 10.0, "the clock to keep advancing", launcher)
    log = proc.tail(200)
    assert "unknown joint names ['FR_toe_joint']" in log and "position contains NaN or Inf" in log
    assert "position has 11 entries for 12 joint names" in log and "kp has negative gains" not in log

    # a good command is applied; then silence: damping after command_timeout_s of sim time
    probe.command(kp=30.0, kd=1.0)
    _wait(lambda: "damping" in proc.tail(200), 10.0, "damping after the command timeout", launcher)

    # pause and step
    assert probe.call(probe.pause, SetBool.Request(data=True)).success
    time.sleep(0.3)
    paused_at = probe.clock()
    time.sleep(0.5)
    assert probe.clock() == paused_at, "clock moved while paused"
    reply = probe.call(probe.step, Trigger.Request())
    assert reply.success, reply.message
    _wait(lambda: probe.clock() >= paused_at + 10 * DT - 1e-9, 10.0, "the step", launcher)
    time.sleep(0.3)
    assert probe.clock() == pytest.approx(paused_at + 10 * DT, abs=1e-9)
    assert probe.call(probe.pause, SetBool.Request(data=False)).success

    # reset onto a terrain; a bad one is refused and the node stays up
    reply = probe.call(probe.reset, ResetSim.Request(terrain_type="T1_balancing", level=2, seed=5))
    assert reply.success, reply.message
    _wait(lambda: any(s.terrain_type == "T1_balancing" and s.level == 2 and s.seed == 5
                      for s in probe.take("/episode_status")), 10.0, "the new episode's status", launcher)
    assert math.isfinite(probe.take("/episode_status")[-1].distance_to_goal)
    # a command stamped (sim time) before the reset was computed from the old episode: ignored, said once
    reset_clock = probe.clock()
    probe.command(stamp_s=max(0.01, reset_clock - 0.5))
    _wait(lambda: "before the reset" in proc.tail(200), 10.0, "the stale command note", launcher)
    reply = probe.call(probe.reset, ResetSim.Request(terrain_type="T9_lava"))
    assert not reply.success and "unknown terrain kind 'T9_lava'" in reply.message
    before = probe.clock()
    _wait(lambda: probe.clock() > before + 0.1, 10.0, "the clock after a refused reset", launcher)
    launcher.check_alive()


@pytest.mark.parametrize("params, message", [
    ({"clock_mode": "fast"}, "clock_mode: 'fast' is not allowed; allowed: realtime, lockstep"),
    ({"sim.physics.kpp": 1.0}, "unknown sim_node parameters ['sim.physics.kpp']"),
    ({"terrain": "T9_lava"}, "unknown terrain kind 'T9_lava'"),
])
def test_bad_parameters_stop_the_node_with_one_clear_line(launcher, params, message):
    proc = launcher.start("jumper_sim", "sim_node", params=params)
    try:
        code = proc.popen.wait(timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail(f"sim_node kept running with {params}")
    log = proc.tail(50)
    assert code == 2, log
    lines = [line for line in log.splitlines() if "configuration error" in line]
    assert len(lines) == 1 and message in lines[0], log
    assert "Traceback" not in log


def test_realtime_clock_never_runs_ahead_of_the_wall_clock(launcher, probe):
    """Sim time never gets ahead of the wall time since the node started. It may fall behind on a loaded machine
    (the benchmark measures by how much) and then catch up, faster than real time for a while: the pacing is
    anchored to the loop's start, so a window of 2 s may hold more than 2 s of sim time (CI saw 2.28 s)."""
    wall_launch = time.monotonic()  # before the node's own start: its clock starts later, at 0
    launcher.start("jumper_sim", "sim_node", params={"clock_mode": "realtime"})
    _wait(lambda: probe.clock() > 0.2, 20.0, "the clock", launcher)
    sim_start = probe.clock()
    time.sleep(2.0)
    sim_now, wall_since_launch = probe.clock(), time.monotonic() - wall_launch
    assert sim_now > sim_start, "the clock stopped"
    assert sim_now <= wall_since_launch + 0.05, (sim_now, wall_since_launch)


def test_course_goal_on_request(launcher, probe):
    """publish_course_goal: the stage-3 course's goal strip centre on /goal_pose in the world frame, what a
    goal-reaching controller is sent; off (the default) nothing is published there."""
    from geometry_msgs.msg import PoseStamped

    from jumper_sim import terrain

    goals = []
    probe.node.create_subscription(PoseStamped, "/goal_pose", goals.append,
                                   QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    course = terrain.course_config_path(3)
    launcher.start("jumper_sim", "sim_node", params={"terrain": "T5_gap", "level": 2, "clock_mode": "lockstep",
                                                     "terrain_config_path": str(course), "publish_course_goal": True})
    _wait(lambda: len(goals) >= 3, 30.0, "/goal_pose", launcher)
    expected = terrain.make_terrain("T5_gap", 2, 0, terrain.load_terrain_config(course)).goal.centre_xy_m
    assert expected[0] == pytest.approx(8.0)  # spawn at the 4 m platform's centre, goal strip 9-11 m on the tile
    last = goals[-1]
    assert (last.pose.position.x, last.pose.position.y) == pytest.approx(expected)
    assert last.header.frame_id == "odom" and last.pose.orientation.w == 1.0


def test_no_course_goal_by_default(launcher, probe):
    from geometry_msgs.msg import PoseStamped

    goals = []
    probe.node.create_subscription(PoseStamped, "/goal_pose", goals.append,
                                   QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    launcher.start("jumper_sim", "sim_node", params={"terrain": "T5_gap", "clock_mode": "lockstep"})
    _wait(lambda: len(probe.take("/episode_status")) >= 5, 30.0, "/episode_status", launcher)
    assert goals == []


def test_episode_status_says_why_the_episode_ended(launcher, probe):
    """termination_reason: sim_node's words for the termination (here the monopedal rule broken at once by a
    robot standing on four feet), empty while an episode runs."""
    launcher.start("jumper_sim", "sim_node", params={"clock_mode": "lockstep",
                                                     "sim.termination.allowed_feet": ["FL"]})

    def ended():
        return [m for m in probe.take("/episode_status") if m.termination]

    _wait(lambda: ended(), 30.0, "a terminated episode on /episode_status", launcher)
    last = ended()[-1]
    assert last.termination == EpisodeStatus.TERMINATION_FORBIDDEN_CONTACT
    assert last.termination_reason == "ground contact of FR, RR, RL", last.termination_reason
    assert all(m.termination_reason == "" for m in probe.take("/episode_status") if not m.termination)


def test_lockstep_period_waits_for_the_first_command_too(launcher, probe):
    """Before any command the sim stops at each period boundary for at most lockstep_timeout_s: a controller still
    starting finds the sim where it left it; without one the sim crawls on (one period per timeout)."""
    period, timeout = 0.02, 0.25
    launcher.start("jumper_sim", "sim_node", params={"clock_mode": "lockstep", "lockstep_period_s": period,
                                                     "lockstep_timeout_s": timeout})
    _wait(lambda: probe.clock() >= 2 * period - 1e-9, 20.0, "the second period boundary", launcher)
    start = probe.clock()
    time.sleep(2.0)
    advanced = probe.clock() - start
    # 2 s of waiting at 0.25 s per boundary: about 8 periods (a loaded machine may take fewer), never free running
    assert period - 1e-9 <= advanced <= (2.0 / timeout + 2) * period + 1e-9, advanced
    launcher.check_alive()


def test_lockstep_period_waits_for_each_command(launcher, probe):
    period = 0.02
    proc = launcher.start("jumper_sim", "sim_node", params={"clock_mode": "lockstep", "lockstep_period_s": period,
                                                            "lockstep_timeout_s": 30.0, "command_timeout_s": 10.0})
    # the sim waits at its first period boundary for a command
    _wait(lambda: probe.clock() >= period - 1e-9, 20.0, "the first period boundary", launcher)
    time.sleep(0.3)
    assert probe.clock() == pytest.approx(period, abs=1e-9), "the sim ran on before the first command"
    # meanwhile /clock goes out again (every 0.1 s, until the first command): how a controller starting now
    # learns the time
    repeats = [m for m in probe.take("/clock") if abs(_seconds(m.clock) - period) < 1e-9]
    assert len(repeats) >= 2, f"/clock at the boundary heard {len(repeats)} time(s)"
    # a command can be lost while sim_node's reader is still matching the probe's writer (seen in CI even after
    # the publisher counted the subscription): commands go out until one has released a period
    deadline = time.monotonic() + 30.0
    while True:
        before = probe.clock()
        probe.command()
        time.sleep(0.5)
        if probe.clock() > before:
            break
        assert time.monotonic() < deadline, "no command released the sim: lockstep did not engage"
        launcher.check_alive()
    held = []
    for _ in range(4):
        probe.command()
        time.sleep(0.5)  # a slow controller: without lockstep the sim would run ~3 s of sim time meanwhile
        held.append(probe.clock())
        time.sleep(0.3)
        assert probe.clock() == held[-1], "the sim ran on without a new command"
    # every (unstamped) command releases exactly one period from its arrival
    np.testing.assert_allclose(np.diff(held), period, atol=1e-9)
    # a stamped command (a controller on /clock) sets the next stop at its stamp + one period
    stamp = held[-1] - 0.006
    msg = JointCommand()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int(round((stamp % 1.0) * 1e9))
    msg.joint_names = list(robot.JOINT_NAMES)
    msg.position = [float(v) for v in robot.DEFAULT_JOINT_POS]
    msg.velocity, msg.kp, msg.kd, msg.effort = [0.0] * 12, [30.0] * 12, [1.0] * 12, [0.0] * 12
    probe.cmd_pub.publish(msg)
    time.sleep(0.5)
    assert probe.clock() == pytest.approx(stamp + period, abs=DT / 2)
    launcher.check_alive()
    assert "damping" not in proc.tail(50)


def test_offscreen_video_on_request(launcher, probe, tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)  # headless even on a desktop: no viewer window, EGL rendering
    video = tmp_path / "sim.gif"
    proc = launcher.start("jumper_sim", "sim_node", params={"clock_mode": "lockstep", "video_path": str(video),
                                                            "video_fps": 50.0, "viewer": True})
    _wait(lambda: probe.clock() > 0.2 or "no video" in proc.tail(50), 30.0, "0.2 s of sim time", launcher)
    if "no video" in proc.tail(50):
        pytest.skip(f"offscreen rendering unavailable here: {proc.tail(5)}")
    assert launcher.stop(proc, timeout_s=30.0) == 0
    assert f"video written to {video}" in proc.tail(20)
    assert "viewer asked for but there is no DISPLAY: running headless" in proc.tail(50)
    from PIL import Image

    with Image.open(video) as image:
        assert image.n_frames >= 10 and image.size == (320, 240)
