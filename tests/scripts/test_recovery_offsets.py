"""scripts/recovery_offsets.py: offsets from the route on analytic routes, and a collection."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from agents.route_geometry import RouteGeometry

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "recovery_offsets.py"
_spec = importlib.util.spec_from_file_location("recovery_offsets", _PATH)
ro = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = ro
_spec.loader.exec_module(ro)


def _geo(points):
    pts = np.asarray(points, float)
    yaw = np.arctan2(*np.diff(pts, axis=0).T[::-1])
    return RouteGeometry.from_dense(SimpleNamespace(points=pts, yaw=np.r_[yaw, yaw[-1]],
                                                    commands=np.zeros(len(pts), int)))


def test_offsets_on_a_straight_route_are_the_y_coordinate():
    geo = _geo([[x, 0.0] for x in range(0, 101)])
    xy = np.array([[5.0, 1.5], [10.0, -0.4], [20.0, 0.0]])
    lat, head = ro.route_offsets(geo, xy, np.array([0.1, -0.2, 0.0]), window_m=30.0)
    np.testing.assert_allclose(lat, [1.5, -0.4, 0.0], atol=1e-9)  # left of travel > 0
    np.testing.assert_allclose(head, [0.1, -0.2, 0.0], atol=1e-9)


def test_a_route_that_comes_back_is_not_confused():
    # Out along y = 0 and back along y = 4. After a first frame near the start (projected
    # onto the whole route), frames 3 m left of the way out are 1 m from the way back, but
    # are measured on the way out.
    out = [[x, 0.0] for x in range(0, 51)]
    back = [[x, 4.0] for x in range(50, -1, -1)]
    geo = _geo(out + [[50.0, 2.0]] + back)
    xy = np.array([[1.0, 0.5], [10.0, 3.0], [12.0, 3.0], [14.0, 3.0]])
    lat, _ = ro.route_offsets(geo, xy, np.zeros(4), window_m=10.0)
    np.testing.assert_allclose(lat, [0.5, 3.0, 3.0, 3.0], atol=1e-9)


def test_summary_and_table():
    r = ro.summary(np.array([0.0, 0.2, -0.7, 1.5]), np.radians([0.0, 1.0, -2.0, 4.0]))
    assert r["frames"] == 4 and r["over05"] == pytest.approx(0.5) and r["over1"] == 0.25
    assert r["off50"] == pytest.approx(0.45) and r["head50"] == pytest.approx(1.5)
    lines = ro.table({"d": r, "empty": ro.summary(np.zeros(0), np.zeros(0))})
    assert lines[2].startswith("| d | 4 | 0.45 / ") and "50.0 % | 25.0 % |" in lines[2]
    assert lines[3] == "| empty | 0 | | | | |"


def test_not_a_collection_is_exit_2(tmp_path, capsys):
    assert ro.main(["--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not an ib-collect directory" in err[0]


def test_a_collection_with_twins_gets_a_row_for_each_kind(tmp_path, capsys):
    from harness.collect.cli import main as collect

    out = tmp_path / "aug"
    with pytest.raises(SystemExit) as e:
        collect(["--suite", "smoke", "--route-ids", "0", "--out", str(out), "--horizon", "4",
                 "--max-frames", "24", "--augment", "--quiet"])
    assert e.value.code == 0
    capsys.readouterr()
    assert ro.main(["--data", str(out)]) == 0
    rows = capsys.readouterr().out.strip().splitlines()[2:]
    assert [r.split("|")[1].strip() for r in rows] == [str(out), f"{out} (recorded)",
                                                      f"{out} (twins)"]
    recorded, twins = (ro.measure(out, 30.0)[k] for k in ("recorded", "twins"))
    assert recorded["over05"] == 0.0 and twins["over05"] > 0.9  # shifts are 0.5-2 m
