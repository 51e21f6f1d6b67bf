"""The collision-aware controller's parameters (:class:`ControllerConfig`) and the two ways
to replace its fields: ``FIELD=VALUE`` strings (the probes' ``--set``) and a JSON object (the
agent config's ``controller`` key)."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass

from agents.controllers import LAV_SPEED, LAV_TURN, PIDGains


@dataclass(frozen=True)
class ControllerConfig:
    """Controller parameters (sources in brackets).

    Attributes:
        turn / speed: PID gains [LAV v2].
        waypoint_hz: rate of the plan's waypoints [LAV: 4 Hz].
        aim_index: per-command fallback preview waypoint, 0-based [LAV ``aim_point``].
        curvature_window: (first, last) 0-based waypoint indices searched for the maximum
            curvature [ours: 0.5 s to 2.5 s ahead at 4 Hz].
        min_curvature: below this (1/m) the plan counts as straight [ours: 50 m radius].
        min_step: plans whose steps are shorter (m) get the fallback aim [ours].
        speed_ratio: per-command scale of the desired speed [LAV].
        brake_speed: a desired speed below this (m/s) brakes [LAV: 0.2 m/step at 4 Hz].
        clip_delta: the speed error is clipped to [0, clip_delta] m/s [LAV].
        max_throttle: throttle cap [LAV].
        max_speed: no throttle above this, m/s [LAV: 35 km/h].
        stop_threshold: stop-head probability that forces a stop [ours: "high confidence"].
        ego_size: ego box length, width (m) [CARLA Lincoln MKZ, approximate].
        margin_moving / margin_static: box inflation per side (m) for moving / static others
            [ours; LAV's point thresholds are 2.5 m / 1.0 m].
        static_speed: mean speed (m/s) below which a prediction is static [LAV brake_speed].
        behind_skip: others starting more than this far behind the ego are ignored (m) [LAV].
        collision_steps: only the first N waypoints of the plan and the predictions are
            checked against each other (N / waypoint_hz seconds ahead) [ours].
        check_pedestrians: also stop for detected pedestrians, as static boxes inflated by
            ``margin_pedestrian`` (m), in the planned path [ours: the paper forecasts vehicles
            only, and a single frame gives no pedestrian velocity].
        approach_decel: 0 (default): a predicted vehicle collision anywhere in the checked
            horizon forces a stop [paper, LAV]. Above 0 (m/s^2): it caps the desired speed at
            ``sqrt(2 approach_decel room)`` instead, ``room`` being the path length to the
            last waypoint before the hit less ``approach_buffer``; the ego brakes when the
            cap is below ``brake_speed`` or its speed exceeds the cap by more than
            ``approach_tolerance`` (m/s) [ours: so that it closes up to a queue].
        approach_buffer: m kept free before the last clear waypoint [ours].
        approach_tolerance: m/s over the cap before it brakes [ours].
        point_check: False (default): the oriented-box check above [ours; the issue asks for
            boxes as the better check]. True: LAV's time-aligned point check instead, a hit
            where a prediction's point at step t lies within ``point_static_m`` (static
            others) or ``point_moving_m`` (moving) of the plan's point at step t [LAV v2
            ``plan_collide``: 1.0 m and 2.5 m]. The skip, the horizon and the approach rule
            apply as with boxes.
        point_static_m / point_moving_m: the point check's radii (m) [LAV].
        preview_m: 0 (default): the preview point is the waypoint of maximum curvature
            [paper]. Above 0 (m): it is the plan's point that far along the plan's path from
            the ego (the last waypoint if the plan is shorter), as pure pursuit aims [ours:
            a plan that runs straight to a sharp corner has its maximum curvature at the
            corner, which lies straight ahead, so the paper's rule steers straight at it].
        stuck_ticks: 0 (default): off. Above 0: LAV's stuck rule; after that many ticks in a
            row below ``stuck_speed`` (m/s) the next ``force_ticks`` ticks drive with a
            throttle of at least ``force_throttle`` and no brake, whatever the stop rules
            say [LAV v2 ``run_step``: 600 ticks at 20 Hz (30 s) below 0.1 m/s, then 20
            ticks at 0.4; an option here, measured on held-out routes].
        stuck_speed / force_ticks / force_throttle: the stuck rule's numbers [LAV].
    """

    turn: PIDGains = LAV_TURN
    speed: PIDGains = LAV_SPEED
    waypoint_hz: float = 4.0
    aim_index: tuple[int, ...] = (4, 4, 4, 3, 6, 6)
    curvature_window: tuple[int, int] = (1, 9)
    min_curvature: float = 0.02
    min_step: float = 0.1
    speed_ratio: tuple[float, ...] = (0.8, 0.8, 0.8, 0.6, 0.8, 0.8)
    brake_speed: float = 0.8
    clip_delta: float = 0.25
    max_throttle: float = 0.8
    max_speed: float = 35.0 / 3.6
    stop_threshold: float = 0.5
    ego_size: tuple[float, float] = (4.9, 2.1)
    margin_moving: float = 0.5
    margin_static: float = 0.2
    static_speed: float = 0.8
    behind_skip: float = 2.0
    collision_steps: int = 20
    check_pedestrians: bool = True
    margin_pedestrian: float = 0.5
    approach_decel: float = 0.0
    approach_buffer: float = 2.0
    approach_tolerance: float = 0.5
    point_check: bool = False
    point_static_m: float = 1.0
    point_moving_m: float = 2.5
    preview_m: float = 0.0
    stuck_ticks: int = 0
    stuck_speed: float = 0.1
    force_ticks: int = 20
    force_throttle: float = 0.4

    def __post_init__(self) -> None:
        for name in ("approach_decel", "approach_buffer", "approach_tolerance", "preview_m",
                     "point_static_m", "point_moving_m"):
            if not float(getattr(self, name)) >= 0.0:
                raise ValueError(f"ControllerConfig.{name} must be >= 0; got "
                                 f"{getattr(self, name)!r}")
        if self.stuck_ticks < 0 or self.force_ticks < 0 or not 0.0 <= self.force_throttle <= 1.0:
            raise ValueError("ControllerConfig: stuck_ticks and force_ticks must be >= 0 and "
                             f"force_throttle in [0, 1]; got {self.stuck_ticks!r}, "
                             f"{self.force_ticks!r}, {self.force_throttle!r}")


def config_overrides(items: list[str]) -> dict[str, object]:
    """``["FIELD=VALUE", ...]`` (VALUE as JSON) -> fields to ``replace`` in a ControllerConfig.

    Raises:
        ValueError: an unknown field or a value that is not JSON (one-line message).
    """
    fields = {f.name for f in dataclasses.fields(ControllerConfig)}
    out: dict[str, object] = {}
    for item in items:
        key, _, value = item.partition("=")
        if key not in fields:
            raise ValueError(f"{item}: ControllerConfig has no field {key!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            raise ValueError(f"{item}: the value must be a JSON number or list") from None
    return out


def controller_config(fields: dict[str, object]) -> ControllerConfig:
    """A ControllerConfig with the ``fields`` replaced (values from JSON).

    A field whose default is a number or a bool takes a value of the default's type (an int
    is accepted for a float). A field whose default is a tuple of numbers (the per-command
    tuples, ``curvature_window``, ``ego_size``) takes a list of as many, each of the type of
    the default's items; the PID gains cannot be set this way. The same shapes as
    ``config_overrides`` reads from ``--set``.

    Raises:
        ValueError: an unknown field, a value of the wrong type, length or range (one line).
    """
    base = ControllerConfig()
    out: dict[str, object] = {}
    for key, value in fields.items():
        default = getattr(base, key, None)  # methods and gains fail the type test
        if isinstance(default, tuple) and all(_scalar(d) for d in default):
            if not (isinstance(value, (list, tuple)) and len(value) == len(default)):
                raise ValueError(f"ControllerConfig.{key} must be a list of {len(default)} "
                                 f"numbers; got {value!r}")
            out[key] = tuple(_checked(key, d, v) for d, v in zip(default, value))
        elif _scalar(default):
            out[key] = _checked(key, default, value)
        else:
            raise ValueError(f"ControllerConfig has no numeric field {key!r}")
    return dataclasses.replace(base, **out)


def _scalar(value: object) -> bool:
    return isinstance(value, (bool, int, float))


def _checked(key: str, default: object, value: object) -> object:
    """``value`` as the type of ``default`` (bool, int or float), or ValueError."""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    else:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    if not ok:
        kind = {bool: "a bool", int: "an int"}.get(type(default), "a number")
        raise ValueError(f"ControllerConfig.{key} must be {kind}; got {value!r}")
    return float(value) if isinstance(default, float) else value
