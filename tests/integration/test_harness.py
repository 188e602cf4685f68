"""The probe itself: entities change on its executor thread, so churn never stops it hearing.

Session 9's CI lost five closed-loop tests to one unsubscribe made from the test thread while the probe's executor
built a wait set (rclpy raised InvalidHandle inside spin). These tests pin the fix.
"""

from __future__ import annotations

import threading
import time

import harness as H
import pytest


@pytest.fixture
def probe(ros_env, ros_domain_id):
    probe = H.Probe(ros_domain_id, name="harness_probe")
    yield probe
    probe.close()


def test_on_executor_runs_on_the_probe_thread_and_hands_back_the_result_or_the_error(probe):
    assert probe.on_executor(lambda: threading.current_thread().name) == "probe"

    def broken():
        raise ValueError("a broken task")

    with pytest.raises(ValueError, match="a broken task"):
        probe.on_executor(broken)
    probe.check_alive()  # the task's error went to the caller, not into the executor
    assert probe.on_executor(lambda: 41 + 1) == 42


def test_the_probe_survives_subscription_and_publisher_churn_under_traffic(probe):
    from rclpy.qos import qos_profile_sensor_data
    from std_msgs.msg import Bool

    # Many live entities widen the window in which the executor holds handles for its wait set: with the old
    # destroy-from-the-test-thread probe this loop killed the executor in about one run of four.
    topics = [f"/churn_{i}" for i in range(30)]
    steady = [probe.subscribe(Bool, t, qos_profile_sensor_data) for t in topics]
    pubs = [probe.publisher(Bool, t, qos_profile_sensor_data) for t in topics]
    rounds, deadline = 0, time.monotonic() + 4.0
    while time.monotonic() < deadline:
        stream = probe.subscribe(Bool, topics[rounds % len(topics)], qos_profile_sensor_data)
        extra = probe.publisher(Bool, topics[(rounds + 1) % len(topics)], qos_profile_sensor_data)
        for pub in pubs:
            pub.publish(Bool(data=True))
        probe.unsubscribe(stream)
        probe.destroy_publisher(extra)
        probe.check_alive()
        rounds += 1
    assert rounds > 50, f"only {rounds} churn rounds in 4 s"
    for stream in steady:
        stream.clear()
    H.wait_until(lambda: (pubs[0].publish(Bool(data=True)), len(steady[0]) > 0)[1], 10.0,
                 "a message on a steady subscription after the churn")
    probe.check_alive()
