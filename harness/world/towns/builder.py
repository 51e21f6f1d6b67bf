"""Turn a town recipe (junctions + roads) into a lane-level highway-env network.

A recipe lists :class:`JunctionSpec` (a point where roads meet, with its
control) and :class:`RoadSpec` (a two-way or one-way road between two
junctions, optionally bending through ``via`` points). The builder:

* finds the arms of each junction (one per road end), their mouth distance
  ``d`` (where the road's lanes end and the junction box begins), and the
  junction polygon (the mouths, in CCW order);
* lays each road's lanes as chains of ``StraightLane``/``CircularLane``
  between the two mouths (lane 0 is next to the centre line, ids grow towards
  the curb, so ``left_neighbour`` is id - 1);
* adds lane-level connectors in every junction from each approach to every
  other arm: straight (lane i -> i), left (innermost -> innermost), right
  (outermost -> outermost), each drawn as an arc (with straight run-ins where
  the geometry needs them). No U-turns.

Lane priority (highway-env's ``lane.priority``, used to decide who yields at
UNCONTROLLED junctions): road lanes get ``round(speed limit in km/h / 10)``;
connectors inherit the priority of their approach road; roundabout ring lanes
get ``RING_PRIORITY`` (the ring has right of way over its entries).

Node names are readable: ``J12:N:in`` is the end of the lanes entering
junction J12 from its north arm, ``J12:N:out`` the start of those leaving it,
``r7:f0`` an interior node of road r7, ``J12:S0>W0:1`` a connector joint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from highway_env.road.lane import LineType
from highway_env.road.road import RoadNetwork

from harness.world.geometry import line_intersection, wrap_angle
from harness.world.layout import LaneIndex, RoadOption
from harness.world.towns.paths import (
    Path,
    connector_path,
    fillet,
    offset_path,
    reverse_path,
    trim_path,
)
from harness.world.towns.specs import KMH, JunctionSpec, RoadSpec  # noqa: F401 (re-export)


@dataclass
class Arm:
    """One road end at a junction (internal to the builder).

    ``u`` points outwards along the road; ``left``/``right`` are relative to
    ``u``. In-lanes (entering the junction) lie left of ``u``, out-lanes right.
    """

    junction: str
    road: RoadSpec
    end: str  # "a" if the road starts here, "b" if it ends here
    u: np.ndarray
    name: str = ""
    d: float = 0.0
    n_in: int = 0
    n_out: int = 0
    hw_left: float = 0.0
    hw_right: float = 0.0
    in_lanes: list[LaneIndex] = field(default_factory=list)
    out_lanes: list[LaneIndex] = field(default_factory=list)

    @property
    def yaw(self) -> float:
        return math.atan2(self.u[1], self.u[0])

    @property
    def n(self) -> np.ndarray:
        return np.array([-self.u[1], self.u[0]])

    def lane_offset(self, i: int) -> float:
        """Lateral distance of lane i's centre from the road centre line, m."""
        return self.road.median / 2 + (i + 0.5) * self.road.lane_width


_COMPASS = ("E", "NE", "N", "NW", "W", "SW", "S", "SE")


def road_priority(speed: float) -> int:
    """Right-of-way rank of a road from its speed limit (m/s): km/h / 10."""
    return int(round(speed * 3.6 / 10.0))


def compass(yaw: float) -> str:
    """Eight-point compass name of a direction (E = +x, N = +y)."""
    return _COMPASS[int(round(wrap_angle(yaw) / (math.pi / 4))) % 8]


