"""What the integration tests share: a ROS domain of their own, exported policies, the launched stack and a probe.

The probe is this test process's own DDS participant (an rclpy Context of its own, spun in a thread): it records
what the nodes publish with the receipt time, publishes what a user or a broken driver would, and calls services.
Nodes are the installed executables, started like `ros2 run` by scripts/jumper_launch.py.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import os
import pathlib
import sys
import threading
import time
import traceback
from typing import Any, Callable

REPO = pathlib.Path(__file__).resolve().parents[2]
if str(REPO / "scripts") not in sys.path:
    sys.path.insert(0, str(REPO / "scripts"))

from jumper_launch import Launcher, LaunchError, resolve_executable  # noqa: E402

# jumper_msgs ControllerStatus.MODE_* (numbers, so that this module imports without the ROS environment)
PASSIVE, STAND, POLICY, DAMPING = 0, 1, 2, 3
MODE_NAMES = {PASSIVE: "PASSIVE", STAND: "STAND", POLICY: "POLICY", DAMPING: "DAMPING"}


def seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


# -- ROS domains ----------------------------------------------------------------------------------------------------
def _suite_conftest():
    """tests/conftest.py, loaded by path (pytest's importlib mode gives it no importable name)."""
    spec = importlib.util.spec_from_file_location("_jumper_suite_conftest", REPO / "tests" / "conftest.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def lease_domain():
    """A machine-wide exclusive ROS domain id for a module's shared stack (the same lock files as ros_domain_id)."""
    lease_class = _suite_conftest()._DomainLease
    return lease_class(start=1 + (os.getpid() * 7 + int(time.monotonic() * 1e3)) % 100)


# -- policies -------------------------------------------------------------------------------------------------------
def export_stage0_policies(out_dir: pathlib.Path, seeds=(1, 2)) -> list[pathlib.Path]:
    """Real stage-0 policies from the trainer's exporter (untrained: a fresh actor per seed), one ONNX per seed.

    The trainer's own export path (PolicyModule -> torch.onnx -> contract metadata -> parity check), so the
    controller gets exactly what `jumper-train export` writes; no training, so it takes seconds.
    """
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    for sub in ("jumper_train", "jumper_sim", "jumper_policy"):
        if str(REPO / sub) not in sys.path:
            sys.path.insert(0, str(REPO / sub))
    import torch

    torch.set_num_threads(1)
    from jumper_train.config import load_train_config, with_overrides
    from jumper_train.export import export_policy
    from jumper_train.networks import NetworkConfig
    from jumper_train.runner import Runner

    cfg = with_overrides(load_train_config(REPO / "config" / "train" / "stage0.yaml"), n_envs=2, iterations=1)
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, n_threads=1), checkpoint_every_s=1e9,
                              network=NetworkConfig(actor_hidden=(64, 64), critic_hidden=(64, 64)))
    runner = Runner(cfg, out_dir / "run", progress=False)
    module = runner.policy.policy_module()
    contract = runner.export_contract()
    paths = []
    for seed in seeds:
        torch.manual_seed(seed)
        with torch.no_grad():
            for layer in module.actor:
                if hasattr(layer, "reset_parameters"):
                    layer.reset_parameters()
        paths.append(export_policy(module, contract, out_dir / f"policy_seed{seed}.onnx"))
    return paths


def shipped_policy() -> pathlib.Path | None:
    """The policy the controller and the demo pick under models/policies/stageN/ (stage 3, else the highest)."""
    from jumper_policy.core import find_default_policy

    return find_default_policy([REPO / "models" / "policies"])


# -- the probe ------------------------------------------------------------------------------------------------------
@dataclasses.dataclass
class Received:
    rx_wall_s: float  # time.time() at receipt: the clock a controller without use_sim_time stamps with
    msg: Any


class Stream:
    """Everything one subscription received, in arrival order."""

    def __init__(self, topic: str) -> None:
        self.topic = topic
        self._lock = threading.Lock()
        self._items: list[Received] = []
        self.subscription = None

    def matched(self) -> int:
        """Publishers this subscription is matched with (discovery finished on both sides)."""
        return self.subscription.get_publisher_count()

    def _add(self, msg) -> None:
        item = Received(time.time(), msg)
        with self._lock:
            self._items.append(item)

    def items(self) -> list[Received]:
        with self._lock:
            return list(self._items)

    def msgs(self) -> list:
        return [r.msg for r in self.items()]

    def last(self):
        with self._lock:
            return self._items[-1].msg if self._items else None

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)

    def clear(self) -> None:
        with self._lock:
            self._items.clear()


