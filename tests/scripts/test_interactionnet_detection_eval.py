"""scripts/interactionnet_detection_eval.py: greedy matching by score and the path corridor."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "interactionnet_detection_eval.py"
_spec = importlib.util.spec_from_file_location("interactionnet_detection_eval", _PATH)
det_eval = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = det_eval
_spec.loader.exec_module(det_eval)


def test_the_higher_score_takes_the_shared_box_and_far_ones_miss():
    gt = np.array([[10.0, 0.0], [30.0, 5.0]])
    det = np.array([[10.5, 0.0], [9.0, 0.5], [30.0, 8.0]])  # two near box 0, one 3 m off box 1
    scores = np.array([0.3, 0.9, 0.8])
    # Greedy by score: detection 1 (0.9) takes box 0; detection 0 finds box 0 used and box 1
    # 20 m away; detection 2 is 3 m from box 1, beyond the 2 m radius.
    np.testing.assert_array_equal(det_eval.match(det, scores, gt, 2.0), [-1, 0, -1])
    np.testing.assert_array_equal(det_eval.match(det, scores, gt, 3.5), [-1, 0, 1])
    assert (det_eval.match(det, scores, np.zeros((0, 2)), 2.0) == -1).all()


def test_path_corridor_is_ahead_and_within_3_m():
    xy = np.array([[0.0, 0.0], [40.0, 3.0], [40.1, 0.0], [-0.1, 0.0], [20.0, -3.1]])
    np.testing.assert_array_equal(det_eval.in_path(xy), [True, True, False, False, False])


def test_heading_error_wraps_and_tells_a_flip_from_an_axis_error():
    det = np.array([0.1, np.pi - 0.1, -np.pi + 0.05, 3.0])
    gt = np.array([-0.1, -np.pi + 0.1, np.pi - 0.05, 3.0 - np.pi])
    np.testing.assert_allclose(det_eval.heading_error(det, gt), [0.2, 0.2, 0.1, np.pi])
    assert (det_eval.heading_error(det, gt) > np.pi / 2).tolist() == [False] * 3 + [True]
