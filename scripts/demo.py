#!/usr/bin/env python3
"""The closed loop as a user meets it: sim_node and controller as separate processes over real DDS.

    make demo                                  # defaults: best shipped policy, its stage's default course
    make demo DEMO_ARGS="--terrain T5_gap --level 3 --seed 7 --duration 20"
    scripts/with_ros.sh python scripts/demo.py --help

The robot goes PASSIVE -> STAND -> POLICY (controller autostart), a live line shows sim time, mode, distance to goal
and falls; at the end a summary, a plot of base height / pitch / mode / contacts over time (PNG), an MCAP recording
of every topic (Foxglove / `ros2 bag`), and, where offscreen rendering works, a video. Ctrl-C stops everything.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))

from jumper_launch import Launcher, LaunchError, wait_for  # noqa: E402

MODE_NAMES = {0: "PASSIVE", 1: "STAND", 2: "POLICY", 3: "DAMPING"}
TERMINATION_NAMES = {0: "none", 1: "fall", 2: "forbidden contact", 3: "out of bounds", 4: "goal reached",
                     5: "time out"}
# Where a policy of each stage is shown by default: its own skill's terrain (stage 2: the ridge at level 3, the
# terrain it does best on; eval at iteration 11122 98 % there, rough ground level 3 17 %; stage 3: the paper's
# level-0 gaps, 10 cm over a 1 m pit, its course's level 5).
DEFAULT_COURSE = {0: ("plane", 0), 1: ("T1_balancing", 0), 2: ("T4_slope", 3), 3: ("T5_gap", 5)}


def find_policy(explicit: str | None) -> Path:
    if explicit:
        path = Path(explicit)
        if not path.is_file():
            raise SystemExit(f"demo: policy {path} does not exist")
        return path
    from jumper_policy.core import find_default_policy  # the controller's own rule: stage 3, else the highest

    root = REPO / "models" / "policies"
    path = find_default_policy([root])
    if path is not None:
        return path
    raise SystemExit(f"demo: no exported policy under {root} (train one: jumper-train stage 0 --out runs/stage0)")


def policy_stage(path: Path) -> tuple[int, str, str, bool, float]:
    """(stage, designated stance leg, command type, whether that leg's links may touch, the goal hold it trained
    under) from the ONNX's contract."""
    from jumper_policy.contract import read_from_onnx

    contract = read_from_onnx(path)
    return (int(contract.stage), str(contract.stance_leg), str(contract.command_type),
            bool(contract.stance_leg_may_touch), float(contract.goal_hold_s))


def course_sim_params(stage: int, command_type: str) -> dict:
    """sim_node parameters for a policy's course: the terrain file its stage trained on (where it is not
    terrain.yaml, jumper_sim.terrain.COURSE_FILES) and, for a goal policy, the course goal on /goal_pose."""
    from jumper_sim.terrain import COURSE_FILES, course_config_path

    params: dict = {}
    if stage in COURSE_FILES:
        params["terrain_config_path"] = str(course_config_path(stage))
    if command_type == "goal":  # as an operator would send it
        params["publish_course_goal"] = True
    return params


# The trainer's monopedal rule from stage 1 on (config/train/stage1..3.yaml, non_stance_foot_contact): any foot but
# the stance foot ends the episode after a grace of 150 steps x 0.02 s from the standing start.
TRAINER_GRACE_S = 3.0
# T2 upward hopping: a forward command inside the stage-1 training range (lin_vel_x_mps [-0.5, 0.5]) and stage 2's
# ([0.2, 0.5]); the terrains where a velocity policy is shown tracking it (the stage-2 tracks run along +x)
T2_DEFAULT_CMD_VEL = (0.3, 0.0, 0.0)
VELOCITY_COURSES = frozenset({"T2_hopping", "T3_rough", "T4_slope", "T4_stairs"})


def monopedal_grace_s() -> float:
    """The sim's grace in the ROS loop: the controller stands for stand_duration_s before the policy starts."""
    from jumper_policy.config import load_config

    return load_config(REPO / "config" / "controller.yaml").stand_duration_s + TRAINER_GRACE_S


