"""`replay`: feed a recorded closed loop back through a policy and compare its joint targets with the recorded ones.

    ros2 run jumper_policy replay recording.mcap --policy policy.onnx [--tolerance 1e-3] [--json out.json]

The recording (MCAP from `recorder` or `ros2 bag`) needs the controller's inputs (/joint_states, /imu, and what the
policy observes of /heightmap/*, /odom, /cmd_vel, /goal_pose) and its output /joint_command. Every recorded command
whose gains are the policy's (kp, kd of its contract) was a POLICY tick; for each one the replay rebuilds the
observation from the latest input of every kind logged before that command, with the controller's own code
(ControllerCore: the same input checks, ObservationBuilder and history), last_action recovered from the previous
recorded command (zeros where a POLICY segment starts, as the controller resets it there; the previous tick's own
raw action where that tick replayed exactly, because the action clip and the supervisor's limits make the sent
target differ from offset + scale * action), runs the ONNX policy, maps and limits the action as the controller
does, and reports |replayed - recorded| per joint. Exit code 0 when the
largest difference is within --tolerance, 1 above it, 2 when the replay cannot run (bad file, refused policy).

What remains with the very policy that drove the recording is timing: "latest" means latest in the recording's
log-time order (when the recorder received it), while the controller used whatever its executor had taken off the
wire when its tick ran. Under a lockstep sim the sensor messages of a whole control period arrive as one burst just
before the period's /clock, and the controller often ticks while it is still working through that burst: it used a
sample 0-10 ms old (measured on this stack: the newest one in about a third of the ticks). Such a tick differs by
the policy's response to those few ms of motion: 1e-5..1e-4 rad for a robot standing still, up to 0.2 rad for a
trained stage-0 policy swinging into its handstand. The others replay bit for bit, and a different policy or
observation builder differs on every tick. (A recording can only replay exactly if it says which sample each
tick used, e.g. a command stamped with its JointState's stamp.)
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
from dataclasses import dataclass, field
from typing import Iterator, Sequence

import numpy as np

from jumper_policy.config import ControllerConfig, load_config
from jumper_policy.core import ControllerCore

EXIT_OK, EXIT_OVER_TOLERANCE, EXIT_ERROR = 0, 1, 2
EXACT_RAD = 1e-9  # a tick whose targets agree this closely replayed bit for bit (up to the float64 round trip)


class ReplayError(RuntimeError):
    """A recording or policy the replay cannot use; the message says why."""


@dataclass
class ReplayReport:
    recording: str
    policy: str
    joint_names: tuple[str, ...]
    stamps_s: np.ndarray  # (T,) recorded command stamps of the replayed POLICY ticks
    abs_diff_rad: np.ndarray  # (T, J) |replayed target - recorded target|
    segments: int  # POLICY stretches (each starts with last_action = 0)
    skipped: dict[str, int] = field(default_factory=dict)  # POLICY ticks not replayed -> why
    limited_ticks: int = 0  # ticks where the supervisor's joint-range / torque limit moved the replayed target
    rejected_inputs: dict[str, int] = field(default_factory=dict)

    @property
    def n_ticks(self) -> int:
        return int(self.stamps_s.size)

    @property
    def max_abs_rad(self) -> float:
        return float(self.abs_diff_rad.max()) if self.n_ticks else float("nan")

    @property
    def median_abs_rad(self) -> float:
        return float(np.median(self.abs_diff_rad)) if self.n_ticks else float("nan")

    @property
    def exact_ticks(self) -> int:
        return int(np.count_nonzero(self.abs_diff_rad.max(axis=1) <= EXACT_RAD)) if self.n_ticks else 0

    def per_joint(self) -> list[tuple[str, float, float]]:
        return [(name, float(self.abs_diff_rad[:, j].max()), float(np.median(self.abs_diff_rad[:, j])))
                for j, name in enumerate(self.joint_names)]

    def table(self) -> str:
        width = max(len(n) for n in self.joint_names + ("all joints",))
        lines = [f"{'joint':<{width}}  {'max |d| rad':>12}  {'median |d| rad':>14}"]
        lines += [f"{name:<{width}}  {mx:12.3e}  {md:14.3e}" for name, mx, md in self.per_joint()]
        lines.append(f"{'all joints':<{width}}  {self.max_abs_rad:12.3e}  {self.median_abs_rad:14.3e}")
        return "\n".join(lines)

    def summary(self) -> str:
        text = (f"{self.n_ticks} POLICY ticks in {self.segments} segment(s), {self.exact_ticks} replayed exactly "
                f"(<= {EXACT_RAD:g} rad), {self.limited_ticks} with targets limited by the supervisor")
        if self.skipped:
            text += "; not replayed: " + ", ".join(f"{n} ({why})" for why, n in sorted(self.skipped.items()))
        if self.rejected_inputs:
            text += "; inputs rejected as the controller would: " + json.dumps(self.rejected_inputs, sort_keys=True)
        return text

    def to_json(self) -> dict:
        return {
            "recording": self.recording, "policy": self.policy, "ticks": self.n_ticks, "segments": self.segments,
            "exact_ticks": self.exact_ticks, "limited_ticks": self.limited_ticks, "skipped": self.skipped,
            "rejected_inputs": self.rejected_inputs, "max_abs_rad": self.max_abs_rad,
            "median_abs_rad": self.median_abs_rad,
            "per_joint": {name: {"max_abs_rad": mx, "median_abs_rad": md} for name, mx, md in self.per_joint()},
        }


def _stamp_s(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _messages(path: pathlib.Path, topics: Sequence[str]) -> Iterator[tuple[str, int, object]]:
    """(topic, log time ns, decoded message) in log-time order."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _schema, channel, message, decoded in reader.iter_decoded_messages(topics=list(topics),
                                                                                   log_time_order=True):
                yield channel.topic, message.log_time, decoded
    except (McapError, ValueError, EOFError) as exc:  # truncated or not an MCAP file at all
        raise ReplayError(f"{path}: cannot read as MCAP ({type(exc).__name__}: {exc})") from exc


