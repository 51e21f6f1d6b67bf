"""Ego frame <-> BEV cells <-> vehicle frames."""

from __future__ import annotations

import math

import torch

from agents.interactionnet.geometry import cell_to_ego, ego_to_cell, ego_to_local, local_to_ego


def test_cells_forward_is_up_right_is_right():
    row, col = ego_to_cell(torch.tensor([[0.0, 0.0], [70.0, -40.0]]), 70.0, -40.0, 0.25)
    assert row.tolist() == [280.0, 0.0] and col.tolist() == [160.0, 0.0]
    xy = cell_to_ego(row, col, 70.0, -40.0, 0.25)
    torch.testing.assert_close(xy, torch.tensor([[0.0, 0.0], [70.0, -40.0]]))


def test_vehicle_frame_round_trip_and_direction():
    pose = torch.tensor([3.0, -2.0, math.pi / 2])  # facing +y (to the ego's right)
    ahead = local_to_ego(torch.tensor([[1.0, 0.0], [0.0, 1.0]]), pose)
    # 1 m ahead of it is +y; 1 m to its right is -x (CARLA: y right, so right of +y is -x)
    torch.testing.assert_close(ahead, torch.tensor([[3.0, -1.0], [2.0, -2.0]]))
    torch.testing.assert_close(ego_to_local(ahead, pose), torch.tensor([[1.0, 0.0], [0.0, 1.0]]))
