"""Smoke run of benchmarks/world_step.py (--quick) into a temporary performance file."""

import importlib.util
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("world_step", ROOT / "benchmarks" / "world_step.py")
world_step = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(world_step)


def test_quick_run_rewrites_only_its_section(tmp_path):
    out = tmp_path / "performance.md"
    out.write_text("# Performance\n\n## World step\n<!-- world_step:begin -->\nold\n"
                   "<!-- world_step:end -->\n\n## Sensors\n<!-- sensors:begin -->\nkeep me\n"
                   "<!-- sensors:end -->\n")
    assert world_step.main(["--quick", "--out", str(out)]) == 0
    text = out.read_text()
    section = text.split(world_step.BEGIN)[1].split(world_step.END)[0]
    assert "old" not in section and "python benchmarks/world_step.py --quick" in section
    assert "| 25 (25 present) |" in section and "| town03 |" in section
    assert "<!-- sensors:begin -->\nkeep me\n<!-- sensors:end -->" in text
    assert text.count(world_step.BEGIN) == 1


def test_section_is_appended_when_missing(tmp_path):
    out = tmp_path / "p.md"
    out.write_text("# Performance\n")
    world_step.write_section(out, "body")
    assert out.read_text() == ("# Performance\n\n## World step\n<!-- world_step:begin -->\nbody\n"
                               "<!-- world_step:end -->\n")
