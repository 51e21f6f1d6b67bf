"""scripts/compare_records.py: same records but for wall times and kernels; a differing one."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

from metrics.io import write_run
from metrics.records import RouteResult, RouteStatus

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "compare_records.py"
_spec = importlib.util.spec_from_file_location("compare_records", _PATH)
cr = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(cr)


def _record(rid: str, rc: float, system_s: float, cpu: str) -> RouteResult:
    return RouteResult(rid, 0, RouteStatus.AGENT_TIMED_OUT, (), rc, 100.0, 10.0, system_s,
                       "town05", "Clear", "Noon",
                       extras={"wall_agent_step_s": {"mean": system_s}, "kernels": {"cpu": cpu}})


def _write(path: Path, records: list[RouteResult]) -> str:
    write_run(path, records, agent="a", suite="s", profile="lb1", repetitions=1,
              total_routes=len(records))
    return str(path)


def test_wall_times_and_kernels_do_not_count_a_route_completion_does(tmp_path, capsys):
    a = _write(tmp_path / "a", [_record("0", 50.0, 1.0, "EPYC"), _record("1", 20.0, 1.0, "EPYC")])
    same = _write(tmp_path / "b", [_record("0", 50.0, 9.0, "Xeon"), _record("1", 20.0, 3.0, "")])
    assert cr.main([a, same]) == 0
    assert "2 records in common, 2 the same" in capsys.readouterr().out
    other = _record("1", 20.0 + 1e-12, 1.0, "EPYC")  # the last digits of one field
    differ = _write(tmp_path / "c", [_record("0", 50.0, 1.0, "EPYC"), other])
    assert cr.main([a, differ]) == 1
    out = capsys.readouterr().out
    assert "2 records in common, 1 the same" in out
    assert "route 1 rep 0: route_completion differ" in out


def test_unreadable_directory_is_one_line_and_exit_2(tmp_path, capsys):
    a = _write(tmp_path / "a", [_record("0", 50.0, 1.0, "EPYC")])
    assert cr.main([a, str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("compare_records: ") and err.count("\n") == 1
    assert cr.main([a]) == 2


def test_comparable_drops_only_the_wall_and_kernel_fields():
    r = _record("0", 50.0, 1.0, "EPYC")
    r = dataclasses.replace(r, extras={**r.extras, "summary": {"ade_m": 1.0}})
    c = cr.comparable(r)
    assert "duration_system_s" not in c and c["extras"] == {"summary": {"ade_m": 1.0}}
