"""sim_node and controller as separate processes over real DDS, as `make demo` runs them, checked at topic level.

One stack serves the whole module (start-ups are the expensive part): sim_node in lockstep (at every control
period the sim waits for the controller's next command, so sim time never runs ahead of the controller however
loaded the machine is; which sensor sample a tick used still varies by a few ms, see jumper_policy/replay.py) and
the controller on sim time with a real stage-0 policy from the trainer's exporter, autostart on. Tests that change the stack's state (reset, e-stop) run last and each brings the stack to the state it needs
first, so any one of them also runs alone (-k).

All times asserted are sim times from header stamps; wall-clock limits are only timeouts for "it never happened".
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

import harness as H

CONTROL_PERIOD_S = 0.02  # the stage-0 contract's period (checked against the policy in the fixture)


@pytest.fixture(scope="module")
def sim_config() -> dict:
    return yaml.safe_load((H.REPO / "config" / "sim.yaml").read_text())["sim_node"]["ros__parameters"]


@pytest.fixture(scope="module")
def controller_config() -> dict:
    return yaml.safe_load((H.REPO / "config" / "controller.yaml").read_text())["controller"]["ros__parameters"]


@pytest.fixture(scope="module")
def stack(ros_env, policies, tmp_path_factory):
    from jumper_policy.contract import read_from_onnx

    contract = read_from_onnx(policies[0])
    assert contract.control_period_s == CONTROL_PERIOD_S
    lease = H.lease_domain()
    stack = H.Stack(lease.domain_id, tmp_path_factory.mktemp("closed_loop_logs"))
    stack.contract = contract
    try:
        stack.start_closed_loop(policies[0], dict(clock_mode="lockstep", lockstep_period_s=CONTROL_PERIOD_S),
                                dict(autostart=True, use_sim_time=True, rearm_on_new_episode=True))
        stack.wait(lambda: stack.mode() is not None and stack.sim_time() > 0.0, 60.0,
                   "the first ControllerStatus and /clock")
        yield stack
    finally:
        stack.close()
        lease.close()


def _ensure_policy(stack) -> None:
    """Bring the stack to POLICY on an upright robot: a reset (new episode) re-arms DAMPING; autostart does the rest."""
    if stack.mode() == H.DAMPING or _terminated(stack):
        assert stack.reset_sim("plane").success
        if stack.mode() == H.DAMPING:
            reply = stack.set_mode("reset")
            assert reply.success or stack.mode() != H.DAMPING, reply.message
    stack.wait_mode(H.POLICY, 60.0)


def _terminated(stack) -> bool:
    last = stack.episodes.last()
    return last is not None and last.termination != 0


# -- the graph ------------------------------------------------------------------------------------------------------
SIM_TOPICS = {  # DESIGN.md "ROS graph": topic -> (type, reliable?)
    "/joint_states": ("sensor_msgs/msg/JointState", False),
    "/imu": ("sensor_msgs/msg/Imu", False),
    "/heightmap/body": ("jumper_msgs/msg/HeightMap", False),
    "/heightmap/foot": ("jumper_msgs/msg/HeightMap", False),
    "/odom": ("nav_msgs/msg/Odometry", False),
    "/clock": ("rosgraph_msgs/msg/Clock", True),
    "/episode_status": ("jumper_msgs/msg/EpisodeStatus", True),
}
CONTROLLER_TOPICS = {
    "/joint_command": ("jumper_msgs/msg/JointCommand", True),
    "/controller_status": ("jumper_msgs/msg/ControllerStatus", True),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", True),
}
SERVICES = {
    "sim_node": {"/sim/reset": "jumper_msgs/srv/ResetSim", "/sim/pause": "std_srvs/srv/SetBool",
                 "/sim/step": "std_srvs/srv/Trigger"},
    "controller": {"/controller/set_mode": "jumper_msgs/srv/SetMode"},
}


def _wait_for_graph(stack, topics: dict) -> dict:
    def complete() -> bool:
        types = stack.probe.topic_types()
        return all(t in types for t in topics)

    stack.wait(complete, 30.0, f"topics {sorted(topics)} in the graph "
                               f"(have {sorted(stack.probe.topic_types())})")
    return stack.probe.topic_types()


@pytest.mark.parametrize("node, topics", [("sim_node", SIM_TOPICS), ("controller", CONTROLLER_TOPICS)])
def test_every_topic_exists_with_its_type_publisher_and_qos(stack, node, topics):
    from rclpy.qos import ReliabilityPolicy

    types = _wait_for_graph(stack, topics)
    for topic, (kind, reliable) in topics.items():
        assert types[topic] == [kind], f"{topic}: type {types[topic]}, DESIGN.md says {kind}"
        infos = [i for i in stack.probe.node.get_publishers_info_by_topic(topic) if i.node_name == node]
        assert infos, f"{topic}: no publisher from {node} (publishers: {stack.probe.publisher_nodes(topic)})"
        want = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
        assert {i.qos_profile.reliability for i in infos} == {want}, f"{topic}: QoS {infos[0].qos_profile}"
    def services() -> dict:
        try:
            return dict(stack.probe.node.get_service_names_and_types_by_node(node, "/"))
        except Exception:  # rclpy raises NodeNameNonExistentError while the node is not discovered yet
            return {}

    stack.wait(lambda: set(SERVICES[node]) <= set(services()), 30.0, f"{node}'s services {sorted(SERVICES[node])}")
    for name, kind in SERVICES[node].items():
        assert services()[name] == [kind], f"{name}: {services()[name]}"


def test_controller_subscribes_with_the_design_qos(stack):
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    def subscribers(topic):
        return [i for i in stack.probe.node.get_subscriptions_info_by_topic(topic) if i.node_name == "controller"]

    wanted = {"/joint_states": False, "/imu": False, "/odom": False, "/heightmap/body": False,
              "/heightmap/foot": False, "/cmd_vel": True, "/goal_pose": True, "/estop": True,
              "/episode_status": True}
    stack.wait(lambda: all(subscribers(t) for t in wanted), 30.0, "the controller's subscriptions")
    for topic, reliable in wanted.items():
        qos = subscribers(topic)[0].qos_profile
        want = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
        assert qos.reliability == want, f"controller's {topic} subscription: {qos}"
    # a latched e-stop reaches a controller that starts after it was sent
    assert subscribers("/estop")[0].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    sim_subs = [i for i in stack.probe.node.get_subscriptions_info_by_topic("/joint_command")
                if i.node_name == "sim_node"]
    assert sim_subs and sim_subs[0].qos_profile.reliability == ReliabilityPolicy.RELIABLE


def test_sim_node_publishes_diagnostics(stack):
    _wait_for_graph(stack, {"/diagnostics": None})
    stack.wait(lambda: "sim_node" in stack.probe.publisher_nodes("/diagnostics"), 5.0,
               f"a /diagnostics publisher from sim_node (have {stack.probe.publisher_nodes('/diagnostics')})")


def test_a_wait_that_times_out_says_what_the_probe_still_hears(stack):
    with pytest.raises(AssertionError) as info:
        stack.wait(lambda: False, 0.2, "a condition that never holds")
    text = str(info.value)
    assert "a condition that never holds; probe: /clock" in text
    clock = text.split("/clock ", 1)[1].split(",", 1)[0]
    assert int(clock.split(" msgs")[0]) > 0  # the running sim's clock reached the probe
    stack.probe.check_alive()  # still spinning


def test_frames_and_message_shapes(stack, sim_config):
    from jumper_msgs.msg import EpisodeStatus, HeightMap
    from nav_msgs.msg import Odometry
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState

    # DESIGN.md frames: odom (world), base (robot base), imu (IMU site); sim.yaml's defaults must be those
    assert (sim_config["world_frame"], sim_config["base_frame"], sim_config["imu_frame"]) == ("odom", "base", "imu")
    streams = {t: stack.probe.subscribe(kind, t, qos_profile_sensor_data) for t, kind in (
        ("/joint_states", JointState), ("/imu", Imu), ("/heightmap/body", HeightMap), ("/heightmap/foot", HeightMap))}
    try:
        stack.wait(lambda: all(len(s) for s in streams.values()) and stack.odom.last() and stack.episodes.last(),
                   30.0, "one message on every sensor topic")
        imu = streams["/imu"].last()
        assert imu.header.frame_id == "imu"
        odom: Odometry = stack.odom.last()
        assert (odom.header.frame_id, odom.child_frame_id) == ("odom", "base")
        episode: EpisodeStatus = stack.episodes.last()
        assert episode.header.frame_id == "odom"
        for topic, region in (("/heightmap/body", HeightMap.REGION_BODY), ("/heightmap/foot", HeightMap.REGION_FOOT)):
            grid = streams[topic].last()
            assert grid.header.frame_id == sim_config["heightmap_frame"], topic
            assert grid.region == region and len(grid.heights) == grid.rows * grid.cols > 0, topic
        joints: JointState = streams["/joint_states"].last()
        assert tuple(joints.name) == tuple(stack.contract.joint_names)
        assert len(joints.position) == len(joints.velocity) == len(joints.effort) == 12
        command = stack.commands.last()
        assert tuple(command.joint_names) == tuple(stack.contract.joint_names)
        assert all(len(getattr(command, f)) == 12 for f in ("position", "velocity", "kp", "kd", "effort"))
    finally:
        for s in streams.values():
            stack.probe.unsubscribe(s)


# -- rates and stamps -----------------------------------------------------------------------------------------------
def _rate_report(stamps: list[float], nominal_hz: float) -> tuple[float, float, str]:
    """(rate from the median stamp spacing, rate from count/span, text). Best-effort topics may lose messages to a
    busy probe: the median spacing is the publisher's rate as long as fewer than half are lost."""
    d = np.diff(np.asarray(stamps))
    median_hz = 1.0 / float(np.median(d))
    count_hz = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    return median_hz, count_hz, (f"{len(stamps)} msgs over {stamps[-1] - stamps[0]:.3f} s sim: median spacing "
                                 f"{median_hz:.2f} Hz, count {count_hz:.2f} Hz, nominal {nominal_hz:g} Hz")


