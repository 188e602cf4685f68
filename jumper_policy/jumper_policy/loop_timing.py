"""`loop_timing`: how regular and how prompt a recorded closed loop was, in the robot's (or the sim's) own time.

    ros2 run jumper_policy loop_timing recording.mcap [--period-s 0.02] [--tolerance-ms 3] [--json out.json]

A policy trained on ticks every control period, each command acting a few ms after the state it was computed
from, meets two things in a ROS loop that the trainer and `jumper-train sim2sim` do not have: ticks that run late
or bunch up, and commands that arrive late. Both are measured here in the clock of the robot's stamps (sim time
under sim_node), from a recording (`recorder`, or `ros2 bag record` as MCAP) of /joint_states and
/joint_command:

- control period: the spacing of consecutive command stamps (the controller stamps each command with its tick's
  time); `off` is the fraction of periods further than --tolerance-ms from --period-s.
- command age at receipt: the robot's time when the recorder received the command, minus its stamp. The robot's
  time at a wall instant is the newest joint-state stamp received by then, so this is an estimate from the
  recorder's side of the wire, within a joint-state period (2 ms at 500 Hz).
- joint-state gap: the largest spacing of joint-state stamps (a lost message, or a stalled robot / sim).
- real-time factor: robot seconds per wall second over the recording.

This tool found the demo's trouble at the pits: sim_node caught up after each stall in a burst of sim time, and
25-60 % of the controller's periods were off by more than 3 ms, commands up to 32 ms late (jumper_sim.pacing).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pathlib
import sys
from typing import Sequence

import numpy as np

PERCENTILES = (1, 50, 99)
AGE_PERCENTILES = (50, 90, 99)


class TimingError(ValueError):
    """The recording cannot give a timing report (missing topic, too few messages)."""


@dataclasses.dataclass(frozen=True)
class LoopTiming:
    """The report; times in ms of the robot's clock, percentiles keyed "p1", "p50", ...."""

    commands: int
    period_s: float
    tolerance_ms: float
    period_ms: dict[str, float]
    period_max_ms: float
    period_off_fraction: float
    command_age_ms: dict[str, float]
    command_age_max_ms: float
    joint_state_gap_max_ms: float
    real_time_factor: float

    def table(self) -> str:
        p = self.period_ms
        a = self.command_age_ms
        rows = [
            ("control period", f"p1 {p['p1']:.1f} | p50 {p['p50']:.1f} | p99 {p['p99']:.1f} | max "
                               f"{self.period_max_ms:.1f} ms; {100 * self.period_off_fraction:.0f} % off "
                               f"{1e3 * self.period_s:g} ms by > {self.tolerance_ms:g} ms"),
            ("command age at receipt", f"p50 {a['p50']:.1f} | p90 {a['p90']:.1f} | p99 {a['p99']:.1f} | max "
                                       f"{self.command_age_max_ms:.1f} ms"),
            ("joint-state gap", f"max {self.joint_state_gap_max_ms:.1f} ms"),
            ("real-time factor", f"{self.real_time_factor:.2f}"),
        ]
        width = max(len(name) for name, _ in rows)
        head = f"loop timing ({self.commands} commands)"
        return "\n".join([head] + [f"  {name:<{width}}  {value}" for name, value in rows])


