"""Per-junction traffic-light phase controller.

Every SIGNAL junction cycles through its phase groups in turn: the active group is
GREEN for ``green_s`` then YELLOW for ``yellow_s``; then every group of the junction is
RED for ``all_red_s`` (clearance) before the next group turns green. Lights of one group
share a state, and the layout puts conflicting movements in different groups, so they
are never green together. The state is a pure function of simulation time and a
per-junction offset drawn once from the seed: deterministic and cheap.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from harness.world.config import SignalTiming
from harness.world.layout import Junction, JunctionControl, LightState, TrafficLight

_SEED_TAG = 0x516A1
"""Mixed into the seed so the offsets don't share a stream with other consumers."""


class SignalController:
    """Light states of every traffic light of a town.

    Args:
        junctions: the town's junctions (all kinds; only SIGNAL ones get a plan).
        lights: the town's traffic lights.
        timing: the phase durations.
        seed: offsets are drawn from ``numpy.random.default_rng([seed, tag])``.
    """

    def __init__(self, junctions: Sequence[Junction], lights: Sequence[TrafficLight],
                 timing: SignalTiming, seed: int) -> None:
        self.timing = timing
        self._lights = {light.id: light for light in sorted(lights, key=lambda lt: lt.id)}
        groups: dict[int, int] = {}
        for light in self._lights.values():
            groups[light.junction_id] = max(groups.get(light.junction_id, 0), light.group + 1)
        rng = np.random.default_rng([int(seed), _SEED_TAG])
        self._n_groups: dict[int, int] = {}
        self._offset: dict[int, float] = {}
        for j in sorted(junctions, key=lambda jj: jj.id):
            if j.control is not JunctionControl.SIGNAL:
                continue
            n = max(j.n_groups, groups.get(j.id, 0), 1)
            self._n_groups[j.id] = n
            self._offset[j.id] = float(rng.uniform(0.0, n * self._slot))
        self._override: dict[int, LightState] = {}
        self._group_override: dict[tuple[int, int], LightState] = {}

    @property
    def _slot(self) -> float:
        t = self.timing
        return t.green_s + t.yellow_s + t.all_red_s

    def _phase(self, junction_id: int, t: float) -> tuple[int, float]:
        """(active group, time since that group's slot began) at time ``t``."""
        n = self._n_groups.get(junction_id, 1)
        tau = (t + self._offset.get(junction_id, 0.0)) % (n * self._slot)
        k = int(tau // self._slot)
        return min(k, n - 1), tau - k * self._slot

    def group_state(self, junction_id: int, group: int, t: float) -> LightState:
        """State of phase group ``group`` of junction ``junction_id`` at time ``t``."""
        forced = self._group_override.get((junction_id, group))
        if forced is not None:
            return forced
        if junction_id not in self._n_groups:
            return LightState.OFF
        active, u = self._phase(junction_id, t)
        if group != active:
            return LightState.RED
        if u < self.timing.green_s:
            return LightState.GREEN
        if u < self.timing.green_s + self.timing.yellow_s:
            return LightState.YELLOW
        return LightState.RED

    def time_left(self, junction_id: int, group: int, t: float) -> float:
        """Seconds until group ``group`` leaves its current state (inf when forced)."""
        if (junction_id, group) in self._group_override or junction_id not in self._n_groups:
            return float("inf")
        active, u = self._phase(junction_id, t)
        tm = self.timing
        if group == active and u < tm.green_s:
            return tm.green_s - u
        if group == active and u < tm.green_s + tm.yellow_s:
            return tm.green_s + tm.yellow_s - u
        n = self._n_groups[junction_id]
        slots_ahead = (group - active) % n
        if slots_ahead == 0:
            slots_ahead = n
        return slots_ahead * self._slot - u

    def light_state(self, light_id: int, t: float) -> LightState:
        """State of traffic light ``light_id`` at time ``t``."""
        forced = self._override.get(light_id)
        if forced is not None:
            return forced
        light = self._lights[light_id]
        return self.group_state(light.junction_id, light.group, t)

    def states(self, t: float) -> dict[int, LightState]:
        """Light id -> state for every light, in id order."""
        return {lid: self.light_state(lid, t) for lid in self._lights}

    def force_light(self, light_id: int, state: LightState | None) -> None:
        """Pin one light to ``state`` (None releases it). For scenarios and tests."""
        if light_id not in self._lights:
            raise KeyError(f"no traffic light with id {light_id}")
        if state is None:
            self._override.pop(light_id, None)
        else:
            self._override[light_id] = LightState(state)

    def force_group(self, junction_id: int, group: int, state: LightState | None) -> None:
        """Pin a whole phase group (its lights and its crosswalks) to ``state``."""
        if state is None:
            self._group_override.pop((junction_id, group), None)
        else:
            self._group_override[(junction_id, group)] = LightState(state)
