"""PointPainting gathers the right pixel; the camera helpers project as CARLA does."""

from __future__ import annotations

import math

import torch

from agents.interactionnet.painting import (
    PointPainter,
    camera_from_ego,
    pinhole_intrinsics,
    projection_matrix,
    scale_projection,
)

# A hand-made camera: depth = x, u = y + 5, v = z + 3 for points at x = 1.
_P = torch.tensor([[0.0, 1.0, 0.0, 5.0], [0.0, 0.0, 1.0, 3.0], [1.0, 0.0, 0.0, 0.0]])


def _scores(h: int, w: int, k: int = 5) -> torch.Tensor:
    """(k, h, w) scores with a unique value per pixel and class: 1000 c + 10 r + col."""
    c = torch.arange(k).view(k, 1, 1) * 1000.0
    r = torch.arange(h).view(1, h, 1) * 10.0
    q = torch.arange(w).view(1, 1, w).float()
    return c + r + q


def test_painting_gathers_the_pixel_each_point_projects_to():
    h, w = 6, 8
    scores = _scores(h, w).view(1, 1, 5, h, w)
    points = torch.tensor(
        [
            [1.0, 0.0, 0.0],  # u = 5, v = 3
            [1.0, -5.0, -3.0],  # u = 0, v = 0: the corner pixel
            [1.0, 2.9, 2.9],  # u = 7.9 -> col 7, v = 5.9 -> row 5
            [-1.0, 0.0, 0.0],  # behind the camera
            [1.0, 3.0, 0.0],  # u = 8: just outside
        ]
    )
    out = PointPainter()(points, torch.zeros(5, dtype=torch.long), scores, _P.view(1, 1, 3, 4))
    classes = torch.arange(5) * 1000.0
    torch.testing.assert_close(out[0], classes + 30 + 5)
    torch.testing.assert_close(out[1], classes)
    torch.testing.assert_close(out[2], classes + 50 + 7)
    assert out[3].abs().sum() == 0 and out[4].abs().sum() == 0


def test_last_camera_wins_and_batches_use_their_own_images():
    h, w = 6, 8
    s = _scores(h, w)
    scores = torch.stack([torch.stack([s, s + 1e5]), torch.stack([s + 2e5, s + 3e5])])
    proj = _P.expand(2, 2, 3, 4).clone()
    proj[1, 1, 0, 3] = 100.0  # sample 1, camera 1 looks elsewhere: u = y + 100
    points = torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    out = PointPainter()(points, torch.tensor([0, 1]), scores, proj)
    base = torch.arange(5) * 1000.0 + 35
    torch.testing.assert_close(out[0], base + 1e5)  # seen by both cameras: the last one
    torch.testing.assert_close(out[1], base + 2e5)  # only sample 1's camera 0 sees it


def test_pinhole_camera_projects_ahead_and_right_as_carla():
    w, h = 64, 48
    k = pinhole_intrinsics(w, h, 90.0)
    assert math.isclose(float(k[0, 0]), 32.0, rel_tol=1e-6)  # w / (2 tan 45)
    front = projection_matrix(k, camera_from_ego(1.5, 0.0, 2.4, yaw_deg=0.0))
    right = projection_matrix(k, camera_from_ego(1.5, 0.0, 2.4, yaw_deg=60.0))

    def pixel(p, xyz):
        uvw = p @ torch.tensor([*xyz, 1.0])
        return float(uvw[0] / uvw[2]), float(uvw[1] / uvw[2]), float(uvw[2])

    u, v, d = pixel(front, (11.5, 0.0, 2.4))  # straight ahead at camera height
    assert (u, v) == (32.0, 24.0) and math.isclose(d, 10.0, rel_tol=1e-6)
    u, _, _ = pixel(front, (11.5, 2.0, 2.4))  # to the right: larger column
    assert u > 32.0
    _, v, _ = pixel(front, (11.5, 0.0, 0.0))  # below: larger row
    assert v > 24.0
    ang = math.radians(60.0)  # on the optical axis of the right camera
    u, v, _ = pixel(right, (1.5 + 10 * math.cos(ang), 10 * math.sin(ang), 2.4))
    assert math.isclose(u, 32.0, abs_tol=1e-4) and math.isclose(v, 24.0, abs_tol=1e-4)


def test_scale_projection_follows_an_image_resize():
    k = pinhole_intrinsics(64, 48, 90.0)
    p = projection_matrix(k, camera_from_ego(0.0, 0.0, 0.0, 0.0))
    half = scale_projection(p, 0.5, 0.5)
    x = torch.tensor([10.0, 1.0, -2.0, 1.0])
    a, b = p @ x, half @ x
    torch.testing.assert_close(b[:2] / b[2], 0.5 * a[:2] / a[2])