def loop_timing(command_stamp_s: np.ndarray, command_log_s: np.ndarray, state_stamp_s: np.ndarray,
                state_log_s: np.ndarray, period_s: float | None = None, tolerance_ms: float = 3.0) -> LoopTiming:
    """The report from the stamps (robot clock) and log times (recorder's wall clock) of commands and joint states.

    period_s None: the median command spacing, rounded to 1 ms.
    """
    cmd_stamp, cmd_log = np.asarray(command_stamp_s, float), np.asarray(command_log_s, float)
    st_stamp, st_log = np.asarray(state_stamp_s, float), np.asarray(state_log_s, float)
    if cmd_stamp.shape != cmd_log.shape or st_stamp.shape != st_log.shape:
        raise TimingError("stamps and log times differ in length")
    if cmd_stamp.size < 3:
        raise TimingError(f"{cmd_stamp.size} joint commands: need at least 3")
    if st_stamp.size < 2:
        raise TimingError(f"{st_stamp.size} joint states: need at least 2")
    order = np.argsort(cmd_log, kind="stable")
    cmd_stamp, cmd_log = cmd_stamp[order], cmd_log[order]
    periods = np.diff(cmd_stamp)
    if period_s is None:
        period_s = round(float(np.median(periods)), 3)
    if not period_s > 0.0:
        raise TimingError(f"control period {period_s} s: the command stamps do not advance")
    order = np.argsort(st_log, kind="stable")
    st_stamp, st_log = st_stamp[order], st_log[order]
    robot_time = np.maximum.accumulate(st_stamp)  # the robot's clock as the recorder knew it at each receipt
    known = np.searchsorted(st_log, cmd_log, side="right") - 1
    seen = known >= 0  # commands received before any joint state have no robot time to compare with
    if not seen.any():
        raise TimingError("every joint command was received before the first joint state")
    age = robot_time[known[seen]] - cmd_stamp[seen]
    wall = st_log[-1] - st_log[0]
    ms = 1e3
    return LoopTiming(
        commands=int(cmd_stamp.size),
        period_s=float(period_s),
        tolerance_ms=float(tolerance_ms),
        period_ms={f"p{q}": float(ms * v) for q, v in zip(PERCENTILES, np.percentile(periods, PERCENTILES))},
        period_max_ms=float(ms * periods.max()),
        period_off_fraction=float(np.mean(np.abs(periods - period_s) > tolerance_ms / ms)),
        command_age_ms={f"p{q}": float(ms * v) for q, v in zip(AGE_PERCENTILES, np.percentile(age, AGE_PERCENTILES))},
        command_age_max_ms=float(ms * age.max()),
        joint_state_gap_max_ms=float(ms * np.diff(np.sort(st_stamp)).max()),
        real_time_factor=float((st_stamp.max() - st_stamp.min()) / wall) if wall > 0.0 else float("nan"),
    )


def read_recording(path: str | pathlib.Path, joint_states: str = "/joint_states",
                   joint_command: str = "/joint_command") -> tuple[np.ndarray, ...]:
    """(command stamps, command log times, joint-state stamps, joint-state log times), in s, from an MCAP file."""
    from .replay import ReplayError, _messages, _recorded_topics, _stamp_s

    path = pathlib.Path(path)
    try:
        missing = {joint_states, joint_command} - _recorded_topics(path)
        if missing:
            raise TimingError(f"{path}: no {', '.join(sorted(missing))} in the recording")
        columns: dict[str, tuple[list[float], list[float]]] = {joint_states: ([], []), joint_command: ([], [])}
        for topic, log_ns, msg in _messages(path, [joint_states, joint_command]):
            stamps, logs = columns[topic]
            stamps.append(_stamp_s(msg.header.stamp))
            logs.append(1e-9 * log_ns)
    except ReplayError as exc:
        raise TimingError(str(exc)) from exc
    (cs, cl), (ss, sl) = columns[joint_command], columns[joint_states]
    return np.array(cs), np.array(cl), np.array(ss), np.array(sl)


def report(path: str | pathlib.Path, period_s: float | None = None, tolerance_ms: float = 3.0) -> LoopTiming:
    return loop_timing(*read_recording(path), period_s=period_s, tolerance_ms=tolerance_ms)


def main(argv: Sequence[str] | None = None) -> int:
    if argv is None:
        from rclpy.utilities import remove_ros_args  # `ros2 run ... --ros-args ...` passes these along

        argv = remove_ros_args(sys.argv)[1:]
    parser = argparse.ArgumentParser(prog="loop_timing", description=__doc__.split("\n\n")[0])
    parser.add_argument("recording", help="MCAP file with /joint_states and /joint_command")
    parser.add_argument("--period-s", type=float, default=None,
                        help="the controller's period (default: the median command spacing)")
    parser.add_argument("--tolerance-ms", type=float, default=3.0, help="a period further off than this is 'off'")
    parser.add_argument("--json", type=pathlib.Path, default=None, help="also write the report as JSON")
    args = parser.parse_args(argv)
    try:
        result = report(args.recording, args.period_s, args.tolerance_ms)
    except TimingError as exc:
        print(f"loop_timing: {exc}", file=sys.stderr)
        return 2
    print(result.table())
    if args.json is not None:
        args.json.write_text(json.dumps(dataclasses.asdict(result), indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
