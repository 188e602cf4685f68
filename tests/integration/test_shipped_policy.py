"""The shipped policy (models/policies/stageN/policy.onnx, highest stage) keeps the robot up in POLICY mode.

On the course `make demo` shows that stage on (scripts/demo.py DEFAULT_COURSE), real-time sim as the demo runs it
(commands ~3 ms after their sensors), controller on sim time with autostart: once in POLICY, for STAYS_UP_S of sim
time (a goal policy: until it reaches the goal, if sooner), the sim reports no fall, forbidden contact or
out-of-bounds and the controller no safety trip. From stage 1 on under the demo's monopedal rule: any foot but the
stance foot is a forbidden contact once the controller's STAND and the trainer's grace are over. Skipped while no
policy is shipped. JUMPER_CANDIDATE_POLICY=path checks that file instead (a candidate before it is copied to
models/policies/).
"""

from __future__ import annotations

import os
import pathlib

import pytest

import harness as H

STAYS_UP_S = 10.0
START_ATTEMPTS = 5
FAILURES = {1: "fall", 2: "forbidden contact", 3: "out of bounds"}  # EpisodeStatus.TERMINATION_*
GOAL_REACHED = 4  # a goal policy's start ends there: its training episodes did (goal reached before any failure)


@pytest.fixture(scope="module")
def policy_under_test() -> pathlib.Path:
    candidate = os.environ.get("JUMPER_CANDIDATE_POLICY")
    if candidate:
        return pathlib.Path(candidate)
    path = H.shipped_policy()
    if path is None:
        pytest.skip(f"no policy shipped yet under {H.REPO / 'models' / 'policies'}/stage*/policy.onnx")
    return path


def _one_start(policy, terrain: str, level: int, log_dir, sim_rules: dict) -> list[str]:
    """One closed-loop start; the problems seen (empty: it stayed up in POLICY for STAYS_UP_S)."""
    lease = H.lease_domain()
    stack = H.Stack(lease.domain_id, log_dir)
    try:
        # Real time, as `make demo` and a robot run it (commands ~3 ms after their sensors). Lockstep (zero delay,
        # ticks on the physics grid) is checked by `jumper-train sim2sim --grid-ticks` and in the stage-1 card.
        stack.start_closed_loop(policy, dict(clock_mode="realtime", terrain=terrain, level=level, **sim_rules),
                                dict(autostart=True, use_sim_time=True))
        stack.wait_mode(H.POLICY, 120.0)
        t0 = stack.sim_time()
        ends = FAILURES.keys() | {GOAL_REACHED}
        stack.wait(lambda: stack.sim_time() >= t0 + STAYS_UP_S or stack.mode() != H.POLICY
                   or any(m.termination in ends for m in stack.episodes.msgs()), 300.0,
                   f"{STAYS_UP_S} s of sim time in POLICY")
        ended = [m for m in stack.episodes.msgs() if m.termination in ends][:1]
        problems = [f"{FAILURES[m.termination]} at {m.sim_time:.2f} s ({m.termination_reason})"
                    for m in ended if m.termination in FAILURES]
        if ended and ended[0].termination == GOAL_REACHED:
            return problems  # the episode is over; a goal policy never trained beyond its goal
        if stack.mode() != H.POLICY:
            problems.append(f"controller left POLICY: {stack.status.last().last_trip_reason}")
        elif stack.status.last().trip_count != 0:
            problems.append(f"{stack.status.last().trip_count} safety trips")
        return problems
    finally:
        stack.close()
        lease.close()


def test_the_shipped_policy_stays_up_in_policy_mode(ros_env, policy_under_test, tmp_path):
    """Up to START_ATTEMPTS fresh starts, one must stay up; failed starts are printed. Known intermittent failures:
    stage 0 about 1 start in 5 (at the STAND -> POLICY hand-over, open). Stage 1 iteration 4484 failed 1-2 starts
    in 5 (a rear calf in the kick-up from the settled hand-over); iteration 5022, trained on that hand-over too,
    held on the first start in each run so far (models/policies/stage1/card.md)."""
    from demo import (DEFAULT_COURSE, contact_rule_sim_params, course_sim_params,  # the demo's rules
                      monopedal_grace_s, monopedal_sim_params)

    from jumper_policy.contract import read_from_onnx

    contract = read_from_onnx(policy_under_test)
    terrain, level = DEFAULT_COURSE.get(contract.stage, ("plane", 0))
    sim_rules = course_sim_params(contract.stage, contract.command_type)
    sim_rules.update(monopedal_sim_params(contract.stage, contract.stance_leg, monopedal_grace_s()))
    sim_rules.update(contact_rule_sim_params(contract.stance_leg_may_touch, contract.goal_hold_s))
    failed_starts = []
    for attempt in range(START_ATTEMPTS):
        problems = _one_start(policy_under_test, terrain, level,
                              tmp_path / f"logs{attempt}", sim_rules)
        if not problems:
            if failed_starts:
                print(f"{policy_under_test}: stayed up on start {attempt + 1}; failed starts: {failed_starts}")
            return
        failed_starts.append(problems)
    pytest.fail(f"{policy_under_test} on {terrain} level {level}: every one of {START_ATTEMPTS} starts failed: "
                f"{failed_starts}")
