"""scripts/results_matrix.py: the doc table goes between its markers, nowhere else."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

from harness.runner.kernels import kernel_fingerprint

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "results_matrix.py"
_spec = importlib.util.spec_from_file_location("results_matrix", _PATH)
rm = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rm)


def test_table_replaces_only_the_marked_block(tmp_path, monkeypatch):
    doc = tmp_path / "results.md"
    doc.write_text(f"# R\n\nintro\n\n{rm.BEGIN}\nold table\n{rm.END}\n\n## after\ntext\n")
    monkeypatch.setattr(rm, "DOC", doc)
    rm._write_doc("| Method | DS |\n|---|---|\n| expert | 99 |\n", ["- `ib-eval ...`: 12 s"],
                  "2026-12-01")
    text = doc.read_text()
    assert text.startswith("# R\n\nintro\n\n") and text.endswith(f"{rm.END}\n\n## after\ntext\n")
    assert "old table" not in text and "| expert | 99 |" in text and "`ib-eval ...`: 12 s" in text
    assert "(newest sitting: 2026-12-01);" in text  # the newest sitting's date, not today's
    rm._write_doc("| Method | DS |\n|---|---|\n| expert | 98 |\n", ["- second"], "2026-12-02")
    assert doc.read_text().count(rm.BEGIN) == 1 and "| expert | 99 |" not in doc.read_text()


def test_a_doc_without_markers_is_refused(tmp_path, monkeypatch):
    doc = tmp_path / "results.md"
    doc.write_text("# no markers\n")
    monkeypatch.setattr(rm, "DOC", doc)
    with pytest.raises(SystemExit, match="markers"):
        rm._write_doc("t", ["l"], "2026-12-01")
    assert doc.read_text() == "# no markers\n"


def test_commands_show_tools_by_name_and_paths_from_the_repository(monkeypatch, tmp_path):
    monkeypatch.setattr(rm, "BIN", tmp_path / "venv" / "bin")  # a venv outside the checkout
    assert rm._shown(str(tmp_path / "venv" / "bin" / "ib-eval")) == "ib-eval"
    assert rm._shown(str(rm.ROOT / "results" / "matrix" / "x")) == "results/matrix/x"
    assert rm._shown("--quiet") == "--quiet"


def _write(run_dir, n, total, agent="a"):
    from metrics.io import write_run
    from metrics.records import RouteResult, RouteStatus

    done = [RouteResult(str(i), 0, RouteStatus.COMPLETED, (), 100.0, 100.0, 1.0, 0.0, "town05",
                        "Clear", "Noon") for i in range(n)]
    write_run(run_dir, done, agent=agent, suite="s", profile="lb1", repetitions=1,
              total_routes=total)


def test_progress_counts_the_records_of_a_run(tmp_path):
    assert rm._progress(tmp_path / "none") == (0, 0)
    _write(tmp_path, 3, 5)
    assert rm._progress(tmp_path) == (3, 5) and not rm._finished(tmp_path)
    _write(tmp_path, 5, 5)
    assert rm._finished(tmp_path)


def test_a_run_over_several_sittings_sums_its_wall_time_and_names_each_code():
    first = {"run": "s/a", "command": "ib-eval --suite s", "code": "abc1234", "wall_s": 100.0,
             "records": 4, "total": 10}
    assert rm._summary([first]) == ("- `ib-eval --suite s`: 100 s (code abc1234); "
                                    "4 of 10 records so far, not in the table")
    second = {**first, "command": "ib-eval --suite s --resume", "code": "def5678",
              "wall_s": 150.4, "records": 10}
    assert rm._summary([first, second]) == (
        "- `ib-eval --suite s --resume`: 250 s in 2 sittings (code abc1234, def5678)")
    cut = {**second, "wall_s": None, "note": "machine shut down"}  # the timer died with it
    assert rm._summary([first, cut, second]) == (
        "- `ib-eval --suite s --resume`: over 250 s in 3 sittings (code abc1234, def5678; "
        "wall time of 1 sitting not recorded: machine shut down)")


def test_the_report_leaves_partial_runs_out_of_the_table(tmp_path, monkeypatch):
    matrix, doc = tmp_path / "results" / "matrix", tmp_path / "results.md"
    _write(matrix / "s" / "done", 2, 2, agent="done")
    _write(matrix / "s" / "half", 1, 2, agent="half")
    doc.write_text(f"# R\n{rm.BEGIN}\n{rm.END}\n")
    sittings = [{"run": f"s/{a}", "command": f"ib-eval --agent {a}", "code": "abc1234",
                 "wall_s": 9.0, "records": n, "total": 2} for a, n in (("done", 2), ("half", 1))]
    (matrix / "sittings.json").write_text(json.dumps(sittings))
    monkeypatch.setattr(rm, "MATRIX", matrix)
    monkeypatch.setattr(rm, "DOC", doc)
    monkeypatch.setattr(rm, "BOARD", tmp_path / "board" / "leaderboard.csv")
    assert rm.main(["--report-only"]) == 0
    board = (tmp_path / "board" / "leaderboard.csv").read_text()
    assert "done" in board and "half" not in board
    text = doc.read_text()
    assert "| done |" in text and "| half |" not in text
    assert "`ib-eval --agent half`: 9 s (code abc1234); 1 of 2 records so far" in text


def test_commit_names_the_code_and_flags_changes(tmp_path):
    assert rm._commit(tmp_path) == "unknown"  # not a git checkout

    def git(*args):
        subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args],
                       cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "r.json").write_text("{}\n")
    git("add", "a.py", "results/r.json")
    git("commit", "-q", "-m", "one")
    head = subprocess.run(["git", "rev-parse", "--short=7", "HEAD"], cwd=tmp_path,
                          capture_output=True, text=True).stdout.strip()
    assert rm._commit(tmp_path) == head
    (tmp_path / "new.txt").write_text("untracked files are not the code\n")
    assert rm._commit(tmp_path) == head
    (tmp_path / "results" / "r.json").write_text("{\"records\": 1}\n")  # the matrix's own
    assert rm._commit(tmp_path) == head
    (tmp_path / "a.py").write_text("x = 2\n")
    assert rm._commit(tmp_path) == head + "+changes"


def _fake_matrix(tmp_path, monkeypatch, body: str) -> tuple[Path, Path]:
    """A matrix in ``tmp_path`` whose ib-eval is ``body`` (after the imports, with ``out``
    the run directory); returns (matrix, doc)."""
    matrix, doc, bin_ = tmp_path / "results" / "matrix", tmp_path / "results.md", tmp_path / "b"
    bin_.mkdir()
    doc.write_text(f"# R\n{rm.BEGIN}\n{rm.END}\n")
    fake = bin_ / "ib-eval"
    fake.write_text(f"""#!{sys.executable}
