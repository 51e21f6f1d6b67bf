"""Synthetic, self-consistent batches for tests and the inference benchmark.

Not training data: a scene is a handful of boxes on a road band, LiDAR returns on the boxes
and the ground, random images, and constant-velocity futures. Every tensor has the shapes and
frames of real data (:mod:`.records`), so the model runs exactly as it will on sensor input.
Images are blocks coloured by their class, so every task can be learnt (overfit tests).
"""

from __future__ import annotations

import math

import torch

from .config import Behavior, BevClass, DetClass, InteractionNetConfig, SegClass
from .painting import camera_from_ego, pinhole_intrinsics, projection_matrix
from .records import InteractionNetInput, InteractionNetTargets

CAMERA_YAWS_DEG = (-60.0, 0.0, 60.0)  # paper: left, front, right
CAMERA_FOV_DEG = 64.0  # LAV's camera (the paper's 120 deg would overlap the side cameras)
CAMERA_MOUNT = (1.5, 0.0, 2.4)  # LAV camera_x, camera_z (m)


def camera_projections(config: InteractionNetConfig) -> torch.Tensor:
    """(N_cam, 3, 4) projections of LAV-mounted cameras for ``image_hw`` images."""
    h, w = config.image_hw
    k = pinhole_intrinsics(w, h, CAMERA_FOV_DEG)
    mats = [
        projection_matrix(k, camera_from_ego(*CAMERA_MOUNT, yaw_deg=yaw))
        for yaw in CAMERA_YAWS_DEG[: config.num_cameras]
    ]
    return torch.stack(mats)


def _box_points(box: torch.Tensor, n: int, g: torch.Generator) -> torch.Tensor:
    """(n, 3) points on the surface band of a (5,) box x, y, yaw, length, width."""
    f = (torch.rand(n, generator=g) - 0.5) * box[3]
    s = (torch.rand(n, generator=g) - 0.5) * box[4]
    c, si = math.cos(float(box[2])), math.sin(float(box[2]))
    x = box[0] + c * f - si * s
    y = box[1] + si * f + c * s
    z = torch.rand(n, generator=g) * 1.5 - 1.0
    return torch.stack([x, y, z], dim=1)


def synthetic_batch(
    config: InteractionNetConfig,
    batch_size: int = 1,
    num_points: int = 4096,
    num_vehicles: int = 6,
    seed: int = 0,
) -> tuple[InteractionNetInput, InteractionNetTargets]:
    """A batch of random scenes: ``num_points`` LiDAR points and ``num_vehicles`` per sample."""
    g = torch.Generator().manual_seed(seed)
    (x0, x1), (y0, y1) = config.x_range, config.y_range
    h_img, w_img = config.image_hw
    hh, wh = config.head_hw
    t = config.num_waypoints
    dt = 1.0 / config.waypoint_hz
    steps = torch.arange(1, t + 1, dtype=torch.float32) * dt  # (T,) s
    m = num_vehicles + 2  # two pedestrians per scene
    boxes = torch.zeros(batch_size, m, 5)
    classes = torch.full((batch_size, m), int(DetClass.VEHICLE), dtype=torch.long)
    classes[:, num_vehicles:] = int(DetClass.PEDESTRIAN)
    points, batch_index = [], []
    agent_future = torch.zeros(batch_size, num_vehicles, t, 2)
    for b in range(batch_size):
        lo = torch.tensor([max(x0, 0.0) + 3.0, y0 + 3.0])  # ahead of the ego, on the grid
        hi = torch.tensor([x1 - 5.0, y1 - 3.0])
        xy = lo + torch.rand(m, 2, generator=g) * (hi - lo)
        yaw = (torch.rand(m, generator=g) - 0.5) * 2 * math.pi
        size = torch.tensor([4.5, 2.0]).expand(m, 2).clone()
        size[num_vehicles:] = torch.tensor([0.8, 0.8])
        boxes[b] = torch.cat([xy, yaw[:, None], size], dim=1)
        speed = torch.rand(num_vehicles, generator=g) * 8.0  # m/s
        heading = torch.stack([yaw[:num_vehicles].cos(), yaw[:num_vehicles].sin()], -1)
        agent_future[b] = xy[:num_vehicles, None] + heading[:, None] * (
            speed[:, None, None] * steps[:, None]
        )
        per_box = num_points // (2 * m)
        cloud = [_box_points(boxes[b, i], per_box, g) for i in range(m)]
        n_ground = num_points - per_box * m
        ground = torch.rand(n_ground, 3, generator=g) * torch.tensor([x1 - x0, y1 - y0, 0.0])
        cloud.append(ground + torch.tensor([x0, y0, -2.4]))
        cloud = torch.cat(cloud)
        intensity = torch.rand(cloud.shape[0], config.lidar_raw_dim - 3, generator=g)
        points.append(torch.cat([cloud, intensity], dim=1))
        batch_index.append(torch.full((cloud.shape[0],), b, dtype=torch.long))
    ego_speed = torch.rand(batch_size, generator=g) * 8.0
    ego_future = torch.stack([ego_speed[:, None] * steps, torch.zeros(batch_size, t)], dim=-1)
    bev = torch.zeros(batch_size, len(BevClass), hh, wh)
    bev[:, BevClass.ROAD, :, wh * 2 // 5 : wh * 3 // 5] = 1.0
    bev[:, BevClass.LANE_LINE, :, wh // 2] = 1.0
    bev[:, BevClass.UNAVAILABLE] = 1.0 - bev[:, BevClass.ROAD]
    # Images of 4 x 4 px blocks of one class each, coloured by class plus noise, so the
    # segmentation task is learnable.
    blocks = (batch_size, config.num_cameras, h_img // 4, w_img // 4)
    seg = torch.randint(0, len(SegClass), blocks, generator=g)
    seg = seg.repeat_interleave(4, dim=2).repeat_interleave(4, dim=3)  # (B, N_cam, H, W)
    palette = torch.rand(len(SegClass), 3, generator=g)
    noise = 0.1 * torch.rand(batch_size, config.num_cameras, 3, h_img, w_img, generator=g)
    images = (palette[seg].permute(0, 1, 4, 2, 3) * 0.9 + noise).clamp(0.0, 1.0)
    batch = InteractionNetInput(
        images=images,
        points=torch.cat(points),
        point_batch=torch.cat(batch_index),
        projections=camera_projections(config).expand(batch_size, -1, -1, -1).clone(),
        command=torch.full((batch_size,), int(Behavior.FOLLOW), dtype=torch.long),
        # The target is where the ego is after T steps: the plan is learnable from the
        # model's inputs (the planner sees no speed, see config.planner_speed_input).
        target_point=ego_future[:, -1].clone(),
        speed=ego_speed,
    )
    targets = InteractionNetTargets(
        boxes=boxes,
        box_classes=classes,
        box_valid=torch.ones(batch_size, m, dtype=torch.bool),
        bev_seg=bev,
        ego_future=ego_future,
        agent_pose=boxes[:, :num_vehicles, :3].clone(),
        agent_future=agent_future,
        agent_valid=torch.ones(batch_size, num_vehicles, dtype=torch.bool),
        image_seg=seg,
        stop=(torch.rand(batch_size, generator=g) > 0.5).float(),
        agent_size=boxes[:, :num_vehicles, 3:5].clone(),
    )
    return batch, targets