def monopedal_sim_params(stage: int, stance_leg: str, grace_s: float) -> dict:
    """sim_node parameters of the monopedal rule (stage >= 1): only the stance foot may touch the ground once the
    episode is grace_s old; a negative grace_s: no rule."""
    if stage < 1 or grace_s < 0.0:
        return {}
    return {"sim.termination.allowed_feet": [stance_leg], "sim.termination.allowed_feet_grace_s": grace_s}


def contact_rule_sim_params(stance_leg_may_touch: bool, goal_hold_s: float = 0.0) -> dict:
    """sim_node parameters of the episode rules the policy trained under (its contract): with the paper's contact
    rule, the stance leg's hip, thigh and calf touching do not end the episode (sim.yaml's default forbids them);
    with a goal hold, the goal counts once the robot has stayed that long in the goal region."""
    params = {"sim.termination.stance_leg_may_touch": True} if stance_leg_may_touch else {}
    if goal_hold_s > 0.0:
        params["sim.termination.goal_hold_s"] = float(goal_hold_s)
    return params


@dataclass
class Trace:
    """What the monitor saw, in sim time."""

    t: list[float] = field(default_factory=list)
    base_xy: list[tuple[float, float]] = field(default_factory=list)
    base_z: list[float] = field(default_factory=list)
    pitch_deg: list[float] = field(default_factory=list)
    mode_t: list[float] = field(default_factory=list)
    mode: list[int] = field(default_factory=list)
    contact_t: list[float] = field(default_factory=list)
    contacts: list[list[bool]] = field(default_factory=list)
    trips: list[str] = field(default_factory=list)
    terminations: list[tuple[float, int]] = field(default_factory=list)
    termination_reason: str = ""  # the last termination's, as sim_node words it
    distance_to_goal: float = math.nan
    sim_time: float = 0.0
    episode_index: int = -1
    mode_now: int = -1
    tick_compute_us: list[float] = field(default_factory=list)


def _pitch_deg(qx: float, qy: float, qz: float, qw: float) -> float:
    """Body pitch from the base quaternion: angle of the body x axis below the horizon (nose down > 0)."""
    x_axis_z = 2.0 * (qx * qz - qw * qy)
    return math.degrees(math.asin(max(-1.0, min(1.0, -x_axis_z))))


# Who must have discovered whom before the sim runs: (node, topic it subscribes). Under load DDS discovery took
# ~2 s here; a sim started at once ran its kick-up unrecorded, and a controller whose first commands got through
# but whose sensor stream stalled let the sim's command timeout drop the robot in STAND.
GATE_SUBSCRIPTIONS = (("controller", "/joint_states"), ("controller", "/imu"), ("controller", "/episode_status"),
                      ("controller", "/clock"),
                      ("sim_node", "/joint_command"), ("recorder", "/odom"), ("recorder", "/joint_states"))
GATE_PUBLISHERS = ("/controller_status", "/odom", "/episode_status")


