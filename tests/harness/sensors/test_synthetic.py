"""The synthetic street used by the sensor tests (harness/sensors/synthetic.py)."""

import numpy as np

from harness.sensors.synthetic import CAR, PED, actors, ego, rect, state, street_map
from harness.world.layout import LightState
from harness.world.state import ActorClass


def test_street_has_every_kind_of_drawable():
    m = street_map()
    L = m.layers
    assert len(L.road) == 2 and len(L.sidewalks) == 4 and len(L.buildings) == 2
    assert L.crosswalks and L.stop_lines and L.markings
    assert m.traffic_lights[0].stop_lines[0] is L.stop_lines[0]
    assert hash(m) == id(m)


def test_state_builder():
    rows = [(1, CAR, 5, 0, 0.0, 4.5, 1.9, 1.5, 2.0), (2, PED, 1, 8, 0, 0.5, 0.5, 1.8)]
    st = state(ego(speed=3.0), rows)
    a = st.actors
    assert a.cls.tolist() == [ActorClass.VEHICLE, ActorClass.PEDESTRIAN]
    assert a.z.tolist() == [0.75, 0.9] and a.vx[0] == 2.0
    assert st.lights == {7: LightState.RED} and st.ego.speed == 3.0
    assert len(actors([])) == 0
    assert np.allclose(rect(0, 0, 2, 1)[2], [2, 1])
