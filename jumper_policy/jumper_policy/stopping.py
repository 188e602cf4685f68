"""Stopping a ROS node on SIGINT/SIGTERM without rclpy's own signal handler (the controller and the recorder).

rclpy's handler raises KeyboardInterrupt wherever the main thread is and shuts the context down under a running
spin: inside a subscription's take it surfaced as "RuntimeError: Unable to convert call argument '0' to Python
object" (controller), and a spin that was building its wait set failed with "the given context is not valid" and
exited 1 after the recording was written (recorder, a CI run of tests/integration/test_recorder.py). Here the
signals only set a flag, and the spin loop ends on it.
"""
from __future__ import annotations

import signal
import threading

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions


def init_with_stop_flag(args=None) -> threading.Event:
    """rclpy.init without its signal handlers; the returned event is set on SIGINT or SIGTERM."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    return stop


def spin_until(node, stop: threading.Event, period_s: float = 0.05) -> None:
    """Spin the node until the stop flag is set or the context is shut down from outside."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=period_s)
    except ExternalShutdownException:
        pass
