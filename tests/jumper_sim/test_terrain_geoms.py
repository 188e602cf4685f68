"""Box collision terrains (collision: boxes): the same standable surface as the HeightField, pits stay pits, rough
ground stays an exact hfield, the robot's contact sensors see the boxes, and the default stays one hfield."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from jumper_sim import robot
from jumper_sim import terrain as T
from jumper_sim.batch import BatchedSim
from jumper_sim.config import ConfigError, PhysicsConfig
from jumper_sim.model import ModelIndex, build_model, home_qpos
from jumper_sim.terrain_geoms import add_terrain_geoms, plan_collision

PHYSICS = PhysicsConfig()
Z_TOP = 5.0


def _ray_heights(model: mujoco.MjModel, xy: np.ndarray) -> np.ndarray:
    """World z where a ray straight down from Z_TOP first hits a static geom (robot parked far away)."""
    data = mujoco.MjData(model)
    data.qpos[:] = home_qpos(model, xy=(1e4, 1e4))
    mujoco.mj_forward(model, data)
    geomid = np.zeros(1, dtype=np.int32)
    down = np.array([0.0, 0.0, -1.0])
    out = np.empty(len(xy))
    for i, (x, y) in enumerate(xy):
        dist = mujoco.mj_ray(model, data, np.array([x, y, Z_TOP]), down, None, 1, -1, geomid)
        assert dist >= 0.0, f"ray at ({x:.3f}, {y:.3f}) missed the terrain"
        out[i] = Z_TOP - dist
    return out


def _points_in_cells(field: T.HeightField, cells: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """n random world points strictly inside random cells (r, c) of `cells` (bool, (rows-1, cols-1))."""
    r, c = np.nonzero(cells)
    assert r.size, "no cells of that class"
    pick = rng.integers(0, r.size, size=n)
    frac = rng.uniform(0.02, 0.98, size=(n, 2))
    res = field.resolution_m
    x = field.origin_xy_m[0] + (c[pick] + frac[:, 0]) * res
    y = field.origin_xy_m[1] + (r[pick] + frac[:, 1]) * res
    return np.stack([x, y], axis=1)


def _cell_corners(field: T.HeightField) -> tuple[np.ndarray, np.ndarray]:
    h = field.heights_m
    corners = np.stack([h[:-1, :-1], h[:-1, 1:], h[1:, :-1], h[1:, 1:]])
    return corners.min(axis=0), corners.max(axis=0)


def _standable(field: T.HeightField) -> np.ndarray:
    """Cells a foot can stand on: flat cells, and planar cells no steeper than 45 deg (slopes)."""
    lo, hi = _cell_corners(field)
    h = field.heights_m.astype(np.float64)
    planar = np.abs(h[:-1, :-1] + h[1:, 1:] - h[:-1, 1:] - h[1:, :-1]) < 1e-6
    return planar & (hi - lo <= field.resolution_m * 1.0001)


@pytest.mark.parametrize("level", [0, 5, 9])
@pytest.mark.parametrize("kind", ["T4_stairs", "T4_slope", "T5_gap", "T6_stones"])
def test_boxes_reproduce_the_standable_surface(kind, level):
    field = T.make_terrain(kind, level, seed=3).height_field
    model = build_model(PHYSICS, field, collision="boxes")
    types = model.geom_type[ModelIndex.of(model).terrain_geoms]
    assert not np.any(types == mujoco.mjtGeom.mjGEOM_HFIELD), "these kinds are flat pieces: no hfield needed"
    assert np.all(types == mujoco.mjtGeom.mjGEOM_BOX)
    assert types.size < 400, types.size
    rng = np.random.default_rng(level)
    xy = _points_in_cells(field, _standable(field), 300, rng)
    np.testing.assert_allclose(_ray_heights(model, xy), field.sample(xy), atol=1e-3)


@pytest.mark.parametrize("kind", ["T5_gap", "T6_stones"])
def test_gaps_stay_pits(kind):
    terrain = T.make_terrain(kind, 9, seed=1)
    field = terrain.height_field
    model = build_model(PHYSICS, terrain, collision="boxes")
    lo, hi = _cell_corners(field)
    pit = hi <= -terrain.features["pit_depth_m"] + 1e-6
    xy = _points_in_cells(field, pit, 200, np.random.default_rng(0))
    np.testing.assert_allclose(_ray_heights(model, xy), -terrain.features["pit_depth_m"], atol=1e-3)
    # the gap width between the top edges is kept: just inside the pit of the first gap, the ray falls to the pit
    if kind == "T5_gap":
        x_edge = field.origin_xy_m[0] + terrain.features["first_gap_x_local_m"]
        probe = np.array([[x_edge - 0.005, 0.0], [x_edge + 0.005, 0.0],
                          [x_edge + terrain.features["gap_m"] - 0.005, 0.0],
                          [x_edge + terrain.features["gap_m"] + 0.005, 0.0]])
        np.testing.assert_allclose(_ray_heights(model, probe), [0.0, -1.0, -1.0, 0.0], atol=1e-6)


def test_rough_ground_stays_an_exact_coarser_hfield():
    field = T.make_terrain("T3_rough", 9, seed=2).height_field
    plan = plan_collision(field)
    assert plan.hfields, "rough ground needs an hfield"
    assert max(plan.hfield_strides) == 4, "the 0.1 m noise lattice fits a 0.1 m hfield exactly"
    model = build_model(PHYSICS, field, collision="boxes")
    xy = _points_in_cells(field, np.ones((field.n_rows_y - 1, field.n_cols_x - 1), bool), 400,
                          np.random.default_rng(5))
    np.testing.assert_allclose(_ray_heights(model, xy), field.sample(xy), atol=1e-3)


def test_playground_boxes_merge_tiles_and_match_the_field():
    cfg = T.TerrainConfig(collision="boxes")
    playground = T.make_playground(("T4_stairs", "T5_gap", "T6_stones"), n_levels=3, seed=0, cfg=cfg)
    field = playground.height_field
    assert field.collision == "boxes"
    model = build_model(PHYSICS, playground)  # the option rides on the HeightField
    index = ModelIndex.of(model)
    n_tiles = 9
    # the pit and the stairs' ground are shared boxes across tiles; the stones dominate
    assert index.terrain_geoms.size < 300 * n_tiles
    assert index.terrain_geom == index.terrain_geoms[0]
    xy = _points_in_cells(field, _standable(field), 400, np.random.default_rng(7))
    np.testing.assert_allclose(_ray_heights(model, xy), field.sample(xy), atol=1e-3)


def test_hfield_on_request_and_bad_modes_are_refused():
    assert T.TerrainConfig().collision == "boxes"  # the default, as the trainer's stage configs
    terrain = T.make_terrain("T4_stairs", 5, cfg=T.TerrainConfig(collision="hfield"))
    assert terrain.height_field.collision == "hfield"
    model = build_model(PHYSICS, terrain)
    index = ModelIndex.of(model)
    assert index.terrain_geoms.tolist() == [index.terrain_geom]
    assert model.geom_type[index.terrain_geom] == mujoco.mjtGeom.mjGEOM_HFIELD
    assert model.nhfield == 1
    with pytest.raises(ConfigError, match="collision"):
        T.TerrainConfig(collision="mesh")
    with pytest.raises(ValueError, match="collision 'mesh'"):
        build_model(PHYSICS, terrain, collision="mesh")
    with pytest.raises(ValueError, match="allowed: hfield, boxes"):
        T.HeightField(np.zeros((2, 2)), 0.1, (0.0, 0.0), collision="planes")


def test_contact_sensors_see_the_boxes():
    # stand on the stairs' top landing and lie upside down on the start platform: feet and base touch boxes
    terrain = T.make_terrain("T4_stairs", 9, seed=0, cfg=T.TerrainConfig(collision="boxes"))
    model = build_model(PHYSICS, terrain)
    index = ModelIndex.of(model)
    assert index.terrain_geoms.size > 1
    assert np.all(model.geom_type[index.terrain_geoms] == mujoco.mjtGeom.mjGEOM_BOX)
    sim = BatchedSim(model, n_envs=2, n_threads=1, decimation=PHYSICS.decimation)
    top = terrain.features["top_height_m"]
    field = terrain.height_field
    heights = field.heights_m[field.n_rows_y // 2]
    x_top = field.origin_xy_m[0] + field.resolution_m * (np.flatnonzero(np.isclose(heights, top)).mean())
    standing = home_qpos(model, xy=(x_top, 0.0), z=top + robot.DEFAULT_BASE_HEIGHT_M)
    flipped = home_qpos(model, xy=(0.0, 0.0), z=0.25)
    flipped[index.root_qpos + 3:index.root_qpos + 7] = (0.0, 1.0, 0.0, 0.0)  # 180 deg about x
    sim.set_state(np.arange(2), np.stack([standing, flipped]))
    base_group = 0  # robot.CONTACT_GROUP_NAMES[0] is the base
    assert robot.CONTACT_GROUP_NAMES[base_group] == "base"
    seen_feet = np.zeros(4, bool)
    seen_base = False
    for _ in range(50):
        sim.step(np.tile(robot.DEFAULT_JOINT_POS, (2, 1)))
        seen_feet |= sim.foot_contact[0]
        seen_base |= bool(sim.forbidden_contact[1, base_group])
    assert seen_feet.all(), seen_feet
    assert seen_base
    assert not sim.forbidden_contact[0].any()
    # standing on the landing, not sunk into or floating above it
    assert abs(sim.base_pos_w[0, 2] - top - 0.21) < 0.04, sim.base_pos_w[0, 2] - top


def test_box_budget_hands_the_densest_blocks_back_to_hfield():
    # stepping stones at level 9 need ~240 boxes per tile; with a budget of 150 the densest 2 m blocks become hfield,
    # and the surface is still the HeightField's everywhere a foot can stand
    playground = T.make_playground(("T5_gap", "T6_stones"), n_levels=2, seed=4)
    field = playground.height_field
    full = plan_collision(field)
    budget = plan_collision(field, max_boxes=150)
    assert not full.hfields and full.box_pos.shape[0] > 150
    assert budget.hfields and budget.box_pos.shape[0] <= 150
    spec = mujoco.MjSpec()
    add_terrain_geoms(spec, field, max_boxes=150)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    xy = _points_in_cells(field, _standable(field), 300, np.random.default_rng(11))
    geomid = np.zeros(1, dtype=np.int32)
    hit = np.array([Z_TOP - mujoco.mj_ray(model, data, np.array([x, y, Z_TOP]), np.array([0.0, 0.0, -1.0]), None, 1,
                                          -1, geomid) for x, y in xy])
    np.testing.assert_allclose(hit, field.sample(xy), atol=1e-3)
    with pytest.raises(ValueError, match="max_boxes"):
        plan_collision(field, max_boxes=0)
