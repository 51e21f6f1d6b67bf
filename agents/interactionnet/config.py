"""InteractionNet configuration: one frozen dataclass, two named presets.

``PAPER`` holds the dimensions the paper states (C = 384 at 160 x 160, 6 layers x 8 heads,
0.25 m pillars over x in [-10, 70], y in [-40, 40]) and LAV's numbers where the paper is
silent (agents spec A2). ``CPU`` is scaled down to train in about 90 minutes on 2 cores and to
run a tick in <= 25 ms on one core; every field where it differs from ``PAPER`` is listed in
``CPU_DEVIATIONS``. Variants are made with :func:`dataclasses.replace` (see :func:`ablation`);
a config is never mutated.

Frames: ego/LiDAR frame as CARLA, x forward, y right, z up (m); yaw in rad from +x towards +y.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace


class Behavior(enum.IntEnum):
    """High-level command = branch index (CARLA ``RoadOption`` value - 1, as LAV indexes it)."""

    LEFT = 0
    RIGHT = 1
    STRAIGHT = 2
    FOLLOW = 3
    CHANGE_LEFT = 4
    CHANGE_RIGHT = 5

    @classmethod
    def from_road_option(cls, value: int) -> Behavior:
        """Map a CARLA ``RoadOption`` value (1..6; VOID = -1 counts as follow) to a branch."""
        return cls.FOLLOW if value < 1 else cls(value - 1)


class SegClass(enum.IntEnum):
    """The five image classes of the ERFNet painting network (paper Sec. III-B)."""

    VEHICLE = 0
    PEDESTRIAN = 1
    ROAD = 2
    LANE_LINE = 3
    UNAVAILABLE = 4


class BevClass(enum.IntEnum):
    """The three channels of the BEV semantic head (independent sigmoids)."""

    ROAD = 0
    LANE_LINE = 1
    UNAVAILABLE = 2


class DetClass(enum.IntEnum):
    """The two CenterPoint heatmap classes."""

    VEHICLE = 0
    PEDESTRIAN = 1


class Ablation(enum.Enum):
    """The paper's variants (Sec. IV-B)."""

    FULL = "full"
    I = "I"  # noqa: E741 - the paper's name: no local transformer
    II = "II"  # no global transformer
    III = "III"  # neither


