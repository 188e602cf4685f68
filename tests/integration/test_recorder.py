"""The recorder between real nodes: what it records depends on discovery order.

It picks each topic's QoS once, from the publishers it sees when it first finds the topic. A topic it finds through
a subscriber only (the controller listening to /joint_states before sim_node is known) gets a RELIABLE
subscription, which never matches sim_node's best-effort publisher: nothing of it is recorded.
"""

from __future__ import annotations

import re

import pytest

import harness as H


@pytest.mark.xfail(strict=True, reason=(
    "recorder defect (jumper_policy/recorder.py Recorder._discover): QoS chosen once, when the topic is first seen; "
    "seen through a subscriber only -> RELIABLE subscription, incompatible with sim_node's best-effort "
    "/joint_states, 0 messages recorded. Requested in /tmp/agent_status/requests.md"))
def test_recorder_records_a_sensor_topic_whose_publisher_appears_late(ros_env, tmp_path):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    lease = H.lease_domain()
    stack = H.Stack(lease.domain_id, tmp_path / "logs")
    try:
        # a listener first (as the controller is), so the topic exists before its publisher
        stack.probe.subscribe(JointState, "/joint_states", qos_profile_sensor_data)
        stack.start_recorder(tmp_path / "late.mcap", ["/joint_states"])
        stack.wait(lambda: stack.listens("recorder", "/joint_states"), 30.0, "the recorder's /joint_states subscription")
        stack.start_sim(clock_mode="lockstep")
        stack.wait_sim_time(1.0, 60.0)
        assert stack.launcher.stop(stack.recorder, timeout_s=20.0) == 0
        log = stack.recorder.tail()
    finally:
        stack.close()
        lease.close()
    written = re.search(r"'/joint_states': (\d+)", log)
    assert written and int(written.group(1)) > 0, log
