"""The part of a box in a car's corridor, against hand-worked polygons."""

import numpy as np
import pytest

from harness.world.footprint import corridor_span


def test_an_aligned_box_half_in_the_band_keeps_its_whole_length():
    box = np.array([[6.0, 0.5], [6.0, 2.5], [2.0, 2.5], [2.0, 0.5]])  # s in [2, 6]
    assert corridor_span(box, 1.0) == pytest.approx((2.0, 6.0))


def test_a_box_beside_the_band_is_not_in_it():
    box = np.array([[6.0, 1.2], [6.0, 3.0], [2.0, 3.0], [2.0, 1.2]])
    assert corridor_span(box, 1.0) is None
    assert corridor_span(-box, 1.0) is None  # the other side


def test_a_diamond_corner_in_the_band_gives_the_clipped_range():
    # A square turned 45 degrees, centre (5, 1.5), corners 1 m from it: the part with
    # lat <= 1 is the triangle under the line lat = 1, from s = 4.5 to 5.5.
    diamond = np.array([[4.0, 1.5], [5.0, 0.5], [6.0, 1.5], [5.0, 2.5]])
    assert corridor_span(diamond, 1.0) == pytest.approx((4.5, 5.5))


def test_a_box_across_the_band_is_cut_to_its_own_s_range():
    across = np.array([[11.0, -3.0], [11.0, 3.0], [9.0, 3.0], [9.0, -3.0]])  # 2 m wide in s
    assert corridor_span(across, 1.1) == pytest.approx((9.0, 11.0))
    slanted = np.array([[9.0, -3.0], [11.0, -3.0], [13.0, 3.0], [11.0, 3.0]])
    lo, hi = corridor_span(slanted, 1.0)  # at lat = -1 its s runs 9.67..11.67, at +1 10.33..12.33
    assert (lo, hi) == pytest.approx((9.0 + 2.0 / 3.0, 12.0 + 1.0 / 3.0))