class Probe:
    """The test's own node, spun by one executor thread.

    Every entity is created and destroyed on that thread (as an executor task, which runs before the executor
    gathers its next wait set). rclpy's executor does not tolerate a subscription or publisher destroyed from another
    thread while it builds a wait set: the entity's QoS event handler then raises InvalidHandle in the executor and
    the probe stops hearing anything (seen in CI as five tests failing after one unsubscribe).
    """

    def __init__(self, domain_id: int, name: str = "integration_probe") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self._subs: dict[Stream, Any] = {}
        self._closing = False
        self._error: str | None = None
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, name="probe", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # at close() the context shuts down under the executor: expected then, a fault before
            if not self._closing:
                self._error = traceback.format_exc()

    def check_alive(self) -> None:
        """A probe whose executor stopped receives nothing more: say so instead of timing out on a silent topic."""
        if not self._closing and not self._thread.is_alive():
            raise AssertionError("the probe's executor thread stopped"
                                 + (f":\n{self._error}" if self._error else " (spin returned)"))

    def on_executor(self, fn: Callable[[], Any], timeout_s: float = 10.0) -> Any:
        """Run fn on the executor thread between two waits and return its result (its exception is raised here)."""
        self.check_alive()
        outcome: dict[str, Any] = {}

        def task() -> None:
            try:
                outcome["value"] = fn()
            except BaseException as exc:  # handed to the caller: an exception in a task would stop the executor
                outcome["error"] = exc

        done = self.executor.create_task(task)
        deadline = time.monotonic() + timeout_s
        while not done.done():
            self.check_alive()
            if time.monotonic() > deadline:
                raise AssertionError(f"the probe's executor did not run {fn} within {timeout_s} s")
            time.sleep(0.005)
        if "error" in outcome:
            raise outcome["error"]
        return outcome.get("value")

    def subscribe(self, msg_type, topic: str, qos) -> Stream:
        stream = Stream(topic)
        sub = self.on_executor(lambda: self.node.create_subscription(msg_type, topic, stream._add, qos))
        stream.subscription = self._subs[stream] = sub
        return stream

    def unsubscribe(self, stream: Stream) -> None:
        sub = self._subs.pop(stream)
        self.on_executor(lambda: self.node.destroy_subscription(sub))

    def publisher(self, msg_type, topic: str, qos):
        return self.on_executor(lambda: self.node.create_publisher(msg_type, topic, qos))

    def destroy_publisher(self, publisher) -> None:
        self.on_executor(lambda: self.node.destroy_publisher(publisher))

    def call(self, srv_type, name: str, request, timeout_s: float = 20.0):
        client = self.on_executor(lambda: self.node.create_client(srv_type, name))
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise AssertionError(f"service {name} not available after {timeout_s} s")
            future = client.call_async(request)
            deadline = time.monotonic() + timeout_s
            while not future.done() and time.monotonic() < deadline:
                self.check_alive()
                time.sleep(0.01)
            if not future.done():
                raise AssertionError(f"no answer from {name} within {timeout_s} s")
            return future.result()
        finally:
            self.on_executor(lambda: self.node.destroy_client(client))

    def topic_types(self) -> dict[str, list[str]]:
        return dict(self.node.get_topic_names_and_types())

    def publisher_nodes(self, topic: str) -> set[str]:
        return {info.node_name for info in self.node.get_publishers_info_by_topic(topic)}

    def close(self) -> None:
        self._closing = True
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def wait_until(predicate: Callable[[], bool], timeout_s: float, what: str | Callable[[], str],
               launcher: Launcher | None = None, period_s: float = 0.02) -> None:
    """Poll until predicate() holds; a node that died meanwhile fails at once with its log tail.

    what: the awaited condition in words, or a function giving them (evaluated on timeout, to show the state then).
    """
    deadline = time.monotonic() + timeout_s
    while True:
        if predicate():
            return
        if launcher is not None:
            launcher.check_alive()
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:.0f} s (wall) waiting for "
                                 f"{what() if callable(what) else what}")
        time.sleep(period_s)


