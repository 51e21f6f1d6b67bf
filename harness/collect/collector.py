"""Driving an agent (the privileged ``expert`` by default) over routes and recording frames.

Per tick, as the runner's episode loop (:mod:`harness.runner.episode`): the agent's own
rig renders its inputs (plus the privileged view on the privileged track), ``run_step``
returns a control, the world steps, the route criteria update and may end the route. This
loop is written here, over ``World`` + ``SensorRig`` + ``RouteCriteria``, because the
collector needs a second rig (the recorded sensors) and the agent's ``last_plan``.

Every ``sim_hz / frames_per_second`` ticks (5 at 20 Hz and 4 Hz, LAV's rate) a frame is
recorded, before the agent acts on that state: the recorded rig (three RGB cameras with
pixel-aligned semantic twins, the LiDAR, GNSS, IMU, speedometer), the privileged view (BEV,
objects, governing hazard), the GNSS target and command of :mod:`~agents.interactionnet.
navigation` on the true pose, and after the agent acted, the stop label. Futures come from
the rollout itself (:mod:`harness.collect.futures`).

With ``CollectSettings.perturb`` the expert's steering is perturbed now and then
(:mod:`harness.collect.perturb`, recovery data); frames whose horizon holds a perturbed
tick are not rendered or written, and a collision ends the route's recording
(``truncated``). With ``CollectSettings.augment`` some frames get a shifted twin, rendered
from a copy of the state (:mod:`harness.collect.augment`).
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from agents.api import AutonomousAgent, Track, downsample_route
from agents.interactionnet.navigation import NavigatorConfig, RouteNavigator, to_ego
from harness.collect.augment import TWIN_INDEX_OFFSET, AugmentConfig, Augmenter
from harness.collect.futures import FutureBuffer, Snapshot
from harness.collect.perturb import PerturbConfig, Perturber
from harness.collect.sample import FrameSample, world_to_ego_xy, world_to_ego_yaw
from harness.collect.storage import LIDAR_KEEP, RouteSummary, RouteWriter
from harness.runner.episode import EpisodeConfig, EpisodeProgress, EpisodeTask, ReportFn
from harness.runner.episode import failed_result as _failed
from harness.runner.plan import gps_plan, world_plan
from harness.world.state import ActorClass
from metrics.records import EventKind, RouteResult, RouteStatus

if TYPE_CHECKING:
    from harness.sensors.rig import SensorRig
    from harness.world.state import WorldState

VEHICLE_CLASSES = (int(ActorClass.VEHICLE), int(ActorClass.PARKED), int(ActorClass.BICYCLE))
"""Actor classes recorded as vehicles (boxes of the vehicle class, futures)."""
COLLISIONS = (EventKind.COLLISION_VEHICLE, EventKind.COLLISION_PEDESTRIAN,
              EventKind.COLLISION_LAYOUT)
"""Events that end a perturbed route's recording."""
BOX_CLASSES = VEHICLE_CLASSES + (int(ActorClass.PEDESTRIAN),)
"""Actor classes recorded as boxes."""
STOP_REASONS = ("light", "stop_sign")
"""``agents.planning.Reason`` values (the expert's binding constraint) that make a frame's
stop label 1."""
HAZARD_STOP_M = 15.0
"""A red light whose stop line is between 0 and this far ahead also makes the label 1, m:
queued behind other cars the expert's binding reason is the car ahead, but the light is
what the stop head must see (at 8 m/s a full brake needs about 4 m, the expert's
comfortable stop 8 m)."""


def recorded_sensors(telephoto: bool = False) -> list[dict[str, Any]]:
    """The recorded rig: InteractionNet's sensors, each RGB camera with a semantic twin
    (same pose and intrinsics, so the rig renders both from one rasterisation); with
    ``telephoto`` also LAV's telephoto camera (no twin), last, stored as the last ``rgb``
    image."""
    from harness.sensors.specs import SensorType, default_interactionnet_sensors, telephoto_camera

    specs = default_interactionnet_sensors()
    twins = [dict(s, type=SensorType.SEMANTIC.value, id=s["id"].replace("rgb", "sem", 1))
             for s in specs if s["type"] == SensorType.RGB.value]
    return specs + twins + ([telephoto_camera()] if telephoto else [])


