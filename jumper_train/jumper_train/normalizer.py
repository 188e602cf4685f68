"""Running mean/variance observation normaliser; a torch module so that it is part of the exported ONNX graph."""
from __future__ import annotations

import torch
from torch import nn


class EmpiricalNormalizer(nn.Module):
    """y = (x - mean) / sqrt(var + eps), statistics merged batch by batch (Chan et al. parallel update).

    eps = 1e-2 as in rsl_rl: it keeps near-constant observations (e.g. a zero command in stage 0) from blowing up.
    """

    def __init__(self, size: int, eps: float = 1e-2):
        super().__init__()
        self.eps = eps
        self.register_buffer("mean", torch.zeros(size))
        self.register_buffer("var", torch.ones(size))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / torch.sqrt(self.var + self.eps)

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Merge the statistics of batch x (B, size) into the running ones."""
        if x.shape[0] == 0:
            return
        batch_count = float(x.shape[0])
        batch_mean = x.mean(dim=0)
        batch_var = x.var(dim=0, unbiased=False)
        total = float(self.count) + batch_count
        delta = batch_mean - self.mean
        new_mean = self.mean + delta * (batch_count / total)
        m_a = self.var * float(self.count)
        m_b = batch_var * batch_count
        new_var = (m_a + m_b + delta.square() * float(self.count) * batch_count / total) / total
        self.mean.copy_(new_mean)
        self.var.copy_(new_var)
        self.count.fill_(total)
