"""The recorder between real nodes: what it records must not depend on discovery order.

A topic first seen through a subscriber only (the controller listening to /joint_states before sim_node is known)
must still be recorded once its best-effort publisher appears: the recorder subscribes only when a publisher exists
and takes the QoS from it (a RELIABLE subscription would never match sim_node's best-effort sensors).
"""

from __future__ import annotations

import re
import time

import harness as H


def test_recorder_records_a_sensor_topic_whose_publisher_appears_late(ros_env, tmp_path):
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    lease = H.lease_domain()
    stack = H.Stack(lease.domain_id, tmp_path / "logs")
    try:
        # a listener first (as the controller is), so the topic exists before its publisher
        stack.probe.subscribe(JointState, "/joint_states", qos_profile_sensor_data)
        stack.start_recorder(tmp_path / "late.mcap", ["/joint_states"])
        # the recorder sees the topic through the listener alone: it must wait for the publisher's QoS
        stack.wait(lambda: "/joint_states" in dict(stack.probe.node.get_topic_names_and_types()), 30.0,
                   "the listener's /joint_states topic")
        time.sleep(2.0)  # several of the recorder's 1 s discovery rounds with no publisher yet
        stack.start_sim(clock_mode="lockstep")
        stack.wait(lambda: stack.listens("recorder", "/joint_states"), 30.0,
                   "the recorder's /joint_states subscription once sim_node publishes")
        stack.wait(lambda: stack.subscription_matches_publishers("recorder", "/joint_states"), 10.0,
                   "a recorder QoS that sim_node's publisher can serve")
        t0 = stack.sim_time()
        stack.wait_sim_time(t0 + 1.0, 60.0)
        assert stack.launcher.stop(stack.recorder, timeout_s=20.0) == 0
        log = stack.recorder.tail()
    finally:
        stack.close()
        lease.close()
    written = re.search(r"'/joint_states': (\d+)", log)
    assert written and int(written.group(1)) > 0, log
