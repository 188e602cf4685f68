"""Every mode transition: the allowed ones happen, the others are refused with a reason."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from jumper_policy.modes import ALLOWED, Mode, ModeMachine

DEFAULT = np.array([0.0, 0.9, -1.8] * 4)
LYING = np.array([0.0, 1.4, -2.6] * 4)


def machine_in(mode: Mode) -> ModeMachine:
    m = ModeMachine(DEFAULT, stand_duration_s=1.0)
    if mode in (Mode.STAND, Mode.POLICY):
        assert m.request(Mode.STAND, 0.0, measured_pos=LYING).ok
    if mode == Mode.POLICY:
        assert m.request(Mode.POLICY, 1.0).ok
    if mode == Mode.DAMPING:
        m.trip("test trip", 0.0)
    assert m.mode == mode
    return m


@pytest.mark.parametrize("start,target", list(itertools.product(Mode, Mode)))
def test_every_request(start, target):
    m = machine_in(start)
    result = m.request(target, 2.0, measured_pos=LYING)
    if start == Mode.DAMPING and target != Mode.DAMPING:
        assert not result.ok and "latched" in result.message and m.mode == Mode.DAMPING
    elif target == start or target in ALLOWED[start]:
        assert result.ok, result.message
        assert m.mode == target
    else:
        assert not result.ok and "not allowed" in result.message and m.mode == start


def test_passive_to_policy_says_stand_first():
    result = machine_in(Mode.PASSIVE).request(Mode.POLICY, 0.0)
    assert not result.ok and "stand first" in result.message


@pytest.mark.parametrize("start", list(Mode))
def test_trip_from_every_mode_latches(start):
    m = machine_in(start)
    m.trip("stale: imu", 3.0)
    assert m.mode == Mode.DAMPING
    assert not m.request(Mode.STAND, 3.1, measured_pos=LYING).ok
    if start != Mode.DAMPING:
        assert m.damping_reason == "stale: imu"


@pytest.mark.parametrize("start", [Mode.PASSIVE, Mode.STAND, Mode.POLICY])
def test_reset_only_leaves_damping(start):
    m = machine_in(start)
    assert not m.reset(1.0).ok and m.mode == start
    m.trip("x", 1.0)
    assert m.reset(1.5).ok and m.mode == Mode.PASSIVE and m.damping_reason == ""


def test_stand_interpolates_then_holds_and_gates_policy():
    m = ModeMachine(DEFAULT, stand_duration_s=2.0)
    assert not m.request(Mode.STAND, 0.0).ok  # no measured pose
    assert m.request(Mode.STAND, 10.0, measured_pos=LYING).ok
    assert np.allclose(m.stand_target(10.0), LYING)
    assert np.allclose(m.stand_target(11.0), 0.5 * (LYING + DEFAULT))
    assert np.allclose(m.stand_target(15.0), DEFAULT)
    refused = m.request(Mode.POLICY, 11.0)
    assert not refused.ok and "1.00 s left" in refused.message
    refused = m.request(Mode.POLICY, 12.5, policy_problems=["stance_leg: policy has 'RR'"])
    assert not refused.ok and "stance_leg" in refused.message and m.mode == Mode.STAND
    assert m.request(Mode.POLICY, 12.5).ok


def test_stand_rejects_bad_pose():
    m = ModeMachine(DEFAULT, 1.0)
    assert not m.request(Mode.STAND, 0.0, measured_pos=np.full(12, np.nan)).ok
    assert not m.request(Mode.STAND, 0.0, measured_pos=np.zeros(11)).ok
    assert m.mode == Mode.PASSIVE


def test_parse_names():
    assert Mode.parse(" Policy ") == Mode.POLICY
    with pytest.raises(ValueError, match="allowed"):
        Mode.parse("walk")


@pytest.mark.parametrize("start", [Mode.STAND, Mode.POLICY])
def test_restart_stand_waits_for_its_start_pose(start):
    m = machine_in(start)
    assert m.restart_stand(5.0).ok and m.mode == Mode.STAND and m.stand_pending
    with pytest.raises(RuntimeError):
        m.stand_target(5.0)  # nothing of the old stand-up is kept
    refused = m.request(Mode.POLICY, 9.0)
    assert not refused.ok and "not started" in refused.message
    assert not m.start_pending_stand(np.zeros(11), 6.0).ok and m.stand_pending
    assert m.start_pending_stand(DEFAULT, 6.0).ok and not m.stand_pending
    assert np.allclose(m.stand_target(6.0), DEFAULT) and m.stand_remaining_s(6.5) == pytest.approx(0.5)
    assert not m.start_pending_stand(LYING, 6.5).ok  # started once: not re-anchored


@pytest.mark.parametrize("start", [Mode.PASSIVE, Mode.DAMPING])
def test_restart_stand_only_from_stand_or_policy(start):
    m = machine_in(start)
    assert not m.restart_stand(1.0).ok and m.mode == start
