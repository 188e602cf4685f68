import numpy as np
import pytest

from jumper_train.curriculum import Curriculum, CurriculumConfig


def make(axes=1, n=3):
    return Curriculum(CurriculumConfig(enabled=True, n_levels=10, axes=axes, promote_after=2, demote_after=2), n,
                      np.random.default_rng(0))


def test_promotes_after_consecutive_successes_and_demotes_after_failures():
    c = make()
    ids = np.array([0, 1])
    c.update(ids, np.array([True, False]), np.array([False, True]))
    assert c.level.tolist() == [0, 0, 0]
    changed = c.update(ids, np.array([True, False]), np.array([False, True]))
    assert c.level.tolist() == [1, 0, 0]  # env 1 is already at level 0: demotion clamps
    assert changed.tolist() == [0, 1]
    for _ in range(2):
        c.update(np.array([0]), np.array([False]), np.array([True]))
    assert c.level[0] == 0


def test_an_unclear_episode_breaks_the_streak():
    c = make()
    c.update(np.array([0]), np.array([True]), np.array([False]))
    c.update(np.array([0]), np.array([False]), np.array([False]))  # survived but made no progress
    c.update(np.array([0]), np.array([True]), np.array([False]))
    assert c.level[0] == 0


def test_top_level_is_kept():
    c = make()
    c.levels[:] = 9
    for _ in range(4):
        c.update(np.array([0]), np.array([True]), np.array([False]))
    assert c.level[0] == 9


def test_solved_top_level_moves_to_a_random_level_when_asked():
    cfg = CurriculumConfig(enabled=True, n_levels=10, axes=2, promote_after=1, demote_after=1,
                           solved_to_random_level=True)
    active = np.tile([True, False], (200, 1))
    c = Curriculum(cfg, 200, np.random.default_rng(0), active)
    c.levels[:, 0] = 9
    c.levels[:100, 0] = 8  # one step below the top: promoted as usual
    changed = c.update(np.arange(200), np.ones(200, bool), np.zeros(200, bool))
    assert (c.levels[:100, 0] == 9).all()
    solved = c.levels[100:]
    assert (solved[:, 1] == 0).all()  # the inactive axis stays at 0
    assert len(np.unique(solved[:, 0])) >= 8 and solved[:, 0].min() >= 0 and solved[:, 0].max() <= 9
    assert set(range(100)) <= set(changed.tolist())
    two_d = Curriculum(cfg, 1, np.random.default_rng(1))
    two_d.levels[0] = [9, 8]  # not solved while one axis is below the top
    two_d.update(np.array([0]), np.array([True]), np.array([False]))
    assert two_d.levels[0].tolist() == [9, 9]


def test_two_axes_grow_alternately_and_shrink_last_raised_first():
    c = make(axes=2, n=1)
    for _ in range(6):
        c.update(np.array([0]), np.array([True]), np.array([False]))
    assert c.levels[0].tolist() == [2, 1]
    assert c.level[0] == 1.5
    c.update(np.array([0]), np.array([False]), np.array([True]))
    c.update(np.array([0]), np.array([False]), np.array([True]))
    assert c.levels[0].tolist() == [1, 1]


def test_state_round_trip():
    c = make()
    c.update(np.array([2]), np.array([True]), np.array([False]))
    d = make()
    d.load_state_dict(c.state_dict())
    assert (d.levels == c.levels).all() and (d.success_streak == c.success_streak).all()


def test_inactive_axis_never_moves():
    active = np.array([[True, False], [True, True]])
    c = Curriculum(CurriculumConfig(enabled=True, n_levels=10, axes=2, promote_after=1, demote_after=1), 2,
                   np.random.default_rng(0), active)
    for _ in range(3):
        c.update(np.array([0, 1]), np.array([True, True]), np.array([False, False]))
    assert c.levels[0].tolist() == [3, 0] and c.level[0] == 3.0  # a 1-D env on a 2-D curriculum
    assert c.levels[1].tolist() == [2, 1] and c.level[1] == 1.5


def test_stepping_stones_2d_tiles(repo_root, small_config):
    """T6 envs sit on the tile of (gap level, stone size level); T5 envs on their 1-D column."""
    import dataclasses

    from jumper_train.env import JumperEnv

    cfg = small_config(repo_root, 3, n_envs=4)
    env_cfg = dataclasses.replace(cfg.env, randomization=dataclasses.replace(cfg.env.randomization, enabled=False))
    env = JumperEnv(env_cfg, 3, seed=0)
    pg = env.playground
    assert pg.kinds[0] == "T5_gap" and pg.kinds[1:] == tuple(f"T6_stones/size{a}" for a in range(10))
    env.curriculum.levels[:] = [[2, 0], [3, 9], [4, 0], [1, 2]]  # envs 0, 2: T5; envs 1, 3: T6
    env.reset()
    xy = env.origin_w[:, :2]
    assert np.allclose(xy[0], pg.origins_xy_m[2, 0]) and np.allclose(xy[2], pg.origins_xy_m[4, 0])
    assert np.allclose(xy[1], pg.origins_xy_m[3, 1 + 9]) and np.allclose(xy[3], pg.origins_xy_m[1, 1 + 2])
    size = pg.tiles[3][1 + 9].features["stone_size_m"]
    assert size < pg.tiles[3][1].features["stone_size_m"]  # the size column really holds smaller stones
    assert pg.tiles[3][1 + 9].features["entry_gap_m"] == pg.tiles[3][1].features["entry_gap_m"]