@dataclass(frozen=True)
class CollectSettings:
    """How frames are recorded.

    Attributes:
        out_dir: the collection directory.
        frames_per_second: recording rate, Hz (LAV: 4); must divide the simulation rate.
        horizon: T, future steps per sample at that rate (LAV: 20, a 5 s horizon).
        sensors: the recorded sensor declarations (CARLA dicts).
        frames_per_shard: frames per shard file.
        jpeg_quality: JPEG quality of the RGB images.
        max_frames: stop a route after this many frame times, written or not (None: drive
            it to its end).
        perturb: steering perturbations for recovery data (None: the agent drives alone).
        augment: shifted twins of frames, recovery data without perturbing (None: none).
        hold_turns: label the command with ``NavigatorConfig.hold_turns`` (False: the
            target's command, as the shipped checkpoints were trained).
    """

    out_dir: str
    frames_per_second: float = 4.0
    horizon: int = 20
    sensors: tuple[dict[str, Any], ...] = field(default_factory=lambda: tuple(recorded_sensors()))
    frames_per_shard: int = 64
    jpeg_quality: int = 90
    max_frames: int | None = None
    perturb: PerturbConfig | None = None
    augment: AugmentConfig | None = None
    hold_turns: bool = False


def ticks_per_frame(frames_per_second: float, dt: float) -> int:
    """Simulation ticks between two frames; raises ValueError if not a whole number."""
    ratio = 1.0 / (frames_per_second * dt)
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-6:
        raise ValueError(f"--frames-per-second {frames_per_second:g} does not divide the "
                         f"simulation rate {1.0 / dt:g} Hz; use e.g. 20, 10, 5, 4, 2 or 1")
    return n


def _gps(x: float, y: float, z: float) -> dict[str, float]:
    from harness.sensors.gnss import world_to_gnss

    lat, lon, alt = world_to_gnss(x, y, z)
    return {"lat": lat, "lon": lon, "z": alt}


class AgentError(RuntimeError):
    """The driving agent raised or returned an invalid control."""


