"""InteractionNet (Fu et al., arXiv 2309.03475): perception -> joint planning & prediction.

Pipeline (paper Fig. 2): ERFNet segments the three RGB images; PointPainting gives every
LiDAR point the class scores of its pixel; PointPillars + a BEV CNN make F (C x H x W);
CenterPoint heads detect vehicles and pedestrians and a BEV head segments road / lane line /
unavailable; rotated crops of F around the ego and up to 9 vehicles go through the local
transformer, the global transformer and the waypoint generator. The collision-aware
controller (:mod:`.controller`) turns the output into a ``VehicleControl``.

Which vehicles are predicted: at inference the nearest detected vehicles; with targets, the
ground-truth agents (a random subset of 1..9 in training, the nearest 9 in eval mode), so the
prediction loss compares like with like (LAV crops ground-truth vehicles in training too).
"""

from __future__ import annotations

import torch
from torch import nn

from .config import DetClass, InteractionNetConfig
from .heads import BevSegHead, DetectionHead, Detections, decode_detections
from .jpp import JointPlanningPrediction
from .losses import LossTerms, compute_losses
from .painting import PointPainter
from .pillars import BevBackbone, PillarEncoder
from .records import InteractionNetInput, InteractionNetOutput, InteractionNetTargets
from .segmentation import ImageSegmentation
from .stop_head import StopHead

_DEFAULT_VEHICLE_SIZE = (4.5, 2.0)  # m, used when a ground-truth agent has no size


class InteractionNet(nn.Module):
    """The full model. ``forward(batch, targets=None) -> (output, losses or None)``."""

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        self.config = config
        self.segmentation = ImageSegmentation(config)
        self.painter = PointPainter()
        self.pillars = PillarEncoder(config)
        self.backbone = BevBackbone(config, self.pillars.out_channels)
        self.det_head = DetectionHead(config)
        self.bev_head = BevSegHead(config)
        if config.use_stop_head:
            self.stop_head = StopHead(config, config.seg_channels[2])
        self.jpp = JointPlanningPrediction(config)

    def perception_parameters(self) -> list[nn.Parameter]:
        """Everything but the joint planning and prediction module (frozen in stage 2)."""
        return [p for name, p in self.named_parameters() if not name.startswith("jpp.")]

    def jpp_parameters(self) -> list[nn.Parameter]:
        """The joint planning and prediction module (stage 2 trains only these)."""
        return list(self.jpp.parameters())

    def _point_subset(
        self, points: torch.Tensor, batch_index: torch.Tensor, b: int
    ) -> torch.Tensor:
        """Indices of the points used: on the BEV grid (the others never reach a pillar), at
        most ``max_points`` per sample and LiDAR slice (``max_points * lidar_sweeps`` per
        sample, evenly spaced over the slices in order), as the sensor ordered them."""
        _, _, on_grid = self.pillars.pillar_index(points[:, :2])
        keep = on_grid.nonzero(as_tuple=True)[0]  # (P',)
        cap = self.config.max_points * self.config.lidar_sweeps
        if cap <= 0 or keep.numel() <= cap:
            return keep
        parts = []
        for i in range(b):
            idx = keep[batch_index[keep] == i] if b > 1 else keep
            if idx.numel() > cap:
                idx = idx[torch.linspace(0, idx.numel() - 1, cap, device=idx.device).long()]
            parts.append(idx)
        return torch.cat(parts)

    def forward(
        self,
        batch: InteractionNetInput,
        targets: InteractionNetTargets | None = None,
        *,
        run_jpp: bool = True,
        return_attention: bool = False,
        all_branches: bool = False,
        run_bev_seg: bool = True,
    ) -> tuple[InteractionNetOutput, LossTerms | None]:
        """Run the model; with ``targets`` also compute :class:`LossTerms`.

        ``run_jpp=False`` skips joint planning and prediction (perception-only training).
        ``return_attention`` fills ``output.jpp.local_attention`` (paper Fig. 4).
        ``all_branches`` fills ``output.jpp.ego_branches`` with every behaviour's plan.
        ``run_bev_seg=False`` skips the BEV map, which driving does not use (inference only).
        """
        if targets is not None and not run_bev_seg:
            raise ValueError(
                "the BEV map is needed for the losses: run_bev_seg=False is inference-only"
            )
        b = batch.batch_size
        n_cam = batch.images.shape[1]
        # Perception: segment, paint, pillarise.
        seg_logits, encoded = self.segmentation(batch.images.flatten(0, 1))  # (B N_cam, 5, H, W)
        seg_logits = seg_logits.view(b, n_cam, *seg_logits.shape[1:])  # (B, N_cam, 5, H, W)
        scores = seg_logits.softmax(dim=2)
        if self.config.paint_detach:
            scores = scores.detach()
        keep = self._point_subset(batch.points, batch.point_batch, b)
        points, point_batch = batch.points[keep], batch.point_batch[keep]  # (P', D), (P',)
        painted = self.painter(points, point_batch, scores, batch.projections)  # (P', 5)
        canvas = self.pillars(points, point_batch, painted, b)  # (B, C_p, H, W)
        feature = self.backbone(canvas)  # F: (B, C, H/2, W/2)
        maps = self.det_head(feature)
        detections = decode_detections(maps, self.config)
        bev_logits = self.bev_head(feature) if run_bev_seg else None  # (B, 3, H, W)
        stop_logit = None
        if hasattr(self, "stop_head"):
            stop_logit = self.stop_head(encoded.view(b, n_cam, *encoded.shape[1:]))
        # Which other vehicles to plan with.
        if targets is not None:
            pose, valid, source, size = _select_agents(targets, self.config, random=self.training)
        else:
            pose, valid, source, size = _select_detections(detections, self.config)
        jpp = None
        if run_jpp:
            jpp = self.jpp(
                feature,
                pose,
                valid,
                batch.command.long(),
                batch.target_point,
                batch.speed,
                return_attention=return_attention,
                all_branches=all_branches,
            )
        output = InteractionNetOutput(
            image_seg_logits=seg_logits,
            detection_maps=maps,
            detections=detections,
            bev_seg_logits=bev_logits,
            stop_logit=stop_logit,
            jpp=jpp,
            others_source=source,
            others_size=size,
        )
        losses = (compute_losses(output, targets, self.config, batch.command)
                  if targets is not None else None)
        return output, losses


