"""scripts/light_audit.py: approaches as runs of positive frames, and main() end to end."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from agents.interactionnet.light import LightClassifier, save_light
from harness.collect.synthetic import write_random_collection

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "light_audit.py"
_spec = importlib.util.spec_from_file_location("light_audit", _PATH)
la = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(la)


def test_approaches_split_on_gaps_and_routes():
    routes = ["a", "a", "a", "a", "b", "b", "b", "c"]
    label = np.array([1, 1, 0, 1, 1, np.nan, 1, 0], np.float32)
    assert la.approaches(routes, label) == [("a", 0, 1), ("a", 3, 3), ("b", 4, 4), ("b", 6, 6)]
    assert la.approaches(["a", "b"], np.array([1, 1], np.float32)) == [("a", 0, 0), ("b", 1, 1)]


def test_main_prints_the_tables_and_refuses_a_collection_without_telephoto(tmp_path, capsys):
    data = tmp_path / "tel"
    write_random_collection(data, frames_per_route=(3,), telephoto=True)
    save_light(tmp_path / "light.pt", LightClassifier().eval(), {})
    assert la.main(["--data", str(data), "--checkpoint", str(tmp_path / "light.pt")]) == 0
    out = capsys.readouterr().out
    assert f"{data}: 3 frames, light.pt, threshold 0.5" in out
    assert "| route | town, weather, daytime |" in out and "approaches have a frame" in out
    plain = tmp_path / "plain"
    write_random_collection(plain, frames_per_route=(2,))
    assert la.main(["--data", str(plain), "--checkpoint", str(tmp_path / "light.pt")]) == 2
    assert "ib-collect --telephoto" in capsys.readouterr().err
