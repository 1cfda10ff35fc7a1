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

    def forward(
        self, tokens: torch.Tensor, prior: torch.Tensor | None = None, prior_sigma: float = 1.0
    ) -> torch.Tensor:
        """The expected value (...,) under the softmax of the bins.

        ``prior`` (...,) adds the log of a Gaussian of width ``prior_sigma`` around it to the logits, so
        the head starts at the current estimate and learns a refinement (the disparity head: without it,
        its absolute output starts mid-range, tens of pixels off, and its softmax saturates on one bin).
        """
        logits = self.net(tokens)
        if prior is not None:
            c = self.centres.to(tokens.dtype)
            logits = logits - 0.5 * ((c - prior[..., None]) / prior_sigma) ** 2
        return torch.softmax(logits, dim=-1) @ self.centres.to(tokens.dtype)


class ScalarHead(nn.Module):
    """Linear-ReLU-Linear to one value per token (the depth and confidence increments)."""

    def __init__(self, d_model: int, hidden: int):
        super().__init__()
        self.net = mlp((d_model, hidden, 1), final_relu=False)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        """The value (...,)."""
        return self.net(tokens).squeeze(-1)
