"""The shipped policy (models/policies/stageN/policy.onnx, highest stage) keeps the robot up in POLICY mode.

On the course `make demo` shows that stage on (scripts/demo.py DEFAULT_COURSE), lockstep sim, controller on sim
time with autostart: once in POLICY, for STAYS_UP_S of sim time, the sim reports no fall, forbidden contact or
out-of-bounds and the controller no safety trip. Skipped while no policy is shipped. JUMPER_CANDIDATE_POLICY=path
checks that file instead (a candidate before it is copied to models/policies/).
"""

from __future__ import annotations

import os
import pathlib

import pytest

import harness as H

STAYS_UP_S = 10.0
FAILURES = {1: "fall", 2: "forbidden contact", 3: "out of bounds"}  # EpisodeStatus.TERMINATION_*


@pytest.fixture(scope="module")
def policy_under_test() -> pathlib.Path:
    candidate = os.environ.get("JUMPER_CANDIDATE_POLICY")
    if candidate:
        return pathlib.Path(candidate)
    path = H.shipped_policy()
    if path is None:
        pytest.skip(f"no policy shipped yet under {H.REPO / 'models' / 'policies'}/stage*/policy.onnx")
    return path


def test_the_shipped_policy_stays_up_in_policy_mode(ros_env, policy_under_test, tmp_path):
    from demo import DEFAULT_COURSE  # the course the demo shows this stage on

    from jumper_policy.contract import read_from_onnx

    contract = read_from_onnx(policy_under_test)
    terrain, level = DEFAULT_COURSE.get(contract.stage, ("plane", 0))
    lease = H.lease_domain()
    stack = H.Stack(lease.domain_id, tmp_path / "logs")
    try:
        stack.start_closed_loop(policy_under_test, dict(clock_mode="lockstep", terrain=terrain, level=level,
                                                        lockstep_period_s=contract.control_period_s),
                                dict(autostart=True, use_sim_time=True))
        stack.wait_mode(H.POLICY, 120.0)
        t0 = stack.sim_time()
        stack.wait(lambda: stack.sim_time() >= t0 + STAYS_UP_S or stack.mode() != H.POLICY
                   or any(m.termination in FAILURES for m in stack.episodes.msgs()), 300.0,
                   f"{STAYS_UP_S} s of sim time in POLICY")
        failures = [(round(m.sim_time, 2), FAILURES[m.termination]) for m in stack.episodes.msgs()
                    if m.termination in FAILURES]
        assert not failures, f"{policy_under_test} on {terrain} level {level}: {failures[:1]}"
        assert stack.mode() == H.POLICY, f"controller left POLICY: {stack.status.last().last_trip_reason}"
        assert stack.status.last().trip_count == 0
    finally:
        stack.close()
        lease.close()
