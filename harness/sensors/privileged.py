"""Privileged outputs: BEV semantic map, object list, hazard ahead, future trajectories.

Only privileged agents (``Track.PRIVILEGED``) and the data collector see these.

BEV grid (PointPillars region, ego frame: x forward, y right):
``bev[c, i, j]`` is the cell centred at ``x = x_max - (i + 0.5) res`` and
``y = y_min + (j + 0.5) res``; row 0 is the farthest forward, column 0 the
farthest left, so an image of it looks like a driver's map. Channels
(:data:`BEV_CHANNELS`): road (paint included), lane line (lane lines, stop
lines, crosswalk stripes), unavailable (= not road). It is sampled from the
same ground raster as the sensors, at ``ceil(res / raster_res)``-times finer
resolution: road by majority, lane line if any sample is paint.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from harness.sensors.ground import PAINT_MATERIALS, ROAD_MATERIALS, Material
from harness.sensors.scene import town_scene
from harness.world.layout import DenseRoute, LaneIndex, LightState, StopLine, TrafficLight
from harness.world.state import ActorClass, EgoState, WorldState

BEV_CHANNELS = ("road", "lane_line", "unavailable")


@dataclass(frozen=True)
class BEVConfig:
    """BEV grid in the ego frame. Attributes: ``x_min, x_max`` forward extent, m;
    ``y_min, y_max`` lateral extent (y right), m; ``resolution`` m per cell."""

    x_min: float = -10.0
    x_max: float = 70.0
    y_min: float = -40.0
    y_max: float = 40.0
    resolution: float = 0.25

    def __post_init__(self) -> None:
        if self.resolution <= 0 or self.x_max <= self.x_min or self.y_max <= self.y_min:
            raise ValueError(f"invalid BEV grid {self}")

    @property
    def shape(self) -> tuple[int, int]:
        """(H, W): rows along x, columns along y."""
        return (int(round((self.x_max - self.x_min) / self.resolution)),
                int(round((self.y_max - self.y_min) / self.resolution)))


POINTPILLARS_BEV = BEVConfig()
"""x in [-10, 70] m, y in [-40, 40] m, 0.25 m cells (320 x 320), as LAV / the paper."""


@dataclass(frozen=True)
class ObjectList:
    """Every vehicle and pedestrian (not the ego), world frame, (N,) arrays:
    ``ids`` int64, ``cls`` int8 ActorClass, ``x, y`` m, ``yaw`` rad, ``speed`` m/s,
    ``vx, vy`` m/s, ``length, width, height`` m."""

    ids: np.ndarray
    cls: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    length: np.ndarray
    width: np.ndarray
    height: np.ndarray


class HazardKind(enum.Enum):
    TRAFFIC_LIGHT = "traffic_light"
    STOP_SIGN = "stop_sign"


@dataclass(frozen=True)
class Hazard:
    """The nearest governing signal ahead: ``kind``, its ``id``, ``state`` (the
    light's LightState, None for a stop sign), ``distance`` along the lanes from
    the ego to its stop line, m, and the ``stop_line``."""

    kind: HazardKind
    id: int
    state: LightState | None
    distance: float
    stop_line: StopLine


@dataclass(frozen=True)
class PrivilegedView:
    """What a privileged agent receives as ``input_data['privileged']``.

    ``town`` names the static map (``harness.world.towns.get_town(town)``): a privileged
    agent knows the map, as on CARLA's MAP track (lanes for detours, speed limits).
    """

    frame: int
    t: float
    ego: EgoState
    objects: ObjectList
    hazard: Hazard | None
    bev: np.ndarray | None
    route: DenseRoute | None
    town: str | None = None


def object_list(state: WorldState) -> ObjectList:
    """All actors of the state as an :class:`ObjectList`."""
    a = state.actors
    return ObjectList(a.id.copy(), a.cls.copy(), a.x.copy(), a.y.copy(), a.yaw.copy(),
                      a.speed.copy(), a.vx.copy(), a.vy.copy(), a.length.copy(), a.width.copy(),
                      a.height.copy())


def bev_semantic(ego: EgoState, town_map: Any, cfg: BEVConfig = POINTPILLARS_BEV) -> np.ndarray:
    """(3, H, W) bool road / lane line / unavailable around the ego (see module doc)."""
    ground = town_scene(town_map).ground
    win = ground.window(ego.x, ego.y)
    k = max(1, math.ceil(cfg.resolution / win.res - 1e-9))
    fr = cfg.resolution / k
    h, w = cfg.shape
    c, s = math.cos(ego.yaw), math.sin(ego.yaw)
    x0, y0 = cfg.x_max - 0.5 * fr, cfg.y_min + 0.5 * fr  # ego point of fine cell (0, 0)
    g = win.res
    m = np.array([
        [s * fr / g, -c * fr / g, (ego.x + c * x0 + s * y0 - win.x0) / g - 0.5],
        [-c * fr / g, -s * fr / g, (ego.y + s * x0 - c * y0 - win.y0) / g - 0.5],
    ])
    fine = cv2.warpAffine(win.raster, m, (w * k, h * k),
                          flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=int(Material.NONE))
    road_lut = np.isin(np.arange(256), ROAD_MATERIALS)
    paint_lut = np.isin(np.arange(256), PAINT_MATERIALS)
    road = road_lut[fine].reshape(h, k, w, k).mean(axis=(1, 3)) > 0.5
    paint = paint_lut[fine].reshape(h, k, w, k).any(axis=(1, 3))
    return np.stack([road, paint, ~road])


def _lane_s(town_map: Any, ego: EgoState) -> tuple[LaneIndex, float] | None:
    if ego.lane_index is not None:
        s, _ = town_map.lane(ego.lane_index).local_coordinates(np.array([ego.x, ego.y]))
        return ego.lane_index, float(s)
    q = town_map.lane_at((ego.x, ego.y), heading=ego.yaw)
    return None if q is None else (q.lane_index, float(q.s))


def _chain(town_map: Any, ego: EgoState, lane: LaneIndex, route: DenseRoute | None,
           n: int = 12) -> list[LaneIndex]:
    """The ego's lane followed by the lanes it will drive (route, else first successors)."""
    chain = [lane]
    if route is not None and len(route.lane_indices):
        d = np.hypot(route.points[:, 0] - ego.x, route.points[:, 1] - ego.y)
        for li in route.lane_indices[int(np.argmin(d)):]:
            if li != chain[-1]:
                chain.append(li)
            if len(chain) >= n:
                break
        return chain
    while len(chain) < n:
        nxt = town_map.successors(chain[-1])
        if not nxt:
            break
        chain.append(nxt[0])
    return chain


def hazard_ahead(state: WorldState, town_map: Any, route: DenseRoute | None = None,
                 lookahead: float = 50.0) -> Hazard | None:
    """The first traffic light or stop sign whose stop line lies on the ego's lane
    or the lanes after it, between 0.5 m behind and ``lookahead`` m ahead.

    Needs the TownMap lane API (``lane``, ``lane_at``, ``successors``,
    ``control_for_lane``); a map without lanes (a synthetic scene) has no hazard.
    """
    if not hasattr(town_map, "control_for_lane"):
        return None
    ls = _lane_s(town_map, state.ego)
    if ls is None:
        return None
    lane, s = ls
    base = -s
    for li in _chain(town_map, state.ego, lane, route):
        ctrl = town_map.control_for_lane(li)
        for sl in getattr(ctrl, "stop_lines", ()):
            d = base + sl.s
            if sl.lane_index == li and -0.5 <= d <= lookahead:
                if isinstance(ctrl, TrafficLight):
                    st = state.lights.get(ctrl.id, LightState.OFF)
                    return Hazard(HazardKind.TRAFFIC_LIGHT, ctrl.id, st, d, sl)
                return Hazard(HazardKind.STOP_SIGN, ctrl.id, None, d, sl)
        base += float(town_map.lane(li).length)
        if base > lookahead:
            break
    return None


def privileged_view(state: WorldState, town_map: Any, route: DenseRoute | None = None,
                    bev: BEVConfig | None = None) -> PrivilegedView:
    """Everything a privileged agent may see this tick (``bev`` None: no BEV map)."""
    return PrivilegedView(
        frame=state.frame, t=state.t, ego=state.ego, objects=object_list(state),
        hazard=hazard_ahead(state, town_map, route),
        bev=None if bev is None else bev_semantic(state.ego, town_map, bev), route=route,
        town=state.town)


@dataclass(frozen=True)
class FutureTrajectories:
    """Future positions from a recorded rollout. ``t`` (T,) s after now; ``ego``
    (T, 2) world xy (NaN past the recording); ``ids`` (N,) actors present now;
    ``xy`` (N, T, 2) world, NaN where ``valid`` (N, T) is false."""

    t: np.ndarray
    ego: np.ndarray
    ids: np.ndarray
    xy: np.ndarray
    valid: np.ndarray


VEHICLE_CLASSES = (ActorClass.VEHICLE, ActorClass.PARKED, ActorClass.BICYCLE)


def future_trajectories(states: Sequence[WorldState], horizon: int, start: int = 0,
                        classes: Sequence[ActorClass] = VEHICLE_CLASSES) -> FutureTrajectories:
    """Positions of the ego and of each actor of ``classes`` present at
    ``states[start]`` over the next ``horizon`` recorded states."""
    now = states[start]
    sel = np.isin(now.actors.cls, np.asarray(classes, np.int8))
    ids = now.actors.id[sel]
    t = np.full(horizon, np.nan)
    ego = np.full((horizon, 2), np.nan)
    xy = np.full((len(ids), horizon, 2), np.nan)
    for k in range(horizon):
        if start + 1 + k >= len(states):
            break
        st = states[start + 1 + k]
        t[k] = st.t - now.t
        ego[k] = (st.ego.x, st.ego.y)
        order = np.argsort(st.actors.id)
        sid = st.actors.id[order]
        pos = np.searchsorted(sid, ids)
        pos = np.minimum(pos, max(len(sid) - 1, 0))
        hit = (sid[pos] == ids) if len(sid) else np.zeros(len(ids), bool)
        j = order[pos[hit]]
        xy[hit, k, 0] = st.actors.x[j]
        xy[hit, k, 1] = st.actors.y[j]
    return FutureTrajectories(t, ego, ids, xy, ~np.isnan(xy[..., 0]))