def _recorded_topics(path: pathlib.Path) -> set[str]:
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as stream:
            summary = make_reader(stream).get_summary()
    except (McapError, ValueError, EOFError) as exc:
        raise ReplayError(f"{path}: cannot read as MCAP ({type(exc).__name__}: {exc})") from exc
    if summary is None:
        raise ReplayError(f"{path}: MCAP file without a summary (the recording was not closed properly)")
    return {c.topic for c in summary.channels.values()}


class _Replayer:
    """Feeds recorded messages to a ControllerCore as the node would and replays every POLICY tick."""

    def __init__(self, config: ControllerConfig, policy_path: pathlib.Path) -> None:
        core = ControllerCore(config, policy_path)
        if core.policy is None:
            raise ReplayError("policy refused: " + " | ".join(core.policy_problems))
        self.core = core
        c = core.policy.contract
        self.contract = c
        self.kp = np.asarray(c.kp, dtype=np.float64)
        self.kd = np.asarray(c.kd, dtype=np.float64)
        self.names = tuple(c.joint_names)
        t = config.topics
        self.handlers = {
            t.joint_states: self._joint_state, t.imu: self._imu, t.odom: self._odom,
            t.height_body: lambda m, s: self._heightmap(m, s, "height_body"),
            t.height_foot: lambda m, s: self._heightmap(m, s, "height_foot"),
            t.cmd_vel: lambda m, s: core.on_cmd_vel(m.linear.x, m.linear.y, m.angular.z),
            t.goal_pose: lambda m, s: core.on_goal(m.pose.position.x, m.pose.position.y),
        }
        self.command_topic = t.joint_command
        self.previous_target: np.ndarray | None = None  # the last recorded command, if it was a POLICY tick
        self.previous_exact_action: np.ndarray | None = None  # its raw action, if that tick replayed exactly
        self.stamps: list[float] = []
        self.diffs: list[np.ndarray] = []
        self.segments = 0
        self.skipped: dict[str, int] = {}
        self.limited = 0

    # the node's message -> core conversions (jumper_policy/node.py), on decoded MCAP messages
    def _joint_state(self, m, now_s: float) -> None:
        self.core.on_joint_state(m.name, m.position, m.velocity, now_s)

    def _imu(self, m, now_s: float) -> None:
        o, w = m.orientation, m.angular_velocity
        self.core.on_imu((o.x, o.y, o.z, o.w), (w.x, w.y, w.z), now_s)

    def _heightmap(self, m, now_s: float, region: str) -> None:
        p = m.origin.position
        self.core.on_heightmap(region, m.rows, m.cols, m.resolution, (p.x, p.y), m.heights, now_s, m.region)

    def _odom(self, m, now_s: float) -> None:
        p, o, v = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist.linear
        self.core.on_odom((p.x, p.y, p.z), (o.x, o.y, o.z, o.w), (v.x, v.y, v.z), now_s)

    def _in_contract_order(self, m, field_name: str) -> np.ndarray | None:
        names = tuple(m.joint_names)
        values = np.asarray(getattr(m, field_name), dtype=np.float64)
        if names == self.names and values.shape == (len(names),):
            return values
        if sorted(names) != sorted(self.names) or values.shape != (len(names),):
            return None
        index = {n: i for i, n in enumerate(names)}
        return values[[index[n] for n in self.names]]

    def _skip(self, why: str) -> None:
        self.skipped[why] = self.skipped.get(why, 0) + 1

    def command(self, m) -> None:
        kp, kd = self._in_contract_order(m, "kp"), self._in_contract_order(m, "kd")
        recorded = self._in_contract_order(m, "position")
        is_policy = (kp is not None and kd is not None and recorded is not None
                     and np.array_equal(kp, self.kp) and np.array_equal(kd, self.kd))
        if not is_policy:
            self.previous_target = self.previous_exact_action = None
            return
        core = self.core
        if self.previous_target is None:  # POLICY starts here: the controller zeroes last_action, resets history
            self.segments += 1
            core.last_action = np.zeros(self.contract.n_joints)
            core.history.reset()
        elif self.previous_exact_action is not None:
            # the previous tick replayed bit for bit, so its raw action is the controller's, even where the action
            # clip or the supervisor's limits moved the target it sent
            core.last_action = self.previous_exact_action
        else:  # invert q* = offset + scale * a; exact unless the action clip or the supervisor's limits acted
            core.last_action = (self.previous_target - core.action_map.offset) / core.action_map.scale
        self.previous_target = recorded
        self.previous_exact_action = None
        lt = core.latest
        missing = [name for name in core.needed if getattr(lt, _LATEST_FIELD[name]) is None]
        if missing:
            self._skip(f"no {', '.join(missing)} recorded before it")
            return
        obs = core.builder.build(core.observation_inputs(), core.history)
        action = core.policy.act(obs)[0]
        target = core.action_map(action)
        limited = core.supervisor.limit_command(target, lt.joint_pos, lt.joint_vel, self.kp, self.kd)
        if limited.n_position_clamped or limited.n_torque_clamped:
            self.limited += 1
        diff = np.abs(limited.position - recorded)
        if diff.max() <= EXACT_RAD:
            self.previous_exact_action = action.astype(np.float64)  # as the controller keeps it
        self.stamps.append(_stamp_s(m.header.stamp))
        self.diffs.append(diff)

    def feed(self, topic: str, log_time_ns: int, msg) -> None:
        if topic == self.command_topic:
            self.command(msg)
            return
        handler = self.handlers.get(topic)
        if handler is not None:
            handler(msg, 1e-9 * log_time_ns)  # the core returns a reason for bad input and keeps the last good one


