"""The base of the scenario events (:mod:`harness.world.scenarios`): triggering by the
ego's progress along the dense route, the life cycle and the cleanup of actors."""

from __future__ import annotations

import enum
import math
from typing import Any

from harness.world.scenario_geometry import RouteFrame
from routes.spec import ScenarioSpec


class ScenarioStatus(enum.Enum):
    """Where a scenario event is in its life."""

    PENDING = "pending"  # waiting for the trigger
    ACTIVE = "active"  # acting
    DONE = "done"  # finished, its actors removed
    SKIPPED = "skipped"  # the route geometry did not fit; never acted


class RouteEvent:
    """Base of the scenario events: trigger by route progress, cleanup when passed.

    Attributes:
        spec: the ScenarioSpec. params: defaults updated with ``spec.params``.
        status: a :class:`ScenarioStatus`. actor_ids: ids of the actors it spawned.
        started_t: simulation time of the trigger (None before).
        note: why it was skipped (empty otherwise).
    """

    DEFAULTS: dict[str, Any] = {"prepare": 0.0, "cleanup": 40.0}
    """Param defaults: ``prepare`` (m before the trigger to place static props) and
    ``cleanup`` (m past the event point after which its actors are removed)."""
    FAR = 40.0
    """Actors are removed only when at least this far from the ego, m."""

    def __init__(self, spec: ScenarioSpec) -> None:
        unknown = set(spec.params) - set(self.DEFAULTS)
        if unknown:
            raise ValueError(f"scenario {spec.kind!r}: unknown params {sorted(unknown)}; "
                             f"valid: {sorted(self.DEFAULTS)}")
        self.spec = spec
        self.params = {**self.DEFAULTS, **spec.params}
        self.status = ScenarioStatus.PENDING
        self.actor_ids: list[int] = []
        self.started_t: float | None = None
        self.note = ""
        self._frame: RouteFrame | None = None
        self._prepared = False
        self.event_s = float(spec.trigger_s)

    # ------------------------------------------------------------------ hook
    def on_tick(self, world) -> None:
        """The World's per-tick hook."""
        if self.status in (ScenarioStatus.DONE, ScenarioStatus.SKIPPED):
            return
        if self._frame is None or self._frame.route is not world.route:
            self._frame = RouteFrame(world.route)
        s_ego = float(self._frame.s[min(world.route_index, len(self._frame.s) - 1)])
        trigger = float(self.spec.trigger_s)
        if not self._prepared and s_ego >= trigger - float(self.params["prepare"]):
            self._prepared = True
            self.prepare(world, s_ego)
        if self.status is ScenarioStatus.PENDING and s_ego >= trigger:
            self.started_t = world.t
            self.status = ScenarioStatus.ACTIVE
            self.start(world, s_ego)
        if self.status is ScenarioStatus.ACTIVE:
            self.update(world, s_ego)
            if s_ego > self.event_s + float(self.params["cleanup"]) and self.finished(world):
                self.finish(world)

    # ------------------------------------------------------------------ parts
    def prepare(self, world, s_ego: float) -> None:
        """Place static props (default: nothing)."""

    def start(self, world, s_ego: float) -> None:
        """Act at the trigger."""

    def update(self, world, s_ego: float) -> None:
        """Act every tick while ACTIVE."""

    def finished(self, world) -> bool:
        """Whether the actors may be removed now: all at least ``FAR`` m from the ego."""
        return all(far_from_ego(world, aid, self.FAR) for aid in self.actor_ids)

    def finish(self, world) -> None:
        """Remove the actors and release anything held."""
        for aid in self.actor_ids:
            world.remove_actor(aid)
        self.status = ScenarioStatus.DONE

    def skip(self, world, why: str) -> None:
        """Give up: remove anything spawned and do nothing more."""
        for aid in self.actor_ids:
            world.remove_actor(aid)
        self.actor_ids = []
        self.note = why
        self.status = ScenarioStatus.SKIPPED

    @property
    def frame(self) -> RouteFrame:
        """The route frame (after the first tick)."""
        assert self._frame is not None
        return self._frame


def actor_xy(world, actor_id: int) -> tuple[float, float] | None:
    """Where a scripted actor is, or None once it is gone."""
    for v in world.traffic.vehicles:
        if v.id == actor_id:
            return float(v.position[0]), float(v.position[1])
    for p in world.pedestrians.pedestrians:
        if p.id == actor_id:
            return p.x, p.y
    for o in world.statics:
        if o.id == actor_id:
            return o.box.x, o.box.y
    return None


def far_from_ego(world, actor_id: int, radius: float) -> bool:
    xy = actor_xy(world, actor_id)
    return xy is None or math.hypot(xy[0] - world.ego.x, xy[1] - world.ego.y) > radius
