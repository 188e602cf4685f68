"""Terrains: HeightField equals MuJoCo's hfield surface (mj_ray and contacts), each kind has its specified
dimensions at levels 0/5/9, seeds are deterministic, bad input names the allowed values."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
import yaml

from jumper_sim import terrain as T
from jumper_sim.config import ConfigError

CFG = T.TerrainConfig()
RES = CFG.resolution_m
TOL_LEN = RES / 2 + 1e-9  # every length is rounded to whole grid cells


def hfield_model(field: T.HeightField) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """A model holding only the hfield geom, built from the HeightField's own MJCF parameters."""
    spec = mujoco.MjSpec()
    T.add_hfield_to_spec(spec, field)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def ray_heights(model: mujoco.MjModel, data: mujoco.MjData, xy: np.ndarray, z_top: float) -> np.ndarray:
    """Height of the first surface straight below each point, by mujoco.mj_ray from z_top."""
    geomid = np.zeros(1, dtype=np.int32)
    down = np.array([0.0, 0.0, -1.0])
    out = np.empty(len(xy))
    for i, (x, y) in enumerate(xy):
        dist = mujoco.mj_ray(model, data, np.array([x, y, z_top]), down, None, True, -1, geomid)
        assert dist >= 0.0, f"ray at ({x}, {y}) missed the hfield"
        out[i] = z_top - dist
    return out


def random_points(field: T.HeightField, n: int, rng: np.random.Generator, margin: float = 1e-3) -> np.ndarray:
    x0, y0, x1, y1 = field.bounds_xy_m
    return np.stack([rng.uniform(x0 + margin, x1 - margin, n), rng.uniform(y0 + margin, y1 - margin, n)], axis=-1)


# ------------------------------------------------------------------------------------------ HeightField vs MuJoCo


def test_sample_on_grid_vertices_returns_the_stored_heights():
    rng = np.random.default_rng(0)
    heights = rng.uniform(-0.5, 0.5, size=(5, 7)).astype(np.float32)
    field = T.HeightField(heights, 0.1, (1.0, -2.0))
    rr, cc = np.meshgrid(np.arange(5), np.arange(7), indexing="ij")
    xy = np.stack([1.0 + cc * 0.1, -2.0 + rr * 0.1], axis=-1)
    np.testing.assert_allclose(field.sample(xy), heights, atol=1e-6)


def test_sample_is_triangle_interpolation_not_bilinear():
    """One cell, only the (c+1, r+1) corner raised: MuJoCo's diagonal runs (c, r) -> (c+1, r+1), so at
    (fx, fy) = (0.75, 0.25) the surface is at fy = 0.25 (bilinear would give fx*fy = 0.1875)."""
    field = T.HeightField(np.array([[0.0, 0.0], [0.0, 1.0]], dtype=np.float32), 1.0, (0.0, 0.0))
    assert field.sample(np.array([0.75, 0.25])) == pytest.approx(0.25)
    assert field.sample(np.array([0.25, 0.75])) == pytest.approx(0.25)
    model, data = hfield_model(field)
    np.testing.assert_allclose(ray_heights(model, data, np.array([[0.75, 0.25], [0.25, 0.75], [0.6, 0.3]]), 3.0),
                               [0.25, 0.25, 0.3], atol=1e-6)


def test_hfield_contacts_follow_the_same_triangles():
    """MuJoCo's hfield collision (prisms) agrees: a 1 cm sphere 5 mm into the predicted surface touches it, 5 mm
    above it does not. Bilinear (0.1875) or the other diagonal (0.0) would both fail one of the two."""
    field = T.HeightField(np.array([[0.0, 0.0], [0.0, 1.0]], dtype=np.float32), 1.0, (0.0, 0.0))
    spec = mujoco.MjSpec()
    T.add_hfield_to_spec(spec, field)
    body = spec.worldbody.add_body(name="probe")
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0])
    model = spec.compile()
    data = mujoco.MjData(model)
    surface = float(field.sample(np.array([0.75, 0.25])))
    for dz, touches in ((-0.005, True), (0.005, False)):
        data.qpos[:3] = [0.75, 0.25, surface + 0.01 + dz]
        mujoco.mj_forward(model, data)
        assert (data.ncon > 0) == touches, f"sphere bottom {dz:+} m from the surface: ncon={data.ncon}"


