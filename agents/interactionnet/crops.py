"""Rotated RoI crops of F ("differentiable warp", paper Sec. III-C; LAV ``crop_feature``).

Each vehicle gets a ``crop_pixels`` x ``crop_pixels`` crop covering ``crop_size_m`` on a side,
in its own frame: it faces up (towards row 0), sits on the middle column and
``crop_rear_m`` above the bottom edge (LAV: 6 m of a 48 m crop). Sampling is bilinear
(``affine_grid`` / ``grid_sample``, zeros outside F). All crops of a sample are taken in one
``grid_sample`` call by stacking their grids along the height, so F is never copied.

Normalised coordinates (``align_corners=False``): a crop pixel ``(i, j)`` has
``u = (2 j + 1) / S - 1`` and ``v = (2 i + 1) / S - 1``, i.e. forward ``f = f_c - v L / 2`` and
right ``s = u L / 2`` in the vehicle frame, with ``f_c = L / 2 - crop_rear_m``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from .config import InteractionNetConfig


def crop_theta(poses: torch.Tensor, config: InteractionNetConfig) -> torch.Tensor:
    """Affine maps crop (u, v, 1) -> F (gx, gy) for (N, 3) poses x, y, yaw -> (N, 2, 3)."""
    (x0, x1), (y0, y1) = config.x_range, config.y_range
    xc, ax = (x0 + x1) / 2, (x1 - x0) / 2  # F's centre and half extent along x, m
    yc, ay = (y0 + y1) / 2, (y1 - y0) / 2
    half = config.crop_size_m / 2
    fc = half - config.crop_rear_m  # forward offset of the crop centre from the vehicle
    px, py, yaw = poses.unbind(-1)
    c, s = torch.cos(yaw), torch.sin(yaw)
    # x = px + c f - s r, y = py + s f + c r with f = fc - v half, r = u half;
    # gx = (y - yc) / ay (columns run along +y), gy = (xc - x) / ax (rows run along -x).
    row_x = torch.stack([c * half / ay, -s * half / ay, (py + s * fc - yc) / ay], dim=-1)
    row_y = torch.stack([s * half / ax, c * half / ax, (xc - px - c * fc) / ax], dim=-1)
    return torch.stack([row_x, row_y], dim=-2)


def crop_pixel_to_local(i: float, j: float, config: InteractionNetConfig) -> tuple[float, float]:
    """Centre of crop pixel (row i, col j) -> (forward, right) m in the vehicle's frame."""
    s_px = config.crop_pixels
    half = config.crop_size_m / 2
    u, v = (2 * j + 1) / s_px - 1, (2 * i + 1) / s_px - 1
    return half - config.crop_rear_m - v * half, u * half


class RotatedRoiCrop(nn.Module):
    """F (B, C, H, W) and poses (B, V, 3) -> crops (B, V, C, S, S). No parameters."""

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        self.config = config

    def forward(self, feature: torch.Tensor, poses: torch.Tensor) -> torch.Tensor:
        """Crop ``V`` vehicles per sample; ``poses`` are ego-frame x, y (m), yaw (rad)."""
        b, c = feature.shape[:2]
        v = poses.shape[1]
        s = self.config.crop_pixels
        theta = crop_theta(poses.reshape(b * v, 3).to(feature.dtype), self.config)  # (BV, 2, 3)
        grid = F.affine_grid(theta, [b * v, 1, s, s], align_corners=False)  # (BV, S, S, 2)
        grid = grid.view(b, v * s, s, 2)  # all crops of a sample stacked along the height
        out = F.grid_sample(
            feature, grid, mode="bilinear", padding_mode="zeros", align_corners=False
        )
        return out.view(b, c, v, s, s).transpose(1, 2).contiguous()  # (B, V, C, S, S)
