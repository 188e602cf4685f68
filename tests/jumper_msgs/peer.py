"""One side of a cross-process round trip of the jumper_msgs interfaces through real DDS.

Run as a subprocess by test_roundtrip.py (the test imports it too, for the sample values and the converter):
  peer.py publish  SECONDS   publish every sample message until killed or SECONDS pass
  peer.py subscribe SECONDS  print one received copy of each sample type as JSON, exit 0; exit 1 on timeout
  peer.py serve SECONDS      offer ResetSim and SetMode, answering from the request (see `answer_*`)
  peer.py call SECONDS       call both services with the sample requests, print the responses as JSON
"""

from __future__ import annotations

import json
import math
import sys
import time

TOPIC_PREFIX = "/jumper_msgs_roundtrip/"
RESET_SERVICE = "/jumper_msgs_roundtrip/reset"
MODE_SERVICE = "/jumper_msgs_roundtrip/set_mode"
KNOWN_MODES = ("passive", "stand", "policy", "damping")


def to_plain(value):
    """A ROS message (or field value) as JSON-able Python: dicts by field name, lists for sequences.

    Floats that are NaN become the string "nan", so the comparison can name them.
    """
    if hasattr(value, "get_fields_and_field_types"):
        return {name: to_plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if isinstance(value, (list, tuple)) or type(value).__name__ in ("ndarray", "array"):
        return [to_plain(item) for item in value]
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    if hasattr(value, "item"):  # numpy scalars from array fields
        return to_plain(value.item())
    return value


def sample_messages():
    """One instance of each message type with non-default values in every field.

    float32 fields get values exactly representable in float32, so a correct round trip compares equal exactly.
    """
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point, Pose, Quaternion
    from std_msgs.msg import Header

    from jumper_msgs.msg import ControllerStatus, EpisodeStatus, HeightMap, JointCommand

    def header(frame: str, sec: int) -> Header:
        return Header(stamp=Time(sec=sec, nanosec=250_000_000), frame_id=frame)

    rows, cols = 3, 5
    height_map = HeightMap(
        header=header("base_yaw", 12),
        region=HeightMap.REGION_FOOT,
        rows=rows,
        cols=cols,
        resolution=0.0625,
        origin=Pose(position=Point(x=0.25, y=-0.125, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        heights=[-0.3125 + 0.015625 * i for i in range(rows * cols)],
    )
    names = ["FR_hip_joint", "FR_thigh_joint", "FR_calf_joint"]
    joint_command = JointCommand(
        header=header("", 13),
        joint_names=names,
        position=[0.1, 0.9, -1.8],
        velocity=[0.0, -0.5, 1.25],
        kp=[20.0, 20.0, 30.0],
        kd=[0.5, 0.5, 0.75],
        effort=[0.0, 1.5, -2.25],
    )
    controller_status = ControllerStatus(
        header=header("", 14),
        mode=ControllerStatus.MODE_DAMPING,
        last_trip_reason="base tilt 1.2 rad > 1.0 rad",
        trip_count=3,
        policy_id="stage2-20261214",
        stage=2,
        tick_period_ms=20.5,
        tick_compute_us=187.25,
        clamp_count=17,
    )
    episode_status = EpisodeStatus(
        header=header("world", 15),
        terrain_type="stepping_stones",
        level=7,
        seed=123456789,
        sim_time=4.56,
        distance_to_goal=1.375,
        termination=EpisodeStatus.TERMINATION_FORBIDDEN_CONTACT,
        termination_reason="ground contact of FL_calf",
        episode_index=42,
        foot_contact=[True, False, True, False],
    )
    return {
        "HeightMap": height_map,
        "JointCommand": joint_command,
        "ControllerStatus": controller_status,
        "EpisodeStatus": episode_status,
    }


def sample_requests():
    from geometry_msgs.msg import Point, Pose, Quaternion

    from jumper_msgs.srv import ResetSim, SetMode

    reset = ResetSim.Request(
        terrain_type="gap", level=9, seed=4242,
        start_pose=Pose(position=Point(x=-1.5, y=0.25, z=0.3), orientation=Quaternion(x=0.0, y=0.0, z=0.5, w=0.5)),
    )
    return {
        "reset": reset,
        "mode_known": SetMode.Request(mode="stand"),
        "mode_unknown": SetMode.Request(mode="fly"),
    }


def answer_reset(request, response):
    """Echo what arrived, so the test can check every request field crossed the wire."""
    p, q = request.start_pose.position, request.start_pose.orientation
    response.success = request.level <= 9
    response.message = (f"{request.terrain_type}|{request.level}|{request.seed}|"
                        f"{p.x},{p.y},{p.z}|{q.x},{q.y},{q.z},{q.w}")
    return response


def answer_mode(request, response):
    response.success = request.mode in KNOWN_MODES
    response.message = f"mode {request.mode}: {'accepted' if response.success else 'unknown'}"
    return response


def _reliable_qos():
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)


def publish(seconds: float) -> int:
    import rclpy

    rclpy.init()
    node = rclpy.create_node("jumper_msgs_roundtrip_pub")
    samples = sample_messages()
    publishers = {name: node.create_publisher(type(msg), TOPIC_PREFIX + name, _reliable_qos())
                  for name, msg in samples.items()}
    deadline = time.monotonic() + seconds
    try:
        # Publish again and again: the subscriber may be discovered late (up to ~3 s here).
        while time.monotonic() < deadline:
            for name, msg in samples.items():
                publishers[name].publish(msg)
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def subscribe(seconds: float) -> int:
    import rclpy

    rclpy.init()
    node = rclpy.create_node("jumper_msgs_roundtrip_sub")
    received: dict[str, object] = {}
    samples = sample_messages()

    def keep(name):
        return lambda msg: received.setdefault(name, to_plain(msg))

    subscriptions = [node.create_subscription(type(msg), TOPIC_PREFIX + name, keep(name), _reliable_qos())
                     for name, msg in samples.items()]
    deadline = time.monotonic() + seconds
    try:
        while len(received) < len(samples) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        del subscriptions
        node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps(received))
    missing = sorted(set(samples) - set(received))
    if missing:
        print(f"peer subscribe: nothing received on {missing} within {seconds} s", file=sys.stderr)
        return 1
    return 0


def serve(seconds: float) -> int:
    import rclpy

    from jumper_msgs.srv import ResetSim, SetMode

    rclpy.init()
    node = rclpy.create_node("jumper_msgs_roundtrip_server")
    services = [node.create_service(ResetSim, RESET_SERVICE, answer_reset),
                node.create_service(SetMode, MODE_SERVICE, answer_mode)]
    deadline = time.monotonic() + seconds
    try:
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        del services
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def call(seconds: float) -> int:
    import rclpy

    from jumper_msgs.srv import ResetSim, SetMode

    rclpy.init()
    node = rclpy.create_node("jumper_msgs_roundtrip_client")
    clients = {"reset": node.create_client(ResetSim, RESET_SERVICE), "mode": node.create_client(SetMode, MODE_SERVICE)}
    deadline = time.monotonic() + seconds
    responses: dict[str, object] = {}
    try:
        for client in clients.values():
            if not client.wait_for_service(timeout_sec=max(0.0, deadline - time.monotonic())):
                print(f"peer call: service {client.srv_name} not available within {seconds} s", file=sys.stderr)
                return 1
        for key, request in sample_requests().items():
            client = clients["reset" if key == "reset" else "mode"]
            future = client.call_async(request)
            rclpy.spin_until_future_complete(node, future, timeout_sec=max(0.0, deadline - time.monotonic()))
            if not future.done():
                print(f"peer call: no response to {key} within {seconds} s", file=sys.stderr)
                return 1
            responses[key] = to_plain(future.result())
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps(responses))
    return 0


if __name__ == "__main__":
    roles = {"publish": publish, "subscribe": subscribe, "serve": serve, "call": call}
    if len(sys.argv) != 3 or sys.argv[1] not in roles:
        print(f"usage: peer.py {{{','.join(roles)}}} SECONDS", file=sys.stderr)
        sys.exit(2)
    sys.exit(roles[sys.argv[1]](float(sys.argv[2])))
