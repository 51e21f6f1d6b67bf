"""scripts/first_turn.py: records against the first turn of their route, by hand."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.world.layout import RoadOption
from metrics.io import write_run
from metrics.records import RouteResult, RouteStatus

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "first_turn.py"
_spec = importlib.util.spec_from_file_location("first_turn", _PATH)
ft = importlib.util.module_from_spec(_spec)
sys.modules["first_turn"] = ft  # its dataclass looks its module up
_spec.loader.exec_module(ft)

F, L, R, S = (int(RoadOption.LANEFOLLOW), int(RoadOption.LEFT), int(RoadOption.RIGHT),
              int(RoadOption.STRAIGHT))


def test_first_turn_is_the_first_run_of_left_or_right():
    s = np.arange(10.0) * 2.0  # 2 m spacing
    assert ft.first_turn(np.array([F, F, S, S, L, L, L, F, R, R]), s) == (8.0, 12.0)
    assert ft.first_turn(np.array([F, F, F, R, R, R, R, R, R, R]), s) == (6.0, 18.0)  # to the end
    assert ft.first_turn(np.array([F, S, F, F, F, F, F, F, F, F]), s) is None  # straight only


def test_spans_are_the_runs_of_true_such_as_junction_stretches():
    s = np.arange(8.0) * 5.0
    inside = np.array([1, 1, 0, 0, 1, 1, 1, 0], bool)
    assert ft.spans(inside, s) == ((0.0, 5.0), (20.0, 30.0))
    assert ft.spans(np.zeros(8, bool), s) == ()
    assert ft.spans(np.ones(3, bool), s[:3]) == ((0.0, 10.0),)


def test_distance_to_the_next_junction():
    row = lambda done: ft.Row("1", 0, "t", done, None, False, ((20.0, 30.0), (90.0, 95.0)))  # noqa: E731
    assert row(5.0).to_junction == 15.0
    assert row(20.0).to_junction == 0.0 and row(30.0).to_junction == 0.0  # inside it
    assert row(31.0).to_junction == 59.0
    assert row(96.0).to_junction is None


def test_scenarios_triggered_shortly_before_the_end():
    sc = (("lane_obstacle", 100.0), ("leading_brake", 150.0), ("lane_obstacle", 500.0))
    row = lambda done: ft.Row("1", 0, "t", done, None, False, (), sc)  # noqa: E731
    assert row(99.0).near_scenarios == ()  # not triggered yet
    assert row(100.0).near_scenarios == ("lane_obstacle",)
    assert row(240.0).near_scenarios == ("lane_obstacle", "leading_brake")
    assert row(241.0).near_scenarios == ("leading_brake",)  # 141 m past the first
    assert row(400.0).near_scenarios == ()


def test_where_a_record_ended():
    row = lambda done, turn=(100.0, 120.0): ft.Row("1", 0, "t", done, turn)  # noqa: E731
    assert row(99.9).where == "before"
    assert row(100.0).where == "inside" and row(119.9).where == "inside"
    assert row(120.0).where == "past"
    assert row(5.0, None).where == "no turn"


def test_report_counts_and_splits_the_short_ones():
    rows = [ft.Row("1", k, "town01", d, (300.0, 320.0)) for k, d in enumerate((290, 150, 50))]
    rows += [ft.Row("2", 0, "town02", 330.0, (300.0, 320.0)),
             ft.Row("3", 0, "town02", 800.0, None)]
    lines = ft.report("run", rows)
    assert lines[0] == "run: 5 records"
    assert lines[1] == ("  town01     3 records  completed    163 m  first turn at    300 m  "
                        "ended before it   3, inside it   0, past it   0, no turn   0")
    assert lines[2].endswith("first turn at    300 m  ended before it   0, inside it   0, "
                             "past it   1, no turn   1")
    assert lines[3] == ("  all      ended before the first turn 3 (short of it by under 20 m 1, "
                        "20-200 m 1, 200 m or more 1), inside it 0, past it 1 (by 10.0-10.0 m past "
                        "its end), on a route with no turn 1")
    assert lines[4].endswith("with a turn: 4 records, completed 205 m on average")
    assert lines[5].endswith("with no turn: 1 records, completed 800 m on average")
    assert lines[-1].endswith("before the end 5; by the kinds triggered there (a record may "
                              "count twice): none")
    assert lines[6].endswith("5 did not complete; from where they ended to the next junction: "
                             "inside one 0, under 20 m before one 0, 20-80 m 0, 80 m or more 0, "
                             "none 5")
    spans = ((0.0, 10.0), (60.0, 70.0), (400.0, 410.0))
    done = (5.0, 45.0, 20.0, 100.0, 500.0, 800.0)  # inside, 15, 40, 300 m before; none ahead
    rows = [ft.Row("1", k, "town01", d, None, False, spans) for k, d in enumerate(done)]
    rows.append(ft.Row("1", 9, "town01", 1000.0, None, True, spans))  # completed: not counted
    assert ft.report("run", rows)[-2].endswith(
        "6 did not complete; from where they ended to the next junction: inside one 1, under "
        "20 m before one 1, 20-80 m 1, 80 m or more 1, none 2")
    sc = (("lane_obstacle", 10.0), ("leading_brake", 30.0))
    rows = [ft.Row("1", k, "t", d, None, False, (), sc) for k, d in enumerate((5.0, 20.0, 40.0))]
    rows.append(ft.Row("1", 3, "t", 35.0, None, True, (), sc))  # completed: not counted
    assert ft.report("run", rows)[-1] == (
        "  all      of those, with no scenario triggered within 140 m before the end 1; by the "
        "kinds triggered there (a record may count twice): lane_obstacle 2, leading_brake 1")


def test_cli_on_a_run_of_the_smoke_suite(tmp_path, capsys):
    from agents.route_geometry import RouteGeometry
    from harness.world.towns import get_town
    from routes import load_suite

    spec = load_suite("smoke").routes[0]
    plan = get_town(spec.town).plan_route(spec.keypoints)
    turn = ft.first_turn(plan.commands, RouteGeometry.from_dense(plan).s)
    rc = 50.0
    rec = RouteResult(spec.route_id, 0, RouteStatus.AGENT_TIMED_OUT, (), rc, plan.length_m,
                      50.0, 1.0, spec.town, "Clear", "Noon")
    write_run(tmp_path / "run", [rec], agent="a", suite="smoke", profile="lb1", repetitions=1,
              total_routes=1)
    assert ft.main([str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].endswith("1 records")
    expected = ft.Row(spec.route_id, 0, spec.town, rc / 100 * plan.length_m, turn).where
    counts = {w: int(w == expected) for w in ("before", "inside", "past", "no turn")}
    assert out[1].split("completed")[1].split()[0] == f"{rc / 100 * plan.length_m:.0f}"
    assert out[1].endswith(f"ended before it {counts['before']:3d}, inside it "
                           f"{counts['inside']:3d}, past it {counts['past']:3d}, no turn "
                           f"{counts['no turn']:3d}")
    assert ft.main([str(tmp_path / "nothing")]) == 2
    assert "no results.json" in capsys.readouterr().err


@pytest.mark.parametrize("bad", [[], ["--nope"]])
def test_cli_usage_errors_exit_2(bad):
    with pytest.raises(SystemExit) as e:
        ft.main(bad)
    assert e.value.code == 2