# -- the stack ------------------------------------------------------------------------------------------------------
class Stack:
    """sim_node and controller as separate processes, and the probe's standing subscriptions.

    Standing subscriptions are the low-rate, reliable topics every test reads (modes, episodes, commands, odometry
    at 50 Hz); the 500 Hz sensor topics are subscribed only by the tests that measure them.
    """

    def __init__(self, domain_id: int, log_dir: pathlib.Path) -> None:
        self.domain_id = domain_id
        self.launcher = Launcher(domain_id=domain_id, log_dir=log_dir)
        self.probe = Probe(domain_id)
        self.sim = self.controller = self.recorder = None
        from jumper_msgs.msg import ControllerStatus, EpisodeStatus, JointCommand
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
        from rosgraph_msgs.msg import Clock

        reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.status = self.probe.subscribe(ControllerStatus, "/controller_status", reliable)
        self.episodes = self.probe.subscribe(EpisodeStatus, "/episode_status", reliable)
        self.commands = self.probe.subscribe(JointCommand, "/joint_command", reliable)
        self.odom = self.probe.subscribe(Odometry, "/odom", qos_profile_sensor_data)
        self.clock = self.probe.subscribe(Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE))

    def start_sim(self, **params):
        self.sim = self.launcher.start("jumper_sim", "sim_node", params_file=REPO / "config" / "sim.yaml",
                                       params=params)
        return self.sim

    def start_controller(self, policy: pathlib.Path | None, **params):
        if policy is not None:
            params = {"policy_path": str(policy), **params}
        self.controller = self.launcher.start("jumper_policy", "controller",
                                              params_file=REPO / "config" / "controller.yaml", params=params)
        return self.controller

    def start_recorder(self, output: pathlib.Path, topics: list[str], discovery_period_s: float = 1.0):
        params = {"output": str(output), "discovery_period_s": discovery_period_s}
        if topics:  # none: every topic (an empty list parameter has no type for rclpy)
            params["topics"] = list(topics)
        self.recorder = self.launcher.start("jumper_policy", "recorder", params=params)
        self.recorder_topics = list(topics)
        return self.recorder

    def listens(self, node: str, topic: str) -> bool:
        return any(i.node_name == node for i in self.probe.node.get_subscriptions_info_by_topic(topic))

    def subscription_matches_publishers(self, node: str, topic: str) -> bool:
        """node subscribes to topic with a reliability every publisher of it can serve (best effort serves all)."""
        from rclpy.qos import ReliabilityPolicy

        subs = [i for i in self.probe.node.get_subscriptions_info_by_topic(topic) if i.node_name == node]
        pubs = self.probe.node.get_publishers_info_by_topic(topic)
        if not subs:
            return False
        if subs[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT:
            return True
        return all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)

    def start_recorder_matched(self, output: pathlib.Path, topics: list[str], attempts: int = 3) -> None:
        """The recorder, subscribed with a QoS that matches the publishers to every one of `topics` that has one.

        The recorder subscribes to a topic once it knows a publisher of it and takes the QoS from there; an older
        one picked the QoS at first sight, so one that got it wrong is restarted (tests/integration/test_recorder.py
        has the case).
        """
        published = [t for t in topics if self.probe.node.get_publishers_info_by_topic(t)]
        for attempt in range(attempts):
            self.start_recorder(output, topics)
            self.wait(lambda: all(self.listens("recorder", t) for t in published), 30.0,
                      lambda: f"the recorder's subscriptions to {published}")
            wrong = [t for t in published if not self.subscription_matches_publishers("recorder", t)]
            if not wrong:
                return
            self.launcher.stop(self.recorder)
            self.launcher.processes.remove(self.recorder)
        raise AssertionError(f"the recorder subscribed to {wrong} with a QoS their publishers cannot serve, "
                             f"{attempts} times (recorder QoS race)")

    def start_closed_loop(self, policy: pathlib.Path, sim_params: dict, controller_params: dict,
                          timeout_s: float = 60.0, also_ready: Callable[[], bool] = lambda: True) -> None:
        """sim_node (paused) and controller; the sim runs once the probe is matched with both (and also_ready()
        holds), so the probe sees the controller's first commands and statuses however long discovery takes."""
        self.start_sim(start_paused=True, **sim_params)
        self.start_controller(policy, **controller_params)

        def controller_listens(topic: str) -> bool:
            return self.listens("controller", topic)

        listens = ["/joint_states", "/imu", "/episode_status"] + (["/clock"] if controller_params.get("use_sim_time")
                                                                   else [])
        streams = (self.status, self.commands, self.episodes, self.odom, self.clock)
        self.wait(lambda: all(s.matched() for s in streams) and all(controller_listens(t) for t in listens)
                  and also_ready(),
                  timeout_s, lambda: "discovery between the probe, sim_node and controller (matched: "
                  + ", ".join(f"{s.topic} {s.matched()}" for s in streams) + "; controller listens: "
                  + ", ".join(f"{t} {controller_listens(t)}" for t in listens) + ")")
        from std_srvs.srv import SetBool

        reply = self.probe.call(SetBool, "/sim/pause", SetBool.Request(data=False))
        assert reply.success, reply.message

    # what the probe saw --------------------------------------------------------------------------------------------
    def sim_time(self) -> float:
        last = self.clock.last()
        return -1.0 if last is None else seconds(last.clock)

    def mode(self) -> int | None:
        last = self.status.last()
        return None if last is None else last.mode

    def modes_seen(self) -> list[int]:
        """Mode sequence from ControllerStatus, consecutive repeats removed."""
        out: list[int] = []
        for msg in self.status.msgs():
            if not out or out[-1] != msg.mode:
                out.append(msg.mode)
        return out

    def wait(self, predicate, timeout_s: float, what) -> None:
        def checked() -> bool:
            self.probe.check_alive()
            return predicate()

        def described() -> str:
            return f"{what() if callable(what) else what}; probe: {self.probe_report()}"

        wait_until(checked, timeout_s, described, self.launcher)

    def probe_report(self) -> str:
        """Per standing subscription: messages received and wall seconds since the last one (for timeouts: did
        one topic go quiet or everything the probe hears?)."""
        now = time.time()
        parts = []
        for stream in (self.clock, self.status, self.episodes, self.commands, self.odom):
            items = stream.items()
            age = f"{now - items[-1].rx_wall_s:.1f} s ago" if items else "never"
            parts.append(f"{stream.topic} {len(items)} msgs, last {age}")
        return ", ".join(parts)

    def wait_mode(self, mode: int, timeout_s: float = 60.0) -> None:
        self.wait(lambda: self.mode() == mode, timeout_s,
                  lambda: f"controller mode {MODE_NAMES[mode]} (now {MODE_NAMES.get(self.mode(), self.mode())}; "
                          f"last trip: {getattr(self.status.last(), 'last_trip_reason', None)!r})")

    def wait_sim_time(self, t_s: float, timeout_s: float = 60.0) -> None:
        self.wait(lambda: self.sim_time() >= t_s, timeout_s, lambda: f"sim time {t_s:.2f} s (now {self.sim_time():.2f} s)")

    def set_mode(self, mode: str):
        from jumper_msgs.srv import SetMode

        return self.probe.call(SetMode, "/controller/set_mode", SetMode.Request(mode=mode))

    def reset_sim(self, terrain_type: str = "", level: int = 0, seed: int = 0):
        from jumper_msgs.srv import ResetSim

        return self.probe.call(ResetSim, "/sim/reset", ResetSim.Request(terrain_type=terrain_type, level=level,
                                                                         seed=seed))

    def close(self) -> None:
        try:
            self.launcher.stop_all(timeout_s=10.0)
        finally:
            self.probe.close()


def command_kind(msg, policy_kp: float, stand_kp: float) -> str:
    """What produced a JointCommand, from its gains: damping (kp 0), stand (stand_kp) or policy (the contract's kp)."""
    kp = max(msg.kp) if len(msg.kp) else math.nan
    if kp == 0.0:
        return "damping"
    if math.isclose(kp, stand_kp):
        return "stand"
    if math.isclose(kp, policy_kp):
        return "policy"
    return f"kp {kp}"


__all__ = ["REPO", "Launcher", "LaunchError", "resolve_executable", "Probe", "Stack", "Stream", "command_kind", "export_stage0_policies",
           "lease_domain", "seconds", "shipped_policy", "wait_until", "PASSIVE", "STAND", "POLICY", "DAMPING",
           "MODE_NAMES"]
