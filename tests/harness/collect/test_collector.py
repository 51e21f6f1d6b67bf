"""Collector pieces: the recorded rig, the frame rate, the stop label."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from harness.collect.collector import (
    HAZARD_STOP_M,
    _Recorder,
    recorded_sensors,
    ticks_per_frame,
)


def test_recorded_rig_pairs_each_camera_with_a_semantic_twin():
    specs = recorded_sensors()
    rgb = [s for s in specs if s["type"] == "sensor.camera.rgb"]
    sem = [s for s in specs if s["type"] == "sensor.camera.semantic_segmentation"]
    assert len(rgb) == len(sem) == 3
    pose = ("x", "y", "z", "roll", "pitch", "yaw", "width", "height", "fov")
    for a, b in zip(rgb, sem):
        assert [a[k] for k in pose] == [b[k] for k in pose]
        assert b["id"] == a["id"].replace("rgb", "sem")
    assert sum(s["type"] == "sensor.lidar.ray_cast" for s in specs) == 1


def test_ticks_per_frame():
    assert ticks_per_frame(4.0, 0.05) == 5 and ticks_per_frame(20.0, 0.05) == 1
    with pytest.raises(ValueError, match="does not divide"):
        ticks_per_frame(3.0, 0.05)
    with pytest.raises(ValueError):
        ticks_per_frame(40.0, 0.05)


@pytest.mark.parametrize("state, distance, label", [
    (0, 5.0, True),  # red, near
    (0, HAZARD_STOP_M + 0.1, False),  # red, too far
    (0, -0.4, False),  # red, already past the line
    (1, 5.0, False),  # yellow: only the expert's own reason labels it
    (2, 5.0, False),  # green
    (None, 3.0, False),  # stop sign: only the expert's own reason labels it
])
def test_hazard_stop_label(state, distance, label):
    assert _Recorder._hazard_stop(SimpleNamespace(state=state, distance=distance)) is label
    assert _Recorder._hazard_stop(None) is False
