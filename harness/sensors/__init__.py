"""harness/sensors."""
