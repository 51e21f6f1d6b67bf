"""Background traffic: spawning, the active area around the ego, parked cars, crashes.

* Density 0..1 maps to a fraction of the town's spawn points *within the active radius*
  of the ego (1 = a vehicle at every spawn point, Longest6-like). Spawn points are
  first thinned to one per ``WorldConfig.spawn_spacing`` m along each lane.
* Only actors within ``active_radius`` of the ego exist and are simulated every tick
  (CARLA's hybrid physics keeps far actors cheap; here they are despawned). Actors that
  leave the radius are removed and replaced by new ones spawned in the ring
  ``[sensor_range + spawn_margin, active_radius]``: no spawn or despawn ever happens
  within the sensors' range.
* Parked cars sit at a seeded share of ``map.parking_spots`` as static obstacles.
* A step costs O(N log N): lane occupancy is sorted per lane, pair checks go through a
  grid of cells, leader search walks a few lanes ahead.
* Background crashes are recorded (with whether a red-light runner was involved); the
  crashed cars stop and are removed ``crash_removal_s`` later when out of sensor range
  (``crash_clear_s`` later otherwise).
* In world v4 (``WorldConfig.tm_stuck_removal``) a car stuck for 90 s is removed wherever it
  is, as CARLA's Traffic Manager does (:mod:`harness.world.idle_removal`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
from highway_env.road.road import Road

from harness.world.collisions import Box, boxes_overlap, close_pairs
from harness.world.config import WorldConfig
from harness.world.idle_removal import IdleRemoval, at_light
from harness.world.junctions import JunctionManager, LaneGraph
from harness.world.occupancy import LaneOccupancy, Occupant, TickContext, follower_along
from harness.world.vehicles import BackgroundVehicle

STUCK_REMOVAL_S = 90.0
"""A car stopped this long out of sensor range is removed (gridlock relief), s."""
RED_RUNNER_WINDOW_S = 10.0
"""A crash within this time after a car crossed a stop line on red is blamed on it, s."""
_TAG_TRAFFIC, _TAG_PARKED = 0x7AF1, 0x9A2C


@dataclass(frozen=True)
class ParkedCars:
    """Static parked cars, arrays of shape (P,): id, x, y, yaw (rad); box length,
    width, height (m)."""

    id: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    length: float = 4.6
    width: float = 1.9
    height: float = 1.5


@dataclass(frozen=True)
class BackgroundCrash:
    """A collision between two background actors.

    Attributes:
        t: time, s. a_id, b_id: the actors (a < b). other_is_pedestrian: b is a pedestrian.
        x, y: contact estimate, m. junction_id: junction at the spot, or None.
        red_light_runner: one of the cars crossed a stop line on red shortly before.
    """

    t: float
    a_id: int
    b_id: int
    other_is_pedestrian: bool
    x: float
    y: float
    junction_id: int | None
    red_light_runner: bool


_SPAWN_CACHE: dict[tuple, object] = {}


def _spawn_lanes(town_map) -> list[tuple]:
    """(lane index or None, s) of every spawn point (cached per map)."""
    key = ("lanes", town_map.name, id(town_map))
    got = _SPAWN_CACHE.get(key)
    if got is None:
        got = []
        for x, y, yaw in np.asarray(town_map.spawn_points, dtype=float).reshape(-1, 3):
            q = town_map.lane_at((float(x), float(y)), float(yaw))
            got.append((q.lane_index, q.s) if q is not None and q.on_lane else (None, 0.0))
        _SPAWN_CACHE[key] = got
    return got


def _thinned(town_map, spacing: float) -> np.ndarray:
    """Spawn point indices on lanes, at least ``spacing`` m apart along each lane."""
    key = ("thin", town_map.name, id(town_map), float(spacing))
    got = _SPAWN_CACHE.get(key)
    if got is None:
        by_lane: dict = {}
        for k, (li, s) in enumerate(_spawn_lanes(town_map)):
            if li is not None:
                by_lane.setdefault(li, []).append((s, k))
        keep = []
        for li in sorted(by_lane):
            last = -np.inf
            for s, k in sorted(by_lane[li]):
                if s - last >= spacing:
                    keep.append(k)
                    last = s
        got = np.array(sorted(keep), dtype=np.int64)
        _SPAWN_CACHE[key] = got
    return got


class TrafficManager:
    """Owns the background vehicles and parked cars of one episode.

    Args:
        town_map: the map. graph: its :class:`LaneGraph`. config: the world config.
        seed: episode seed. new_id: allocator of unique actor ids.
    """

    def __init__(self, town_map, graph: LaneGraph, config: WorldConfig, seed: int,
                 new_id) -> None:
        self.map, self.graph, self.cfg = town_map, graph, config
        self.seed = int(seed)
        self._new_id = new_id
        self.rng = np.random.default_rng([self.seed, _TAG_TRAFFIC])
        self.road = Road(network=town_map.network, vehicles=[], road_objects=[],
                         np_random=np.random.default_rng([self.seed, _TAG_TRAFFIC, 1]),
                         record_history=False)
        self.junctions = JunctionManager(graph)
        self.occupancy = LaneOccupancy()
        self.vehicles: list[BackgroundVehicle] = []
        self.crashes: list[BackgroundCrash] = []
        self.retired_km = 0.0
        self._touching: set[tuple[int, int]] = set()
        self._stopped_since: dict[int, float] = {}
        self.idle_removal = IdleRemoval() if config.tm_stuck_removal else None
        self._at_light = partial(at_light, graph)
        self.parked = self._place_parked()

    # ------------------------------------------------------------------ parked cars
    def _place_parked(self) -> ParkedCars:
        spots = np.asarray(self.map.parking_spots, dtype=float).reshape(-1, 3)
        rng = np.random.default_rng([self.seed, _TAG_PARKED])
        keep = np.flatnonzero(rng.random(len(spots)) < self.cfg.parked_fraction)
        ids = np.array([self._new_id() for _ in keep], dtype=np.int64)
        return ParkedCars(ids, spots[keep, 0].copy(), spots[keep, 1].copy(), spots[keep, 2].copy())

    # ------------------------------------------------------------------ spawning
    def _spawn_lane_of(self, k: int):
        return _spawn_lanes(self.map)[k]

    def usable_spawn_points(self) -> np.ndarray:
        """Indices of the spawn points in use: on a lane, thinned to one per
        ``spawn_spacing`` m along each lane (all of them when the spacing is 0)."""
        return _thinned(self.map, self.cfg.spawn_spacing)

    def _spawn_ok(self, li, s: float, xy: np.ndarray, taken: np.ndarray) -> bool:
        if len(taken) and float(np.min(np.hypot(*(taken - xy).T))) < self.cfg.min_spawn_gap:
            return False
        if self.graph.junction_of(li) is not None:
            return False
        # Followers up to 40 m back along the lane graph must be able to stop comfortably.
        back = follower_along(self.occupancy, self.graph, li, s, -1)
        if back is not None:
            gap = back[0] - back[1].half_length - 0.5 * self.cfg.vehicle_length
            if gap < back[1].speed ** 2 / (2.0 * self.cfg.driver.comfort_decel) + 5.0:
                return False
            if self.cfg.spawn_clear_of_holders and self._before_held_path(li, back[1].obj):
                return False
        return True

    def _before_held_path(self, li, car) -> bool:
        """Whether lane ``li`` lies on ``car``'s route ahead of it and before the junction
        path it holds (world v2): a car spawned there would wait at the line for that path
        while its holder waits behind the new car."""
        held = self.junctions.holder_of(getattr(car, "id", -1))
        lanes = getattr(car, "route_lanes", None)
        if held is None or lanes is None:
            return False
        ahead = lanes[car.route_pos:]
        return li in ahead and held[0] in ahead and ahead.index(li) < ahead.index(held[0])

    def _driver(self, rng: np.random.Generator):
        sp = self.cfg.driver_spread
        return replace(self.cfg.driver,
                       speed_factor=float(rng.uniform(*sp.speed_factor)),
                       time_headway=float(rng.uniform(*sp.time_headway)),
                       comfort_acc_max=float(rng.uniform(*sp.comfort_acc_max)))

    def spawn_vehicle(self, li, s: float, speed: float = 0.0, *, obey_rules: bool = True,
                      route=None, scripted: bool = False) -> BackgroundVehicle:
        """Add a car with centre at ``s`` on lane ``li`` (a random route unless given)."""
        vid = self._new_id()
        rng = np.random.default_rng([self.seed, _TAG_TRAFFIC, 2, vid])
        cfg = self.cfg
        v = BackgroundVehicle(self.road, vid, list(route or [li]), s, speed, self._driver(rng),
                              rng, self.graph, cfg.vehicle_length, cfg.vehicle_width,
                              obey_rules=obey_rules, scripted=scripted)
        self.vehicles.append(v)
        return v

    def _taken_points(self, ego_xy: np.ndarray, extra: np.ndarray) -> np.ndarray:
        pts = [v.position for v in self.vehicles] + [ego_xy]
        return np.concatenate([np.array(pts).reshape(-1, 2), extra.reshape(-1, 2)])

    def top_up(self, ego_xy: np.ndarray, density: float, r_min: float,
               extra: np.ndarray | None = None) -> int:
        """Spawn cars at free usable spawn points with ``r_min <= distance <=
        active_radius`` from the ego until ``density`` x (usable spawn points in the active
        radius) cars exist."""
        cfg = self.cfg
        sp = np.asarray(self.map.spawn_points, dtype=float).reshape(-1, 3)
        if density <= 0 or not len(sp):
            return 0
        usable = self.usable_spawn_points()
        d = np.full(len(sp), np.inf)
        d[usable] = np.hypot(sp[usable, 0] - ego_xy[0], sp[usable, 1] - ego_xy[1])
        in_radius = np.flatnonzero(d <= cfg.active_radius)
        target = int(round(density * len(in_radius)))
        if cfg.max_vehicles is not None:
            target = min(target, cfg.max_vehicles)
        n_free = sum(1 for v in self.vehicles if not v.scripted)
        need = target - n_free
        if need <= 0:
            return 0
        cand = in_radius[d[in_radius] >= max(r_min, cfg.ego_clearance)]
        cand = cand[self.rng.permutation(len(cand))]
        taken = self._taken_points(ego_xy, np.zeros((0, 2)) if extra is None else extra)
        added = 0
        for k in cand:
            if added >= need:
                break
            li, s = self._spawn_lane_of(int(k))
            if li is None:
                continue
            xy = sp[k, :2]
            if not self._spawn_ok(li, s, xy, taken):
                continue
            v = self.spawn_vehicle(li, s, 0.0)
            taken = np.vstack([taken, v.position])
            added += 1
        return added

    # ------------------------------------------------------------------ per tick
    def rebuild_occupancy(self, extra: list[tuple]) -> None:
        """Register every car (and ``extra`` (lane, Occupant) entries) on its lanes."""
        entries = [e for v in self.vehicles for e in v.occupancy_entries()]
        self.occupancy.rebuild(entries + list(extra))

    def step(self, t: float, light_state, occupied_crosswalks: frozenset[int],
             extra_occupants: list[tuple[object, Occupant]]) -> None:
        """Plan, grant junction reservations, act and move every car by one tick."""
        self.rebuild_occupancy(extra_occupants)
        ctx = TickContext(t, self.cfg.dt, self.graph, self.occupancy, self.junctions,
                          light_state, occupied_crosswalks, self.map)
        for v in self.vehicles:
            v.plan(ctx)
        granted = self.junctions.grant()
        dt = self.cfg.dt
        for v in self.vehicles:
            v.act(granted=v.id in granted)
        for v in self.vehicles:
            v.step(dt)
        if self.idle_removal is not None:
            stuck = self.idle_removal.update(t, self.vehicles, self._at_light)
            if stuck is not None:
                self.remove({stuck})
        self.road.vehicles = self.vehicles

    def detect_crashes(self, t: float, pedestrians: list) -> list[BackgroundCrash]:
        """New background contacts (car-car, car-pedestrian) of this tick."""
        cars = self.vehicles
        boxes = [Box(float(v.position[0]), float(v.position[1]), float(v.heading),
                     v.LENGTH, v.WIDTH) for v in cars]
        boxes += [Box(p.x, p.y, p.yaw, p.length, p.width) for p in pedestrians]
        if len(boxes) < 2:
            self._touching = set()
            return []
        xy = np.array([[b.x, b.y] for b in boxes])
        r = 2.0 * max(b.radius for b in boxes)
        n_cars = len(cars)
        now, new = set(), []
        for i, j in close_pairs(xy, r):
            if i >= n_cars:
                continue
            if not boxes_overlap(boxes[i], boxes[j]):
                continue
            a = cars[i]
            b = cars[j] if j < n_cars else pedestrians[j - n_cars]
            key = (min(a.id, b.id), max(a.id, b.id))
            now.add(key)
            if key in self._touching:
                continue
            runner = any(isinstance(c, BackgroundVehicle) and c.ran_red_t is not None
                         and t - c.ran_red_t <= RED_RUNNER_WINDOW_S for c in (a, b))
            x, y = 0.5 * (boxes[i].x + boxes[j].x), 0.5 * (boxes[i].y + boxes[j].y)
            crash = BackgroundCrash(t, key[0], key[1], j >= n_cars, x, y,
                                    self.map.in_junction((x, y)), runner)
            new.append(crash)
            a.crash_t = a.crash_t if a.crash_t is not None else t
            a.crashed = True
            if j < n_cars:
                b.crash_t = b.crash_t if b.crash_t is not None else t
                b.crashed = True
            else:
                b.knock_down(t)
        self._touching = now
        self.crashes.extend(new)
        return new

    def remove(self, ids: set[int]) -> None:
        """Remove cars by id (their reservations too)."""
        keep = []
        for v in self.vehicles:
            if v.id in ids:
                self.junctions.release(v.id)
                self.retired_km += v.odometer / 1000.0
                self._stopped_since.pop(v.id, None)
            else:
                keep.append(v)
        self.vehicles = keep
        if self.idle_removal is not None:
            self.idle_removal.forget(ids)

    def maintain(self, t: float, ego_xy: np.ndarray, density: float,
                 extra: np.ndarray | None = None) -> None:
        """Despawn far / crashed / stuck cars out of sensor range, then top up the ring."""
        cfg = self.cfg
        drop: set[int] = set()
        for v in self.vehicles:
            d = math.hypot(v.position[0] - ego_xy[0], v.position[1] - ego_xy[1])
            visible = d < cfg.spawn_radius
            if v.speed < 0.1:
                self._stopped_since.setdefault(v.id, t)
            else:
                self._stopped_since.pop(v.id, None)
            if v.scripted and v.crash_t is None:
                continue  # scripted cars stay until their scenario removes them
            if v.crash_t is not None and t - v.crash_t >= (
                    cfg.crash_clear_s if visible else cfg.crash_removal_s):
                drop.add(v.id)
            elif not visible and (d > cfg.active_radius
                                  or t - self._stopped_since.get(v.id, t) > STUCK_REMOVAL_S):
                drop.add(v.id)
        if drop:
            self.remove(drop)
        self.top_up(ego_xy, density, cfg.spawn_radius, extra)

    @property
    def vehicle_km(self) -> float:
        """Distance driven by every background car so far (alive and removed), km."""
        return self.retired_km + sum(v.odometer for v in self.vehicles) / 1000.0
