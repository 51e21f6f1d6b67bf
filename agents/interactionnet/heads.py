"""Heads on F: CenterPoint-style detection and the BEV semantic map (paper Sec. III-B).

Both heads are a 3x3 conv on F followed by an up-convolution (stride 2, LAV's ``Head``), so
their outputs are at pillar resolution. Detection channels: vehicle / pedestrian centre
heatmaps (logits), box length and width (m), orientation (sin, cos) and the sub-cell offset
(row, col) of the centre. Decoding uses a max-pool NMS (LAV ``extract_peak``). Losses: the
CenterNet focal loss on the heatmaps, masked L1 on the regressions at object centres, BCE on
the BEV map. Targets are rendered by :mod:`.det_targets`.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from .config import BevClass, DetClass, InteractionNetConfig
from .geometry import cell_to_ego

# CenterNet's prior: heatmap logits start at sigmoid^-1(0.1) so the focal loss starts sane.
_HEATMAP_PRIOR_BIAS = -2.19


@dataclass
class DetectionMaps:
    """Raw detection outputs at head resolution (B, 2, H, W) each.

    Attributes:
        heatmap: centre logits per :class:`DetClass`.
        size: box length and width, m.
        orientation: sin(yaw), cos(yaw).
        offset: sub-cell offset of the centre (row, col) in cells, target in [0, 1).
    """

    heatmap: torch.Tensor
    size: torch.Tensor
    orientation: torch.Tensor
    offset: torch.Tensor


@dataclass
class Detections:
    """Decoded boxes in the ego frame, padded to K = 2 * det_max_per_class.

    Attributes:
        boxes: (B, K, 5) x, y (m), yaw (rad), length, width (m).
        scores: (B, K) heatmap peak in [0, 1].
        classes: (B, K) long :class:`DetClass`.
        valid: (B, K) bool, False for padding.
    """

    boxes: torch.Tensor
    scores: torch.Tensor
    classes: torch.Tensor
    valid: torch.Tensor


class _ConvUp(nn.Module):
    """conv3x3 -> BN -> ReLU -> ConvTranspose3x3 stride 2 (doubles H and W)."""

    def __init__(self, c_in: int, hidden: int, c_out: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(c_in, hidden, 3, padding=1, bias=False)
        self.bn = nn.BatchNorm2d(hidden)
        self.up = nn.ConvTranspose2d(hidden, c_out, 3, stride=2, padding=1, output_padding=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) -> (B, c_out, 2H, 2W)."""
        return self.up(F.relu(self.bn(self.conv(x))))


class DetectionHead(nn.Module):
    """F (B, C, H, W) -> :class:`DetectionMaps` at (2H, 2W)."""

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        self.net = _ConvUp(config.feature_channels, config.head_channels, 4 * len(DetClass))
        with torch.no_grad():
            self.net.up.bias[: len(DetClass)].fill_(_HEATMAP_PRIOR_BIAS)

    def forward(self, feature: torch.Tensor) -> DetectionMaps:
        """(B, C, H, W) -> maps of (B, 2, 2H, 2W)."""
        heat, size, ori, off = self.net(feature).chunk(4, dim=1)
        return DetectionMaps(heatmap=heat, size=size, orientation=ori, offset=off)