def monitor(domain_id: int, trace: Trace, stop: threading.Event, ready: threading.Event,
            running: threading.Event, cmd_vel: tuple[float, float, float] | None = None) -> None:
    """Collects the trace; unpauses the (start_paused) sim once every node sees what it needs (sets running);
    with cmd_vel, publishes that velocity command (geometry_msgs/Twist on /cmd_vel) every 0.5 s."""
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data

    from geometry_msgs.msg import Twist
    from jumper_msgs.msg import ControllerStatus, EpisodeStatus
    from nav_msgs.msg import Odometry

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("demo_monitor", context=context)

    def on_odom(msg: Odometry) -> None:
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        q = msg.pose.pose.orientation
        trace.t.append(t)
        trace.base_xy.append((msg.pose.pose.position.x, msg.pose.pose.position.y))
        trace.base_z.append(msg.pose.pose.position.z)
        trace.pitch_deg.append(_pitch_deg(q.x, q.y, q.z, q.w))

    def on_episode(msg: EpisodeStatus) -> None:
        trace.sim_time = msg.sim_time
        trace.distance_to_goal = msg.distance_to_goal
        trace.episode_index = msg.episode_index
        contacts = getattr(msg, "foot_contact", None)
        if contacts is not None and len(contacts) == 4:
            trace.contact_t.append(msg.sim_time)
            trace.contacts.append([bool(c) for c in contacts])
        if msg.termination and (not trace.terminations or trace.terminations[-1][0] != msg.sim_time):
            trace.terminations.append((msg.sim_time, msg.termination))
            trace.termination_reason = getattr(msg, "termination_reason", "")

    def on_status(msg: ControllerStatus) -> None:
        t = trace.t[-1] if trace.t else 0.0  # statuses are placed at the latest sim time seen
        if msg.mode != trace.mode_now:
            trace.mode_t.append(t)
            trace.mode.append(msg.mode)
            trace.mode_now = msg.mode
        if msg.last_trip_reason and (not trace.trips or trace.trips[-1] != msg.last_trip_reason):
            trace.trips.append(msg.last_trip_reason)
        if msg.mode == 2:
            trace.tick_compute_us.append(msg.tick_compute_us)

    node.create_subscription(Odometry, "/odom", on_odom, qos_profile_sensor_data)
    node.create_subscription(EpisodeStatus, "/episode_status", on_episode, 10)
    node.create_subscription(ControllerStatus, "/controller_status", on_status, 10)
    from std_srvs.srv import SetBool

    pause = node.create_client(SetBool, "/sim/pause")
    twist_pub, twist = None, None
    gate = GATE_SUBSCRIPTIONS
    if cmd_vel is not None:
        twist_pub, twist = node.create_publisher(Twist, "/cmd_vel", 10), Twist()
        twist.linear.x, twist.linear.y, twist.angular.z = cmd_vel
        gate = gate + (("controller", "/cmd_vel"),)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    ready.set()

    def discovered() -> bool:
        subscribed = all(any(i.node_name == name for i in node.get_subscriptions_info_by_topic(topic))
                         for name, topic in gate)
        return (subscribed and all(node.count_publishers(t) > 0 for t in GATE_PUBLISHERS)
                and pause.service_is_ready())

    request, last_twist = None, -math.inf
    try:
        while not stop.is_set() and context.ok():
            executor.spin_once(timeout_sec=0.05)
            if request is None and discovered():
                time.sleep(0.2)  # the graph is known here; give the pairwise matches a moment more
                if twist_pub is not None:
                    twist_pub.publish(twist)  # before the sim runs: the policy starts with its command
                    last_twist = time.monotonic()
                request = pause.call_async(SetBool.Request(data=False))
            if twist_pub is not None and request is not None and time.monotonic() - last_twist > 0.5:
                twist_pub.publish(twist)
                last_twist = time.monotonic()
            if request is not None and request.done() and not running.is_set():
                running.set()
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def plot(trace: Trace, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    axes[0].plot(trace.t, trace.base_z)
    axes[0].set_ylabel("base z [m]")
    axes[1].plot(trace.t, trace.pitch_deg)
    axes[1].set_ylabel("pitch [deg]\n(nose down +)")
    if trace.mode_t:
        end = trace.t[-1] if trace.t else trace.mode_t[-1]
        axes[2].step(trace.mode_t + [end], trace.mode + [trace.mode[-1]], where="post")
    axes[2].set_yticks(list(MODE_NAMES), list(MODE_NAMES.values()))
    axes[2].set_ylabel("mode")
    if trace.contacts:
        for i, leg in enumerate(("FR", "FL", "RR", "RL")):
            on = [i + 0.8 * c[i] for c in trace.contacts]
            axes[3].step(trace.contact_t, on, where="post", label=leg)
        axes[3].set_yticks([0.4, 1.4, 2.4, 3.4], ["FR", "FL", "RR", "RL"])
        axes[3].set_ylabel("foot contact\n(high = touching)")
    else:
        axes[3].text(0.5, 0.5, "no contact data in EpisodeStatus", ha="center", transform=axes[3].transAxes)
    for t, kind in trace.terminations:
        for ax in axes:
            ax.axvline(t, color="red", alpha=0.4)
        axes[0].annotate(TERMINATION_NAMES.get(kind, str(kind)), (t, axes[0].get_ylim()[1]), color="red",
                         fontsize=8, va="top")
    axes[-1].set_xlabel("sim time [s]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", help="policy ONNX (default: highest stage under models/policies/)")
    parser.add_argument("--terrain", help="terrain kind (default: the policy stage's own course)")
    parser.add_argument("--level", type=int, help="terrain level 0..9")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--duration", type=float, default=15.0, help="sim seconds to run (default 15)")
    parser.add_argument("--out", default=str(REPO / "demo_out"), help="output folder (default demo_out/)")
    parser.add_argument("--video", choices=("auto", "on", "off"), default="auto",
                        help="offscreen video: auto = when an EGL display is available")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: from the pid)")
    parser.add_argument("--timeout", type=float, default=300.0, help="wall-clock limit in s")
    parser.add_argument("--cmd-vel", metavar="VX,VY,WZ",
                        help="velocity command for velocity policies (m/s, m/s, rad/s), sent on /cmd_vel "
                             f"(default: {','.join(map(str, T2_DEFAULT_CMD_VEL))} on the velocity courses "
                             f"{', '.join(sorted(VELOCITY_COURSES))}, none elsewhere)")
    parser.add_argument("--monopedal-grace", type=float, default=None, metavar="S",
                        help="stage >= 1: only the stance foot may touch the ground once the episode is S sim "
                             "seconds old (default: the controller's stand_duration_s + the trainer's "
                             f"{TRAINER_GRACE_S:g} s grace); negative: no monopedal rule")
    parser.add_argument("--sim-param", action="append", default=[], metavar="NAME:=VALUE",
                        help="extra sim_node parameter, e.g. sim.physics.timestep_s:=0.004 (repeatable)")
    args = parser.parse_args(argv)

    policy = find_policy(args.policy)
    stage, stance_leg, command_type, stance_leg_may_touch, goal_hold_s = policy_stage(policy)
    course_params = course_sim_params(stage, command_type)
    if args.monopedal_grace is None:
        args.monopedal_grace = monopedal_grace_s()
    terrain, level = DEFAULT_COURSE.get(stage, ("plane", 0))
    terrain = args.terrain or terrain
    level = level if args.level is None else args.level
    cmd_vel = T2_DEFAULT_CMD_VEL if args.cmd_vel is None and terrain in VELOCITY_COURSES else None
    if args.cmd_vel is not None:
        try:
            cmd_vel = tuple(float(v) for v in args.cmd_vel.split(","))
        except ValueError:
            cmd_vel = ()
        if len(cmd_vel) != 3 or not all(math.isfinite(v) for v in cmd_vel):
            raise SystemExit(f"demo: --cmd-vel {args.cmd_vel!r}: expected three numbers VX,VY,WZ")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    domain_id = args.domain_id if args.domain_id is not None else 100 + os.getpid() % 100
    video = out / "demo.gif"
    for stale in (video, out / "demo_frames.png"):  # an earlier run's, not to be listed as this run's
        stale.unlink(missing_ok=True)
    want_video = args.video == "on" or (args.video == "auto" and _egl_available())
    print(f"demo: policy {policy} (stage {stage}) on {terrain} level {level} seed {args.seed}, "
          f"{args.duration:.0f} s, ROS_DOMAIN_ID {domain_id}, output {out}/", flush=True)
    if "terrain_config_path" in course_params:
        print(f"demo: stage-{stage} course geometry from {course_params['terrain_config_path']}", flush=True)
    if stage >= 1 and args.monopedal_grace >= 0.0:
        print(f"demo: monopedal rule: any foot but {stance_leg} ends the episode after {args.monopedal_grace:g} s",
              flush=True)
    if cmd_vel is not None:
        print(f"demo: velocity command {cmd_vel} on /cmd_vel", flush=True)

    trace = Trace()
    stop = threading.Event()
    interrupted = threading.Event()

    def on_signal(signum, frame):
        interrupted.set()
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    launcher = Launcher(domain_id=domain_id, log_dir=out / "logs")
    wall_start = time.monotonic()
    try:
        # the monitor first, so that discovery is done before the nodes publish their first messages
        ready, running = threading.Event(), threading.Event()
        mon = threading.Thread(target=monitor, args=(domain_id, trace, stop, ready, running, cmd_vel), daemon=True)
        mon.start()
        ready.wait(10.0)
        sim_params = {"terrain": terrain, "level": level, "seed": args.seed, "clock_mode": "realtime",
                      "episode_status_rate_hz": 50.0, "start_paused": True}
        sim_params.update(course_params)
        sim_params.update(monopedal_sim_params(stage, stance_leg, args.monopedal_grace))
        sim_params.update(contact_rule_sim_params(stance_leg_may_touch, goal_hold_s))
        for item in args.sim_param:
            name, sep, value = item.partition(":=")
            if not sep:
                raise SystemExit(f"demo: --sim-param {item!r} is not NAME:=VALUE")
            sim_params[name] = value
        launcher.start("jumper_sim", "sim_node", params_file=REPO / "config" / "sim.yaml", params=sim_params)
        launcher.start("jumper_policy", "controller", params_file=REPO / "config" / "controller.yaml",
                       params={"policy_path": str(policy), "autostart": True, "use_sim_time": True})
        launcher.start("jumper_policy", "recorder", params={"output": str(out / "demo.mcap")})
        wait_for(lambda: running.is_set() or interrupted.is_set(), 60.0,
                 what="discovery between sim_node, controller, recorder and the demo (sim still paused)")
        wait_for(lambda: trace.sim_time > 0.0 or interrupted.is_set(), 60.0, what="the first EpisodeStatus")
        last_print = 0.0
        tty = sys.stdout.isatty()
        line_start = "\r" if tty else ""
        while not stop.is_set():
            launcher.check_alive()
            if time.monotonic() - wall_start > args.timeout:
                print("\ndemo: wall-clock limit reached", flush=True)
                break
            if trace.sim_time >= args.duration or trace.terminations:
                break
            if time.monotonic() - last_print > (0.5 if tty else 2.0):
                last_print = time.monotonic()
                dist = "-" if math.isnan(trace.distance_to_goal) else f"{trace.distance_to_goal:5.2f} m"
                z = f"{trace.base_z[-1]:.2f}" if trace.base_z else "-"
                print(f"{line_start}  t {trace.sim_time:6.2f} s | mode {MODE_NAMES.get(trace.mode_now, '?'):8s} | "
                      f"base z {z} m | goal {dist} | trips {len(trace.trips)}   ", end="" if tty else "\n", flush=True)
            time.sleep(0.05)
        print(flush=True)
    except (LaunchError, TimeoutError) as exc:
        print(f"\ndemo: {exc}", file=sys.stderr)
        for proc in launcher.processes:
            print(f"--- {proc.name} log tail ---\n{proc.tail(15)}", file=sys.stderr)
        launcher.stop_all(timeout_s=40.0)
        stop.set()
        return 1
    finally:
        stop.set()
        launcher.stop_all(timeout_s=10.0)

    reached = any(kind == 4 for _, kind in trace.terminations)
    falls = sum(1 for _, kind in trace.terminations if kind in (1, 2, 3))
    summary = {
        "policy": str(policy), "stage": stage, "terrain": terrain, "level": level, "seed": args.seed,
        "sim_time_s": round(trace.sim_time, 3), "wall_time_s": round(time.monotonic() - wall_start, 1),
        "goal_reached": reached, "falls": falls,
        "cmd_vel": list(cmd_vel) if cmd_vel is not None else None,
        "base_travel_m": (round(math.dist(trace.base_xy[0], trace.base_xy[-1]), 3) if trace.base_xy else None),
        "monopedal_rule": (f"{stance_leg} only after {args.monopedal_grace:g} s"
                           if stage >= 1 and args.monopedal_grace >= 0.0 else "none"),
        "termination": TERMINATION_NAMES.get(trace.terminations[-1][1]) if trace.terminations else "none",
        "termination_reason": trace.termination_reason,
        "final_distance_to_goal_m": None if math.isnan(trace.distance_to_goal) else round(trace.distance_to_goal, 3),
        "modes_seen": [MODE_NAMES.get(m, str(m)) for m in trace.mode], "safety_trips": trace.trips,
        "interrupted": interrupted.is_set(),
    }
    summary["loop_timing"] = loop_timing_of(out / "demo.mcap")
    plot(trace, out / "demo.png", f"stage {stage} policy on {terrain} level {level}")
    if want_video and not interrupted.is_set():
        try:
            n = render_video(out / "demo.mcap", video, terrain, level, args.seed)
            print(f"demo: video of {n} frames from the recording")
            if video.suffix == ".gif" and n:
                frames_strip(video, out / "demo_frames.png")
        except Exception as exc:  # a missing GL backend must not cost the rest of the demo's results
            print(f"demo: no video ({type(exc).__name__}: {exc})", file=sys.stderr)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print("demo summary")
    for key, value in summary.items():
        print(f"  {key:26s} {value}")
    print(f"  files: {out / 'demo.png'}, {out / 'demo.mcap'}" + (f", {video}" if video.exists() else "")
          + (f", {out / 'demo_frames.png'}" if (out / "demo_frames.png").exists() else "")
          + f", {out / 'summary.json'}, logs in {out / 'logs'}/")
    return 130 if interrupted.is_set() else 0


