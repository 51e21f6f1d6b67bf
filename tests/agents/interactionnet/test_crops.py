"""The rotated crop puts a known BEV feature at the right canonical place."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
import torch

from agents.interactionnet.crops import RotatedRoiCrop, crop_pixel_to_local
from agents.interactionnet.geometry import ego_to_local, local_to_ego

from .conftest import TINY

# F of TINY is 32 x 32 cells of 1 m; a 24 px crop of 24 m samples exactly at cell centres.
CFG = replace(TINY, crop_pixels=24, crop_size_m=24.0, crop_rear_m=3.0)


def _hot(row: int, col: int, channels: int = 2) -> torch.Tensor:
    f = torch.zeros(1, channels, *CFG.feature_hw)
    f[0, :, row, col] = torch.arange(1, channels + 1).float()
    return f


def _cell_of(x: float, y: float) -> tuple[int, int]:
    """F cell (1 m) containing ego point (x, y)."""
    return int(CFG.x_range[1] - x), int(y - CFG.y_range[0])


def test_canonical_position_of_the_vehicle():
    f, s = crop_pixel_to_local(20.5, 11.5, CFG)  # between pixel centres, at the vehicle
    assert (f, s) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert crop_pixel_to_local(0, 12, CFG) == pytest.approx((20.5, 0.5))  # top row: 20.5 m


def test_ego_crop_is_axis_aligned():
    crop = RotatedRoiCrop(CFG)(_hot(*_cell_of(10.5, 0.5)), torch.zeros(1, 1, 3))
    assert crop.shape == (1, 1, 2, 24, 24)
    # 10.5 m ahead, 0.5 m right: f = 20.5 - i, s = j - 11.5 -> (i, j) = (10, 12)
    assert crop[0, 0, 0, 10, 12] == 1.0 and crop[0, 0, 1, 10, 12] == 2.0
    assert crop[0, 0, 0].sum() == 1.0


def test_rotated_vehicle_sees_the_hot_cell_at_its_canonical_place():
    # A vehicle at (5, -3) facing +y (yaw 90 deg): a point 6.5 m ahead of it and 2.5 m to
    # its right is at ego (5 - 2.5, -3 + 6.5) = (2.5, 3.5), F cell (21, 19).
    pose = torch.tensor([[[5.0, -3.0, math.pi / 2]]])
    feature = _hot(*_cell_of(2.5, 3.5))
    assert feature[0, 0, 21, 19] == 1.0
    crop = RotatedRoiCrop(CFG)(feature, pose)[0, 0, 0]  # (24, 24)
    i, j = 20.5 - 6.5, 2.5 + 11.5  # (14, 14)
    assert crop[int(i), int(j)] == pytest.approx(1.0, abs=1e-6)
    assert crop.sum() == pytest.approx(1.0, abs=1e-5)


@pytest.mark.parametrize("yaw_deg", [-150.0, -30.0, 30.0, 135.0])
def test_any_rotation_peaks_where_the_geometry_says(yaw_deg):
    pose = torch.tensor([4.0, 2.0, math.radians(yaw_deg)])
    wanted = local_to_ego(torch.tensor([[6.0, -3.0]]), pose)[0]  # 6 m ahead, 3 m to the left
    q = torch.floor(wanted) + 0.5  # snap to the nearest F cell centre
    feature = _hot(*_cell_of(*q.tolist()), channels=1)
    crop = RotatedRoiCrop(CFG)(feature, pose.view(1, 1, 3))[0, 0, 0]
    f, s = ego_to_local(q.view(1, 2), pose)[0].tolist()
    i_exp, j_exp = 20.5 - f, s + 11.5  # continuous crop pixel of the point
    flat = int(crop.argmax())
    i, j = divmod(flat, 24)
    assert abs(i - i_exp) <= 1.0 and abs(j - j_exp) <= 1.0
    # bilinear weights near a rotated cell sum to the hot value's footprint (<= 1 per pixel)
    assert 0.2 < float(crop.max()) <= 1.0


def test_several_vehicles_in_one_call_and_gradients_reach_f():
    feature = torch.randn(2, 3, *CFG.feature_hw, requires_grad=True)
    poses = torch.tensor([[[0.0, 0.0, 0.0], [5.0, 5.0, 1.0]], [[0.0, 0.0, 0.0], [-2.0, 3.0, -2.0]]])
    crops = RotatedRoiCrop(CFG)(feature, poses)
    assert crops.shape == (2, 2, 3, 24, 24)
    single = RotatedRoiCrop(CFG)(feature[1:], poses[1:, 1:])
    torch.testing.assert_close(crops[1, 1], single[0, 0])
    crops.sum().backward()
    assert feature.grad.abs().sum() > 0
