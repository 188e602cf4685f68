"""Vectorised quaternion helpers, MuJoCo order (w, x, y, z), over any leading batch shape."""

from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (np.cross costs ~10x more on small arrays: it moves axes on every call)."""
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape, dtype=np.result_type(a, b, np.float64))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _rotate(w: np.ndarray, u: np.ndarray, vec: np.ndarray) -> np.ndarray:
    # v' = v + 2w (u x v) + 2 u x (u x v), for a unit quaternion (w, u)
    t = 2.0 * cross(u, vec)
    return vec + w * t + cross(u, t)


def quat_rotate(quat_wxyz: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """R(q) v: a body-frame vector expressed in the world frame."""
    return _rotate(quat_wxyz[..., :1], quat_wxyz[..., 1:], vec)


def quat_rotate_inverse(quat_wxyz: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """R(q)^T v: a world-frame vector expressed in the body frame."""
    return _rotate(quat_wxyz[..., :1], -quat_wxyz[..., 1:], vec)


def quat_multiply(a_wxyz: np.ndarray, b_wxyz: np.ndarray) -> np.ndarray:
    """Hamilton product a * b (rotation b, then a)."""
    wa, va = a_wxyz[..., :1], a_wxyz[..., 1:]
    wb, vb = b_wxyz[..., :1], b_wxyz[..., 1:]
    w = wa * wb - np.sum(va * vb, axis=-1, keepdims=True)
    return np.concatenate([w, wa * vb + wb * va + cross(va, vb)], axis=-1)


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
