"""scripts/kernel_probe.py: digests are of the bytes, and one process gives the same twice."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "kernel_probe.py"
_spec = importlib.util.spec_from_file_location("kernel_probe", _PATH)
kp = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(kp)


def test_digest_sees_one_ulp_and_the_shape():
    a = np.linspace(0.0, 1.0, 12)
    b = a.copy()
    b[5] = np.nextafter(b[5], 2.0)  # one ulp
    assert kp.digest(a) == kp.digest(a.copy())
    assert kp.digest(a) != kp.digest(b)
    assert kp.digest(a) != kp.digest(a.reshape(3, 4))  # same bytes, other shape


def test_probe_names_every_output_and_repeats_in_one_process():
    first = kp.probe(vehicles=5, steps=2, points=500)
    assert {"world actors", "sensor lidar", "sensor rgb_front", "model ego plan",
            "model others' futures"} <= set(first)
    assert kp.probe(vehicles=5, steps=2, points=500) == first