def test_mjcf_params_reproduce_the_heights():
    terrain = T.make_terrain("T4_stairs", 9)
    params = terrain.height_field.to_mjcf_params()
    assert params.data.min() == 0.0 and params.data.max() == pytest.approx(1.0)
    rebuilt = params.geom_pos[2] + params.data.astype(np.float64).reshape(params.nrow, params.ncol) * params.size[2]
    np.testing.assert_allclose(rebuilt, terrain.height_field.heights_m, atol=1e-6)
    model, _ = hfield_model(terrain.height_field)
    assert (model.hfield_nrow[0], model.hfield_ncol[0]) == (params.nrow, params.ncol)
    np.testing.assert_allclose(model.hfield_size[0], params.size)


def test_flat_field_compiles_with_positive_elevation():
    params = T.make_terrain("T1_balancing", 0).height_field.to_mjcf_params()
    assert params.size[2] > 0.0 and not params.data.any()


@pytest.mark.parametrize("kind", T.KINDS)
def test_sample_equals_mj_ray_for_every_kind(kind):
    rng = np.random.default_rng(T.KINDS.index(kind))
    for level in (0, 9):
        field = T.make_terrain(kind, level, seed=3).height_field
        model, data = hfield_model(field)
        xy = random_points(field, 400, rng)
        expected = ray_heights(model, data, xy, z_top=float(field.heights_m.max()) + 1.0)
        np.testing.assert_allclose(field.sample(xy), expected, atol=1e-3,
                                   err_msg=f"{kind} level {level}: sample() differs from mj_ray")


def test_playground_sample_equals_mj_ray():
    playground = T.make_playground(("T3_rough", "T4_stairs", "T6_stones"), n_levels=3, seed=5)
    field = playground.height_field
    model, data = hfield_model(field)
    xy = random_points(field, 600, np.random.default_rng(1))
    expected = ray_heights(model, data, xy, z_top=float(field.heights_m.max()) + 1.0)
    np.testing.assert_allclose(field.sample(xy), expected, atol=1e-3)


def test_sample_outside_extends_the_edge_and_checks_shape():
    field = T.make_terrain("T4_slope", 9).height_field
    x0, y0, x1, y1 = field.bounds_xy_m
    inside = np.array([[x1, 0.5 * (y0 + y1)], [x0 + 3.5, y0]])
    outside = np.array([[x1 + 5.0, 0.5 * (y0 + y1)], [x0 + 3.5, y0 - 2.0]])
    np.testing.assert_allclose(field.sample(outside), field.sample(inside))
    assert not field.contains(outside).any() and field.contains(inside).all()
    with pytest.raises(ValueError, match="last axis of 2"):
        field.sample(np.zeros((4, 3)))


def test_heightfield_rejects_bad_input():
    with pytest.raises(ValueError, match="2-D"):
        T.HeightField(np.zeros(5), 0.1, (0.0, 0.0))
    with pytest.raises(ValueError, match="NaN"):
        T.HeightField(np.full((3, 3), np.nan), 0.1, (0.0, 0.0))
    with pytest.raises(ValueError, match="resolution_m"):
        T.HeightField(np.zeros((3, 3)), 0.0, (0.0, 0.0))


# ------------------------------------------------------------------------------------------ measured dimensions


def centre_line(terrain: T.Terrain) -> tuple[np.ndarray, np.ndarray]:
    """x (world) and heights of the sample row through the spawn point."""
    field = terrain.height_field
    row = int(round((terrain.start_xy_m[1] - field.origin_xy_m[1]) / field.resolution_m))
    x = field.origin_xy_m[0] + np.arange(field.n_cols_x) * field.resolution_m
    return x, field.heights_m[row].astype(np.float64)


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) index runs where mask is true."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return list(zip(edges[::2], edges[1::2]))


def top_gaps_and_tops(heights: np.ndarray, res: float) -> tuple[list[float], list[float]]:
    """Along a line of samples: widths between the last top samples around each pit (gaps) and flat top lengths."""
    top = np.isclose(heights, 0.0, atol=1e-6)
    tops = runs(top)
    gaps = [(b_start - (a_stop - 1)) * res for (_, a_stop), (b_start, _) in zip(tops, tops[1:])]
    lengths = [(stop - 1 - start) * res for start, stop in tops]
    return gaps, lengths