@pytest.fixture(scope="module")
def rate_sample(stack, sim_config, controller_config) -> dict:
    """3 s of sim time of every published topic: topic -> (nominal Hz, sim-time stamps in arrival order)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from jumper_msgs.msg import HeightMap
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState

    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    nominal = {  # Hz, sim time
        "/joint_states": sim_config["joint_state_rate_hz"], "/imu": sim_config["imu_rate_hz"],
        "/heightmap/body": sim_config["heightmap_rate_hz"], "/heightmap/foot": sim_config["heightmap_rate_hz"],
        "/odom": sim_config["odom_rate_hz"], "/clock": sim_config["clock_rate_hz"],
        "/episode_status": sim_config["episode_status_rate_hz"],
        "/joint_command": 1.0 / CONTROL_PERIOD_S,
        "/controller_status": 1.0 / controller_config["status_period_s"],
        "/diagnostics": 1.0 / controller_config["status_period_s"],
    }
    extra = {t: stack.probe.subscribe(kind, t, qos) for t, kind, qos in (
        ("/joint_states", JointState, qos_profile_sensor_data), ("/imu", Imu, qos_profile_sensor_data),
        ("/heightmap/body", HeightMap, qos_profile_sensor_data), ("/heightmap/foot", HeightMap, qos_profile_sensor_data),
        ("/clock", Clock, reliable), ("/diagnostics", DiagnosticArray, reliable))}
    standing = {"/odom": stack.odom, "/episode_status": stack.episodes, "/joint_command": stack.commands,
                "/controller_status": stack.status}
    try:
        stack.wait(lambda: all(len(s) for s in extra.values()), 30.0, "the sensor topics")
        start = stack.sim_time()
        stack.wait_sim_time(start + 3.0, 120.0)
        end = stack.sim_time()
        msgs = {t: s.msgs() for t, s in {**extra, **standing}.items()}
    finally:
        for s in extra.values():
            stack.probe.unsubscribe(s)
    out = {}
    for topic, items in msgs.items():
        if topic == "/diagnostics":  # both nodes publish there: the controller's, at its status rate
            items = [m for m in items if m.status and m.status[0].name.startswith("controller")]
        stamps = [H.seconds(m.clock if topic == "/clock" else m.header.stamp) for m in items]
        out[topic] = (nominal[topic], [t for t in stamps if start <= t <= end] if topic in standing else stamps)
    return out


def _check_rates(sample: dict, topics, count_too: bool) -> None:
    """Per topic: stamps strictly increasing, and the rate within 10 % of nominal (median spacing; for reliable
    topics the message count over the span as well, which also catches a topic that skips periods)."""
    problems = []
    for topic in topics:
        nominal_hz, stamps = sample[topic]
        if len(stamps) < 10:
            problems.append(f"{topic}: only {len(stamps)} messages in 3 s of sim time")
            continue
        if not all(b > a for a, b in zip(stamps, stamps[1:])):
            back = [(a, b) for a, b in zip(stamps, stamps[1:]) if b <= a][:3]
            problems.append(f"{topic}: stamps not strictly increasing, e.g. {back}")
        median_hz, count_hz, text = _rate_report(stamps, nominal_hz)
        rates = (median_hz, count_hz) if count_too else (median_hz,)
        if not all(abs(r - nominal_hz) <= 0.1 * nominal_hz for r in rates):
            problems.append(f"{topic}: {text}")
    assert not problems, "\n".join(problems)


def test_sim_sensor_rates_in_sim_time_and_monotonic_stamps(rate_sample):
    # best effort: a busy probe may lose some, so the median spacing is the rate
    _check_rates(rate_sample, ["/joint_states", "/imu", "/heightmap/body", "/heightmap/foot", "/odom", "/clock"],
                 count_too=False)


def test_reliable_topic_rates_in_sim_time_and_monotonic_stamps(rate_sample):
    _check_rates(rate_sample, ["/episode_status", "/joint_command"], count_too=True)


def test_controller_status_rate_in_sim_time(rate_sample):
    _check_rates(rate_sample, ["/controller_status", "/diagnostics"], count_too=True)


# -- the closed loop ------------------------------------------------------------------------------------------------
def test_autostart_stands_then_runs_the_policy_at_the_contract_rate(stack, controller_config):
    stack.wait_mode(H.POLICY, 60.0)
    stand_kp, policy_kp = controller_config["stand_kp"], stack.contract.kp[0]
    log = stack.controller.tail(400)
    assert log.find("passive -> stand") < log.find("stand -> policy") and "passive -> stand" in log, log
    # the mode sequence as published: STAND (PASSIVE before it if a status went out first), then POLICY
    seen = stack.modes_seen()
    assert seen[:3] in ([H.PASSIVE, H.STAND, H.POLICY], [H.STAND, H.POLICY]), seen

    # STAND held the robot up for its whole stand_duration_s: no termination, base well above the ground
    commands = [(H.seconds(m.header.stamp), H.command_kind(m, policy_kp, stand_kp)) for m in stack.commands.msgs()]
    stand = [t for t, kind in commands if kind == "stand"]
    first_policy = next(t for t, kind in commands if kind == "policy")
    # STAND starts at the tick before its first command; a loaded machine may skip a tick deadline: one period slack
    period = stack.contract.control_period_s
    assert stand and first_policy - stand[0] >= controller_config["stand_duration_s"] - period - 1e-6, (stand[:1],
                                                                                                        first_policy)
    during_stand = [m for m in stack.episodes.msgs() if stand[0] <= H.seconds(m.header.stamp) <= first_policy]
    assert during_stand and all(m.termination == 0 for m in during_stand), [m.termination for m in during_stand]
    heights = [m.pose.pose.position.z for m in stack.odom.msgs() if stand[0] <= H.seconds(m.header.stamp) <= first_policy]
    assert heights and min(heights) > 0.15, f"base z during STAND: min {min(heights, default=math.nan):.3f} m"

    # POLICY: commands at the contract's rate, with the contract's gains, for 1 s of sim time
    t0 = stack.sim_time()
    stack.wait_sim_time(t0 + 1.0)
    window = [(t, k) for t, k in ((H.seconds(m.header.stamp), H.command_kind(m, policy_kp, stand_kp))
                                  for m in stack.commands.msgs()) if t0 < t <= t0 + 1.0]
    assert window and all(k == "policy" for _, k in window), {k for _, k in window}
    stamps = [t for t, _ in window]
    median_hz, count_hz, text = _rate_report(stamps, 1.0 / CONTROL_PERIOD_S)
    assert abs(count_hz * CONTROL_PERIOD_S - 1.0) <= 0.1 and abs(median_hz * CONTROL_PERIOD_S - 1.0) <= 0.1, text
    assert stack.mode() == H.POLICY


# -- bad input --------------------------------------------------------------------------------------------------------
def _diagnostics_values(msg) -> dict:
    return {kv.key: kv.value for status in msg.status for kv in status.values}


def test_malformed_joint_states_are_rejected_and_the_controller_keeps_running(stack):
    import json

    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    _ensure_policy(stack)
    diagnostics = stack.probe.subscribe(DiagnosticArray, "/diagnostics",
                                        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    pub = stack.probe.publisher(JointState, "/joint_states", qos_profile_sensor_data)
    names = list(stack.contract.joint_names)
    q = [0.0, 0.9, -1.8] * 4

    def state(names=names, position=q, velocity=(0.0,) * 12):
        msg = JointState()
        msg.name, msg.position, msg.velocity = list(names), [float(v) for v in position], [float(v) for v in velocity]
        return msg

    bad = {  # what a broken driver sends -> the reason the controller must give
        "unknown name": (state(names=names[:-1] + ["RL_toe_joint"]), "JointState lacks joints ['RL_calf_joint']"),
        "short arrays": (state(position=q[:11]), "JointState has 12 names but 11 positions"),
        "NaN": (state(position=[math.nan] + q[1:]), "JointState has non-finite positions or velocities"),
    }
    try:
        for what, (msg, reason) in bad.items():
            def rejected() -> bool:
                pub.publish(msg)  # best effort, among the sim's 500 Hz stream: send until one is seen
                last = diagnostics.last()
                return last is not None and reason in _diagnostics_values(last).get("last_rejection", "")

            stack.wait(rejected, 30.0, f"the controller's rejection of a JointState with {what} ({reason!r})")
        values = _diagnostics_values(diagnostics.last())
        assert json.loads(values["rejected_inputs"]).get("joint_states", 0) >= len(bad), values
        assert values["callback_errors"] == "0", values
        # still driven by the sim's good messages: no trip, POLICY goes on, commands keep coming
        t0 = stack.sim_time()
        stack.wait_sim_time(t0 + 0.5)
        assert stack.mode() == H.POLICY, stack.status.last().last_trip_reason
        assert max(H.seconds(m.header.stamp) for m in stack.commands.msgs()) > t0
        stack.launcher.check_alive()
    finally:
        stack.probe.destroy_publisher(pub)
        stack.probe.unsubscribe(diagnostics)


def test_malformed_joint_commands_are_rejected_and_both_nodes_keep_running(stack):
    import copy

    from jumper_msgs.msg import JointCommand
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    _ensure_policy(stack)
    good = copy.deepcopy(stack.commands.last())
    pub = stack.probe.publisher(JointCommand, "/joint_command",
                                QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))

    def corrupt(**fields) -> JointCommand:
        msg = copy.deepcopy(good)
        for name, value in fields.items():
            setattr(msg, name, value)
        return msg

    bad = {  # variant -> the reason sim_node must log
        "unknown name": (corrupt(joint_names=list(good.joint_names[:-1]) + ["RL_toe_joint"]),
                         "unknown joint names ['RL_toe_joint']"),
        "wrong length": (corrupt(position=list(good.position[:11])), "position has 11 entries for 12 joint names"),
        "NaN": (corrupt(position=[math.nan] + list(good.position[1:])), "position contains NaN or Inf"),
        "negative gains": (corrupt(kp=[-35.0] * 12), "kp has negative gains"),
    }
    try:
        for what, (msg, reason) in bad.items():
            def logged() -> bool:
                # sim_node logs rejections 1st, 2nd, 4th, 8th ...; the controller's next command replaces ours in the
                # depth-1 queue at times: send until this reason shows up
                pub.publish(msg)
                return reason in stack.sim.tail(400)

            stack.wait(logged, 30.0, f"sim_node's rejection of a JointCommand with {what} ({reason!r})")
        t0 = stack.sim_time()
        stack.wait_sim_time(t0 + 0.5)
        stack.launcher.check_alive()
        assert stack.mode() == H.POLICY, stack.status.last().last_trip_reason
        assert not _terminated(stack), stack.episodes.last()
        assert "Traceback" not in stack.sim.tail(400) and "Traceback" not in stack.controller.tail(400)
    finally:
        stack.probe.destroy_publisher(pub)


# -- episodes and the e-stop ----------------------------------------------------------------------------------------
def _status_after(stack, t_s: float) -> list:
    return [m for m in stack.status.msgs() if H.seconds(m.header.stamp) >= t_s]


def test_a_reset_to_another_terrain_sends_the_controller_back_through_stand(stack):
    _ensure_policy(stack)
    before = stack.episodes.last().episode_index
    t_reset = stack.sim_time()
    reply = stack.reset_sim("T1_balancing", level=1, seed=3)
    assert reply.success, reply.message
    stack.wait(lambda: any(m.episode_index == before + 1 and m.terrain_type == "T1_balancing" and m.level == 1
                           for m in stack.episodes.msgs()), 30.0, "EpisodeStatus of the new episode")
    stack.wait(lambda: any(m.mode == H.STAND for m in _status_after(stack, t_reset)), 30.0,
               "STAND after the reset")
    t_stand = min(H.seconds(m.header.stamp) for m in _status_after(stack, t_reset) if m.mode == H.STAND)
    stack.wait(lambda: any(m.mode == H.POLICY for m in _status_after(stack, t_stand)), 60.0,
               "POLICY again after the stand-up")
    modes = [m.mode for m in _status_after(stack, t_reset)]
    assert H.DAMPING not in modes, [m.last_trip_reason for m in _status_after(stack, t_reset)]
    assert f"episode {before + 1}: policy -> stand" in stack.controller.tail(400)


def test_the_estop_latches_damping_until_an_explicit_reset(stack):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Bool

    _ensure_policy(stack)
    estop = stack.probe.publisher(Bool, "/estop", QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                             durability=DurabilityPolicy.TRANSIENT_LOCAL))
    try:
        t_estop = stack.sim_time()
        estop.publish(Bool(data=True))
        stack.wait_mode(H.DAMPING, 30.0)
        assert "estop" in stack.status.last().last_trip_reason
        for mode in ("policy", "stand"):
            reply = stack.set_mode(mode)
            assert not reply.success, f"set_mode {mode!r} accepted during an e-stop: {reply.message}"
        estop.publish(Bool(data=False))  # releasing the button is not a reset
        # nor is a new sim episode, even with rearm_on_new_episode
        before = stack.episodes.last().episode_index
        assert stack.reset_sim("plane").success
        stack.wait(lambda: stack.episodes.last().episode_index == before + 1, 30.0, "the new episode")
        t_check = stack.sim_time()
        stack.wait_sim_time(t_check + 1.0)
        held = _status_after(stack, t_estop)
        first_damping = next(H.seconds(m.header.stamp) for m in held if m.mode == H.DAMPING)
        assert {m.mode for m in held if H.seconds(m.header.stamp) >= first_damping} == {H.DAMPING}
        latched = [m for m in stack.commands.msgs() if H.seconds(m.header.stamp) > first_damping]
        assert latched and all(max(m.kp) == 0.0 for m in latched), "commands during the e-stop must have kp 0"

        reply = stack.set_mode("reset")
        assert reply.success, reply.message
        stack.wait_mode(H.POLICY, 60.0)  # PASSIVE -> STAND -> POLICY by autostart after the reset
    finally:
        stack.probe.destroy_publisher(estop)
