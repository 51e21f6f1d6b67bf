"""benchmarks/kernel_modes.py: the table's medians, ratio and repeat check, a smoke run."""

import importlib.util
import pathlib
import sys

import pytest

from harness.runner.kernels import portable_problem

ROOT = pathlib.Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("kernel_modes",
                                               ROOT / "benchmarks" / "kernel_modes.py")
bench = importlib.util.module_from_spec(_spec)
sys.modules["kernel_modes"] = bench
_spec.loader.exec_module(bench)
NATIVE, PORTABLE = bench.MODES


def _round(system_s: float, step_s: float, records: list[str]) -> dict:
    return {"game_s": 100.0, "system_s": system_s, "step_s": step_s, "ends": [],
            "records": records}


def test_table_takes_medians_the_ratio_to_native_and_whether_records_repeat():
    rounds = {NATIVE: [_round(60.0, 0.010, ["a"]), _round(50.0, 0.012, ["a"]),
                       _round(90.0, 0.030, ["a"])],  # a slow outlier round
              PORTABLE: [_round(66.0, 0.015, ["b"]), _round(60.0, 0.014, ["c"]),
                         _round(63.0, 0.016, ["b"])]}
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in bench.table(rounds)[2:]]
    assert cells[0] == ["native", "600.0", "12.0", "1.00", "yes"]
    assert cells[1] == ["portable", "630.0", "15.0", "1.05", "NO"]


@pytest.mark.skipif(portable_problem() is not None, reason=str(portable_problem()))
def test_smoke_run_writes_its_section(tmp_path):
    out = tmp_path / "performance.md"
    out.write_text(f"# Performance\n\n## Kernel modes\n{bench.BEGIN}\nold\n{bench.END}\n")
    assert bench.main(["--suite", "smoke", "--routes", "0", "--agent", "expert", "--game-s",
                       "1", "--rounds", "1", "--out", str(out)]) == 0
    section = out.read_text().split(bench.BEGIN)[1].split(bench.END)[0]
    assert "old" not in section and "kernel_modes.py --suite smoke --routes 0" in section
    assert "| native |" in section and "| portable |" in section
    assert "cut at 1 game s" in section
