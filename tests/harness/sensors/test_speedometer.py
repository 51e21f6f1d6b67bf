"""Speedometer (harness/sensors/speedometer.py)."""

from harness.sensors.speedometer import read_speed
from harness.sensors.synthetic import ego


def test_reads_forward_speed():
    assert read_speed(ego(speed=7.5)) == {"speed": 7.5}
    assert isinstance(read_speed(ego(speed=3))["speed"], float)
