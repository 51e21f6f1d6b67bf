"""Waypoint generator (paper Sec. III-C; LAV's ``cast`` / ``plan`` decoders, agents spec A2.6).

A CNN + flatten embeds each vehicle's F_hat into ``embed_dim`` (paper: 512). The ego runs 6
behaviour-branch GRUs (its measured speed is added to the embedding only with
``config.planner_speed_input``, off by default: the paper and LAV plan without it), each fed the
embedding at every step, whose per-step deltas are accumulated into T waypoints. The
commanded branch is then refined: a GRU with the embedding as initial state reads, at every
step, the normalised GNSS target and the current plan, and an MLP gives per-step corrections
whose cumulative sum is added to the plan (``refine_iters`` passes; lane changes keep the
unrefined branch, as in LAV). Other vehicles have one
GRU with accumulated deltas, in their own frame. All positions are in metres.
"""

from __future__ import annotations

import torch
from torch import nn

from .config import Behavior, InteractionNetConfig


class VehicleEmbedding(nn.Module):
    """F_hat (N, C, S, S) -> (N, embed_dim): stride-2 conv stages, flatten, Linear."""

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        c_prev, s = config.feature_channels, config.crop_pixels
        for c in config.wp_cnn_channels:
            layers += [
                nn.Conv2d(c_prev, c, 3, stride=2, padding=1, bias=False),
                nn.BatchNorm2d(c),
                nn.ReLU(inplace=True),
            ]
            c_prev, s = c, (s + 1) // 2
        self.cnn = nn.Sequential(*layers)
        self.fc = nn.Sequential(nn.Linear(c_prev * s * s, config.embed_dim), nn.ReLU(inplace=True))

    def forward(self, crops: torch.Tensor) -> torch.Tensor:
        """(N, C, S, S) -> (N, E)."""
        return self.fc(self.cnn(crops).flatten(1))


class DeltaGRU(nn.Module):
    """GRU fed the same embedding at each of T steps; Linear per-step delta; cumulative sum."""

    def __init__(self, embed_dim: int, hidden: int, steps: int) -> None:
        super().__init__()
        self.steps = steps
        self.gru = nn.GRU(embed_dim, hidden, batch_first=True)
        self.head = nn.Linear(hidden, 2)

    def forward(self, emb: torch.Tensor) -> torch.Tensor:
        """(N, E) -> (N, T, 2) positions relative to the vehicle, m."""
        seq = emb.unsqueeze(1).expand(-1, self.steps, -1)  # (N, T, E)
        out, _ = self.gru(seq)  # (N, T, H)
        return torch.cumsum(self.head(out), dim=1)


class EgoPlanner(nn.Module):
    """Behaviour branches + target-conditioned refinement for the ego."""

    def __init__(self, config: InteractionNetConfig) -> None:
        super().__init__()
        e, t = config.embed_dim, config.num_waypoints
        self.scale = config.crop_size_m / 2  # m; normalises the GRU inputs to about [-1, 1]
        self.iters = config.refine_iters
        self.refine_lane_changes = config.refine_lane_changes
        self.steps = t
        self.speed_embedding = nn.Linear(1, e) if config.planner_speed_input else None
        self.branches = nn.ModuleList(
            [DeltaGRU(e, config.branch_hidden, t) for _ in range(config.num_behaviors)]
        )
        self.refine_gru = nn.GRU(4, e, batch_first=True)
        self.refine_mlp = nn.Sequential(
            nn.Linear(e, config.branch_hidden),
            nn.ReLU(inplace=True),
            nn.Linear(config.branch_hidden, 2),
        )

    def forward(
        self,
        emb: torch.Tensor,
        command: torch.Tensor,
        target: torch.Tensor,
        speed: torch.Tensor,
        all_branches: bool = False,
    ) -> tuple[torch.Tensor | None, torch.Tensor, torch.Tensor]:
        """Plan.

        Args:
            emb: (B, E) ego embedding.
            command: (B,) long branch index (:class:`Behavior`).
            target: (B, 2) GNSS target in the ego frame, m.
            speed: (B,) ego speed, m/s (used only with ``planner_speed_input``).
            all_branches: also run the branches that were not commanded.

        Returns:
            the unrefined branches (B, 6, T, 2) or None, the commanded branch before
            refinement (B, T, 2), and the refined commanded plan (B, T, 2), m (unrefined for
            lane changes unless ``refine_lane_changes``). Only the commanded branch is
            needed (and trained), so by default only it runs: one GRU per distinct command
            in the batch instead of six.
        """
        e = emb  # (B, E)
        if self.speed_embedding is not None:
            e = emb + self.speed_embedding(speed.unsqueeze(-1).to(emb.dtype) / 10.0)
        branches = None
        if all_branches:
            branches = torch.stack([branch(e) for branch in self.branches], dim=1)  # (B,6,T,2)
            plan = branches[torch.arange(e.shape[0], device=e.device), command]  # (B, T, 2)
        else:
            plan = e.new_zeros(e.shape[0], self.steps, 2)
            for k in command.unique().tolist():
                idx = (command == k).nonzero(as_tuple=True)[0]
                plan = plan.index_copy(0, idx, self.branches[k](e[idx]))
        goal = (target / self.scale).unsqueeze(1).expand(-1, self.steps, -1)  # (B, T, 2)
        h0 = e.unsqueeze(0).contiguous()  # (1, B, E): the embedding is the initial state
        refined = plan
        for _ in range(self.iters):
            out, _ = self.refine_gru(torch.cat([goal, refined / self.scale], dim=-1), h0)
            refined = refined + torch.cumsum(self.refine_mlp(out), dim=1)  # (B, T, 2)
        if not self.refine_lane_changes:  # LAV: lane changes keep the unrefined branch
            lane_change = (command == Behavior.CHANGE_LEFT) | (command == Behavior.CHANGE_RIGHT)
            refined = torch.where(lane_change[:, None, None], plan, refined)
        return branches, plan, refined
