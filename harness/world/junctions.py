"""The lane graph as traffic sees it, and the junction manager that reserves paths.

:class:`LaneGraph` caches, per lane of a :class:`~harness.world.map.TownMap`, what a
driver needs: length, successors, speed limit, curvature, the light or stop sign at its
end (with the stop line), the crosswalks it crosses, and whether it is a *connector*
(a lane inside a junction box). Connectors of one junction *conflict* when their centre
lines come closer than :data:`CONFLICT_DISTANCE` anywhere: crossing, merging into one
exit and diverging from one entry all qualify (consecutive lanes, e.g. along a
roundabout ring, do not: their cars follow each other by car following).

:class:`JunctionManager` grants reservations. A vehicle enters a junction box only
holding a reservation for its connector; a reservation is granted when no conflicting
connector is held, no earlier conflicting request is still waiting (first come, first
served; a request waiting only for exit room holds nobody up) and the exit has room.
A reservation covers the vehicle's whole path through the box (a multi-piece turn, a
roundabout ring) and shrinks behind it as it drives. Several vehicles may hold the same
connector (a platoon); they follow each other by car following.
Plain IDM on overlapping lanes lacks this and crashes inside the box.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from harness.world.geometry import points_in_polygon, polygon_bbox
from harness.world.layout import LaneIndex, StopSign, TrafficLight
from harness.world.spatial import BoxGrid

CONFLICT_DISTANCE = 3.0
"""Connectors whose centre lines come closer than this (m) conflict: two 2 m wide cars
on them would be less than 1 m apart (plus the corner sweep in a turn)."""

_SAMPLE = 0.5
"""Sampling step along lanes for conflict and crosswalk geometry, m."""


class StopKind(enum.Enum):
    """What governs the end of an approach lane."""

    LIGHT = "light"
    STOP_SIGN = "stop_sign"


@dataclass(frozen=True)
class StopRule:
    """The light or stop sign at the end of an approach lane.

    Attributes:
        kind: light or stop sign. control_id: the TrafficLight / StopSign id.
        junction_id: its junction. group: the light's phase group (-1 for signs).
        stop_s: longitudinal coordinate of the stop line on the lane, m.
        area_length: stop-sign stop area before the line, m.
    """

    kind: StopKind
    control_id: int
    junction_id: int
    group: int
    stop_s: float
    area_length: float = 4.0


@dataclass(frozen=True)
class LaneInfo:
    """Static facts about one lane.

    Attributes:
        index: the lane index. lane: the highway-env lane. length: m.
        speed_limit: m/s. successors: lanes that continue it; predecessors: lanes
            leading into it (several: a merge).
        junction_id: the junction whose box holds this lane (connectors), else None.
        curvature: largest |d heading / ds| along the lane, 1/m.
        stop: the light / stop sign governing its end, or None.
        crosswalks: (crosswalk id, s_start, s_end) stretches of the lane on crosswalks.
        entry_s: where cars wait before the junction at the lane's end, m: the stop line,
            else 0.5 m before a crosswalk in the last 15 m, else the lane end.
    """

    index: LaneIndex
    lane: object
    length: float
    speed_limit: float
    successors: tuple[LaneIndex, ...]
    predecessors: tuple[LaneIndex, ...]
    junction_id: int | None
    curvature: float
    stop: StopRule | None
    crosswalks: tuple[tuple[int, float, float], ...]
    entry_s: float


def _lane_samples(lane, length: float) -> tuple[np.ndarray, np.ndarray]:
    s = np.append(np.arange(0.0, length, _SAMPLE), length)
    pts = np.array([lane.position(float(si), 0.0) for si in s])
    return s, pts


class LaneGraph:
    """Cached per-lane facts of a town map (built lazily, deterministic)."""

    def __init__(self, town_map) -> None:
        self.map = town_map
        lanes = town_map.network.lanes_dict()
        self._indices: tuple[LaneIndex, ...] = tuple(sorted(lanes))
        self._junction_of: dict[LaneIndex, int | None] = {}
        by_junction: dict[int, list[LaneIndex]] = {}
        of_lane = getattr(town_map, "junction_of_lane", None)
        for li in self._indices:
            if of_lane is not None:
                j = of_lane(li)
            else:
                mid = lanes[li].position(0.5 * float(lanes[li].length), 0.0)
                j = town_map.in_junction((float(mid[0]), float(mid[1])))
            self._junction_of[li] = j
            if j is not None:
                by_junction.setdefault(int(j), []).append(li)
        self._connectors = {j: tuple(v) for j, v in sorted(by_junction.items())}
        self._conflicts: dict[LaneIndex, frozenset[LaneIndex]] = {}
        self._infos: dict[LaneIndex, LaneInfo] = {}
        cws = tuple(town_map.crosswalks)
        self._crosswalks = cws
        self._cw_grid = BoxGrid(np.array([polygon_bbox(c.polygon) for c in cws]).reshape(-1, 4),
                                cell=20.0)

    @property
    def lane_indices(self) -> tuple[LaneIndex, ...]:
        """Every lane index, sorted."""
        return self._indices

    def junction_of(self, li: LaneIndex) -> int | None:
        """The junction id if ``li`` is a connector, else None."""
        return self._junction_of.get(li)

    def connectors(self, junction_id: int) -> tuple[LaneIndex, ...]:
        """The connectors of a junction, sorted."""
        return self._connectors.get(junction_id, ())

    def info(self, li: LaneIndex) -> LaneInfo:
        """Facts about lane ``li`` (computed once)."""
        got = self._infos.get(li)
        if got is None:
            got = self._build(li)
            self._infos[li] = got
        return got

    def _build(self, li: LaneIndex) -> LaneInfo:
        m = self.map
        lane = m.lane(li)
        length = float(lane.length)
        s, pts = _lane_samples(lane, length)
        heads = np.unwrap(np.array([lane.heading_at(float(si)) for si in s]))
        ds = np.diff(s)
        curv = float(np.max(np.abs(np.diff(heads)) / np.maximum(ds, 1e-6))) if len(ds) else 0.0
        stop = self._stop_rule(li)
        crosswalks = self._crosswalk_stretches(s, pts)
        entry_s = length
        if stop is not None:
            entry_s = stop.stop_s
        else:
            late = [s0 for _, s0, _ in crosswalks if s0 > length - 15.0]
            if late:
                entry_s = max(0.0, min(late) - 0.5)
        return LaneInfo(
            index=li, lane=lane, length=length, speed_limit=float(m.speed_limit(li)),
            successors=tuple(m.successors(li)), predecessors=tuple(m.predecessors(li)),
            junction_id=self._junction_of.get(li), curvature=curv, stop=stop,
            crosswalks=crosswalks, entry_s=entry_s,
        )

    def _stop_rule(self, li: LaneIndex) -> StopRule | None:
        ctrl = self.map.control_for_lane(li)
        if ctrl is None:
            return None
        line = next((sl for sl in ctrl.stop_lines if tuple(sl.lane_index) == tuple(li)), None)
        stop_s = float(line.s) if line is not None else float(self.map.lane(li).length)
        if isinstance(ctrl, TrafficLight):
            return StopRule(StopKind.LIGHT, ctrl.id, ctrl.junction_id, ctrl.group, stop_s)
        if isinstance(ctrl, StopSign):
            return StopRule(StopKind.STOP_SIGN, ctrl.id, ctrl.junction_id, -1, stop_s,
                            ctrl.area_length)
        return None

    def _crosswalk_stretches(self, s: np.ndarray,
                             pts: np.ndarray) -> tuple[tuple[int, float, float], ...]:
        if not self._crosswalks:
            return ()
        x0, y0, x1, y1 = polygon_bbox(pts)
        out = []
        for k in self._cw_grid.query_box(x0, y0, x1, y1):
            cw = self._crosswalks[k]
            inside = points_in_polygon(pts, cw.polygon)
            if inside.any():
                idx = np.flatnonzero(inside)
                out.append((int(cw.id), float(s[idx[0]]), float(s[idx[-1]])))
        return tuple(sorted(out, key=lambda t: (t[1], t[0])))

    def conflicts(self, connector: LaneIndex) -> frozenset[LaneIndex]:
        """Connectors of the same junction that conflict with ``connector``."""
        got = self._conflicts.get(connector)
        if got is None:
            j = self._junction_of.get(connector)
            if j is None:
                return frozenset()
            self._build_conflicts(j)
            got = self._conflicts[connector]
        return got

    def _build_conflicts(self, junction_id: int) -> None:
        conns = self._connectors[junction_id]
        polys = [_lane_samples(self.map.lane(c), float(self.map.lane(c).length))[1]
                 for c in conns]
        found: dict[LaneIndex, set[LaneIndex]] = {c: set() for c in conns}
        succ = {c: set(self.map.successors(c)) for c in conns}
        for i, a in enumerate(conns):
            for k in range(i + 1, len(conns)):
                b = conns[k]
                if b in succ[a] or a in succ[b]:
                    continue  # consecutive lanes: followers see each other directly
                d = np.linalg.norm(polys[i][:, None, :] - polys[k][None, :, :], axis=2)
                if float(d.min()) < CONFLICT_DISTANCE:
                    found[a].add(conns[k])
                    found[conns[k]].add(a)
        for c in conns:
            self._conflicts[c] = frozenset(found[c])


@dataclass(frozen=True)
class Request:
    """A vehicle asking to enter a junction along ``path``.

    Attributes:
        vehicle_id: the requester.
        path: the consecutive connector lanes of the junction on its route (one for a
            plain turn; several for a multi-piece turn or a roundabout ring).
        priority: (arrival time, id): lower goes first.
        exit_ok: whether the lane after the path has room for it.
    """

    vehicle_id: int
    path: tuple[LaneIndex, ...]
    priority: tuple[float, int]
    exit_ok: bool


class JunctionManager:
    """Reservations of junction paths (see the module docstring).

    A vehicle holds the part of its path it has not driven yet: pieces behind it are
    released as it moves on, the rest when it leaves the junction.
    """

    def __init__(self, graph: LaneGraph) -> None:
        self.graph = graph
        self._holders: dict[LaneIndex, list[int]] = {}
        self._held: dict[int, tuple[LaneIndex, ...]] = {}
        self._pseudo: dict[LaneIndex, int] = {}
        self._requests: list[Request] = []
        self._path_conflicts: dict[tuple[LaneIndex, ...], frozenset[LaneIndex]] = {}

    def path_conflicts(self, path: tuple[LaneIndex, ...]) -> frozenset[LaneIndex]:
        """Connectors conflicting with any piece of ``path`` (its own pieces excluded)."""
        got = self._path_conflicts.get(path)
        if got is None:
            found: set[LaneIndex] = set()
            for c in path:
                found |= self.graph.conflicts(c)
            got = frozenset(found - set(path))
            self._path_conflicts[path] = got
        return got

    def holder_of(self, vehicle_id: int) -> tuple[LaneIndex, ...] | None:
        """The path ``vehicle_id`` holds, or None."""
        return self._held.get(vehicle_id)

    def holders(self, connector: LaneIndex) -> tuple[int, ...]:
        """Vehicles holding ``connector``, in grant order."""
        return tuple(self._holders.get(connector, ()))

    def is_free_for(self, path: tuple[LaneIndex, ...], vehicle_id: int) -> bool:
        """Whether nobody but ``vehicle_id`` (nor the ego) holds a connector conflicting
        with ``path``."""
        for c in self.path_conflicts(path):
            if c in self._pseudo or any(h != vehicle_id for h in self._holders.get(c, ())):
                return False
        return True

    def occupy(self, vehicle_id: int, path: tuple[LaneIndex, ...]) -> None:
        """Record that ``vehicle_id`` holds ``path`` now (whether granted or forced, e.g.
        a car already inside the box); pieces it held before and are not in it are freed."""
        held = self._held.get(vehicle_id)
        if held == path:
            return
        if held is not None:
            for c in held:
                if c not in path:
                    self._drop(vehicle_id, c)
        for c in path:
            hs = self._holders.setdefault(c, [])
            if vehicle_id not in hs:
                hs.append(vehicle_id)
        self._held[vehicle_id] = tuple(path)

    def _drop(self, vehicle_id: int, c: LaneIndex) -> None:
        hs = self._holders.get(c, [])
        if vehicle_id in hs:
            hs.remove(vehicle_id)
        if not hs:
            self._holders.pop(c, None)

    def release(self, vehicle_id: int) -> None:
        """Drop ``vehicle_id``'s reservation, if any."""
        for c in self._held.pop(vehicle_id, ()):
            self._drop(vehicle_id, c)

    def set_pseudo_holds(self, holder_id: int, connectors) -> None:
        """This tick, connectors held by an actor outside the system (the ego)."""
        self._pseudo = {c: holder_id for c in sorted(connectors)}

    def request(self, req: Request) -> None:
        """Queue a request for :meth:`grant` (this tick)."""
        self._requests.append(req)

    def grant(self) -> set[int]:
        """Decide this tick's requests; returns the ids that hold their path now."""
        granted: set[int] = set()
        waiting: set[LaneIndex] = set()
        for req in sorted(self._requests, key=lambda r: r.priority):
            if self._held.get(req.vehicle_id) == req.path:
                granted.add(req.vehicle_id)
                continue
            if not req.exit_ok:
                continue  # not ready: it does not hold up later requests
            if (not self.is_free_for(req.path, req.vehicle_id)
                    or not waiting.isdisjoint(self.path_conflicts(req.path))):
                waiting.update(req.path)
                continue
            self.occupy(req.vehicle_id, req.path)
            granted.add(req.vehicle_id)
        self._requests = []
        return granted


def curve_speed(curvature: float, lateral_acc_max: float) -> float:
    """Largest speed (m/s) in a curve of ``curvature`` (1/m) at ``lateral_acc_max``."""
    if curvature <= 1e-6:
        return math.inf
    return math.sqrt(lateral_acc_max / curvature)
