"""Robot-centred, yaw-aligned heightmaps sampled from a terrain's own HeightField (pure numpy, batched).

A GridSpec is a rows x cols grid of points, spacing resolution_m, centred on an anchor (the base for the body grid,
the stance foot for the foot grid) plus (offset_x_m, offset_y_m) in the anchor's yaw frame. Point (i, j) has local
coordinates x = offset_x + (i - (rows-1)/2) res (forward), y = offset_y + (j - (cols-1)/2) res (left) and flat index
i * cols + j (row-major, x along rows): index 0 is the rear-right corner. Only the yaw of the base turns the grid
(IsaacLab's yaw-only ray caster), so the points stay horizontal when the body pitches or rolls. The yaw to pass is
jumper_sim.rotations.heading_yaw(base_quat_wxyz), the one heading the trainer, sim_node and controller share (it
stays defined in the nose-down handstand, where the body x axis points down).

Heights come from HeightField.sample, the same triangulated surface MuJoCo collides with, so they equal mj_ray
straight down. Values passed between packages are terrain height minus base height (m, negative below the robot):
`sample_grid_relative`.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from typing import Any

import numpy as np

from jumper_sim.config import ConfigError, from_mapping
from jumper_sim.terrain import HeightField, config_path, load_yaml_section


_POINTS_PER_PASS = 4096


@dataclasses.dataclass(frozen=True)
class GridSpec:
    """Same fields and meaning as jumper_policy.contract.GridSpec (jumper_sim may not import jumper_policy)."""

    rows: int
    cols: int
    resolution_m: float
    offset_x_m: float = 0.0
    offset_y_m: float = 0.0

    def __post_init__(self) -> None:
        for key in ("rows", "cols"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ConfigError(f"{key}: {value!r} must be a positive integer")
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0.0):
            raise ConfigError(f"resolution_m: {self.resolution_m!r} must be > 0")
        for key in ("offset_x_m", "offset_y_m"):
            if not math.isfinite(getattr(self, key)):
                raise ConfigError(f"{key}: {getattr(self, key)!r} must be finite")

    @property
    def n_points(self) -> int:
        return int(self.rows) * int(self.cols)

    def local_points_xy(self) -> np.ndarray:
        """(rows*cols, 2) points in the anchor's yaw frame, in flat-index order."""
        x = self.offset_x_m + (np.arange(self.rows) - (self.rows - 1) / 2.0) * self.resolution_m
        y = self.offset_y_m + (np.arange(self.cols) - (self.cols - 1) / 2.0) * self.resolution_m
        xx, yy = np.meshgrid(x, y, indexing="ij")  # ij: the row index i walks x, so flat index = i*cols + j
        return np.stack([xx.reshape(-1), yy.reshape(-1)], axis=-1)


@dataclasses.dataclass(frozen=True)
class HeightmapConfig:
    """The two grids of the observation (config/terrain.yaml, section `heightmaps`)."""

    body: GridSpec = GridSpec(rows=17, cols=11, resolution_m=0.1)
    foot: GridSpec = GridSpec(rows=9, cols=9, resolution_m=0.05)


def load_heightmap_config(path: str | pathlib.Path | None = None) -> HeightmapConfig:
    """HeightmapConfig from the `heightmaps` section of `path` (default config/terrain.yaml)."""
    data = load_yaml_section(path, "heightmaps")
    try:
        return from_mapping(HeightmapConfig, data)
    except ConfigError as exc:
        raise ConfigError(f"{path or config_path()}: heightmaps.{exc}") from None


def as_grid_spec(spec: Any) -> GridSpec:
    """This module's GridSpec from any object with its five fields (e.g. jumper_policy.contract.GridSpec, which
    travels in the policy's ONNX metadata)."""
    if isinstance(spec, GridSpec):
        return spec
    try:
        return GridSpec(int(spec.rows), int(spec.cols), float(spec.resolution_m), float(spec.offset_x_m),
                        float(spec.offset_y_m))
    except AttributeError as exc:
        raise TypeError(f"a grid spec needs rows, cols, resolution_m, offset_x_m, offset_y_m: {exc}") from None


def _check_batch(centre_xy: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    centre = np.asarray(centre_xy, dtype=np.float64)
    yaw = np.asarray(yaw, dtype=np.float64)
    if centre.ndim != 2 or centre.shape[1] != 2:
        raise ValueError(f"centre_xy must be (N, 2), got shape {centre.shape}")
    if yaw.shape != (centre.shape[0],):
        raise ValueError(f"yaw must be (N,) = ({centre.shape[0]},), got shape {yaw.shape}")
    return centre, yaw


def _grid_xy(centre_xy: np.ndarray, yaw: np.ndarray, spec: GridSpec,
             local: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    centre, yaw = _check_batch(centre_xy, yaw)
    local = spec.local_points_xy() if local is None else local  # (P, 2)
    cos, sin = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    x = centre[:, 0:1] + cos * local[None, :, 0] - sin * local[None, :, 1]
    y = centre[:, 1:2] + sin * local[None, :, 0] + cos * local[None, :, 1]
    return x, y


def grid_points_world(centre_xy: np.ndarray, yaw: np.ndarray, spec: Any) -> np.ndarray:
    """World xy (N, rows*cols, 2) of the grid points for anchors centre_xy (N, 2) with headings yaw (N,)."""
    return np.stack(_grid_xy(centre_xy, yaw, as_grid_spec(spec)), axis=-1)


def sample_grid(height_field: HeightField, centre_xy: np.ndarray, yaw: np.ndarray, spec: Any) -> np.ndarray:
    """World terrain heights (N, rows*cols) float64 under the grid points."""
    spec = as_grid_spec(spec)
    centre, yaw = _check_batch(centre_xy, yaw)
    out = np.empty((centre.shape[0], spec.n_points), dtype=np.float64)
    # a few thousand points per pass keep the temporaries in cache (bench/bench_heightmap.py: ~2x faster)
    envs = max(1, _POINTS_PER_PASS // spec.n_points)
    local = spec.local_points_xy()
    for start in range(0, centre.shape[0], envs):
        stop = start + envs
        out[start:stop] = height_field.sample_xy(*_grid_xy(centre[start:stop], yaw[start:stop], spec, local))
    return out


def sample_grid_relative(height_field: HeightField, centre_xy: np.ndarray, yaw: np.ndarray, base_z: np.ndarray,
                         spec: Any) -> np.ndarray:
    """Terrain height minus base height (N, rows*cols) float32: the value heightmap messages and observations carry.

    For the body grid centre_xy is the base xy; for the foot grid it is the stance foot's xy, with the base yaw and
    base z in both cases."""
    base_z = np.asarray(base_z, dtype=np.float64)
    heights = sample_grid(height_field, centre_xy, yaw, spec)
    if base_z.shape != (heights.shape[0],):
        raise ValueError(f"base_z must be (N,) = ({heights.shape[0]},), got shape {base_z.shape}")
    return (heights - base_z[:, None]).astype(np.float32)
