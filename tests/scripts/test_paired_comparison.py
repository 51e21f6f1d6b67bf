"""scripts/paired_comparison.py: records pair on (route, repetition); hand-worked differences."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

from metrics.io import write_run
from metrics.records import Event, EventKind, RouteResult, RouteStatus

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "paired_comparison.py"
_spec = importlib.util.spec_from_file_location("paired_comparison", _PATH)
pc = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(pc)


def test_paired_differences_by_hand():
    base = {("0", 0): 10.0, ("0", 1): 20.0, ("1", 0): 30.0, ("9", 0): 99.0}
    other = {("0", 0): 14.0, ("0", 1): 20.0, ("1", 0): 28.0}  # diffs +4, 0, -2
    n, mean, se, w, t, lo = pc.paired(base, other)
    assert (n, w, t, lo) == (3, 1, 1, 1)
    assert mean == pytest.approx(2 / 3)
    # sample variance of (4, 0, -2) about 2/3 is (100 + 4 + 64) / 9 / 2 = 28 / 3
    assert se == pytest.approx(math.sqrt(28 / 3 / 3))
    assert pc.paired(base, {})[0] == 0


def _run(path: Path, agent: str, rc: dict[tuple[str, int], float]) -> None:
    records = [RouteResult(rid, k, RouteStatus.COMPLETED if v == 100 else
                           RouteStatus.AGENT_TIMED_OUT, (), v, 100.0, 10.0, 0.0, "town05",
                           "Clear", "Noon") for (rid, k), v in rc.items()]
    write_run(path, records, agent=agent, suite="s", profile="lb1", repetitions=2,
              total_routes=len(records))


def test_cli_reads_run_directories(tmp_path, capsys):
    _run(tmp_path / "a", "a", {("0", 0): 50.0, ("0", 1): 40.0})
    _run(tmp_path / "b", "b", {("0", 0): 100.0, ("0", 1): 30.0})
    assert pc.main([str(tmp_path), "--base", "a", "--metric", "rc"]) == 0
    row = capsys.readouterr().out.splitlines()[-1].split()
    # RC means over the 2 pairs: a (50 + 40) / 2, b (100 + 30) / 2; diffs +50, -10
    assert row[:5] == ["b", "2", "45.00", "65.00", "+20.00"] and row[-1] == "1/0/1"
    assert pc.main([str(tmp_path), "--base", "zz"]) == 2
    assert "no run directory 'zz'" in capsys.readouterr().err


def test_cli_says_so_when_a_run_shares_no_record(tmp_path, capsys):
    _run(tmp_path / "a", "a", {("0", 0): 50.0})
    _run(tmp_path / "b", "b", {("1", 0): 60.0})  # another route only: no pair
    assert pc.main([str(tmp_path), "--base", "a"]) == 0
    row = capsys.readouterr().out.splitlines()[-1]
    assert row.split()[:2] == ["b", "0"] and "no record in common with a" in row
    assert "nan" not in row


def test_largest_by_hand():
    base = {("0", 0): 10.0, ("0", 1): 20.0, ("1", 0): 30.0, ("1", 1): 5.0}
    other = {("0", 0): 14.0, ("0", 1): 20.0, ("1", 0): 28.0, ("1", 1): 15.0}  # +4, 0, -2, +10
    median, top, rest = pc.largest(base, other, 1)
    assert median == pytest.approx(2.0)  # (0 + 4) / 2
    assert top == [(("1", 1), 10.0)]
    assert rest == pytest.approx((4 + 0 - 2) / 3)
    assert pc.largest(base, other, 9)[2] != pc.largest(base, other, 9)[2]  # nothing left: NaN
    assert pc.largest(base, {}, 2)[1] == []


def test_cli_largest_row(tmp_path, capsys):
    _run(tmp_path / "a", "a", {("0", 0): 50.0, ("0", 1): 40.0, ("1", 0): 10.0})
    _run(tmp_path / "b", "b", {("0", 0): 100.0, ("0", 1): 30.0, ("1", 0): 10.0})
    assert pc.main([str(tmp_path), "--base", "a", "--metric", "rc", "--largest", "1"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert "median +0.00" in last and "route 0 rep 0 +50.00" in last
    assert "mean of the other 2: -5.00" in last


def test_paired_wins_for_less_is_better():
    base = {("0", 0): 3.0, ("0", 1): 0.0, ("1", 0): 1.0}
    other = {("0", 0): 1.0, ("0", 1): 0.0, ("1", 0): 2.0}  # -2, 0, +1: fewer is a win
    assert pc.paired(base, other, more_is_better=False)[3:] == (1, 1, 1)
    assert pc.paired(base, {("0", 0): 0.0}, more_is_better=False)[3:] == (1, 0, 0)
    assert pc.own_values(base, other, total=True) == (4.0, 3.0)
    assert pc.own_values(base, other, total=False) == pytest.approx((4 / 3, 1.0))


def _offlane_run(path: Path, agent: str, layout: dict[str, int], offlane_pct: dict[str, float]
                 ) -> None:
    """Records of route ids with ``layout`` layout hits and an off-lane share of RC 50 of 200 m."""
    records = []
    for rid in layout:
        events = [Event(EventKind.COLLISION_LAYOUT, float(i), (0.0, 0.0, 0.0))
                  for i in range(layout[rid])]
        if offlane_pct[rid]:
            events.append(Event(EventKind.OUTSIDE_ROUTE_LANES, 9.0, (0.0, 0.0, 0.0),
                                value=offlane_pct[rid]))
        records.append(RouteResult(rid, 0, RouteStatus.AGENT_TIMED_OUT, tuple(events), 50.0,
                                   200.0, 10.0, 0.0, "town04", "Clear", "Noon"))
    write_run(path, records, agent=agent, suite="s", profile="lb1", repetitions=1,
              total_routes=len(records))


def test_cli_sums_layout_hits_and_offlane_metres(tmp_path, capsys):
    _offlane_run(tmp_path / "a", "a", {"0": 3, "1": 0}, {"0": 40.0, "1": 0.0})
    _offlane_run(tmp_path / "b", "b", {"0": 1, "1": 1}, {"0": 10.0, "1": 0.0})
    assert pc.main([str(tmp_path), "--base", "a", "--metric", "collisions_layout"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "less is better" in out[0] and "base sum" in out[1]
    # a hit 3 + 0, b 1 + 1; diffs -2 and +1: one win (fewer), one loss
    assert out[-1].split() == ["b", "2", "3.00", "2.00", "-0.50", "1.50", "1/0/1"]
    assert pc.main([str(tmp_path), "--base", "a", "--metric", "offlane"]) == 0
    row = capsys.readouterr().out.splitlines()[-1].split()
    # 40 % and 10 % of the 100 m completed (RC 50 of 200 m): 40 m against 10 m
    assert row[:5] == ["b", "2", "40.00", "10.00", "-15.00"] and row[-1] == "1/1/0"


def test_spreads_by_hand():
    base = {("0", 0): 10.0, ("0", 1): 14.0, ("1", 0): 30.0, ("1", 1): 28.0, ("2", 1): 7.0}
    other = {("0", 0): 14.0, ("0", 1): 14.0, ("1", 0): 28.0}  # diffs +4, 0, -2
    assert pc.spread(base, other) == pytest.approx(math.sqrt(28 / 3))
    # base: rep 1 - rep 0 is +4 (route 0) and -2 (route 1); route 2 has no repetition 0
    n, sd = pc.repetition_spread(base)
    assert n == 2 and sd == pytest.approx(math.sqrt(18))  # ((4 - 1)^2 + (-2 - 1)^2) / 1
    assert pc.repetition_spread({("0", 0): 1.0})[0] == 0
    assert math.isnan(pc.repetition_spread({("0", 0): 1.0})[1])


def test_cli_spread_row(tmp_path, capsys):
    _run(tmp_path / "a", "a", {("0", 0): 50.0, ("0", 1): 40.0, ("1", 0): 10.0, ("1", 1): 30.0})
    _run(tmp_path / "b", "b", {("0", 0): 100.0, ("0", 1): 30.0, ("1", 0): 10.0})
    assert pc.main([str(tmp_path), "--base", "a", "--metric", "rc", "--spread"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    # diffs +50, -10, 0, mean 40/3: std sqrt((36.67^2 + 23.33^2 + 13.33^2) / 2) = 32.15
    # a's repetitions: -10 and +20, std 21.21; b's: -70 alone, no std (printed "-")
    assert "std of the differences 32.15" in last
    assert "a 21.21 (2)" in last and "b - (1)" in last and "nan" not in last


def test_join_reads_pieces_as_one_agent(tmp_path, capsys):
    piece, rest = "interactionnet-5hz", "interactionnet-5hz-rest"  # joined: 42 characters
    _run(tmp_path / "a", "a", {("0", 0): 50.0, ("1", 0): 40.0, ("2", 0): 10.0})
    _run(tmp_path / piece, "b", {("0", 0): 100.0})
    _run(tmp_path / rest, "b", {("1", 0): 30.0, ("2", 0): 10.0})
    assert pc.main([str(tmp_path), "--base", "a", "--metric", "rc", "--join",
                    f"{piece},{rest}"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = [r.split() for r in lines[2:]]
    # one row for the joined pieces: diffs +50, -10, 0 over 3 pairs
    assert [r[0] for r in rows] == [f"{piece}+{rest}"]
    assert rows[0][1:5] == ["3", "33.33", "46.67", "+13.33"] and rows[0][-1] == "1/1/1"
    # the columns stay aligned under the long name
    assert lines[1].index("pairs") + len("pairs") == lines[2].index(" 3 ") + 2


def test_join_refuses_overlaps_other_agents_and_unknown_names(tmp_path, capsys):
    _run(tmp_path / "a", "a", {("0", 0): 50.0})
    _run(tmp_path / "b", "b", {("0", 0): 100.0})
    _run(tmp_path / "b2", "b", {("0", 0): 90.0})  # the same record again
    _run(tmp_path / "c", "c", {("1", 0): 90.0})
    assert pc.main([str(tmp_path), "--base", "a", "--join", "b,b2"]) == 2
    assert "route 0 repetition 0 is in" in capsys.readouterr().err
    assert pc.main([str(tmp_path), "--base", "a", "--join", "b,c"]) == 2
    assert "join pieces of one run only" in capsys.readouterr().err
    assert pc.main([str(tmp_path), "--base", "a", "--join", "b,zz"]) == 2
    assert "no zz" in capsys.readouterr().err
    assert pc.main([str(tmp_path), "--base", "a", "--join", "b"]) == 2


def test_join_refuses_pieces_run_with_other_options(tmp_path, capsys):
    import json

    _run(tmp_path / "a", "a", {("0", 0): 50.0})
    _run(tmp_path / "b", "b", {("0", 0): 100.0})
    _run(tmp_path / "b2", "b", {("1", 0): 90.0})
    ident = {"seed_offset": 0, "step_timeout_s": 10.0, "agent_config_sha256": "aa"}
    (tmp_path / "b" / "ib-eval.json").write_text(json.dumps(ident))
    (tmp_path / "b2" / "ib-eval.json").write_text(json.dumps(ident | {"route_ids": ["1"]}))
    assert pc.main([str(tmp_path), "--base", "a", "--join", "b,b2"]) == 0  # route ids may differ
    capsys.readouterr()
    (tmp_path / "b2" / "ib-eval.json").write_text(json.dumps(ident | {"agent_config_sha256": "bb"}))
    assert pc.main([str(tmp_path), "--base", "a", "--join", "b,b2"]) == 2
    assert "other agent_config_sha256" in capsys.readouterr().err
    # an identity written before the hash: the config cannot be checked, so it is not refused
    (tmp_path / "b2" / "ib-eval.json").write_text(json.dumps({"seed_offset": 0}))
    assert pc.main([str(tmp_path), "--base", "a", "--join", "b,b2"]) == 0
    assert pc.main([str(tmp_path), "--base", "a", "--join", "b,b"]) == 2


def test_with_adds_a_run_directory_from_elsewhere(tmp_path, capsys):
    _run(tmp_path / "suite" / "a", "a", {("0", 0): 50.0, ("0", 1): 40.0})
    _run(tmp_path / "options" / "opt", "a", {("0", 0): 70.0})  # repetition 0 only
    assert pc.main([str(tmp_path / "suite"), "--base", "a", "--metric", "rc",
                    "--with", str(tmp_path / "options" / "opt")]) == 0
    row = capsys.readouterr().out.splitlines()[-1].split()
    assert row[:5] == ["opt", "1", "50.00", "70.00", "+20.00"] and row[-1] == "1/0/0"
    assert pc.main([str(tmp_path / "suite"), "--base", "a",
                    "--with", str(tmp_path / "options")]) == 2
    assert "has no results.json" in capsys.readouterr().err
    _run(tmp_path / "other" / "a", "a", {("0", 0): 1.0})
    assert pc.main([str(tmp_path / "suite"), "--base", "a",
                    "--with", str(tmp_path / "other" / "a")]) == 2
    assert "has the name of a run directory" in capsys.readouterr().err


def _kernel_run(path: Path, agent: str, rc: dict[tuple[str, int], float], cpus) -> None:
    """A run whose records name the CPU of each (None: a record written before the field)."""
    records = [RouteResult(rid, k, RouteStatus.AGENT_TIMED_OUT, (), v, 100.0, 10.0, 0.0,
                           "town05", "Clear", "Noon",
                           extras={} if cpu is None else {"kernels": {
                               "cpu": cpu, "machine": "x86_64", "simd": ["avx", "avx2"],
                               "numpy": "2.4.6", "torch": "2.13.0", "env": {}}})
               for ((rid, k), v), cpu in zip(rc.items(), cpus)]
    write_run(path, records, agent=agent, suite="s", profile="lb1", repetitions=1,
              total_routes=len(records))


def test_kernels_line_counts_pairs_not_known_to_share_kernels(tmp_path, capsys):
    rc = {("0", 0): 50.0, ("1", 0): 40.0, ("2", 0): 30.0}
    _kernel_run(tmp_path / "a", "a", rc, ["EPYC", "EPYC", None])
    _kernel_run(tmp_path / "b", "b", rc, ["EPYC", "Xeon", "EPYC"])
    _kernel_run(tmp_path / "c", "c", rc, ["EPYC", "EPYC", None])
    assert pc.main([str(tmp_path), "--base", "a"]) == 0
    out = capsys.readouterr().out.splitlines()
    # b: route 0 shares EPYC; route 1 is EPYC against Xeon; route 2's base names none
    i = next(n for n, line in enumerate(out) if line.startswith("b "))
    assert out[i + 1].startswith("    kernels: 2 of 3 pairs not known to share CPU kernels")
    assert "base: 1 x EPYC AVX2, numpy 2.4.6, torch 2.13.0; 1 x not named" in out[i + 1]
    assert "agent: 1 x EPYC AVX2, numpy 2.4.6, torch 2.13.0; 1 x Xeon AVX2," in out[i + 1]
    # c: its one unnamed pair is unnamed on both sides too, but not known to match
    j = next(n for n, line in enumerate(out) if line.startswith("c "))
    assert out[j + 1].startswith("    kernels: 1 of 3 pairs")
    assert pc.kernel_note({("0", 0): "x"}, {("0", 0): "x"}) is None  # all shared
    assert pc.kernel_note({("0", 0): ""}, {("0", 0): ""}) is None  # neither side names any


def test_kernels_line_compares_the_whole_fingerprint_not_its_short_name(tmp_path, capsys):
    rc = {("0", 0): 50.0}
    _kernel_run(tmp_path / "a", "a", rc, ["EPYC"])
    _kernel_run(tmp_path / "b", "b", rc, ["EPYC"])
    path = tmp_path / "b" / "results.json"  # same CPU and versions, one more vector flag
    data = json.loads(path.read_text())
    data["_ib"]["records"][0]["extras"]["kernels"]["simd"].append("avx512_bf16")
    path.write_text(json.dumps(data))
    assert pc.main([str(tmp_path), "--base", "a"]) == 0
    assert "kernels: 1 of 1 pairs not known to share" in capsys.readouterr().out


def test_each_run_directory_is_read_once_per_call_and_afresh_by_the_next(tmp_path, capsys,
                                                                          monkeypatch):
    import metrics.io

    _run(tmp_path / "a", "a", {("0", 0): 50.0})
    _run(tmp_path / "b", "b", {("0", 0): 60.0})
    reads: list[Path] = []
    real = metrics.io.read_run
    monkeypatch.setattr(metrics.io, "read_run", lambda d: reads.append(d) or real(d))
    assert pc.main([str(tmp_path), "--base", "a", "--metric", "rc"]) == 0
    assert sorted(p.name for p in reads) == ["a", "b"]  # scores and kernels share the read
    _run(tmp_path / "b", "b", {("0", 0): 70.0})  # the directory changes between calls
    assert pc.main([str(tmp_path), "--base", "a", "--metric", "rc"]) == 0
    assert capsys.readouterr().out.splitlines()[-1].split()[4] == "+20.00"
