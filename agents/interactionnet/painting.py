"""PointPainting (Vora et al. 2020): each LiDAR point takes the class scores of its pixel.

The projection is an input tensor, so this module needs nothing from the harness. A camera's
3 x 4 matrix ``P`` maps a homogeneous ego-frame point ``(x, y, z, 1)`` to ``(u w, v w, w)``,
``w`` the depth along the optical axis; ``u`` is the column and ``v`` the row in continuous
pixel coordinates, pixel ``(r, c)`` covering ``[c, c + 1) x [r, r + 1)``. Points with
``w <= 0`` or outside the image are not seen by that camera; points seen by no camera keep
zero scores; where cameras overlap the last one wins (LAV's ``point_painting.py``).

Helpers build ``P`` from a pinhole camera mounted CARLA-style (x forward, y right, z up, yaw
in degrees, positive to the right).
"""

from __future__ import annotations

import math

import torch
from torch import nn


def pinhole_intrinsics(width: int, height: int, fov_deg: float) -> torch.Tensor:
    """CARLA's pinhole K (3, 3): focal = width / (2 tan(fov / 2)), centre at (W/2, H/2)."""
    f = width / (2.0 * math.tan(math.radians(fov_deg) / 2.0))
    return torch.tensor([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])


def camera_from_ego(
    x: float, y: float, z: float, yaw_deg: float, pitch_deg: float = 0.0
) -> torch.Tensor:
    """(4, 4) transform from the ego frame to a camera's optical frame (x right, y down, z ahead).

    The camera sits at ``(x, y, z)`` in the ego frame, turned ``yaw_deg`` to the right and
    ``pitch_deg`` up (CARLA sensor transform convention).
    """
    yaw, pitch = math.radians(yaw_deg), math.radians(pitch_deg)
    cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
    forward = torch.tensor([cp * cy, cp * sy, sp])  # (3,) in the ego frame
    right = torch.tensor([-sy, cy, 0.0])
    # Component-wise cross product; the CARLA frame is left-handed, so right x forward = down.
    down = torch.linalg.cross(right, forward)
    rot = torch.stack([right, down, forward])  # (3, 3) rows: optical axes in ego coordinates
    out = torch.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = -rot @ torch.tensor([x, y, z])
    return out


def projection_matrix(intrinsics: torch.Tensor, cam_from_ego: torch.Tensor) -> torch.Tensor:
    """P = K [R | t]: (..., 3, 3) and (..., 4, 4) -> (..., 3, 4)."""
    return intrinsics @ cam_from_ego[..., :3, :]


def scale_projection(proj: torch.Tensor, sx: float, sy: float) -> torch.Tensor:
    """Rescale (..., 3, 4) projections for an image resized by ``sx`` (width) and ``sy``."""
    scale = torch.tensor([sx, sy, 1.0], dtype=proj.dtype, device=proj.device)
    return proj * scale.view(3, 1)


class PointPainter(nn.Module):
    """Gather per-camera class scores at the pixel each point projects to.

    No parameters: softmax probabilities are painted, as in PointPainting.
    """

    @staticmethod
    def _project(
        xyz1: torch.Tensor, batch_index: torch.Tensor, projections: torch.Tensor
    ) -> torch.Tensor:
        """(P, 4) homogeneous points -> (P, N_cam * 3) (u w, v w, w) per camera.

        One matmul per sample: gathering a (3, 4) matrix per point and camera costs more
        than the projection itself.
        """
        b = projections.shape[0]
        mats = projections.reshape(b, -1, 4).transpose(1, 2)  # (B, 4, N_cam * 3)
        if b == 1:
            return xyz1 @ mats[0]
        out = xyz1.new_empty(xyz1.shape[0], mats.shape[-1])
        for i in range(b):
            rows = (batch_index == i).nonzero(as_tuple=True)[0]
            out[rows] = xyz1[rows] @ mats[i]
        return out

    def forward(
        self,
        points: torch.Tensor,
        batch_index: torch.Tensor,
        scores: torch.Tensor,
        projections: torch.Tensor,
    ) -> torch.Tensor:
        """Paint points.

        Args:
            points: (P, >=3) ego-frame points; only x, y, z are used.
            batch_index: (P,) long, the sample of each point.
            scores: (B, N_cam, K, H, W) class scores of each camera's image.
            projections: (B, N_cam, 3, 4) ego -> pixel projections for those images.

        Returns:
            (P, K) scores; zeros where no camera sees the point.
        """
        n_points = points.shape[0]
        _, n_cam, k, h, w = scores.shape
        out = scores.new_zeros(n_points, k)  # (P, K)
        if n_points == 0:
            return out
        xyz1 = torch.cat([points[:, :3], points.new_ones(n_points, 1)], dim=1)  # (P, 4)
        uvw = self._project(xyz1, batch_index, projections).view(n_points, n_cam, 3)
        depth = uvw[..., 2]
        uv = torch.floor(uvw[..., :2] / depth.clamp_min(1e-6).unsqueeze(-1))  # (P, N_cam, 2)
        u, v = uv[..., 0], uv[..., 1]  # column, row
        seen = (depth > 1e-6) & (u >= 0) & (u < w) & (v >= 0) & (v < h)  # (P, N_cam)
        # The last camera that sees a point wins: weight cameras by index and take the max.
        rank = torch.where(seen, torch.arange(1, n_cam + 1, device=seen.device), 0)
        best, cam = rank.max(dim=1)  # (P,), (P,)
        idx = (best > 0).nonzero(as_tuple=True)[0]  # (P_seen,)
        if idx.numel() == 0:
            return out
        c = cam[idx]
        row, col = v[idx, c].long(), u[idx, c].long()
        out[idx] = scores[batch_index[idx], c, :, row, col]  # (P_seen, K)
        return out
