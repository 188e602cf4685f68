import pytest
import torch

from jumper_train.gae import compute_gae

GAMMA, LAM = 0.9, 0.8
R = torch.tensor([[1.0], [2.0], [3.0]])
V = torch.tensor([[0.5], [1.0], [1.5]])
LAST = torch.tensor([2.0])


def run(dones, timeout_values):
    return compute_gae(R, V, torch.tensor(dones).reshape(3, 1), torch.tensor(timeout_values).reshape(3, 1),
                       LAST, GAMMA, LAM)


def test_no_episode_end_matches_hand_values():
    adv, ret = run([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    # delta2 = 3 + .9*2 - 1.5 = 3.3; delta1 = 2 + .9*1.5 - 1 = 2.35; delta0 = 1 + .9*1 - .5 = 1.4; gl = .72
    assert adv.squeeze().tolist() == pytest.approx([1.4 + 0.72 * (2.35 + 0.72 * 3.3), 2.35 + 0.72 * 3.3, 3.3])
    assert torch.allclose(ret, adv + V)


def test_termination_cuts_bootstrap_and_trace():
    adv, _ = run([0.0, 1.0, 0.0], [0.0, 0.0, 0.0])
    # step 1 ends the episode: delta1 = 2 - 1 = 1; step 0 still sees V(s1) and A1
    assert adv.squeeze().tolist() == pytest.approx([1.4 + 0.72 * 1.0, 1.0, 3.3])


def test_timeout_bootstraps_terminal_state_value():
    adv, _ = run([0.0, 1.0, 0.0], [0.0, 4.0, 0.0])
    # time-out at step 1 with V(terminal) = 4: delta1 = 2 + .9*4 - 1 = 4.6
    assert adv.squeeze().tolist() == pytest.approx([1.4 + 0.72 * 4.6, 4.6, 3.3])


def test_envs_are_independent():
    r = torch.cat([R, 2 * R], dim=1)
    v = torch.cat([V, V], dim=1)
    d = torch.zeros(3, 2)
    d[1, 1] = 1.0
    adv, _ = compute_gae(r, v, d, torch.zeros(3, 2), torch.tensor([2.0, 2.0]), GAMMA, LAM)
    solo, _ = run([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert torch.allclose(adv[:, 0], solo[:, 0])
    assert not torch.allclose(adv[:, 1], 2 * solo[:, 0])