def test_spawn_is_the_origin_on_a_flat_platform_and_goal_on_the_far_side():
    for kind in T.KINDS:
        terrain = T.make_terrain(kind, 9, seed=2)
        assert terrain.start_xy_m == (0.0, 0.0)
        ring = np.array([[dx, dy] for dx in (-0.4, 0.0, 0.4) for dy in (-0.4, 0.0, 0.4)])
        np.testing.assert_allclose(terrain.height_field.sample(ring), 0.0, atol=1e-6, err_msg=kind)
        goal = terrain.goal
        assert goal.centre_xy_m[0] - goal.half_extents_xy_m[0] > 5.0, kind
        assert goal.contains(np.array(goal.centre_xy_m)) and not goal.contains(np.zeros(2))
        # the goal strip is flat ground at the platform height except the rough kind
        gx = goal.centre_xy_m[0] + np.linspace(-0.4, 0.4, 5)
        goal_h = terrain.height_field.sample(np.stack([gx, np.zeros(5)], axis=-1))
        if kind != "T3_rough":
            np.testing.assert_allclose(goal_h, 0.0, atol=1e-6, err_msg=kind)


@pytest.mark.parametrize("kind", ["T1_balancing", "T2_hopping"])
def test_flat_kinds_are_flat_at_every_level(kind):
    for level in (0, 5, 9):
        assert not T.make_terrain(kind, level, seed=level).height_field.heights_m.any()


@pytest.mark.parametrize("level, expected", [(0, 0.10), (5, 0.35), (9, 0.60)])
def test_gap_width(level, expected):
    terrain = T.make_terrain("T5_gap", level)
    x, h = centre_line(terrain)
    gaps, _ = top_gaps_and_tops(h, RES)
    assert len(gaps) == terrain.features["n_gaps"] >= 2
    np.testing.assert_allclose(gaps, expected, atol=TOL_LEN)
    assert terrain.features["gap_m"] == pytest.approx(expected, abs=TOL_LEN)
    assert h.min() == pytest.approx(-CFG.pit_depth_m)
    # every gap spans the whole width of the tile
    pit_cols = np.flatnonzero(h < -0.5)
    assert np.all(terrain.height_field.heights_m[:, pit_cols] < -0.5)


def test_gap_depth_ramp_makes_the_easy_levels_trenches():
    """gap.pit_depth_m: 5 cm deep at level 0 (a missed foot hops out), 1 m from level 2; the width ramp unchanged."""
    ramp = ((0, 0.05), (2, 1.0), (9, 1.0))
    cfg = dataclasses.replace(CFG, gap=dataclasses.replace(CFG.gap, pit_depth_m=ramp))
    for level, depth in ((0, 0.05), (1, 0.525), (2, 1.0), (9, 1.0)):
        terrain = T.make_terrain("T5_gap", level, cfg=cfg)
        assert terrain.height_field.heights_m.min() == pytest.approx(-depth)
        assert terrain.features["pit_depth_m"] == pytest.approx(depth)
        assert terrain.features["gap_m"] == pytest.approx(T.make_terrain("T5_gap", level).features["gap_m"])
    with pytest.raises(ConfigError, match="pit_depth_m"):
        T.GapConfig(pit_depth_m=((0, 0.0), (9, 1.0)))
    with pytest.raises(ConfigError, match="pit_depth_m"):
        T.GapConfig(pit_depth_m=((0, 0.05), (5, 1.0)))  # must reach level 9


def test_stones_depth_ramp_puts_the_easy_levels_on_a_shallow_floor():
    """stones.pit_depth_m: the floor under the stones 5 cm down at level 0, 1 m from level 2; the stones unchanged."""
    ramp = ((0, 0.05), (2, 1.0), (9, 1.0))
    cfg = dataclasses.replace(CFG, stones=dataclasses.replace(CFG.stones, pit_depth_m=ramp))
    for level, depth in ((0, 0.05), (1, 0.525), (2, 1.0), (9, 1.0)):
        terrain = T.make_terrain("T6_stones", level, seed=11, cfg=cfg)
        nominal = T.make_terrain("T6_stones", level, seed=11)
        assert terrain.height_field.heights_m.min() == pytest.approx(-depth)
        assert terrain.features["pit_depth_m"] == pytest.approx(depth)
        # the same stones: every sample that is a top in one is a top in the other
        np.testing.assert_array_equal(terrain.height_field.heights_m == 0.0, nominal.height_field.heights_m == 0.0)
    with pytest.raises(ConfigError, match="pit_depth_m"):
        T.StonesConfig(pit_depth_m=((0, 0.0), (9, 1.0)))


