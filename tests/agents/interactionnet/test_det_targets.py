"""CenterPoint targets: a peak of exactly 1 at the centre cell, the CornerNet radius."""

from __future__ import annotations

import math

import pytest
import torch

from agents.interactionnet.det_targets import gaussian_radius, render_detection_targets

from .conftest import TINY


def test_gaussian_radius_shrinks_with_the_overlap_and_scales_with_the_box():
    # A larger required IoU allows a smaller shift; the radius scales with the box.
    r = gaussian_radius(9.0, 4.0, 0.1)
    assert r > gaussian_radius(9.0, 4.0, 0.7) > 0
    assert gaussian_radius(18.0, 8.0, 0.1) == pytest.approx(2 * r, rel=1e-6)  # scale-free


def test_targets_put_a_unit_peak_at_the_centre_cell():
    cell = TINY.head_cell_m  # 0.5 m; grid rows from x = 24 down, columns from y = -16
    boxes = torch.tensor([[[10.3, 2.2, 0.5, 4.5, 2.0], [50.0, 0.0, 0.0, 4.5, 2.0]]])
    classes = torch.tensor([[0, 1]])
    t = render_detection_targets(boxes, classes, torch.ones(1, 2, dtype=torch.bool), TINY)
    row_f, col_f = (24.0 - 10.3) / cell, (2.2 + 16.0) / cell  # 27.4, 36.4
    r, c = math.floor(row_f), math.floor(col_f)
    h, w = TINY.head_hw
    assert t.heatmap.shape == (1, 2, h, w)
    assert t.heatmap[0, 0, r, c] == 1.0 and int((t.heatmap[0, 0] == 1.0).sum()) == 1
    assert t.heatmap[0, 1].sum() == 0  # the pedestrian is off the grid (x = 50 m)
    assert t.mask.tolist() == [[True, False]]
    assert int(t.index[0, 0]) == r * w + c
    torch.testing.assert_close(t.offset[0, 0], torch.tensor([row_f - r, col_f - c]))
    torch.testing.assert_close(t.orientation[0, 0], torch.tensor([math.sin(0.5), math.cos(0.5)]))
    torch.testing.assert_close(t.size[0, 0], torch.tensor([4.5, 2.0]))
    # The Gaussian decays away from the centre and is cut at the radius window.
    assert 0 < t.heatmap[0, 0, r + 1, c] < 1
    assert t.heatmap[0, 0, r + 20, c] == 0
