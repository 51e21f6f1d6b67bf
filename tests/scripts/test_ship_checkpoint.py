"""scripts/ship_checkpoint.py: the shipped model and its card, and the refusals."""

from __future__ import annotations

import hashlib
import importlib.util
import json
from pathlib import Path

from agents.interactionnet import checkpoint as ckpt
from agents.interactionnet.model import InteractionNet

from ..agents.interactionnet.conftest import TINY

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "ship_checkpoint.py"
_spec = importlib.util.spec_from_file_location("ship_checkpoint", _PATH)
ship = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(ship)


def _trained(path: Path) -> Path:
    model = InteractionNet(TINY).state_dict()
    ckpt.save(path, {"config": ckpt.config_to_dict(TINY), "model": model,
                     "optimizer": {"state": {}}, "manifest": {"counts": {"frames": 8}},
                     "history": [{"stage": "joint", "epoch": 1}], "stages_done": ["joint"]})
    return path


def test_ships_a_loadable_model_and_a_card(tmp_path):
    dest = tmp_path / "out" / "cpu.pt"
    assert ship.main([str(_trained(tmp_path / "m.pt")), "--dest", str(dest),
                      "--command", "ib-train ..."]) == 0
    model, data = ckpt.load_model(dest)
    assert "optimizer" not in data and data["stages_done"] == ["joint"]
    card = json.loads(dest.with_suffix(".json").read_text())
    assert card["sha256"] == hashlib.sha256(dest.read_bytes()).hexdigest()
    assert card["bytes"] == dest.stat().st_size and card["commands"] == ["ib-train ..."]
    assert card["manifest"]["counts"]["frames"] == 8 and card["config"]["name"] == TINY.name


def test_refuses_a_corrupt_file_and_leaves_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not torch")
    dest = tmp_path / "out" / "cpu.pt"
    assert ship.main([str(bad), "--dest", str(dest)]) == 2
    assert "corrupt" in capsys.readouterr().err and not dest.exists()
