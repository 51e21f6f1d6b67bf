"""Static map data of a town: what the map answers and what sensors draw.

World frame: right-handed, x and y on the ground plane in m, z up, yaw in
radians counter-clockwise from +x. (highway-env's plane, with z added. Its
screen draws y downwards; that is a drawing choice, not the frame.)

These records are built once per town by :mod:`harness.world.towns` and never
change during a route. Signal *states* change and live in
:class:`harness.world.state.WorldState`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

LaneIndex = tuple[str, str, int]
"""highway-env lane index: (from node, to node, lane id)."""


class RoadOption(enum.IntEnum):
    """CARLA's high-level command values (``agents.navigation.local_planner``)."""

    VOID = -1
    LEFT = 1
    RIGHT = 2
    STRAIGHT = 3
    LANEFOLLOW = 4
    CHANGELANELEFT = 5
    CHANGELANERIGHT = 6


class LightState(enum.IntEnum):
    RED = 0
    YELLOW = 1
    GREEN = 2
    OFF = 3


class JunctionControl(enum.Enum):
    SIGNAL = "signal"
    STOP = "stop"  # all-way stop
    UNCONTROLLED = "uncontrolled"  # yield / priority rules


class MarkingKind(enum.Enum):
    SOLID = "solid"
    DASHED = "dashed"
    DOUBLE_SOLID = "double_solid"


@dataclass(frozen=True)
class StopLine:
    """A stop line across one lane.

    Attributes:
        lane_index: the lane it cuts (the lane *before* the junction).
        start, end: (2,) world points of the line's two ends, m.
        s: longitudinal coordinate of the line on that lane, m.
    """

    lane_index: LaneIndex
    start: tuple[float, float]
    end: tuple[float, float]
    s: float


@dataclass(frozen=True)
class TrafficLight:
    """One traffic-light head governing one or more approach lanes.

    Attributes:
        id: unique within the town.
        junction_id: the junction it belongs to.
        position: (x, y, z) of the light head, m (z about 5 m).
        yaw: facing direction of the head (towards approaching traffic), rad.
        stop_lines: the stop lines it governs.
        group: phase group within the junction; lights of one group are green
            together, and conflicting movements are in different groups.
    """

    id: int
    junction_id: int
    position: tuple[float, float, float]
    yaw: float
    stop_lines: tuple[StopLine, ...]
    group: int


@dataclass(frozen=True)
class StopSign:
    """A stop sign with its stop line(s); the stop area is the lane stretch of
    ``area_length`` m before the line (metrics spec §2.10)."""

    id: int
    junction_id: int
    position: tuple[float, float, float]
    yaw: float
    stop_lines: tuple[StopLine, ...]
    area_length: float = 4.0


@dataclass(frozen=True)
class Crosswalk:
    """A pedestrian crossing. ``polygon`` is (4, 2) world corners, m;
    ``light_group`` is the junction phase group whose green lets pedestrians
    cross (None at stop or uncontrolled junctions)."""

    id: int
    junction_id: int
    polygon: np.ndarray
    light_group: int | None = None


@dataclass(frozen=True)
class Junction:
    """A junction box. ``polygon`` is (K, 2) world corners, m."""

    id: int
    center: tuple[float, float]
    polygon: np.ndarray
    control: JunctionControl
    n_groups: int = 0  # signal phase groups (SIGNAL junctions)


@dataclass(frozen=True)
class LaneMarking:
    """A painted line. ``points`` is (M, 2) world polyline, m; ``yellow`` for
    centre lines between opposite directions."""

    points: np.ndarray
    kind: MarkingKind
    yellow: bool = False


@dataclass(frozen=True)
class Area:
    """A ground polygon with a class. ``polygon`` is (K, 2) world, m; ``height``
    is > 0 for solid things (curb 0.15 m, building/wall several m)."""

    polygon: np.ndarray
    height: float = 0.0


@dataclass(frozen=True)
class MapLayers:
    """Everything drawable of a town.

    Attributes:
        road: drivable surface polygons (lanes and junction boxes).
        sidewalks: raised sidewalk polygons (height 0.15 m).
        unavailable: non-drivable area beside the road (grass, verge).
        buildings: solid blocks (walls, buildings) with height.
        markings: lane lines.
        crosswalks: the crossings (also in ``TownMap.crosswalks``).
        stop_lines: every stop line of lights and stop signs.
        bounds: (xmin, ymin, xmax, ymax) of the town, m.
    """

    road: tuple[Area, ...]
    sidewalks: tuple[Area, ...]
    unavailable: tuple[Area, ...]
    buildings: tuple[Area, ...]
    markings: tuple[LaneMarking, ...]
    crosswalks: tuple[Crosswalk, ...]
    stop_lines: tuple[StopLine, ...]
    bounds: tuple[float, float, float, float]


@dataclass(frozen=True)
class LaneQuery:
    """The answer of ``TownMap.lane_at(point)``.

    Attributes:
        lane_index: the closest lane.
        s: longitudinal coordinate on it, m.
        lateral: signed offset from the lane centre, m (positive to the left
            of the lane direction in the right-handed world frame).
        heading: lane direction at ``s``, rad.
        width: lane width at ``s``, m.
        on_lane: whether ``abs(lateral) <= width / 2`` and ``s`` is within it.
    """

    lane_index: LaneIndex
    s: float
    lateral: float
    heading: float
    width: float
    on_lane: bool


@dataclass(frozen=True)
class DenseRoute:
    """A route densified to about 1 m spacing.

    Attributes:
        points: (M, 2) world positions, m.
        yaw: (M,) direction of travel, rad.
        commands: (M,) RoadOption value of the segment each point is on.
        lane_indices: length-M tuple, the lane of each point.
        length_m: total arc length, m.
    """

    points: np.ndarray
    yaw: np.ndarray
    commands: np.ndarray
    lane_indices: tuple[LaneIndex, ...]
    length_m: float