@pytest.mark.parametrize("level, size, stone_gap, entry",
                         [(0, 0.50, 0.05, 0.10), (5, 0.25, 0.15, 0.35), (9, 0.125, 0.25, 0.60)])
def test_stepping_stones(level, size, stone_gap, entry):
    terrain = T.make_terrain("T6_stones", level, seed=11)
    heights = terrain.height_field.heights_m.astype(np.float64)
    top = np.isclose(heights, 0.0, atol=1e-6)
    # x: along any row crossing a stone of every column, the tops after the start platform are stones
    col_has_top = top.any(axis=0)
    x_runs = runs(col_has_top)
    platform, *stones_x, goal = x_runs
    assert len(stones_x) == terrain.features["n_columns"] >= 4
    np.testing.assert_allclose([(b - 1 - a) * RES for a, b in stones_x], size, atol=TOL_LEN)
    gaps_x = [(b0 - (a1 - 1)) * RES for (_, a1), (b0, _) in zip(x_runs, x_runs[1:])]
    assert gaps_x[0] == pytest.approx(entry, abs=TOL_LEN)
    np.testing.assert_allclose(gaps_x[1:], stone_gap, atol=TOL_LEN)
    # y: within one stone column, stones and gaps repeat at the same sizes (stones cut by the tile edge excluded)
    a, b = stones_x[len(stones_x) // 2]
    y_runs = [r for r in runs(top[:, a]) if r[0] > 0 and r[1] < heights.shape[0]]
    assert len(y_runs) >= 3
    np.testing.assert_allclose([(stop - 1 - start) * RES for start, stop in y_runs], size, atol=TOL_LEN)
    np.testing.assert_allclose([(s1 - (e0 - 1)) * RES for (_, e0), (s1, _) in zip(y_runs, y_runs[1:])],
                               stone_gap, atol=TOL_LEN)
    # the stones stand on a pit as deep as configured, and the columns are not aligned in y
    assert heights[:, a:b].min() == pytest.approx(-CFG.pit_depth_m)
    column_patterns = {top[:, start].tobytes() for start, _ in stones_x}
    assert len(column_patterns) > 1


@pytest.mark.parametrize("level, expected", [(0, 0.05), (5, 0.05 + 0.15 * 5 / 9), (9, 0.20)])
def test_stair_height(level, expected):
    terrain = T.make_terrain("T4_stairs", level)
    _, h = centre_line(terrain)
    plateaus = np.unique(np.round(h, 6))
    n_steps = int(terrain.features["n_steps"])
    np.testing.assert_allclose(plateaus, expected * np.arange(n_steps + 1), atol=1e-6)
    risers = np.diff(h)[np.abs(np.diff(h)) > 1e-6]
    np.testing.assert_allclose(np.abs(risers), expected, atol=1e-6)
    # treads: each step between the first and the top is tread_m long
    step_runs = [(b - a) * RES for a, b in runs(np.isclose(h, expected))]
    assert step_runs[0] == pytest.approx(CFG.stairs.tread_m)
    # the platform before the stairs is 3.0 m (paper)
    first_riser = np.flatnonzero(np.abs(np.diff(h)) > 1e-6)[0]
    assert (first_riser + 1) * RES == pytest.approx(CFG.stairs.start_platform_m)


@pytest.mark.parametrize("level, expected", [(0, 0.0), (5, 0.2 * 5 / 9), (9, 0.2)])
def test_slope(level, expected):
    terrain = T.make_terrain("T4_slope", level)
    x, h = centre_line(terrain)
    grad = np.diff(h) / RES
    ramp = np.abs(grad) > 1e-6
    if expected == 0.0:
        assert not ramp.any()
        return
    np.testing.assert_allclose(np.abs(grad[ramp]), expected, atol=1e-4)
    assert grad[ramp][0] > 0 and grad[ramp][-1] < 0  # up, then down again
    first = np.flatnonzero(ramp)[0]
    assert first * RES == pytest.approx(CFG.slope.start_platform_m)


@pytest.mark.parametrize("level, amplitude", [(0, 0.02), (5, 0.06), (9, 0.10)])
def test_rough_amplitude_and_step(level, amplitude):
    terrain = T.make_terrain("T3_rough", level, seed=4)
    cell = int(round(CFG.rough.cell_m / RES))
    # the last row and column repeat the edge (the grid has n cells + 1 samples): not lattice points
    lattice = terrain.height_field.heights_m[:-1:cell, :-1:cell].astype(np.float64)
    zone = lattice[:, int(round(CFG.rough.start_platform_m / CFG.rough.cell_m)) + 1:]
    steps = zone / CFG.rough.step_m
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-4, err_msg="heights not quantised in 0.02 m steps")
    values = np.unique(np.round(steps).astype(int))
    np.testing.assert_array_equal(values, np.arange(int(round(amplitude / CFG.rough.step_m)) + 1))
    assert terrain.features["amplitude_m"] == pytest.approx(amplitude)
    # uniform: every height value is roughly equally frequent
    counts = np.bincount(np.round(steps).astype(int).reshape(-1))
    assert counts.min() > 0.7 * counts.mean()


