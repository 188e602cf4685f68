"""Controller benchmark: tick time (observation + inference + publish), sensor-stamp -> command latency across
processes and command period jitter. Prints a table and appends it to bench/RESULTS.md.

Policy: --policy, else the shipped stage-3 policy (the controller's default), else a stand-in of stage-3 size
(normaliser + config/train/stage3.yaml's actor MLP, random weights, its observation terms with both heightmaps) so
the timing is that of the largest policy the controller runs. The table says which one ran.

Run: scripts/with_ros.sh python bench/bench_controller.py [--ticks 3000] [--seconds 5] [--policy P] [--no-write]
"""

from __future__ import annotations

import argparse
import datetime
import math
import os
import pathlib
import platform
import sys
import tempfile
import threading
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "RESULTS.md"
sys.path.insert(0, str(ROOT / "scripts"))
TARGET_TICK_US = 100.0


STAGE3_CONFIG = ROOT / "config" / "train" / "stage3.yaml"


def standin_policy(path: pathlib.Path):
    """A stage-3-sized ONNX policy with random weights (timing only): the observation terms, heightmap grids and
    actor network of config/train/stage3.yaml, the controller's default policy once it is trained."""
    import onnx
    import yaml
    from onnx import TensorProto, helper, numpy_helper

    from jumper_policy.config import RobotConfig
    from jumper_policy.contract import (
        CONTRACT_VERSION, GridSpec, ObservationTerm, PolicyContract, Provenance, SafetyEnvelope, write_to_onnx,
    )
    from jumper_policy.observations import TERMS, TermContext

    stage3 = yaml.safe_load(STAGE3_CONFIG.read_text())
    env = stage3["env"]
    body, foot = (GridSpec(g["rows"], g["cols"], g["resolution_m"])
                  for g in (env["height_grid_body"], env["height_grid_foot"]))
    context = TermContext(n_joints=12, grid_body=body, grid_foot=foot)
    terms = tuple(ObservationTerm(t["name"], TERMS[t["name"]].size(context), scale=t.get("scale", 1.0),
                                  clip=t.get("clip", math.inf)) for t in env["observation"])
    robot = RobotConfig()
    contract = PolicyContract(
        version=CONTRACT_VERSION, stage=3, command_type="goal", stance_leg="FL", observation_terms=terms,
        joint_names=robot.joint_names, default_joint_pos=robot.default_joint_pos, action_scale=(0.3,) * 12,
        action_offset=robot.default_joint_pos, action_clip=100.0, kp=(35.0,) * 12, kd=(0.5,) * 12,
        control_period_s=0.02, height_grid_body=body, height_grid_foot=foot,
        envelope=SafetyEnvelope(math.radians(80), -math.pi, math.pi, -1.0, 2.0),  # wide: random weights flail
        provenance=Provenance("benchmark-stand-in", 0, 0, "n/a"),
    )
    rng = np.random.default_rng(0)
    dims = [contract.obs_dim, *stage3["network"]["actor_hidden"], 12]
    n_layers = len(dims) - 1
    init = [numpy_helper.from_array(np.zeros(dims[0], np.float32), "mean"),
            numpy_helper.from_array(np.ones(dims[0], np.float32), "std")]
    nodes = [helper.make_node("Sub", ["obs", "mean"], ["c"]), helper.make_node("Div", ["c", "std"], ["h0"])]
    for i in range(n_layers):
        w = (rng.normal(size=(dims[i], dims[i + 1])) / math.sqrt(dims[i])).astype(np.float32)
        init += [numpy_helper.from_array(w, f"W{i}"), numpy_helper.from_array(np.zeros(dims[i + 1], np.float32), f"b{i}")]
        nodes += [helper.make_node("MatMul", [f"h{i}", f"W{i}"], [f"m{i}"])]
        out = "actions" if i == n_layers - 1 else f"a{i}"
        nodes += [helper.make_node("Add", [f"m{i}", f"b{i}"], [out])]
        if i < n_layers - 1:
            nodes += [helper.make_node("Elu", [out], [f"h{i + 1}"])]
    graph = helper.make_graph(
        nodes, "standin", [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", dims[0]])],
        [helper.make_tensor_value_info("actions", TensorProto.FLOAT, ["batch", 12])], initializer=init,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 9
    write_to_onnx(model, contract)
    onnx.save(model, str(path))
    return contract


def pick_policy(tmp: pathlib.Path, explicit: str | None = None):
    """--policy, else the shipped stage-3 policy, else a stage-3-sized stand-in: the tick is timed at the size
    the controller runs by default (a shipped stage-0 policy reads 45 numbers, stage 3 313)."""
    from jumper_policy.contract import read_from_onnx

    if explicit:
        path = pathlib.Path(explicit)
        return path, read_from_onnx(path), f"{path}"
    shipped = ROOT / "models" / "policies" / "stage3" / "policy.onnx"
    if shipped.exists():
        return shipped, read_from_onnx(shipped), f"shipped {shipped.relative_to(ROOT)}"
    path = tmp / "standin.onnx"
    return path, standin_policy(path), ("stage-3-sized stand-in (random weights, config/train/stage3.yaml's "
                                        "observation and network; no stage-3 policy shipped yet)")


class SensorFeed:
    """Publishes what the policy reads: JointState + Imu at 500 Hz, Odometry and heightmaps at 50 Hz."""

    def __init__(self, node, contract, rate_hz: float = 500.0) -> None:
        from jumper_msgs.msg import HeightMap
        from nav_msgs.msg import Odometry
        from rclpy.qos import qos_profile_sensor_data
        from sensor_msgs.msg import Imu, JointState

        self.node, self.contract, self.period = node, contract, 1.0 / rate_hz
        self.js = node.create_publisher(JointState, "/joint_states", qos_profile_sensor_data)
        self.imu = node.create_publisher(Imu, "/imu", qos_profile_sensor_data)
        self.odom = node.create_publisher(Odometry, "/odom", qos_profile_sensor_data)
        self.hm = {r: node.create_publisher(HeightMap, f"/heightmap/{r}", qos_profile_sensor_data) for r in ("body", "foot")}
        self._types = (JointState, Imu, Odometry, HeightMap)
        self.stamps: list[float] = []  # JointState stamps (s), for sensor -> command latency
        self._stop = False
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop = True
        self._thread.join(timeout=1.0)

    def _run(self) -> None:
        JointState, Imu, Odometry, HeightMap = self._types
        c = self.contract
        names = list(c.joint_names)
        q = list(c.default_joint_pos)
        k = 0
        deadline = time.monotonic()
        while not self._stop:
            deadline += self.period
            time.sleep(max(0.0, deadline - time.monotonic()))
            now = self.node.get_clock().now()
            stamp = now.to_msg()
            js = JointState(name=names, position=q, velocity=[0.0] * 12)
            js.header.stamp = stamp
            imu = Imu()
            imu.header.stamp = stamp
            imu.orientation.w = 1.0
            self.js.publish(js)
            self.imu.publish(imu)
            self.stamps.append(now.nanoseconds * 1e-9)
            if k % 10 == 0:
                od = Odometry()
                od.header.stamp = stamp
                od.pose.pose.position.z = 0.3
                od.pose.pose.orientation.w = 1.0
                self.odom.publish(od)
                for region, grid in (("body", c.height_grid_body), ("foot", c.height_grid_foot)):
                    if grid is None:
                        continue
                    hm = HeightMap(rows=grid.rows, cols=grid.cols, resolution=grid.resolution_m,
                                   heights=[-0.3] * grid.n_points)
                    hm.header.stamp = stamp
                    hm.region = 0 if region == "body" else 1
                    hm.origin.position.x, hm.origin.position.y = grid.offset_x_m, grid.offset_y_m
                    hm.origin.orientation.w = 1.0
                    self.hm[region].publish(hm)
            k += 1


def lease_domain():
    """A ROS domain id no test run or other benchmark holds (the lock files tests/conftest.py uses), ids 1..100:
    FastDDS ports of higher ids run into Linux's ephemeral port range."""
    import fcntl

    lock_dir = pathlib.Path(tempfile.gettempdir()) / "jumper_ros_domains"
    lock_dir.mkdir(parents=True, exist_ok=True)
    for domain in range(1, 101):
        handle = open(lock_dir / f"{domain}.lock", "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError("every ROS domain id 1..100 is held")


def pct(values, q):
    return float(np.percentile(np.asarray(values), q))


def bench_tick(policy_path: pathlib.Path, n_ticks: int) -> list[tuple[str, str, str, str]]:
    """In-process: the node's own _tick() (core tick + message fill + publish), and its parts."""
    import rclpy
    from rclpy.parameter import Parameter

    from jumper_policy.node import ControllerNode

    rclpy.init()
    node = ControllerNode(start_loop=False, parameter_overrides=[
        Parameter("policy_path", value=str(policy_path)), Parameter("autostart", value=True),
        Parameter("stand_duration_s", value=0.05)])
    core = node.core
    assert not core.policy_problems, core.policy_problems
    c = core.contract
    names, q = list(c.joint_names), np.asarray(c.default_joint_pos)
    grids = {"height_body": c.height_grid_body, "height_foot": c.height_grid_foot}

    def feed(now):
        core.on_joint_state(names, q, np.zeros(12), now)
        core.on_imu((0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), now)
        core.on_odom((0.0, 0.0, 0.3), (0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0), now)
        for region, g in grids.items():
            if g is not None:
                core.on_heightmap(region, g.rows, g.cols, g.resolution_m, (g.offset_x_m, g.offset_y_m), [-0.3] * g.n_points, now)

    t_end = time.monotonic() + 5.0
    while core.modes.mode.name != "POLICY" and time.monotonic() < t_end:
        feed(node._now_s())
        node._tick()
        time.sleep(0.01)
    assert core.modes.mode.name == "POLICY", f"never reached POLICY: {core.modes.mode}"

    tick, obs_t, inf_t, pub_t = [], [], [], []
    for _ in range(n_ticks):
        feed(node._now_s())
        t0 = time.perf_counter()
        node._tick()
        tick.append(time.perf_counter() - t0)
        if core.modes.mode.name != "POLICY":
            raise RuntimeError(f"left POLICY during the measurement: {core.modes.damping_reason}")
    for _ in range(n_ticks):  # the parts, measured apart
        t0 = time.perf_counter()
        core.builder.build(core.observation_inputs(), core.history, out=core.policy.obs_buffer)
        t1 = time.perf_counter()
        core.policy.act_buffered()
        t2 = time.perf_counter()
        node.cmd_pub.publish(node._cmd)
        t3 = time.perf_counter()
        obs_t.append(t1 - t0)
        inf_t.append(t2 - t1)
        pub_t.append(t3 - t2)
    node.destroy_node()
    rclpy.try_shutdown()
    rows = []
    for name, xs in (("tick: obs + inference + limits + publish", tick), ("  observation build", obs_t),
                     ("  onnxruntime inference (1 thread, bound buffers)", inf_t), ("  JointCommand publish", pub_t)):
        us = np.asarray(xs) * 1e6
        rows.append((name, f"{np.median(us):.1f} us", f"{pct(us, 99):.1f} us", f"min {us.min():.1f} us, {len(us)} ticks"))
    return rows


def bench_cross_process(policy_path: pathlib.Path, contract, seconds: float, priority: int = 0
                        ) -> list[tuple[str, str, str, str]]:
    import rclpy
    from jumper_launch import Launcher
    from jumper_msgs.msg import ControllerStatus, JointCommand
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    domain, lease = lease_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    rclpy.init()
    node = rclpy.create_node("bench_robot")
    received: list[tuple[float, float]] = []  # (receipt s, command stamp s)
    status: list[int] = []
    trips: list[str] = []
    node.create_subscription(
        JointCommand, "/joint_command",
        lambda m: received.append((node.get_clock().now().nanoseconds * 1e-9,
                                   m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)),
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(ControllerStatus, "/controller_status", lambda m: (status.append(m.mode), trips.append(m.last_trip_reason)), 10)
    executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    spin = threading.Thread(target=executor.spin, daemon=True)
    spin.start()
    feed = SensorFeed(node, contract)
    feed.start()
    with tempfile.TemporaryDirectory() as logs, Launcher(domain_id=domain, log_dir=pathlib.Path(logs)) as launcher:
        proc = launcher.start("jumper_policy", "controller", params={
            "policy_path": str(policy_path), "autostart": True, "stand_duration_s": 0.3,
            "realtime_priority": priority})
        t_end = time.monotonic() + 30.0
        while (not status or status[-1] != 2) and time.monotonic() < t_end:
            time.sleep(0.05)
        if not status or status[-1] != 2:
            raise RuntimeError(f"controller never reached POLICY:\n{proc.tail()}")
        start = len(received)
        time.sleep(seconds)
        window = received[start:]
        ok = status[-1] == 2
    feed.stop()
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()
    lease.close()
    if not ok:
        raise RuntimeError(f"controller left POLICY during the measurement: {trips[-1]}")
    rx = np.array([w[0] for w in window])
    stamp = np.array([w[1] for w in window])
    sensor = np.asarray(feed.stamps)
    # the newest JointState stamped before the command was computed: the freshest data that tick could have used
    idx = np.searchsorted(sensor, stamp, side="right") - 1
    s2c = (rx - sensor[np.clip(idx, 0, None)]) * 1e3
    transport = (rx - stamp) * 1e3
    periods = np.diff(stamp) * 1e3
    period = contract.control_period_s * 1e3
    sched = f"SCHED_FIFO {priority}" if priority else "normal scheduling"
    rows = [
        ("command transport (stamp -> receipt)", f"{np.median(transport):.2f} ms", f"{pct(transport, 99):.2f} ms",
         f"{len(window)} commands over {seconds:.0f} s"),
        ("sensor stamp -> command receipt", f"{np.median(s2c):.2f} ms", f"{pct(s2c, 99):.2f} ms",
         "JointState at 500 Hz"),
        (f"command period (target {period:.1f} ms)", f"{np.median(periods):.3f} ms", f"{pct(periods, 99):.3f} ms",
         f"std {np.std(periods):.3f} ms, rate {len(window) / seconds:.1f} Hz"),
    ]
    return [(f"{name}, {sched}", a, b, c) for name, a, b, c in rows]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=3000)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--policy", help="policy ONNX to time (default: shipped stage 3, else a stage-3-sized stand-in)")
    parser.add_argument("--no-write", action="store_true", help="print only, do not append to bench/RESULTS.md")
    args = parser.parse_args()
    load_at_start = os.getloadavg()[0]

    with tempfile.TemporaryDirectory() as tmp:
        path, contract, which = pick_policy(pathlib.Path(tmp), args.policy)
        rows = bench_tick(path, args.ticks)
        rows += bench_cross_process(path, contract, args.seconds)
        rows += bench_cross_process(path, contract, args.seconds, priority=50)

    median_tick = float(rows[0][1].split()[0])
    verdict = "meets" if median_tick <= TARGET_TICK_US else "MISSES"
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        f"## bench_controller.py, {stamp}",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Linux {platform.release()}, "
        f"load average {load_at_start:.1f} at the start (other work shares these cores); "
        f"policy: {which}, obs {contract.obs_dim}, {1.0 / contract.control_period_s:.0f} Hz",
        "",
        "| measurement | median | p99 | notes |",
        "|---|---:|---:|---|",
        *[f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows],
        "",
        f"Tick median {median_tick:.1f} us {verdict} the {TARGET_TICK_US:.0f} us target.",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if not args.no_write:
        with RESULTS.open("a") as stream:
            stream.write("\n" + text)
        print(f"appended to {RESULTS}")


if __name__ == "__main__":
    main()
