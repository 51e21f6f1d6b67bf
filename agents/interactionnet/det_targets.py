"""CenterPoint training targets rendered from ground-truth boxes.

Each box puts a truncated Gaussian (peak exactly 1 at its centre cell) on its class heatmap,
with the CornerNet / CenterPoint radius for ``heatmap_min_overlap`` and at least
``heatmap_min_radius`` cells, sigma = diameter / 6. Regression targets sit at the centre
cell: length, width (m), sin, cos of yaw, and the sub-cell offset (row, col).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from .config import DetClass, InteractionNetConfig
from .geometry import ego_to_cell


@dataclass
class DetectionTargets:
    """Targets for :class:`~agents.interactionnet.heads.DetectionMaps`.

    Attributes:
        heatmap: (B, 2, H, W) in [0, 1], exactly 1 at object centres.
        index: (B, M) long flat centre cell ``row * W + col``.
        size: (B, M, 2) length, width, m.
        orientation: (B, M, 2) sin, cos of yaw.
        offset: (B, M, 2) continuous minus integer centre (row, col), in [0, 1).
        mask: (B, M) bool, objects whose centre lies on the grid.
    """

    heatmap: torch.Tensor
    index: torch.Tensor
    size: torch.Tensor
    orientation: torch.Tensor
    offset: torch.Tensor
    mask: torch.Tensor


def gaussian_radius(length: float, width: float, min_overlap: float) -> float:
    """CornerNet radius (cells) so a shifted box keeps IoU >= ``min_overlap``."""
    h, w = length, width
    b1 = h + w
    c1 = w * h * (1 - min_overlap) / (1 + min_overlap)
    r1 = (b1 + math.sqrt(max(b1**2 - 4 * c1, 0.0))) / 2
    b2 = 2 * (h + w)
    c2 = (1 - min_overlap) * w * h
    r2 = (b2 + math.sqrt(max(b2**2 - 16 * c2, 0.0))) / 2
    a3 = 4 * min_overlap
    b3 = -2 * min_overlap * (h + w)
    c3 = (min_overlap - 1) * w * h
    r3 = (b3 + math.sqrt(max(b3**2 - 4 * a3 * c3, 0.0))) / 2
    return min(r1, r2, r3)


def render_detection_targets(
    boxes: torch.Tensor,
    classes: torch.Tensor,
    valid: torch.Tensor,
    config: InteractionNetConfig,
) -> DetectionTargets:
    """Render targets at head resolution.

    Args:
        boxes: (B, M, 5) x, y, yaw, length, width in the ego frame.
        classes: (B, M) long :class:`DetClass`.
        valid: (B, M) bool.
        config: gives the grid and the radius settings.
    """
    b, m = classes.shape
    h, w = config.head_hw
    cell = config.head_cell_m
    row_f, col_f = ego_to_cell(boxes[..., :2], config.x_range[1], config.y_range[0], cell)
    row, col = torch.floor(row_f), torch.floor(col_f)  # (B, M)
    on_grid = valid & (row >= 0) & (row < h) & (col >= 0) & (col < w)
    heat = boxes.new_zeros(b, len(DetClass), h, w)
    rows = torch.arange(h, dtype=boxes.dtype).view(h, 1)
    cols = torch.arange(w, dtype=boxes.dtype).view(1, w)
    for bi, mi in on_grid.nonzero().tolist():  # M is small (tens per sample)
        length, width = (boxes[bi, mi, 3:5] / cell).tolist()
        r = gaussian_radius(length, width, config.heatmap_min_overlap)
        radius = max(config.heatmap_min_radius, int(r))
        sigma = (2 * radius + 1) / 6.0
        dr, dc = rows - row[bi, mi], cols - col[bi, mi]  # (H, 1), (1, W)
        g = torch.exp(-(dr**2 + dc**2) / (2 * sigma**2))  # (H, W), 1 at the centre cell
        g = g * ((dr.abs() <= radius) & (dc.abs() <= radius))  # CenterNet's window
        k = int(classes[bi, mi])
        heat[bi, k] = torch.maximum(heat[bi, k], g)
    index = (row.clamp(0, h - 1) * w + col.clamp(0, w - 1)).long()
    yaw = boxes[..., 2]
    return DetectionTargets(
        heatmap=heat,
        index=index,
        size=boxes[..., 3:5],
        orientation=torch.stack([torch.sin(yaw), torch.cos(yaw)], dim=-1),
        offset=torch.stack([row_f - row, col_f - col], dim=-1),
        mask=on_grid,
    )
