"""Agent-step benchmark: CPU time of one ``run_step`` of the privileged agents.

Records one episode in dense traffic (traffic and pedestrian density 1, a town01
route through signalised and stop junctions) driven by the expert, keeping the
privileged views, then replays the same views through a fresh ``expert`` and
``rule-based`` agent three times each and prints the best mean CPU time per tick
(``time.process_time``, one core), next to the world's own step time for scale.

    python benchmarks/expert_step.py            # 600 ticks (30 s of game time)
    python benchmarks/expert_step.py --ticks 200
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core (set before numpy is imported)

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import time  # noqa: E402
from types import SimpleNamespace  # noqa: E402

from agents.expert import ExpertAgent  # noqa: E402
from agents.rule_based import RuleBasedAgent  # noqa: E402
from harness.sensors.privileged import privileged_view  # noqa: E402
from harness.world.config import DEFAULT  # noqa: E402
from harness.world.world import World  # noqa: E402
from routes.spec import RouteSpec  # noqa: E402

ROUTE = RouteSpec("bench", "town01", ((20.0, 258.2), (500.0, 258.2)), traffic_density=1.0,
                  pedestrian_density=1.0, seed=0)
"""480 m east through town01: a signalised junction, an all-way stop, a signal."""


def _with_town(view, town: str):
    """The view with the town name, so the agents use the map (speed limits, detours)."""
    return SimpleNamespace(**{f.name: getattr(view, f.name) for f in dataclasses.fields(view)},
                           town=town)


def record(ticks: int) -> tuple[list, float, int]:
    """Drive ``ticks`` ticks with the expert; return the views, the world's mean CPU
    time per step (s) and the actor count at the end."""
    world = World(DEFAULT)
    state = world.reset(ROUTE, ROUTE.seed)
    agent = ExpertAgent()
    agent.setup(None)
    views, world_s = [], 0.0
    for _ in range(ticks):
        view = _with_town(privileged_view(state, world.map, world.route), state.town)
        views.append(view)
        control = agent.run_step({"privileged": (state.frame, view)}, state.t)
        t0 = time.process_time()
        state = world.step(control)
        world_s += time.process_time() - t0
    return views, world_s / ticks, len(state.actors)


def replay(cls, views, repeats: int = 3) -> float:
    """Best mean CPU time per ``run_step`` over ``repeats`` replays, s."""
    best = float("inf")
    for _ in range(repeats):
        agent = cls()
        agent.setup(None)
        t0 = time.process_time()
        for v in views:
            agent.run_step({"privileged": (v.frame, v)}, v.t)
        best = min(best, (time.process_time() - t0) / len(views))
    return best


def main() -> None:
    """Print the per-tick CPU times."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=600, help="ticks to record (20 Hz)")
    args = ap.parse_args()
    views, world_s, n_actors = record(args.ticks)
    print(f"town01 dense, {args.ticks} ticks, {n_actors} actors at the end")
    print(f"world.step          {1e3 * world_s:6.2f} ms/tick (cpu)")
    for name, cls in (("expert", ExpertAgent), ("rule-based", RuleBasedAgent)):
        print(f"{name:<12} run_step {1e3 * replay(cls, views):6.2f} ms/tick (cpu, best of 3)")


if __name__ == "__main__":
    main()