import sys
sys.path.insert(0, {str(rm.ROOT)!r})
from pathlib import Path
from metrics.io import read_run, write_run
from metrics.records import RouteResult, RouteStatus
out = Path(sys.argv[sys.argv.index("--out") + 1])
""" + body)
    fake.chmod(0o755)
    (bin_ / "ib-report").symlink_to(rm.BIN / "ib-report")
    monkeypatch.setattr(rm, "BIN", bin_)
    monkeypatch.setattr(rm, "MATRIX", matrix)
    monkeypatch.setattr(rm, "DOC", doc)
    monkeypatch.setattr(rm, "BOARD", tmp_path / "board" / "leaderboard.csv")
    monkeypatch.setattr(rm, "_commit", lambda: "abc1234")
    return matrix, doc


def test_an_interrupted_run_is_logged_as_a_sitting_and_resumed_later(tmp_path, monkeypatch):
    # A stand-in ib-eval: one more record per call, of 2; exit 130 while any is missing.
    matrix, doc = _fake_matrix(tmp_path, monkeypatch, """
n = len(read_run(out)[0]) + 1 if (out / "results.json").exists() else 1
assert ("--resume" in sys.argv) == (n > 1)
done = [RouteResult(str(i), 0, RouteStatus.COMPLETED, (), 100.0, 100.0, 1.0, 0.0, "town05",
                    "Clear", "Noon") for i in range(n)]
write_run(out, done, agent="x", suite="s", profile="lb1", repetitions=1, total_routes=2)
sys.exit(0 if n == 2 else 130)
""")
    argv = ["--suites", "s", "--agents", "x", "--repetitions", "1"]
    assert rm.main(argv) == 130  # nothing finished: no table yet
    assert "| x |" not in doc.read_text()
    monkeypatch.setattr(rm, "_commit", lambda: "def5678")
    assert rm.main(argv) == 0
    log = json.loads((matrix / "sittings.json").read_text())
    assert [(x["exit"], x["kept"], x["records"], x["code"]) for x in log] == [
        (130, 0, 1, "abc1234"), (0, 1, 2, "def5678")]
    assert all(x["kernels"] == kernel_fingerprint() for x in log)  # the machine of each
    text = doc.read_text()
    assert "| x |" in text and "in 2 sittings (code abc1234, def5678)" in text
    assert "so far" not in text


def test_crashed_records_are_named_and_rerun_only_when_asked(tmp_path, monkeypatch):
    # A stand-in ib-eval: 2 records; the second crashed unless --rerun-crashed.
    matrix, doc = _fake_matrix(tmp_path, monkeypatch, """
crash = "--rerun-crashed" not in sys.argv
assert not crash or "--resume" in sys.argv or not (out / "results.json").exists()
done = [RouteResult(str(i), 0, RouteStatus.SIMULATION_CRASHED if crash and i else
                    RouteStatus.COMPLETED, (), 100.0, 100.0, 1.0, 0.0, "town05", "Clear",
                    "Noon") for i in range(2)]
write_run(out, done, agent="x", suite="s", profile="lb1", repetitions=1, total_routes=2)
""")
    argv = ["--suites", "s", "--agents", "x", "--repetitions", "1"]
    assert rm.main(argv) == 0
    note = "1 record(s) 'Failed - Simulation crashed' (counted as driven"
    assert note in doc.read_text()
    assert rm.main(argv) == 0  # a plain resume keeps the crash
    assert note in doc.read_text()
    assert rm.main(argv + ["--rerun-crashed"]) == 0
    log = json.loads((matrix / "sittings.json").read_text())
    assert [x["crashed"] for x in log] == [1, 1, 0]
    assert log[-1]["command"].endswith("--resume --rerun-crashed")
    assert "Simulation crashed" not in doc.read_text()