def test_stepping_stones_2d_border_wraps_the_stacked_columns():
    import dataclasses

    from jumper_sim.terrain import TerrainConfig
    from jumper_train.stones2d import make_stones_2d_playground

    cfg = TerrainConfig(tile_size_x_m=4.0, tile_size_y_m=4.0, goal_length_m=0.5)
    cfg = dataclasses.replace(cfg, gap=dataclasses.replace(cfg.gap, start_platform_m=1.0),
                              stones=dataclasses.replace(cfg.stones, start_platform_m=1.0))
    plain = make_stones_2d_playground(("T5_gap", "T6_stones"), 2, 0, cfg)
    bordered = make_stones_2d_playground(("T5_gap", "T6_stones"), 2, 0, dataclasses.replace(cfg, border_m=1.0))
    n = round(1.0 / cfg.resolution_m)
    np.testing.assert_array_equal(bordered.height_field.heights_m[n:-n, n:-n], plain.height_field.heights_m)
    np.testing.assert_array_equal(bordered.origins_xy_m, plain.origins_xy_m)
    assert bordered.height_field.heights_m[:n].max() == 0.0 and bordered.height_field.heights_m[:, -n:].min() == 0.0


def test_training_logs_level_and_success_per_kind(repo_root, tmp_path, small_config):
    import dataclasses

    from jumper_train.runner import Runner

    cfg = small_config(repo_root, 2, n_envs=4, iterations=1, patch_len=5)
    env = dataclasses.replace(cfg.env, curriculum=dataclasses.replace(cfg.env.curriculum, n_levels=2, init_max_level=1),
                              terrain=dataclasses.replace(cfg.env.terrain, kinds=("T3_rough", "T5_gap"),
                                                          kind_weights=()))
    from jumper_train.config import with_overrides

    cfg = with_overrides(dataclasses.replace(cfg, env=env), baseline="scratch")  # no guide needed to log
    runner = Runner(cfg, tmp_path / "run", progress=False)
    runner.learn()
    row = runner.logger.history[-1]
    levels = runner.env.curriculum.level
    assert row["curriculum_kind/T3_rough"] == levels[runner.env.kind_ids == 0].mean()
    assert row["curriculum_kind/T5_gap"] == levels[runner.env.kind_ids == 1].mean()


def test_per_kind_success_also_counts_the_moving_episodes_alone():
    """A zero-command episode passes by standing still, also on a gap tile: the moving-only rate shows the tracks."""
    from jumper_train.runner import kind_success_stats

    episodes = ([{"kind": "T5_gap", "success": True, "standing": True}] * 3
                + [{"kind": "T5_gap", "success": False, "standing": False}] * 3
                + [{"kind": "T5_gap", "success": True, "standing": False}]
                + [{"kind": "T3_rough", "success": True, "standing": True}])
    stats = kind_success_stats(episodes, ("T3_rough", "T4_slope", "T5_gap"))
    assert stats["success_kind/T5_gap"] == pytest.approx(4 / 7)
    assert stats["success_moving_kind/T5_gap"] == pytest.approx(1 / 4)
    assert stats["success_kind/T3_rough"] == 1.0 and "success_moving_kind/T3_rough" not in stats
    assert not any("T4_slope" in key for key in stats)  # no episode finished there


def test_per_kind_endings_share_the_kinds_episodes():
    from jumper_train.runner import kind_success_stats

    episodes = ([{"kind": "T6_stones", "success": False, "ended_by": ["illegal_contact", "bad_orientation"]}] * 2
                + [{"kind": "T6_stones", "success": True, "ended_by": ["goal_reached"]}] * 2
                + [{"kind": "T5_gap", "success": False, "ended_by": ["time_out"]}])
    stats = kind_success_stats(episodes, ("T5_gap", "T6_stones"), ("illegal_contact", "goal_reached", "time_out"))
    assert stats["ended_kind/T6_stones/illegal_contact"] == 0.5 and stats["ended_kind/T6_stones/goal_reached"] == 0.5
    assert stats["ended_kind/T6_stones/time_out"] == 0.0 and stats["ended_kind/T5_gap/time_out"] == 1.0
    assert "ended_kind/T5_gap/bad_orientation" not in stats  # only the endings asked for
