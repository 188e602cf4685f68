"""Terrains of the JumpER paper as MuJoCo height fields: pure numpy, seeded, deterministic, ten difficulty levels.

A terrain is a `HeightField` (a regular grid of heights in MuJoCo's hfield order) plus the data a task needs: where
the robot starts, the goal region on the far side, and the features the curriculum promises (gap width, stone size,
stair height, ...). `make_terrain` builds one tile; `make_playground` tiles a grid of them (IsaacLab layout:
rows = difficulty levels along world x, columns = kinds along world y) into one HeightField for batched training.

Every tile is a straight track along +x (size cfg.tile_size_x_m x cfg.tile_size_y_m, default 8 m x 8 m as IsaacLab):
a flat start platform at height 0 (robot spawns at its centre, facing +x), the feature zone, and a flat goal strip
of length cfg.goal_length_m at the far end (the goal region spans the full tile width: the paper rewards reaching the
terrain bound). Consecutive levels of one kind therefore continue each other along +x in the playground.

Kinds (paper Tables III-IV, Sec. V):
  T1_balancing, T2_hopping   flat.
  T3_rough      IsaacLab random-uniform: heights drawn from {0, step, ..., K*step} on a lattice of cell_m spacing,
                K = round(amplitude / step); linear between lattice points along MuJoCo's own triangulation.
  T4_slope      a ridge: ramp up at `slope` (rise/run) then down again, after a 2.0 m platform.
  T4_stairs     straight stairs up then down (a stair hill) with tread 0.3 m, after a 3.0 m platform.
                The paper's "T4 slope and stairs" task is the two sub-kinds together.
  T5_gap        gaps of width `gap_m` into a pit (pit_depth_m deep, or gap.pit_depth_m's ramp) separated by
                landings of landing_m.
  T6_stones     square stones (stone_size_m, flat tops at 0) on a pit (pit_depth_m deep, or stones.pit_depth_m's
                ramp), stone_gap_m apart in x and y; each column
                of stones has a seeded random y phase, so the stones are not aligned from column to column. The
                paper's Table IV "Gap" column (10/35/60 cm) is read as the entry gap between the start platform and
                the first stone column: the paper's level-5 figure quotes jumps "from 15 cm to 35 cm", which are the
                level-5 stone gap and Gap values. The same 10/35/60 cm ramp is the T5 gap width.

Levels: each parameter is a ramp of (level, value) anchors, interpolated linearly between anchors. Most have the
level-0 and level-9 values only; the paper's Table IV also fixes level 5 (stone size 50/25/12.5 cm is geometric,
not linear), so those ramps carry a level-5 anchor and hold the table exactly at levels 0, 5 and 9.

Discretisation: heights live on a grid of cfg.resolution_m (default 0.025 m, so a 12.5 cm stone is 5 cells). Every
length is rounded to whole cells. MuJoCo triangulates the grid, so a vertical wall becomes a slope one cell wide;
widths are measured between the last samples at the top surface: a gap or stone gap of w spans w/res cells from the
last sample of one top to the first of the next, and a stone of size s has s/res cells of flat top (s/res + 1
samples). `Terrain.features` holds the realised (rounded) values.

Seeds: T3_rough and T6_stones are random; the other kinds do not depend on the seed. The random stream of a tile is
seeded by (seed, kind, level), so the tiles of one playground differ from each other.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import types
from typing import Any, Mapping, Sequence

import numpy as np

from jumper_sim.config import ConfigError, from_mapping
from jumper_sim.terrain_geoms import COLLISION_MODES, check_collision_mode

N_LEVELS = 10
LEVELS = tuple(range(N_LEVELS))
KINDS = ("T1_balancing", "T2_hopping", "T3_rough", "T4_slope", "T4_stairs", "T5_gap", "T6_stones")
RANDOM_KINDS = ("T3_rough", "T6_stones")

# A per-level parameter: ((level, value), ...) anchors, increasing levels, first 0 and last 9.
Ramp = tuple[tuple[int, float], ...]


# ------------------------------------------------------------------------------------------------- height field


@dataclasses.dataclass(frozen=True)
class HFieldParams:
    """What an MjSpec/MJCF hfield asset and its geom need to reproduce a HeightField exactly.

    size: MuJoCo's (radius_x, radius_y, elevation_z, base_z): half extents of the grid, the elevation range
    (max - min height; 1 mm when the field is flat, since MuJoCo requires it > 0) and the depth of the solid base
    below the lowest point. data: (nrow*ncol,) float32 normalised to [0, 1], row-major, row 0 at the lowest y: the
    order of MjSpec hfield `userdata` and of MjModel.hfield_data. (The XML `elevation` attribute lists the top row
    first: flip rows if you write XML.) geom_pos: where the hfield geom goes: grid centre in xy, lowest height in z.
    World height of sample (r, c) = geom_pos[2] + data[r*ncol + c] * size[2].
    """

    nrow: int
    ncol: int
    size: tuple[float, float, float, float]
    data: np.ndarray
    geom_pos: tuple[float, float, float]


_CHUNK = 4096  # points per vectorised pass of HeightField.sample_xy (bench/bench_heightmap.py)


def _interp_triangles(heights: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Height of the triangulated grid `heights` (rows = v, cols = u) at fractional sample coordinates (u, v).

    MuJoCo splits every cell (c, r) along the diagonal from (c, r) to (c+1, r+1) (engine_ray.c mj_rayHfield and the
    prisms of engine_collision_convex.c mjc_ConvexHField): the triangle below the diagonal (fx >= fy) has the third
    corner (c+1, r), the one above has (c, r+1); the surface is planar on each. Coordinates are clamped to the grid.
    """
    n_rows, n_cols = heights.shape
    u = np.clip(u, 0.0, n_cols - 1)
    v = np.clip(v, 0.0, n_rows - 1)
    c = np.minimum(u.astype(np.intp), n_cols - 2)  # u >= 0: truncation is floor
    r = np.minimum(v.astype(np.intp), n_rows - 2)
    fx = u - c
    fy = v - r
    flat = heights.reshape(-1)
    i00 = r * n_cols + c
    h00 = flat[i00].astype(np.float64)
    h11 = flat[i00 + (n_cols + 1)]
    # the third corner: (c+1, r) below the diagonal (fx >= fy), (c, r+1) above it
    h_third = flat[i00 + np.where(fx >= fy, 1, n_cols)]
    # barycentric: below (1-fx) h00 + (fx-fy) h10 + fy h11; above (1-fy) h00 + (fy-fx) h01 + fx h11
    return h00 + np.abs(fx - fy) * (h_third - h00) + np.minimum(fx, fy) * (h11 - h00)


