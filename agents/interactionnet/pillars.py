"""PointPillars (Lang et al. 2019) with a dynamic PointNet and a BEV CNN (paper Sec. III-B).

Pillars are ``pillar_size`` squares over ``x_range`` x ``y_range``. The canvas is laid out as
a top-down image with forward up: row ``r = floor((x_max - x) / s)``, column
``c = floor((y - y_min) / s)``. Each point is decorated with its painted scores, its offset
from the mean of its pillar and from the pillar centre, passed through a 2-layer PointNet
(Linear + BatchNorm + ReLU, paper), and max-pooled per pillar with a plain-torch scatter-max
(no torch_scatter). The BEV CNN follows LAV's ``ConvBackbone``: stride-2 stages, each
up-convolved to the first stage's resolution and concatenated into F (B, C, H/2, W/2).
"""

from __future__ import annotations

import torch
from torch import nn

from .config import InteractionNetConfig, SegClass

_BN = {"eps": 1e-3, "momentum": 0.01}  # LAV's BatchNorm settings for the BEV CNN


def scatter_max(values: torch.Tensor, index: torch.Tensor, size: int) -> torch.Tensor:
    """Row-wise max of ``values`` (P, C) grouped by ``index`` (P,) into (size, C).

    Groups without any row are 0. Differentiable (ties share the gradient).
    """
    out = values.new_zeros(size, values.shape[1])  # (size, C)
    idx = index.view(-1, 1).expand_as(values)  # (P, C)
    return out.scatter_reduce(0, idx, values, reduce="amax", include_self=False)


def scatter_mean(values: torch.Tensor, index: torch.Tensor, size: int) -> torch.Tensor:
    """Mean of ``values`` (P, C) grouped by ``index`` (P,) into (size, C); empty groups 0."""
    total = values.new_zeros(size, values.shape[1]).index_add_(0, index, values)
    count = values.new_zeros(size).index_add_(0, index, values.new_ones(index.shape[0]))
    return total / count.clamp_min(1.0).unsqueeze(1)


