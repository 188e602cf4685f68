"""`replay`: feed a recorded closed loop back through a policy and compare its joint targets with the recorded ones.

    ros2 run jumper_policy replay recording.mcap --policy policy.onnx [--tolerance 1e-3] [--allow-over 0.02]
                                  [--match window|latest] [--json out.json] [--config controller.yaml]

The recording (MCAP from `recorder` or `ros2 bag`) needs the controller's inputs (/joint_states, /imu, and what the
policy observes of /heightmap/*, /odom, /cmd_vel, /goal_pose) and its output /joint_command. Every recorded command
whose gains are the policy's (kp, kd of its contract) was a POLICY tick; for each one the replay rebuilds the
observation from the inputs logged before that command, with the controller's own code (ControllerCore: the same
input checks, ObservationBuilder and history), last_action recovered from the previous recorded command (zeros
where a POLICY segment starts, as the controller resets it there; the previous tick's own raw action where that
tick replayed exactly, because the action clip and the supervisor's limits make the sent target differ from
offset + scale * action), runs the ONNX policy, maps and limits the action as the controller does, and reports
|replayed - recorded| per joint. Exit code 0 when no more than --allow-over of the ticks exceed --tolerance, 1
otherwise, 2 when the replay cannot run (bad file, refused policy).

Which inputs a tick used is not in the recording. The controller used whatever its executor had taken off the wire
when its tick ran; under a lockstep sim the sensor messages of a whole control period arrive as one burst just
before the period's /clock, and the controller often ticks while still working through it: it used a sample 0-10
ms old (measured here: the newest one in about a third of the ticks). With --match latest every tick takes the
newest logged message of each input, and such a tick differs by the policy's response to those few ms of motion:
1e-5..1e-4 rad for a robot standing still, up to 0.2 rad for a trained stage-0 policy swinging into its handstand.
--match window (the default) also tries, newest first, the older messages of each observed sensor logged since the
previous command and keeps the combination that reproduces the recorded target exactly (else the closest): the
same policy then replays exactly on ~99 % of the ticks (the rest: a sample the best-effort recorder lost), while
another policy or a changed observation builder reproduces none (a 1e-9 rad match by chance among <= 128
combinations does not happen).
"""

from __future__ import annotations

