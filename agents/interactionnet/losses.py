"""InteractionNet losses (paper Sec. III-E).

L_per = L_det + L_seg (+ the ERFNet image loss and the stop-head BCE, both ours to train in
the same pass); L_det = CenterNet focal heatmap + L1 on size, orientation and offset
(CenterPoint); L_seg = BCE on the BEV map. L_jpp = L_planning + L_prediction, L1 on the
commanded (refined) ego plan and on every predicted other vehicle. L = L_per + lambda L_jpp.
The paper writes sums over t (and vehicles); we take means (LAV's ``F.l1_loss``), which only
rescales lambda, and lambda = 0.25 matches LAV's ``mot + 4 (det + seg)``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch
import torch.nn.functional as F

from .config import InteractionNetConfig
from .det_targets import DetectionTargets, render_detection_targets
from .heads import bev_seg_loss, focal_heatmap_loss, gather_at, masked_l1
from .records import IGNORE_INDEX, InteractionNetOutput, InteractionNetTargets


@dataclass(frozen=True)
class LossTerms:
    """Scalar loss tensors; the three sums are what the training stages minimise.

    Attributes:
        heatmap / box / orientation / offset: CenterPoint terms (unweighted).
        bev_seg: BEV BCE. image_seg: ERFNet cross-entropy. stop: stop-head BCE.
        planning / prediction: L1, m (planning unweighted, whatever the branch weights).
        branch: L1 of the commanded branch before refinement, m (unweighted; in L_jpp
        only with ``branch_plan_weight`` > 0). perception: L_per (weighted). jpp: L_jpp (with the
        planning L1s weighted by ``plan_branch_weights``). total: L_per + lambda L_jpp.
    """

    heatmap: torch.Tensor
    box: torch.Tensor
    orientation: torch.Tensor
    offset: torch.Tensor
    bev_seg: torch.Tensor
    image_seg: torch.Tensor
    stop: torch.Tensor
    planning: torch.Tensor
    prediction: torch.Tensor
    perception: torch.Tensor
    branch: torch.Tensor
    jpp: torch.Tensor
    total: torch.Tensor

    def as_floats(self) -> dict[str, float]:
        """Every term as a float, for logs."""
        return {f.name: float(getattr(self, f.name).detach()) for f in fields(self)}


def detection_loss(
    output: InteractionNetOutput, det: DetectionTargets
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """(heatmap, box, orientation, offset) losses from rendered targets."""
    maps = output.detection_maps
    heat = focal_heatmap_loss(maps.heatmap, det.heatmap)
    box = masked_l1(gather_at(maps.size, det.index), det.size, det.mask)
    ori = masked_l1(gather_at(maps.orientation, det.index), det.orientation, det.mask)
    off = masked_l1(gather_at(maps.offset, det.index), det.offset, det.mask)
    return heat, box, ori, off


def prediction_targets(
    output: InteractionNetOutput, targets: InteractionNetTargets
) -> tuple[torch.Tensor, torch.Tensor]:
    """Ground-truth futures (B, N, T, 2) of the predicted vehicles and their mask (B, N)."""
    source = output.others_source  # (B, N) index into the targets' agents
    b, n = source.shape
    t = targets.agent_future.shape[2]
    idx = source.clamp_min(0)[..., None, None].expand(b, n, t, 2)
    gt = targets.agent_future.gather(1, idx)  # (B, N, T, 2)
    return gt, (source >= 0) & output.jpp.others_valid


def _plan_l1(
    plan: torch.Tensor, future: torch.Tensor, w: torch.Tensor | None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Plain and command-weighted mean L1 of (B, T, 2) plans, m; ``w`` (B,) or None."""
    per_sample = (plan - future).abs().mean(dim=(1, 2))  # (B,)
    plain = per_sample.mean()
    return plain, plain if w is None else (w * per_sample).sum() / w.sum()  # LAV branch_weights


def compute_losses(
    output: InteractionNetOutput,
    targets: InteractionNetTargets,
    config: InteractionNetConfig,
    command: torch.Tensor | None = None,
) -> LossTerms:
    """All loss terms for a batch; terms whose targets are missing are 0. ``command`` (B,)
    long: the batch's behaviours, for ``config.plan_branch_weights`` (None: uniform)."""
    if output.bev_seg_logits is None:
        raise ValueError("losses need the BEV map: run the model with run_bev_seg=True")
    zero = output.bev_seg_logits.new_zeros(())
    det = render_detection_targets(targets.boxes, targets.box_classes, targets.box_valid, config)
    heat, box, ori, off = detection_loss(output, det)
    l_det = heat + config.box_weight * box + config.ori_weight * ori + config.offset_weight * off
    bev = bev_seg_loss(output.bev_seg_logits, targets.bev_seg)
    image = zero
    if targets.image_seg is not None:
        logits = output.image_seg_logits.flatten(0, 1)  # (B N_cam, 5, H, W)
        labels = targets.image_seg.flatten(0, 1).long()  # (B N_cam, H, W)
        if bool((labels != IGNORE_INDEX).any()):
            image = F.cross_entropy(logits, labels, ignore_index=IGNORE_INDEX)
    stop = zero
    if targets.stop is not None and output.stop_logit is not None:
        stop = F.binary_cross_entropy_with_logits(output.stop_logit, targets.stop.float())
    perception = (
        config.det_weight * l_det
        + config.seg_weight * bev
        + config.image_seg_weight * image
        + config.stop_weight * stop
    )
    planning = weighted = prediction = branch = zero
    if output.jpp is not None:
        w = None
        if command is not None and any(x != 1.0 for x in config.plan_branch_weights):
            w = output.jpp.ego_plan.new_tensor(config.plan_branch_weights)[command]  # (B,)
        planning, weighted = _plan_l1(output.jpp.ego_plan, targets.ego_future, w)
        if output.jpp.ego_branch is not None:  # 0 x branch adds exactly 0 by default
            branch, branch_weighted = _plan_l1(output.jpp.ego_branch, targets.ego_future, w)
            weighted = weighted + config.branch_plan_weight * branch_weighted
        gt, mask = prediction_targets(output, targets)  # (B, N, T, 2), (B, N)
        prediction = masked_l1(output.jpp.others_future.flatten(2), gt.flatten(2), mask)
    jpp = weighted + prediction
    return LossTerms(
        heatmap=heat,
        box=box,
        orientation=ori,
        offset=off,
        bev_seg=bev,
        image_seg=image,
        stop=stop,
        planning=planning,
        prediction=prediction,
        perception=perception,
        branch=branch,
        jpp=jpp,
        total=perception + config.jpp_weight * jpp,
    )
