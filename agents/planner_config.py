"""Settings of the privileged planner (:mod:`agents.planning`) and the two presets:
the expert and the rule-based baseline."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlannerConfig:
    """Planner settings (speeds m/s, distances m, accelerations m/s^2, times s).

    Attributes:
        use_forecast: forecast actors and brake on predicted overlap (expert);
            False brakes on current corridor overlap only (rule-based).
        max_speed: cap on the cruise speed.
        default_speed_limit: cruise speed when the map gives no limit.
        lateral_accel: curve speed ``sqrt(lateral_accel / |kappa|)``.
        comfort_decel: deceleration of every planned stop.
        hard_decel: the largest deceleration used to decide a red light is
            still stoppable.
        accel: acceleration of the ego rollout.
        aim_base, aim_gain, aim_max: aim point ``clip(base + gain v, base, max)``
            ahead of the ego's projection on the path.
        line_margin: the ego's front bumper stops this far before a stop line.
        stop_area: a stop sign counts as served when the ego stood still with its
            front within this distance of the line.
        stop_wait: how long to stand at a stop sign.
        corridor_margin: lateral margin of the route corridor, each side.
        corridor_min, corridor_time: corridor length ahead of the front bumper,
            ``max(min, v time + v^2 / (2 comfort_decel))``.
        corridor_crossers: brake for vehicles crossing the corridor (more than 60 deg
            to the path, moving); the expert leaves them to its forecast.
        follow_gap, follow_headway: standstill gap and time headway behind a
            leader (bumper to bumper).
        pedestrian_gap: standstill gap before a pedestrian.
        detection_radius: actors further than this are ignored.
        horizon_junction, horizon_road: forecast horizons (TransFuser autopilot:
            4 s in junctions, 1 s elsewhere; we use 2 s on roads).
        forecast_dt: forecast time step.
        forecast_margin: lateral margin added to the ego box in the forecast.
        forecast_length_margin: added to the ego box length (front).
        conflict_margin: the ego centre stops this far before a predicted conflict.
        start_gate_speed, start_gate_distance: below this speed, a predicted conflict
            closer than this distance holds the ego (it does not set off towards it).
        junction_lookahead: forecast with the junction horizon when a junction
            segment of the route starts within this distance.
        creep_after, creep_time, creep_speed: when stopped this long by
            forecasts only, ignore them for ``creep_time`` at ``creep_speed``.
        detour: plan local detours around static obstacles in the lane.
        detour_still_time: an actor still for this long counts as static.
        detour_queue_gap: ... unless it is queued: another moving-class vehicle (not a
            parked car) stands at most this bumper gap ahead of it, m, in its lane and
            direction. A queue is traffic to wait in, not an obstacle to pass.
        detour_range: look for static obstacles this far ahead of the bumper.
        detour_speed: speed cap while on a detour.
        detour_ramp_gain, detour_ramp_min, detour_ramp_max: ramp length of the
            sideways shift ``clip(gain v + 6, 8, max)``; no detour if less than
            ``min`` is left.
        detour_free_behind: a same-direction target lane (and, for moving cars,
            the ego's own lane) must be free this far behind the ego.
        detour_free_opposite: an opposite target lane must be free this far
            beyond the end of the detour (rule-based: no forecast).
        detour_scan_radius: actors this close are checked before a detour.
        detour_time_gap: the expert pulls out only if every moving actor keeps this
            time gap (s, at its speed) ahead of it to the ego along the detour.
        static_gap: standstill gap before a static obstacle (room to pull out).
    """

    use_forecast: bool = True
    max_speed: float = 10.0
    default_speed_limit: float = 8.34
    lateral_accel: float = 2.5
    comfort_decel: float = 3.0
    hard_decel: float = 6.0
    accel: float = 2.0
    aim_base: float = 2.0
    aim_gain: float = 0.35
    aim_max: float = 8.0
    line_margin: float = 0.8
    stop_area: float = 4.0
    stop_wait: float = 1.0
    corridor_margin: float = 0.3
    corridor_min: float = 8.0
    corridor_time: float = 1.5
    corridor_crossers: bool = False
    follow_gap: float = 3.0
    follow_headway: float = 0.8
    pedestrian_gap: float = 4.0
    detection_radius: float = 40.0
    horizon_junction: float = 4.0
    horizon_road: float = 2.0
    forecast_dt: float = 0.2
    forecast_margin: float = 0.25
    forecast_length_margin: float = 0.5
    conflict_margin: float = 2.0
    start_gate_speed: float = 2.0
    start_gate_distance: float = 12.0
    junction_lookahead: float = 15.0
    creep_after: float = 20.0
    creep_time: float = 2.0
    creep_speed: float = 2.0
    detour: bool = True
    detour_still_time: float = 4.0
    detour_queue_gap: float = 8.0
    detour_range: float = 25.0
    detour_speed: float = 5.0
    detour_ramp_gain: float = 2.0
    detour_ramp_min: float = 5.0
    detour_ramp_max: float = 16.0
    detour_free_behind: float = 40.0
    detour_free_opposite: float = 40.0
    detour_scan_radius: float = 100.0
    detour_time_gap: float = 1.5
    static_gap: float = 6.0


EXPERT = PlannerConfig()
"""The expert: forecasts, detours."""
RULE_BASED = PlannerConfig(use_forecast=False, corridor_crossers=True, detour_free_opposite=60.0)
"""PlanT-style rule-based baseline: current corridor overlap only."""


__all__ = ["EXPERT", "RULE_BASED", "PlannerConfig"]
