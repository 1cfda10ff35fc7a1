"""Prediction heads (supplement §A.7): soft-argmax over bins for x, y, disparity; scalar increments."""

from __future__ import annotations

import torch
from torch import nn

from etsim.models.tokens import mlp


class BinHead(nn.Module):
    """Linear-ReLU-Linear to ``bins`` logits, softmax, the mean of bin centres evenly spaced on [lo, hi]."""

    def __init__(self, d_model: int, hidden: int, bins: int, lo: float, hi: float):
        super().__init__()
        self.net = mlp((d_model, hidden, bins), final_relu=False)
        self.register_buffer("centres", torch.linspace(lo, hi, bins), persistent=False)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        """The expected value (...,) under the softmax of the bins."""
        return torch.softmax(self.net(tokens), dim=-1) @ self.centres.to(tokens.dtype)


class ScalarHead(nn.Module):
    """Linear-ReLU-Linear to one value per token (the depth and confidence increments)."""

    def __init__(self, d_model: int, hidden: int):
        super().__init__()
        self.net = mlp((d_model, hidden, 1), final_relu=False)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        """The value (...,)."""
        return self.net(tokens).squeeze(-1)
