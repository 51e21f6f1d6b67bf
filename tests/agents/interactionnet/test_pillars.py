"""Pillarisation, scatter-max against a brute-force loop, BEV CNN shapes."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from agents.interactionnet.config import CPU, PAPER
from agents.interactionnet.pillars import BevBackbone, PillarEncoder, scatter_max, scatter_mean


def test_scatter_max_matches_a_loop():
    g = torch.Generator().manual_seed(1)
    values = torch.randn(300, 7, generator=g)
    index = torch.randint(0, 40, (300,), generator=g)
    out = scatter_max(values, index, 50)
    expected = torch.zeros(50, 7)
    for k in range(50):
        rows = values[index == k]
        if len(rows):
            expected[k] = rows.max(dim=0).values
    torch.testing.assert_close(out, expected)
    mean = scatter_mean(values, index, 50)
    for k in (0, 17, 39):
        torch.testing.assert_close(mean[k], values[index == k].mean(dim=0))


def test_scatter_max_is_differentiable_at_the_maximum():
    values = torch.tensor([[1.0], [3.0], [2.0]], requires_grad=True)
    scatter_max(values, torch.tensor([0, 0, 0]), 1).sum().backward()
    assert values.grad.view(-1).tolist() == [0.0, 1.0, 0.0]


def test_pillar_index_layout():
    enc = PillarEncoder(PAPER)
    xy = torch.tensor([[69.9, -39.9], [-9.9, 39.9], [0.0, 0.0], [70.5, 0.0], [0.0, -40.1]])
    row, col, inside = enc.pillar_index(xy)
    assert row[:3].tolist() == [0, 319, 280]  # forward is up; ego at row 280 (LAV)
    assert col[:3].tolist() == [0, 319, 160]
    assert inside.tolist() == [True, True, True, False, False]


def test_canvas_is_the_max_of_point_features_per_pillar():
    cfg = replace(CPU, x_range=(-8.0, 24.0), y_range=(-16.0, 16.0))  # 64 x 64 pillars
    enc = PillarEncoder(cfg).eval()
    g = torch.Generator().manual_seed(2)
    pts = torch.rand(500, 4, generator=g) * torch.tensor([32.0, 32.0, 2.0, 1.0])
    pts[:, :2] += torch.tensor([-8.0, -16.0])
    batch = torch.cat([torch.zeros(250), torch.ones(250)]).long()
    painted = torch.rand(500, 5, generator=g)
    canvas = enc(pts, batch, painted, 2)  # (2, C_p, 64, 64)
    assert canvas.shape == (2, 16, 64, 64)
    # Recompute one pillar by hand: the max over its points of the PointNet output.
    row, col, _ = enc.pillar_index(pts[:, :2])
    b, r, c = int(batch[0]), int(row[0]), int(col[0])
    members = ((batch == b) & (row == r) & (col == c)).nonzero(as_tuple=True)[0]
    xyz = pts[members, :3]
    centre = torch.tensor([24.0 - (r + 0.5) * 0.5, -16.0 + (c + 0.5) * 0.5])
    feats = torch.cat(
        [pts[members], painted[members], xyz - xyz.mean(0), xyz[:, :2] - centre], dim=1
    )
    expected = enc.pointnet(feats).max(dim=0).values
    torch.testing.assert_close(canvas[b, :, r, c], expected)
    occupied = set(zip(batch.tolist(), row.tolist(), col.tolist()))
    assert int((canvas.abs().sum(1) > 0).sum()) <= len(occupied)


def test_empty_and_single_point_clouds():
    enc = PillarEncoder(CPU).train()
    empty = enc(torch.zeros(0, 4), torch.zeros(0, dtype=torch.long), torch.zeros(0, 5), 1)
    assert empty.shape == (1, 16, 128, 128) and empty.abs().sum() == 0
    one = enc(torch.tensor([[5.0, 0.0, 0.0, 1.0]]), torch.zeros(1).long(), torch.zeros(1, 5), 1)
    assert one.shape == (1, 16, 128, 128)


@pytest.mark.parametrize(
    "config", [CPU, replace(PAPER, x_range=(-10.0, 22.0), y_range=(-16.0, 16.0))]
)
def test_backbone_gives_f_at_half_resolution(config):
    net = BevBackbone(config, config.pointnet_channels[1]).eval()
    h, w = config.grid_hw
    with torch.no_grad():
        f = net(torch.randn(1, config.pointnet_channels[1], h, w))
    assert f.shape == (1, config.feature_channels, h // 2, w // 2)
