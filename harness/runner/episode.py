"""One route record: a world, the agent's sensor rig, the route criteria and the agent loop.

Per tick (``shared/design/architecture.md``): the rig renders ``input_data``; the agent's
``run_step`` is timed under the step timeout and its control validated; the world steps;
the criteria update and may end the route. Every failure becomes a record, never an
exception out of :func:`run_episode`:

- the world or town cannot be built, a sensor render, world step or criterion raises:
  ``Failed - Simulation crashed``;
- the agent class cannot be loaded or built, ``setup``/``sensors``/``set_global_plan``
  raise, or the sensor declarations are invalid: ``Failed - Agent couldn't be set up``;
- ``run_step`` raises or returns a NaN / out-of-range control:
  ``Failed - Agent crashed`` (the message names the bad value);
- ``run_step`` runs past ``step_timeout_s``: ``Failed - Agent timed out``.

Tracebacks and messages go to ``<log_dir>/<route_id>_rep<k>.log``; the failure message is
also kept in ``extras["failure"]``. The per-tick samples (:mod:`harness.runner.samples`)
are summarised by :func:`metrics.extras.compact_result` before the record leaves the
worker. Wall-clock values are ``duration_system_s`` and ``extras["wall_agent_step_s"]``
(mean / max ``run_step`` time, s); the rest is fixed by route, seed, agent, world, kernels.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.api import AutonomousAgent, Track, validate_predictions
from harness.runner.kernels import KernelMode, kernel_fingerprint
from harness.runner.plan import polyline_length
from harness.runner.samples import Samples
from harness.runner.watchdog import StepTimeout, Watchdog
from harness.world.config import WorldConfig, world_tag
from harness.world.control import InvalidControlError, validate_control
from metrics.extras import compact_result
from metrics.profiles import RouteLengthSource, get_profile
from metrics.records import RouteResult, RouteStatus
from routes.spec import RouteSpec


@dataclass(frozen=True)
class EpisodeConfig:
    """How every route of a run is driven.

    Attributes:
        agent: the agent spec (a registered name or ``module:Class`` / ``file.py:Class``
            with an absolute path; see :mod:`agents.registry`).
        agent_config: passed to ``agent.setup`` (``--agent-config``), or None.
        step_timeout_s: wall-time limit of one ``run_step``, s (``--step-timeout``).
        setup_timeout_s: wall-time limit of ``setup`` (loading weights), s.
        profile: scoring profile for the criteria and the route length; None uses each
            route's own profile.
        seed_offset: added to every route seed (``--seed``); repetition k of a route runs
            with ``route.seed + seed_offset + k``.
        log_dir: where per-record logs go; None keeps no logs.
        video_dir: ``--record``: one video per record goes here (``<route_id>_rep<k>.mp4``,
            :class:`harness.runner.recorder.RouteRecorder`); None records nothing.
        world: the world configuration.
        progress_period_s: wall time between progress reports, s.
        max_game_s: a safety stop: a route still running after this much simulation time
            ends as ``Failed - Simulation crashed`` (every profile's route timeout ends
            routes long before; reaching it means a criteria bug).
        kernels: which kernels torch runs in the workers (``--kernels``, :class:`KernelMode`).
    """

    agent: str
    agent_config: str | None = None
    step_timeout_s: float = 10.0
    setup_timeout_s: float = 300.0
    profile: str | None = None
    seed_offset: int = 0
    log_dir: str | None = None
    video_dir: str | None = None
    world: WorldConfig = field(default_factory=WorldConfig)
    progress_period_s: float = 0.5
    max_game_s: float = 3600.0
    kernels: KernelMode = KernelMode.NATIVE


@dataclass(frozen=True)
class EpisodeTask:
    """One unit of work: route ``index`` of the suite, repetition ``repetition``."""

    index: int
    repetition: int
    route: RouteSpec

    @property
    def key(self) -> tuple[int, int]:
        """(route index, repetition): the order of records in every output."""
        return (self.index, self.repetition)

    @property
    def name(self) -> str:
        """``<route_id>_rep<k>``, the stem of the record's log and video files."""
        return f"{self.route.route_id}_rep{self.repetition}"


@dataclass(frozen=True)
class EpisodeProgress:
    """A live report from a running route (for the progress bar).

    Attributes:
        key: the task key. route_completion: RC so far, %.
        game_s: simulation time so far, s. wall_s: wall time so far, s.
    """

    key: tuple[int, int]
    route_completion: float
    game_s: float
    wall_s: float


ReportFn = Callable[[EpisodeProgress], None]


class _Abort(Exception):
    """Ends a route with ``status``; ``message`` goes to the log and extras."""

    def __init__(self, status: RouteStatus, message: str):
        super().__init__(message)
        self.status, self.message = status, message


class _RouteLog:
    """The record's log file, created on the first write."""

    def __init__(self, path: Path | None):
        self.path = path

    def write(self, text: str) -> None:
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a", encoding="utf-8") as f:
            f.write(text.rstrip("\n") + "\n")


