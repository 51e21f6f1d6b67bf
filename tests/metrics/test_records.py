"""metrics/records.py: the part of a record that a determinism check compares."""

from __future__ import annotations

from metrics.records import RouteResult, RouteStatus


def test_reproducible_part_drops_the_wall_times_and_kernels_only():
    r = RouteResult("3", 1, RouteStatus.COMPLETED, (), 100.0, 250.0, 40.0, 12.5, "town05",
                    "Clear", "Noon", extras={"wall_agent_step_s": {"mean": 0.02},
                                             "kernels": {"cpu": "EPYC"},
                                             "summary": {"ade_m": 1.5}, "scenario_count": 2})
    part = r.reproducible_part()
    assert part.duration_system_s == 0.0
    assert part.extras == {"summary": {"ade_m": 1.5}, "scenario_count": 2}
    assert (part.route_id, part.repetition, part.route_completion, part.duration_game_s) == (
        "3", 1, 100.0, 40.0)
    assert r.extras["kernels"] == {"cpu": "EPYC"}  # the record itself is unchanged
