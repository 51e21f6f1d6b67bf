"""Joint planning and prediction: crops -> local -> global -> waypoints (paper Sec. III-C).

Ablations (paper Sec. IV-B) remove modules, not just their effect: with
``use_local_transformer=False`` (InteractionNet-I) there is no ``local`` submodule, with
``use_global_transformer=False`` (II) no ``global_`` submodule, and III has neither.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from .config import InteractionNetConfig
from .crops import RotatedRoiCrop
from .geometry import local_to_ego
from .global_transformer import GlobalTransformer
from .local_transformer import LocalTransformer
from .waypoints import DeltaGRU, EgoPlanner, VehicleEmbedding


@dataclass
class JppOutput:
    """Trajectories in the ego frame, m; T = ``num_waypoints`` at ``waypoint_hz``.

    Attributes:
        ego_branches: (B, 6, T, 2) unrefined behaviour-branch plans, or None unless asked
            for (only the commanded branch is computed by default).
        ego_plan: (B, T, 2) refined plan of the commanded branch.
        ego_branch: (B, T, 2) the commanded branch before refinement (None in stand-ins).
        others_future: (B, N, T, 2) predicted positions of the other vehicles (0 where padded).
        others_pose: (B, N, 3) x, y, yaw the other vehicles were cropped at (jittered in
            training); their forecasts are made in this frame.
        others_valid: (B, N) bool.
        local_attention: (B, heads, 36, 36) first-layer local attention of the ego crop, when
            asked for and the local transformer exists; else None.
    """

    ego_branches: torch.Tensor | None
    ego_plan: torch.Tensor
    others_future: torch.Tensor
    others_pose: torch.Tensor
    others_valid: torch.Tensor
    local_attention: torch.Tensor | None = None
    ego_branch: torch.Tensor | None = None


class JointPlanningPrediction(nn.Module):
    """F and the vehicles' poses -> the ego plan and the other vehicles' futures."""

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        self.crop = RotatedRoiCrop(config)
        self.jitter_m, self.jitter_deg = config.crop_jitter_m, config.crop_jitter_deg
        if config.use_local_transformer:
            self.local = LocalTransformer(config)
        if config.use_global_transformer:
            self.global_ = GlobalTransformer(config)
        self.embed = VehicleEmbedding(config)
        self.ego_planner = EgoPlanner(config)
        self.other_predictor = DeltaGRU(
            config.embed_dim, config.branch_hidden, config.num_waypoints
        )

    def _jitter(self, poses: torch.Tensor) -> torch.Tensor:
        """(B, N, 3) poses plus uniform x and yaw noise (training only, LAV)."""
        scale = poses.new_tensor([self.jitter_m, 0.0, math.radians(self.jitter_deg)])
        return poses + (torch.rand_like(poses) * 2 - 1) * scale

    def forward(
        self,
        feature: torch.Tensor,
        others_pose: torch.Tensor,
        others_valid: torch.Tensor,
        command: torch.Tensor,
        target_point: torch.Tensor,
        speed: torch.Tensor,
        return_attention: bool = False,
        all_branches: bool = False,
    ) -> JppOutput:
        """Run the module.

        Args:
            feature: (B, C, H, W) F.
            others_pose: (B, N, 3) ego-frame x, y, yaw of up to ``max_others`` vehicles.
            others_valid: (B, N) bool, False for padding.
            command: (B,) long behaviour.
            target_point: (B, 2) ego-frame GNSS target, m.
            speed: (B,) ego speed, m/s.
            return_attention: also return the ego crop's first-layer local attention.
            all_branches: also run the behaviour branches that were not commanded.
        """
        b, n = others_valid.shape
        if self.training and n:
            others_pose = self._jitter(others_pose)
        ego = others_pose.new_zeros(b, 1, 3)  # the ego is at the origin, facing +x
        poses = torch.cat([ego, others_pose], dim=1)  # (B, V, 3), V = 1 + N
        valid = torch.cat([others_valid.new_ones(b, 1), others_valid], dim=1)  # (B, V)
        crops = self.crop(feature, poses)  # (B, V, C, S, S)
        v, c, s = crops.shape[1], crops.shape[2], crops.shape[-1]
        x = crops.flatten(0, 1)  # (BV, C, S, S)
        attn = None
        if hasattr(self, "local"):
            x, attn = self.local(x, return_attention=return_attention)  # F*
            if attn is not None:
                attn = attn.view(b, v, *attn.shape[1:])[:, 0]  # (B, heads, L, L), ego crop
        x = x.view(b, v, c, s, s)
        if hasattr(self, "global_"):
            x = self.global_(x, poses, valid)  # F_hat
        emb = self.embed(x.flatten(0, 1)).view(b, v, -1)  # (B, V, E)
        branches, branch, plan = self.ego_planner(
            emb[:, 0], command, target_point, speed, all_branches
        )
        t = plan.shape[1]
        local = self.other_predictor(emb[:, 1:].reshape(b * n, emb.shape[-1])).view(b, n, t, 2)
        others = local_to_ego(local, others_pose) * others_valid[..., None, None].to(local.dtype)
        return JppOutput(
            ego_branches=branches,
            ego_plan=plan,
            others_future=others,
            others_pose=others_pose,
            others_valid=others_valid,
            local_attention=attn,
            ego_branch=branch,
        )
