"""The MCAP sink writes serialized ROS 2 messages that a standard reader decodes back to the same values."""

import math

import pytest

rclpy_serialization = pytest.importorskip("rclpy.serialization")

from mcap_ros2.reader import read_ros2_messages  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from jumper_policy.recorder import McapSink, MsgDefError, message_definition  # noqa: E402


def test_schema_text_lists_each_dependency_once():
    text = message_definition("nav_msgs/msg/Odometry")
    deps = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert len(deps) == len(set(deps))
    assert "MSG: std_msgs/Header" in deps and "MSG: geometry_msgs/Quaternion" in deps


def test_unknown_type_names_the_package():
    with pytest.raises(MsgDefError, match="no_such_pkg"):
        message_definition("no_such_pkg/msg/Thing")


def test_roundtrip_through_mcap(tmp_path):
    path = tmp_path / "rec.mcap"
    sink = McapSink(path)
    sink.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    sink.add_topic("/odom", "nav_msgs/msg/Odometry")
    for i in range(20):
        js = JointState(name=["FR_hip_joint", "FR_thigh_joint"], position=[0.1 * i, -1.5], velocity=[1.0, 2.0])
        js.header.stamp.sec = i
        sink.write("/joint_states", rclpy_serialization.serialize_message(js), log_time_ns=i * 1000)
    odom = Odometry()
    odom.header.frame_id = "odom"
    odom.pose.pose.position.z = 0.27
    sink.write("/odom", rclpy_serialization.serialize_message(odom), log_time_ns=5)
    sink.close()

    got = {"/joint_states": [], "/odom": []}
    for view in read_ros2_messages(str(path)):
        got[view.channel.topic].append(view.ros_msg)
    assert len(got["/joint_states"]) == 20 and len(got["/odom"]) == 1
    assert math.isclose(got["/joint_states"][7].position[0], 0.7)
    assert list(got["/joint_states"][3].name) == ["FR_hip_joint", "FR_thigh_joint"]
    assert got["/odom"][0].header.frame_id == "odom"
    assert math.isclose(got["/odom"][0].pose.pose.position.z, 0.27)
