"""The paper's Fig. 4 drawn from one model tick: the predicted BEV segmentation over the
ego crop beside the first local-transformer layer's attention over its 6 x 6 tokens.

Pure drawing (OpenCV, BGR images); ``scripts/interactionnet_figures.py`` drives a route and
calls it. Ego-frame coordinates are (forward, right) m; the crop is the model's ego crop
(:func:`agents.interactionnet.crops.crop_theta`), ego near the bottom edge.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from agents.interactionnet.config import BevClass, InteractionNetConfig
from agents.interactionnet.crops import crop_theta
from agents.interactionnet.records import InteractionNetOutput
from harness.runner.bev_canvas import PAPER_PALETTE, BevPalette, box_corners

TOP_TOKENS = 3
"""Tokens marked with a red dashed box on the segmentation (paper: "regions with high scores")."""


def crop_extent(config: InteractionNetConfig) -> tuple[float, float, float]:
    """(rear, front, half width) of the ego crop in the ego frame, m."""
    return (-config.crop_rear_m, config.crop_size_m - config.crop_rear_m,
            config.crop_size_m / 2)


def crop_bev(bev_prob: torch.Tensor, config: InteractionNetConfig, px: int) -> torch.Tensor:
    """(3, H, W) BEV probabilities -> (3, px, px) over the ego crop (same warp as the model)."""
    theta = crop_theta(bev_prob.new_zeros(1, 3), config)
    grid = F.affine_grid(theta, [1, 1, px, px], align_corners=False)
    return F.grid_sample(bev_prob[None], grid, mode="bilinear", padding_mode="zeros",
                         align_corners=False)[0]


def segmentation_image(prob: torch.Tensor, palette: BevPalette = PAPER_PALETTE) -> np.ndarray:
    """(3, H, W) probabilities -> (H, W, 3) BGR: unavailable, road, lane line where > 0.5."""
    img = np.empty(prob.shape[1:] + (3,), np.uint8)
    img[:] = palette.background[::-1]
    for cls, rgb in ((BevClass.UNAVAILABLE, palette.unavailable), (BevClass.ROAD, palette.road),
                     (BevClass.LANE_LINE, palette.lane_line)):
        img[(prob[int(cls)] > 0.5).numpy()] = rgb[::-1]
    return img


def crop_px(fwd_right: np.ndarray, config: InteractionNetConfig, px: int) -> np.ndarray:
    """(..., 2) ego-frame (forward, right) m -> (..., 2) crop-panel (col, row) px."""
    rear, _, half = crop_extent(config)
    fc = half + rear  # forward of the crop centre
    col = (fwd_right[..., 1] / half + 1) * px / 2
    row = ((fc - fwd_right[..., 0]) / half + 1) * px / 2
    return np.stack([col, row], -1)


def _boxes(img: np.ndarray, boxes: np.ndarray, config: InteractionNetConfig, colour, filled):
    """Draw (N, 5) ego-frame boxes x, y, yaw (towards +y), length, width on a crop panel."""
    if len(boxes):
        polys = list(np.round(crop_px(box_corners(*boxes.T), config, img.shape[0])).astype(int))
        if filled:
            cv2.fillPoly(img, polys, colour, cv2.LINE_AA)
        cv2.polylines(img, polys, True, (20, 20, 20) if filled else colour, 2, cv2.LINE_AA)


def _dashed_rect(img: np.ndarray, x0: int, y0: int, x1: int, y1: int, colour,
                 dash: int = 6) -> None:
    for (ax, ay), (bx, by) in (((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)),
                               ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))):
        n = max(1, int(math.hypot(bx - ax, by - ay) // dash))
        pts = [(int(ax + (bx - ax) * k / n), int(ay + (by - ay) * k / n)) for k in range(n + 1)]
        for k in range(0, n, 2):
            cv2.line(img, pts[k], pts[k + 1], colour, 2, cv2.LINE_AA)


def _put(img, text, org, scale=0.45, colour=(20, 20, 20), thick=1) -> None:
    cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, thick, cv2.LINE_AA)


def fig4_image(output: InteractionNetOutput, ego_length_width: tuple[float, float], t: float,
               config: InteractionNetConfig, scores: np.ndarray, px: int = 288,
               palette: BevPalette = PAPER_PALETTE) -> np.ndarray:
    """Fig. 4 of one model tick (``output`` with the BEV map; batch row 0; the ego's length
    and width, m; simulation time ``t``, s) and its (6, 6) ``scores``: a
    (px + 56, 2 px + 86, 3) uint8 BGR image: segmentation | attention + colour bar.

    Raises:
        ValueError: ``px`` is not a multiple of the tokens per side.
    """
    g = config.local_tokens
    if px % g:
        raise ValueError(f"--panel-px {px} must be a multiple of the {g} tokens per side")
    cell = px // g
    prob = torch.sigmoid(output.bev_seg_logits[0].float())
    seg = segmentation_image(crop_bev(prob, config, px), palette)
    length, width = ego_length_width
    _boxes(seg, np.array([[0.0, 0.0, 0.0, length, width]]), config, palette.ego[::-1], True)
    jpp = output.jpp
    valid = jpp.others_valid[0].numpy()
    others = np.concatenate([jpp.others_pose[0].numpy(), output.others_size[0].numpy()], 1)
    _boxes(seg, others[valid], config, palette.vehicle[::-1], False)
    heat_seg = seg.copy()
    for k in np.argsort(scores, axis=None)[::-1][:TOP_TOKENS]:
        r, c = divmod(int(k), g)
        _dashed_rect(seg, c * cell + 2, r * cell + 2, (c + 1) * cell - 3, (r + 1) * cell - 3,
                     (0, 0, 255))
    lo, hi = float(scores.min()), float(scores.max())
    norm = (scores - lo) / (hi - lo) if hi > lo else np.zeros_like(scores)
    up = cv2.resize(norm.astype(np.float32), (px, px), interpolation=cv2.INTER_LINEAR)
    heat = cv2.applyColorMap(np.clip(up * 255, 0, 255).astype(np.uint8), cv2.COLORMAP_JET)
    heat = cv2.addWeighted(heat, 0.7, heat_seg, 0.3, 0.0)
    for i in range(1, g):
        cv2.line(heat, (i * cell, 0), (i * cell, px), (255, 255, 255), 1)
        cv2.line(heat, (0, i * cell), (px, i * cell), (255, 255, 255), 1)
    for r in range(g):
        for c in range(g):
            _put(heat, f"{scores[r, c]:.2f}", (c * cell + 4, r * cell + cell // 2 + 4), 0.38,
                 (255, 255, 255))
    top, gap, bar = 40, 12, 20
    img = np.full((px + top + 16, 2 * px + gap + bar + 54, 3), 255, np.uint8)
    img[top:top + px, :px] = seg
    img[top:top + px, px + gap:2 * px + gap] = heat
    ramp = np.linspace(255, 0, px).astype(np.uint8)[:, None].repeat(bar, 1)
    x0 = 2 * px + gap + 6
    img[top:top + px, x0:x0 + bar] = cv2.applyColorMap(ramp, cv2.COLORMAP_JET)
    _put(img, f"{hi:.2f}", (x0 + bar + 3, top + 10), 0.38)
    _put(img, f"{lo:.2f}", (x0 + bar + 3, top + px), 0.38)
    _put(img, "predicted BEV segmentation (ego crop)", (4, 16), 0.45, thick=1)
    _put(img, f"t = {t:.1f} s   {config.crop_size_m:g} m crop, ego at the bottom",
          (4, 33), 0.38)
    _put(img, f"1st-layer local attention, {g}x{g} tokens", (px + gap, 16), 0.45)
    _put(img, f"mean over heads, summed over queries (sum {scores.sum():.1f})",
         (px + gap, 33), 0.38)
    return img
