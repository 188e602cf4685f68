"""A real-time paced sim with the controller on sim time (the combination the demo had trouble with).

Unlike lockstep, nothing waits for the controller here: the sim goes on at the wall clock's pace and the
controller's ticks follow the /clock its executor delivers. Checked: the controller ticks at its contract rate in
sim time (command stamps), STAND brings the robot up and POLICY keeps it up, with the recorder subscribed to every
topic (the demo's load).

How promptly the commands come in wall time is the benchmark's business, not this test's: sim_node's command
timeout is raised to 1 s so that a scheduling stall of the loaded machine does not drop the robot. (Started all at
once with the default 0.1 s, about one run in three here had a 0.1-0.35 s stall while the processes were still
importing and discovering on two shared cores: on sim time a command gap and sim_node damping, on the wall clock a
stale-input trip. Starting the sim paused until everyone is discovered, as here, avoided it in every run.)
"""

from __future__ import annotations

import numpy as np

import harness as H


def test_autostart_on_a_realtime_sim_with_the_controller_on_sim_time(ros_env, policies, tmp_path):
    lease = H.lease_domain()
    stack = H.Stack(lease.domain_id, tmp_path / "logs")
    try:
        def recorder_started() -> bool:
            if stack.recorder is None:
                stack.start_recorder(tmp_path / "all.mcap", [])
            return all(stack.listens("recorder", t) for t in ("/joint_states", "/clock", "/joint_command"))

        stack.start_closed_loop(policies[0], dict(clock_mode="realtime", command_timeout_s=1.0),
                                dict(autostart=True, use_sim_time=True), also_ready=recorder_started)
        stack.wait_mode(H.POLICY, 90.0)
        t0 = stack.sim_time()
        stack.wait_sim_time(t0 + 1.0, 60.0)
        failures = [(round(m.sim_time, 2), m.termination) for m in stack.episodes.msgs() if m.termination != 0]
        stamps = np.array([H.seconds(m.header.stamp) for m in stack.commands.msgs()])
        z = [m.pose.pose.position.z for m in stack.odom.msgs()]
        stack.launcher.check_alive()
        sim_log = stack.sim.tail(200)
    finally:
        stack.close()
        lease.close()
    assert not failures, f"episode ended during stand-up / policy: {failures[:1]}\n{sim_log}"
    assert "no JointCommand for" not in sim_log, sim_log
    assert min(z) > 0.15, f"base z fell to {min(z):.3f} m"
    spacing = np.median(np.diff(stamps))
    assert stamps.size > 100 and abs(spacing - 0.02) <= 0.002, f"median command spacing {spacing:.4f} s of sim time"
