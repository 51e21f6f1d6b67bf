"""Typed batches in and out of :class:`~agents.interactionnet.model.InteractionNet`.

Frames: ego/LiDAR frame as CARLA, x forward, y right, z up (m), yaw rad from +x towards +y.
Trajectories are T = ``num_waypoints`` future positions at ``waypoint_hz`` (t = 1..T), in the
ego frame of the current tick. Points of all samples are concatenated, with a batch index.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch

from .heads import DetectionMaps, Detections
from .jpp import JppOutput

IGNORE_INDEX = 255
"""Image-segmentation label ignored by the loss."""


def _map_tensors(obj, fn):  # type: ignore[no-untyped-def]
    """A copy of dataclass ``obj`` with ``fn`` applied to each tensor field."""
    kwargs = {}
    for f in fields(obj):
        value = getattr(obj, f.name)
        kwargs[f.name] = fn(value) if isinstance(value, torch.Tensor) else value
    return type(obj)(**kwargs)


@dataclass
class InteractionNetInput:
    """What the agent sees on one tick (SENSORS track, nothing privileged).

    Attributes:
        images: (B, N_cam, 3, H, W) float RGB in [0, 1], H x W = ``image_hw``.
        points: (P, lidar_raw_dim) float ego-frame x, y, z, intensity (+ extra columns).
        point_batch: (P,) long sample index of each point.
        projections: (B, N_cam, 3, 4) ego -> pixel projections of ``images`` (see painting.py).
        command: (B,) long :class:`~agents.interactionnet.config.Behavior`.
        target_point: (B, 2) GNSS target in the ego frame, m.
        speed: (B,) ego speed, m/s.
    """

    images: torch.Tensor
    points: torch.Tensor
    point_batch: torch.Tensor
    projections: torch.Tensor
    command: torch.Tensor
    target_point: torch.Tensor
    speed: torch.Tensor

    @property
    def batch_size(self) -> int:
        """B."""
        return self.images.shape[0]

    def to(self, device: torch.device | str) -> InteractionNetInput:
        """A copy on ``device``."""
        return _map_tensors(self, lambda t: t.to(device))


@dataclass
class InteractionNetTargets:
    """Supervision for one batch. Optional fields switch their loss term off when None.

    Attributes:
        boxes: (B, M, 5) x, y, yaw, length, width of vehicles and pedestrians, ego frame.
        box_classes: (B, M) long :class:`~agents.interactionnet.config.DetClass`.
        box_valid: (B, M) bool.
        bev_seg: (B, 3, H_h, W_h) {0, 1} road / lane line / unavailable at head resolution.
        ego_future: (B, T, 2) expert positions, m.
        agent_pose: (B, A, 3) x, y, yaw of other vehicles with a known future.
        agent_future: (B, A, T, 2) their future positions, ego frame, m.
        agent_valid: (B, A) bool.
        image_seg: (B, N_cam, H, W) long :class:`SegClass` ids, ``IGNORE_INDEX`` = unlabelled.
        stop: (B,) float {0, 1}: the expert is stopping for a red light or a stop sign.
        agent_size: (B, A, 2) length, width, m (used for the controller's boxes only).
    """

    boxes: torch.Tensor
    box_classes: torch.Tensor
    box_valid: torch.Tensor
    bev_seg: torch.Tensor
    ego_future: torch.Tensor
    agent_pose: torch.Tensor
    agent_future: torch.Tensor
    agent_valid: torch.Tensor
    image_seg: torch.Tensor | None = None
    stop: torch.Tensor | None = None
    agent_size: torch.Tensor | None = None

    def to(self, device: torch.device | str) -> InteractionNetTargets:
        """A copy on ``device``."""
        return _map_tensors(self, lambda t: t.to(device))


@dataclass
class InteractionNetOutput:
    """Everything the model predicts for one batch.

    Attributes:
        image_seg_logits: (B, N_cam, 5, H, W) ERFNet logits.
        detection_maps: raw CenterPoint maps at head resolution.
        detections: decoded boxes (ego frame).
        bev_seg_logits: (B, 3, H_h, W_h) BEV logits (sigmoid per channel); None when the
            forward pass skipped it.
        stop_logit: (B,) logit of "stop for a light / sign", or None without the head.
        jpp: trajectories; None when the forward pass skipped joint planning and prediction.
        others_source: (B, N) long index of each predicted vehicle in ``detections`` (inference)
            or in the targets' agents (training); -1 for padding.
        others_size: (B, N, 2) length, width, m, of each predicted vehicle.
    """

    image_seg_logits: torch.Tensor
    detection_maps: DetectionMaps
    detections: Detections
    bev_seg_logits: torch.Tensor | None
    stop_logit: torch.Tensor | None
    jpp: JppOutput | None
    others_source: torch.Tensor
    others_size: torch.Tensor
