import pytest
import torch

from jumper_train.gae import compute_gae
from jumper_train.networks import ActorCritic, NetworkConfig
from jumper_train.ppo import PPO, PPOConfig
from jumper_train.storage import RolloutStorage

T, N, OBS, ACT = 4, 8, 5, 3
NET = NetworkConfig(actor_hidden=(16,), critic_hidden=(16,))


def make_storage(seed, guide_action_offset=0.0, learner_mask=None):
    g = torch.Generator().manual_seed(seed)
    s = RolloutStorage(T, N, OBS, OBS, ACT)
    mask = torch.ones(T, N) if learner_mask is None else learner_mask
    for t in range(T):
        obs = torch.randn(N, OBS, generator=g)
        actions = torch.randn(N, ACT, generator=g) + guide_action_offset * (1 - mask[t]).unsqueeze(1)
        s.add(obs=obs, critic_obs=obs, actions=actions, mean=torch.zeros(N, ACT), std=torch.ones(N, ACT),
              log_prob=torch.randn(N, generator=g) - 2.0 * guide_action_offset * (1 - mask[t]),
              values=torch.zeros(N), rewards=torch.randn(N, generator=g), dones=torch.zeros(N),
              timeout_values=torch.zeros(N), learner_mask=mask[t])
    s.advantages, s.returns = compute_gae(s.rewards, s.values, s.dones, s.timeout_values, torch.zeros(N), 0.99, 0.95)
    return s


def fresh_ppo():
    torch.manual_seed(3)
    return PPO(ActorCritic(OBS, OBS, ACT, NET), PPOConfig(schedule="fixed"))


def test_guide_samples_do_not_move_the_actor():
    """Two batches that differ only in the guide samples' actions and log-probs train the actor identically."""
    mask = torch.ones(T, N)
    mask[:2, :3] = 0.0  # the first two steps of three envs were guide steps
    a, b = fresh_ppo(), fresh_ppo()
    a.update(make_storage(0, 0.0, mask), torch.Generator().manual_seed(1))
    b.update(make_storage(0, 5.0, mask), torch.Generator().manual_seed(1))
    for (name, pa), pb in zip(a.policy.actor.named_parameters(), b.policy.actor.parameters()):
        assert torch.allclose(pa, pb, atol=1e-6), f"actor parameter {name} depends on guide actions"
    assert torch.allclose(a.policy.log_std, b.policy.log_std, atol=1e-6)


def test_unmasked_samples_do_move_the_actor():
    """Control for the test above: the same difference on learner samples changes the actor."""
    a, b = fresh_ppo(), fresh_ppo()
    mask_all = torch.ones(T, N)
    a.update(make_storage(0, 0.0, mask_all), torch.Generator().manual_seed(1))
    sb = make_storage(0, 0.0, mask_all)
    sb.actions += 5.0
    b.update(sb, torch.Generator().manual_seed(1))
    diffs = [(pa - pb).detach().abs().max().item() for pa, pb in zip(a.policy.actor.parameters(), b.policy.actor.parameters())]
    assert max(diffs) > 1e-4


def test_critic_learns_from_guide_steps():
    mask = torch.zeros(T, N)
    p = fresh_ppo()
    before = [x.clone() for x in p.policy.critic.parameters()]
    actor_before = [x.clone() for x in p.policy.actor.parameters()]
    p.update(make_storage(0, 0.0, mask), torch.Generator().manual_seed(1))
    assert any(not torch.allclose(a, b) for a, b in zip(before, p.policy.critic.parameters()))
    assert all(torch.allclose(a, b) for a, b in zip(actor_before, p.policy.actor.parameters()))


def test_guide_imitation_pulls_the_actor_towards_the_guide():
    """With guide_imitation_coef > 0 the actor's mean on guide-step observations moves towards the guide's actions
    (an all-guide batch: no surrogate, so only the imitation term moves the actor), and the loss is reported."""
    torch.manual_seed(3)
    p = PPO(ActorCritic(OBS, OBS, ACT, NET), PPOConfig(schedule="fixed", guide_imitation_coef=1.0))
    s = make_storage(0, 0.0, torch.zeros(T, N))
    s.actions.fill_(0.7)
    obs = s.obs.reshape(-1, OBS)
    with torch.no_grad():
        before = (p.policy.action_mean(obs) - 0.7).square().mean().item()
    out = {}
    for _ in range(20):
        out = p.update(s, torch.Generator().manual_seed(1))
    with torch.no_grad():
        after = (p.policy.action_mean(obs) - 0.7).square().mean().item()
    assert after < 0.2 * before, (before, after)
    assert 0.0 <= out["loss/guide_imitation"] < before


