"""The replay tool: recorded inputs back through a policy, compared with the recorded commands.

First on recordings written here from the controller's own core (ControllerCore driven tick by tick, its inputs and
commands serialized into MCAP as the recorder does), where every tick's inputs are known: the same policy must
replay bit for bit, a changed command or another policy must show. Then on a real closed loop: sim_node +
controller + recorder as separate processes over DDS.
"""

from __future__ import annotations

import json
import math
import pathlib
import sys

import numpy as np
import pytest

serialization = pytest.importorskip("rclpy.serialization")
try:
    from jumper_msgs.msg import HeightMap, JointCommand
except ImportError:  # outside the ROS environment jumper_msgs is only the source folder
    pytest.skip("jumper_msgs not built/sourced: run through scripts/with_ros.sh (make test)", allow_module_level=True)
from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402

from jumper_policy import replay as replay_tool  # noqa: E402
from jumper_policy.config import ControllerConfig  # noqa: E402
from jumper_policy.core import ControllerCore  # noqa: E402
from jumper_policy.modes import Mode  # noqa: E402
from jumper_policy.recorder import McapSink  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[2]
DT_S = 0.002  # sensor period of the synthetic robot
TOPIC_TYPES = {"/joint_states": "sensor_msgs/msg/JointState", "/imu": "sensor_msgs/msg/Imu",
               "/heightmap/body": "jumper_msgs/msg/HeightMap", "/heightmap/foot": "jumper_msgs/msg/HeightMap",
               "/odom": "nav_msgs/msg/Odometry", "/cmd_vel": "geometry_msgs/msg/Twist",
               "/joint_command": "jumper_msgs/msg/JointCommand"}


def _stamp(msg, t_s: float) -> None:
    ns = int(round(t_s * 1e9))
    msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000


def _heightmap(grid, region: int, origin_xy, t_s: float, values) -> HeightMap:
    msg = HeightMap()
    _stamp(msg, t_s)
    msg.region, msg.rows, msg.cols, msg.resolution = region, grid.rows, grid.cols, float(grid.resolution_m)
    msg.origin.position.x, msg.origin.position.y = float(origin_xy[0]), float(origin_xy[1])
    msg.origin.orientation.w = 1.0
    msg.heights = [float(v) for v in values]
    return msg


