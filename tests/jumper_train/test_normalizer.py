import torch

from jumper_train.normalizer import EmpiricalNormalizer


def test_batched_updates_equal_full_statistics():
    g = torch.Generator().manual_seed(0)
    x = torch.randn(300, 4, generator=g) * torch.tensor([1.0, 2.0, 0.5, 3.0]) + torch.tensor([0.0, 1.0, -2.0, 5.0])
    norm = EmpiricalNormalizer(4)
    for chunk in x.split(37):
        norm.update(chunk)
    assert torch.allclose(norm.mean, x.mean(0), atol=1e-5)
    assert torch.allclose(norm.var, x.var(0, unbiased=False), atol=1e-4)
    y = norm(x)
    assert torch.allclose(y.mean(0), torch.zeros(4), atol=1e-4)
    assert torch.allclose(norm(x[:1]), (x[:1] - x.mean(0)) / torch.sqrt(x.var(0, unbiased=False) + 1e-2), atol=1e-4)
