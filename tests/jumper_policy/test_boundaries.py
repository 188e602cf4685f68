"""Package boundaries: the pure core never pulls in rclpy, MuJoCo or the simulator, and agrees with the robot model."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

PURE_MODULES = ("contract", "observations", "onnx_runner", "supervisor", "modes", "inputs", "config", "core")


def test_pure_modules_import_no_rclpy_mujoco_or_sim():
    code = (
        "import sys\n"
        + "".join(f"import jumper_policy.{m}\n" for m in PURE_MODULES)
        + "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'mujoco', 'jumper_sim'))\n"
        + "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "", f"pure jumper_policy modules imported: {out.stdout.strip()}"


def test_controller_robot_config_matches_the_simulators_robot(repo_root):
    robot = pytest.importorskip("jumper_sim.robot")
    from jumper_policy.config import load_config

    cfg = load_config(repo_root / "config" / "controller.yaml").robot
    assert tuple(cfg.joint_names) == tuple(robot.JOINT_NAMES)
    np.testing.assert_allclose(cfg.joint_lower_rad, robot.JOINT_LOWER_RAD, atol=1e-4)
    np.testing.assert_allclose(cfg.joint_upper_rad, robot.JOINT_UPPER_RAD, atol=1e-4)
    np.testing.assert_allclose(cfg.torque_limits_nm, robot.TORQUE_LIMITS_NM, atol=1e-6)
    np.testing.assert_allclose(cfg.default_joint_pos, robot.DEFAULT_JOINT_POS, atol=1e-6)


def test_heading_matches_the_simulators_and_trainers():
    rotations = pytest.importorskip("jumper_sim.rotations")
    from jumper_policy.core import heading_yaw

    q = np.random.default_rng(0).normal(size=(200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    nose_down = np.array([np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0])  # pitched 90 deg: plain yaw degenerates
    q = np.vstack([q, nose_down])
    ours = np.array([heading_yaw(x) for x in q])
    theirs = rotations.heading_yaw(q)
    assert np.allclose(np.cos(ours), np.cos(theirs), atol=1e-9) and np.allclose(np.sin(ours), np.sin(theirs), atol=1e-9)