def loop_timing_of(recording: Path) -> dict | str:
    """The control loop's timing in the recording (jumper_policy.loop_timing), printed; or why there is none."""
    from jumper_policy import loop_timing

    try:
        result = loop_timing.report(recording)
    except loop_timing.TimingError as exc:
        print(f"demo: no loop timing ({exc})", file=sys.stderr)
        return f"none: {exc}"
    # a real-time factor below 1: the machine did not keep up and the sim ran slower (sim_node never catches up in
    # bursts); periods far off the policy's and old commands are what the policy meets beyond its training
    print(result.table())
    return {"real_time_factor": round(result.real_time_factor, 3),
            "period_off_fraction": round(result.period_off_fraction, 3),
            "period_ms": {k: round(v, 1) for k, v in result.period_ms.items()},
            "command_age_ms": {k: round(v, 1) for k, v in result.command_age_ms.items()}}


def frames_strip(gif: Path, path: Path, n: int = 6, width: int = 320) -> None:
    """n frames of the video, evenly spaced from the first to the last, side by side in one PNG (for a README)."""
    from PIL import Image, ImageSequence

    with Image.open(gif) as video:
        frames = [f.convert("RGB") for f in ImageSequence.Iterator(video)]
    picks = [frames[round(i * (len(frames) - 1) / max(n - 1, 1))] for i in range(n)]
    height = round(picks[0].height * width / picks[0].width)
    strip = Image.new("RGB", (width * n, height))
    for i, frame in enumerate(picks):
        strip.paste(frame.resize((width, height)), (i * width, 0))
    strip.save(path)


