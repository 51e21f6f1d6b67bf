"""The privileged rule-based baseline (like PlanT's rule-based planner).

Same inputs, controllers, light / stop-sign logic and detours as the expert
(:mod:`agents.expert`), but no forecast of the other actors' futures: it brakes
only for actors that overlap, *now*, the ego box extended along the route
ahead (the corridor: braking distance plus a gap). So it follows leaders and
stops for whatever is already in its path, but does not anticipate a vehicle
or pedestrian about to cross.
"""

from __future__ import annotations

from agents.expert import EXPERT_CONTROL, PlannerAgent
from agents.planning import RULE_BASED


class RuleBasedAgent(PlannerAgent):
    """The privileged rule-based agent (registered as ``rule-based``)."""

    planner_config = RULE_BASED
    control_config = EXPERT_CONTROL