def test_levels_interpolate_linearly_between_anchors():
    gaps = [T.make_terrain("T5_gap", level).features["gap_m"] for level in T.LEVELS]
    expected = np.interp(T.LEVELS, [0, 5, 9], [0.10, 0.35, 0.60])
    np.testing.assert_allclose(gaps, expected, atol=TOL_LEN)
    assert np.all(np.diff(gaps) > 0)
    steps = [T.make_terrain("T4_stairs", level).features["step_height_m"] for level in T.LEVELS]
    np.testing.assert_allclose(steps, np.linspace(0.05, 0.20, 10))


# ------------------------------------------------------------------------------------------ seeds and errors


@pytest.mark.parametrize("kind", T.KINDS)
def test_same_seed_same_terrain(kind):
    a = T.make_terrain(kind, 7, seed=42)
    b = T.make_terrain(kind, 7, seed=42)
    np.testing.assert_array_equal(a.height_field.heights_m, b.height_field.heights_m)
    assert dict(a.features) == dict(b.features)


@pytest.mark.parametrize("kind", T.RANDOM_KINDS)
def test_different_seeds_differ(kind):
    a = T.make_terrain(kind, 7, seed=1).height_field.heights_m
    b = T.make_terrain(kind, 7, seed=2).height_field.heights_m
    assert np.mean(a != b) > 0.05


def test_unknown_kind_names_the_allowed_kinds():
    with pytest.raises(ValueError, match=r"unknown terrain kind 'T7_lava'.*T1_balancing.*T6_stones"):
        T.make_terrain("T7_lava", 0)
    with pytest.raises(ValueError, match="T4_stairs"):
        T.make_playground(("T1_balancing", "T4"), 2)


@pytest.mark.parametrize("level", [-1, 10, 2.5, True])
def test_bad_level_names_the_allowed_levels(level):
    with pytest.raises(ValueError, match=r"allowed: integers 0\.\.9"):
        T.make_terrain("T5_gap", level)


# ------------------------------------------------------------------------------------------ playground


def test_playground_tiles_match_single_terrains():
    kinds = ("T5_gap", "T3_rough", "T6_stones")
    playground = T.make_playground(kinds, n_levels=4, seed=9)
    n = int(round(CFG.tile_size_x_m / RES))
    field = playground.height_field
    assert field.heights_m.shape == (3 * n + 1, 4 * n + 1)
    for level in range(4):
        for k, kind in enumerate(kinds):
            single = T.make_terrain(kind, level, seed=9)
            tile = field.heights_m[k * n:(k + 1) * n, level * n:(level + 1) * n]
            np.testing.assert_array_equal(tile, single.height_field.heights_m[:n, :n])
            corner = np.array([level * CFG.tile_size_x_m, k * CFG.tile_size_y_m])
            origin = playground.tile_origin(level, kind)
            np.testing.assert_allclose(origin - corner, np.array(single.start_xy_m) - single.tile.corner_xy_m)
            goal = playground.tile(level, kind).goal
            np.testing.assert_allclose(np.array(goal.centre_xy_m) - corner,
                                       np.array(single.goal.centre_xy_m) - single.tile.corner_xy_m)
            assert playground.tile(level, k).features == single.features
    assert field.sample(playground.origins_xy_m.reshape(-1, 2)) == pytest.approx(0.0, abs=1e-6)