def render_video(recording: Path, path: Path, terrain: str, level: int, seed: int, fps: float = 10.0) -> int:
    """Video of the run, rendered after it from the recorded /odom and /joint_states on the same terrain.

    Rendering costs ~0.15-0.2 s a frame on these CPUs: done inside sim_node it would stall a real-time loop, so
    the demo renders from the MCAP once the loop has stopped.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco
    from mcap_ros2.reader import read_ros2_messages

    from jumper_sim.config import SimConfig
    from jumper_sim.physics import RobotSim
    from jumper_sim.render import VideoRecorder

    sim = RobotSim(SimConfig(), kind=terrain, level=level, seed=seed)
    model = sim.sim.model
    data = mujoco.MjData(model)
    joint_qpos = {}
    odom, joints = [], []
    for view in read_ros2_messages(str(recording), topics=["/odom", "/joint_states"]):
        msg = view.ros_msg
        t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        (odom if view.channel.topic == "/odom" else joints).append((t, msg))
    if not odom or not joints:
        raise RuntimeError(f"{recording} holds no /odom or /joint_states messages")
    recorder = VideoRecorder(model, path, fps=fps)
    j = 0
    for t, o in odom:
        while j + 1 < len(joints) and joints[j + 1][0] <= t:
            j += 1
        js = joints[j][1]
        p, q = o.pose.pose.position, o.pose.pose.orientation
        data.qpos[:7] = (p.x, p.y, p.z, q.w, q.x, q.y, q.z)
        for name, angle in zip(js.name, js.position):
            if name not in joint_qpos:
                joint_qpos[name] = model.joint(name).qposadr[0]
            data.qpos[joint_qpos[name]] = angle
        mujoco.mj_forward(model, data)
        recorder.maybe_capture(model, data, t - odom[0][0])
    n = recorder.n_frames
    recorder.close()
    return n


def _egl_available() -> bool:
    import ctypes.util

    return ctypes.util.find_library("EGL") is not None


if __name__ == "__main__":
    sys.exit(main())
