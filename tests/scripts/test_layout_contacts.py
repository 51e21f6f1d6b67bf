"""scripts/layout_contacts.py: layout contacts placed on the planned route, by hand."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from agents.route_geometry import RouteGeometry
from harness.world.collisions import BUILDING_ID, SIDEWALK_ID, VERGE_ID
from harness.world.layout import DenseRoute, LaneQuery, RoadOption
from metrics.io import write_run
from metrics.records import ActorKind, Event, EventKind, RouteResult, RouteStatus

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "layout_contacts.py"
_spec = importlib.util.spec_from_file_location("layout_contacts", _PATH)
lc = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(lc)


def test_what_reads_the_id_bases():
    assert lc.what(17) == "parked car" and lc.what(None) == "parked car"
    assert lc.what(SIDEWALK_ID + 3) == "sidewalk"
    assert lc.what(VERGE_ID) == "verge"
    assert lc.what(BUILDING_ID + 99) == "building"


def _l_route() -> RouteGeometry:
    """East along y = 0 for 50 m (lane follow; a left turn on metres 20-29), 1 m spacing."""
    x = np.arange(50.0)
    cmds = np.full(50, int(RoadOption.LANEFOLLOW))
    cmds[20:30] = int(RoadOption.LEFT)
    return RouteGeometry.from_dense(
        DenseRoute(np.stack([x, np.zeros(50)], 1), np.zeros(50), cmds, ("a",) * 50, 49.0))


def test_place_gives_distance_arc_length_and_the_last_turn_behind():
    route = _l_route()
    dist, i, turn, side = lc.place(route, (35.0, 4.0), after_m=10)  # 6 m past the turn's end
    assert (dist, i, turn, side) == (4.0, 35, RoadOption.LEFT, "left")  # +y: left of east
    assert lc.place(route, (35.0, -4.0), after_m=10)[3] == "right"
    assert lc.place(route, (45.0, -3.0), after_m=10)[2] is None  # 16 m past: too far back
    assert lc.place(route, (10.0, 0.0), after_m=40)[2] is None  # before the turn
    assert lc.place(route, (45.0, -3.0), after_m=40)[2] is RoadOption.LEFT


class _OneLaneTown:
    """A straight lane along y = 0, 3.5 m wide, x in [0, 100] m."""

    def lane_at(self, xy):
        x, y = xy
        return LaneQuery(("a", "b", 0), x, y, 0.0, 3.5, abs(y) <= 1.75 and 0 <= x <= 100)


def test_lane_offset_is_the_unsigned_lateral_on_a_lane_and_none_off_it():
    town = _OneLaneTown()
    assert lc.lane_offset(town, (10.0, -0.66)) == pytest.approx(0.66)
    assert lc.lane_offset(town, (10.0, 1.75)) == pytest.approx(1.75)  # on the edge: on it
    assert lc.lane_offset(town, (10.0, 1.8)) is None
    assert lc.lane_offset(town, (101.0, 0.0)) is None  # past the lane's end


def test_cli_on_a_run_of_the_smoke_suite(tmp_path, capsys):
    from harness.world.towns import get_town
    from routes import load_suite

    spec = load_suite("smoke").routes[0]
    plan = get_town(spec.town).plan_route(spec.keypoints)
    x, y = plan.points[100]
    off = 5.0 * np.array([-np.sin(plan.yaw[100]), np.cos(plan.yaw[100])])  # 5 m to the left
    hit = Event(EventKind.COLLISION_LAYOUT, 3.0, (x + off[0], y + off[1], 0.75), VERGE_ID + 2,
                ActorKind.LAYOUT)
    other = Event(EventKind.COLLISION_VEHICLE, 4.0, (x, y, 0.75), 7, ActorKind.VEHICLE)
    rec = RouteResult(spec.route_id, 0, RouteStatus.AGENT_TIMED_OUT, (hit, other), 40.0,
                      plan.length_m, 50.0, 1.0, spec.town, "Clear", "Noon")
    write_run(tmp_path / "run", [rec], agent="a", suite="smoke", profile="lb1", repetitions=1,
              total_routes=1)
    assert lc.main([str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].endswith("1 layout contacts")
    row = out[1].split()
    assert row[:5] == ["route", spec.route_id, "rep", "0", "verge"]
    assert float(row[5]) == pytest.approx(5.0, abs=0.1)
    assert row[6:10] == ["m", "left", "of", "the"]  # 5 m to the left of travel
    q = get_town(spec.town).lane_at((x + off[0], y + off[1]))
    on = q is not None and q.on_lane
    assert out[1].endswith(f"on a lane, {abs(q.lateral):.2f} m off its centre" if on
                           else "off every lane")
    assert out[-1].startswith("all runs: 1 layout contacts")
    assert out[-1].endswith(f"ego centre on a lane {int(on)}, off every lane {int(not on)}; "
                            "right of the route 0, left 1")
    assert lc.main([str(tmp_path / "run"), "--kind", "vehicle"]) == 0  # the other event
    out = capsys.readouterr().out.splitlines()
    assert out[0].endswith("1 vehicle contacts") and out[1].split()[4] == "vehicle"
    assert float(out[1].split()[5]) == pytest.approx(0.0, abs=0.1)  # on the route's plan
    assert out[-1].startswith("all runs: 1 vehicle contacts")
    assert lc.main([str(tmp_path / "run"), "--kind", "pedestrian"]) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith("all runs: 0 pedestrian contacts")
    assert lc.main([str(tmp_path / "nothing")]) == 2
    assert "no results.json" in capsys.readouterr().err
