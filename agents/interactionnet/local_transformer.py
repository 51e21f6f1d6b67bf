"""Local transformer: attention over a 6 x 6 token grid of each crop (paper Sec. III-C).

A conv with stride = kernel = ``crop_pixels / 6`` splits a crop into 6 x 6 tokens, a learned
positional embedding tells the tokens where they are (the paper is silent; ViT's choice), and
``local_layers`` encoder blocks attend over them. The tokens are projected back to C channels,
bilinearly interpolated to the crop size and added to the crop: F* = F' + up(tokens). One
instance is shared by the ego and every other vehicle.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .attention import TransformerEncoder
from .config import InteractionNetConfig


class LocalTransformer(nn.Module):
    """Crops (N, C, S, S) -> F* (N, C, S, S), optionally first-layer attention."""

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        c, d, g = config.feature_channels, config.local_dim, config.local_tokens
        k = config.crop_pixels // g
        self.grid = g
        self.tokenize = nn.Conv2d(c, d, kernel_size=k, stride=k)  # (N, d, 6, 6)
        self.pos = nn.Parameter(torch.zeros(1, g * g, d))
        nn.init.normal_(self.pos, std=0.02)
        self.encoder = TransformerEncoder(
            d,
            config.local_layers,
            config.local_heads,
            config.transformer_mlp_ratio,
            config.transformer_dropout,
        )
        self.untokenize = nn.Linear(d, c)

    def forward(
        self, crops: torch.Tensor, return_attention: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(N, C, S, S) -> (F* (N, C, S, S), (N, heads, 36, 36) first-layer weights or None)."""
        n, _, s, _ = crops.shape
        tokens = self.tokenize(crops).flatten(2).transpose(1, 2)  # (N, 36, d)
        y, attn = self.encoder(tokens + self.pos, return_first_attention=return_attention)
        y = self.untokenize(y).transpose(1, 2).reshape(n, -1, self.grid, self.grid)  # (N,C,6,6)
        up = F.interpolate(y, size=(s, s), mode="bilinear", align_corners=False)  # (N,C,S,S)
        return crops + up, attn


def token_attention_map(weights: torch.Tensor, grid: int) -> torch.Tensor:
    """Fig. 4: (N, heads, L, L) weights -> (N, grid, grid), mean over heads, summed over queries.

    Each map sums to L (every query's weights sum to 1).
    """
    received = weights.mean(dim=1).sum(dim=1)  # (N, L): attention each key token receives
    return received.view(-1, grid, grid)
