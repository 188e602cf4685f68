"""Heightmaps: grid geometry and ordering, yaw alignment, and equality with mujoco.mj_ray to 1 mm."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import yaml

from jumper_sim import heightmap as H
from jumper_sim import terrain as T
from jumper_sim.config import ConfigError

BODY = H.HeightmapConfig().body
FOOT = H.HeightmapConfig().foot


def ray_down(model: mujoco.MjModel, data: mujoco.MjData, xy: np.ndarray, z_top: float) -> np.ndarray:
    geomid = np.zeros(1, dtype=np.int32)
    down = np.array([0.0, 0.0, -1.0])
    flat = xy.reshape(-1, 2)
    out = np.empty(len(flat))
    for i, (x, y) in enumerate(flat):
        dist = mujoco.mj_ray(model, data, np.array([x, y, z_top]), down, None, True, -1, geomid)
        assert dist >= 0.0, f"ray at ({x}, {y}) missed"
        out[i] = z_top - dist
    return out.reshape(xy.shape[:-1])


def test_grid_points_order_and_extent():
    spec = H.GridSpec(rows=3, cols=2, resolution_m=0.5, offset_x_m=1.0)
    np.testing.assert_allclose(spec.local_points_xy(),
                               [[0.5, -0.25], [0.5, 0.25], [1.0, -0.25], [1.0, 0.25], [1.5, -0.25], [1.5, 0.25]])
    body = BODY.local_points_xy()
    assert body.shape == (187, 2)
    np.testing.assert_allclose(body[0], [-0.8, -0.5])      # rear right
    np.testing.assert_allclose(body[-1], [0.8, 0.5])       # front left
    np.testing.assert_allclose(body[BODY.cols], [-0.7, -0.5])  # next row: one step forward
    assert FOOT.n_points == 81


def test_grid_turns_with_yaw():
    spec = H.GridSpec(rows=3, cols=1, resolution_m=1.0)
    world = H.grid_points_world(np.array([[10.0, 5.0], [0.0, 0.0]]), np.array([np.pi / 2, 0.0]), spec)
    # facing +y: the front point (last row) is 1 m along +y of the centre
    np.testing.assert_allclose(world[0], [[10.0, 4.0], [10.0, 5.0], [10.0, 6.0]], atol=1e-12)
    np.testing.assert_allclose(world[1], [[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize("kind", ["T3_rough", "T4_stairs", "T5_gap", "T6_stones"])
def test_sample_grid_equals_mj_ray(kind):
    terrain = T.make_terrain(kind, 9, seed=7)
    field = terrain.height_field
    spec = mujoco.MjSpec()
    T.add_hfield_to_spec(spec, field)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(3)
    n = 6
    centres = np.stack([rng.uniform(0.5, 6.0, n), rng.uniform(-3.0, 3.0, n)], axis=-1)
    yaw = rng.uniform(-np.pi, np.pi, n)
    z_top = float(field.heights_m.max()) + 1.0
    for grid in (BODY, FOOT):
        heights = H.sample_grid(field, centres, yaw, grid)
        assert heights.shape == (n, grid.n_points)
        expected = ray_down(model, data, H.grid_points_world(centres, yaw, grid), z_top)
        np.testing.assert_allclose(heights, expected, atol=1e-3, err_msg=f"{kind}: heightmap differs from mj_ray")


def test_relative_heights_are_terrain_minus_base():
    field = T.make_terrain("T4_stairs", 9).height_field
    centres = np.array([[2.0, 0.0], [0.0, 0.0]])  # the stairs begin 1.5 m ahead of the spawn point
    yaw = np.zeros(2)
    base_z = np.array([1.0, 0.3])
    rel = H.sample_grid_relative(field, centres, yaw, base_z, BODY)
    assert rel.dtype == np.float32 and rel.shape == (2, 187)
    np.testing.assert_allclose(rel, H.sample_grid(field, centres, yaw, BODY) - base_z[:, None], atol=1e-6)
    # on the flat start platform, 0.3 m above it: every point reads -0.3
    np.testing.assert_allclose(rel[1], -0.3, atol=1e-6)
    # on the stairs facing up them, the front rows are higher than the rear rows
    grid = rel[0].reshape(BODY.rows, BODY.cols)
    assert grid[-1].mean() > grid[0].mean()


def test_bad_shapes_are_rejected():
    field = T.make_terrain("T1_balancing", 0).height_field
    with pytest.raises(ValueError, match=r"centre_xy must be \(N, 2\)"):
        H.sample_grid(field, np.zeros(2), np.zeros(1), BODY)
    with pytest.raises(ValueError, match=r"yaw must be \(N,\)"):
        H.sample_grid(field, np.zeros((3, 2)), np.zeros(2), BODY)
    with pytest.raises(ValueError, match=r"base_z must be \(N,\)"):
        H.sample_grid_relative(field, np.zeros((3, 2)), np.zeros(3), np.zeros(4), BODY)
    with pytest.raises(ConfigError, match="rows"):
        H.GridSpec(rows=0, cols=3, resolution_m=0.1)
    with pytest.raises(ConfigError, match="resolution_m"):
        H.GridSpec(rows=3, cols=3, resolution_m=-0.1)


def test_config_from_yaml(repo_root, tmp_path):
    cfg = H.load_heightmap_config(repo_root / "config" / "terrain.yaml")
    assert cfg == H.HeightmapConfig()
    assert (cfg.body.rows, cfg.body.cols, cfg.body.resolution_m) == (17, 11, 0.1)
    data = yaml.safe_load((repo_root / "config" / "terrain.yaml").read_text())
    data["heightmaps"]["foot"]["radius_m"] = 0.2
    path = tmp_path / "terrain.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"foot\.radius_m: unknown key.*rows, cols"):
        H.load_heightmap_config(path)


def test_any_spec_with_the_five_fields_works():
    """The policy contract carries its own GridSpec (jumper_policy may not be imported here): same fields, same grid."""
    import collections

    ContractGrid = collections.namedtuple("ContractGrid", "rows cols resolution_m offset_x_m offset_y_m")
    field = T.make_terrain("T3_rough", 9, seed=1).height_field
    centres, yaw = np.array([[3.0, 0.5]]), np.array([0.3])
    np.testing.assert_array_equal(H.sample_grid(field, centres, yaw, ContractGrid(9, 9, 0.05, 0.1, 0.0)),
                                  H.sample_grid(field, centres, yaw, H.GridSpec(9, 9, 0.05, 0.1, 0.0)))
    with pytest.raises(TypeError, match="rows, cols, resolution_m"):
        H.sample_grid(field, centres, yaw, object())


def test_many_robots_in_several_passes_match_one_by_one():
    field = T.make_terrain("T6_stones", 5, seed=2).height_field
    rng = np.random.default_rng(5)
    n = 300  # more robots than one pass holds for the body grid
    centres = np.stack([rng.uniform(0.0, 6.0, n), rng.uniform(-3.0, 3.0, n)], axis=-1)
    yaw = rng.uniform(-np.pi, np.pi, n)
    batched = H.sample_grid(field, centres, yaw, BODY)
    single = np.concatenate([H.sample_grid(field, centres[i:i + 1], yaw[i:i + 1], BODY) for i in range(n)])
    np.testing.assert_array_equal(batched, single)
    np.testing.assert_array_equal(batched, field.sample(H.grid_points_world(centres, yaw, BODY)))
