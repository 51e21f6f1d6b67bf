"""Ground material raster (harness/sensors/ground.py)."""

from __future__ import annotations

import numpy as np
import pytest

from harness.sensors.ground import (
    MATERIAL_SEMANTIC,
    MATERIALS,
    GroundMap,
    Material,
    crosswalk_stripes,
    dash_pieces,
)
from harness.sensors.semantic import SemanticClass as S
from harness.sensors.synthetic import street_map


def test_dash_pattern_is_3_m_paint_6_m_gap():
    pieces = dash_pieces(np.array([[0.0, 0.0], [30.0, 0.0]]))
    starts = [p[0, 0] for p in pieces]
    ends = [p[-1, 0] for p in pieces]
    assert starts == pytest.approx([0, 9, 18, 27], abs=0.26)
    assert ends == pytest.approx([2.75, 11.75, 20.75, 29.75], abs=0.26)


def test_crosswalk_stripes_run_along_traffic():
    stripes = crosswalk_stripes(np.array([[0, 0], [4, 0], [4, 10], [0, 10]], float))
    assert len(stripes) == 10
    for s in stripes:
        span = s.max(0) - s.min(0)
        assert span == pytest.approx([4.0, 0.5])


def test_raster_materials_at_known_points():
    gm = GroundMap(street_map().layers)
    w = gm.window(0.0, 0.0)
    pts = {
        (10.0, -1.75): Material.ROAD,
        (10.0, 0.0): Material.ROAD,  # between the two lines of the double solid
        (10.0, 0.12): Material.LANE_YELLOW,  # one of them (+-0.12 m)
        (1.0, -3.5): Material.ROAD,  # dash line starts at x = -60: s = 61, 61 mod 9 = 7: gap
        (5.0, -3.5): Material.LANE_WHITE,  # s = 65, 65 mod 9 = 2: paint
        (10.0, 8.5): Material.SIDEWALK,
        (10.0, 11.0): Material.TERRAIN,
        (0.0, 20.0): Material.BUILDING,
        (34.5, -3.0): Material.STOP_LINE,
        (47.0, 0.0): Material.ROAD,  # the junction box is road (polygons overlap)
        (500.0, 0.0): Material.NONE,  # outside the window
    }
    xy = np.array(list(pts))
    got = w.lookup(xy[:, 0], xy[:, 1])
    assert got.tolist() == [int(m) for m in pts.values()]


def test_windows_snap_and_cache():
    gm = GroundMap(street_map().layers)
    a = gm.window(1.0, 2.0)
    assert gm.window(10.0, -12.0) is a  # same 32 m snap cell
    b = gm.window(40.0, 0.0)
    assert b is not a and (b.x0, b.y0) == (32.0 - 128.0, -128.0)
    assert not a.raster.flags.writeable


def test_material_table_maps_to_semantic_classes():
    assert len(MATERIALS) == len(Material)
    assert MATERIAL_SEMANTIC[Material.ROAD] == S.ROAD
    assert MATERIAL_SEMANTIC[Material.CROSSWALK] == S.ROAD_LINE
    assert MATERIAL_SEMANTIC[Material.NONE] == S.TERRAIN
