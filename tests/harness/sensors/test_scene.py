"""Scene primitives from a WorldState and the static map (harness/sensors/scene.py)."""

from __future__ import annotations

import numpy as np

from harness.sensors.scene import BoxKind, TownScene, build_scene, town_scene
from harness.sensors.semantic import SemanticClass as S
from harness.sensors.synthetic import CAR, PED, ego, state, street_map
from harness.world.layout import LightState


def test_actor_boxes_have_real_extents_and_stable_colours():
    st = state(ego(), [(5, CAR, 10.0, 0.0, 0.3, 4.5, 1.9, 1.6),
                       (6, PED, 4.0, 8.0, 0.0, 0.5, 0.5, 1.8)])
    ts = TownScene(street_map())
    b = build_scene(st, ts).boxes
    car = np.flatnonzero(b.ident == 5)[0]
    assert (b.length[car], b.width[car], b.z0[car], b.z1[car]) == (4.5, 1.9, 0.0, 1.6)
    assert b.sem[car] == S.VEHICLE and b.kind[car] == BoxKind.VEHICLE
    ped = np.flatnonzero(b.ident == 6)[0]
    assert b.sem[ped] == S.PEDESTRIAN and b.z1[ped] == 1.8
    again = build_scene(st, ts).boxes
    assert np.array_equal(again.bgr, b.bgr)


def test_building_walls_face_outwards_and_curbs_face_the_road():
    ts = TownScene(street_map())
    w = ts.walls
    bld = w.camera
    # building rect(-40, 12, 30, 25): every wall's outward normal points away from its centre
    mx, my = (w.x0 + w.x1) / 2, (w.y0 + w.y1) / 2
    nx, ny = (w.y1 - w.y0), -(w.x1 - w.x0)
    first = bld & (mx < 31) & (my > 11)
    assert first.sum() == 4
    out = (mx[first] - (-5.0)) * nx[first] + (my[first] - 18.5) * ny[first]
    assert (out > 0).all()
    curbs = ~bld
    assert (w.sem[curbs] == S.SIDEWALK).all() and np.allclose(w.z1[curbs], 0.15)
    # only the sidewalk edges next to the road: the 4 long edges at |y| = 7 and the
    # two short edges at the side street (x = 40 and x = 54) per side
    assert np.allclose(np.abs(my[curbs & (np.abs(my) > 6.9) & (np.abs(my) < 7.1)]), 7.0)
    assert not (curbs & (np.abs(my) > 9.9)).any()


def test_signals_give_poles_heads_and_lamp_panels_in_the_light_colour():
    m = street_map()
    ts = town_scene(m)
    assert town_scene(m) is ts  # cached per town object
    kinds = ts.static_boxes.kind.tolist()
    assert kinds.count(BoxKind.LIGHT_HEAD) == 1 and kinds.count(BoxKind.POLE) == 2
    red = ts.panels({7: LightState.RED}, 0.0, 0.0)
    green = ts.panels({7: LightState.GREEN}, 0.0, 0.0)
    assert red.emissive[0] and red.bgr[0][2] > red.bgr[0][1]
    assert green.bgr[0][1] > green.bgr[0][2]
    assert red.verts[0][:, 2].mean() > green.verts[0][:, 2].mean()  # red on top
    assert (red.sem[1:] == S.TRAFFIC_SIGN).all() and len(red.verts[1]) == 8  # octagon plates
    far = ts.panels({7: LightState.RED}, 1000.0, 0.0)
    assert len(far.verts) == 0
