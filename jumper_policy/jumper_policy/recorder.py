"""Record ROS 2 topics to an MCAP file that Foxglove and `ros2 bag` open.

`ros2 run jumper_policy recorder --ros-args -p output:=run.mcap -p topics:="[/joint_states, /imu]"`

Messages are taken off the wire as serialized CDR (no decode/re-encode) and written with their full `ros2msg`
schema text, which is assembled from the interface files installed in the ament index, as rosbag2 does.
"""

from __future__ import annotations

import os
import re
import threading
import time
from pathlib import Path

_BUILTIN_TYPES = frozenset(
    "bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split()
)
_SEPARATOR = "=" * 80


class MsgDefError(RuntimeError):
    """A message type whose definition cannot be found in the ament index."""


def _msg_file(pkg: str, name: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        share = Path(get_package_share_directory(pkg))
    except PackageNotFoundError as exc:
        raise MsgDefError(f"package {pkg!r} is not in AMENT_PREFIX_PATH (needed for {pkg}/msg/{name})") from exc
    path = share / "msg" / f"{name}.msg"
    if not path.is_file():
        raise MsgDefError(f"no message definition {path}")
    return path


def _field_types(text: str, pkg: str) -> list[tuple[str, str]]:
    """(package, name) of every non-builtin field type in a .msg text."""
    found = []
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if re.match(r"^\S+\s+[A-Za-z_]\w*\s*=", line):
            continue  # a constant ("uint8 MODE_STAND=1"): builtin types only
        type_token = line.split()[0]
        base = re.sub(r"\[.*\]$", "", type_token)
        base = re.sub(r"<=\d+$", "", base)
        if base in _BUILTIN_TYPES:
            continue
        if "/" in base:
            parts = base.split("/")
            found.append((parts[0], parts[-1]))
        elif base == "Header":
            found.append(("std_msgs", "Header"))
        else:
            found.append((pkg, base))
    return found


def message_definition(type_name: str) -> str:
    """Full ros2msg schema text for `pkg/msg/Name` (or `pkg/Name`): the type, then each dependency once."""
    parts = type_name.split("/")
    pkg, name = parts[0], parts[-1]
    main_text = _msg_file(pkg, name).read_text()
    seen: set[tuple[str, str]] = {(pkg, name)}
    blocks: list[str] = []
    queue = _field_types(main_text, pkg)
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = _msg_file(*dep).read_text()
        blocks.append(f"{_SEPARATOR}\nMSG: {dep[0]}/{dep[1]}\n{text}")
        queue.extend(_field_types(text, dep[0]))
    return "\n".join([main_text.rstrip("\n")] + [b.rstrip("\n") for b in blocks]) + "\n"


class McapSink:
    """Thread-safe writer of serialized ROS 2 messages into one MCAP file."""

    def __init__(self, path: str | os.PathLike):
        from mcap.well_known import SchemaEncoding
        from mcap.writer import CompressionType, Writer

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile="ros2", library="jumper_policy recorder")
        self._schema_encoding = SchemaEncoding.ROS2
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._lock = threading.Lock()
        self.counts: dict[str, int] = {}
        self._closed = False

    def add_topic(self, topic: str, type_name: str) -> None:
        with self._lock:
            if topic in self._channels:
                return
            if type_name not in self._schemas:
                schema_name = type_name.replace("/msg/", "/")
                self._schemas[type_name] = self._writer.register_schema(
                    schema_name, self._schema_encoding, message_definition(type_name).encode()
                )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name]
            )
            self.counts[topic] = 0

    def write(self, topic: str, data: bytes, log_time_ns: int | None = None) -> None:
        with self._lock:
            if self._closed:
                return
            t = time.time_ns() if log_time_ns is None else log_time_ns
            self._writer.add_message(
                channel_id=self._channels[topic], log_time=t, publish_time=t, sequence=self.counts[topic],
                data=bytes(data),
            )
            self.counts[topic] += 1

    def close(self) -> None:
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._writer.finish()
            self._file.close()


def message_class(type_name: str):
    """The Python class of `pkg/msg/Name` (what rosidl_runtime_py.get_message does; that wheel is not installed)."""
    import importlib

    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def main(args=None) -> None:
    import rclpy

    from jumper_policy.stopping import init_with_stop_flag, spin_until
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    class Recorder(Node):
        def __init__(self):
            super().__init__("recorder")
            self.declare_parameter("output", "recording.mcap")
            # dynamic typing: `-p topics:=[]` (an empty list has no element type) means "all topics" too
            self.declare_parameter("topics", [""], ParameterDescriptor(dynamic_typing=True))
            self.declare_parameter("discovery_period_s", 1.0)
            out = self.get_parameter("output").value
            wanted = [str(t) for t in (self.get_parameter("topics").value or []) if t]
            self.sink = McapSink(out)
            self._wanted = set(wanted)
            self._subs = {}
            self.get_logger().info(f"recording {sorted(self._wanted) or 'all topics'} to {out}")
            self.create_timer(float(self.get_parameter("discovery_period_s").value), self._discover)
            self._discover()

        def _discover(self):
            for topic, types in self.get_topic_names_and_types():
                if topic in self._subs or (self._wanted and topic not in self._wanted):
                    continue
                if topic.startswith("/rosout") or topic == "/parameter_events":
                    continue
                publishers = self.get_publishers_info_by_topic(topic)
                if not publishers:
                    continue  # seen through a subscriber only: wait for a publisher to pick a compatible QoS
                type_name = types[0]
                try:
                    self.sink.add_topic(topic, type_name)
                    msg_type = message_class(type_name)
                except (MsgDefError, AttributeError, ModuleNotFoundError, ValueError) as exc:
                    self.get_logger().warning(f"not recording {topic}: {exc}")
                    self._subs[topic] = None
                    continue
                # a reliable subscription never matches a best-effort publisher; a best-effort one matches both
                best_effort = any(i.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for i in publishers)
                qos = qos_profile_sensor_data if best_effort else QoSProfile(depth=50)
                self._subs[topic] = self.create_subscription(
                    msg_type, topic, lambda data, t=topic: self.sink.write(t, data), qos, raw=True
                )

    stop = init_with_stop_flag(args)  # SIGINT/SIGTERM only set a flag (jumper_policy/stopping.py says why)
    node = Recorder()
    try:
        spin_until(node, stop)
    finally:
        node.sink.close()
        node.get_logger().info(f"wrote {node.sink.path}: {node.sink.counts}")
        node.destroy_node()
        rclpy.try_shutdown()