def test_playground_border_is_flat_ground_around_unmoved_tiles():
    kinds = ("T3_rough", "T4_stairs")
    plain = T.make_playground(kinds, n_levels=2, seed=3)
    cfg = dataclasses.replace(CFG, border_m=1.5)
    bordered = T.make_playground(kinds, n_levels=2, seed=3, cfg=cfg)
    np.testing.assert_array_equal(bordered.origins_xy_m, plain.origins_xy_m)
    np.testing.assert_array_equal(bordered.goal_centres_xy_m, plain.goal_centres_xy_m)
    f0, f1 = plain.height_field, bordered.height_field
    n = int(round(1.5 / RES))
    assert f1.heights_m.shape == (f0.n_rows_y + 2 * n, f0.n_cols_x + 2 * n)
    assert f1.origin_xy_m == pytest.approx((-1.5, -1.5))
    np.testing.assert_array_equal(f1.heights_m[n:-n, n:-n], f0.heights_m)  # the same heights at the same places
    ring = np.ones(f1.heights_m.shape, dtype=bool)
    ring[n:-n, n:-n] = False
    assert np.all(f1.heights_m[ring] == 0.0)
    spawn = plain.origins_xy_m[0, 0][None]
    assert f1.edge_distance(spawn)[0] == pytest.approx(f0.edge_distance(spawn)[0] + 1.5)
    model, data = hfield_model(f1)  # MuJoCo places the bordered field where sample() says
    xy = random_points(f1, 300, np.random.default_rng(2))
    np.testing.assert_allclose(f1.sample(xy), ray_heights(model, data, xy, z_top=float(f1.heights_m.max()) + 1.0),
                               atol=1e-3)


@pytest.mark.parametrize("border", [-1.0, 0.01, float("nan")])
def test_bad_border_names_the_field(border):
    with pytest.raises(ConfigError, match="border_m"):
        dataclasses.replace(CFG, border_m=border)


def test_playground_batched_lookups():
    playground = T.make_playground(("T1_balancing", "T6_stones"), n_levels=10, seed=0)
    levels = np.array([0, 9, 4, 4])
    kind_ids = np.array([0, 1, 1, 0])
    origins = playground.origins_for(levels, kind_ids)
    np.testing.assert_allclose(origins[1], playground.tile_origin(9, "T6_stones"))
    lv, kd = playground.tile_of(origins)
    np.testing.assert_array_equal(lv, levels)
    np.testing.assert_array_equal(kd, kind_ids)
    centres, half = playground.goals_for(levels, kind_ids)
    assert np.all(centres[:, 0] > origins[:, 0] + 5.0) and np.all(half > 0)
    with pytest.raises(ValueError, match=r"0\.\.9"):
        playground.origins_for(np.array([10]), np.array([0]))
    with pytest.raises(ValueError, match="T1_balancing, T6_stones"):
        playground.tile_origin(0, "T5_gap")
    with pytest.raises(ValueError, match=r"allowed: 1\.\.10"):
        T.make_playground(("T1_balancing",), n_levels=11)


# ------------------------------------------------------------------------------------------ config


def test_yaml_holds_the_defaults(repo_root):
    assert T.load_terrain_config(repo_root / "config" / "terrain.yaml") == T.TerrainConfig()


def test_unknown_config_key_is_rejected(tmp_path):
    data = yaml.safe_load((T.config_path()).read_text())
    data["terrain"]["stones"]["stone_colour"] = "grey"
    path = tmp_path / "terrain.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"stones\.stone_colour: unknown key.*stone_size_m"):
        T.load_terrain_config(path)


def test_bad_config_values_are_rejected():
    with pytest.raises(ConfigError, match="anchors"):
        T.StonesConfig(stone_size_m=((0, 0.5), (8, 0.1)))
    with pytest.raises(ConfigError, match="whole number of resolution_m"):
        T.TerrainConfig(tile_size_x_m=8.01)
    with pytest.raises(ConfigError, match="leaves no room"):
        dataclasses.replace(CFG, stairs=T.StairsConfig(start_platform_m=7.5))