import argparse
import collections
import copy
import itertools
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
MATCH_MODES = ("window", "latest")
WINDOW = 8  # messages per sensor a tick may have used (seen here: up to 5 behind the newest, 10 ms at 500 Hz)
MAX_COMBINATIONS = 128  # per tick (oldest-first by the largest age), so a policy that matches nothing stays cheap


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
    match: str = "window"
    lag: dict[int, int] = field(default_factory=dict)  # exact ticks by their JointState's age in messages (0: newest)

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

    def ticks_over(self, tolerance_rad: float) -> int:
        return int(np.count_nonzero(self.abs_diff_rad.max(axis=1) > tolerance_rad)) if self.n_ticks else 0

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
                f"(<= {EXACT_RAD:g} rad, match {self.match}), {self.limited_ticks} with targets limited by the "
                f"supervisor")
        if self.match == "window" and self.lag:
            text += "; exact ticks by joint-state age (messages behind the newest): " + ", ".join(
                f"{age}: {n}" for age, n in self.lag.items())
        if self.skipped:
            text += "; not replayed: " + ", ".join(f"{n} ({why})" for why, n in sorted(self.skipped.items()))
        if self.rejected_inputs:
            text += "; inputs rejected as the controller would: " + json.dumps(self.rejected_inputs, sort_keys=True)
        return text

    def to_json(self) -> dict:
        return {
            "recording": self.recording, "policy": self.policy, "ticks": self.n_ticks, "segments": self.segments,
            "exact_ticks": self.exact_ticks, "limited_ticks": self.limited_ticks, "skipped": self.skipped,
            "rejected_inputs": self.rejected_inputs, "match": self.match,
            "exact_by_joint_state_age": {str(k): v for k, v in self.lag.items()}, "max_abs_rad": self.max_abs_rad,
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
    """Feeds recorded messages to a ControllerCore as the node would and replays every POLICY tick.

    match "latest": each tick sees the newest logged message of every input. match "window": each tick also tries
    the older messages of each observed sensor logged since the previous command (and the one before that: what the
    controller may still have held), newest first, and keeps the first combination that reproduces the recorded
    target exactly, else the closest; the first combination tried is the "latest" one.
    """

    def __init__(self, config: ControllerConfig, policy_path: pathlib.Path, match: str = "window") -> None:
        if match not in MATCH_MODES:
            raise ReplayError(f"match {match!r} is not one of {MATCH_MODES}")
        core = ControllerCore(config, policy_path)
        if core.policy is None:
            raise ReplayError("policy refused: " + " | ".join(core.policy_problems))
        self.core = core
        self.match = match
        c = core.policy.contract
        self.contract = c
        self.kp = np.asarray(c.kp, dtype=np.float64)
        self.kd = np.asarray(c.kd, dtype=np.float64)
        self.names = tuple(c.joint_names)
        t = config.topics
        self.sources = {t.joint_states: "joint_states", t.imu: "imu", t.odom: "odom", t.height_body: "height_body",
                        t.height_foot: "height_foot"}
        self.handlers = {
            t.joint_states: self._joint_state, t.imu: self._imu, t.odom: self._odom,
            t.height_body: lambda m, s: self._heightmap(m, s, "height_body"),
            t.height_foot: lambda m, s: self._heightmap(m, s, "height_foot"),
            t.cmd_vel: lambda m, s: core.on_cmd_vel(m.linear.x, m.linear.y, m.angular.z),
            t.goal_pose: lambda m, s: core.on_goal(m.pose.position.x, m.pose.position.y),
        }
        self.command_topic = t.joint_command
        # accepted messages of each sensor source, newest last, and how many came since the previous command
        self.recent: dict[str, collections.deque] = {n: collections.deque(maxlen=WINDOW) for n in self.sources.values()}
        self.since_command = dict.fromkeys(self.sources.values(), 0)
        self.previous_target: np.ndarray | None = None  # the last recorded command, if it was a POLICY tick
        self.previous_exact_action: np.ndarray | None = None  # its raw action, if that tick replayed exactly
        self.stamps: list[float] = []
        self.diffs: list[np.ndarray] = []
        self.segments = 0
        self.skipped: dict[str, int] = {}
        self.limited = 0
        self.lag: dict[int, int] = {}  # exact ticks by how many messages older than the newest their joint state was

    # the node's message -> core conversions (jumper_policy/node.py), on decoded MCAP messages; None = accepted
    def _joint_state(self, m, now_s: float) -> str | None:
        return self.core.on_joint_state(m.name, m.position, m.velocity, now_s)

    def _imu(self, m, now_s: float) -> str | None:
        o, w = m.orientation, m.angular_velocity
        return self.core.on_imu((o.x, o.y, o.z, o.w), (w.x, w.y, w.z), now_s)

    def _heightmap(self, m, now_s: float, region: str) -> str | None:
        p = m.origin.position
        return self.core.on_heightmap(region, m.rows, m.cols, m.resolution, (p.x, p.y), m.heights, now_s, m.region)

    def _odom(self, m, now_s: float) -> str | None:
        p, o, v = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist.linear
        return self.core.on_odom((p.x, p.y, p.z), (o.x, o.y, o.z, o.w), (v.x, v.y, v.z), now_s)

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

    def _restore(self, values: dict) -> None:
        for name, value in values.items():
            setattr(self.core.latest, name, value)

    def _candidates(self) -> list[tuple[str, list]]:
        """(source, [parsed inputs, ...] newest first) for each observed sensor source."""
        if self.match == "latest":
            return []
        out = []
        for topic, source in self.sources.items():
            if source in self.core.needed and len(self.recent[source]) > 1:
                n = min(len(self.recent[source]), self.since_command[source] + 1)
                out.append((source, list(reversed(self.recent[source]))[:n]))
        return out

    def _evaluate(self, recorded: np.ndarray):
        """The replayed target from the core's current inputs: (|diff|, raw action, limit result, history used)."""
        core = self.core
        history = copy.deepcopy(core.history) if core.builder.needs_history else core.history
        obs = core.builder.build(core.observation_inputs(), history)
        action = core.policy.act(obs)[0]
        lt = core.latest
        limited = core.supervisor.limit_command(core.action_map(action), lt.joint_pos, lt.joint_vel, self.kp, self.kd)
        return np.abs(limited.position - recorded), action, limited, history

    def command(self, m) -> None:
        kp, kd = self._in_contract_order(m, "kp"), self._in_contract_order(m, "kd")
        recorded = self._in_contract_order(m, "position")
        is_policy = (kp is not None and kd is not None and recorded is not None
                     and np.array_equal(kp, self.kp) and np.array_equal(kd, self.kd))
        candidates = self._candidates() if is_policy else []
        self.since_command = dict.fromkeys(self.since_command, 0)
        if not is_policy:
            self.previous_target = self.previous_exact_action = None
            return
        core = self.core
        if self.previous_target is None:  # POLICY starts here: the controller zeroes last_action, resets history
            self.segments += 1
            core.last_action = np.zeros(self.contract.n_joints)
            core.history.reset()
        elif self.previous_exact_action is not None:
            # the previous tick replayed exactly, so its raw action is the controller's, also where the action clip
            # or the supervisor's limits moved the target it sent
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
        best = self._evaluate(recorded)  # everything newest: the "latest" rule
        best_lag = 0
        if best[0].max() > EXACT_RAD and candidates:
            # older combinations by total age, newest first, until one reproduces the command
            combos = sorted(itertools.product(*(range(len(c)) for _, c in candidates)),
                            key=lambda ages: (max(ages), sum(ages)))[1:MAX_COMBINATIONS]
            for combo in combos:
                for (source, values), i in zip(candidates, combo):
                    self._restore(values[i])
                trial = self._evaluate(recorded)
                if trial[0].max() < best[0].max():
                    best = trial
                    best_lag = dict(zip((s for s, _ in candidates), combo)).get("joint_states", 0)
                    if best[0].max() <= EXACT_RAD:
                        break
            for _, values in candidates:  # back to the newest inputs for what follows
                self._restore(values[0])
        diff, action, limited, history = best
        core.history = history
        if limited.n_position_clamped or limited.n_torque_clamped:
            self.limited += 1
        if diff.max() <= EXACT_RAD:
            self.previous_exact_action = action.astype(np.float64)  # as the controller keeps it
            self.lag[best_lag] = self.lag.get(best_lag, 0) + 1
        self.stamps.append(_stamp_s(m.header.stamp))
        self.diffs.append(diff)

    def feed(self, topic: str, log_time_ns: int, msg) -> None:
        if topic == self.command_topic:
            self.command(msg)
            return
        handler = self.handlers.get(topic)
        if handler is None:
            return
        # the core returns a reason for bad input and keeps the last good one; only good ones are candidates,
        # kept as the core parsed them (what a tick that used this message saw)
        if handler(msg, 1e-9 * log_time_ns) is None and topic in self.sources:
            source = self.sources[topic]
            self.recent[source].append({f: getattr(self.core.latest, f) for f in _SOURCE_FIELDS[source]})
            self.since_command[source] += 1


_SOURCE_FIELDS = {  # what each input sets in ControllerCore.latest
    "joint_states": ("joint_pos", "joint_vel"), "imu": ("quat_wxyz", "ang_vel_b"),
    "height_body": ("height_body", "base_height_map_m"), "height_foot": ("height_foot",),
    "odom": ("base_pos_w", "base_quat_odom", "lin_vel_b"),
}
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
           config: ControllerConfig | None = None, match: str = "window") -> ReplayReport:
    recording, policy = pathlib.Path(recording), pathlib.Path(policy)
    if not recording.is_file():
        raise ReplayError(f"recording {recording} does not exist")
    if config is None:
        config = load_config(default_config_path())
    replayer = _Replayer(config, policy, match)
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
        match=match, lag=dict(sorted(replayer.lag.items())),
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
    parser.add_argument("--allow-over", type=float, default=0.0, metavar="FRACTION",
                        help="fraction of ticks that may exceed the tolerance (default 0): a recorder that lost the "
                             "sample a tick used leaves that tick unexplained")
    parser.add_argument("--config", default=None,
                        help=f"controller parameter file the recording ran with (default {default_config_path()})")
    parser.add_argument("--match", choices=MATCH_MODES, default="window",
                        help="window (default): a tick may have used any sensor message logged since the previous "
                             "command, the one that reproduces it is taken; latest: the newest logged message only")
    parser.add_argument("--json", default=None, help="also write the statistics to this JSON file")
    args = parser.parse_args(list(argv))
    if not args.tolerance >= 0.0:
        parser.error(f"--tolerance must be >= 0, got {args.tolerance}")
    if not 0.0 <= args.allow_over <= 1.0:
        parser.error(f"--allow-over must be a fraction in [0, 1], got {args.allow_over}")
    try:
        config = load_config(args.config) if args.config else None
        report = replay(args.recording, args.policy, config, args.match)
    except (ReplayError, ValueError) as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return EXIT_ERROR
    print(f"replay of {args.recording} with {args.policy}")
    print(report.summary())
    print(report.table())
    over = report.ticks_over(args.tolerance)
    ok = over <= args.allow_over * report.n_ticks
    print(f"tolerance {args.tolerance:g} rad: {'within' if ok else 'EXCEEDED'} (max {report.max_abs_rad:.3e} rad; "
          f"{over} of {report.n_ticks} ticks over it, {int(args.allow_over * report.n_ticks)} allowed)")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps({**report.to_json(), "tolerance_rad": args.tolerance,
                                                       "ticks_over_tolerance": over, "allow_over": args.allow_over,
                                                       "within_tolerance": ok}, indent=2))
    return EXIT_OK if ok else EXIT_OVER_TOLERANCE


if __name__ == "__main__":
    sys.exit(main())
