"""harness/sensors: CARLA-style sensors rendered from a WorldState.

Public entry points: :class:`SensorRig` (``rig.render(state) -> {id: (frame, data)}``),
:func:`default_interactionnet_sensors`, :func:`privileged_view`; conventions in
``docs/sensors.md``.
"""

from harness.sensors.privileged import BEVConfig, PrivilegedView, privileged_view
from harness.sensors.rig import SensorRig
from harness.sensors.specs import (
    SensorSpec,
    SensorSpecError,
    SensorType,
    default_interactionnet_sensors,
    parse_sensor_specs,
)

__all__ = [
    "BEVConfig",
    "PrivilegedView",
    "SensorRig",
    "SensorSpec",
    "SensorSpecError",
    "SensorType",
    "default_interactionnet_sensors",
    "parse_sensor_specs",
    "privileged_view",
]
