"""The shared observation builder: values, order, scale/clip, history, batch vs single, configure-time errors."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from jumper_policy.contract import GridSpec, ObservationTerm
from jumper_policy.observations import (
    TERMS,
    ObservationBuilder,
    ObservationConfigError,
    ObservationInputs,
    action_to_joint_targets,
    build_observation,
    projected_gravity,
)


def _quat_to_matrix(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _random_inputs(rng, n, contract):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return ObservationInputs(
        base_ang_vel_b=rng.normal(size=(n, 3)),
        base_quat_wxyz=q,
        base_lin_vel_b=rng.normal(size=(n, 3)),
        joint_pos=rng.normal(size=(n, 12)),
        joint_vel=rng.normal(size=(n, 12)) * 10,
        last_action=rng.normal(size=(n, 12)),
        velocity_command=rng.normal(size=(n, 3)),
        goal_b=rng.normal(size=(n, 3)),
        height_body=rng.normal(size=(n, contract.height_grid_body.n_points)),
        height_foot=rng.normal(size=(n, contract.height_grid_foot.n_points)),
    )


def test_projected_gravity_matches_rotation_matrix():
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        expected = _quat_to_matrix(q).T @ np.array([0.0, 0.0, -1.0])
        assert np.allclose(projected_gravity(q), expected, atol=1e-12)
    # nose pitched straight down (rotation +90 deg about y): gravity points along body +x
    half = np.pi / 4
    assert np.allclose(projected_gravity(np.array([np.cos(half), 0.0, np.sin(half), 0.0])), [1.0, 0.0, 0.0])


def test_values_and_order_by_hand(contract):
    rng = np.random.default_rng(1)
    inp = _random_inputs(rng, 2, contract)
    obs = ObservationBuilder.from_contract(contract).build(inp)
    assert obs.dtype == np.float32 and obs.shape == (2, contract.obs_dim)
    default = np.asarray(contract.default_joint_pos)
    expected = np.concatenate([
        inp.base_ang_vel_b * 0.25,
        projected_gravity(inp.base_quat_wxyz),
        inp.velocity_command,
        inp.joint_pos - default,
        inp.joint_vel * 0.05,
        inp.last_action,
        np.clip(-inp.height_body - 0.5, -1, 1),
        np.clip(-inp.height_foot - 0.5, -1, 1),
    ], axis=1)
    assert np.allclose(obs, expected, atol=1e-6)


def test_heightmap_term_offset_and_clip(contract):
    # terrain 0.3 m below the base -> 0.3 - 0.5 = -0.2; far below -> clipped to 1
    term = ObservationTerm("height_body", 2, clip=1.0, params=(("offset_m", 0.5),))
    obs = build_observation([term], ObservationInputs(height_body=np.array([[-0.3, -5.0]])), contract.default_joint_pos,
                            grid_body=GridSpec(1, 2, 0.1))
    assert np.allclose(obs, [[-0.2, 1.0]])


def test_goal_command_is_seen_at_most_max_distance_m_away_along_its_direction(contract):
    goals = np.array([[3.0, 4.0, 5.0], [6.0, 8.0, 10.0], [0.0, -20.0, 20.0], [0.0, 0.0, 0.0]])
    plain = build_observation([ObservationTerm("goal_command", 3)], ObservationInputs(goal_b=goals),
                              contract.default_joint_pos)
    assert np.allclose(plain, goals)  # the default: as it is
    term = ObservationTerm("goal_command", 3, params=(("max_distance_m", 8.0),))
    obs = build_observation([term], ObservationInputs(goal_b=goals), contract.default_joint_pos)
    # nearer than 8 m: unchanged; further: 8 m along the same direction (dx, dy scaled with the distance)
    assert np.allclose(obs, [[3.0, 4.0, 5.0], [4.8, 6.4, 8.0], [0.0, -8.0, 8.0], [0.0, 0.0, 0.0]])
    single = ObservationBuilder([term], contract.default_joint_pos).build(ObservationInputs.single(goal_b=goals[1]))
    assert np.allclose(single, [[4.8, 6.4, 8.0]])


def test_batch_equals_single(contract):
    rng = np.random.default_rng(2)
    batch = _random_inputs(rng, 5, contract)
    builder = ObservationBuilder.from_contract(contract)
    all_obs = builder.build(batch)
    for i in range(5):
        single = ObservationInputs.single(**{k: getattr(batch, k)[i] for k in batch.__dataclass_fields__})
        assert np.array_equal(builder.build(single)[0], all_obs[i])


def test_history_stacks_oldest_first_and_resets_per_env():
    terms = (ObservationTerm("base_ang_vel", 3, history=3), ObservationTerm("last_action", 12))
    builder = ObservationBuilder(terms, np.zeros(12))
    assert builder.obs_dim == 9 + 12
    hist = builder.make_history(2)
    frames = [np.full((2, 3), float(k)) for k in range(1, 6)]
    act = np.zeros((2, 12))
    out = builder.build(ObservationInputs(base_ang_vel_b=frames[0], last_action=act), hist)
    assert np.allclose(out[:, :9], [[1] * 9] * 2)  # a fresh history is filled with the first value
    for k in range(1, 4):
        out = builder.build(ObservationInputs(base_ang_vel_b=frames[k], last_action=act), hist)
    assert np.allclose(out[0, :9], [2, 2, 2, 3, 3, 3, 4, 4, 4])
    hist.reset([1])
    out = builder.build(ObservationInputs(base_ang_vel_b=frames[4], last_action=act), hist)
    assert np.allclose(out[0, :9], [3, 3, 3, 4, 4, 4, 5, 5, 5])
    assert np.allclose(out[1, :9], [5] * 9)
    with pytest.raises(ValueError, match="ObservationHistory"):
        builder.build(ObservationInputs(base_ang_vel_b=frames[0], last_action=act))


def test_unknown_terms_and_params_fail_at_configure_time(contract):
    with pytest.raises(ObservationConfigError) as err:
        ObservationBuilder([ObservationTerm("joint_torque", 12), ObservationTerm("joint_vel", 12, params=(("gain", 2.0),))],
                           contract.default_joint_pos)
    text = str(err.value)
    assert "unknown observation term 'joint_torque'" in text and "unknown params ['gain']" in text
    for name in TERMS:
        assert name in text
    assert set(TERMS) == {"base_ang_vel", "projected_gravity", "velocity_command", "goal_command", "joint_pos_rel",
                          "joint_vel", "last_action", "base_lin_vel", "height_body", "height_foot"}


def test_missing_or_misshaped_inputs_name_the_field(contract):
    builder = ObservationBuilder.from_contract(contract)
    inp = _random_inputs(np.random.default_rng(3), 1, contract)
    with pytest.raises(ValueError, match="inputs.velocity_command, got None"):
        builder.build(dataclasses.replace(inp, velocity_command=None))
    with pytest.raises(ValueError, match=r"inputs.joint_vel has shape \(1, 11\)"):
        builder.build(dataclasses.replace(inp, joint_vel=np.zeros((1, 11))))
    with pytest.raises(ValueError, match=r"inputs.joint_vel has shape \(2, 12\), expected \(1, 12\)"):
        builder.build(dataclasses.replace(inp, joint_vel=np.zeros((2, 12))))


def test_action_to_joint_targets(contract):
    action = np.array([1.0] * 6 + [-200.0] * 6)
    q = action_to_joint_targets(contract, action)
    default = np.asarray(contract.default_joint_pos)
    assert np.allclose(q[:6], default[:6] + 0.25)
    assert np.allclose(q[6:], default[6:] - 0.25 * 100.0)  # clipped at action_clip = 100
    assert action_to_joint_targets(contract, np.zeros((3, 12))).shape == (3, 12)


def test_direct_path_equals_per_term_path_bit_for_bit(contract):
    """build() writes terms straight into the output; term_values() (the history path) must give the same bits."""
    builder = ObservationBuilder.from_contract(contract)
    inp = _random_inputs(np.random.default_rng(4), 7, contract)
    direct = builder.build(inp)
    per_term = np.concatenate(builder.term_values(inp), axis=1)
    assert direct.dtype == per_term.dtype == np.float32
    assert np.array_equal(direct, per_term)
    hist = builder.make_history(7)
    assert np.array_equal(builder.build(inp, hist), direct)  # history 1 everywhere: history changes nothing


def test_projected_gravity_one_equals_batched():
    from jumper_policy.observations import projected_gravity_one

    q = np.random.default_rng(5).normal(size=(10, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    assert np.allclose([projected_gravity_one(x) for x in q], projected_gravity(q), atol=1e-15)


def test_build_into_a_given_buffer(contract):
    builder = ObservationBuilder.from_contract(contract)
    inp = _random_inputs(np.random.default_rng(6), 1, contract)
    buf = np.full((1, contract.obs_dim), np.nan, dtype=np.float32)
    out = builder.build(inp, out=buf)
    assert out is buf and np.array_equal(buf, builder.build(inp))
