"""routes.csv / summary.csv columns and CSV formula-injection neutralisation."""

import csv
import io

from metrics.aggregate import global_scores, repetition_stats
from metrics.io.csv import (
    ROUTE_COLUMNS,
    SUMMARY_COLUMNS,
    csv_text,
    route_row,
    safe_text,
    summary_row,
)
from metrics.scoring import score_result

KEYS = ("collisions_layout", "collisions_pedestrian", "collisions_vehicle",
        "min_speed_infractions", "outside_route_lanes", "red_light", "route_dev",
        "route_timeout", "scenario_timeouts", "stop_infraction", "vehicle_blocked",
        "yield_emergency_vehicle_infractions")
EXTRAS = ("mean_speed_mps", "time_stopped_s", "comfort_pct", "ade_m", "fde_m",
          "n_predictions", "scenario_count")


def test_route_columns_exact():
    assert ROUTE_COLUMNS == (
        "route_id", "repetition", "town", "weather", "daytime", "status", "ds", "rc", "is",
        "route_length_m", "km_driven", "duration_game_s", "duration_system_s", *KEYS, *EXTRAS)


def test_summary_columns_exact():
    per_km = tuple(f"{k}_per_km" for k in KEYS if k != "outside_route_lanes")
    assert SUMMARY_COLUMNS == (
        "agent", "suite", "profile", "repetitions", "routes", "records", "complete", "ds_mean",
        "ds_std", "rc_mean", "rc_std", "is_mean", "is_std", *per_km, "offroad_pct", *EXTRAS)


def test_rows_match_headers(lb1_case):
    s = score_result(lb1_case, "lb1")
    row = route_row(s)
    assert len(row) == len(ROUTE_COLUMNS)
    named = dict(zip(ROUTE_COLUMNS, row))
    assert named["collisions_vehicle"] == 2 and named["is"] == s.is_
    assert named["km_driven"] == 1.0
    srow = summary_row(agent="a", suite="s", profile="lb1", repetitions=1, routes=1,
                       records=1, scores=global_scores([s]), reps=repetition_stats([s]))
    assert len(srow) == len(SUMMARY_COLUMNS)
    assert dict(zip(SUMMARY_COLUMNS, csv_text([srow]).strip().split(",")))["complete"] == "1"


def test_formula_injection_neutralised():
    for bad in ("=1+1", "+cmd", "-2+3", "@SUM(A1)", "\tx"):
        assert safe_text(bad) == "'" + bad
    assert safe_text("Failed - Agent got blocked") == "Failed - Agent got blocked"
    text = csv_text([["=HYPERLINK(\"x\")", -1.5, 3, float("nan"), None]])
    cells = next(csv.reader(io.StringIO(text)))
    assert cells == ["'=HYPERLINK(\"x\")", "-1.5", "3", "", ""]  # numbers stay numbers
