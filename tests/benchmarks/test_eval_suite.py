"""benchmarks/eval_suite.py: runs ib-eval and reports its wall time and game/wall ratio."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_eval_benchmark_prints_ratio_without_touching_the_docs(capsys):
    spec = importlib.util.spec_from_file_location("eval_suite", ROOT / "benchmarks" /
                                                  "eval_suite.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    before = (ROOT / "docs" / "performance.md").read_text()
    agent = f"{ROOT}/tests/harness/runner/fault_agents.py:Straight"
    assert mod.main(["--suite", "smoke", "--route-ids", "0", "--agent", agent, "--workers",
                     "1", "--no-doc"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert "--suite smoke" in line and "1 records" in line and "game/wall" in line
    ratio = float(line.rsplit("game/wall", 1)[1])
    assert ratio > 0
    assert (ROOT / "docs" / "performance.md").read_text() == before