def record_synthetic_loop(path: pathlib.Path, policy: pathlib.Path, contract, seconds: float = 7.0,
                          skip_topics: tuple[str, ...] = (), lag_of_tick=lambda n: 0) -> dict:
    """Drive a ControllerCore as the node does (sensors at 500 Hz, heightmaps/odom at 50 Hz, a tick every control
    period) through STAND -> POLICY -> STAND -> POLICY, and write its inputs and commands to an MCAP file in the
    order they were sent. lag_of_tick(n): how many of the newest joint-state/IMU samples tick n has not taken in
    yet (a controller whose executor lags the wire). Returns counts of what was written."""
    core = ControllerCore(ControllerConfig(), policy)
    assert core.policy is not None, core.policy_problems
    sink = McapSink(path)
    for topic, kind in TOPIC_TYPES.items():
        if topic not in skip_topics:
            sink.add_topic(topic, kind)
    log_ns = [0]

    def write(topic: str, msg) -> None:
        log_ns[0] += 1000  # strictly increasing log times in the order the core got them
        if topic not in skip_topics:
            sink.write(topic, serialization.serialize_message(msg), log_time_ns=log_ns[0])

    names = list(reversed(contract.joint_names))  # a driver's own order: mapped by name
    default = np.asarray(contract.default_joint_pos)
    period_steps = int(round(contract.control_period_s / DT_S))
    counts = {"policy_ticks": 0, "segments": 0}
    mode_plan = [(0.1, "stand"), (2.2, "policy"), (3.5, "stand"), (5.6, "policy")]
    previous_mode = None
    unapplied = []  # (step, apply) of sensor samples sent but not yet taken in by the core
    for k in range(1, int(round(seconds / DT_S)) + 1):
        t = k * DT_S
        q = default + 0.05 * np.sin(2.0 * np.pi * 0.7 * t + np.arange(12))
        dq = 0.05 * 2.0 * np.pi * 0.7 * np.cos(2.0 * np.pi * 0.7 * t + np.arange(12))
        js = JointState(name=names, position=[float(v) for v in q[::-1]], velocity=[float(v) for v in dq[::-1]])
        _stamp(js, t)
        unapplied.append((k, lambda js=js, t=t: core.on_joint_state(js.name, js.position, js.velocity, t)))
        write("/joint_states", js)
        imu = Imu()
        _stamp(imu, t)
        roll = 0.05 * math.sin(1.3 * t)
        imu.orientation.w, imu.orientation.x = math.cos(roll / 2), math.sin(roll / 2)
        imu.angular_velocity.x, imu.angular_velocity.z = 0.065 * math.cos(1.3 * t), 0.01
        o, w = imu.orientation, imu.angular_velocity
        unapplied.append((k, lambda o=o, w=w, t=t: core.on_imu((o.x, o.y, o.z, o.w), (w.x, w.y, w.z), t)))
        write("/imu", imu)
        hold = lag_of_tick(k // period_steps + (k % period_steps != 0))  # the lag of the next tick
        while unapplied and unapplied[0][0] <= k - hold:
            unapplied.pop(0)[1]()
        if k % period_steps == 0:
            z = 0.3 + 0.01 * math.sin(t)
            for topic, name, grid, region, origin in (
                    ("/heightmap/body", "height_body", contract.height_grid_body, HeightMap.REGION_BODY,
                     (contract.height_grid_body.offset_x_m, contract.height_grid_body.offset_y_m)),
                    ("/heightmap/foot", "height_foot", contract.height_grid_foot, HeightMap.REGION_FOOT, (0.19, 0.05))):
                values = -z + 0.02 * np.cos(np.arange(grid.n_points) + t)
                msg = _heightmap(grid, region, origin, t, values)
                p = msg.origin.position
                core.on_heightmap(name, msg.rows, msg.cols, msg.resolution, (p.x, p.y), msg.heights, t, msg.region)
                write(topic, msg)
            odom = Odometry()
            _stamp(odom, t)
            odom.pose.pose.position.x, odom.pose.pose.position.z = 0.1 * t, z
            odom.pose.pose.orientation.w = 1.0
            odom.twist.twist.linear.x = 0.1
            pp, oo, vv = odom.pose.pose.position, odom.pose.pose.orientation, odom.twist.twist.linear
            core.on_odom((pp.x, pp.y, pp.z), (oo.x, oo.y, oo.z, oo.w), (vv.x, vv.y, vv.z), t)
            write("/odom", odom)
            if abs(t - 3.0) < 1e-9:  # a user command mid-run, beyond the limits: the core clips it, so must replay
                twist = Twist()
                twist.linear.x, twist.angular.z = 2.5, -0.4
                core.on_cmd_vel(twist.linear.x, twist.linear.y, twist.angular.z)
                write("/cmd_vel", twist)
            for at, mode in mode_plan:
                if abs(t - at) < 1e-9:
                    assert core.request_mode(mode, t).ok, mode
            result = core.tick(t)
            if result.mode == Mode.POLICY:
                counts["policy_ticks"] += 1
                counts["segments"] += previous_mode != Mode.POLICY
            previous_mode = result.mode
            cmd = JointCommand()
            _stamp(cmd, t)
            cmd.joint_names = list(core.config.robot.joint_names)
            c = result.command
            cmd.position, cmd.velocity = c.position.tolist(), c.velocity.tolist()
            cmd.kp, cmd.kd, cmd.effort = c.kp.tolist(), c.kd.tolist(), c.effort.tolist()
            write("/joint_command", cmd)
    sink.close()
    assert core.supervisor.trip_count == 0, core.supervisor.last_trip
    return counts


@pytest.fixture
def two_policies(tmp_path, contract_factory, linear_policy_writer):
    contract = contract_factory()
    a, b = tmp_path / "a.onnx", tmp_path / "b.onnx"
    linear_policy_writer(a, contract, seed=0)
    linear_policy_writer(b, contract, seed=1)
    return contract, a, b


def test_the_policy_that_drove_the_loop_replays_bit_for_bit(tmp_path, two_policies):
    contract, policy, _ = two_policies
    rec = tmp_path / "loop.mcap"
    counts = record_synthetic_loop(rec, policy, contract)
    report = replay_tool.replay(rec, policy)
    assert report.n_ticks == counts["policy_ticks"] > 100
    assert report.segments == counts["segments"] == 2
    assert report.max_abs_rad == 0.0, report.table()
    assert report.exact_ticks == report.n_ticks and not report.skipped
    assert report.rejected_inputs == {}


def test_window_matching_finds_the_older_samples_a_lagging_controller_used(tmp_path, two_policies):
    contract, policy, other = two_policies
    rec = tmp_path / "lagging.mcap"
    record_synthetic_loop(rec, policy, contract, lag_of_tick=lambda n: n % 4)  # 0, 1, 2, 3 samples behind
    latest = replay_tool.replay(rec, policy, match="latest")
    assert latest.exact_ticks < 0.4 * latest.n_ticks and latest.max_abs_rad > 0.0, latest.summary()
    window = replay_tool.replay(rec, policy, match="window")
    assert window.max_abs_rad == 0.0, window.summary()
    assert set(window.lag) == {0, 1, 2, 3} and all(n > 0.2 * window.n_ticks for n in window.lag.values()), window.lag
    assert replay_tool.replay(rec, other, match="window").exact_ticks == 0


def test_another_policy_differs_on_every_tick(tmp_path, two_policies):
    contract, policy, other = two_policies
    rec = tmp_path / "loop.mcap"
    record_synthetic_loop(rec, policy, contract)
    report = replay_tool.replay(rec, other)
    assert report.exact_ticks == 0
    assert report.median_abs_rad > 1e-3, report.table()


def test_a_changed_command_shows_at_its_joint(tmp_path, two_policies):
    """A command the controller did not compute (here: one joint of one tick moved by 0.01 rad) is found."""
    from mcap.reader import make_reader

    contract, policy, _ = two_policies
    rec, changed = tmp_path / "loop.mcap", tmp_path / "changed.mcap"
    record_synthetic_loop(rec, policy, contract)
    sink = McapSink(changed)
    for topic, kind in TOPIC_TYPES.items():
        sink.add_topic(topic, kind)
    n_policy = 0
    with open(rec, "rb") as stream:
        for _schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            data = message.data
            if channel.topic == "/joint_command":
                cmd = serialization.deserialize_message(data, JointCommand)
                if cmd.kp[0] == contract.kp[0]:
                    n_policy += 1
                    if n_policy == 50:
                        cmd.position[4] += 0.01  # FL_thigh_joint
                        data = serialization.serialize_message(cmd)
            sink.write(channel.topic, data, log_time_ns=message.log_time)
    sink.close()
    latest = replay_tool.replay(changed, policy, match="latest")
    per_joint = {name: mx for name, mx, _ in latest.per_joint()}
    assert per_joint["FL_thigh_joint"] == pytest.approx(0.01, rel=1e-6)
    # the next tick's last_action comes from the changed command, so it differs (a little) too; nothing else does
    assert latest.n_ticks - latest.exact_ticks == 2, latest.summary()
    # no older sensor sample explains the change away either
    window = replay_tool.replay(changed, policy, match="window")
    assert window.n_ticks - window.exact_ticks == 2 and window.ticks_over(5e-3) == 1, window.summary()


def test_cli_exit_codes_table_and_json(tmp_path, two_policies, capsys):
    contract, policy, other = two_policies
    rec = tmp_path / "loop.mcap"
    record_synthetic_loop(rec, policy, contract)
    out = tmp_path / "stats.json"
    assert replay_tool.main([str(rec), "--policy", str(policy), "--tolerance", "0", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "FL_calf_joint" in text and "max |d| rad" in text and "within" in text
    stats = json.loads(out.read_text())
    assert stats["within_tolerance"] and stats["max_abs_rad"] == 0.0 and len(stats["per_joint"]) == 12
    assert replay_tool.main([str(rec), "--policy", str(other), "--tolerance", "1e-3"]) == 1
    assert "EXCEEDED" in capsys.readouterr().out


def test_unusable_input_is_exit_2_with_the_reason(tmp_path, two_policies, capsys, contract_factory,
                                                   linear_policy_writer):
    contract, policy, _ = two_policies
    assert replay_tool.main([str(tmp_path / "none.mcap"), "--policy", str(policy)]) == 2
    assert "does not exist" in capsys.readouterr().err

    no_imu = tmp_path / "no_imu.mcap"
    record_synthetic_loop(no_imu, policy, contract, seconds=2.5, skip_topics=("/imu",))
    assert replay_tool.main([str(no_imu), "--policy", str(policy)]) == 2
    assert "lacks topics the replay needs: ['/imu']" in capsys.readouterr().err

    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all" * 10)
    assert replay_tool.main([str(garbage), "--policy", str(policy)]) == 2
    assert "cannot read as MCAP" in capsys.readouterr().err

    rec = tmp_path / "loop.mcap"
    record_synthetic_loop(rec, policy, contract, seconds=2.5)
    wrong_leg = tmp_path / "wrong_leg.onnx"
    linear_policy_writer(wrong_leg, contract_factory(stance_leg="RR"))
    assert replay_tool.main([str(rec), "--policy", str(wrong_leg)]) == 2
    assert "policy refused" in capsys.readouterr().err

    stand_only = tmp_path / "stand_only.mcap"
    record_synthetic_loop(stand_only, policy, contract, seconds=2.0)  # STAND from 0.1 s: no POLICY tick yet
    assert replay_tool.main([str(stand_only), "--policy", str(policy)]) == 2
    assert "no JointCommand has the policy's gains" in capsys.readouterr().err


# -- the real closed loop ---------------------------------------------------------------------------------------------
RECORDED = ["/joint_states", "/imu", "/heightmap/body", "/heightmap/foot", "/odom", "/cmd_vel", "/goal_pose",
            "/joint_command", "/controller_status"]


@pytest.fixture(scope="module")
def recorded_loop(tmp_path_factory):
    """sim_node (lockstep) + controller (stage-0 policy from the trainer's exporter) + recorder; 3 s of POLICY."""
    sys.path.insert(0, str(REPO / "tests" / "integration"))
    import harness as H

    try:
        H.resolve_executable("jumper_policy", "recorder")
    except H.LaunchError as exc:
        pytest.skip(str(exc))
    out = tmp_path_factory.mktemp("replay_loop")
    policies = H.export_stage0_policies(out, seeds=(1, 2))
    lease = H.lease_domain()
    stack = H.Stack(lease.domain_id, out / "logs")
    rec = out / "loop.mcap"
    try:
        def recorder_ready() -> bool:
            if stack.recorder is None:  # once sim_node's publishers exist: the recorder takes its QoS from them
                stack.start_recorder_matched(rec, RECORDED)
            return True

        stack.start_closed_loop(policies[0], dict(clock_mode="lockstep", lockstep_period_s=0.02),
                                dict(autostart=True, use_sim_time=True), also_ready=recorder_ready)
        stack.wait_mode(H.POLICY, 90.0)
        t0 = stack.sim_time()
        stack.wait_sim_time(t0 + 3.0, 120.0)
        assert stack.launcher.stop(stack.recorder, timeout_s=20.0) == 0, stack.recorder.tail()
        log = stack.recorder.tail()
    finally:
        stack.close()
        lease.close()
    assert "wrote" in log, log
    return rec, policies


def test_recorded_closed_loop_replays_within_tolerance_with_its_policy(recorded_loop):
    rec, (policy, _) = recorded_loop
    latest = replay_tool.replay(rec, policy, match="latest")
    window = replay_tool.replay(rec, policy, match="window")
    print("\n" + latest.summary() + "\n" + window.summary() + "\n" + window.table())
    assert window.n_ticks == latest.n_ticks >= 140, window.summary()  # 3 s at 50 Hz, less the recording's first
    # which sensor sample was newest at each tick is the residual of the latest rule (jumper_policy.replay docstring)
    assert latest.max_abs_rad <= 1e-3, latest.table()
    # ... and the window finds the sample the controller used, except where the best-effort recorder lost it: on a
    # loaded 2-core machine it loses more (134 of 150 exact seen with a training run beside the tests); another
    # policy replays 0 ticks exactly (test below), so 80 % still separates the two
    assert window.exact_ticks >= 0.8 * window.n_ticks, window.summary()
    assert window.exact_ticks >= latest.exact_ticks and window.max_abs_rad <= latest.max_abs_rad


def test_replay_cli_passes_the_recording_s_policy_and_fails_another(recorded_loop):
    import subprocess

    sys.path.insert(0, str(REPO / "tests" / "integration"))
    import harness as H

    rec, (policy, other) = recorded_loop
    replay = [str(H.resolve_executable("jumper_policy", "replay")), str(rec), "--tolerance", "1e-3",
              "--allow-over", "0.05"]
    same = subprocess.run(replay + ["--policy", str(policy)], capture_output=True, text=True, timeout=120)
    assert same.returncode == 0, same.stdout + same.stderr
    proc = subprocess.run(replay + ["--policy", str(other)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "EXCEEDED" in proc.stdout
    report = replay_tool.replay(rec, other)
    assert report.exact_ticks == 0 and report.median_abs_rad > 1e-3, report.table()
