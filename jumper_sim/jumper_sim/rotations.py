"""Vectorised quaternion helpers, MuJoCo order (w, x, y, z), over any leading batch shape."""

from __future__ import annotations

import numpy as np


def quat_rotate(quat_wxyz: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """R(q) v: a body-frame vector expressed in the world frame."""
    w = quat_wxyz[..., :1]
    u = quat_wxyz[..., 1:]
    # v' = v + 2w (u x v) + 2 u x (u x v), for a unit quaternion
    t = 2.0 * np.cross(u, vec)
    return vec + w * t + np.cross(u, t)


def quat_rotate_inverse(quat_wxyz: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """R(q)^T v: a world-frame vector expressed in the body frame."""
    w = quat_wxyz[..., :1]
    u = -quat_wxyz[..., 1:]
    t = 2.0 * np.cross(u, vec)
    return vec + w * t + np.cross(u, t)


def yaw_of(quat_wxyz: np.ndarray) -> np.ndarray:
    """Heading angle (rad) of the body x axis projected on the world xy plane."""
    w, x, y, z = (quat_wxyz[..., i] for i in range(4))
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def projected_gravity(quat_wxyz: np.ndarray) -> np.ndarray:
    """Unit gravity direction (0, 0, -1) in the body frame."""
    down = np.zeros(quat_wxyz.shape[:-1] + (3,))
    down[..., 2] = -1.0
    return quat_rotate_inverse(quat_wxyz, down)


def normalize(quat_wxyz: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(quat_wxyz, axis=-1, keepdims=True)
    if np.any(norm < 1e-9):
        raise ValueError("a quaternion has (near) zero norm")
    return quat_wxyz / norm


def heading_yaw(quat_wxyz: np.ndarray) -> np.ndarray:
    """Heading used for yaw-aligned frames (heightmaps, goal_b, velocity commands), shared with the trainer.

    atan2 of the world-xy projection of (body x + body z): equals yaw_of when standing (body z vertical adds
    nothing to xy) and stays continuous through a nose-down handstand, where the body x projection vanishes and
    yaw_of degenerates (body z then points the way the back faces).
    """
    ex = np.zeros(quat_wxyz.shape[:-1] + (3,))
    ex[..., 0] = 1.0
    ez = np.zeros_like(ex)
    ez[..., 2] = 1.0
    direction = quat_rotate(quat_wxyz, ex) + quat_rotate(quat_wxyz, ez)
    return np.arctan2(direction[..., 1], direction[..., 0])
