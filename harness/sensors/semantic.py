"""The fixed semantic class list of every sensor and label.

Ids are CARLA's semantic tags (0.9.10 to 0.9.13, CityScapes palette), so a
model trained on CARLA's ``sensor.camera.semantic_segmentation`` reads ours
with the same numbers (LAV's ``seg_channels [4, 6, 7, 10]`` = pedestrian,
road line, road, vehicle). Classes the benchmark never draws (fence,
vegetation, bridge, ...) keep their id but never appear.

The paper's ERFNet segments five classes (vehicle, pedestrian, road, lane line,
unavailable area); :data:`ERFNET_LUT` maps every id to one of them, or to
:data:`ERFNET_IGNORE` for pixels that are none of the five (sky, unlabelled).
"""

from __future__ import annotations

import enum

import numpy as np


class SemanticClass(enum.IntEnum):
    """Semantic class ids (CARLA semantic tags)."""

    UNLABELED = 0
    BUILDING = 1
    FENCE = 2
    OTHER = 3
    PEDESTRIAN = 4
    POLE = 5
    ROAD_LINE = 6  # lane lines, stop lines and crosswalk stripes
    ROAD = 7
    SIDEWALK = 8  # sidewalks and their curbs
    VEGETATION = 9
    VEHICLE = 10  # moving and parked vehicles, cyclists
    WALL = 11
    TRAFFIC_SIGN = 12  # stop-sign plates
    SKY = 13
    GROUND = 14
    BRIDGE = 15
    RAIL_TRACK = 16
    GUARD_RAIL = 17
    TRAFFIC_LIGHT = 18  # traffic-light heads
    STATIC = 19
    DYNAMIC = 20
    WATER = 21
    TERRAIN = 22  # the unavailable area beside the road (verge, grass)


N_CLASSES = 23
"""Number of semantic ids (0..22)."""

PALETTE_RGB = np.array(
    [
        (0, 0, 0), (70, 70, 70), (100, 40, 40), (55, 90, 80), (220, 20, 60),
        (153, 153, 153), (157, 234, 50), (128, 64, 128), (244, 35, 232),
        (107, 142, 35), (0, 0, 142), (102, 102, 156), (220, 220, 0),
        (70, 130, 180), (81, 0, 81), (150, 100, 100), (230, 150, 140),
        (180, 165, 180), (250, 170, 30), (110, 190, 160), (170, 120, 50),
        (45, 60, 150), (145, 170, 100),
    ],
    dtype=np.uint8,
)
"""(23, 3) uint8 RGB display colour of each id (CARLA's CityScapes palette)."""

UNAVAILABLE_CLASSES = (
    SemanticClass.TERRAIN,
    SemanticClass.SIDEWALK,
    SemanticClass.BUILDING,
    SemanticClass.WALL,
    SemanticClass.GROUND,
    SemanticClass.FENCE,
    SemanticClass.VEGETATION,
    SemanticClass.POLE,
    SemanticClass.TRAFFIC_LIGHT,
    SemanticClass.TRAFFIC_SIGN,
    SemanticClass.STATIC,
    SemanticClass.OTHER,
)
"""Classes that count as the paper's "unavailable area" (not drivable, not an agent)."""

ERFNET_CLASSES = ("vehicle", "pedestrian", "road", "lane_line", "unavailable")
"""The paper's five ERFNet classes, in index order."""

ERFNET_IGNORE = 255
"""ERFNet label of pixels in none of the five classes (sky, unlabelled)."""


def _erfnet_lut() -> np.ndarray:
    lut = np.full(256, ERFNET_IGNORE, dtype=np.uint8)
    lut[SemanticClass.VEHICLE] = 0
    lut[SemanticClass.PEDESTRIAN] = 1
    lut[SemanticClass.ROAD] = 2
    lut[SemanticClass.ROAD_LINE] = 3
    for c in UNAVAILABLE_CLASSES:
        lut[c] = 4
    lut.setflags(write=False)
    return lut


ERFNET_LUT = _erfnet_lut()
"""(256,) uint8: semantic id -> ERFNet index 0..4 or :data:`ERFNET_IGNORE`."""


def to_erfnet(labels: np.ndarray) -> np.ndarray:
    """Map semantic ids (any shape, uint8) to ERFNet indices (same shape)."""
    return ERFNET_LUT[np.asarray(labels, dtype=np.uint8)]


def colorize(labels: np.ndarray) -> np.ndarray:
    """(H, W) semantic ids -> (H, W, 3) uint8 BGR image in the CARLA palette."""
    lab = np.clip(np.asarray(labels), 0, N_CLASSES - 1)
    return PALETTE_RGB[lab][..., ::-1].copy()