@dataclass(frozen=True)
class InteractionNetConfig:
    """All InteractionNet dimensions. Lengths in m, angles in rad, rates in Hz.

    Attributes:
        name: preset name, recorded with checkpoints.
        num_cameras: RGB cameras painted onto the LiDAR (paper: 3, yaw -60/0/60 deg).
        image_hw: (H, W) px the segmentation net is run at (paper silent; LAV 288 x 256).
        lidar_raw_dim: columns of a LiDAR point: x, y, z, intensity, then a one-hot time
            code of its slice when ``lidar_sweeps`` > 1 (so 4, or 4 + ``lidar_sweeps``).
        lidar_sweeps: LiDAR time slices per sample, the current sweep first, each earlier
            one moved into the ego frame of now (:mod:`.sweeps`). Paper: 1 (the current
            sweep L_t); LAV: 3. Both presets keep the paper's 1; 3 is an experiment
            (``ib-train --lidar-sweeps 3``).
        sweep_gap_s: time between slices, s (LAV: 0.25, its 4 Hz sample rate).
        max_points: at most this many on-grid points per sample and LiDAR slice are used,
            evenly spaced in the sensor's order (0 = all; LAV keeps all). Painting and pillars
            cost grows with the point count.
        seg_channels: ERFNet stage widths (ERFNet: 16, 64, 128).
        seg_blocks: non-bottleneck-1D blocks in stages 2 and 3 (ERFNet: 5, 8).
        seg_decoder_blocks: non-bottleneck-1D blocks after each decoder up-sampling (ERFNet: 2).
        x_range: BEV extent forward, [min, max) m (paper: -10, 70).
        y_range: BEV extent to the right, [min, max) m (paper: -40, 40).
        pillar_size: pillar side, m (paper: 0.25).
        pointnet_channels: widths of the 2 FC + BN + ReLU layers (LAV: 64, 64).
        bev_block_channels: BEV CNN stage widths; each stage starts with a stride-2 conv.
        bev_block_layers: 3x3 convs per stage (LAV ConvBackbone: 4, 6, 6).
        bev_up_channels: width of each stage after up-sampling to stage-1 resolution; their
            sum is C, the channel count of F (paper: 3 x 128 = 384).
        head_channels: hidden width of the detection / BEV-segmentation heads (LAV: 64).
        det_nms_kernel: max-pool NMS window at head resolution, cells (LAV: 7 at 0.25 m).
        det_max_per_class: detections kept per class (LAV: 15).
        det_min_score: minimum heatmap score of a detection (LAV: 0.1); one number, or one
            per :class:`DetClass` (vehicle, pedestrian). Inference only: training plans with
            the ground-truth agents, so an agent may raise it (``InteractionNetAgent``).
        det_ego_exclusion_m: detections closer than this to the ego origin are dropped (LAV 1 m).
        heatmap_min_radius: minimum Gaussian radius of a heatmap target, cells (CenterPoint: 2).
        heatmap_min_overlap: CornerNet IoU used for the Gaussian radius (CenterPoint: 0.1).
        crop_pixels: side of a rotated RoI crop, px (LAV: 96 on the 160 x 160 F).
        crop_size_m: side of a crop, m (LAV: 48 m).
        crop_rear_m: distance from the vehicle to the back edge of its crop (LAV: 6 m).
        local_tokens: tokens per crop side (paper: 6, i.e. 6 x 6 tokens).
        local_dim: token width of the local transformer.
        local_layers / local_heads: encoder depth and heads (paper: 6 x 8).
        global_layers / global_heads: encoder depth and heads (paper: 6 x 8).
        transformer_mlp_ratio: feed-forward width / token width (Vaswani: 4).
        transformer_dropout: dropout inside the encoders.
        max_others: other vehicles in the global transformer (paper: 9, so 10 tokens).
        embed_dim: per-vehicle embedding of the waypoint generator (paper: 512).
        wp_cnn_channels: widths of the stride-2 convs before the flatten.
        branch_hidden: hidden size of the behaviour-branch and other-vehicle GRUs (LAV: 64).
        num_waypoints: T, future positions per trajectory (LAV: 20).
        waypoint_hz: rate of the waypoints (LAV: 4 Hz, so a 5 s horizon).
        refine_iters: passes of the refinement GRU (LAV: 5).
        refine_lane_changes: refine lane-change plans too; LAV uses the unrefined branch for
            change-left / change-right, whose GNSS target does not show the lane change.
        planner_speed_input: add the ego's measured speed to the planner's embedding. The
            paper lists no such input and LAV's planner takes none; the first ``cpu`` run
            with it stood still (imitation's "inertia" shortcut: standing predicts
            standing), so it is off. Kept as a switch for that comparison.
        crop_jitter_m / crop_jitter_deg: training-time uniform noise on the other vehicles'
            crop poses, x (m) and yaw (deg), so the joint module tolerates detection errors
            (LAV ``feature_x_jitter`` 1.5 m, ``feature_angle_jitter`` 20 deg).
        use_local_transformer / use_global_transformer: ablation switches; when False the
            module is not built at all (absent from ``state_dict``).
        paint_detach: stop gradients from the detector into the segmentation net (the paper
            paints with a pre-trained ERFNet).
        use_stop_head: build the traffic-light / stop-sign stop classifier.
        det_weight / seg_weight / image_seg_weight / stop_weight: perception loss weights.
        box_weight / ori_weight / offset_weight: weights of the CenterPoint regressions.
        jpp_weight: lambda in L = L_per + lambda * L_jpp.
        plan_branch_weights: weight of each sample's planning L1 by its command, one per
            behaviour in :class:`Behavior` order (the weighted mean over the batch enters
            L_jpp; the logged ``planning`` stays the plain L1). Uniform by default, as the
            paper writes L_planning and as the shipped checkpoints were trained; LAV's
            ``branch_weights`` are (5, 5, 5, 1, 1, 1), the junction commands five times.
        branch_plan_weight: weight of a second planning L1, on the commanded branch before
            refinement (weighted by ``plan_branch_weights`` too), added to L_jpp. Ours, 0 by
            default: the paper supervises only the refined plan. LAV supervises every branch
            with its privileged BEV planner's plans (its cast loss), which we do not have;
            this supervises the commanded one with the expert's future instead.
    """

    name: str = "paper"
    num_cameras: int = 3
    image_hw: tuple[int, int] = (288, 256)
    lidar_raw_dim: int = 4
    lidar_sweeps: int = 1
    sweep_gap_s: float = 0.25
    max_points: int = 0
    seg_channels: tuple[int, int, int] = (16, 64, 128)
    seg_blocks: tuple[int, int] = (5, 8)
    seg_decoder_blocks: int = 2
    x_range: tuple[float, float] = (-10.0, 70.0)
    y_range: tuple[float, float] = (-40.0, 40.0)
    pillar_size: float = 0.25
    pointnet_channels: tuple[int, int] = (64, 64)
    bev_block_channels: tuple[int, ...] = (64, 128, 128)
    bev_block_layers: tuple[int, ...] = (4, 6, 6)
    bev_up_channels: tuple[int, ...] = (128, 128, 128)
    head_channels: int = 64
    det_nms_kernel: int = 7
    det_max_per_class: int = 15
    det_min_score: float | tuple[float, float] = 0.1
    det_ego_exclusion_m: float = 1.0
    heatmap_min_radius: int = 2
    heatmap_min_overlap: float = 0.1
    crop_pixels: int = 96
    crop_size_m: float = 48.0
    crop_rear_m: float = 6.0
    local_tokens: int = 6
    local_dim: int = 384
    local_layers: int = 6
    local_heads: int = 8
    global_layers: int = 6
    global_heads: int = 8
    transformer_mlp_ratio: int = 4
    transformer_dropout: float = 0.1
    max_others: int = 9
    embed_dim: int = 512
    wp_cnn_channels: tuple[int, ...] = (256, 256, 128, 64)
    branch_hidden: int = 64
    num_waypoints: int = 20
    waypoint_hz: float = 4.0
    refine_iters: int = 5
    refine_lane_changes: bool = False
    planner_speed_input: bool = False
    crop_jitter_m: float = 1.5
    crop_jitter_deg: float = 20.0
    use_local_transformer: bool = True
    use_global_transformer: bool = True
    paint_detach: bool = True
    use_stop_head: bool = True
    det_weight: float = 1.0
    seg_weight: float = 1.0
    image_seg_weight: float = 1.0
    stop_weight: float = 1.0
    box_weight: float = 1.0
    ori_weight: float = 1.0
    offset_weight: float = 1.0
    jpp_weight: float = 0.25
    plan_branch_weights: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
    branch_plan_weight: float = 0.0

    def __post_init__(self) -> None:
        if self.grid_hw[0] % 2 or self.grid_hw[1] % 2:
            raise ValueError(f"pillar grid {self.grid_hw} must be even (F is at half resolution)")
        if self.image_hw[0] % 8 or self.image_hw[1] % 8:
            raise ValueError(
                f"image_hw={self.image_hw} must be divisible by 8 (3 ERFNet downsamplers)"
            )
        if self.crop_pixels % self.local_tokens:
            raise ValueError(
                f"crop_pixels={self.crop_pixels} must be divisible by local_tokens="
                f"{self.local_tokens} (the token conv has stride = kernel)"
            )
        n_stage = len(self.bev_block_channels)
        if self.grid_hw[0] % 2**n_stage or self.grid_hw[1] % 2**n_stage:
            raise ValueError(f"pillar grid {self.grid_hw} must be divisible by 2^{n_stage}")
        if not n_stage == len(self.bev_block_layers) == len(self.bev_up_channels):
            raise ValueError(
                "bev_block_channels, bev_block_layers, bev_up_channels differ in length"
            )
        for dim, heads, what in (
            (self.local_dim, self.local_heads, "local"),
            (self.feature_channels, self.global_heads, "global"),
        ):
            if dim % heads:
                raise ValueError(f"{what} transformer width {dim} not divisible by {heads} heads")
        if not 0.0 <= self.crop_rear_m < self.crop_size_m:
            raise ValueError(f"crop_rear_m={self.crop_rear_m} outside [0, crop_size_m)")
        if self.max_others < 0 or self.num_waypoints < 2:
            raise ValueError("max_others must be >= 0 and num_waypoints >= 2")
        want = 4 if self.lidar_sweeps == 1 else 4 + self.lidar_sweeps
        if self.lidar_sweeps < 1 or self.lidar_raw_dim != want or not self.sweep_gap_s > 0:
            raise ValueError(f"lidar_sweeps={self.lidar_sweeps} needs lidar_raw_dim={want} "
                             f"(x, y, z, intensity + a one-hot slice code when > 1), not "
                             f"{self.lidar_raw_dim}, and sweep_gap_s > 0")
        w = self.plan_branch_weights
        if len(w) != self.num_behaviors or not all(x > 0 for x in w):
            raise ValueError(f"plan_branch_weights={w!r}: give {self.num_behaviors} weights > 0, "
                             "one per behaviour")
        if not self.branch_plan_weight >= 0:
            raise ValueError(f"branch_plan_weight={self.branch_plan_weight!r}: give a weight >= 0")
        floors = self.det_min_score
        floors = floors if isinstance(floors, tuple) else (floors,)
        if len(floors) not in (1, len(DetClass)) or not all(0.0 <= f <= 1.0 for f in floors):
            raise ValueError(f"det_min_score={self.det_min_score!r}: give one score in [0, 1] "
                             f"or one per class ({len(DetClass)})")

    @property
    def grid_hw(self) -> tuple[int, int]:
        """Pillar canvas (H, W): rows run along -x (forward is up), columns along +y."""
        h = round((self.x_range[1] - self.x_range[0]) / self.pillar_size)
        w = round((self.y_range[1] - self.y_range[0]) / self.pillar_size)
        return h, w

    @property
    def feature_hw(self) -> tuple[int, int]:
        """(H, W) of F: the first BEV stage has stride 2."""
        return self.grid_hw[0] // 2, self.grid_hw[1] // 2

    @property
    def feature_channels(self) -> int:
        """C, the channel count of F."""
        return sum(self.bev_up_channels)

    @property
    def head_hw(self) -> tuple[int, int]:
        """(H, W) of the detection / BEV-seg outputs (the heads up-convolve F by 2)."""
        return self.grid_hw

    @property
    def head_cell_m(self) -> float:
        """Side of a head-output cell, m."""
        return self.pillar_size

    @property
    def num_behaviors(self) -> int:
        """Behaviour branches (paper: 6)."""
        return len(Behavior)