class _Recorder:
    """One route: world, agent, rigs, criteria, the future buffer and the writer."""

    def __init__(self, settings: CollectSettings, task: EpisodeTask, config: EpisodeConfig,
                 report: ReportFn | None) -> None:
        self.s, self.task, self.config, self.report = settings, task, config, report
        self.route = task.route
        self.writer: RouteWriter | None = None
        self.t0 = time.perf_counter()

    def start(self) -> None:
        from agents.registry import resolve_agent
        from harness.criteria import RouteCriteria
        from harness.sensors.rig import SensorRig
        from harness.sensors.specs import parse_sensor_specs
        from harness.world.world import World

        r = self.route
        seed = r.seed + self.config.seed_offset + self.task.repetition
        self.world = World(self.config.world)
        self.state = self.world.reset(r, seed)
        self.criteria = RouteCriteria(self.config.profile or r.profile, self.world.route,
                                      self.world.map, r)
        self.every = ticks_per_frame(self.s.frames_per_second, self.config.world.dt)
        self.agent: AutonomousAgent = resolve_agent(self.config.agent)()
        self.agent.setup(self.config.agent_config)
        specs = self.agent.sensors()
        self.agent_rig = (SensorRig(specs, self.world.map, r.weather, r.daytime, seed)
                          if specs else None)
        plan = world_plan(self.world.route)
        self.agent.set_global_plan(gps_plan(plan, _gps), plan)
        keep = downsample_route(plan, AutonomousAgent.PLAN_SAMPLE_M)
        self.nav = RouteNavigator(self.world.route.points[keep],
                                  self.world.route.commands[keep],
                                  NavigatorConfig(hold_turns=self.s.hold_turns))
        self.rig = SensorRig(list(self.s.sensors), self.world.map, r.weather, r.daytime, seed)
        # Twins need their own rig: a rig renders a sensor once per sensor_tick slot.
        self.twin_rig = (SensorRig(list(self.s.sensors), self.world.map, r.weather, r.daytime,
                                   seed) if self.s.augment is not None else None)
        self.specs = parse_sensor_specs(list(self.s.sensors))
        self.buffer = FutureBuffer(self.s.horizon, recover_m=(
            self.s.augment or AugmentConfig()).recover_m)
        self.writer = RouteWriter(Path(self.s.out_dir), r.route_id, self.s.frames_per_shard,
                                  self.s.jpeg_quality)
        self.frames = 0
        self.perturber = (Perturber(self.s.perturb, seed) if self.s.perturb is not None
                          else None)
        self.dropped: set[int] = set()
        self.collided = False
        self.augmenter = (Augmenter(self.s.augment, seed) if self.s.augment is not None
                          else None)

    # ------------------------------------------------------------------ frames
    def _record(self, target_world: np.ndarray, command: int, state: WorldState, index: int,
                rig: SensorRig | None = None) -> FrameSample:
        """One sample of ``state`` (the world's, or a twin's with ``rig`` its rig)."""
        from harness.sensors.privileged import POINTPILLARS_BEV, HazardKind, privileged_view
        from harness.sensors.projection import sensor_to_ego
        from harness.sensors.specs import SensorType

        data = (rig or self.rig).render(state)
        view = privileged_view(state, self.world.map, self.world.route, bev=POINTPILLARS_BEV)
        e = state.ego
        pose = np.array([e.x, e.y, e.yaw])
        by_type: dict[SensorType, list] = {}
        for spec in self.specs:
            by_type.setdefault(spec.type, []).append((spec, data[spec.id][1]))
        lidar_spec, raw = by_type[SensorType.LIDAR][0]
        m = sensor_to_ego(lidar_spec)
        xyz = np.asarray(raw[:, :3], np.float64) @ m[:3, :3].T + m[:3, 3]
        lidar = np.concatenate([xyz, raw[:, 3:4]], axis=1).astype(np.float32)
        o = view.objects
        ego_xy = world_to_ego_xy(np.stack([o.x, o.y], axis=-1), pose)
        (x0, x1), (y0, y1), _ = LIDAR_KEEP
        inside = ((ego_xy[:, 0] >= x0) & (ego_xy[:, 0] <= x1) & (ego_xy[:, 1] >= y0)
                  & (ego_xy[:, 1] <= y1) & np.isin(o.cls, BOX_CLASSES))
        box = np.concatenate([ego_xy, world_to_ego_yaw(o.yaw, e.yaw)[:, None],
                              o.length[:, None], o.width[:, None]], axis=1)[inside]
        vehicles = inside & np.isin(o.cls, VEHICLE_CLASSES)
        agent_pose = np.concatenate([ego_xy, world_to_ego_yaw(o.yaw, e.yaw)[:, None]],
                                    axis=1)[vehicles]
        hz = view.hazard
        kind = 0 if hz is None else (1 if hz.kind is HazardKind.TRAFFIC_LIGHT else 2)
        t_count = self.s.horizon
        return FrameSample(
            route=self.route.route_id, index=index, t=float(state.t),
            sim_frame=int(state.frame),
            rgb=tuple(np.asarray(d) for _, d in by_type.get(SensorType.RGB, [])),
            semantic=tuple(np.asarray(d) for _, d in by_type.get(SensorType.SEMANTIC, [])),
            lidar=lidar,
            gnss=np.asarray(by_type[SensorType.GNSS][0][1], np.float64),
            imu=np.asarray(by_type[SensorType.IMU][0][1], np.float64),
            speed=float(by_type[SensorType.SPEEDOMETER][0][1]["speed"]),
            command=int(command), target_point=to_ego(target_world, pose[:2], e.yaw),
            bev=np.asarray(view.bev, bool), box=box.astype(np.float32),
            box_cls=o.cls[inside].astype(np.int8), box_id=o.ids[inside].astype(np.int64),
            ego_future=np.zeros((t_count, 2), np.float32),
            ego_future_valid=np.zeros(t_count, bool),
            agent_id=o.ids[vehicles].astype(np.int64), agent_pose=agent_pose.astype(np.float32),
            agent_future=np.zeros((int(vehicles.sum()), t_count, 2), np.float32),
            agent_future_valid=np.zeros((int(vehicles.sum()), t_count), bool),
            stop=self._hazard_stop(hz), hazard_kind=kind,
            hazard_state=-1 if hz is None or hz.state is None else int(hz.state),
            hazard_distance=math.inf if hz is None else float(hz.distance), ego_pose=pose,
        )

    @staticmethod
    def _hazard_stop(hz) -> bool:
        """A red light at most :data:`HAZARD_STOP_M` ahead (``LightState.RED`` = 0)."""
        if hz is None or hz.state is None or not 0.0 <= hz.distance <= HAZARD_STOP_M:
            return False
        return int(hz.state) == 0

    def _snapshot(self) -> Snapshot:
        a, e = self.state.actors, self.state.ego
        sel = np.isin(a.cls, VEHICLE_CLASSES)
        return Snapshot(np.array([e.x, e.y, e.yaw]), a.id[sel].astype(np.int64),
                        np.stack([a.x[sel], a.y[sel]], axis=-1))

    def _act(self) -> Any:
        from harness.sensors.privileged import privileged_view

        input_data = self.agent_rig.render(self.state) if self.agent_rig is not None else {}
        if self.agent.track is Track.PRIVILEGED:
            input_data["privileged"] = (self.state.frame, privileged_view(
                self.state, self.world.map, self.world.route))
        return self.agent.run_step(input_data, self.state.t)

    def _expert_stop(self, sample: FrameSample) -> FrameSample:
        plan = getattr(self.agent, "last_plan", None)
        reason = getattr(getattr(plan, "reason", None), "value", None)
        if reason is None:
            return sample
        return replace(sample, stop=sample.stop or reason in STOP_REASONS)

    # ------------------------------------------------------------------ driver
    def run(self) -> tuple[RouteStatus, bool]:
        """Drive the route; returns (status, truncated by ``max_frames`` or, with
        perturbations, by a collision)."""
        from harness.world.control import validate_control

        last_report = time.perf_counter()
        while True:
            e = self.state.ego
            target, command = self.nav.step(np.array([e.x, e.y]))
            perturbed = (self.perturber is not None
                         and self.perturber.update(float(self.state.t), float(e.speed)))
            frame = self.state.frame % self.every == 0
            sample = twin = None
            if frame and not perturbed:
                sample = self._record(target, command, self.state, self.frames)
                shifted = self.augmenter.twin(self.state) if self.augmenter else None
                if shifted is not None:
                    twin = self._record(target, command, shifted,
                                        TWIN_INDEX_OFFSET + self.frames, self.twin_rig)
            try:
                control = self._act()
                validate_control(control)
            except Exception as e:
                raise AgentError(f"run_step at t={self.state.t:.2f} s: {type(e).__name__}: "
                                 f"{e}") from e
            if frame:
                if sample is None:
                    self.dropped.add(self.frames)
                samples = [self._expert_stop(sample)] if sample is not None else []
                twins = [self._expert_stop(twin)] if twin is not None else []
                for done in self.buffer.push(samples, self._snapshot(), twins):
                    self._write(done)
                self.frames += 1
                if self.s.max_frames is not None and self.frames >= self.s.max_frames:
                    return RouteStatus.FAILED, True
            if perturbed:
                # This tick's control moves every later pose: the futures of all waiting
                # samples now hold a perturbed step (the frame just released does not).
                self.dropped.update(p.index % TWIN_INDEX_OFFSET for p in self.buffer.waiting())
                control = replace(control, steer=self.perturber.steer(control.steer))
            self.state = self.world.step(control)
            events, status = self.criteria.update(self.state)
            if self.perturber is not None and any(ev.kind in COLLISIONS for ev in events):
                # Every waiting sample's future now holds the contact, and what follows
                # it (a wedged or stopped ego) is no recovery: the route's recording ends.
                self.dropped.update(p.index % TWIN_INDEX_OFFSET for p in self.buffer.waiting())
                self.collided = True
                return RouteStatus.FAILED, True
            if status is not None:
                return status, False
            now = time.perf_counter()
            if self.report is not None and now - last_report >= self.config.progress_period_s:
                last_report = now
                self.report(EpisodeProgress(self.task.key, float(self.criteria.route_completion),
                                            float(self.state.t), now - self.t0))

    def recovery_extras(self) -> dict[str, int]:
        """With perturbations: how many started, the frame times ``dropped`` (not written)
        and whether a collision ended the recording (``collided``); with twins, how many
        were made (``twins``, dropped ones included)."""
        out = {}
        if self.perturber is not None:
            out.update(perturbations=self.perturber.count, dropped=len(self.dropped),
                       collided=int(self.collided))
        if self.augmenter is not None:
            out.update(twins=self.augmenter.count)
        return out

    def _write(self, sample: FrameSample) -> None:
        if sample.index % TWIN_INDEX_OFFSET not in self.dropped:
            self.writer.add(sample)

    def finish(self) -> RouteSummary:
        for done in self.buffer.flush():
            self._write(done)
        return self.writer.close()


