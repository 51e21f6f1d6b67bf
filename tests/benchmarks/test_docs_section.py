"""benchmarks/docs_section.py: a section is replaced in place, or appended once."""

import importlib.util
import pathlib

from metrics.records import RouteStatus

ROOT = pathlib.Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("docs_section",
                                               ROOT / "benchmarks" / "docs_section.py")
docs_section = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(docs_section)
B, E = "<!-- x:begin -->", "<!-- x:end -->"


def test_replaces_only_between_the_markers(tmp_path):
    out = tmp_path / "p.md"
    out.write_text(f"# P\n\nbefore\n{B}\nold\n{E}\nafter\n")
    docs_section.write_section(out, B, E, "X", "new")
    assert out.read_text() == f"# P\n\nbefore\n{B}\nnew\n{E}\nafter\n"
    assert not (tmp_path / "p.md.tmp").exists()


def test_appends_a_headed_section_when_missing(tmp_path):
    out = tmp_path / "p.md"
    out.write_text("# P\n")
    docs_section.write_section(out, B, E, "X", "body")
    assert out.read_text() == f"# P\n\n## X\n{B}\nbody\n{E}\n"
    docs_section.write_section(out, B, E, "X", "again")
    assert out.read_text().count(B) == 1 and "again" in out.read_text()


def test_creates_a_missing_file(tmp_path):
    out = tmp_path / "new.md"
    docs_section.write_section(out, B, E, "X", "body")
    assert out.read_text() == f"## X\n{B}\nbody\n{E}\n"


def test_command_line_quotes_the_script_and_its_arguments():
    line = docs_section.command_line("x.py", ["--a", "1"])
    assert line == "`.venv/bin/python benchmarks/x.py --a 1`"
    assert docs_section.command_line("x.py", []) == "`.venv/bin/python benchmarks/x.py`"


def test_record_end_names_the_cut_and_keeps_real_ends():
    crashed = RouteStatus.SIMULATION_CRASHED
    assert docs_section.record_end(crashed, 60.0, 60.0) == "cut at 60 game s"
    assert docs_section.record_end(crashed, 12.5, 60.0) == crashed.value  # before the cut
    blocked = RouteStatus.AGENT_BLOCKED
    assert docs_section.record_end(blocked, 60.0, 60.0) == blocked.value