@dataclasses.dataclass(frozen=True)
class HeightField:
    """Terrain heights on a regular grid, in MuJoCo hfield order.

    heights_m[r, c] is the height of world point origin_xy_m + (c, r) * resolution_m: row = y index, column = x
    index. `sample` interpolates exactly as MuJoCo's hfield surface does (planar triangles, see _interp_triangles),
    so it equals what mj_ray and hfield collisions see. Points outside the grid take the height of the nearest edge.

    collision: how model.build_model makes it collide (TerrainConfig.collision): "hfield" = one MuJoCo hfield,
    "boxes" = boxes where the surface is made of flat pieces, hfields elsewhere (jumper_sim/terrain_geoms.py). It
    rides on the field because the trainer hands build_model only the playground's HeightField.
    """

    heights_m: np.ndarray
    resolution_m: float
    origin_xy_m: tuple[float, float]
    collision: str = "hfield"

    def __post_init__(self) -> None:
        heights = np.array(self.heights_m, dtype=np.float32, copy=True)
        if heights.ndim != 2 or heights.shape[0] < 2 or heights.shape[1] < 2:
            raise ValueError(f"heights_m must be 2-D with at least 2 x 2 samples, got shape {heights.shape}")
        if not np.all(np.isfinite(heights)):
            raise ValueError("heights_m holds NaN or Inf")
        if not (math.isfinite(self.resolution_m) and self.resolution_m > 0.0):
            raise ValueError(f"resolution_m must be > 0, got {self.resolution_m!r}")
        if len(self.origin_xy_m) != 2 or not all(math.isfinite(v) for v in self.origin_xy_m):
            raise ValueError(f"origin_xy_m must be two finite numbers, got {self.origin_xy_m!r}")
        check_collision_mode(self.collision)
        heights.setflags(write=False)
        object.__setattr__(self, "heights_m", heights)
        object.__setattr__(self, "resolution_m", float(self.resolution_m))
        object.__setattr__(self, "origin_xy_m", (float(self.origin_xy_m[0]), float(self.origin_xy_m[1])))

    @property
    def n_rows_y(self) -> int:
        return int(self.heights_m.shape[0])

    @property
    def n_cols_x(self) -> int:
        return int(self.heights_m.shape[1])

    @property
    def size_xy_m(self) -> tuple[float, float]:
        """Extent of the grid, first to last sample."""
        return ((self.n_cols_x - 1) * self.resolution_m, (self.n_rows_y - 1) * self.resolution_m)

    @property
    def bounds_xy_m(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of the grid."""
        x0, y0 = self.origin_xy_m
        sx, sy = self.size_xy_m
        return (x0, y0, x0 + sx, y0 + sy)

    def sample(self, xy_world: np.ndarray) -> np.ndarray:
        """Terrain height (m, float64) at world points xy_world (..., 2) -> (...)."""
        xy = np.asarray(xy_world, dtype=np.float64)
        if xy.shape[-1:] != (2,):
            raise ValueError(f"xy_world must have a last axis of 2, got shape {xy.shape}")
        return self.sample_xy(xy[..., 0], xy[..., 1])

    def sample_xy(self, x_world: np.ndarray, y_world: np.ndarray) -> np.ndarray:
        """`sample` with x and y as separate arrays of one shape (saves stacking them)."""
        x = np.asarray(x_world, dtype=np.float64)
        y = np.asarray(y_world, dtype=np.float64)
        if x.shape != y.shape:
            raise ValueError(f"x_world and y_world must have one shape, got {x.shape} and {y.shape}")
        u = ((x - self.origin_xy_m[0]) * (1.0 / self.resolution_m)).reshape(-1)
        v = ((y - self.origin_xy_m[1]) * (1.0 / self.resolution_m)).reshape(-1)
        out = np.empty(u.shape, dtype=np.float64)
        # cache-sized chunks: the ~15 temporaries of a chunk stay in L2, twice as fast as one pass over 100k points
        for start in range(0, u.size, _CHUNK):
            stop = start + _CHUNK
            out[start:stop] = _interp_triangles(self.heights_m, u[start:stop], v[start:stop])
        return out.reshape(x.shape)

    def contains(self, xy_world: np.ndarray) -> np.ndarray:
        """Whether points (..., 2) lie on the grid (outside it, `sample` extends the edge)."""
        xy = np.asarray(xy_world, dtype=np.float64)
        x0, y0, x1, y1 = self.bounds_xy_m
        return (xy[..., 0] >= x0) & (xy[..., 0] <= x1) & (xy[..., 1] >= y0) & (xy[..., 1] <= y1)

    def edge_distance(self, xy_world: np.ndarray) -> np.ndarray:
        """Distance (m) from points (..., 2) to the nearest edge of the grid: positive on it, negative outside
        (`contains` is edge_distance >= 0)."""
        xy = np.asarray(xy_world, dtype=np.float64)
        x0, y0, x1, y1 = self.bounds_xy_m
        return np.minimum(np.minimum(xy[..., 0] - x0, x1 - xy[..., 0]), np.minimum(xy[..., 1] - y0, y1 - xy[..., 1]))

    def to_mjcf_params(self, base_depth_m: float = 0.1) -> HFieldParams:
        """The hfield asset (nrow, ncol, size, normalised data) and geom position that reproduce this field."""
        if not base_depth_m > 0.0:
            raise ValueError(f"base_depth_m must be > 0, got {base_depth_m!r}")
        h = self.heights_m.astype(np.float64)
        low, high = float(h.min()), float(h.max())
        span = high - low
        # MuJoCo rejects a zero elevation range; a flat field keeps data 0, so any positive range is exact.
        elevation = span if span > 0.0 else 1e-3
        data = ((h - low) / span if span > 0.0 else np.zeros_like(h)).astype(np.float32).reshape(-1)
        sx, sy = self.size_xy_m
        x0, y0 = self.origin_xy_m
        return HFieldParams(
            nrow=self.n_rows_y,
            ncol=self.n_cols_x,
            size=(sx / 2.0, sy / 2.0, elevation, float(base_depth_m)),
            data=data,
            geom_pos=(x0 + sx / 2.0, y0 + sy / 2.0, low),
        )


def add_hfield_to_spec(spec: Any, height_field: HeightField, name: str = "terrain", base_depth_m: float = 0.1) -> Any:
    """Add `height_field` to a mujoco.MjSpec as hfield asset `name` plus a world geom `name`; returns the geom
    (MjsGeom) so the caller sets friction, contype/conaffinity, material and so on."""
    import mujoco

    params = height_field.to_mjcf_params(base_depth_m)
    spec.add_hfield(name=name, size=list(params.size), nrow=params.nrow, ncol=params.ncol,
                    userdata=params.data.tolist())
    return spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=name,
                                   pos=list(params.geom_pos))


# ------------------------------------------------------------------------------------------------------ config


def _check_ramp(ramp: Ramp, key: str, low: float = 0.0, high: float = math.inf) -> None:
    levels = [level for level, _ in ramp]
    if not ramp or levels[0] != 0 or levels[-1] != N_LEVELS - 1 or any(b <= a for a, b in zip(levels, levels[1:])):
        raise ConfigError(f"{key}: anchors must be [level, value] pairs with increasing levels from 0 to "
                          f"{N_LEVELS - 1}, got {[list(a) for a in ramp]}")
    for level, value in ramp:
        if not (low <= value <= high and math.isfinite(value)):
            raise ConfigError(f"{key}: value {value} at level {level} must be in [{low}, {high}]")


def level_value(ramp: Ramp, level: int) -> float:
    """The ramp's value at `level`: linear between its anchors."""
    levels, values = zip(*ramp)
    return float(np.interp(level, levels, values))


def _positive(value: float, key: str) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise ConfigError(f"{key}: {value} must be > 0")


@dataclasses.dataclass(frozen=True)
class FlatConfig:
    """T1_balancing and T2_hopping."""

    start_platform_m: float = 2.0

    def __post_init__(self) -> None:
        _positive(self.start_platform_m, "start_platform_m")


@dataclasses.dataclass(frozen=True)
class RoughConfig:
    """T3_rough: amplitude = peak-to-peak noise height, rounded to whole steps; cell_m = noise lattice spacing
    (IsaacLab's horizontal scale, 0.1 m), a whole number of grid cells."""

    amplitude_m: Ramp = ((0, 0.02), (9, 0.10))
    step_m: float = 0.02
    cell_m: float = 0.1
    start_platform_m: float = 2.0

    def __post_init__(self) -> None:
        _check_ramp(self.amplitude_m, "amplitude_m", high=1.0)
        _positive(self.step_m, "step_m")
        _positive(self.cell_m, "cell_m")
        _positive(self.start_platform_m, "start_platform_m")


@dataclasses.dataclass(frozen=True)
class SlopeConfig:
    """T4_slope: slope as rise over run."""

    slope: Ramp = ((0, 0.0), (9, 0.2))
    start_platform_m: float = 2.0

    def __post_init__(self) -> None:
        _check_ramp(self.slope, "slope", high=2.0)
        _positive(self.start_platform_m, "start_platform_m")


@dataclasses.dataclass(frozen=True)
class StairsConfig:
    """T4_stairs."""

    step_height_m: Ramp = ((0, 0.05), (9, 0.20))
    tread_m: float = 0.3
    start_platform_m: float = 3.0

    def __post_init__(self) -> None:
        _check_ramp(self.step_height_m, "step_height_m", high=1.0)
        _positive(self.tread_m, "tread_m")
        _positive(self.start_platform_m, "start_platform_m")


@dataclasses.dataclass(frozen=True)
class GapConfig:
    """T5_gap: gap width (paper Table IV's Gap column, 10/35/60 cm at levels 0/5/9) and the landings between gaps."""

    gap_m: Ramp = ((0, 0.10), (5, 0.35), (9, 0.60))
    landing_m: float = 1.0
    start_platform_m: float = 2.0
    # None: the terrain's pit_depth_m at every level. A ramp makes the easy levels trenches a missed foot can hop
    # out of (e.g. 5 cm deep at level 0) and the harder ones pits
    pit_depth_m: Ramp | None = None

    def __post_init__(self) -> None:
        _check_ramp(self.gap_m, "gap_m", high=4.0)
        if self.pit_depth_m is not None:
            _check_ramp(self.pit_depth_m, "pit_depth_m", low=0.01, high=10.0)
        _positive(self.landing_m, "landing_m")
        _positive(self.start_platform_m, "start_platform_m")


@dataclasses.dataclass(frozen=True)
class StonesConfig:
    """T6_stones: paper Table IV (levels 0/5/9): stone 50/25/12.5 cm, stone gap 5/15/25 cm, entry gap 10/35/60 cm."""

    stone_size_m: Ramp = ((0, 0.50), (5, 0.25), (9, 0.125))
    stone_gap_m: Ramp = ((0, 0.05), (5, 0.15), (9, 0.25))
    entry_gap_m: Ramp = ((0, 0.10), (5, 0.35), (9, 0.60))
    start_platform_m: float = 2.0
    # None: the terrain's pit_depth_m at every level. A ramp, as gap.pit_depth_m, puts the easy levels' stones on
    # a shallow floor (a missed foot stands on it) and the harder ones over a pit
    pit_depth_m: Ramp | None = None

    def __post_init__(self) -> None:
        _check_ramp(self.stone_size_m, "stone_size_m", high=4.0)
        _check_ramp(self.stone_gap_m, "stone_gap_m", high=4.0)
        _check_ramp(self.entry_gap_m, "entry_gap_m", high=4.0)
        if self.pit_depth_m is not None:
            _check_ramp(self.pit_depth_m, "pit_depth_m", low=0.01, high=10.0)
        _positive(self.start_platform_m, "start_platform_m")


def _is_multiple(value: float, unit: float) -> bool:
    return abs(value / unit - round(value / unit)) < 1e-6


@dataclasses.dataclass(frozen=True)
class TerrainConfig:
    """All terrain parameters (config/terrain.yaml, section `terrain`). Lengths in metres.

    resolution_m 0.025: 12.5 cm stones get 5 cells of flat top (bench/bench_heightmap.py measures the mj_step cost).
    pit_depth_m: depth of gaps and of the pit under stepping stones, deep enough that a fall ends the episode.
    base_depth_m: thickness of MuJoCo's solid hfield base below the lowest point.
    border_m: flat ground (height 0, the tiles' start level) around a playground, as IsaacLab's border_width: a
    robot that leaves the outer tiles stands on something instead of meeting the field's edge. 0 = none; it does
    not move the tiles (the field's corner moves to (-border_m, -border_m)). make_terrain's single tiles have none.
    collision: "hfield" (one MuJoCo hfield) or "boxes" (boxes for the flat pieces of stairs, slopes, gaps and
    stones, hfields only for rough ground: few contacts, bench/bench_terrain_geoms.py); carried by the HeightField.
    boxes by default, as the trainer's terrain stages: feet on a flat hfield sink less than on a plane or a box
    (config/terrain.yaml says what that did to the plane-trained stage-1 policy).
    """

    resolution_m: float = 0.025
    tile_size_x_m: float = 8.0
    tile_size_y_m: float = 8.0
    goal_length_m: float = 1.0
    pit_depth_m: float = 1.0
    base_depth_m: float = 0.1
    border_m: float = 0.0
    collision: str = "boxes"
    flat: FlatConfig = FlatConfig()
    rough: RoughConfig = RoughConfig()
    slope: SlopeConfig = SlopeConfig()
    stairs: StairsConfig = StairsConfig()
    gap: GapConfig = GapConfig()
    stones: StonesConfig = StonesConfig()

    def __post_init__(self) -> None:
        _positive(self.resolution_m, "resolution_m")
        if self.collision not in COLLISION_MODES:
            raise ConfigError(f"collision: {self.collision!r} is not allowed; allowed: {', '.join(COLLISION_MODES)}")
        for key in ("tile_size_x_m", "tile_size_y_m", "goal_length_m", "pit_depth_m", "base_depth_m"):
            _positive(getattr(self, key), key)
        if not (math.isfinite(self.border_m) and self.border_m >= 0.0):
            raise ConfigError(f"border_m: {self.border_m!r} must be >= 0")
        for key in ("tile_size_x_m", "tile_size_y_m", "border_m"):
            if not _is_multiple(getattr(self, key), self.resolution_m):
                raise ConfigError(f"{key}: {getattr(self, key)} must be a whole number of resolution_m "
                                  f"({self.resolution_m})")
        if not _is_multiple(self.rough.cell_m, self.resolution_m):
            raise ConfigError(f"rough.cell_m: {self.rough.cell_m} must be a whole number of resolution_m "
                              f"({self.resolution_m})")
        for name in ("flat", "rough", "slope", "stairs", "gap", "stones"):
            platform = getattr(self, name).start_platform_m
            if platform + self.goal_length_m >= self.tile_size_x_m:
                raise ConfigError(f"{name}.start_platform_m: {platform} + goal_length_m {self.goal_length_m} "
                                  f"leaves no room in tile_size_x_m {self.tile_size_x_m}")


def config_path() -> pathlib.Path:
    """config/terrain.yaml in the repository, else share/jumper_sim/config/terrain.yaml of the installed package."""
    repo_file = pathlib.Path(__file__).resolve().parents[2] / "config" / "terrain.yaml"
    if repo_file.is_file():
        return repo_file
    try:
        from ament_index_python.packages import get_package_share_directory

        share_file = pathlib.Path(get_package_share_directory("jumper_sim")) / "config" / "terrain.yaml"
    except (ImportError, LookupError) as exc:
        raise FileNotFoundError(f"terrain.yaml not found at {repo_file} and jumper_sim is not installed") from exc
    if not share_file.is_file():
        raise FileNotFoundError(f"terrain.yaml not found at {repo_file} nor at {share_file}")
    return share_file


# Course files by curriculum stage, beside terrain.yaml: the geometry a stage's policies trained on where it is not
# terrain.yaml's (stage 3: 4 m start platforms on 10 m tiles, config/train/stage3.yaml says why).
COURSE_FILES = {3: "terrain_stage3.yaml"}


def course_config_path(stage: int) -> pathlib.Path:
    """The terrain file for a stage's policies: COURSE_FILES[stage] next to terrain.yaml, else terrain.yaml."""
    default = config_path()
    return default.parent / COURSE_FILES[stage] if stage in COURSE_FILES else default


def load_yaml_section(path: str | pathlib.Path | None, section: str) -> Mapping[str, Any]:
    """One top-level section of a YAML file (default config/terrain.yaml); an unknown section is an error."""
    import yaml

    path = config_path() if path is None else pathlib.Path(path)
    with path.open() as stream:
        data = yaml.safe_load(stream) or {}
    if not isinstance(data, Mapping) or section not in data:
        sections = ", ".join(map(str, data)) if isinstance(data, Mapping) else "none"
        raise ConfigError(f"{path}: no section {section!r}; sections: {sections}")
    return data[section]


def load_terrain_config(path: str | pathlib.Path | None = None) -> TerrainConfig:
    """TerrainConfig from the `terrain` section of `path` (default config/terrain.yaml); unknown keys are errors."""
    data = load_yaml_section(path, "terrain")
    try:
        return from_mapping(TerrainConfig, data)
    except ConfigError as exc:
        raise ConfigError(f"{path or config_path()}: terrain.{exc}") from None


# ------------------------------------------------------------------------------------------------------- tiles


@dataclasses.dataclass(frozen=True)
class GoalRegion:
    """An axis-aligned goal rectangle in world coordinates."""

    centre_xy_m: tuple[float, float]
    half_extents_xy_m: tuple[float, float]

    def contains(self, xy_world: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy_world, dtype=np.float64)
        return ((np.abs(xy[..., 0] - self.centre_xy_m[0]) <= self.half_extents_xy_m[0])
                & (np.abs(xy[..., 1] - self.centre_xy_m[1]) <= self.half_extents_xy_m[1]))


@dataclasses.dataclass(frozen=True)
class Tile:
    """One terrain tile placed in the world: its corner, the spawn point, the goal and the realised features.

    corner_xy_m: world xy of the tile's (x_min, y_min) corner; the track runs along +x. start_xy_m: spawn point (the
    centre of the start platform, height 0, facing +x). features: realised parameter values (rounded to the grid),
    e.g. gap_m, stone_size_m, step_height_m, slope, amplitude_m; lengths measured as the module docstring says.
    """

    kind: str
    level: int
    corner_xy_m: tuple[float, float]
    size_xy_m: tuple[float, float]
    start_xy_m: tuple[float, float]
    goal: GoalRegion
    features: Mapping[str, float]


@dataclasses.dataclass(frozen=True)
class Terrain:
    """One tile as its own HeightField. The tile is placed so that the spawn point is the world origin."""

    kind: str
    level: int
    seed: int
    height_field: HeightField
    tile: Tile

    @property
    def start_xy_m(self) -> tuple[float, float]:
        return self.tile.start_xy_m

    @property
    def start_z_m(self) -> float:
        return float(self.height_field.sample(np.asarray(self.tile.start_xy_m)))

    @property
    def goal(self) -> GoalRegion:
        return self.tile.goal

    @property
    def features(self) -> Mapping[str, float]:
        return self.tile.features


def check_kind(kind: str) -> int:
    """Index of `kind` in KINDS; a clear error naming the allowed kinds otherwise."""
    if kind not in KINDS:
        raise ValueError(f"unknown terrain kind {kind!r}; allowed: {', '.join(KINDS)}")
    return KINDS.index(kind)


def check_level(level: int) -> int:
    if isinstance(level, bool) or not isinstance(level, (int, np.integer)) or not 0 <= level < N_LEVELS:
        raise ValueError(f"terrain level {level!r} is not allowed; allowed: integers 0..{N_LEVELS - 1}")
    return int(level)


@dataclasses.dataclass
class _Block:
    """A tile's owned samples (ny, nx) (x from 0 to size - res), its start platform length and features."""

    heights: np.ndarray
    start_platform_m: float
    features: dict[str, float]


def _cells(length_m: float, res: float) -> int:
    return int(round(length_m / res))


def _build_block(kind: str, level: int, seed: int, cfg: TerrainConfig) -> _Block:
    res = cfg.resolution_m
    nx, ny = _cells(cfg.tile_size_x_m, res), _cells(cfg.tile_size_y_m, res)
    goal_cells = _cells(cfg.goal_length_m, res)
    heights = np.zeros((ny, nx), dtype=np.float64)
    # one random stream per (seed, kind, level): playground tiles differ, and a tile does not depend on its neighbours
    rng = np.random.default_rng(np.random.SeedSequence([int(seed) & 0xFFFFFFFF, KINDS.index(kind), level]))
    j = np.arange(nx)

    if kind in ("T1_balancing", "T2_hopping"):
        return _Block(heights, cfg.flat.start_platform_m, {})

    if kind == "T3_rough":
        rc = cfg.rough
        platform = _cells(rc.start_platform_m, res)
        k_steps = max(1, int(round(level_value(rc.amplitude_m, level) / rc.step_m)))
        cell = _cells(rc.cell_m, res)
        n_lx, n_ly = -(-nx // cell) + 1, -(-ny // cell) + 1
        lattice = rc.step_m * rng.integers(0, k_steps + 1, size=(n_ly, n_lx)).astype(np.float64)
        # lattice points on the start platform stay at 0: the noise starts within one lattice cell after it
        lattice[:, np.arange(n_lx) * cell <= platform] = 0.0
        uu, vv = np.meshgrid(j / cell, np.arange(ny) / cell)
        heights = _interp_triangles(lattice, uu, vv)
        return _Block(heights, rc.start_platform_m, {
            "amplitude_m": k_steps * rc.step_m, "step_m": rc.step_m, "cell_m": cell * res,
            "start_platform_m": platform * res})

    if kind == "T4_slope":
        sc = cfg.slope
        platform = _cells(sc.start_platform_m, res)
        zone = nx - platform - goal_cells
        slope = level_value(sc.slope, level)
        rel = j - platform
        dist = np.clip(np.minimum(rel, zone - rel), 0, None)
        heights[:] = slope * res * dist
        return _Block(heights, sc.start_platform_m, {
            "slope": slope, "ramp_length_m": zone * res / 2.0, "peak_height_m": slope * res * zone / 2.0,
            "start_platform_m": platform * res})

    if kind == "T4_stairs":
        st = cfg.stairs
        platform = _cells(st.start_platform_m, res)
        zone = nx - platform - goal_cells
        tread = _cells(st.tread_m, res)
        n_steps = zone // (2 * tread)
        if n_steps < 1:
            raise ConfigError(f"stairs: tread_m {st.tread_m} does not fit twice in the {zone * res} m feature zone")
        step = level_value(st.step_height_m, level)
        landing = zone - (2 * n_steps - 1) * tread
        rel = j - platform
        up = (rel >= 0) & (rel < n_steps * tread)
        top = (rel >= n_steps * tread) & (rel < n_steps * tread + landing)
        down = (rel >= n_steps * tread + landing) & (rel < zone)
        index = np.zeros(nx, dtype=np.int64)
        index[up] = rel[up] // tread + 1
        index[top] = n_steps
        index[down] = n_steps - 1 - (rel[down] - n_steps * tread - landing) // tread
        heights[:] = step * index
        return _Block(heights, st.start_platform_m, {
            "step_height_m": step, "tread_m": tread * res, "n_steps": float(n_steps),
            "top_height_m": step * n_steps, "start_platform_m": platform * res})

    if kind == "T5_gap":
        gc = cfg.gap
        platform = _cells(gc.start_platform_m, res)
        gap = _cells(level_value(gc.gap_m, level), res)
        landing = _cells(gc.landing_m, res)
        if gap < 2:
            raise ConfigError(f"gap.gap_m {level_value(gc.gap_m, level):.3f} m at level {level} must span at least "
                              f"two grid cells (resolution_m {res})")
        depth = cfg.pit_depth_m if gc.pit_depth_m is None else level_value(gc.pit_depth_m, level)
        # the pit samples of a gap of `gap` cells: the top surface ends at sample a-1 and resumes at a+gap-1
        start, n_gaps, gap_starts = platform, 0, []
        while start + gap - 1 + landing <= nx - goal_cells:
            heights[:, start:start + gap - 1] = -depth
            gap_starts.append((start - 1) * res)
            start += gap + landing  # the landing's top spans `landing` cells between two gaps
            n_gaps += 1
        return _Block(heights, gc.start_platform_m, {
            "gap_m": gap * res, "n_gaps": float(n_gaps), "landing_m": landing * res,
            "pit_depth_m": depth, "first_gap_x_local_m": gap_starts[0] if gap_starts else math.nan,
            "start_platform_m": platform * res})

    if kind == "T6_stones":
        sc = cfg.stones
        platform = _cells(sc.start_platform_m, res)
        stone = _cells(level_value(sc.stone_size_m, level), res)   # cells of flat top; stone + 1 samples
        stone_gap = _cells(level_value(sc.stone_gap_m, level), res)  # top edge to top edge; stone_gap - 1 pit samples
        entry = _cells(level_value(sc.entry_gap_m, level), res)
        if stone < 1 or min(stone_gap, entry) < 2:
            raise ConfigError(
                f"stones at level {level}: stone gap {level_value(sc.stone_gap_m, level):.3f} m and entry gap "
                f"{level_value(sc.entry_gap_m, level):.3f} m must span at least two grid cells, the stone "
                f"{level_value(sc.stone_size_m, level):.3f} m one (resolution_m {res})")
        pitch = stone + stone_gap
        depth = cfg.pit_depth_m if sc.pit_depth_m is None else level_value(sc.pit_depth_m, level)
        heights[:, platform:] = -depth
        x = platform + entry - 1  # first sample of the first column's top
        n_columns = 0
        rows = np.arange(ny)
        while x + stone + stone_gap <= nx - goal_cells:
            phase = int(rng.integers(0, pitch))
            on_stone = ((rows - phase) % pitch) <= stone
            heights[on_stone, x:x + stone + 1] = 0.0
            x += pitch
            n_columns += 1
        if n_columns == 0:
            raise ConfigError(f"stones at level {level}: no stone column fits in the tile")
        # the goal platform begins one stone gap after the last column
        last_end = x - pitch + stone
        heights[:, last_end + stone_gap:] = 0.0
        return _Block(heights, sc.start_platform_m, {
            "stone_size_m": stone * res, "stone_gap_m": stone_gap * res, "entry_gap_m": entry * res,
            "pitch_m": pitch * res, "n_columns": float(n_columns), "pit_depth_m": depth,
            "first_stone_x_local_m": (platform + entry - 1) * res, "start_platform_m": platform * res})

    raise AssertionError(f"kind {kind} has no builder")  # unreachable: kinds are checked first


def _tile(kind: str, level: int, block: _Block, corner: tuple[float, float], cfg: TerrainConfig) -> Tile:
    lx, ly = cfg.tile_size_x_m, cfg.tile_size_y_m
    start_cells = _cells(block.start_platform_m, cfg.resolution_m)
    start = (corner[0] + start_cells * cfg.resolution_m / 2.0, corner[1] + ly / 2.0)
    goal = GoalRegion((corner[0] + lx - cfg.goal_length_m / 2.0, corner[1] + ly / 2.0),
                      (cfg.goal_length_m / 2.0, ly / 2.0))
    return Tile(kind, level, corner, (lx, ly), start, goal, types.MappingProxyType({k: round(v, 9) for k, v in block.features.items()}))


def _pad_edge(heights: np.ndarray) -> np.ndarray:
    """Add the far row and column (the grid has n cells + 1 samples per axis), repeating the last ones."""
    return np.pad(heights, ((0, 1), (0, 1)), mode="edge")


def with_border(field: HeightField, border_m: float) -> HeightField:
    """field surrounded by border_m of flat ground at height 0; world positions of its samples do not change."""
    if border_m <= 0.0:
        return field
    n = _cells(border_m, field.resolution_m)
    heights = np.pad(field.heights_m, n, mode="constant", constant_values=0.0)
    x0, y0 = field.origin_xy_m
    r = n * field.resolution_m
    return HeightField(heights, field.resolution_m, (x0 - r, y0 - r), collision=field.collision)


def make_terrain(kind: str, level: int, seed: int = 0, cfg: TerrainConfig | None = None) -> Terrain:
    """One tile of `kind` at difficulty `level` (0..9), placed so that the spawn point is the world origin."""
    check_kind(kind)
    level = check_level(level)
    cfg = TerrainConfig() if cfg is None else cfg
    block = _build_block(kind, level, seed, cfg)
    start_cells = _cells(block.start_platform_m, cfg.resolution_m)
    corner = (-start_cells * cfg.resolution_m / 2.0, -cfg.tile_size_y_m / 2.0)
    field = HeightField(_pad_edge(block.heights), cfg.resolution_m, corner, collision=cfg.collision)
    return Terrain(kind, level, int(seed), field, _tile(kind, level, block, corner, cfg))


@dataclasses.dataclass(frozen=True)
class Playground:
    """Tiles of several kinds and levels in one HeightField (IsaacLab layout).

    Tile (level l, kind k) has its corner at world (l * tile_size_x, k * tile_size_y): levels along x, kinds along
    y, the tiles' corner at the world origin (the field's corner is border_m further out). Arrays indexed
    [level, kind_index]: origins_xy_m (spawn points), goal_centres_xy_m, goal_half_extents_xy_m, corners_xy_m.
    """

    height_field: HeightField
    kinds: tuple[str, ...]
    n_levels: int
    seed: int
    tile_size_xy_m: tuple[float, float]
    tiles: tuple[tuple[Tile, ...], ...]  # [level][kind_index]
    origins_xy_m: np.ndarray
    goal_centres_xy_m: np.ndarray
    goal_half_extents_xy_m: np.ndarray
    corners_xy_m: np.ndarray

    def kind_index(self, kind: str | int) -> int:
        if isinstance(kind, (int, np.integer)) and not isinstance(kind, bool):
            if not 0 <= kind < len(self.kinds):
                raise ValueError(f"kind index {kind} out of range; allowed: 0..{len(self.kinds) - 1} {self.kinds}")
            return int(kind)
        if kind not in self.kinds:
            raise ValueError(f"terrain kind {kind!r} is not in this playground; allowed: {', '.join(self.kinds)}")
        return self.kinds.index(kind)

    def _level(self, level: int) -> int:
        check_level(level)
        if level >= self.n_levels:
            raise ValueError(f"terrain level {level} is not in this playground; allowed: 0..{self.n_levels - 1}")
        return int(level)

    def tile(self, level: int, kind: str | int) -> Tile:
        return self.tiles[self._level(level)][self.kind_index(kind)]

    def tile_origin(self, level: int, kind: str | int) -> np.ndarray:
        """World xy (2,) of the spawn point of tile (level, kind)."""
        return self.origins_xy_m[self._level(level), self.kind_index(kind)].copy()

    def origins_for(self, levels: np.ndarray, kind_ids: np.ndarray) -> np.ndarray:
        """Spawn points (N, 2) for per-env levels (N,) and kind indices (N,), e.g. after promotion/demotion."""
        levels, kind_ids = self._check_ids(levels, kind_ids)
        return self.origins_xy_m[levels, kind_ids]

    def goals_for(self, levels: np.ndarray, kind_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Goal centres (N, 2) and half extents (N, 2) for per-env levels and kind indices."""
        levels, kind_ids = self._check_ids(levels, kind_ids)
        return self.goal_centres_xy_m[levels, kind_ids], self.goal_half_extents_xy_m[levels, kind_ids]

    def tile_of(self, xy_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(level, kind_index) of the tile under each point (..., 2), clamped to the grid."""
        xy = np.asarray(xy_world, dtype=np.float64)
        level = np.clip(np.floor(xy[..., 0] / self.tile_size_xy_m[0]).astype(np.int64), 0, self.n_levels - 1)
        kind = np.clip(np.floor(xy[..., 1] / self.tile_size_xy_m[1]).astype(np.int64), 0, len(self.kinds) - 1)
        return level, kind

    def _check_ids(self, levels: np.ndarray, kind_ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        levels = np.asarray(levels, dtype=np.int64)
        kind_ids = np.asarray(kind_ids, dtype=np.int64)
        if levels.size and (levels.min() < 0 or levels.max() >= self.n_levels):
            raise ValueError(f"levels must be in 0..{self.n_levels - 1}, got {levels.min()}..{levels.max()}")
        if kind_ids.size and (kind_ids.min() < 0 or kind_ids.max() >= len(self.kinds)):
            raise ValueError(f"kind indices must be in 0..{len(self.kinds) - 1} ({', '.join(self.kinds)})")
        return levels, kind_ids


def make_playground(kinds: Sequence[str] = KINDS, n_levels: int = N_LEVELS, seed: int = 0,
                    cfg: TerrainConfig | None = None) -> Playground:
    """All tiles (level, kind) for levels 0..n_levels-1 in one HeightField; tile (l, k) equals make_terrain(kind,
    l, seed) moved to its place (the shared edge sample between two tiles belongs to the next tile)."""
    kinds = tuple(kinds)
    if not kinds:
        raise ValueError(f"kinds is empty; allowed: {', '.join(KINDS)}")
    for kind in kinds:
        check_kind(kind)
    if len(set(kinds)) != len(kinds):
        raise ValueError(f"kinds has duplicates: {kinds}")
    if isinstance(n_levels, bool) or not isinstance(n_levels, (int, np.integer)) or not 1 <= n_levels <= N_LEVELS:
        raise ValueError(f"n_levels {n_levels!r} is not allowed; allowed: 1..{N_LEVELS}")
    cfg = TerrainConfig() if cfg is None else cfg
    lx, ly = cfg.tile_size_x_m, cfg.tile_size_y_m
    nx, ny = _cells(lx, cfg.resolution_m), _cells(ly, cfg.resolution_m)
    heights = np.zeros((len(kinds) * ny, n_levels * nx), dtype=np.float64)
    tiles = []
    for level in range(n_levels):
        row = []
        for k, kind in enumerate(kinds):
            block = _build_block(kind, level, seed, cfg)
            heights[k * ny:(k + 1) * ny, level * nx:(level + 1) * nx] = block.heights
            row.append(_tile(kind, level, block, (level * lx, k * ly), cfg))
        tiles.append(tuple(row))
    field = with_border(HeightField(_pad_edge(heights), cfg.resolution_m, (0.0, 0.0), collision=cfg.collision),
                        cfg.border_m)

    def table(get) -> np.ndarray:
        out = np.array([[get(t) for t in row] for row in tiles], dtype=np.float64)
        out.setflags(write=False)
        return out

    return Playground(
        height_field=field, kinds=kinds, n_levels=int(n_levels), seed=int(seed), tile_size_xy_m=(lx, ly),
        tiles=tuple(tiles),
        origins_xy_m=table(lambda t: t.start_xy_m),
        goal_centres_xy_m=table(lambda t: t.goal.centre_xy_m),
        goal_half_extents_xy_m=table(lambda t: t.goal.half_extents_xy_m),
        corners_xy_m=table(lambda t: t.corner_xy_m),
    )
