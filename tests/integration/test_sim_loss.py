"""Killing the simulator under a running policy: the controller falls back to DAMPING on stale inputs.

Here the controller runs on the wall clock (no use_sim_time), as a real robot runs it (`make demo` uses sim time): under sim time
a dead simulator also stops the controller's clock (no /clock), so no deadline and no staleness can elapse in
its time base; the controller then simply stops ticking. The sim is paced to real time.

Measured in the controller's time base (its JointCommand stamps, wall clock): with t_last the probe's receipt of
the last sensor message and `limit` the configured staleness threshold, no POLICY command may carry a stamp later
than t_last + limit (+ a margin for when the controller and the probe each took the last message off the wire),
and the first command after that is DAMPING. The thresholds are raised to 10 control periods so that a loaded
machine's scheduling hiccup in the live sim (two busy cores) does not trip the controller before the kill.
"""

from __future__ import annotations

import os
import re
import signal
import time

import pytest

import harness as H

STALE_PERIODS = 10.0
RX_MARGIN_S = 0.05  # the controller may take the last message off the wire this much later than the probe


@pytest.fixture
def stack(ros_env, policies, tmp_path):
    lease = H.lease_domain()
    stack = H.Stack(lease.domain_id, tmp_path / "logs")
    try:
        stack.start_closed_loop(policies[0], dict(clock_mode="realtime"), {
            "autostart": True, "use_sim_time": False,
            "supervisor.stale_joint_periods": STALE_PERIODS, "supervisor.stale_imu_periods": STALE_PERIODS})
        yield stack
    finally:
        stack.close()
        lease.close()


def test_killing_the_sim_puts_the_controller_in_damping_within_the_staleness_threshold(stack, policies):
    import yaml
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState

    from jumper_policy.contract import read_from_onnx

    contract = read_from_onnx(policies[0])
    stand_kp = yaml.safe_load((H.REPO / "config" / "controller.yaml").read_text())["controller"]["ros__parameters"][
        "stand_kp"]
    limit_s = STALE_PERIODS * contract.control_period_s
    sensors = [stack.probe.subscribe(JointState, "/joint_states", qos_profile_sensor_data),
               stack.probe.subscribe(Imu, "/imu", qos_profile_sensor_data)]
    stack.wait_mode(H.POLICY, 90.0)
    n_policy = len(stack.commands)
    stack.wait(lambda: len(stack.commands) > n_policy + 25, 30.0, "half a second of POLICY commands")
    assert stack.mode() == H.POLICY, stack.status.last().last_trip_reason

    os.killpg(stack.sim.popen.pid, signal.SIGKILL)
    stack.sim.popen.wait(10.0)
    stack.launcher.processes.remove(stack.sim)  # expected dead: check_alive() is about the controller now
    stack.wait_mode(H.DAMPING, 30.0)
    time.sleep(0.2)  # a few damping commands after the trip

    t_last = max(s.items()[-1].rx_wall_s for s in sensors)
    reason = stack.status.last().last_trip_reason
    assert reason.startswith("stale:") and ("joint_states" in reason or "imu" in reason), reason
    ages_ms = [float(a) for a in re.findall(r"([\d.]+) ms old", reason)]
    commands = [(H.seconds(m.header.stamp), H.command_kind(m, policy_kp=contract.kp[0], stand_kp=stand_kp))
                for m in stack.commands.msgs()]
    deadline = t_last + limit_s + RX_MARGIN_S
    stale_policy = [t - t_last for t, kind in commands if kind == "policy" and t > deadline]
    assert not stale_policy, f"POLICY commands {stale_policy} s after the last sensor message (limit {limit_s} s)"
    after = [kind for t, kind in commands if t > deadline]
    assert after and after[0] == "damping" and set(after) == {"damping"}, after[:5]
    last_policy = max(t for t, kind in commands if kind == "policy")
    first_damping = min(t for t, kind in commands if kind == "damping" and t > last_policy)
    # the trip happened at the first tick past the threshold: the age it measured is the threshold plus less
    # than one tick (and whatever the tick was late by, which the next tick's stamp shows)
    assert ages_ms and min(ages_ms) > 1e3 * limit_s, reason
    assert first_damping - t_last >= limit_s - RX_MARGIN_S, (first_damping - t_last, reason)
    stack.launcher.check_alive()
    print(f"\nsim killed: last sensor message at t0, last POLICY command at t0 + {1e3 * (last_policy - t_last):.0f} ms, "
          f"first DAMPING command at t0 + {1e3 * (first_damping - t_last):.0f} ms (threshold {1e3 * limit_s:.0f} ms); "
          f"controller: {reason}")
