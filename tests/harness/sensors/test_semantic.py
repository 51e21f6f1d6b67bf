"""Semantic class list (harness/sensors/semantic.py)."""

import numpy as np

from harness.sensors.semantic import (
    ERFNET_CLASSES,
    ERFNET_IGNORE,
    N_CLASSES,
    PALETTE_RGB,
    SemanticClass,
    colorize,
    to_erfnet,
)


def test_carla_ids_and_erfnet_mapping():
    assert (SemanticClass.PEDESTRIAN, SemanticClass.ROAD_LINE, SemanticClass.ROAD,
            SemanticClass.VEHICLE) == (4, 6, 7, 10)  # LAV's seg_channels
    assert len(SemanticClass) == N_CLASSES == len(PALETTE_RGB)
    lab = np.array([10, 4, 7, 6, 22, 8, 1, 13, 0], np.uint8)
    got = to_erfnet(lab).tolist()
    assert got == [0, 1, 2, 3, 4, 4, 4, ERFNET_IGNORE, ERFNET_IGNORE]
    assert ERFNET_CLASSES[got[0]] == "vehicle" and ERFNET_CLASSES[4] == "unavailable"


def test_colorize_is_bgr_palette():
    img = colorize(np.array([[7, 13]]))
    assert img.shape == (1, 2, 3)
    assert img[0, 0].tolist() == [128, 64, 128] and img[0, 1].tolist() == [180, 130, 70]
