"""The part of a box in a car's corridor, against hand-worked polygons and the two turns of
``longest6-like`` route 1 that shaped it."""

import math
from dataclasses import replace

import numpy as np
import pytest

from harness.world.collisions import Box
from harness.world.config import EMPTY, WORLD_VERSIONS
from harness.world.footprint import corridor_span, lane_span
from harness.world.world import World
from routes import load_suite


def test_an_aligned_box_half_in_the_band_keeps_its_whole_length():
    box = np.array([[6.0, 0.5], [6.0, 2.5], [2.0, 2.5], [2.0, 0.5]])  # s in [2, 6]
    assert corridor_span(box, -1.0, 1.0) == pytest.approx((2.0, 6.0))


def test_a_box_beside_the_band_is_not_in_it():
    box = np.array([[6.0, 1.2], [6.0, 3.0], [2.0, 3.0], [2.0, 1.2]])
    assert corridor_span(box, -1.0, 1.0) is None
    assert corridor_span(-box, -1.0, 1.0) is None  # the other side


def test_a_diamond_corner_in_the_band_gives_the_clipped_range():
    # A square turned 45 degrees, centre (5, 1.5), corners 1 m from it: the part with
    # lat <= 1 is the triangle under the line lat = 1, from s = 4.5 to 5.5.
    diamond = np.array([[4.0, 1.5], [5.0, 0.5], [6.0, 1.5], [5.0, 2.5]])
    assert corridor_span(diamond, -1.0, 1.0) == pytest.approx((4.5, 5.5))


def test_a_box_across_the_band_is_cut_to_its_own_s_range():
    across = np.array([[11.0, -3.0], [11.0, 3.0], [9.0, 3.0], [9.0, -3.0]])  # 2 m wide in s
    assert corridor_span(across, -1.1, 1.1) == pytest.approx((9.0, 11.0))
    slanted = np.array([[9.0, -3.0], [11.0, -3.0], [13.0, 3.0], [11.0, 3.0]])
    lo, hi = corridor_span(slanted, -1.0, 1.0)  # s at lat -1: 9.67..11.67; at +1: 10.33..12.33
    assert (lo, hi) == pytest.approx((9.0 + 2.0 / 3.0, 12.0 + 1.0 / 3.0))


def test_a_band_widened_on_one_side_reaches_a_box_only_there():
    box = np.array([[6.0, 1.5], [6.0, 3.0], [2.0, 3.0], [2.0, 1.5]])  # 1.5 m left of centre
    assert corridor_span(box, -1.1, 1.1) is None
    assert corridor_span(box, -1.1, 2.1) == pytest.approx((2.0, 6.0))  # widened on its side
    assert corridor_span(box, -2.1, 1.1) is None  # widened on the other


def _left_turn_scene(x: float, y: float, yaw_deg: float, lane):
    route = load_suite("longest6-like").routes[1]
    world = World(replace(EMPTY, oriented_lane_entries=True))
    world.reset(replace(route, traffic_density=0.0, pedestrian_density=0.0), 0)
    ego = world.config.ego
    box = Box(x, y, math.radians(yaw_deg), ego.length, ego.width)
    info = world.graph.info(lane)
    lat = float(info.lane.local_coordinates(np.array([x, y]))[1])
    return lane_span(info, box.corners(), 0.5 * world.config.vehicle_width, lat, box.radius)


def test_a_turning_car_stops_for_a_box_inside_its_turn_not_outside():
    # Where the expert stood in v3 (town01): at J21 on the outside of car 210's left turn,
    # 1.36 m from the arc at its nearest corner, which the car (cutting inside) never
    # reached; at J22 on the inside of car 1347's, 1.77 m from the arc, where it hit.
    assert WORLD_VERSIONS["v3"].oriented_lane_entries
    outside = _left_turn_scene(264.2, 131.8, -180.0, ("J21:W:in", "J21:N:out", 0))
    assert outside is None
    inside = _left_turn_scene(258.2, 267.3, -90.0, ("J22:W:in", "J22:N:out", 0))
    assert inside is not None and 9.0 < inside[0] < 16.0 and inside[1] > 0.5