@pytest.mark.parametrize("resolution", [0.05, 0.1])
def test_coarser_grids_for_stage_2_terrains(resolution):
    """Stage 2 kinds (no fine features) also build on coarser, cheaper grids, still equal to mj_ray; the fine
    stage 3 kinds refuse a grid that cannot resolve their level-0 gaps, naming the limit."""
    cfg = dataclasses.replace(CFG, resolution_m=resolution)
    rng = np.random.default_rng(0)
    for kind in ("T3_rough", "T4_slope", "T4_stairs"):
        terrain = T.make_terrain(kind, 9, seed=1, cfg=cfg)
        field = terrain.height_field
        assert field.heights_m.shape == (int(round(8.0 / resolution)) + 1,) * 2
        model, data = hfield_model(field)
        xy = random_points(field, 200, rng)
        np.testing.assert_allclose(field.sample(xy), ray_heights(model, data, xy, float(field.heights_m.max()) + 1),
                                   atol=1e-3, err_msg=kind)
    assert T.make_terrain("T4_stairs", 9, cfg=cfg).features["step_height_m"] == pytest.approx(0.2)
    if resolution == 0.1:
        with pytest.raises(ConfigError, match="two grid cells"):
            T.make_terrain("T5_gap", 0, cfg=cfg)
    with pytest.raises(ConfigError, match="two grid cells"):
        T.make_terrain("T6_stones", 0, cfg=cfg)


@pytest.mark.parametrize("kind", T.KINDS)
def test_go2_stands_on_the_spawn_platform(kind):
    """The real Go2 (jumper_sim.model) dropped at the spawn point of a level-9 tile lands on its feet on the start
    platform: no body part but the feet touches the terrain, and the base settles at standing height above it."""
    from jumper_sim import robot
    from jumper_sim.config import PhysicsConfig
    from jumper_sim.model import ModelIndex, build_model, home_qpos

    terrain = T.make_terrain(kind, 9, seed=3)
    model = build_model(PhysicsConfig(), terrain)
    index = ModelIndex.of(model)
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model, xy=terrain.start_xy_m, z=terrain.start_z_m + robot.DEFAULT_BASE_HEIGHT_M + 0.02)
    data.ctrl[index.pd_ctrl] = robot.DEFAULT_JOINT_POS
    for _ in range(int(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    touching = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(g)) for c in data.contact[:data.ncon]
                for g in c.geom if g not in index.terrain_geoms}
    assert touching == set(robot.LEG_NAMES), f"{kind}: touching the terrain: {touching}"
    height = data.qpos[index.root_qpos + 2] - terrain.start_z_m
    assert 0.15 < height < 0.35, f"{kind}: base {height:.3f} m above the platform"


def test_course_files_by_stage(repo_root):
    assert T.course_config_path(1) == T.course_config_path(2) == T.config_path()
    stage3 = T.load_terrain_config(T.course_config_path(3))
    assert T.course_config_path(3).parent == T.config_path().parent
    assert stage3.gap.start_platform_m == stage3.stones.start_platform_m == 4.0 and stage3.tile_size_x_m == 11.0
    assert stage3.goal_length_m == 2.0  # the 2 m goal strip a stage-3 policy stops and stays in
    # trenches and shallow floors at levels 0-4 under the paper's level-0 gap and stones; levels 5-9 are the paper's
    # levels 0-4 (terrain.yaml's Table IV ramps) over the 1 m pit
    paper = T.TerrainConfig()
    for k in range(5):
        for ours, theirs in ((stage3.gap.gap_m, paper.gap.gap_m),
                             (stage3.stones.stone_size_m, paper.stones.stone_size_m),
                             (stage3.stones.stone_gap_m, paper.stones.stone_gap_m),
                             (stage3.stones.entry_gap_m, paper.stones.entry_gap_m)):
            assert T.level_value(ours, 5 + k) == pytest.approx(T.level_value(theirs, k))
            if ours is stage3.stones.stone_size_m:  # bigger stones at the easy levels (session 18): 1.0 -> 0.6 m
                assert T.level_value(ours, k) == pytest.approx(1.0 - 0.1 * k)
            else:
                assert T.level_value(ours, k) == pytest.approx(T.level_value(theirs, 0)) or ours is stage3.gap.gap_m
        assert T.level_value(stage3.gap.pit_depth_m, 5 + k) == T.level_value(stage3.stones.pit_depth_m, 5 + k) == 1.0
    assert T.level_value(stage3.gap.gap_m, 0) == pytest.approx(0.05)  # the 5 x 5 cm trench
    assert T.level_value(stage3.gap.pit_depth_m, 0) == pytest.approx(0.05)