PAPER = InteractionNetConfig()
"""The paper's dimensions; LAV's where the paper is silent (see docs/interactionnet.md)."""

CPU = replace(
    PAPER,
    name="cpu",
    image_hw=(48, 64),
    seg_channels=(8, 16, 32),
    seg_blocks=(1, 1),
    seg_decoder_blocks=0,
    max_points=8000,
    x_range=(-10.0, 54.0),
    y_range=(-32.0, 32.0),
    pillar_size=0.5,
    pointnet_channels=(16, 16),
    bev_block_channels=(24, 32, 48),
    bev_block_layers=(1, 2, 2),
    bev_up_channels=(16, 16, 16),
    head_channels=16,
    det_nms_kernel=3,
    heatmap_min_radius=1,
    crop_pixels=18,
    local_dim=48,
    local_layers=2,
    local_heads=4,
    global_layers=2,
    global_heads=4,
    transformer_mlp_ratio=2,
    embed_dim=128,
    wp_cnn_channels=(32, 16),
    refine_iters=2,
)
"""Scaled down for 2 CPU cores (every change is listed in ``CPU_DEVIATIONS``)."""

CPU_DEVIATIONS: dict[str, str] = {
    "image_hw": "48 x 64 px segmentation input instead of 288 x 256 (24x fewer pixels)",
    "seg_channels": "ERFNet stages 8 / 16 / 32 wide instead of 16 / 64 / 128",
    "seg_blocks": "1 + 1 non-bottleneck blocks instead of 5 + 8",
    "seg_decoder_blocks": "no decoder blocks, only the up-samplers",
    "max_points": "8,000 of the ~48,000 on-grid returns of the default 64-channel LiDAR, per "
                  "time slice",
    "x_range": "BEV cropped to 64 m x 64 m: 42 m ahead of the ego still fit in a crop",
    "y_range": "BEV cropped to +-32 m (LAV keeps vehicles within 25 m for training)",
    "pillar_size": "0.5 m pillars (128 x 128 canvas) instead of 0.25 m (320 x 320)",
    "pointnet_channels": "2 FC of 16 instead of 64",
    "bev_block_channels": "BEV CNN stages 24 / 32 / 48 wide instead of 64 / 128 / 128",
    "bev_block_layers": "1 / 2 / 2 convs per stage instead of 4 / 6 / 6",
    "bev_up_channels": "C = 3 x 16 = 48 at 64 x 64 (1 m) instead of 384 at 160 x 160 (0.5 m)",
    "head_channels": "16-wide heads instead of 64",
    "det_nms_kernel": "3 cells at 0.5 m instead of 7 at 0.25 m (1.5 m vs 1.75 m)",
    "heatmap_min_radius": "1 cell at 0.5 m instead of 2 at 0.25 m (same 0.5 m)",
    "crop_pixels": "18 px crops over the same 48 m (2.7 m per px) instead of 96 px (0.5 m)",
    "local_dim": "48-d local tokens instead of 384",
    "local_layers": "2 local encoder layers instead of 6",
    "local_heads": "4 heads instead of 8",
    "global_layers": "2 global encoder layers instead of 6",
    "global_heads": "4 heads instead of 8",
    "transformer_mlp_ratio": "MLP 2x wide instead of 4x",
    "embed_dim": "128-d vehicle embedding instead of 512",
    "wp_cnn_channels": "two stride-2 convs (32, 16) before the flatten instead of four",
    "refine_iters": "2 refinement passes instead of LAV's 5",
}
"""Why each ``CPU`` field differs from ``PAPER``."""

PRESETS: dict[str, InteractionNetConfig] = {"paper": PAPER, "cpu": CPU}
"""Named presets, for command lines."""


def with_sweeps(config: InteractionNetConfig, sweeps: int) -> InteractionNetConfig:
    """``config`` reading ``sweeps`` LiDAR time slices (point columns to match), a new object;
    the name gets ``-s<sweeps>`` unless it is the paper's one sweep."""
    if sweeps == config.lidar_sweeps:
        return config
    return replace(config, name=config.name + (f"-s{sweeps}" if sweeps > 1 else ""),
                   lidar_sweeps=sweeps, lidar_raw_dim=4 if sweeps == 1 else 4 + sweeps)


def ablation(config: InteractionNetConfig, variant: Ablation) -> InteractionNetConfig:
    """Return ``config`` with the transformers of ``variant`` removed (a new object)."""
    local = variant in (Ablation.FULL, Ablation.II)
    glob = variant in (Ablation.FULL, Ablation.I)
    suffix = "" if variant is Ablation.FULL else f"-{variant.value}"
    return replace(
        config,
        name=config.name + suffix,
        use_local_transformer=local,
        use_global_transformer=glob,
    )