class PillarEncoder(nn.Module):
    """Points -> pillar canvas (B, C_p, H, W)."""

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        self.x_range, self.y_range = config.x_range, config.y_range
        self.size = config.pillar_size
        self.grid_hw = config.grid_hw
        # raw columns + painted scores + offset from pillar mean (3) + from pillar centre (2)
        c_in = config.lidar_raw_dim + len(SegClass) + 5
        c1, c2 = config.pointnet_channels
        self.pointnet = nn.Sequential(
            nn.Linear(c_in, c1, bias=False),
            nn.BatchNorm1d(c1, **_BN),
            nn.ReLU(inplace=True),
            nn.Linear(c1, c2, bias=False),
            nn.BatchNorm1d(c2, **_BN),
            nn.ReLU(inplace=True),
        )
        self.out_channels = c2

    def pillar_index(self, xy: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(P, 2) ego x, y -> (row (P,), col (P,), inside (P,) bool)."""
        h, w = self.grid_hw
        row = torch.floor((self.x_range[1] - xy[:, 0]) / self.size).long()
        col = torch.floor((xy[:, 1] - self.y_range[0]) / self.size).long()
        inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
        return row, col, inside

    def forward(
        self,
        points: torch.Tensor,
        batch_index: torch.Tensor,
        painted: torch.Tensor,
        batch_size: int,
    ) -> torch.Tensor:
        """Pillarise.

        Args:
            points: (P, lidar_raw_dim) ego-frame x, y, z, intensity (+ extra columns).
            batch_index: (P,) long sample of each point.
            painted: (P, 5) painted class scores.
            batch_size: B.

        Returns:
            (B, C_p, H, W) canvas; empty pillars are 0.
        """
        h, w = self.grid_hw
        cells = batch_size * h * w
        row, col, inside = self.pillar_index(points[:, :2])
        keep = inside.nonzero(as_tuple=True)[0]
        if keep.numel() == 0:  # no point in range: an empty canvas
            return points.new_zeros(batch_size, self.out_channels, h, w)
        points, painted, row, col = points[keep], painted[keep], row[keep], col[keep]
        flat = batch_index[keep] * (h * w) + row * w + col  # (P',) canvas cell of each point
        xyz = points[:, :3]
        cluster = xyz - scatter_mean(xyz, flat, cells)[flat]  # offset from the pillar mean
        centre = torch.stack(
            [
                self.x_range[1] - (row.to(xyz.dtype) + 0.5) * self.size,
                self.y_range[0] + (col.to(xyz.dtype) + 0.5) * self.size,
            ],
            dim=1,
        )  # (P', 2) pillar centres
        feats = torch.cat([points, painted, cluster, xyz[:, :2] - centre], dim=1)  # (P', D)
        if feats.shape[0] == 1 and self.training:
            feats, flat = feats.repeat(2, 1), flat.repeat(2)  # BatchNorm needs 2 values
        point_feats = self.pointnet(feats)  # (P', C_p)
        # Scatter-max channel-major, (C_p, B*H*W), so the canvas needs no transpose copy. The
        # PointNet ends in a ReLU (>= 0), so a max that includes the zero canvas is the same
        # max as scatter_max's (empty pillars stay 0), at half the cost.
        index = flat.view(1, -1).expand(self.out_channels, -1).contiguous()  # (C_p, P')
        canvas = point_feats.new_zeros(self.out_channels, cells).scatter_reduce(
            1, index, point_feats.t().contiguous(), reduce="amax", include_self=True
        )
        canvas = canvas.view(self.out_channels, batch_size, h, w).transpose(0, 1)
        return canvas.contiguous()  # (B, C_p, H, W); a no-op copy for B = 1


def _conv_bn_relu(c_in: int, c_out: int, stride: int = 1) -> list[nn.Module]:
    return [
        nn.Conv2d(c_in, c_out, 3, stride=stride, padding=1, bias=False),
        nn.BatchNorm2d(c_out, **_BN),
        nn.ReLU(inplace=True),
    ]


class BevBackbone(nn.Module):
    """LAV-style BEV CNN: canvas (B, C_p, H, W) -> F (B, C, H/2, W/2)."""

    def __init__(self, config: InteractionNetConfig, c_in: int) -> None:
        super().__init__()
        self.stages = nn.ModuleList()
        self.ups = nn.ModuleList()
        c_prev = c_in
        for i, (c, n, c_up) in enumerate(
            zip(config.bev_block_channels, config.bev_block_layers, config.bev_up_channels)
        ):
            layers = _conv_bn_relu(c_prev, c, stride=2)
            for _ in range(n - 1):
                layers += _conv_bn_relu(c, c)
            self.stages.append(nn.Sequential(*layers))
            k = 2**i  # stage i is at stride 2^(i+1); bring it back to stride 2
            # LAV: a 1x1 conv for the first stage, transposed convs (kernel = stride) after.
            up = (
                nn.Conv2d(c, c_up, 1, bias=False)
                if k == 1
                else nn.ConvTranspose2d(c, c_up, k, stride=k, bias=False)
            )
            self.ups.append(nn.Sequential(up, nn.BatchNorm2d(c_up, **_BN), nn.ReLU(inplace=True)))
            c_prev = c
        self.out_channels = config.feature_channels

    def forward(self, canvas: torch.Tensor) -> torch.Tensor:
        """(B, C_p, H, W) -> (B, C, H/2, W/2)."""
        x, outs = canvas, []
        for stage, up in zip(self.stages, self.ups):
            x = stage(x)  # (B, c_i, H / 2^(i+1), W / 2^(i+1))
            outs.append(up(x))  # (B, c_up_i, H/2, W/2)
        return torch.cat(outs, dim=1)
