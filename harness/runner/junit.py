"""JUnit XML of a run (``--junit FILE``), so CI systems show each route as pass or fail.

One ``<testcase>`` per route record (``RouteScenario_<id>_rep<k>``, class
``<suite>.<town>``, time = wall time). A record fails when its status is a ``Failed``
status, or when it has an infraction of a kind named in ``--fail-on`` (comma-separated
infraction keys such as ``collisions_vehicle,red_light``, or ``all``). Its DS/RC/IS go to
``<system-out>``, as ScenarioRunner's ``--junit`` reports criteria there.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence

from metrics.io.atomic import atomic_write_text
from metrics.records import EventKind, RouteResult
from metrics.scoring import event_message, score_result


class FailOnError(ValueError):
    """A ``--fail-on`` list naming an unknown infraction kind (one-line message)."""


def parse_fail_on(text: str | None) -> frozenset[EventKind]:
    """The infraction kinds of a ``--fail-on`` value.

    Accepts the leaderboard keys (``collisions_vehicle``), the enum names
    (``COLLISION_VEHICLE``, any case) and ``all``; empty or None gives no kinds.

    Raises:
        FailOnError: an unknown kind; the message lists the valid keys.
    """
    kinds: set[EventKind] = set()
    for word in (w.strip() for w in (text or "").split(",")):
        if not word:
            continue
        if word.lower() == "all":
            kinds.update(EventKind)
            continue
        by_value = {k.value: k for k in EventKind}
        kind = by_value.get(word.lower()) or EventKind.__members__.get(word.upper())
        if kind is None:
            raise FailOnError(f"--fail-on: unknown infraction kind {word!r}; choose from: "
                              f"all, {', '.join(sorted(by_value))}")
        kinds.add(kind)
    return frozenset(kinds)


def _testcase(suite: ET.Element, r: RouteResult, suite_name: str, profile: str,
              fail_on: Iterable[EventKind]) -> bool:
    """Append the record's testcase; True when it failed."""
    case = ET.SubElement(suite, "testcase", name=r.record_name,
                         classname=f"{suite_name}.{r.town}", time=f"{r.duration_system_s:.3f}")
    scored = score_result(r, profile)
    fail_kinds = set(fail_on)
    bad = [e for e in r.events if e.kind in fail_kinds]
    failed = r.status.failed or bool(bad)
    if r.status.failed:
        detail = str(r.extras.get("failure", "")) if isinstance(r.extras, dict) else ""
        f = ET.SubElement(case, "failure", type="status", message=r.status.value)
        f.text = detail
    elif bad:
        kinds = ", ".join(sorted({e.kind.value for e in bad}))
        f = ET.SubElement(case, "failure", type="infraction",
                          message=f"{len(bad)} infraction(s) of a --fail-on kind: {kinds}")
        f.text = "\n".join(event_message(e, r) for e in bad)
    out = ET.SubElement(case, "system-out")
    out.text = (f"status={scored.status} DS={scored.ds:.3f} RC={scored.rc:.3f} "
                f"IS={scored.is_:.3f} weather={r.weather} daytime={r.daytime}")
    return failed


def junit_xml(results: Sequence[RouteResult], suite_name: str, profile: str,
              fail_on: Iterable[EventKind] = ()) -> str:
    """The JUnit XML document of ``results`` (records in the order given)."""
    root = ET.Element("testsuites", name="ib-eval")
    suite = ET.SubElement(root, "testsuite", name=suite_name)
    kinds = tuple(fail_on)
    failures = sum(_testcase(suite, r, suite_name, profile, kinds) for r in results)
    wall = sum(r.duration_system_s for r in results)
    for el in (root, suite):
        el.set("tests", str(len(results)))
        el.set("failures", str(failures))
        el.set("errors", "0")
        el.set("time", f"{wall:.3f}")
    suite.set("skipped", "0")
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


def write_junit(path: str | os.PathLike[str], results: Sequence[RouteResult],
                suite_name: str, profile: str, fail_on: Iterable[EventKind] = ()) -> None:
    """Write :func:`junit_xml` to ``path`` atomically."""
    atomic_write_text(path, junit_xml(results, suite_name, profile, fail_on))