def test_guide_imitation_needs_a_non_negative_coefficient():
    with pytest.raises(ValueError, match="guide_imitation_coef"):
        PPOConfig(guide_imitation_coef=-0.1)


def test_ppo_improves_a_one_step_bandit():
    """Reward -(a - a*)^2: the mean action must move towards a* = (0.5, -0.5, 0.2)."""
    torch.manual_seed(0)
    target = torch.tensor([0.5, -0.5, 0.2])
    policy = ActorCritic(OBS, OBS, ACT, NetworkConfig(actor_hidden=(32,), critic_hidden=(32,), init_noise_std=0.5))
    ppo = PPO(policy, PPOConfig(learning_rate=3e-3))
    obs = torch.ones(64, OBS)
    g = torch.Generator().manual_seed(0)
    err0 = (policy.action_mean(obs[:1]) - target).square().sum().item()
    for _ in range(40):
        s = RolloutStorage(1, 64, OBS, OBS, ACT)
        with torch.no_grad():
            dist = policy.distribution(obs)
            a = dist.sample()
            s.add(obs=obs, critic_obs=obs, actions=a, mean=dist.mean, std=dist.stddev,
                  log_prob=dist.log_prob(a).sum(-1), values=policy.value(obs), rewards=-(a - target).square().sum(-1),
                  dones=torch.ones(64), timeout_values=torch.zeros(64), learner_mask=torch.ones(64))
        s.advantages, s.returns = compute_gae(s.rewards, s.values, s.dones, s.timeout_values, torch.zeros(64), 0.99, 0.95)
        ppo.update(s, g)
    err1 = (policy.action_mean(obs[:1]) - target).square().sum().item()
    assert err1 < 0.2 * err0, (err0, err1)


def test_adaptive_lr_reacts_to_kl():
    p = PPO(ActorCritic(OBS, OBS, ACT, NET), PPOConfig(learning_rate=1e-3, desired_kl=1e-9))
    p.update(make_storage(0), torch.Generator().manual_seed(1))
    assert p.learning_rate < 1e-3  # any real step is a huge KL against a tiny target


def test_bf16_update_stays_close_to_fp32():
    """The optional bfloat16 update moves the policy like the fp32 one (same data, same seed)."""
    torch.manual_seed(3)
    a = PPO(ActorCritic(OBS, OBS, ACT, NET), PPOConfig(schedule="fixed"))
    torch.manual_seed(3)
    b = PPO(ActorCritic(OBS, OBS, ACT, NET), PPOConfig(schedule="fixed", bf16_autocast=True))
    b.bf16 = True  # the numerics under test, whatever this CPU (without native bf16 the config keeps fp32)
    la = a.update(make_storage(0), torch.Generator().manual_seed(1))
    lb = b.update(make_storage(0), torch.Generator().manual_seed(1))
    assert abs(la["loss/surrogate"] - lb["loss/surrogate"]) < 0.05
    obs = torch.randn(16, OBS)
    with torch.no_grad():
        assert torch.allclose(a.policy.action_mean(obs), b.policy.action_mean(obs), atol=0.05)


def test_bf16_autocast_is_used_only_where_the_cpu_multiplies_bf16_natively():
    from jumper_train.ppo import native_bf16_cpu

    amd = "processor\t: 0\nflags\t\t: fpu sse sse2 avx avx2 fma\n"
    sapphire = "processor\t: 0\nflags\t\t: fpu avx2 avx512f avx512_bf16 amx_bf16 amx_tile\n"
    assert not native_bf16_cpu(amd) and native_bf16_cpu(sapphire) and not native_bf16_cpu("")
    p = PPO(ActorCritic(OBS, OBS, ACT, NET), PPOConfig(bf16_autocast=True))
    assert p.bf16 == native_bf16_cpu()
    assert not PPO(ActorCritic(OBS, OBS, ACT, NET), PPOConfig()).bf16
