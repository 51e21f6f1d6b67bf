"""Collision-aware controller (paper Sec. III-D).

1. Collision check: the planned ego trajectory against every predicted trajectory, time
   aligned (step t of one against step t of the other), with oriented boxes heading along
   each trajectory (separating-axis test). A likely collision forces a stop. As in LAV's
   ``plan_collide``, vehicles starting more than 2 m behind the ego are skipped (a rear-end is
   theirs to avoid) and static vehicles get a smaller safety margin. With ``point_check``
   (an option, off by default) the boxes give way to LAV's own check: a hit where the two
   time-aligned points lie closer than 1.0 m (static others) or 2.5 m (moving).
   With ``approach_decel > 0`` (an option, off by default) a predicted vehicle collision
   forces a stop only when it is close: the desired speed is capped at the speed from which
   the ego stops at ``approach_decel`` before the last clear waypoint, and the ego brakes
   when it is faster than that cap or the cap falls below ``brake_speed``.
2. A confident stop from the traffic-light / stop-sign head forces a stop, and so does a
   detected pedestrian in the planned path (a static box: one frame shows no walking speed).
3. With ``stuck_ticks > 0`` (an option, off by default) LAV's stuck rule: after that many
   ticks standing, a short forced start (a minimum throttle, no brake) overrides 2.
4. Otherwise two windowed PIDs: lateral on the angle to a preview point, the waypoint of
   maximum curvature (paper) within a look-ahead window, falling back to LAV's per-command
   aim index when the plan is straight (or, with ``preview_m > 0``, an option, the point
   that far along the plan, as pure pursuit aims); longitudinal on LAV's desired speed
   (mean step length x rate x speed ratio), with LAV's brake, clip and throttle rules.

Frames: ego frame x forward, y right (m); ``steer > 0`` steers right (CARLA).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from agents.controllers import PIDController
from agents.forecast import boxes, boxes_overlap
from harness.world.control import VehicleControl

from .config import DetClass
from .controller_config import ControllerConfig
from .heads import Detections
from .records import InteractionNetOutput


class StopReason(enum.Enum):
    """Why the controller braked (NONE: it did not)."""

    NONE = "none"
    PLAN = "plan"  # the plan's desired speed is below brake_speed
    COLLISION = "collision"
    PEDESTRIAN = "pedestrian"  # a detected pedestrian in the planned path
    TRAFFIC = "traffic"  # red light or stop sign


@dataclass(frozen=True)
class ControllerDebug:
    """What the controller decided on one tick.

    Attributes:
        desired_speed: m/s from the plan, capped by the approach rule (``speed_cap``).
        aim_index: waypoint used as preview point.
        aim_point: (2,) ego-frame preview point, m.
        curvature: curvature at the preview point, 1/m (0 for the fallback).
        angle: steering error, degrees / 90.
        collision_with: index of the first other vehicle predicted to collide, or -1.
        collision_step: waypoint index of that collision, or -1.
        pedestrian_step: first waypoint whose ego box meets a detected pedestrian, or -1.
        stop_reason: why it braked.
        speed_cap: m/s the approach rule allows before the predicted collision (inf when
            there is none or ``approach_decel`` is 0).
        forced: the stuck rule overrode the stop (``stop_reason`` says what it overrode).
    """

    desired_speed: float
    aim_index: int
    aim_point: tuple[float, float]
    curvature: float
    angle: float
    collision_with: int
    collision_step: int
    pedestrian_step: int
    stop_reason: StopReason
    speed_cap: float = math.inf
    forced: bool = False


def _headings(path: np.ndarray, yaw0: np.ndarray, min_step: float) -> np.ndarray:
    """(N, T+1, 2) paths starting at the current position -> (N, T) headings of each step.

    A step shorter than ``min_step`` keeps the previous heading (``yaw0`` (N,) at start).
    """
    d = np.diff(path, axis=1)  # (N, T, 2)
    moving = np.hypot(d[..., 0], d[..., 1]) > min_step  # (N, T)
    src = np.concatenate([yaw0.astype(float)[:, None],  # (N, T+1): yaw0, then each step's
                          np.arctan2(d[..., 1], d[..., 0])], axis=1)
    # the last moving step up to t (-1: none yet), as a column of src: a forward fill
    last = np.maximum.accumulate(np.where(moving, np.arange(d.shape[1]), -1), axis=1)
    return np.take_along_axis(src, last + 1, axis=1)  # (N, T)


def _boxes(centre: np.ndarray, yaw: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Centres (..., 2), headings (...) and (length, width) sizes (..., 2), broadcast over the
    leading dims -> (..., 5) boxes of :func:`agents.forecast.boxes_overlap`, m and rad."""
    return boxes(centre[..., 0], centre[..., 1], yaw, size[..., 0], size[..., 1])


