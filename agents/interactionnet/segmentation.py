"""ERFNet-style image segmentation for PointPainting (Romera et al. 2017; paper Sec. III-B).

Encoder: downsampler blocks (a stride-2 conv concatenated with a max-pool) and
"non-bottleneck-1D" residual blocks (3x1 / 1x3 factorised convs, the second pair dilated).
Decoder: transposed-conv up-samplers back to the input resolution. Five classes
(:class:`~agents.interactionnet.config.SegClass`). The encoder's last feature map is also
returned, so a small stop classifier can share it (:mod:`.stop_head`).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .config import InteractionNetConfig, SegClass

# ERFNet's dilation schedule for the deepest stage, repeated (paper: 2, 4, 8, 16 twice).
_DILATIONS = (2, 4, 8, 16)


class Downsampler(nn.Module):
    """Halve H and W: concat(conv3x3 stride 2, maxpool 2) -> BN -> ReLU."""

    def __init__(self, c_in: int, c_out: int) -> None:
        super().__init__()
        # The max-pool branch carries c_in channels; the conv provides the rest.
        self.conv = nn.Conv2d(c_in, c_out - c_in, 3, stride=2, padding=1, bias=True)
        self.pool = nn.MaxPool2d(2, stride=2)
        self.bn = nn.BatchNorm2d(c_out, eps=1e-3)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, c_in, H, W) -> (B, c_out, H/2, W/2); H and W even."""
        return F.relu(self.bn(torch.cat([self.conv(x), self.pool(x)], dim=1)))


class NonBottleneck1D(nn.Module):
    """ERFNet residual block: (3x1, 1x3) then dilated (3x1, 1x3), BN, dropout, + input."""

    def __init__(self, c: int, dilation: int, dropout: float) -> None:
        super().__init__()
        d = dilation
        self.conv1_v = nn.Conv2d(c, c, (3, 1), padding=(1, 0))
        self.conv1_h = nn.Conv2d(c, c, (1, 3), padding=(0, 1))
        self.bn1 = nn.BatchNorm2d(c, eps=1e-3)
        self.conv2_v = nn.Conv2d(c, c, (3, 1), padding=(d, 0), dilation=(d, 1))
        self.conv2_h = nn.Conv2d(c, c, (1, 3), padding=(0, d), dilation=(1, d))
        self.bn2 = nn.BatchNorm2d(c, eps=1e-3)
        self.drop = nn.Dropout2d(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) -> (B, C, H, W)."""
        y = F.relu(self.conv1_v(x))
        y = F.relu(self.bn1(self.conv1_h(y)))
        y = F.relu(self.conv2_v(y))
        y = self.drop(self.bn2(self.conv2_h(y)))
        return F.relu(y + x)


class Upsampler(nn.Module):
    """Double H and W: ConvTranspose 3x3 stride 2 -> BN -> ReLU."""

    def __init__(self, c_in: int, c_out: int) -> None:
        super().__init__()
        self.conv = nn.ConvTranspose2d(c_in, c_out, 3, stride=2, padding=1, output_padding=1)
        self.bn = nn.BatchNorm2d(c_out, eps=1e-3)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, c_in, H, W) -> (B, c_out, 2H, 2W)."""
        return F.relu(self.bn(self.conv(x)))


class ImageSegmentation(nn.Module):
    """ERFNet-style network: RGB (B, 3, H, W) in [0, 1] -> logits (B, 5, H, W), H, W % 8 == 0.

    ``forward`` also returns the encoder output (B, C3, H/8, W/8) for the stop head.
    """

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        c1, c2, c3 = config.seg_channels
        n2, n3 = config.seg_blocks
        self.down1 = Downsampler(3, c1)
        self.down2 = Downsampler(c1, c2)
        self.stage2 = nn.Sequential(*[NonBottleneck1D(c2, 1, 0.03) for _ in range(n2)])
        self.down3 = Downsampler(c2, c3)
        self.stage3 = nn.Sequential(
            *[NonBottleneck1D(c3, _DILATIONS[i % len(_DILATIONS)], 0.3) for i in range(n3)]
        )
        nd = config.seg_decoder_blocks
        self.up1 = Upsampler(c3, c2)
        self.dec1 = nn.Sequential(*[NonBottleneck1D(c2, 1, 0.0) for _ in range(nd)])
        self.up2 = Upsampler(c2, c1)
        self.dec2 = nn.Sequential(*[NonBottleneck1D(c1, 1, 0.0) for _ in range(nd)])
        self.out = nn.ConvTranspose2d(c1, len(SegClass), 2, stride=2)
        # ImageNet statistics: the net sees standardised RGB whatever the camera renders.
        self.register_buffer("mean", torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1))

    def forward(self, rgb: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, 3, H, W) float in [0, 1] -> (logits (B, 5, H, W), encoder (B, C3, h, w))."""
        x = (rgb - self.mean) / self.std
        x = self.stage2(self.down2(self.down1(x)))  # (B, C2, H/4, W/4)
        enc = self.stage3(self.down3(x))  # (B, C3, H/8, W/8)
        y = self.dec1(self.up1(enc))  # (B, C2, H/4, W/4)
        y = self.dec2(self.up2(y))  # (B, C1, H/2, W/2)
        return self.out(y), enc  # (B, 5, H, W)
