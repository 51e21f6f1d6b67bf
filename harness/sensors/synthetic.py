"""Synthetic maps and world states: sensor tests, samples and docs without a town.

:func:`street_map` is a 4-lane street with a side street, sidewalks, two
buildings, lane lines, a crosswalk, a stop line, a traffic light and a stop
sign; :class:`SyntheticMap` is anything-with-layers for the SensorRig.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.world.layout import (
    Area,
    Crosswalk,
    LaneMarking,
    LightState,
    MapLayers,
    MarkingKind,
    StopLine,
    StopSign,
    TrafficLight,
)
from harness.world.state import ActorClass, ActorTable, EgoState, WorldState


def rect(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """(4, 2) corners of an axis-aligned rectangle, counter-clockwise."""
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)


@dataclass
class SyntheticMap:
    """Duck-typed town map: what the sensors need."""

    layers: MapLayers
    traffic_lights: tuple[TrafficLight, ...] = ()
    stop_signs: tuple[StopSign, ...] = ()

    def __hash__(self) -> int:
        return id(self)


def empty_layers(**kw: object) -> MapLayers:
    """MapLayers with nothing in them except what ``kw`` gives."""
    base = dict(road=(), sidewalks=(), unavailable=(), buildings=(), markings=(), crosswalks=(),
                stop_lines=(), bounds=(-500.0, -500.0, 500.0, 500.0))
    base.update(kw)
    return MapLayers(**base)


def street_map() -> SyntheticMap:
    """A 4-lane street along x (y in [-7, 7]) crossing a side street at x in [40, 54]."""
    road = (Area(rect(-60, -7, 160, 7)), Area(rect(40, -80, 54, 80)))
    side = (Area(rect(-60, 7, 40, 10), 0.15), Area(rect(-60, -10, 40, -7), 0.15),
            Area(rect(54, 7, 160, 10), 0.15), Area(rect(54, -10, 160, -7), 0.15))
    unavailable = (Area(rect(-300, -300, 300, 300)),)
    buildings = (Area(rect(-40, 12, 30, 25), 10.0), Area(rect(60, -25, 120, -12), 15.0))
    marks = []
    for x0, x1 in ((-60, 34), (56, 160)):
        xs = np.array([[x0, 0.0], [x1, 0.0]])
        marks.append(LaneMarking(xs, MarkingKind.DOUBLE_SOLID, yellow=True))
        for y in (-3.5, 3.5):
            marks.append(LaneMarking(xs + [0, y], MarkingKind.DASHED))
        for y in (-6.9, 6.9):
            marks.append(LaneMarking(xs + [0, y], MarkingKind.SOLID))
    stop = StopLine(("a", "b", 0), (34.5, -7.0), (34.5, 0.0), 94.5)
    cross = Crosswalk(0, 0, rect(35.5, -7, 39.5, 7))
    light = TrafficLight(7, 0, (36.0, -8.0, 5.0), math.pi, (stop,), 0)
    sign = StopSign(3, 1, (56.5, 8.5, 2.0), 0.0, (), 4.0)
    layers = empty_layers(road=road, sidewalks=side, unavailable=unavailable, buildings=buildings,
                          markings=tuple(marks), crosswalks=(cross,), stop_lines=(stop,))
    return SyntheticMap(layers, (light,), (sign,))


def ego(x: float = 0.0, y: float = -1.75, yaw: float = 0.0, speed: float = 0.0,
        **kw: object) -> EgoState:
    """A 4.8 x 2.0 x 1.5 m ego (fields overridable)."""
    base = dict(x=x, y=y, z=0.75, yaw=yaw, speed=speed, acceleration=0.0, yaw_rate=0.0,
                lateral_acceleration=0.0, steer_angle=0.0, length=4.8, width=2.0, height=1.5,
                lane_index=None)
    base.update(kw)
    return EgoState(**base)


def actors(rows: list[tuple]) -> ActorTable:
    """rows of (id, cls, x, y, yaw, length, width, height[, speed])."""
    if not rows:
        return ActorTable.empty()
    cols = list(zip(*[(r + (0.0,))[:9] for r in rows]))
    ids, cls, x, y, yaw, ln, wd, ht, sp = (np.array(c) for c in cols)
    yaw = yaw.astype(float)
    sp = sp.astype(float)
    return ActorTable(ids.astype(np.int64), cls.astype(np.int8), x.astype(float), y.astype(float),
                      ht / 2.0, yaw, sp, sp * np.cos(yaw), sp * np.sin(yaw), ln.astype(float),
                      wd.astype(float), ht.astype(float))


def state(e: EgoState | None = None, rows: list[tuple] | None = None, t: float = 0.0,
          frame: int = 0, lights: dict | None = None) -> WorldState:
    """A WorldState with the ego and actor ``rows`` (see :func:`actors`); light 7 red."""
    return WorldState(t=t, frame=frame, ego=e or ego(), actors=actors(rows or []),
                      lights=lights if lights is not None else {7: LightState.RED},
                      collisions=(), town="synthetic")


CAR = ActorClass.VEHICLE
PED = ActorClass.PEDESTRIAN