def _pad_selection(
    chosen: list[torch.Tensor], poses: torch.Tensor, sizes: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per-sample index lists into (B, M, 3) poses / (B, M, 2) sizes -> padded tensors."""
    b = len(chosen)
    n = max((len(c) for c in chosen), default=0)
    pose = poses.new_zeros(b, n, 3)
    size = sizes.new_zeros(b, n, 2)
    valid = torch.zeros(b, n, dtype=torch.bool, device=poses.device)
    source = torch.full((b, n), -1, dtype=torch.long, device=poses.device)
    for i, idx in enumerate(chosen):
        k = len(idx)
        pose[i, :k], size[i, :k] = poses[i, idx], sizes[i, idx]
        valid[i, :k], source[i, :k] = True, idx
    return pose, valid, source, size


def _nearest(xy: torch.Tensor, candidates: torch.Tensor, limit: int) -> torch.Tensor:
    """Indices of ``candidates`` (long) sorted by distance of (M, 2) ``xy``, at most ``limit``."""
    order = xy[candidates].norm(dim=-1).argsort()
    return candidates[order[:limit]]


def _select_detections(
    det: Detections, config: InteractionNetConfig
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """The nearest ``max_others`` detected vehicles of each sample."""
    is_vehicle = det.valid & (det.classes == DetClass.VEHICLE)  # (B, K)
    chosen = [
        _nearest(det.boxes[i, :, :2], is_vehicle[i].nonzero(as_tuple=True)[0], config.max_others)
        for i in range(det.boxes.shape[0])
    ]
    return _pad_selection(chosen, det.boxes[..., :3], det.boxes[..., 3:5])


def _select_agents(
    targets: InteractionNetTargets, config: InteractionNetConfig, random: bool
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Ground-truth agents: a random subset of 1..max_others (training) or the nearest."""
    chosen = []
    for i in range(targets.agent_pose.shape[0]):
        cand = targets.agent_valid[i].nonzero(as_tuple=True)[0]
        limit = min(len(cand), config.max_others)
        if random and limit > 0:
            k = int(torch.randint(1, limit + 1, ()))
            chosen.append(cand[torch.randperm(len(cand), device=cand.device)[:k]])
        else:
            chosen.append(_nearest(targets.agent_pose[i, :, :2], cand, limit))
    sizes = targets.agent_size
    if sizes is None:
        sizes = targets.agent_pose.new_tensor(_DEFAULT_VEHICLE_SIZE).expand(
            *targets.agent_pose.shape[:2], 2
        )
    return _pad_selection(chosen, targets.agent_pose, sizes)
