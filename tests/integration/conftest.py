"""Fixtures of the integration tests: exported policies (session) and the ROS environment check."""

from __future__ import annotations

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import harness  # noqa: E402


def _require_ros() -> None:
    pytest.importorskip("rclpy")
    try:
        import jumper_msgs.msg  # noqa: F401
    except ImportError:  # outside the ROS environment jumper_msgs is only the source folder
        pytest.skip("jumper_msgs not built/sourced: run through scripts/with_ros.sh (make test)")
    try:
        harness.resolve_executable("jumper_sim", "sim_node")
        harness.resolve_executable("jumper_policy", "controller")
    except harness.LaunchError as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="session")
def ros_env() -> None:
    _require_ros()


@pytest.fixture(scope="session")
def policies(tmp_path_factory) -> list[pathlib.Path]:
    """Two real stage-0 ONNX policies from the trainer's exporter, different weights, the same contract."""
    return harness.export_stage0_policies(tmp_path_factory.mktemp("policies"), seeds=(1, 2))
