"""ERFNet-style segmentation and the stop head: shapes at every preset."""

from __future__ import annotations

from dataclasses import replace

import pytest
import torch

from agents.interactionnet.config import CPU, PAPER
from agents.interactionnet.segmentation import ImageSegmentation
from agents.interactionnet.stop_head import StopHead

from .conftest import TINY


@pytest.mark.parametrize("config", [TINY, CPU, replace(PAPER, image_hw=(64, 64))])
def test_segmentation_and_stop_head_shapes(config):
    h, w = config.image_hw
    net = ImageSegmentation(config).eval()
    with torch.no_grad():
        logits, enc = net(torch.rand(2 * config.num_cameras, 3, h, w))
    assert logits.shape == (2 * config.num_cameras, 5, h, w)
    assert enc.shape == (2 * config.num_cameras, config.seg_channels[2], h // 8, w // 8)
    head = StopHead(config, config.seg_channels[2])
    stop = head(enc.view(2, config.num_cameras, *enc.shape[1:]))
    assert stop.shape == (2,)


def test_paper_erfnet_widths():
    net = ImageSegmentation(PAPER)
    assert net.down1.bn.num_features == 16 and net.down2.bn.num_features == 64
    assert net.down3.bn.num_features == 128
    assert len(net.stage2) == 5 and len(net.stage3) == 8
    dilations = [b.conv2_v.dilation[0] for b in net.stage3]
    assert dilations == [2, 4, 8, 16, 2, 4, 8, 16]
