"""scripts/results_matrix.py: the doc table goes between its markers, nowhere else."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "results_matrix.py"
_spec = importlib.util.spec_from_file_location("results_matrix", _PATH)
rm = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rm)


def test_table_replaces_only_the_marked_block(tmp_path, monkeypatch):
    doc = tmp_path / "results.md"
    doc.write_text(f"# R\n\nintro\n\n{rm.BEGIN}\nold table\n{rm.END}\n\n## after\ntext\n")
    monkeypatch.setattr(rm, "DOC", doc)
    rm._write_doc("| Method | DS |\n|---|---|\n| expert | 99 |\n", ["- `ib-eval ...`: 12 s"])
    text = doc.read_text()
    assert text.startswith("# R\n\nintro\n\n") and text.endswith(f"{rm.END}\n\n## after\ntext\n")
    assert "old table" not in text and "| expert | 99 |" in text and "`ib-eval ...`: 12 s" in text
    rm._write_doc("| Method | DS |\n|---|---|\n| expert | 98 |\n", ["- second"])
    assert doc.read_text().count(rm.BEGIN) == 1 and "| expert | 99 |" not in doc.read_text()


def test_a_doc_without_markers_is_refused(tmp_path, monkeypatch):
    doc = tmp_path / "results.md"
    doc.write_text("# no markers\n")
    monkeypatch.setattr(rm, "DOC", doc)
    with pytest.raises(SystemExit, match="markers"):
        rm._write_doc("t", ["l"])
    assert doc.read_text() == "# no markers\n"


def test_commands_show_tools_by_name_and_paths_from_the_repository(monkeypatch, tmp_path):
    monkeypatch.setattr(rm, "BIN", tmp_path / "venv" / "bin")  # a venv outside the checkout
    assert rm._shown(str(tmp_path / "venv" / "bin" / "ib-eval")) == "ib-eval"
    assert rm._shown(str(rm.ROOT / "results" / "matrix" / "x")) == "results/matrix/x"
    assert rm._shown("--quiet") == "--quiet"


def test_kept_counts_the_records_of_a_run(tmp_path):
    from metrics.io import write_run
    from metrics.records import RouteResult, RouteStatus

    assert rm._kept(tmp_path / "none") == 0
    done = [RouteResult(str(i), 0, RouteStatus.COMPLETED, (), 100.0, 100.0, 1.0, 0.0, "town05",
                        "Clear", "Noon") for i in range(3)]
    write_run(tmp_path, done, agent="a", suite="s", profile="lb1", repetitions=1,
              total_routes=5)
    assert rm._kept(tmp_path) == 3


def test_commit_names_the_code_and_flags_changes(tmp_path):
    import subprocess

    assert rm._commit(tmp_path) == "unknown"  # not a git checkout

    def git(*args):
        subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args],
                       cwd=tmp_path, check=True, capture_output=True)

    git("init", "-q")
    (tmp_path / "a.py").write_text("x = 1\n")
    git("add", "a.py")
    git("commit", "-q", "-m", "one")
    head = subprocess.run(["git", "rev-parse", "--short=7", "HEAD"], cwd=tmp_path,
                          capture_output=True, text=True).stdout.strip()
    assert rm._commit(tmp_path) == head
    (tmp_path / "new.txt").write_text("untracked files are not the code\n")
    assert rm._commit(tmp_path) == head
    (tmp_path / "a.py").write_text("x = 2\n")
    assert rm._commit(tmp_path) == head + "+changes"
