"""Shared by the batched-training tests: each member's small learnable data set and a model's
parameters as one flat row (the layout of ``BatchedFeedForward.flat``)."""

import torch

N_TRAIN, N_VAL = 240, 60


def member_data(k: int):
    """Member k's own small learnable data set (float32, as FixedBatches keeps it)."""
    g = torch.Generator().manual_seed(100 + k)
    A = torch.randn(6, 7, generator=g)
    X = torch.rand(N_TRAIN + N_VAL, 6, generator=g)
    y = (X @ A + 0.3 * torch.randn(N_TRAIN + N_VAL, 7, generator=g)).argmax(1)
    return X[:N_TRAIN], y[:N_TRAIN], X[N_TRAIN:], y[N_TRAIN:]


def flat(model) -> torch.Tensor:
    return torch.cat([p.detach().reshape(-1) for p in model.parameters()])
