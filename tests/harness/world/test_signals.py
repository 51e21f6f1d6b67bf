"""Signal phase controller over hand-built layout records."""

import numpy as np
import pytest

from harness.world.config import SignalTiming
from harness.world.layout import Junction, JunctionControl, LightState, StopLine, TrafficLight
from harness.world.signals import SignalController

SQUARE = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
TIMING = SignalTiming(green_s=10.0, yellow_s=3.0, all_red_s=2.0)


def _light(lid, jid, group):
    line = StopLine(("a", "b", 0), (0.0, 0.0), (1.0, 0.0), 5.0)
    return TrafficLight(lid, jid, (0.0, 0.0, 5.0), 0.0, (line,), group)


def _controller(seed=0, n_groups=3):
    junctions = [Junction(0, (5.0, 5.0), SQUARE, JunctionControl.SIGNAL, n_groups),
                 Junction(1, (50.0, 5.0), SQUARE + 45, JunctionControl.STOP)]
    lights = [_light(k, 0, k % n_groups) for k in range(2 * n_groups)]
    return SignalController(junctions, lights, TIMING, seed), lights


def test_phases_follow_green_yellow_all_red_cycle():
    ctl, _ = _controller()
    t0 = -ctl._offset[0]  # the instant group 0 turns green
    seq = [ctl.group_state(0, 0, t0 + dt) for dt in (0.0, 9.99, 10.0, 12.99, 13.0, 14.99)]
    assert seq == [LightState.GREEN, LightState.GREEN, LightState.YELLOW, LightState.YELLOW,
                   LightState.RED, LightState.RED]
    assert ctl.group_state(0, 1, t0 + 15.0) is LightState.GREEN
    assert ctl.group_state(0, 0, t0 + 45.0) is LightState.GREEN  # cycle 3 x 15 s


def test_groups_never_green_together_and_all_red_exists():
    ctl, _ = _controller()
    saw_all_red = False
    for t in np.arange(0.0, 200.0, 0.05):
        states = [ctl.group_state(0, g, float(t)) for g in range(3)]
        assert sum(s is not LightState.RED for s in states) <= 1
        saw_all_red |= all(s is LightState.RED for s in states)
    assert saw_all_red


def test_lights_of_a_group_share_state_and_other_junctions_are_off():
    ctl, lights = _controller()
    states = ctl.states(7.3)
    assert list(states) == [lt.id for lt in lights]
    assert states[0] == states[3] and states[1] == states[4]
    assert ctl.group_state(1, 0, 3.0) is LightState.OFF


def test_offsets_are_seeded():
    a, _ = _controller(seed=1)
    b, _ = _controller(seed=1)
    c, _ = _controller(seed=2)
    assert a._offset == b._offset and a._offset != c._offset
    assert 0.0 <= a._offset[0] < 45.0


def test_time_left_counts_to_next_change():
    ctl, _ = _controller()
    t0 = -ctl._offset[0]
    assert ctl.time_left(0, 0, t0 + 4.0) == pytest.approx(6.0)
    assert ctl.time_left(0, 0, t0 + 11.0) == pytest.approx(2.0)
    assert ctl.time_left(0, 1, t0 + 4.0) == pytest.approx(11.0)  # group 1 greens at +15


def test_forcing_overrides_and_releases():
    ctl, _ = _controller()
    ctl.force_light(2, LightState.RED)
    assert all(ctl.light_state(2, t) is LightState.RED for t in np.arange(0, 60, 0.5))
    ctl.force_light(2, None)
    ctl.force_group(0, 0, LightState.GREEN)
    assert ctl.light_state(0, 123.0) is LightState.GREEN
    with pytest.raises(KeyError):
        ctl.force_light(99, LightState.RED)