def menger_curvature(path: np.ndarray) -> np.ndarray:
    """(T, 2) points -> (T,) curvature 1/m through each point and its neighbours (ends 0)."""
    k = np.zeros(len(path))
    a, b, c = path[:-2], path[1:-1], path[2:]
    cross = np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
    lengths = (
        np.linalg.norm(b - a, axis=1)
        * np.linalg.norm(c - b, axis=1)
        * np.linalg.norm(c - a, axis=1)
    )
    k[1:-1] = np.where(lengths > 1e-9, 2.0 * cross / np.maximum(lengths, 1e-9), 0.0)
    return k


@dataclass(frozen=True)
class PlanForControl:
    """One sample of a model output, as numpy, in the ego frame.

    Attributes:
        plan: (T, 2) planned ego positions, m.
        others_future: (N, T, 2) predicted positions of the other vehicles, m.
        others_pose: (N, 3) their current x, y, yaw.
        others_size: (N, 2) their length, width, m.
        stop_probability: traffic-light / stop-sign stop probability in [0, 1].
        pedestrians: (M, 5) detected pedestrians x, y, yaw, length, width.
    """

    plan: np.ndarray
    others_future: np.ndarray
    others_pose: np.ndarray
    others_size: np.ndarray
    stop_probability: float
    pedestrians: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))

    @classmethod
    def from_output(cls, output: InteractionNetOutput, index: int = 0) -> PlanForControl:
        """Sample ``index`` of a model output (joint planning must have run)."""
        jpp = output.jpp
        if jpp is None:
            raise ValueError("the model output has no trajectories (run_jpp=False)")
        valid = jpp.others_valid[index].cpu().numpy()
        stop = 0.0
        if output.stop_logit is not None:
            stop = float(output.stop_logit[index].sigmoid())
        return cls(
            plan=jpp.ego_plan[index].detach().cpu().numpy(),
            others_future=jpp.others_future[index].detach().cpu().numpy()[valid],
            others_pose=jpp.others_pose[index].detach().cpu().numpy()[valid],
            others_size=output.others_size[index].detach().cpu().numpy()[valid],
            stop_probability=stop,
            pedestrians=_pedestrians(output.detections, index),
        )


def _pedestrians(detections: Detections, index: int) -> np.ndarray:
    """(M, 5) valid pedestrian boxes of sample ``index``."""
    keep = detections.valid[index] & (detections.classes[index] == DetClass.PEDESTRIAN)
    return detections.boxes[index][keep].detach().cpu().numpy()