class NetworkBuilder:
    """Builds the highway-env network, arms and connectors of a recipe."""

    def __init__(self, junctions: list[JunctionSpec], roads: list[RoadSpec]) -> None:
        self.jspecs = {j.name: j for j in junctions}
        self.roads = list(roads)
        self.net = RoadNetwork()
        self.successors: dict[LaneIndex, list[LaneIndex]] = {}
        self.speed: dict[LaneIndex, float] = {}
        self.lane_junction: dict[LaneIndex, str] = {}
        self.lane_road: dict[LaneIndex, str] = {}
        self.arms: dict[str, list[Arm]] = {j: [] for j in self.jspecs}
        self.road_paths: dict[str, Path] = {}
        self.road_arms: dict[str, tuple[Arm, Arm]] = {}

    # -- geometry of arms -------------------------------------------------------------
    def _make_arms(self) -> None:
        for r in self.roads:
            pa, pb = np.array(self.jspecs[r.a].xy, float), np.array(self.jspecs[r.b].xy, float)
            pts = [pa, *[np.array(v, float) for v in r.via], pb]
            ua = (pts[1] - pts[0]) / np.linalg.norm(pts[1] - pts[0])
            ub = (pts[-2] - pts[-1]) / np.linalg.norm(pts[-2] - pts[-1])
            arm_a = Arm(r.a, r, "a", ua, n_in=r.n_bwd, n_out=r.n_fwd,
                        hw_left=r.half_width(-1), hw_right=r.half_width(+1))
            arm_b = Arm(r.b, r, "b", ub, n_in=r.n_fwd, n_out=r.n_bwd,
                        hw_left=r.half_width(+1), hw_right=r.half_width(-1))
            self.arms[r.a].append(arm_a)
            self.arms[r.b].append(arm_b)
            self.road_arms[r.name] = (arm_a, arm_b)
        for jname, arms in self.arms.items():
            arms.sort(key=lambda a: wrap_angle(a.yaw) % (2 * math.pi))
            used: dict[str, int] = {}
            for a in arms:
                base = compass(a.yaw)
                used[base] = used.get(base, 0) + 1
                a.name = base if used[base] == 1 else f"{base}{used[base]}"
            self._set_mouths(jname, arms)

    def _set_mouths(self, jname: str, arms: list[Arm]) -> None:
        js = self.jspecs[jname]
        if len(arms) == 1:
            raise ValueError(f"junction {jname} has a single road (dead end)")
        if js.ring_radius > 0:
            from harness.world.towns.roundabout import ring_mouth

            for a in arms:
                a.d = ring_mouth(js, a)
            return
        outer = max(a.lane_offset(max(a.n_in, a.n_out) - 1) for a in arms)
        d_uniform = max(js.min_radius + outer, max(max(a.hw_left, a.hw_right) for a in arms) + 1.0)
        for a in arms:
            a.d = d_uniform
        # adjacent arms at a sharp angle: push mouths out until their edges clear
        k = len(arms)
        for i in range(k):
            a, b = arms[i], arms[(i + 1) % k]
            gap = (b.yaw - a.yaw) % (2 * math.pi)
            if gap >= math.radians(100):
                continue
            pa = a.n * (a.hw_left + 1.0)
            pb = -b.n * (b.hw_right + 1.0)
            hit = line_intersection(pa, a.u, pb, b.u)
            if hit is not None:
                a.d = max(a.d, hit[0] + 1.0)
                b.d = max(b.d, hit[1] + 1.0)

    # -- lanes ----------------------------------------------------------------------------
    def _add_chain(self, nodes: list[str], lane_paths: list[Path], width: float, speed: float,
                   tag: tuple[str, str], priority: int | None = None) -> list[list[LaneIndex]]:
        """Lanes along ``nodes`` (one edge per piece); returns per-lane index lists."""
        kind, name = tag
        n_lanes = len(lane_paths)
        if priority is None:
            priority = road_priority(speed)
        out: list[list[LaneIndex]] = [[] for _ in range(n_lanes)]
        for k in range(len(nodes) - 1):
            for i, lp in enumerate(lane_paths):
                if kind == "road":
                    lt = (LineType.CONTINUOUS if i == 0 else LineType.STRIPED,
                          LineType.CONTINUOUS if i == n_lanes - 1 else LineType.STRIPED)
                else:
                    lt = (LineType.NONE, LineType.NONE)
                lane = lp[k].to_lane(width, lt, speed)
                lane.priority = int(priority)
                existing = self.net.graph.get(nodes[k], {}).get(nodes[k + 1], [])
                idx = (nodes[k], nodes[k + 1], len(existing))
                self.net.add_lane(nodes[k], nodes[k + 1], lane)
                self.speed[idx] = speed
                self.successors.setdefault(idx, [])
                if kind == "road":
                    self.lane_road[idx] = name
                else:
                    self.lane_junction[idx] = name
                if out[i]:
                    self.successors[out[i][-1]].append(idx)
                out[i].append(idx)
        return out

    def _lay_road(self, r: RoadSpec) -> None:
        arm_a, arm_b = self.road_arms[r.name]
        pa, pb = np.array(self.jspecs[r.a].xy, float), np.array(self.jspecs[r.b].xy, float)
        pts = [pa, *[np.array(v, float) for v in r.via], pb]
        keep = max(arm_a.d, arm_b.d) + 15.0
        full = fillet(pts, r.bend_radius, min_straight=keep) if r.via else fillet(pts)
        path = trim_path(full, arm_a.d, arm_b.d)
        self.road_paths[r.name] = path
        inner = [f"{r.name}:f{k}" for k in range(len(path) - 1)]
        if r.n_fwd:
            nodes = [f"{r.a}:{arm_a.name}:out", *inner, f"{r.b}:{arm_b.name}:in"]
            lanes = self._add_chain(nodes, [offset_path(path, arm_a.lane_offset(i))
                                            for i in range(r.n_fwd)], r.lane_width, r.speed,
                                    ("road", r.name))
            arm_a.out_lanes = [ln[0] for ln in lanes]
            arm_b.in_lanes = [ln[-1] for ln in lanes]
        if r.n_bwd:
            back = reverse_path(path)
            inner_b = [f"{r.name}:b{k}" for k in range(len(path) - 1)]
            nodes = [f"{r.b}:{arm_b.name}:out", *inner_b, f"{r.a}:{arm_a.name}:in"]
            lanes = self._add_chain(nodes, [offset_path(back, arm_a.lane_offset(i))
                                            for i in range(r.n_bwd)], r.lane_width, r.speed,
                                    ("road", r.name))
            arm_b.out_lanes = [ln[0] for ln in lanes]
            arm_a.in_lanes = [ln[-1] for ln in lanes]

    # -- connectors ----------------------------------------------------------------------
    def _movements(self, jname: str) -> list[tuple[Arm, Arm, RoadOption]]:
        """(approach, exit, lane mapping class) of every movement of a junction.

        The exit with the smallest heading change under 30 deg is an approach's
        STRAIGHT; other exits map by the sign of the turn. An approach whose
        straight exit is the straight exit of a better-aligned approach is a
        merging feeder (an on-ramp) and maps by its sign too, onto the outer
        (or inner) lane.
        """
        arms = self.arms[jname]
        limit = math.radians(self.jspecs[jname].max_turn_deg)
        turns = {}
        for a in arms:
            if a.n_in == 0:
                continue
            for b in arms:
                if b is not a and b.n_out > 0:
                    dth = wrap_angle(b.yaw - (a.yaw + math.pi))
                    if abs(dth) <= limit:
                        turns[(id(a), id(b))] = (a, b, dth)
        main_of_app = {}
        for (ia, _), (_a, b, dth) in turns.items():
            if abs(dth) < math.radians(30):
                cur = main_of_app.get(ia)
                if cur is None or abs(dth) < abs(cur[1]):
                    main_of_app[ia] = (b, dth)
        best_feeder = {}
        for ia, (b, dth) in main_of_app.items():
            cur = best_feeder.get(id(b))
            if cur is None or abs(dth) < cur[1]:
                best_feeder[id(b)] = (ia, abs(dth))
        out = []
        for (ia, ib), (a, b, dth) in turns.items():
            main = main_of_app.get(ia)
            if main is not None and main[0] is b and best_feeder[ib][0] == ia:
                out.append((a, b, RoadOption.STRAIGHT))
            else:
                out.append((a, b, RoadOption.LEFT if dth > 0 else RoadOption.RIGHT))
        return out

    def _connect(self, jname: str, a: Arm, b: Arm, option: RoadOption,
                 turn_lanes: list[int]) -> None:
        """Connectors of one movement; ``turn_lanes``: the approach lanes that
        take it (for LEFT / RIGHT; STRAIGHT uses every lane)."""
        if option == RoadOption.STRAIGHT:
            pairs = [(i, min(i, b.n_out - 1)) for i in range(a.n_in)]
        elif option == RoadOption.LEFT:  # inner lanes to inner lanes
            pairs = [(i, min(k, b.n_out - 1)) for k, i in enumerate(turn_lanes)]
        else:  # outer lanes to outer lanes
            pairs = [(i, max(b.n_out - 1 - k, 0)) for k, i in enumerate(reversed(turn_lanes))]
        c = np.array(self.jspecs[jname].xy, float)
        speed = min(a.road.speed, b.road.speed)
        width = min(a.road.lane_width, b.road.lane_width)
        for i, j in pairs:
            p_in = c + a.u * a.d + a.n * a.lane_offset(i)
            p_out = c + b.u * b.d - b.n * b.lane_offset(j)
            path = connector_path(p_in, a.yaw + math.pi, p_out, b.yaw)
            tag = f"{jname}:{a.name}{i}>{b.name}{j}"
            nodes = [a.in_lanes[i][1], *[f"{tag}:{k}" for k in range(len(path) - 1)],
                     b.out_lanes[j][0]]
            lanes = self._add_chain(nodes, [path], width, speed, ("junction", jname),
                                    road_priority(a.road.speed))[0]
            self.successors[a.in_lanes[i]].append(lanes[0])
            self.successors[lanes[-1]].append(b.out_lanes[j])

    def build(self) -> NetworkBuilder:
        """Lay arms, roads and connectors; returns self."""
        self._make_arms()
        for r in self.roads:
            self._lay_road(r)
        for jname in self.arms:
            if self.jspecs[jname].ring_radius > 0:
                from harness.world.towns.roundabout import build_ring

                build_ring(self, jname)
                continue
            moves = self._movements(jname)
            for a in self.arms[jname]:
                mine = [(b, o) for x, b, o in moves if x is a]
                opts = {o for _, o in mine}
                n = a.n_in
                if RoadOption.STRAIGHT in opts or len(opts) < 2:
                    lanes = {RoadOption.LEFT: [0], RoadOption.RIGHT: [n - 1]}
                    if len(opts) == 1 and RoadOption.STRAIGHT not in opts:
                        lanes = {o: list(range(n)) for o in opts}
                else:  # a T stem: the inner half turns left, the outer half right
                    half = (n + 1) // 2
                    lanes = {RoadOption.LEFT: list(range(half)),
                             RoadOption.RIGHT: list(range(half, n)) or [n - 1]}
                for b, o in mine:
                    self._connect(jname, a, b, o, lanes.get(o, []))
        return self

    def curb_corner(self, jname: str, k: int, in_k: float, in_j: float):
        """Where the curb-parallel lines at lateral ``in_k`` left of arm k and
        ``in_j`` right of arm k+1 cross: (point, along_k, along_j), or None when
        the arms are (nearly) collinear or the crossing lies past a mouth."""
        arms = self.arms[jname]
        a, b = arms[k], arms[(k + 1) % len(arms)]
        gap = (b.yaw - a.yaw) % (2 * math.pi)
        if gap > math.radians(170):
            return None
        c = np.array(self.jspecs[jname].xy, float)
        hit = line_intersection(a.n * in_k, a.u, -b.n * in_j, b.u)
        if hit is None or hit[0] < 0 or hit[1] < 0:
            return None
        return c + a.n * in_k + a.u * hit[0], hit[0], hit[1]

    def junction_polygon(self, jname: str) -> np.ndarray:
        """(K', 2) CCW polygon of the junction box: each arm's mouth (the two
        curb points at distance ``d``) and the curb corner between arms."""
        if self.jspecs[jname].ring_radius > 0:
            from harness.world.towns.roundabout import ring_polygon

            return ring_polygon(self, jname)
        c = np.array(self.jspecs[jname].xy, float)
        arms = self.arms[jname]
        pts = []
        for k, a in enumerate(arms):
            b = arms[(k + 1) % len(arms)]
            pts.append(c + a.u * a.d - a.n * a.hw_right)
            pts.append(c + a.u * a.d + a.n * a.hw_left)
            corner = self.curb_corner(jname, k, a.hw_left, b.hw_right)
            if corner is not None and corner[1] < a.d and corner[2] < b.d:
                pts.append(corner[0])
        return np.array(pts)
