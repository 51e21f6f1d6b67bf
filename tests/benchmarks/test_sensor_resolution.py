"""Smoke run of benchmarks/sensor_resolution.py into a temporary performance file."""

import argparse
import importlib.util
import pathlib
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
_spec = importlib.util.spec_from_file_location(
    "sensor_resolution", ROOT / "benchmarks" / "sensor_resolution.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def test_one_round_writes_only_its_section(tmp_path, capsys):
    out = tmp_path / "performance.md"
    out.write_text("# Performance\n\n## Sensors\n<!-- sensors:begin -->\nkeep me\n"
                   "<!-- sensors:end -->\n\n## Sensor resolution\n"
                   f"{bench.BEGIN}\nold\n{bench.END}\n")
    argv = ["--rounds", "1", "--vehicles", "10", "--camera-sizes", "64x32", "32x16",
            "--lidar-rates", "60000", "30000", "--out", str(out)]
    assert bench.main(argv) == 0
    text = out.read_text()
    section = text.split(bench.BEGIN)[1].split(bench.END)[0]
    assert "old" not in section
    assert "benchmarks/sensor_resolution.py --rounds 1 --vehicles 10" in section
    # the first variant is the base: ratio 1 and no move of the model's input
    assert "| 64 x 32 |" in section and "| 1.00 | 0.00 |" in section
    assert "| 32 x 16 |" in section and "| 60000 |" in section and "| 30000 |" in section
    assert "<!-- sensors:begin -->\nkeep me\n<!-- sensors:end -->" in text
    assert text.count(bench.BEGIN) == 1
    assert "| 32 x 16 |" in capsys.readouterr().out


def test_returns_on_grid_count_the_cpu_bev_extent():
    # cpu grid: x in [-10, 54), y in [-32, 32)
    pts = np.array([[0, 0, 0, 1], [-10, -32, 0, 1], [54, 0, 0, 1], [0, 32, 0, 1],
                    [53.9, 31.9, 0, 1], [-10.1, 0, 0, 1]], np.float32)
    assert bench.on_grid(pts) == 3


def test_model_view_is_the_agents_64_by_48_area_resize():
    img = np.zeros((160, 320, 3), np.uint8)
    img[:, :160] = 200  # left half bright
    v = bench.model_view(img)
    assert v.shape == (48, 64, 3) and v.dtype == np.float32
    assert np.all(v[:, :32] == 200) and np.all(v[:, 32:] == 0)


def test_bad_camera_size_is_one_clear_error():
    with pytest.raises(argparse.ArgumentTypeError, match="not WIDTHxHEIGHT"):
        bench._size("320by160")
    with pytest.raises(argparse.ArgumentTypeError, match="below 8 x 8"):
        bench._size("4x4")
    assert bench._size("320x160") == (320, 160)
