"""Global transformer: context shared by the ego and up to 9 other vehicles (Sec. III-C).

Each vehicle's F* is average-pooled to one C-d token (ego first, at most ``1 + max_others``
tokens); missing vehicles are masked with a key padding mask. The paper gives the tokens no
position; since every crop is in its own vehicle's frame, the tokens would not know where the
vehicles are relative to each other, so we add a learned ego/other type embedding and a
linear embedding of the pose (x / 40 m, y / 40 m, cos yaw, sin yaw) in the ego frame. The
encoder output is broadcast over the crop and added: F_hat = F* + out.
"""

from __future__ import annotations

import torch
from torch import nn

from .attention import TransformerEncoder
from .config import InteractionNetConfig


class GlobalTransformer(nn.Module):
    """F* (B, V, C, S, S), poses (B, V, 3), valid (B, V) -> F_hat (B, V, C, S, S)."""

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        c = config.feature_channels
        self.pose_scale = (config.x_range[1] - config.x_range[0]) / 2  # 40 m
        self.type_embedding = nn.Embedding(2, c)  # 0 = ego, 1 = other vehicle
        self.pose_embedding = nn.Linear(4, c)
        self.encoder = TransformerEncoder(
            c,
            config.global_layers,
            config.global_heads,
            config.transformer_mlp_ratio,
            config.transformer_dropout,
        )

    def tokens(self, features: torch.Tensor, poses: torch.Tensor) -> torch.Tensor:
        """(B, V, C, S, S), (B, V, 3) -> (B, V, C) pooled tokens with type and pose embeddings."""
        b, v = poses.shape[:2]
        pooled = features.mean(dim=(-2, -1))  # (B, V, C)
        kind = torch.ones(b, v, dtype=torch.long, device=poses.device)
        kind[:, 0] = 0
        yaw = poses[..., 2]
        pose = torch.stack(
            [
                poses[..., 0] / self.pose_scale,
                poses[..., 1] / self.pose_scale,
                yaw.cos(),
                yaw.sin(),
            ],
            dim=-1,
        )  # (B, V, 4)
        return pooled + self.type_embedding(kind) + self.pose_embedding(pose)

    def forward(
        self, features: torch.Tensor, poses: torch.Tensor, valid: torch.Tensor
    ) -> torch.Tensor:
        """Residual global context; padded vehicles (``valid`` False) get nothing added."""
        out, _ = self.encoder(self.tokens(features, poses), key_padding_mask=~valid)  # (B, V, C)
        out = out * valid.unsqueeze(-1).to(out.dtype)
        return features + out[..., None, None]
