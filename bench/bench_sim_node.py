"""sim_node benchmark over real DDS: lockstep real-time factor with every topic on, and rate accuracy in real time.

Starts the installed sim_node (as `ros2 run jumper_sim sim_node` would) in its own ROS domain, with a probe node in
this process subscribed to all its topics. Prints a table and appends it to bench/RESULTS.md.
  lockstep: the real-time factor sim_node reports (/sim/real_time_factor, sim s per wall s), with joint states and
            IMU at 500 Hz, heightmaps and odometry at 50 Hz, /clock at 500 Hz (goal: >= 5x), on the plane and on
            a T3_rough heightfield (heightmaps sampled from it).
  realtime: JointState and Odometry rates as received by the probe (wall clock), inter-arrival p50/p99, and the RTF.
Run inside the ROS environment: scripts/with_ros.sh python bench/bench_sim_node.py   (about 40 s)
"""

from __future__ import annotations

import argparse
import datetime
import os
import pathlib
import sys
import threading
import time

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
sys.path.insert(0, str(REPO / "bench"))
from bench_sim import RESULTS, machine  # noqa: E402
from jumper_launch import Launcher  # noqa: E402


class Probe:
    def __init__(self) -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("sim_bench_probe", context=self.context)
        self.lock = threading.Lock()
        self.arrivals: dict[str, list[float]] = {"joint_states": [], "odom": []}
        self.rtf: list[float] = []
        self.node.create_subscription(JointState, "/joint_states", lambda m: self._arrive("joint_states"),
                                      qos_profile_sensor_data)
        self.node.create_subscription(Odometry, "/odom", lambda m: self._arrive("odom"), qos_profile_sensor_data)
        self.node.create_subscription(Float64, "/sim/real_time_factor", self._on_rtf, 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _arrive(self, topic: str) -> None:
        with self.lock:
            self.arrivals[topic].append(time.perf_counter())

    def _on_rtf(self, msg: Float64) -> None:
        with self.lock:
            self.rtf.append(msg.data)

    def reset(self) -> None:
        with self.lock:
            for values in self.arrivals.values():
                values.clear()
            self.rtf.clear()

    def close(self) -> None:
        self.executor.shutdown()
        self.thread.join(timeout=5.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def run_case(launcher: Launcher, probe: Probe, params: dict, seconds: float) -> dict:
    proc = launcher.start("jumper_sim", "sim_node", params_file=REPO / "config" / "sim.yaml", params=params)
    deadline = time.monotonic() + 20.0
    while len(probe.rtf) < 2 and time.monotonic() < deadline:  # discovery, then one full RTF window
        launcher.check_alive()
        time.sleep(0.1)
    probe.reset()
    time.sleep(seconds)
    with probe.lock:
        arrivals = {k: np.array(v) for k, v in probe.arrivals.items()}
        rtf = list(probe.rtf)
    launcher.stop(proc)
    out = {"rtf": float(np.median(rtf)) if rtf else float("nan")}
    for topic, times in arrivals.items():
        gaps = np.diff(times) * 1e3
        out[f"{topic}_hz"] = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else 0.0
        out[f"{topic}_p50_ms"] = float(np.percentile(gaps, 50)) if gaps.size else float("nan")
        out[f"{topic}_p99_ms"] = float(np.percentile(gaps, 99)) if gaps.size else float("nan")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=6.0, help="measurement window per case (wall s)")
    parser.add_argument("--no-write", action="store_true", help="print only, do not append to bench/RESULTS.md")
    args = parser.parse_args()
    domain = 150 + os.getpid() % 50  # clear of the test suite's 1..100
    rows = []

    def add(name: str, value: str, note: str) -> None:
        rows.append((name, value, note))
        print(f"{name:<44} {value:>18}  {note}", flush=True)

    probe_env = os.environ.copy()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    probe = Probe()
    try:
        with Launcher(domain_id=domain, log_dir=pathlib.Path("/tmp") / f"bench_sim_node_{os.getpid()}") as launcher:
            for terrain, level in (("plane", 0), ("T3_rough", 5)):
                r = run_case(launcher, probe, {"clock_mode": "lockstep", "terrain": terrain, "level": level},
                             args.seconds)
                add(f"lockstep, all topics, {terrain}", f"RTF {r['rtf']:.1f}x",
                    f"probe got JointState {r['joint_states_hz']:.0f}/s, Odometry {r['odom_hz']:.0f}/s (wall)")
            r = run_case(launcher, probe, {"clock_mode": "realtime"}, args.seconds)
            add("realtime, JointState (asked 500 Hz)", f"{r['joint_states_hz']:.1f} Hz",
                f"inter-arrival p50 {r['joint_states_p50_ms']:.2f} ms, p99 {r['joint_states_p99_ms']:.2f} ms")
            add("realtime, Odometry (asked 50 Hz)", f"{r['odom_hz']:.2f} Hz",
                f"inter-arrival p50 {r['odom_p50_ms']:.2f} ms, p99 {r['odom_p99_ms']:.2f} ms")
            add("realtime, real-time factor", f"{r['rtf']:.3f}", "sim s per wall s, reported by sim_node")
    finally:
        probe.close()
        os.environ.clear()
        os.environ.update(probe_env)
    if not args.no_write:
        stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        lines = [f"\n## bench_sim_node.py, {stamp}\n", f"Machine: {machine()}\n\n",
                 "| case | result | notes |\n", "|---|---:|---|\n"]
        lines += [f"| {name} | {value} | {note} |\n" for name, value, note in rows]
        with RESULTS.open("a") as stream:
            stream.writelines(lines)
        print(f"appended to {RESULTS}")


if __name__ == "__main__":
    main()
