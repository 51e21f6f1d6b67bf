"""Traffic-light / stop-sign stop classifier (paper Sec. III-D: "Following LAV, we also deploy
traffic light and signal detection modules").

LAV uses a separate ResNet-18 brake classifier on the cameras. To stay within the CPU budget
this head reuses the segmentation encoder's features of every camera: a 3x3 conv, a global
max-pool (a light is small, so max rather than mean), and a Linear over the cameras give one
logit: "the ego must stop for a red light or a stop sign".
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .config import InteractionNetConfig

_HIDDEN = 32


class StopHead(nn.Module):
    """Encoder features (B, N_cam, C3, h, w) -> stop logit (B,)."""

    def __init__(self, config: InteractionNetConfig, encoder_channels: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(encoder_channels, _HIDDEN, 3, padding=1)
        self.fc = nn.Linear(config.num_cameras * _HIDDEN, 1)

    def forward(self, encoded: torch.Tensor) -> torch.Tensor:
        """(B, N_cam, C3, h, w) -> (B,) logits."""
        b, n = encoded.shape[:2]
        x = F.relu(self.conv(encoded.flatten(0, 1)))  # (B N_cam, 32, h, w)
        x = F.adaptive_max_pool2d(x, 1).view(b, n * _HIDDEN)  # (B, N_cam * 32)
        return self.fc(x).squeeze(-1)
