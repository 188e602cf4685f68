import copy

import torch

from jumper_train.networks import ActorCritic, NetworkConfig, average_actor


def _net(seed: int) -> ActorCritic:
    torch.manual_seed(seed)
    return ActorCritic(5, 7, 3, NetworkConfig(actor_hidden=(4,), critic_hidden=(4,)))


def test_average_actor_moves_the_weights_part_way_and_copies_the_normaliser():
    learner, average = _net(0), _net(1).policy_module()
    learner.actor_normalizer.update(torch.randn(10, 5) * 3.0 + 1.0)
    before = [p.clone() for p in average.actor.parameters()]
    learner_before = copy.deepcopy(learner.state_dict())
    average_actor(average, learner.policy_module(), 0.75)
    for old, cur, new in zip(before, learner.actor.parameters(), average.actor.parameters(), strict=True):
        torch.testing.assert_close(new, 0.75 * old + 0.25 * cur)
    for name in ("mean", "var", "count"):
        assert torch.equal(getattr(average.normalizer, name), getattr(learner.actor_normalizer, name)), name
    # the learner is left as it was, and the average holds its own tensors (a later learner step does not move it)
    for key, value in learner.state_dict().items():
        assert torch.equal(value, learner_before[key]), key
    with torch.no_grad():
        next(learner.actor.parameters()).add_(1.0)
        learner.actor_normalizer.mean.add_(1.0)
    torch.testing.assert_close(next(average.actor.parameters()),
                               0.75 * before[0] + 0.25 * (next(learner.actor.parameters()) - 1.0))
    assert not torch.equal(average.normalizer.mean, learner.actor_normalizer.mean)