_LATEST_FIELD = {"joint_states": "joint_pos", "imu": "quat_wxyz", "height_body": "height_body",
                 "height_foot": "height_foot", "odom": "base_pos_w"}


def default_config_path() -> pathlib.Path:
    """The installed controller.yaml (share/jumper_policy/config), else the repository's config/."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            installed = pathlib.Path(get_package_share_directory("jumper_policy")) / "config" / "controller.yaml"
            if installed.is_file():
                return installed
        except PackageNotFoundError:
            pass
    except ImportError:
        pass
    return pathlib.Path(__file__).resolve().parents[2] / "config" / "controller.yaml"


def replay(recording: str | pathlib.Path, policy: str | pathlib.Path,
           config: ControllerConfig | None = None) -> ReplayReport:
    recording, policy = pathlib.Path(recording), pathlib.Path(policy)
    if not recording.is_file():
        raise ReplayError(f"recording {recording} does not exist")
    if config is None:
        config = load_config(default_config_path())
    replayer = _Replayer(config, policy)
    present = _recorded_topics(recording)
    wanted = [replayer.command_topic] + list(replayer.handlers)
    needed_topics = {"joint_states": config.topics.joint_states, "imu": config.topics.imu,
                     "height_body": config.topics.height_body, "height_foot": config.topics.height_foot,
                     "odom": config.topics.odom}
    absent = [needed_topics[n] for n in replayer.core.needed if needed_topics[n] not in present]
    if replayer.command_topic not in present:
        absent.insert(0, replayer.command_topic)
    if absent:
        raise ReplayError(f"{recording} lacks topics the replay needs: {absent} (recorded: {sorted(present)})")
    for topic, log_time_ns, msg in _messages(recording, [t for t in wanted if t in present]):
        replayer.feed(topic, log_time_ns, msg)
    if not replayer.stamps:
        why = (f"; POLICY ticks not replayed: {replayer.skipped}" if replayer.skipped else
               f": no JointCommand has the policy's gains (kp {replayer.kp[0]:g}, kd {replayer.kd[0]:g}); was the "
               f"controller in POLICY mode, with this policy's contract?")
        raise ReplayError(f"{recording}: nothing to replay{why}")
    return ReplayReport(
        recording=str(recording), policy=str(policy), joint_names=replayer.names,
        stamps_s=np.asarray(replayer.stamps), abs_diff_rad=np.vstack(replayer.diffs), segments=replayer.segments,
        skipped=replayer.skipped, limited_ticks=replayer.limited, rejected_inputs=dict(replayer.core.rejected),
    )


def main(argv: Sequence[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    try:
        from rclpy.utilities import remove_ros_args  # `ros2 run ... --ros-args ...` passes these along

        argv = remove_ros_args(["replay", *argv])[1:]
    except ImportError:
        pass
    parser = argparse.ArgumentParser(prog="replay", description=__doc__.split("\n\n")[0])
    parser.add_argument("recording", help="MCAP recording of a closed loop (recorder, ros2 bag)")
    parser.add_argument("--policy", required=True, help="policy ONNX to replay (with its contract)")
    parser.add_argument("--tolerance", type=float, default=1e-3,
                        help="largest allowed |replayed - recorded| joint target, rad (default 1e-3)")
    parser.add_argument("--config", default=None,
                        help=f"controller parameter file the recording ran with (default {default_config_path()})")
    parser.add_argument("--json", default=None, help="also write the statistics to this JSON file")
    args = parser.parse_args(list(argv))
    if not args.tolerance >= 0.0:
        parser.error(f"--tolerance must be >= 0, got {args.tolerance}")
    try:
        config = load_config(args.config) if args.config else None
        report = replay(args.recording, args.policy, config)
    except (ReplayError, ValueError) as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return EXIT_ERROR
    print(f"replay of {args.recording} with {args.policy}")
    print(report.summary())
    print(report.table())
    ok = report.max_abs_rad <= args.tolerance
    print(f"tolerance {args.tolerance:g} rad: {'within' if ok else 'EXCEEDED'} (max {report.max_abs_rad:.3e} rad)")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({**report.to_json(), "tolerance_rad": args.tolerance,
                                                       "within_tolerance": ok}, indent=2))
    return EXIT_OK if ok else EXIT_OVER_TOLERANCE


if __name__ == "__main__":
    sys.exit(main())
