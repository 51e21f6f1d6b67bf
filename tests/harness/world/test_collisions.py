"""Collision geometry and classification (vehicle / pedestrian / layout) on hand-built boxes."""

import math

import numpy as np
import pytest

from harness.world.collisions import (
    BUILDING_ID,
    SIDEWALK_ID,
    VERGE_ID,
    ActorBox,
    Box,
    EgoCollisionDetector,
    LayoutIndex,
    box_polygon_contact,
    boxes_overlap,
    close_pairs,
)
from harness.world.layout import Area, MapLayers
from metrics.records import ActorKind


def _layers():
    building = Area(np.array([[20.0, -5.0], [30.0, -5.0], [30.0, 5.0], [20.0, 5.0]]), 8.0)
    curb = Area(np.array([[-10.0, 3.0], [10.0, 3.0], [10.0, 5.0], [-10.0, 5.0]]), 0.15)
    verge = Area(np.array([[-10.0, -8.0], [10.0, -8.0], [10.0, -5.0], [-10.0, -5.0]]))
    return MapLayers(road=(), sidewalks=(curb,), unavailable=(verge,), buildings=(building,),
                     markings=(), crosswalks=(), stop_lines=(), bounds=(-10, -10, 30, 10))


EGO = Box(0.0, 0.0, 0.0, 4.9, 2.1)


def test_box_overlap_analytic():
    assert boxes_overlap(EGO, Box(4.8, 0.0, 0.0, 4.8, 2.0))  # 0.05 m overlap
    assert not boxes_overlap(EGO, Box(4.9, 0.0, 0.0, 4.8, 2.0))  # 0.05 m apart
    # rotated 45 deg: corner reach along x is (4.8 + 2.0) / 2 / sqrt(2) = 2.404
    assert boxes_overlap(EGO, Box(2.45 + 2.40, 0.0, math.pi / 4, 4.8, 2.0))
    assert not boxes_overlap(EGO, Box(2.45 + 2.41, 0.0, math.pi / 4, 4.8, 2.0))


def test_box_polygon_contact_location():
    poly = np.array([[2.0, -5.0], [10.0, -5.0], [10.0, 5.0], [2.0, 5.0]])
    hit = box_polygon_contact(EGO, poly)
    assert hit is not None and 2.0 <= hit[0] <= 2.45 and abs(hit[1]) < 1.1
    assert box_polygon_contact(Box(-3.0, 0.0, 0.0, 4.9, 2.1), poly) is None


def test_close_pairs_matches_brute_force():
    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 100, (300, 2))
    want = sorted((i, j) for i in range(300) for j in range(i + 1, 300)
                  if np.hypot(*(xy[i] - xy[j])) < 6.0)
    assert close_pairs(xy, 6.0) == want


def _detect(det, ego, actors):
    return det.detect(ego, 5.0, 1.5, actors)


def test_classifies_vehicle_pedestrian_and_layout():
    det = EgoCollisionDetector(LayoutIndex(_layers()))
    car = ActorBox(7, ActorKind.VEHICLE, Box(4.5, 0.5, 0.1, 4.8, 2.0), 3.0, True)
    found, solid = _detect(det, EGO, [car])
    assert [(c.other_id, c.other_kind) for c in found] == [(7, ActorKind.VEHICLE)]
    assert solid and found[0].other_speed == 3.0 and found[0].ego_speed == 5.0
    x, y, z = found[0].location
    assert 2.0 <= x <= 2.6 and z == pytest.approx(0.75)

    det.reset()
    ped = ActorBox(9, ActorKind.PEDESTRIAN, Box(2.5, 0.0, 1.0, 0.5, 0.5), 1.4, False)
    found, solid = _detect(det, EGO, [ped])
    assert [(c.other_id, c.other_kind) for c in found] == [(9, ActorKind.PEDESTRIAN)]
    assert not solid

    det.reset()
    parked = ActorBox(11, ActorKind.LAYOUT, Box(0.0, 1.9, 0.0, 4.6, 1.9), 0.0, True)
    found, _ = _detect(det, EGO, [parked])
    assert [(c.other_id, c.other_kind) for c in found] == [(11, ActorKind.LAYOUT)]


def test_layout_areas_have_ids_and_solidity():
    det = EgoCollisionDetector(LayoutIndex(_layers()))
    found, solid = _detect(det, Box(19.0, 0.0, 0.0, 4.9, 2.1), [])
    assert [(c.other_id, c.other_kind) for c in found] == [(BUILDING_ID, ActorKind.LAYOUT)]
    assert solid
    det.reset()
    found, solid = _detect(det, Box(0.0, 2.5, 0.0, 4.9, 2.1), [])
    assert [c.other_id for c in found] == [SIDEWALK_ID] and not solid
    det.reset()
    found, _ = _detect(det, Box(0.0, -4.5, 0.0, 4.9, 2.1), [])
    assert [c.other_id for c in found] == [VERGE_ID]
    det.reset()
    assert _detect(det, EGO, [])[0] == ()


def test_a_curb_reaching_into_a_lane_is_road_surface_there():
    # A lane |y| <= 3.5 along x; the curb polygon (y from 3 to 5) reaches 0.5 m into it.
    on_lane = lambda xy: abs(xy[1]) <= 3.5  # noqa: E731
    det = EgoCollisionDetector(LayoutIndex(_layers(), on_lane))
    # Box edge at y = 3.3: inside the curb polygon but on the lane -> no contact.
    assert _detect(det, Box(0.0, 2.25, 0.0, 4.9, 2.1), [])[0] == ()
    det.reset()
    # Box edge at y = 3.8: part of the overlap is off the lane -> the curb is hit.
    found, solid = _detect(det, Box(0.0, 2.75, 0.0, 4.9, 2.1), [])
    assert [c.other_id for c in found] == [SIDEWALK_ID] and not solid
    det.reset()
    # Buildings count even where a lane test says "on lane".
    det = EgoCollisionDetector(LayoutIndex(_layers(), lambda xy: True))
    found, _ = _detect(det, Box(19.0, 0.0, 0.0, 4.9, 2.1), [])
    assert [c.other_id for c in found] == [BUILDING_ID]


def test_a_contact_is_reported_once_until_separated():
    det = EgoCollisionDetector(LayoutIndex(_layers()))
    car = ActorBox(7, ActorKind.VEHICLE, Box(4.5, 0.0, 0.0, 4.8, 2.0), 0.0, True)
    assert len(_detect(det, EGO, [car])[0]) == 1
    assert len(_detect(det, EGO, [car])[0]) == 0
    assert len(_detect(det, EGO, [])[0]) == 0
    assert len(_detect(det, EGO, [car])[0]) == 1
