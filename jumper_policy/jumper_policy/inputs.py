"""Checking and converting sensor readings before anything is computed from them (pure; the node feeds message fields).

Each function either returns clean arrays in contract order or raises InputRejected naming the cause, so the node can
drop the message, count it and keep running.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from jumper_policy.contract import GridSpec


class InputRejected(ValueError):
    """A sensor message that cannot be used; the message says why."""


class JointStateMapper:
    """Maps JointState arrays to contract joint order by name (any order on the wire; all joints required)."""

    def __init__(self, joint_names: Sequence[str]) -> None:
        self.joint_names = tuple(joint_names)
        self._wanted = set(self.joint_names)
        self._cached_names: tuple[str, ...] | None = None
        self._index: np.ndarray | None = None

    def _resolve(self, names: tuple[str, ...]) -> np.ndarray:
        if names != self._cached_names:  # publishers keep one order, so resolve once per distinct order
            position = {n: i for i, n in enumerate(names)}
            if len(position) != len(names):
                raise InputRejected(f"JointState names repeat: {list(names)}")
            missing = [n for n in self.joint_names if n not in position]
            if missing:
                raise InputRejected(f"JointState lacks joints {missing}")
            self._index = np.array([position[n] for n in self.joint_names], dtype=np.intp)
            self._cached_names = names
        return self._index

    def map(self, names: Sequence[str], position: Sequence[float], velocity: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        names = tuple(names)
        pos = np.asarray(position, dtype=np.float64)
        vel = np.asarray(velocity, dtype=np.float64)
        if pos.shape != (len(names),):
            raise InputRejected(f"JointState has {len(names)} names but {pos.size} positions")
        if vel.shape != (len(names),):
            raise InputRejected(f"JointState has {len(names)} names but {vel.size} velocities")
        index = self._resolve(names)
        q, dq = pos[index], vel[index]
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise InputRejected("JointState has non-finite positions or velocities")
        return q, dq


def imu_quaternion_wxyz(x: float, y: float, z: float, w: float, tolerance: float) -> np.ndarray:
    """ROS x, y, z, w -> normalised w, x, y, z; rejected if its norm is off 1 by more than `tolerance`."""
    q = np.array([w, x, y, z], dtype=np.float64)
    if not np.all(np.isfinite(q)):
        raise InputRejected("IMU orientation is not finite")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > tolerance:
        raise InputRejected(f"IMU orientation norm {norm:.4f} is off 1 by more than {tolerance}")
    return q / norm


def finite_vector(values: Sequence[float], size: int, what: str) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.size != size:
        raise InputRejected(f"{what} has {v.size} values, expected {size}")
    if not np.all(np.isfinite(v)):
        raise InputRejected(f"{what} is not finite")
    return v


def heightmap_values(
    rows: int,
    cols: int,
    resolution_m: float,
    origin_xy_m: tuple[float, float] | None,
    heights: Sequence[float],
    grid: GridSpec,
) -> np.ndarray:
    """The heights of a HeightMap whose geometry matches the policy's grid; anything else is rejected.

    origin_xy_m: the grid centre in the yaw-aligned base frame, checked against the grid's offset for the body grid;
    None for the foot grid, whose centre follows the stance foot (foot position + offset) and so moves every step.
    """
    if (rows, cols) != (grid.rows, grid.cols):
        raise InputRejected(f"heightmap is {rows}x{cols}, the policy's grid is {grid.rows}x{grid.cols}")
    if abs(resolution_m - grid.resolution_m) > 1e-4:
        raise InputRejected(f"heightmap resolution {resolution_m} m, the policy's grid has {grid.resolution_m} m")
    if origin_xy_m is not None and (
        abs(origin_xy_m[0] - grid.offset_x_m) > 1e-4 or abs(origin_xy_m[1] - grid.offset_y_m) > 1e-4
    ):
        raise InputRejected(
            f"heightmap centre offset {tuple(origin_xy_m)} m, the policy's grid has ({grid.offset_x_m}, {grid.offset_y_m})"
        )
    return finite_vector(heights, grid.n_points, "heightmap")
