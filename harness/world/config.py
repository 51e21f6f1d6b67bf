"""WorldConfig: every knob of the dynamic world, as frozen documented dataclasses.

Units are SI (m, s, m/s, m/s^2, rad). Variants are built with
:func:`dataclasses.replace` from the named presets at the bottom of this file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class DriverParams:
    """IDM / MOBIL parameters of one background driver (kept on each vehicle instance).

    IDM (Treiber, Hennecke & Helbing 2000): ``a = a_max [1 - (v/v0)^delta - (s*/s)^2]``
    with ``s* = s0 + v T + v dv / (2 sqrt(a_max b))`` and ``s`` the bumper-to-bumper gap
    measured along the lane graph.

    Attributes:
        comfort_acc_max: IDM maximum acceleration ``a_max``, m/s^2.
        comfort_decel: IDM comfortable deceleration ``b`` (positive), m/s^2.
        max_decel: hard limit of braking (emergency), m/s^2 (positive).
        jam_distance: IDM ``s0``, bumper-to-bumper gap at standstill, m.
        stop_line_gap: gap kept from a stop line (front bumper to line) when stopping, m.
        time_headway: IDM ``T``, s.
        delta: IDM acceleration exponent.
        speed_factor: desired speed as a fraction of the lane's speed limit.
        lateral_acc_max: comfortable lateral acceleration that caps speed in curves, m/s^2.
        yellow_max_decel: a yellow light is obeyed when stopping needs at most this, m/s^2.
        stop_sign_wait: time at standstill at a stop sign before the stop counts, s.
        politeness: MOBIL politeness factor ``p``.
        lane_change_min_gain: MOBIL incentive threshold, m/s^2.
        lane_change_max_braking: MOBIL safety criterion (braking imposed), m/s^2.
        lane_change_delay: minimum time between lane-change decisions, s.
        lane_change_min_remaining: no lane change this close to the end of a lane, m.
    """

    comfort_acc_max: float = 2.0
    comfort_decel: float = 3.0
    max_decel: float = 8.0
    jam_distance: float = 2.0
    stop_line_gap: float = 1.0
    time_headway: float = 1.5
    delta: float = 4.0
    speed_factor: float = 0.9
    lateral_acc_max: float = 2.5
    yellow_max_decel: float = 3.0
    stop_sign_wait: float = 0.5
    politeness: float = 0.2
    lane_change_min_gain: float = 0.3
    lane_change_max_braking: float = 2.0
    lane_change_delay: float = 1.0
    lane_change_min_remaining: float = 40.0

    def __post_init__(self) -> None:
        for name in ("comfort_acc_max", "comfort_decel", "max_decel", "time_headway",
                     "speed_factor", "lateral_acc_max", "yellow_max_decel"):
            if not getattr(self, name) > 0:
                raise ValueError(f"DriverParams.{name} must be > 0, got {getattr(self, name)}")
        if self.max_decel < self.comfort_decel:
            raise ValueError("DriverParams.max_decel must be >= comfort_decel")


@dataclass(frozen=True)
class DriverSpread:
    """Per-vehicle randomisation of :class:`DriverParams` (uniform ranges).

    Attributes:
        speed_factor: range of ``DriverParams.speed_factor``.
        time_headway: range of ``DriverParams.time_headway``, s.
        comfort_acc_max: range of ``DriverParams.comfort_acc_max``, m/s^2.
    """

    speed_factor: tuple[float, float] = (0.8, 1.0)
    time_headway: tuple[float, float] = (1.2, 1.8)
    comfort_acc_max: tuple[float, float] = (1.6, 2.4)


@dataclass(frozen=True)
class SignalTiming:
    """Fixed-time signal plan of every signalised junction.

    Each phase group in turn is GREEN for ``green_s``, YELLOW for ``yellow_s``, then the
    whole junction is RED for ``all_red_s`` before the next group. The cycle of a junction
    with ``n`` groups is ``n * (green_s + yellow_s + all_red_s)``; each junction gets a
    seeded offset in ``[0, cycle)``.

    Attributes:
        green_s: green time per group, s.
        yellow_s: yellow time, s (3 s is the usual urban value).
        all_red_s: all-red clearance, s.
    """

    green_s: float = 10.0
    yellow_s: float = 3.0
    all_red_s: float = 2.0

    def __post_init__(self) -> None:
        if self.green_s <= 0 or self.yellow_s < 0 or self.all_red_s < 0:
            raise ValueError("SignalTiming: green_s must be > 0, yellow_s and all_red_s >= 0")


@dataclass(frozen=True)
class EgoParams:
    """The ego car: a kinematic bicycle with pedal and steering limits.

    Longitudinal model (forward gear only, speed never below 0):
    ``a = throttle * min(max_accel, power_per_mass / v) - brake * max_brake_decel
    - drag_coeff v^2 - rolling_decel - (1 - throttle) engine_brake_decel`` (resistances
    only while moving). ``hand_brake`` brakes with ``max_brake_decel``.

    Attributes:
        wheelbase: m. length, width, height: body box, m.
        max_accel: full-throttle acceleration at low speed (traction limited), m/s^2.
        power_per_mass: wheel power over mass, W/kg (60 kW for 1.5 t is 40).
        drag_coeff: ``0.5 rho Cd A / m``, 1/m (0.5 * 1.2 * 0.30 * 2.2 / 1500 = 2.6e-4).
        rolling_decel: rolling resistance ``c_rr g``, m/s^2 (0.015 * 9.81).
        engine_brake_decel: deceleration with the throttle released, m/s^2.
        max_brake_decel: deceleration at brake = 1, m/s^2 (about 0.8 g on dry asphalt).
        max_steer_angle: front-wheel angle at steer = +-1, rad (35 deg).
        max_steer_rate: front-wheel angle rate limit, rad/s (70 deg/s: lock to lock in 1 s).
    """

    wheelbase: float = 2.9
    length: float = 4.9
    width: float = 2.1
    height: float = 1.5
    max_accel: float = 3.5
    power_per_mass: float = 40.0
    drag_coeff: float = 2.6e-4
    rolling_decel: float = 0.15
    engine_brake_decel: float = 0.3
    max_brake_decel: float = 8.0
    max_steer_angle: float = math.radians(35.0)
    max_steer_rate: float = math.radians(70.0)


@dataclass(frozen=True)
class WorldConfig:
    """The dynamic world.

    Attributes:
        dt: tick length, s (0.05 = 20 Hz, CARLA's synchronous default).
        sensor_range: the sensors' range (LiDAR 85 m); no spawn or despawn happens
            within ``sensor_range + spawn_margin`` of the ego.
        spawn_margin: extra distance beyond ``sensor_range`` for spawns/despawns, m.
        active_radius: actors within this distance of the ego are simulated every
            tick; background actors beyond it are despawned and replaced by new ones
            spawned in the ring ``[sensor_range + spawn_margin, active_radius]``, m.
        traffic_density: 0 (empty) .. 1 (a vehicle at every spawn point within the
            active radius); None uses the route's value.
        pedestrian_density: 0 .. 1 (1 = one pedestrian per ``pedestrian_spacing`` m of
            sidewalk within the active radius); None uses the route's value.
        spawn_spacing: spawn points are thinned to one per this many m along each lane
            before densities apply (0: use every spawn point of the map).
        max_vehicles: hard cap on background vehicles (None: no cap).
        max_pedestrians: hard cap on pedestrians (None: no cap).
        pedestrian_spacing: sidewalk length per pedestrian at density 1, m.
        parked_fraction: share of the town's parking spots holding a parked car.
        min_spawn_gap: minimum centre distance from a new vehicle to any actor, m.
        ego_clearance: no background vehicle spawns this close to the ego at reset, m.
        respawn_period: how often the active set is topped up / trimmed, s.
        crash_removal_s: crashed background vehicles out of sensor range are removed
            after this time, s.
        crash_clear_s: crashed vehicles within sensor range are removed after this time, s.
        driver: the base driver parameters; driver_spread: their per-vehicle ranges.
        signals: the signal plan. ego: the ego car.
        pedestrian_speed: walking speed, m/s. pedestrian_size: box side, m.
        pedestrian_height: m.
        vehicle_length, vehicle_width, vehicle_height: background car box, m.
        ego_merges_by_route: a background car takes the ego as the leader of a zipper
            merge only from a lane that the ego's route takes into the merge lane (world
            ``v2``). False (``v1``, the default) takes it from every junction lane its box
            overlaps: an ego at the start of a left turn also "merges" from the right
            turn's lane, so a car crossing towards that exit waits for it while the ego
            waits for the car, until the route times out (docs/results.md, "World
            versions").
        spawn_clear_of_holders: no car is spawned on a lane that a following car's route
            takes before the junction path that car holds (world ``v2``). False (``v1``)
            may spawn a standing car between a car already granted its path and the
            line: the new car waits for that path at the line and the holder waits behind
            it, for good.
        oriented_lane_entries: the ego, pedestrians and static obstacles are on a lane
            where their oriented box enters a car's corridor there, half a car's width and
            0.1 m each side of the centre line and, on a turn, 1 m more on its inside, where
            the cars cut it (world ``v3``, :mod:`harness.world.footprint`). False (``v1``,
            ``v2``) tests the box's centre against the lane's band widened by half the
            box's width, whatever its heading: an ego standing across a crossing lane, its
            nose in it and its centre beside it, is not there for the cars on that lane,
            which drive into it.
        tm_stuck_removal: the background car idle longest (at most 0.8 m/s) is removed
            once idle 90 s, 180 s at a traffic light, one car every 10 s at most, also
            within the sensors' range, as CARLA's Traffic Manager does (world ``v4``,
            :mod:`harness.world.idle_removal`): a car and an ego waiting for each other
            are parted. False (``v1``-``v3``) removes stuck cars out of sensor range only,
            so such a standoff lasts until the route is blocked.
    """

    dt: float = 0.05
    sensor_range: float = 85.0
    spawn_margin: float = 10.0
    active_radius: float = 140.0
    traffic_density: float | None = None
    pedestrian_density: float | None = None
    spawn_spacing: float = 0.0
    max_vehicles: int | None = None
    max_pedestrians: int | None = 60
    pedestrian_spacing: float = 25.0
    parked_fraction: float = 0.4
    min_spawn_gap: float = 6.0
    ego_clearance: float = 15.0
    respawn_period: float = 1.0
    crash_removal_s: float = 3.0
    crash_clear_s: float = 30.0
    driver: DriverParams = field(default_factory=DriverParams)
    driver_spread: DriverSpread = field(default_factory=DriverSpread)
    signals: SignalTiming = field(default_factory=SignalTiming)
    ego: EgoParams = field(default_factory=EgoParams)
    pedestrian_speed: float = 1.4
    pedestrian_size: float = 0.5
    pedestrian_height: float = 1.8
    vehicle_length: float = 4.8
    vehicle_width: float = 2.0
    vehicle_height: float = 1.5
    ego_merges_by_route: bool = False
    spawn_clear_of_holders: bool = False
    oriented_lane_entries: bool = False
    tm_stuck_removal: bool = False

    def __post_init__(self) -> None:
        if not 0.0 < self.dt <= 0.2:
            raise ValueError(f"WorldConfig.dt must be in (0, 0.2] s, got {self.dt}")
        if self.active_radius <= self.sensor_range + self.spawn_margin:
            raise ValueError(
                "WorldConfig.active_radius must exceed sensor_range + spawn_margin "
                f"({self.active_radius} <= {self.sensor_range + self.spawn_margin})"
            )
        for name in ("traffic_density", "pedestrian_density"):
            value = getattr(self, name)
            if value is not None and not 0.0 <= value <= 1.0:
                raise ValueError(f"WorldConfig.{name} must be in [0, 1], got {value}")
        if not 0.0 <= self.parked_fraction <= 1.0:
            raise ValueError("WorldConfig.parked_fraction must be in [0, 1]")

    @property
    def spawn_radius(self) -> float:
        """Inner radius of the spawn/despawn ring, m."""
        return self.sensor_range + self.spawn_margin


DEFAULT = WorldConfig()
"""20 Hz, densities from the route, 140 m active radius."""

EMPTY = WorldConfig(traffic_density=0.0, pedestrian_density=0.0, parked_fraction=0.0)
"""No other actors: for control and determinism checks."""

DENSE = WorldConfig(traffic_density=1.0, pedestrian_density=1.0)
"""Longest6-like: a vehicle at every spawn point within the active radius."""

PRESETS: dict[str, WorldConfig] = {"default": DEFAULT, "empty": EMPTY, "dense": DENSE}
"""Named presets."""

_VERSION_FLAGS = ("ego_merges_by_route", "spawn_clear_of_holders", "oriented_lane_entries",
                  "tm_stuck_removal")
"""The fields that tell the behaviour versions apart (all False in ``v1``)."""

WORLD_VERSIONS: dict[str, WorldConfig] = {
    "v1": DEFAULT,
    "v2": WorldConfig(ego_merges_by_route=True, spawn_clear_of_holders=True),
    "v3": WorldConfig(ego_merges_by_route=True, spawn_clear_of_holders=True,
                      oriented_lane_entries=True),
    "v4": WorldConfig(ego_merges_by_route=True, spawn_clear_of_holders=True,
                      oriented_lane_entries=True, tm_stuck_removal=True),
}
"""The world's behaviour versions (``ib-eval --world``): ``v1`` drove every committed row;
``v2`` fixes two junction deadlocks (:attr:`WorldConfig.ego_merges_by_route`,
:attr:`WorldConfig.spawn_clear_of_holders`); ``v3`` adds to them the ego's oriented box on
the lanes (:attr:`WorldConfig.oriented_lane_entries`): v1's over-wide merge test had hidden
that cars did not see an ego standing across their lane, and v2 exposed it; ``v4`` adds
CARLA's removal of stuck cars in view (:attr:`WorldConfig.tm_stuck_removal`), which parts
the ego and a car waiting for each other, as v3 left them."""


def world_version(cfg: WorldConfig) -> str:
    """The behaviour version of ``cfg`` (its other fields, such as the density, aside):
    the name in :data:`WORLD_VERSIONS` whose fixes it has, or ``custom:<fields on>`` for a
    mix that no version names."""
    flags = tuple(getattr(cfg, f) for f in _VERSION_FLAGS)
    for name, version in WORLD_VERSIONS.items():
        if flags == tuple(getattr(version, f) for f in _VERSION_FLAGS):
            return name
    return "custom:" + ",".join(f for f, on in zip(_VERSION_FLAGS, flags) if on)


def world_tag(cfg: WorldConfig) -> dict[str, str]:
    """What a record names of its world: nothing for ``v1`` (so its records stay as they
    were), ``{"world": version}`` otherwise."""
    version = world_version(cfg)
    return {} if version == "v1" else {"world": version}
