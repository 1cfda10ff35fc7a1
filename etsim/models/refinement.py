"""Refinement groups over tokens (B, T, N, d): four directional Mamba modules, or the Transformer ablation.

A Mamba group scans time forward and backward over (B N, T) and points forward and backward over (B T, N),
undoes each permutation, averages the four outputs and adds the input (supplementary §A.6). The point
axis is scanned in the order the points are given; training shuffles that order, so the model does not
learn to depend on it.
"""

from __future__ import annotations

import torch
from torch import nn

from etsim.models.config import ModelConfig
from etsim.models.mamba import Mamba, bidirectional

#: The four scan directions of a group, in the order of its modules.
DIRECTIONS = ("time_forward", "time_backward", "points_forward", "points_backward")


def _scan(module: nn.Module, tokens: torch.Tensor, axis: int, reverse: bool) -> torch.Tensor:
    """``module`` run along ``axis`` (1: time, 2: points) of (B, T, N, d) tokens, optionally reversed."""
    x = tokens.flip(axis) if reverse else tokens
    x = x.transpose(1, 2) if axis == 1 else x  # time scans see (B, N, T, d)
    B, A, L, d = x.shape
    y = module(x.reshape(B * A, L, d)).reshape(B, A, L, d)
    y = y.transpose(1, 2) if axis == 1 else y
    return y.flip(axis) if reverse else y


class MambaGroup(nn.Module):
    """One refinement group: RMSNorm, the four directional Mamba modules, their mean, a residual."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.norm = nn.RMSNorm(cfg.d_model, eps=1e-5)
        self.scans = nn.ModuleDict(
            {
                name: Mamba(cfg.d_model, d_state=cfg.d_state, d_conv=cfg.d_conv, expand=cfg.expand)
                for name in DIRECTIONS
            }
        )

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        """Refined tokens (B, T, N, d): the forward and backward scans of each axis run as one call."""
        x = self.norm(tokens)
        B, T, N, d = x.shape
        time_seq = x.transpose(1, 2).reshape(B * N, T, d)
        t_f, t_b = bidirectional(self.scans["time_forward"], self.scans["time_backward"], time_seq)
        p_f, p_b = bidirectional(
            self.scans["points_forward"], self.scans["points_backward"], x.reshape(B * T, N, d)
        )
        time_out = (t_f + t_b).reshape(B, N, T, d).transpose(1, 2)
        return tokens + (time_out + (p_f + p_b).reshape(B, T, N, d)) / 4


class _AttentionBlock(nn.Module):
    """Pre-norm multi-head self-attention and MLP over sequences (S, L, d)."""

    def __init__(self, d_model: int, heads: int):
        super().__init__()
        self.norm1 = nn.LayerNorm(d_model)
        self.attn = nn.MultiheadAttention(d_model, heads, batch_first=True)
        self.norm2 = nn.LayerNorm(d_model)
        self.mlp = nn.Sequential(nn.Linear(d_model, 4 * d_model), nn.GELU(), nn.Linear(4 * d_model, d_model))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``x`` after attention over its L axis."""
        h = self.norm1(x)
        x = x + self.attn(h, h, h, need_weights=False)[0]
        return x + self.mlp(self.norm2(x))


class TransformerGroup(nn.Module):
    """The ablation's backbone (paper Table 4): attention over time, then over points; same tokens, heads."""

    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.time = _AttentionBlock(cfg.d_model, cfg.attention_heads)
        self.points = _AttentionBlock(cfg.d_model, cfg.attention_heads)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        """Refined tokens (B, T, N, d)."""
        x = _scan(self.time, tokens, axis=1, reverse=False)
        return _scan(self.points, x, axis=2, reverse=False)


def build_backbone(cfg: ModelConfig) -> nn.ModuleList:
    """The ``cfg.groups`` refinement groups of the configured backbone."""
    group = MambaGroup if cfg.backbone == "mamba" else TransformerGroup
    return nn.ModuleList(group(cfg) for _ in range(cfg.groups))