class CollisionAwareController:
    """Stateful (PID windows, the stuck rule's counters): one instance per episode."""

    def __init__(self, config: ControllerConfig | None = None) -> None:
        self.config = config = config or ControllerConfig()
        self.turn = PIDController(config.turn)
        self.speed = PIDController(config.speed)
        self.standing_ticks = 0  # ticks in a row below stuck_speed
        self.force_left = 0  # ticks of forced start still to drive

    def unstick(self, speed: float) -> bool:
        """LAV's stuck rule for one tick at ``speed`` (m/s): whether this tick is forced.
        As in LAV the standing count is not reset by the forced start itself, so the start
        lasts until the ego moves: ``force_ticks`` counted from its last tick standing."""
        cfg = self.config
        if cfg.stuck_ticks <= 0:
            return False
        self.standing_ticks = self.standing_ticks + 1 if speed < cfg.stuck_speed else 0
        if self.standing_ticks >= cfg.stuck_ticks:
            self.force_left = cfg.force_ticks
        if self.force_left <= 0:
            return False
        self.force_left -= 1
        return True

    def check_collision(self, inp: PlanForControl) -> tuple[int, int]:
        """(other index, step) of the first predicted hit (box overlap, or with
        ``point_check`` a point within the radius), or (-1, -1)."""
        cfg = self.config
        n, t = inp.others_future.shape[:2]
        if n == 0:
            return -1, -1
        other_path = np.concatenate([inp.others_pose[:, None, :2], inp.others_future], axis=1)
        step_len = np.linalg.norm(np.diff(other_path, axis=1), axis=-1)  # (N, T)
        static = step_len.mean(axis=1) * cfg.waypoint_hz < cfg.static_speed  # (N,)
        if cfg.point_check:  # LAV: time-aligned centre distance under a radius
            radius = np.where(static, cfg.point_static_m, cfg.point_moving_m)[:, None]  # (N, 1)
            hit = np.linalg.norm(inp.others_future - inp.plan[None], axis=-1) < radius  # (N, T)
        else:
            ego_path = np.concatenate([np.zeros((1, 1, 2)), inp.plan[None]], axis=1)  # (1,T+1,2)
            ego_yaw = _headings(ego_path, np.zeros(1), cfg.min_step)  # (1, T)
            other_yaw = _headings(other_path, inp.others_pose[:, 2], cfg.min_step)  # (N, T)
            margin = np.where(static, cfg.margin_static, cfg.margin_moving)[:, None, None]
            ego_size = np.asarray(cfg.ego_size, dtype=float) + 2 * margin  # (N, 1, 2)
            other_size = inp.others_size[:, None, :] + 2 * margin
            hit = boxes_overlap(
                _boxes(inp.plan[None], ego_yaw, ego_size),  # (N, T, 5)
                _boxes(inp.others_future, other_yaw, other_size),  # (N, T, 5)
            )  # (N, T)
        hit &= (inp.others_pose[:, 0] >= -cfg.behind_skip)[:, None]
        hit[:, cfg.collision_steps :] = False
        if not hit.any():
            return -1, -1
        steps = np.where(hit.any(axis=1), hit.argmax(axis=1), t)  # first hit per vehicle
        first = int(steps.argmin())
        return first, int(steps[first])

    def check_pedestrians(self, inp: PlanForControl) -> int:
        """First waypoint index whose ego box overlaps a (static) detected pedestrian, or -1."""
        if len(inp.pedestrians) == 0:
            return -1
        cfg = self.config
        path = np.concatenate([np.zeros((1, 2)), inp.plan], axis=0)[None]  # (1, T+1, 2)
        ego_yaw = _headings(path, np.zeros(1), cfg.min_step)  # (1, T)
        ped = inp.pedestrians[:, None, :]  # (M, 1, 5)
        grown = _boxes(ped[..., :2], ped[..., 2], ped[..., 3:5] + 2 * cfg.margin_pedestrian)
        ego = _boxes(inp.plan[None], ego_yaw, np.asarray(cfg.ego_size, dtype=float))  # (1, T, 5)
        hit = boxes_overlap(ego, grown)  # (M, T)
        steps = np.flatnonzero(hit.any(axis=0))
        return int(steps[0]) if len(steps) else -1

    def approach_cap(self, steps: np.ndarray, hit_step: int) -> float:
        """m/s from which the ego stops at ``approach_decel`` with ``approach_buffer`` m to
        spare before waypoint ``hit_step - 1`` (the last clear one; the ego itself for 0);
        ``steps`` (T,) are the plan's step lengths from the ego, m. Inf without a hit or with
        the rule off."""
        cfg = self.config
        if hit_step < 0 or cfg.approach_decel <= 0:
            return math.inf
        room = float(steps[:hit_step].sum()) - cfg.approach_buffer  # to the last clear waypoint
        return math.sqrt(2.0 * cfg.approach_decel * max(room, 0.0))

    def preview_point(self, plan: np.ndarray, command: int) -> tuple[int, float]:
        """(waypoint index, curvature) of the preview point: max curvature, else LAV's; with
        ``preview_m`` the first waypoint at least that far along the path."""
        cfg = self.config
        path = np.concatenate([np.zeros((1, 2)), plan], axis=0)  # (T+1, 2), index 0 = ego
        kappa = menger_curvature(path)[1:]  # (T,) at each waypoint
        if cfg.preview_m > 0:
            arc = np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))  # (T,) m
            i = int(np.searchsorted(arc, cfg.preview_m)) if arc[-1] >= cfg.preview_m else -1
            return i % len(plan), float(kappa[i])
        lo, hi = cfg.curvature_window
        hi = min(hi, len(plan) - 2)
        steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
        if hi >= lo and steps[: hi + 2].min() > cfg.min_step:
            i = lo + int(np.argmax(kappa[lo : hi + 1]))
            if kappa[i] >= cfg.min_curvature:
                return i, float(kappa[i])
        return min(cfg.aim_index[command], len(plan) - 1), 0.0

    def step(
        self, inp: PlanForControl, speed: float, command: int
    ) -> tuple[VehicleControl, ControllerDebug]:
        """One control tick from the plan, the ego speed (m/s) and the behaviour index."""
        cfg = self.config
        path = np.concatenate([np.zeros((1, 2)), inp.plan], axis=0)
        steps = np.linalg.norm(np.diff(path, axis=0), axis=1)  # (T,) m
        desired = float(steps.mean()) * cfg.waypoint_hz * cfg.speed_ratio[command]
        aim_i, kappa = self.preview_point(inp.plan, command)
        aim = inp.plan[aim_i]
        angle = math.degrees(math.atan2(float(aim[1]), float(aim[0]))) / 90.0
        steer = float(np.clip(self.turn.step(angle), -1.0, 1.0))
        other, hit_step = self.check_collision(inp)
        ped_step = self.check_pedestrians(inp) if cfg.check_pedestrians else -1
        cap = self.approach_cap(steps, hit_step)
        desired = min(desired, cap)
        reason = StopReason.NONE
        if inp.stop_probability >= cfg.stop_threshold:
            reason = StopReason.TRAFFIC
        elif other >= 0 and (cfg.approach_decel <= 0 or cap < cfg.brake_speed
                             or speed > cap + cfg.approach_tolerance):
            reason = StopReason.COLLISION
        elif ped_step >= 0:
            reason = StopReason.PEDESTRIAN
        elif desired < cfg.brake_speed:
            reason = StopReason.PLAN
        delta = float(np.clip(desired - speed, 0.0, cfg.clip_delta))
        throttle = float(np.clip(self.speed.step(delta), 0.0, cfg.max_throttle))
        brake = reason is not StopReason.NONE
        if brake or speed > cfg.max_speed:
            throttle = 0.0
        forced = self.unstick(speed)
        if forced:  # LAV: throttle at least force_throttle, brake off
            throttle, brake = max(cfg.force_throttle, throttle), False
        control = VehicleControl(throttle=throttle, steer=steer, brake=1.0 if brake else 0.0)
        debug = ControllerDebug(
            desired_speed=desired,
            aim_index=aim_i,
            aim_point=(float(aim[0]), float(aim[1])),
            curvature=kappa,
            angle=angle,
            collision_with=other,
            collision_step=hit_step,
            pedestrian_step=ped_step,
            stop_reason=reason,
            speed_cap=cap,
            forced=forced,
        )
        return control, debug
