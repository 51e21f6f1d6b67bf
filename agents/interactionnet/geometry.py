"""BEV grid geometry shared by the heads, the crops and the targets.

Ego frame as CARLA: x forward, y right (m), yaw in rad from +x towards +y, so a point
``(f, s)`` in a vehicle's frame (forward, right) is at ``p + R(yaw) (f, s)`` with the usual
``R = [[cos, -sin], [sin, cos]]``. BEV images put forward up: row ``(x_max - x) / cell``,
column ``(y - y_min) / cell`` (continuous; cell ``(r, c)`` covers ``[r, r + 1) x [c, c + 1)``).
"""

from __future__ import annotations

import torch


def ego_to_cell(
    xy: torch.Tensor, x_max: float, y_min: float, cell: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """(..., 2) ego x, y -> continuous (row (...), col (...)) of a BEV grid."""
    return (x_max - xy[..., 0]) / cell, (xy[..., 1] - y_min) / cell


def cell_to_ego(
    row: torch.Tensor, col: torch.Tensor, x_max: float, y_min: float, cell: float
) -> torch.Tensor:
    """Continuous (row, col) (...) -> (..., 2) ego x, y; inverse of :func:`ego_to_cell`."""
    return torch.stack([x_max - row * cell, y_min + col * cell], dim=-1)


def rotate(xy: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Rotate (..., 2) vectors by (...) yaw: R(yaw) @ xy."""
    c, s = torch.cos(yaw), torch.sin(yaw)
    return torch.stack([c * xy[..., 0] - s * xy[..., 1], s * xy[..., 0] + c * xy[..., 1]], -1)


def local_to_ego(local: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
    """(..., T, 2) points in a vehicle's frame -> ego frame; ``pose`` (..., 3) = x, y, yaw."""
    return rotate(local, pose[..., None, 2]) + pose[..., None, :2]


def ego_to_local(xy: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
    """(..., T, 2) ego-frame points -> a vehicle's frame; inverse of :func:`local_to_ego`."""
    return rotate(xy - pose[..., None, :2], -pose[..., None, 2])
