"""A real-time paced sim with the controller on sim time (the combination the demo had trouble with).

Unlike lockstep, nothing waits for the controller here: the sim goes on at the wall clock's pace and the
controller's ticks follow the /clock its executor delivers. A controller stall shows as a gap in its command
stamps (sim time) and as sim_node's "no JointCommand for 0.1 s" damping, which drops the robot. With the recorder
subscribed to every topic (the demo's load), the stand-up must hold the robot and the command stream must not
gap beyond the sim's command timeout.

The sim starts paused and runs once controller and recorder are discovered. Started all at once instead (as
scripts/demo.py does), about one run in three here had a 0.1-0.35 s stall while the other processes were still
importing and discovering on the two shared cores: on sim time a command gap (sim_node damping), on the wall clock
a stale-input trip (controller DAMPING). That is start-up contention, not the control loop; in steady state the
stream holds (this test, repeatedly).
"""

from __future__ import annotations

import numpy as np

import harness as H


def test_autostart_stands_up_on_a_realtime_sim_with_the_controller_on_sim_time(ros_env, policies, tmp_path):
    lease = H.lease_domain()
    stack = H.Stack(lease.domain_id, tmp_path / "logs")
    try:
        def recorder_started() -> bool:
            if stack.recorder is None:
                stack.start_recorder(tmp_path / "all.mcap", [])
            return all(stack.listens("recorder", t) for t in ("/joint_states", "/clock", "/joint_command"))

        stack.start_closed_loop(policies[0], dict(clock_mode="realtime"), dict(autostart=True, use_sim_time=True),
                                also_ready=recorder_started)
        stack.wait_mode(H.POLICY, 90.0)
        t0 = stack.sim_time()
        stack.wait_sim_time(t0 + 1.0, 60.0)
        sim_log = stack.sim.tail(200)
        failures = [(round(m.sim_time, 2), m.termination) for m in stack.episodes.msgs() if m.termination != 0]
        stamps = np.array([H.seconds(m.header.stamp) for m in stack.commands.msgs()])
        stack.launcher.check_alive()
    finally:
        stack.close()
        lease.close()
    assert "no JointCommand for" not in sim_log, sim_log
    assert not failures, f"episode ended during stand-up / policy: {failures[:1]}\n{sim_log}"
    gaps = np.diff(stamps)
    # stamps are the controller's sim time; the probe may have joined late, but from then on nothing is lost
    assert gaps.size > 40 and gaps.max() < 0.1, f"largest gap between commands {gaps.max():.3f} s of sim time"