class BevSegHead(nn.Module):
    """F (B, C, H, W) -> BEV logits (B, 3, 2H, 2W): road, lane line, unavailable."""

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        self.net = _ConvUp(config.feature_channels, config.head_channels, len(BevClass))

    def forward(self, feature: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) -> (B, 3, 2H, 2W) logits (independent sigmoids)."""
        return self.net(feature)


def max_filter(x: torch.Tensor, k: int) -> torch.Tensor:
    """Same as ``F.max_pool2d(x, k, stride=1, padding=k // 2)`` for odd k, (..., H, W).

    Separable maxima of shifted views: 2 (k - 1) element-wise ops, about 15x faster on CPU
    than the pooling kernel with stride 1.
    """
    p, (h, w) = k // 2, x.shape[-2:]
    padded = F.pad(x, (p, p, p, p), value=float("-inf"))  # (..., H + 2p, W + 2p)
    rows = padded[..., :, 0:w]
    for i in range(1, k):
        rows = torch.maximum(rows, padded[..., :, i : i + w])  # max along W
    out = rows[..., 0:h, :]
    for i in range(1, k):
        out = torch.maximum(out, rows[..., i : i + h, :])  # then along H
    return out


def decode_detections(maps: DetectionMaps, config: InteractionNetConfig) -> Detections:
    """Max-pool NMS on the heatmaps, top-k per class, boxes in the ego frame."""
    heat = torch.sigmoid(maps.heatmap.detach())  # (B, 2, H, W)
    b, n_cls, h, w = heat.shape
    k = config.det_nms_kernel
    peak = max_filter(heat, k) == heat  # (B, 2, H, W): the max-pool NMS
    score_map = torch.where(peak, heat, torch.zeros_like(heat)).view(b, n_cls, h * w)
    top = min(config.det_max_per_class, h * w)
    scores, flat = score_map.topk(top, dim=-1)  # (B, 2, top)

    def gather(m: torch.Tensor) -> torch.Tensor:  # both channels of m at each peak
        return gather_at(m.detach(), flat.view(b, -1)).view(b, n_cls, top, -1)  # (B, 2, top, 2)

    off, size, ori = gather(maps.offset), gather(maps.size), gather(maps.orientation)
    row = (flat // w).to(heat.dtype) + off[..., 0]
    col = (flat % w).to(heat.dtype) + off[..., 1]
    xy = cell_to_ego(row, col, config.x_range[1], config.y_range[0], config.head_cell_m)
    yaw = torch.atan2(ori[..., 0], ori[..., 1])
    boxes = torch.cat([xy, yaw.unsqueeze(-1), size.clamp_min(0.0)], dim=-1)  # (B, 2, top, 5)
    classes = torch.arange(n_cls, device=heat.device).view(1, n_cls, 1).expand(b, n_cls, top)
    far = xy.norm(dim=-1) >= config.det_ego_exclusion_m  # the ego is not another agent
    floor = torch.as_tensor(config.det_min_score, dtype=heat.dtype, device=heat.device)
    floor = floor.expand(n_cls).view(1, n_cls, 1)  # (1, 2, 1): a floor per class
    valid = (scores >= floor) & far
    return Detections(
        boxes=boxes.reshape(b, n_cls * top, 5),
        scores=scores.reshape(b, -1),
        classes=classes.reshape(b, -1),
        valid=valid.reshape(b, -1),
    )


def focal_heatmap_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """CenterNet focal loss (alpha 2, beta 4), normalised by the number of peaks.

    ``logits`` and ``target`` are (B, K, H, W); peaks are cells where ``target == 1``.
    """
    pos = target.eq(1.0).to(logits.dtype)
    log_p, log_not_p = F.logsigmoid(logits), F.logsigmoid(-logits)
    p = torch.sigmoid(logits)
    pos_loss = log_p * (1 - p) ** 2 * pos
    neg_loss = log_not_p * p**2 * (1 - target) ** 4 * (1 - pos)
    return -(pos_loss.sum() + neg_loss.sum()) / pos.sum().clamp_min(1.0)


def gather_at(maps: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """(B, C, H, W) values at flat cell indices (B, M) -> (B, M, C)."""
    b, c = maps.shape[:2]
    flat = maps.reshape(b, c, -1)  # (B, C, H*W)
    return flat.gather(2, index.unsqueeze(1).expand(b, c, index.shape[1])).transpose(1, 2)


def masked_l1(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean |pred - target| over the (B, M) mask; (B, M, C) inputs; 0 when the mask is empty."""
    m = mask.unsqueeze(-1).to(pred.dtype)
    return ((pred - target).abs() * m).sum() / (m.sum() * pred.shape[-1]).clamp_min(1.0)


def bev_seg_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Per-pixel BCE (paper L_seg): (B, 3, H, W) logits vs {0, 1} targets."""
    return F.binary_cross_entropy_with_logits(logits, target.to(logits.dtype))