def _log(settings: CollectSettings, task: EpisodeTask, text: str) -> None:
    """Append ``text`` to ``<out_dir>/logs/<route>.log``."""
    from harness.collect.storage import safe_name

    path = Path(settings.out_dir) / "logs" / f"{safe_name(task.route.route_id)}.log"
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", encoding="utf-8") as f:
        f.write(text.rstrip("\n") + "\n")


def collect_episode(settings: CollectSettings, task: EpisodeTask, config: EpisodeConfig,
                    report: ReportFn | None = None) -> RouteResult:
    """Drive and record one route into ``settings.out_dir`` (the pool's work function).

    Returns the route's record; ``extras["collect"]`` holds ``frames``, ``bytes``,
    ``shards``, ``truncated`` and ``wall_s`` when the data was written. A failure
    (world, sensors or agent raising) removes the partial route and gives a failed record
    with ``extras["failure"]``.
    """
    rec = _Recorder(settings, task, config, report)
    stage = "setting up"
    try:
        rec.start()
        stage = "driving"
        status, truncated = rec.run()
        stage = "writing"
        summary = rec.finish()
    except Exception as e:
        if rec.writer is not None:
            rec.writer.abort()
        status = (RouteStatus.AGENT_CRASHED if isinstance(e, AgentError)
                  else RouteStatus.SIMULATION_CRASHED)
        msg = f"{stage} failed: {type(e).__name__}: {e}"
        _log(settings, task, msg + "\n" + traceback.format_exc())
        return _failed(task, status, msg, time.perf_counter() - rec.t0)
    finally:
        destroy = getattr(getattr(rec, "agent", None), "destroy", None)
        if destroy is not None:
            try:
                destroy()
            except Exception:  # noqa: BLE001 - a failing destroy must not lose the data
                pass
    wall = time.perf_counter() - rec.t0
    r = task.route
    return RouteResult(
        route_id=r.route_id, repetition=task.repetition, status=status, events=tuple(
            rec.criteria.events), route_completion=float(rec.criteria.route_completion),
        route_length_m=float(rec.world.route.length_m), duration_game_s=float(rec.state.t),
        duration_system_s=wall, town=r.town, weather=r.weather, daytime=r.daytime,
        extras={"collect": {"frames": summary.frames, "bytes": summary.bytes,
                            "shards": summary.shards, "truncated": truncated,
                            "wall_s": round(wall, 3), **rec.recovery_extras()}},
    )
