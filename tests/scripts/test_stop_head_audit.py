"""scripts/stop_head_audit.py: the frame groups, and the lamp's width against the pinhole."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "stop_head_audit.py"
_spec = importlib.util.spec_from_file_location("stop_head_audit", _PATH)
sha = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(sha)


@pytest.mark.parametrize("kind, state, distance, speed, group", [
    (0, -1, math.inf, 0.0, "none, standing"),
    (1, 0, 3.7, 0.0, "light red, near, standing"),
    (1, 2, 3.7, 4.0, "light green, near, moving"),
    (1, 0, 15.5, 0.2, "light red, far, standing"),
    (1, 0, -0.5, 3.0, "light red, far, moving"),  # past the line
    (2, -1, 2.0, 0.0, "stop sign, near, standing"),
])
def test_hazard_group(kind, state, distance, speed, group):
    assert sha.hazard_group(kind, state, distance, speed) == group


def test_lamp_width_is_the_pinhole_width():
    rows = sha.lamp_pixels({"a": (64, 90.0), "b": (320, 90.0)}, towns=("town01",))
    distances = [float(v) for v in rows[0].strip("| ").split(" | ")[1:]]
    assert all(15.0 < d < 50.0 for d in distances)  # far side of a junction
    for row, width in zip(rows[1:], (64, 320)):
        px = [float(v) for v in row.strip("| ").split(" | ")[1:]]
        focal = width / 2.0  # tan(45 deg) = 1
        assert px == pytest.approx([sha.LAMP_M * focal / d for d in distances], abs=0.006)


def test_main_tables_every_frame_of_a_collection(tmp_path, capsys):
    from dataclasses import replace

    import torch

    from agents.interactionnet import checkpoint as ckpt
    from agents.interactionnet.config import CPU
    from agents.interactionnet.model import InteractionNet
    from harness.collect.synthetic import write_random_collection

    frames = write_random_collection(tmp_path / "data", (3, 2))
    tiny = replace(CPU, name="tiny", image_hw=(16, 24), x_range=(-8.0, 24.0),
                   y_range=(-16.0, 16.0), crop_pixels=12, crop_size_m=24.0, crop_rear_m=3.0,
                   num_waypoints=8, embed_dim=64, max_others=4)
    torch.manual_seed(0)
    path = tmp_path / "tiny.pt"
    ckpt.save(path, {"config": ckpt.config_to_dict(tiny),
                     "model": InteractionNet(tiny).state_dict()})
    assert sha.main(["--data", str(tmp_path / "data"), "--checkpoint", str(path),
                     "--every", "1", "--batch", "2"]) == 0
    out = capsys.readouterr().out
    assert f"{len(frames)} frames (every 1)" in out
    groups = [sha.hazard_group(f.hazard_kind, f.hazard_state, f.hazard_distance, f.speed)
              for f in frames]
    table = [line.split(" | ") for line in out.splitlines() if line.startswith("| ")
             and line.split(" | ")[1].isdigit()]
    counts = {row[0].lstrip("| "): int(row[1]) for row in table}
    assert counts == {g: groups.count(g) for g in set(groups)}
    assert "lamp width in the model's input (24 px, 120 deg)" in out
