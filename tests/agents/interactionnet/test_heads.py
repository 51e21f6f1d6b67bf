"""Detection and BEV heads: shapes, decoding round trip, losses that can tell right from wrong."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
import torch

from agents.interactionnet.config import CPU, PAPER
from agents.interactionnet.det_targets import render_detection_targets
from agents.interactionnet.heads import (
    BevSegHead,
    DetectionHead,
    DetectionMaps,
    bev_seg_loss,
    decode_detections,
    focal_heatmap_loss,
    max_filter,
)

from .conftest import TINY


@pytest.mark.parametrize("config", [TINY, CPU, PAPER])
def test_head_shapes(config):
    h, w = config.feature_hw
    f = torch.randn(1, config.feature_channels, min(h, 40), min(w, 40))  # spatially cropped F
    maps = DetectionHead(config)(f)
    for m in (maps.heatmap, maps.size, maps.orientation, maps.offset):
        assert m.shape == (1, 2, 2 * f.shape[2], 2 * f.shape[3])
    assert BevSegHead(config)(f).shape == (1, 3, 2 * f.shape[2], 2 * f.shape[3])
    # Heatmaps start at the CenterNet prior, ~0.1.
    assert float(torch.sigmoid(maps.heatmap.detach()).mean()) == pytest.approx(0.1, abs=0.05)


def _maps_from_targets(boxes, classes):
    """Perfect predictions: logits +-10 from the rendered targets, regressions at the cells."""
    valid = torch.ones(classes.shape, dtype=torch.bool)
    t = render_detection_targets(boxes, classes, valid, TINY)
    b, _, h, w = t.heatmap.shape
    heat = torch.where(t.heatmap == 1.0, 10.0, -10.0)
    size, ori, off = (torch.zeros(b, 2, h * w) for _ in range(3))
    for i in range(classes.shape[1]):
        idx = t.index[0, i]
        size[0, :, idx], ori[0, :, idx], off[0, :, idx] = (
            t.size[0, i],
            t.orientation[0, i],
            t.offset[0, i],
        )
    shape = (b, 2, h, w)
    return DetectionMaps(heat, size.view(shape), ori.view(shape), off.view(shape)), t


def test_decoding_recovers_the_boxes():
    boxes = torch.tensor([[[10.3, 2.2, 0.5, 4.5, 2.0], [4.1, -7.7, -2.0, 0.8, 0.7]]])
    maps, _ = _maps_from_targets(boxes, torch.tensor([[0, 1]]))
    det = decode_detections(maps, TINY)
    assert det.boxes.shape == (1, 2 * TINY.det_max_per_class, 5)
    assert int(det.valid.sum()) == 2
    got = det.boxes[det.valid]
    assert det.classes[det.valid].tolist() == [0, 1]
    torch.testing.assert_close(got[:, :2], boxes[0, :, :2], atol=1e-4, rtol=0)
    torch.testing.assert_close(got[:, 3:], boxes[0, :, 3:], atol=1e-4, rtol=0)
    torch.testing.assert_close(got[:, 2], boxes[0, :, 2], atol=1e-4, rtol=0)


def test_decoding_drops_the_ego_and_weak_peaks():
    boxes = torch.tensor([[[0.2, 0.1, 0.0, 4.5, 2.0], [8.0, 3.0, 0.0, 4.5, 2.0]]])
    maps, _ = _maps_from_targets(boxes, torch.tensor([[0, 0]]))
    det = decode_detections(maps, TINY)
    assert int(det.valid.sum()) == 1  # the box on the ego is not another vehicle
    maps.heatmap[:] = -5.0  # every score ~0.007 < det_min_score
    assert int(decode_detections(maps, TINY).valid.sum()) == 0


def test_per_class_floors_drop_each_class_at_its_own_score():
    boxes = torch.tensor([[[10.3, 2.2, 0.5, 4.5, 2.0], [4.1, -7.7, -2.0, 0.8, 0.7]]])
    maps, _ = _maps_from_targets(boxes, torch.tensor([[0, 1]]))
    veh, ped = maps.heatmap[:, 0], maps.heatmap[:, 1]
    veh[veh == 10.0] = -1.0  # the vehicle's peak score: sigmoid(-1) = 0.27
    ped[ped == 10.0] = 0.0  # the pedestrian's: 0.5
    peak = torch.sigmoid(maps.heatmap.flatten(2).max(-1).values)[0]  # (2,) peak per class
    assert 0.2 < float(peak[0]) < 0.3 and float(peak[1]) > 0.3

    def kept(floors):
        det = decode_detections(maps, replace(TINY, det_min_score=floors))
        return det.classes[det.valid].tolist()

    assert kept((0.2, 0.2)) == [0, 1]
    assert kept((0.3, 0.2)) == [1]  # only the vehicle floor rose above the vehicle peak
    assert kept((0.2, float(peak[1]) + 0.01)) == [0]
    assert kept(0.3) == [1]  # one number is both floors
    with pytest.raises(ValueError, match="det_min_score"):
        replace(TINY, det_min_score=(0.1, 0.2, 0.3))


def test_focal_loss_prefers_the_right_heatmap():
    boxes = torch.tensor([[[10.0, 2.0, 0.0, 4.5, 2.0]]])
    maps, t = _maps_from_targets(boxes, torch.tensor([[0]]))
    right = focal_heatmap_loss(maps.heatmap, t.heatmap)
    wrong = focal_heatmap_loss(torch.roll(maps.heatmap, 10, dims=-1), t.heatmap)
    assert right < 0.1 * wrong


def test_bev_loss_is_bce():
    logits = torch.tensor([[[[0.0, 2.0]]]]).expand(1, 3, 1, 2)
    target = torch.tensor([[[[1.0, 0.0]]]]).expand(1, 3, 1, 2)
    expected = (math.log(2.0) + math.log(1 + math.exp(2.0))) / 2
    assert float(bev_seg_loss(logits, target)) == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("k", [3, 7])
def test_max_filter_is_max_pool_with_stride_one(k):
    x = torch.randn(2, 2, 19, 23)
    expected = torch.nn.functional.max_pool2d(x, k, stride=1, padding=k // 2)
    torch.testing.assert_close(max_filter(x, k), expected)