def _describe(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def failed_result(task: EpisodeTask, status: RouteStatus, message: str,
                  wall_s: float = 0.0) -> RouteResult:
    """The record of a route that never got a world (RC 0, keypoint route length)."""
    r = task.route
    return RouteResult(
        route_id=r.route_id, repetition=task.repetition, status=status, events=(),
        route_completion=0.0, route_length_m=polyline_length(r.keypoints),
        duration_game_s=0.0, duration_system_s=wall_s, town=r.town, weather=r.weather,
        daytime=r.daytime, extras={"failure": message, "scenario_count": len(r.scenarios)},
    )


class _Episode:
    def __init__(self, task: EpisodeTask, config: EpisodeConfig, report: ReportFn | None):
        self.task, self.config, self.report = task, config, report
        self.route = task.route
        self.profile = config.profile or self.route.profile
        log_dir = Path(config.log_dir) if config.log_dir else None
        self.log = _RouteLog(log_dir / f"{task.name}.log" if log_dir else None)
        self.watchdog = Watchdog(config.step_timeout_s)
        self.samples = Samples()
        self.agent: AutonomousAgent | None = None
        self.world = self.rig = self.criteria = self.state = None
        self.events: list = []  # the route's scenario events (harness.world.scenarios)
        self.recorder = None
        self.seen: tuple[dict, dict | None] = ({}, None)  # last input_data, predictions
        self.t0 = time.perf_counter()
        self.last_report = self.t0

    # ----------------------------------------------------------------- phases

    def _start_world(self) -> None:
        from harness.criteria import RouteCriteria
        from harness.world.scenarios import install_scenarios
        from harness.world.world import World

        try:
            self.world = World(self.config.world)
            seed = self.route.seed + self.config.seed_offset + self.task.repetition
            self.state = self.world.reset(self.route, seed)
            self.events = install_scenarios(self.world, self.route)
            self.criteria = RouteCriteria(self.profile, self.world.route, self.world.map,
                                          self.route)
        except Exception as e:
            raise _Abort(RouteStatus.SIMULATION_CRASHED,
                         f"building the world failed: {_describe(e)}\n"
                         + traceback.format_exc()) from None

    def _start_agent(self) -> None:
        from agents.registry import resolve_agent
        from harness.runner.plan import gps_plan, world_plan
        from harness.sensors.gnss import world_to_gnss
        from harness.sensors.rig import SensorRig

        def to_gps(x: float, y: float, z: float) -> dict[str, float]:
            lat, lon, alt = world_to_gnss(x, y, z)
            return {"lat": lat, "lon": lon, "z": alt}

        setup = Watchdog(self.config.setup_timeout_s)
        try:
            cls = resolve_agent(self.config.agent)
            self.agent = setup.call(cls)
            setup.call(self.agent.setup, self.config.agent_config)
            specs = setup.call(self.agent.sensors)
            if not isinstance(self.agent.track, Track):
                raise TypeError(f"agent.track must be a agents.api.Track, got "
                                f"{self.agent.track!r}")
            seed = self.route.seed + self.config.seed_offset + self.task.repetition
            self.rig = SensorRig(specs, self.world.map, self.route.weather,
                                 self.route.daytime, seed)
            plan = world_plan(self.world.route)
            setup.call(self.agent.set_global_plan, gps_plan(plan, to_gps), plan)
        except (Exception, StepTimeout) as e:
            raise _Abort(RouteStatus.AGENT_SETUP_FAILED,
                         f"agent set-up failed: {_describe(e)}\n"
                         + traceback.format_exc()) from None

    def _sense(self) -> dict[str, Any]:
        try:
            input_data = self.rig.render(self.state)
            if self.agent.track is Track.PRIVILEGED:
                from harness.sensors.privileged import privileged_view

                view = privileged_view(self.state, self.world.map, self.world.route,
                                       bev=getattr(self.agent, "bev_config", None))
                input_data["privileged"] = (self.state.frame, view)
            return input_data
        except Exception as e:
            raise _Abort(RouteStatus.SIMULATION_CRASHED,
                         f"sensor rendering failed at t={self.state.t:.2f} s: "
                         f"{_describe(e)}\n" + traceback.format_exc()) from None

    def _act(self, input_data: dict[str, Any]):
        t = self.state.t
        try:
            control = self.watchdog.call(self.agent.run_step, input_data, t)
        except StepTimeout as e:
            raise _Abort(RouteStatus.AGENT_TIMED_OUT, f"run_step at t={t:.2f} s: {e}") from None
        except Exception as e:
            raise _Abort(RouteStatus.AGENT_CRASHED,
                         f"run_step raised at t={t:.2f} s: {_describe(e)}\n"
                         + traceback.format_exc()) from None
        try:
            validate_control(control)
        except InvalidControlError as e:
            raise _Abort(RouteStatus.AGENT_CRASHED,
                         f"run_step returned an invalid control at t={t:.2f} s: {e}") from None
        self.seen = (input_data, self._take_predictions(t))
        return control

    def _take_predictions(self, t: float) -> dict | None:
        published = getattr(self.agent, "predictions", None)
        if published is None:
            return None
        self.agent.predictions = None
        try:
            predictions = validate_predictions(published)
        except ValueError as e:
            self.log.write(f"t={t:.2f} s: predictions ignored: {e}")
            return None
        self.samples.add_predictions(t, predictions, self.state)
        return predictions

    def _tick(self, control) -> RouteStatus | None:
        try:
            self.state = self.world.step(control)
            new, status = self.criteria.update(self.state)
        except Exception as e:
            raise _Abort(RouteStatus.SIMULATION_CRASHED,
                         f"world tick failed at t={self.state.t:.2f} s: {_describe(e)}\n"
                         + traceback.format_exc()) from None
        self.samples.add_state(self.state)
        self._record(new)
        if status is None and self.state.t >= self.config.max_game_s:
            raise _Abort(RouteStatus.SIMULATION_CRASHED,
                         f"the route still ran after {self.config.max_game_s:g} s of "
                         "simulation time (safety stop)")
        return status

    def _start_recorder(self) -> None:
        if self.config.video_dir is None:
            return
        from harness.runner.recorder import RouteRecorder

        seed = self.route.seed + self.config.seed_offset + self.task.repetition
        try:
            self.recorder = RouteRecorder(
                Path(self.config.video_dir) / f"{self.task.name}.mp4",
                fps=round(1.0 / self.config.world.dt), town_map=self.world.map,
                route=self.world.route, weather=self.route.weather,
                daytime=self.route.daytime, seed=seed)
        except Exception as e:  # a broken video never fails the route
            self.log.write(f"recording disabled: {_describe(e)}")

    def _record(self, new_events) -> None:
        if self.recorder is None:
            return
        input_data, predictions = self.seen
        plan = getattr(self.agent, "plan", None)
        try:
            self.recorder.add(self.state, input_data, predictions, plan, new_events,
                              float(self.criteria.route_completion))
        except Exception as e:  # a broken video never fails the route
            self.log.write(f"recording stopped at t={self.state.t:.2f} s: {_describe(e)}\n"
                           + traceback.format_exc())
            self.recorder.abort()
            self.recorder = None

    def _maybe_report(self) -> None:
        now = time.perf_counter()
        if self.report is None or now - self.last_report < self.config.progress_period_s:
            return
        self.last_report = now
        self.report(EpisodeProgress(self.task.key, float(self.criteria.route_completion),
                                    float(self.state.t), now - self.t0))

    # ----------------------------------------------------------------- driver

    def run(self) -> RouteResult:
        message = None
        try:
            self._start_world()
            self._start_agent()
            self._start_recorder()
            self.samples.add_state(self.state)
            while True:
                control = self._act(self._sense())
                status = self._tick(control)
                if status is not None:
                    break
                self._maybe_report()
        except _Abort as a:
            status, message = a.status, a.message
            self.log.write(message)
        finally:
            self._destroy_agent()
            if self.recorder is not None:
                self.recorder.close()
        if self.world is None or self.criteria is None:
            return failed_result(self.task, status, message.splitlines()[0],
                                 time.perf_counter() - self.t0)
        if message is not None:  # an external failure: end the criteria (their finish)
            try:
                status = self.criteria.status_at_end(status)
            except Exception as e:
                self.log.write(f"criteria finish failed (ignored): {_describe(e)}")
        return self._result(status, message)

    def _destroy_agent(self) -> None:
        if self.agent is None:
            return
        try:
            self.agent.destroy()
        except Exception as e:
            self.log.write(f"agent.destroy raised (ignored): {_describe(e)}\n"
                           + traceback.format_exc())

    def _route_length(self) -> float:
        if get_profile(self.profile).route_length is RouteLengthSource.DENSE:
            return round(float(self.world.route.length_m), 3)
        return polyline_length(self.route.keypoints)

    def _result(self, status: RouteStatus, message: str | None) -> RouteResult:
        extras = self.samples.extras()
        extras.update(scenario_count=len(self.route.scenarios), kernels=kernel_fingerprint(),
                      scenarios_triggered=sum(ev.started_t is not None for ev in self.events),
                      **world_tag(self.config.world))
        extras["wall_agent_step_s"] = {"mean": (w := self.watchdog).total_s / max(w.calls, 1),
                                       "max": w.max_s, "calls": w.calls}
        if message:
            extras["failure"] = message.splitlines()[0]
        return compact_result(RouteResult(
            route_id=self.route.route_id, repetition=self.task.repetition, status=status,
            events=tuple(self.criteria.events),
            route_completion=float(self.criteria.route_completion),
            route_length_m=self._route_length(), duration_game_s=float(self.state.t),
            duration_system_s=time.perf_counter() - self.t0, town=self.route.town,
            weather=self.route.weather, daytime=self.route.daytime, extras=extras,
        ))


def run_episode(task: EpisodeTask, config: EpisodeConfig,
                report: ReportFn | None = None) -> RouteResult:
    """Drive one route record and return its :class:`~metrics.records.RouteResult`.

    Never raises for a failure of the agent or the simulation: those are records.

    Args:
        task: which route and repetition.
        config: the run's settings.
        report: called about every ``config.progress_period_s`` wall seconds with an
            :class:`EpisodeProgress`.
    """
    return _Episode(task, config, report).run()
