"""JUnit XML: one case per record; failed on a Failed status or a --fail-on infraction."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from harness.runner.junit import FailOnError, junit_xml, parse_fail_on, write_junit
from metrics.records import ActorKind, Event, EventKind, RouteResult, RouteStatus


def _result(rid: str, status: RouteStatus, events=()) -> RouteResult:
    return RouteResult(rid, 0, status, tuple(events), 100.0 if not status.failed else 40.0,
                       200.0, 30.0, 1.5, "town03", "Wet", "Noon",
                       extras={"failure": "run_step raised at t=3.00 s"} if status.failed
                       else {})


CRASH = Event(EventKind.COLLISION_VEHICLE, 12.0, (1.0, 2.0, 0.0), 17, ActorKind.VEHICLE)
RED = Event(EventKind.RED_LIGHT, 20.0, (5.0, 6.0, 0.0), 3)
RESULTS = [
    _result("0", RouteStatus.COMPLETED),
    _result("1", RouteStatus.COMPLETED, [CRASH]),
    _result("2", RouteStatus.AGENT_CRASHED),
    _result("3", RouteStatus.COMPLETED, [RED]),
]


def _cases(xml: str) -> dict[str, ET.Element]:
    root = ET.fromstring(xml)
    return {c.get("name"): c for c in root.iter("testcase")}


def test_one_case_per_record_and_status_failures():
    xml = junit_xml(RESULTS, "smoke", "lb1")
    root = ET.fromstring(xml)
    suite = root.find("testsuite")
    assert suite.get("tests") == "4" and suite.get("failures") == "1"
    cases = _cases(xml)
    assert list(cases) == [f"RouteScenario_{i}_rep0" for i in range(4)]
    assert cases["RouteScenario_0_rep0"].get("classname") == "smoke.town03"
    failure = cases["RouteScenario_2_rep0"].find("failure")
    assert failure.get("message") == "Failed - Agent crashed"
    assert "run_step raised" in failure.text
    assert cases["RouteScenario_1_rep0"].find("failure") is None
    assert "DS=60.000" in cases["RouteScenario_1_rep0"].find("system-out").text  # 100 x 0.6


def test_fail_on_kinds_fail_records_with_those_infractions(tmp_path):
    kinds = parse_fail_on("collisions_vehicle")
    path = tmp_path / "j.xml"
    write_junit(path, RESULTS, "smoke", "lb1", kinds)
    cases = _cases(path.read_text())
    failure = cases["RouteScenario_1_rep0"].find("failure")
    assert failure.get("type") == "infraction"
    assert "collisions_vehicle" in failure.get("message")
    assert "(x=1.0, y=2.0, z=0.0)" in failure.text
    assert cases["RouteScenario_3_rep0"].find("failure") is None  # red light not named
    root = ET.fromstring(path.read_text())
    assert root.get("failures") == "2"


def test_parse_fail_on():
    assert parse_fail_on(None) == frozenset()
    assert parse_fail_on("red_light, COLLISION_PEDESTRIAN") == {
        EventKind.RED_LIGHT, EventKind.COLLISION_PEDESTRIAN}
    assert parse_fail_on("all") == frozenset(EventKind)
    with pytest.raises(FailOnError, match="unknown infraction kind 'speeding'.*red_light"):
        parse_fail_on("speeding")
