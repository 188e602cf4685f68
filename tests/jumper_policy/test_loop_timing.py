"""loop_timing: control-period regularity and command age of a recorded loop, in the robot's clock."""

from __future__ import annotations

import json

import numpy as np
import pytest

from jumper_policy import loop_timing as lt

PERIOD = 0.02
DT = 0.002


def _states(seconds: float, wall_of):
    stamps = np.arange(1, int(round(seconds / DT)) + 1) * DT
    return stamps, np.array([wall_of(t) for t in stamps])


def test_a_regular_loop_is_on_period_with_the_age_it_was_given():
    # robot clock = wall clock + 100 s; states reach the recorder 0.2 ms after their stamp, commands 4 ms after
    states, states_log = _states(4.0, lambda t: t + 100.0002)
    cmd = np.arange(10, 200) * PERIOD + 0.001
    r = lt.loop_timing(cmd, cmd + 100.004, states, states_log)
    assert r.period_s == pytest.approx(PERIOD)
    assert r.commands == cmd.size
    assert r.period_off_fraction == 0.0
    assert r.period_ms["p1"] == pytest.approx(20.0) and r.period_max_ms == pytest.approx(20.0)
    # the newest state received by then is stamped within one 2 ms step before the receipt: the age is 3-4 ms
    assert 3.0 - 1e-6 <= r.command_age_ms["p50"] <= 4.0 + 1e-6
    assert r.command_age_max_ms <= 4.0 + 1e-6
    assert r.joint_state_gap_max_ms == pytest.approx(2.0)
    assert r.real_time_factor == pytest.approx(1.0)


def test_bunched_ticks_and_late_commands_show():
    states, states_log = _states(4.0, lambda t: t)
    # every 4th tick runs 15 ms late, the next one on time: periods of 35 and 5 ms; every 10th command (another
    # one) spends 12 ms on the wire, the others 2 ms
    cmd = np.arange(10, 190) * PERIOD
    late = np.arange(cmd.size) % 4 == 0
    slow_wire = np.arange(cmd.size) % 10 == 3
    cmd = cmd + np.where(late, 0.015, 0.0)
    cmd_log = cmd + np.where(slow_wire, 0.012, 0.002)
    r = lt.loop_timing(cmd, cmd_log, states, states_log, period_s=PERIOD, tolerance_ms=3.0)
    assert r.period_off_fraction == pytest.approx(0.5, abs=0.01)  # the 35 ms and the 5 ms periods
    assert r.period_max_ms == pytest.approx(35.0) and r.period_ms["p1"] == pytest.approx(5.0)
    assert r.command_age_max_ms == pytest.approx(12.0, abs=DT * 1e3)
    assert r.command_age_ms["p50"] <= 2.0 + 1e-6
    assert "% off 20 ms by > 3 ms" in r.table()


def test_a_slow_sim_and_a_lost_state_show():
    states, states_log = _states(4.0, lambda t: t / 0.8)  # sim time at 0.8 of the wall clock
    keep = np.ones(states.size, bool)
    keep[500:510] = False  # 10 states lost: a 22 ms gap
    cmd = np.arange(10, 190) * PERIOD
    r = lt.loop_timing(cmd, cmd / 0.8 + 0.001, states[keep], states_log[keep])
    assert r.real_time_factor == pytest.approx(0.8, rel=1e-3)
    assert r.joint_state_gap_max_ms == pytest.approx(22.0)


@pytest.mark.parametrize("case, match", [
    ("few_commands", "2 joint commands"),
    ("no_states", "0 joint states"),
    ("still_stamps", "do not advance"),
    ("commands_first", "before the first joint state"),
    ("lengths", "differ in length"),
])
def test_unusable_input_names_the_cause(case, match):
    states, states_log = _states(1.0, lambda t: t)
    cmd = np.arange(1, 40) * PERIOD
    args = dict(command_stamp_s=cmd, command_log_s=cmd + 0.001, state_stamp_s=states, state_log_s=states_log)
    if case == "few_commands":
        args.update(command_stamp_s=cmd[:2], command_log_s=cmd[:2])
    elif case == "no_states":
        args.update(state_stamp_s=states[:0], state_log_s=states_log[:0])
    elif case == "still_stamps":
        args.update(command_stamp_s=np.zeros(5), command_log_s=np.arange(5.0))
    elif case == "commands_first":
        args.update(command_log_s=cmd - 10.0)
    else:
        args.update(command_log_s=cmd[:-1])
    with pytest.raises(lt.TimingError, match=match):
        lt.loop_timing(**args)


serialization = pytest.importorskip("rclpy.serialization")


def _write_recording(path, with_commands=True):
    from jumper_msgs.msg import JointCommand
    from sensor_msgs.msg import JointState

    from jumper_policy.recorder import McapSink

    def stamp(msg, t):
        ns = int(round(t * 1e9))
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000

    sink = McapSink(path)
    sink.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    if with_commands:
        sink.add_topic("/joint_command", "jumper_msgs/msg/JointCommand")
    for k in range(1, 1001):
        t = k * DT
        js = JointState(name=["a"], position=[0.0], velocity=[0.0])
        stamp(js, t)
        sink.write("/joint_states", serialization.serialize_message(js), log_time_ns=int((t + 50.0) * 1e9))
        if with_commands and k % 10 == 5:  # ticks 1 ms after a state, received 3 ms after the tick
            cmd = JointCommand(joint_names=["a"], position=[0.0], velocity=[0.0], kp=[1.0], kd=[0.1], effort=[0.0])
            stamp(cmd, t + 0.001)
            sink.write("/joint_command", serialization.serialize_message(cmd),
                       log_time_ns=int((t + 50.004) * 1e9))
    sink.close()


def test_cli_reads_a_recording_prints_the_table_and_writes_json(tmp_path, capsys):
    pytest.importorskip("jumper_msgs.msg")
    rec = tmp_path / "loop.mcap"
    _write_recording(rec)
    out = tmp_path / "timing.json"
    assert lt.main([str(rec), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "control period" in text and "0 % off 20 ms" in text
    data = json.loads(out.read_text())
    assert data["commands"] == 100 and data["period_off_fraction"] == 0.0
    assert 2.0 - 1e-6 <= data["command_age_ms"]["p50"] <= 3.0 + 1e-6


def test_cli_without_the_command_topic_is_exit_2_naming_it(tmp_path, capsys):
    pytest.importorskip("jumper_msgs.msg")
    rec = tmp_path / "states_only.mcap"
    _write_recording(rec, with_commands=False)
    assert lt.main([str(rec)]) == 2
    assert "no /joint_command in the recording" in capsys.readouterr().err
    bad = tmp_path / "not.mcap"
    bad.write_text("not an mcap file")
    assert lt.main([str(bad)]) == 2
    assert "cannot read as MCAP" in capsys.readouterr().err
