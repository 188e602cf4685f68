import numpy as np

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
