"""Transformer encoder shared by the local and global transformers (nanoGPT-style blocks).

Pre-norm blocks (LayerNorm -> attention -> residual, LayerNorm -> MLP -> residual): the paper
says only "transformer encoder"; pre-norm trains stably without warm-up. The stack can return
the attention weights of its first layer (paper Fig. 4).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class MLP(nn.Module):
    """Token-wise feed-forward: Linear -> GELU -> Linear -> dropout."""

    def __init__(self, dim: int, ratio: int, dropout: float) -> None:
        super().__init__()
        self.fc = nn.Linear(dim, ratio * dim)
        self.proj = nn.Linear(ratio * dim, dim)
        self.drop = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, L, D) -> (B, L, D)."""
        return self.drop(self.proj(F.gelu(self.fc(x))))


class EncoderBlock(nn.Module):
    """One encoder layer: multi-head self-attention and an MLP, each with a residual."""

    def __init__(self, dim: int, heads: int, mlp_ratio: int, dropout: float) -> None:
        super().__init__()
        self.ln_1 = nn.LayerNorm(dim)
        self.attn = nn.MultiheadAttention(dim, heads, dropout=dropout, batch_first=True)
        self.ln_2 = nn.LayerNorm(dim)
        self.mlp = MLP(dim, mlp_ratio, dropout)
        self.drop = nn.Dropout(dropout)

    def forward(
        self,
        x: torch.Tensor,
        key_padding_mask: torch.Tensor | None = None,
        need_weights: bool = False,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(B, L, D), mask (B, L) True = padding -> (B, L, D), weights (B, heads, L, L) or None."""
        h = self.ln_1(x)
        a, w = self.attn(
            h,
            h,
            h,
            key_padding_mask=key_padding_mask,
            need_weights=need_weights,
            average_attn_weights=False,
        )
        x = x + self.drop(a)
        x = x + self.mlp(self.ln_2(x))
        return x, w


class TransformerEncoder(nn.Module):
    """``layers`` encoder blocks and a final LayerNorm."""

    def __init__(self, dim: int, layers: int, heads: int, mlp_ratio: int, dropout: float) -> None:
        super().__init__()
        self.blocks = nn.ModuleList(
            [EncoderBlock(dim, heads, mlp_ratio, dropout) for _ in range(layers)]
        )
        self.ln_f = nn.LayerNorm(dim)

    def forward(
        self,
        x: torch.Tensor,
        key_padding_mask: torch.Tensor | None = None,
        return_first_attention: bool = False,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(B, L, D) -> (B, L, D) and, if asked, the first layer's (B, heads, L, L) weights."""
        first = None
        for i, block in enumerate(self.blocks):
            x, w = block(x, key_padding_mask, need_weights=return_first_attention and i == 0)
            if i == 0:
                first = w
        return self.ln_f(x), first
