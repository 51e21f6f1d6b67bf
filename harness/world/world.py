"""World: one town, the ego, traffic, signals and pedestrians, ticked at a fixed rate.

``World(config).reset(route, seed)`` builds the episode and returns the first
:class:`~harness.world.state.WorldState`; ``step(control)`` validates the ego's
:class:`~harness.world.control.VehicleControl`, advances everything by ``config.dt`` s
and returns the next state. Same route and seed give bit-identical states.

One tick: the ego integrates its control; scenarios run ``on_tick``; the cars plan,
get junction reservations, act and move; the pedestrians walk; collisions are detected
(the ego's are in ``WorldState.collisions``); every ``respawn_period`` the active area
is trimmed and topped up outside sensor range.

Scenario hook (kept minimal). A scenario is any object with ``on_tick(world)``,
registered with :meth:`World.add_scenario`; it may use :meth:`spawn_scripted_vehicle`,
:meth:`spawn_scripted_pedestrian`, :meth:`spawn_static_obstacle`,
:meth:`set_target_speed`, :meth:`remove_actor` and ``world.signals.force_light``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from harness.world.collisions import ActorBox, Box, EgoCollisionDetector, LayoutIndex
from harness.world.config import DEFAULT, WorldConfig
from harness.world.control import VehicleControl, validate_control
from harness.world.ego import EgoVehicle
from harness.world.footprint import lane_span
from harness.world.junctions import LaneGraph
from harness.world.layout import DenseRoute, LaneIndex
from harness.world.occupancy import Occupant
from harness.world.pedestrians import PedestrianManager, WalkState
from harness.world.signals import SignalController
from harness.world.spatial import PointGrid
from harness.world.state import ActorClass, ActorTable, Collision, WorldState
from harness.world.towns import get_town
from harness.world.traffic import TrafficManager
from harness.world.vehicles import BackgroundVehicle
from metrics.records import ActorKind
from routes.spec import RouteSpec

_TAG_PED = 0x9ED5
_STATIC: dict[tuple[str, int], tuple[LaneGraph, LayoutIndex]] = {}


def _static_for(town_map) -> tuple[LaneGraph, LayoutIndex]:
    """Per-map caches (lane facts, layout hash); deterministic, built once per process."""
    key = (town_map.name, id(town_map))
    got = _STATIC.get(key)
    if got is None:
        got = (LaneGraph(town_map), LayoutIndex(town_map.layers, town_map.on_lane))
        _STATIC[key] = got
    return got


class Scenario(Protocol):
    """A scripted event: called once per tick, after the ego moved, before traffic."""

    def on_tick(self, world: World) -> None:
        """Inspect ``world`` (``t``, ``ego``, ``route_index``) and act through its API."""


@dataclass
class StaticObstacle:
    """A scripted static box (class PARKED: a layout obstacle for collisions)."""

    id: int
    box: Box
    height: float
    entries: list


class World:
    """The simulated world (see the module docstring).

    Attributes (after :meth:`reset`): map, route (DenseRoute), t (s), frame, ego,
    traffic, pedestrians, signals, route_index (dense-route point nearest the ego).
    """

    def __init__(self, config: WorldConfig = DEFAULT) -> None:
        self.config = config
        self.map = None
        self.route: DenseRoute | None = None

    # ------------------------------------------------------------------ episode
    def reset(self, route: RouteSpec, seed: int) -> WorldState:
        """Build the episode of ``route`` with ``seed``; the ego stands at the route start."""
        cfg = self.config
        self.map = get_town(route.town)
        self.graph, self.layout = _static_for(self.map)
        self.route = self.map.plan_route(route.keypoints)
        self.spec, self.seed = route, int(seed)
        self.t, self.frame = 0.0, 0
        self._next_id = 1
        self.signals = SignalController(self.map.junctions, self.map.traffic_lights,
                                        cfg.signals, self.seed)
        p0, yaw0 = self.route.points[0], float(self.route.yaw[0])
        self.ego = EgoVehicle(cfg.ego, float(p0[0]), float(p0[1]), yaw0)
        self.route_index = 0
        self.collider = EgoCollisionDetector(self.layout)
        self.traffic = TrafficManager(self.map, self.graph, cfg, self.seed, self._alloc)
        self.pedestrians = PedestrianManager(self.map, self.signals,
                                             np.random.default_rng([self.seed, _TAG_PED]))
        self.statics: list[StaticObstacle] = []
        self.scenarios: list[Scenario] = []
        self.actor_class: dict[int, ActorClass] = {}
        self.traffic_density = (route.traffic_density if cfg.traffic_density is None
                                else cfg.traffic_density)
        self.pedestrian_density = (route.pedestrian_density if cfg.pedestrian_density is None
                                   else cfg.pedestrian_density)
        ego_xy = self.ego.position
        self.traffic.top_up(ego_xy, self.traffic_density, 0.0)
        self._top_up_pedestrians(0.0)
        self._collisions: tuple[Collision, ...] = ()
        return self._state()

    def _alloc(self) -> int:
        i = self._next_id
        self._next_id += 1
        return i

    def add_scenario(self, scenario: Scenario) -> None:
        """Register ``scenario``; its ``on_tick(world)`` runs every tick from now on."""
        self.scenarios.append(scenario)

    # ------------------------------------------------------------------ scripted actors
    def spawn_scripted_vehicle(self, lane_index: LaneIndex, s: float, speed: float = 0.0, *,
                               obey_rules: bool = True, route: list[LaneIndex] | None = None,
                               target_speed: float | None = None,
                               bicycle: bool = False) -> int:
        """A scenario car (or cyclist) on ``lane_index`` at ``s`` m; returns its id.

        ``obey_rules=False`` ignores lights, stop signs, junction reservations and
        crosswalks (a red-light runner); ``target_speed`` overrides its desired speed."""
        v = self.traffic.spawn_vehicle(tuple(lane_index), float(s), float(speed),
                                       obey_rules=obey_rules, route=route, scripted=True)
        if bicycle:
            v.LENGTH, v.WIDTH = 1.8, 0.7
            v.diagonal = math.hypot(v.LENGTH, v.WIDTH)
            self.actor_class[v.id] = ActorClass.BICYCLE
        v.speed_override = target_speed
        return v.id

    def spawn_scripted_pedestrian(self, path: np.ndarray, speed: float = 1.4) -> int:
        """A scenario pedestrian walking polyline ``path`` ((K, 2), m) once; returns its id."""
        cfg = self.config
        return self.pedestrians.spawn_scripted(self._alloc(), path, speed, cfg.pedestrian_size,
                                               cfg.pedestrian_height).id

    def spawn_static_obstacle(self, x: float, y: float, yaw: float, length: float,
                              width: float, height: float = 1.5) -> int:
        """A static box (e.g. a broken-down car) the traffic stops behind; returns its id."""
        oid = self._alloc()
        box = Box(float(x), float(y), float(yaw), float(length), float(width))
        entries = self._lane_entries(oid, box.x, box.y, yaw, length, width, 0.0, None)
        self.statics.append(StaticObstacle(oid, box, float(height), entries))
        return oid

    def set_target_speed(self, actor_id: int, speed: float | None) -> None:
        """Override (or with None release) a car's desired speed, m/s."""
        self.vehicle(actor_id).speed_override = speed

    def vehicle(self, actor_id: int) -> BackgroundVehicle:
        """The car with id ``actor_id`` (KeyError if none)."""
        for v in self.traffic.vehicles:
            if v.id == actor_id:
                return v
        raise KeyError(f"no vehicle with id {actor_id}")

    def remove_actor(self, actor_id: int) -> None:
        """Remove a car, pedestrian or static obstacle."""
        self.traffic.remove({actor_id})
        self.pedestrians.remove({actor_id})
        self.statics = [o for o in self.statics if o.id != actor_id]

    # ------------------------------------------------------------------ ticking
    def step(self, control: VehicleControl) -> WorldState:
        """Apply ``control`` to the ego and advance the world by ``config.dt`` s.

        Raises:
            InvalidControlError: the control has a NaN, inf or out-of-range field.
        """
        validate_control(control)
        cfg = self.config
        self.ego.apply(control, cfg.dt)
        self.t = (self.frame + 1) * cfg.dt
        self.frame += 1
        self._update_route_index()
        for sc in list(self.scenarios):
            sc.on_tick(self)
        t = self.t
        self.traffic.junctions.set_pseudo_holds(self.ego.id, self._ego_connectors())
        self.ego.route_merges = self._ego_route_merges() if cfg.ego_merges_by_route else None
        extra = self._ego_entries() + self._pedestrian_entries()
        for o in self.statics:
            extra.extend(o.entries)
        self.traffic.step(t, lambda lid: self.signals.light_state(lid, t),
                          self.pedestrians.occupied_crosswalks(), extra)
        cars = self.traffic.vehicles
        xy = np.array([v.position for v in cars] + [self.ego.position]).reshape(-1, 2)
        speeds = np.array([v.speed for v in cars] + [self.ego.speed])
        self.pedestrians.step(t, cfg.dt, PointGrid(xy, cell=20.0), speeds)
        self._collisions = self._ego_collisions()
        self.traffic.detect_crashes(t, self.pedestrians.pedestrians)
        period = max(1, int(round(cfg.respawn_period / cfg.dt)))
        if self.frame % period == 0:
            self.traffic.maintain(t, self.ego.position, self.traffic_density)
            self._maintain_pedestrians()
        return self._state()

    def _update_route_index(self) -> None:
        pts = self.route.points
        i0 = self.route_index
        window = pts[i0: i0 + 40]
        d = np.hypot(window[:, 0] - self.ego.x, window[:, 1] - self.ego.y)
        self.route_index = i0 + int(np.argmin(d))

    @property
    def route_completion(self) -> float:
        """Share of the dense route covered by the ego, in [0, 1]."""
        n = len(self.route.points)
        return 1.0 if n < 2 else self.route_index / (n - 1)

    def _ego_connectors(self) -> list[LaneIndex]:
        """Connectors the ego is on, or will reach within 3 s on its route (moving)."""
        out: list[LaneIndex] = []
        ex, ey = self.ego.x, self.ego.y
        j = self.map.in_junction((ex, ey))
        if j is not None:
            pos = self.ego.position
            for c in self.graph.connectors(j):
                info = self.graph.info(c)
                s, lat = info.lane.local_coordinates(pos)
                if -2.0 <= s <= info.length + 2.0 and abs(lat) < 2.5:
                    out.append(c)
        horizon = int(3.0 * self.ego.speed)
        near = self.route.points[self.route_index]
        if self.ego.speed < 1.0 or math.hypot(near[0] - ex, near[1] - ey) > 5.0:
            return sorted(set(out))  # waiting, or off its route: no claim ahead
        for li in self.route.lane_indices[self.route_index: self.route_index + horizon]:
            if self.graph.junction_of(li) is not None:
                out.append(tuple(li))
                break
        return sorted(set(out))

    def _ego_route_merges(self) -> frozenset | None:
        """(lane, next lane) pairs of the ego's route from 20 m behind it to 120 m ahead
        (its points are 1 m apart), or None when the ego is more than 5 m off its route
        (then it may merge from any lane it is on)."""
        ex, ey = self.ego.x, self.ego.y
        near = self.route.points[self.route_index]
        if math.hypot(near[0] - ex, near[1] - ey) > 5.0:
            return None
        lanes = self.route.lane_indices[max(0, self.route_index - 20): self.route_index + 120]
        return frozenset((tuple(a), tuple(b)) for a, b in zip(lanes, lanes[1:]) if a != b)

    def _lane_entries(self, aid: int, x: float, y: float, yaw: float, length: float,
                      width: float, speed: float, obj) -> list[tuple[LaneIndex, Occupant]]:
        """(lane, Occupant) for every lane the box overlaps, for cars' leader search (v3:
        its polygon in a car's corridor, :func:`harness.world.footprint.lane_span`)."""
        out = []
        pos = np.array([x, y])
        box = Box(x, y, yaw, length, width) if self.config.oriented_lane_entries else None
        corners = None if box is None else box.corners()  # (4, 2) m
        for li in self.map.lanes_near((x, y), (0.5 * width if box is None else box.radius)
                                      + 3.0):
            info = self.graph.info(li)
            s, lat = info.lane.local_coordinates(pos)
            if box is not None:
                on = lane_span(info, corners, 0.5 * self.config.vehicle_width, lat, box.radius)
                if on is None:
                    continue
                s, half_l = on
            elif abs(lat) < 0.5 * float(info.lane.width_at(s)) + 0.5 * width - 0.2 and \
                    -0.5 * length <= s <= info.length + 0.5 * length:
                half_l = 0.5 * length
            else:
                continue
            along = speed * math.cos(yaw - float(info.lane.heading_at(s)))
            out.append((li, Occupant(float(s), aid, half_l, along, obj)))
        return out

    def _ego_entries(self) -> list[tuple[LaneIndex, Occupant]]:
        e, p = self.ego, self.config.ego
        return self._lane_entries(e.id, e.x, e.y, e.yaw, p.length, p.width, e.speed, e)

    def _pedestrian_entries(self) -> list[tuple[LaneIndex, Occupant]]:
        out = []
        for p in self.pedestrians.pedestrians:
            if p.state is WalkState.CROSSING or p.scripted:
                out.extend(self._lane_entries(p.id, p.x, p.y, p.yaw, p.length, p.width,
                                              p.speed, p))
        return out

    def _ego_collisions(self) -> tuple[Collision, ...]:
        e = self.ego
        ego_box = Box(e.x, e.y, e.yaw, e.params.length, e.params.width)
        reach = ego_box.radius + 4.0
        cands: list[ActorBox] = []
        for v in self.traffic.vehicles:
            if abs(v.position[0] - e.x) < reach and abs(v.position[1] - e.y) < reach:
                cands.append(ActorBox(v.id, ActorKind.VEHICLE, Box(
                    float(v.position[0]), float(v.position[1]), float(v.heading), v.LENGTH,
                    v.WIDTH), v.speed, True))
        for p in self.pedestrians.pedestrians:
            if abs(p.x - e.x) < reach and abs(p.y - e.y) < reach:
                cands.append(ActorBox(p.id, ActorKind.PEDESTRIAN,
                                      Box(p.x, p.y, p.yaw, p.length, p.width), p.speed, False))
        pk = self.traffic.parked
        near = np.flatnonzero((np.abs(pk.x - e.x) < reach) & (np.abs(pk.y - e.y) < reach))
        for k in near:
            cands.append(ActorBox(int(pk.id[k]), ActorKind.LAYOUT, Box(
                float(pk.x[k]), float(pk.y[k]), float(pk.yaw[k]), pk.length, pk.width), 0.0, True))
        for o in self.statics:
            cands.append(ActorBox(o.id, ActorKind.LAYOUT, o.box, 0.0, True))
        found, solid = self.collider.detect(ego_box, e.speed, e.params.height, cands)
        for c in found:
            if c.other_kind is ActorKind.VEHICLE:
                v = self.vehicle(c.other_id)
                v.crashed, v.crash_t = True, v.crash_t if v.crash_t is not None else self.t
            elif c.other_kind is ActorKind.PEDESTRIAN:
                for p in self.pedestrians.pedestrians:
                    if p.id == c.other_id:
                        p.knock_down(self.t)
        if solid:
            e.block()
        return found

    # ------------------------------------------------------------------ pedestrians
    def _pedestrian_target(self) -> int:
        pm, cfg = self.pedestrians, self.config
        if self.pedestrian_density <= 0 or not len(pm.edges):
            return 0
        e = pm.walkable_edges(self.ego.x, self.ego.y, 0.0, cfg.active_radius)
        n = int(round(self.pedestrian_density * float(pm.edge_len[e].sum())
                      / cfg.pedestrian_spacing))
        return n if cfg.max_pedestrians is None else min(n, cfg.max_pedestrians)

    def _top_up_pedestrians(self, r_min: float) -> None:
        pm, cfg = self.pedestrians, self.config
        need = self._pedestrian_target() - sum(1 for p in pm.pedestrians if not p.scripted)
        if need <= 0:
            return
        edges = pm.walkable_edges(self.ego.x, self.ego.y, r_min, cfg.active_radius)
        if not len(edges):
            return
        w = pm.edge_len[edges] / pm.edge_len[edges].sum()
        for e in pm.rng.choice(edges, size=need, p=w):
            pm.spawn_on_edge(self._alloc(), int(e), cfg.pedestrian_speed * float(
                pm.rng.uniform(0.85, 1.15)), cfg.pedestrian_size, cfg.pedestrian_height)

    def _maintain_pedestrians(self) -> None:
        cfg, t = self.config, self.t
        drop = set()
        for p in self.pedestrians.pedestrians:
            d = math.hypot(p.x - self.ego.x, p.y - self.ego.y)
            visible = d < cfg.spawn_radius
            if p.down_t is not None and t - p.down_t >= (
                    cfg.crash_clear_s if visible else cfg.crash_removal_s):
                drop.add(p.id)
            elif not p.scripted and not visible and d > cfg.active_radius:
                drop.add(p.id)
        self.pedestrians.remove(drop)
        self._top_up_pedestrians(cfg.spawn_radius)

    # ------------------------------------------------------------------ snapshot
    def _state(self) -> WorldState:
        q = self.map.lane_at((self.ego.x, self.ego.y), self.ego.yaw)
        return WorldState(t=self.t, frame=self.frame,
                          ego=self.ego.state(q.lane_index if q is not None else None),
                          actors=self._actor_table(), lights=self.signals.states(self.t),
                          collisions=self._collisions, town=self.map.name)

    def _actor_table(self) -> ActorTable:
        cfg = self.config
        rows = [(v.id, int(self.actor_class.get(v.id, ActorClass.VEHICLE)), v.position[0],
                 v.position[1], v.heading, v.speed, v.LENGTH, v.WIDTH, cfg.vehicle_height)
                for v in self.traffic.vehicles]
        rows += [(p.id, int(ActorClass.PEDESTRIAN), p.x, p.y, p.yaw, p.speed, p.length,
                  p.width, p.height) for p in self.pedestrians.pedestrians]
        rows += [(o.id, int(ActorClass.PARKED), o.box.x, o.box.y, o.box.yaw, 0.0,
                  o.box.length, o.box.width, o.height) for o in self.statics]
        pk = self.traffic.parked
        n = len(rows)
        a = np.array(rows, dtype=float).reshape(n, 9)
        ids = np.concatenate([a[:, 0].astype(np.int64), pk.id])
        cls = np.concatenate([a[:, 1], np.full(len(pk.id), int(ActorClass.PARKED))]).astype(
            np.int8)
        yaw = np.concatenate([a[:, 4], pk.yaw])
        speed = np.concatenate([a[:, 5], np.zeros(len(pk.id))])
        height = np.concatenate([a[:, 8], np.full(len(pk.id), pk.height)])
        return ActorTable(
            id=ids, cls=cls, x=np.concatenate([a[:, 2], pk.x]),
            y=np.concatenate([a[:, 3], pk.y]), z=height / 2.0, yaw=yaw, speed=speed,
            vx=speed * np.cos(yaw), vy=speed * np.sin(yaw),
            length=np.concatenate([a[:, 6], np.full(len(pk.id), pk.length)]),
            width=np.concatenate([a[:, 7], np.full(len(pk.id), pk.width)]), height=height)
