"""What ``--agent-config`` sets for :class:`~.agent.InteractionNetAgent`: the checkpoint,
the model rate, detection floors, threads, the controller's and the navigator's fields and
the optional telephoto traffic-light classifier (:mod:`.light`)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from harness.sensors.specs import MAX_IMAGE_SIDE_PX

from . import checkpoint as ckpt
from .controller_config import ControllerConfig, controller_config
from .navigation import NavigatorConfig, navigator_fields

DEFAULT_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "cpu.pt"
"""The shipped ``cpu`` checkpoint."""

DEFAULT_DET_MIN_SCORE = (0.4, 0.3)
"""Detection floors (vehicle, pedestrian) the agent drives with, read off the held-out
table of ``scripts/interactionnet_detection_eval.py`` (docs/interactionnet.md): precision
0.95 / 0.92 there, against 0.63 / 0.41 at the training floor 0.1 (LAV's)."""


@dataclasses.dataclass(frozen=True)
class AgentSettings:
    """What ``--agent-config`` sets.

    Attributes:
        checkpoint: the ``.pt`` file.
        model_every: run the model every N ticks of 20 Hz (2: 10 Hz, the LiDAR's rate).
        det_min_score: (vehicle, pedestrian) heatmap floors of the detections that feed
            planning and the controller; they replace the checkpoint's ``det_min_score``.
        threads: torch threads of the agent's process (``torch.set_num_threads``); 1, so
            that ``ib-eval --workers N`` on N cores does not oversubscribe them.
        controller: the collision-aware controller's parameters; the JSON key
            ``controller`` is an object of ``ControllerConfig`` fields to replace (numbers,
            bools, lists for the tuple fields; :func:`controller_config`), e.g.
            ``{"approach_decel": 2.0}``.
        navigator: fields of the command rule (:class:`NavigatorConfig`) that replace the
            rule read from the checkpoint's card (:func:`navigator_config`), e.g.
            ``{"hold_turns": true}``; empty: the card's rule.
        light_checkpoint: a telephoto traffic-light classifier (:mod:`.light`); when set,
            the agent also declares the telephoto camera and the classifier's probability
            replaces the stop head's as the controller's ``stop_probability``. None: the
            stop head's (the shipped default).
        camera_size: (width, height) px the 3 RGB cameras are declared at instead of the
            rig's 320 x 160 (same mounts and 120 deg field of view; the model resizes every
            image to its ``image_hw``). None: the rig's size, which the shipped checkpoints
            were trained on. ``benchmarks/sensor_resolution.py`` measures what it saves.
        lidar_points_per_second: the LiDAR's ``points_per_second`` instead of the rig's
            600,000 (fewer azimuth columns, same 64 channels). None: the rig's.
    """

    checkpoint: Path = DEFAULT_CHECKPOINT
    model_every: int = 2
    det_min_score: tuple[float, float] = DEFAULT_DET_MIN_SCORE
    threads: int = 1
    controller: ControllerConfig = ControllerConfig()
    navigator: tuple[tuple[str, Any], ...] = ()
    light_checkpoint: Path | None = None
    camera_size: tuple[int, int] | None = None
    lidar_points_per_second: float | None = None


_KEYS = ("checkpoint", "model_every", "det_min_score", "threads", "controller", "navigator",
         "light_checkpoint", "camera_size", "lidar_points_per_second")


def _resolve_config(path_to_conf_file: str | None,
                    default: Path = DEFAULT_CHECKPOINT) -> AgentSettings:
    """The settings from the agent config argument (None, a ``.pt`` or a ``.json``);
    ``default``: the checkpoint when the argument names none."""
    if path_to_conf_file is None:
        return AgentSettings(checkpoint=default)
    path = Path(path_to_conf_file)
    if path.suffix.lower() != ".json":
        return AgentSettings(checkpoint=path)
    try:
        conf = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as e:
        raise ckpt.CheckpointError(f"agent config {path} is not readable JSON ({e})") from None
    unknown = sorted(set(conf) - set(_KEYS)) if isinstance(conf, dict) else None
    if unknown is None or unknown:
        raise ckpt.CheckpointError(f"agent config {path}: expected an object with the keys "
                                   f"{', '.join(_KEYS)}; got {unknown or type(conf).__name__}")
    every, threads = conf.get("model_every", 2), conf.get("threads", 1)
    for key, value in (("model_every", every), ("threads", threads)):
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ckpt.CheckpointError(f"agent config {path}: {key} must be an int >= 1")
    floors = conf.get("det_min_score", list(DEFAULT_DET_MIN_SCORE))
    if isinstance(floors, (int, float)):
        floors = [floors, floors]
    if (not isinstance(floors, list) or len(floors) != 2
            or not all(isinstance(f, (int, float)) and 0 <= f <= 1 for f in floors)):
        raise ckpt.CheckpointError(f"agent config {path}: det_min_score must be a score in "
                                   "[0, 1] or a [vehicle, pedestrian] pair of them")
    fields = conf.get("controller", {})
    if not isinstance(fields, dict):
        raise ckpt.CheckpointError(f"agent config {path}: controller must be an object of "
                                   "ControllerConfig fields")
    try:
        controller = controller_config(fields)
    except ValueError as e:
        raise ckpt.CheckpointError(f"agent config {path}: controller: {e}") from None
    try:
        navigator = navigator_fields(conf.get("navigator", {}))
    except ValueError as e:
        raise ckpt.CheckpointError(f"agent config {path}: navigator: {e}") from None
    light = conf.get("light_checkpoint")
    if light is not None and not isinstance(light, str):
        raise ckpt.CheckpointError(f"agent config {path}: light_checkpoint must be a path")

    size = conf.get("camera_size")
    if size is not None and (
            not isinstance(size, list) or len(size) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool)
                       and 8 <= v <= MAX_IMAGE_SIDE_PX for v in size)):
        raise ckpt.CheckpointError(f"agent config {path}: camera_size must be [width, height], "
                                   f"ints in 8..{MAX_IMAGE_SIDE_PX} px")
    pps = conf.get("lidar_points_per_second")
    if pps is not None and (not isinstance(pps, (int, float)) or isinstance(pps, bool)
                            or not 1000 <= pps <= 10_000_000):
        raise ckpt.CheckpointError(f"agent config {path}: lidar_points_per_second must be a "
                                   "number in 1000..10000000")

    def near(raw: Path) -> Path:  # relative paths are relative to the JSON file
        return raw if raw.is_absolute() else path.parent / raw

    return AgentSettings(checkpoint=near(Path(conf.get("checkpoint", default))),
                         model_every=every, det_min_score=(float(floors[0]), float(floors[1])),
                         threads=threads, controller=controller, navigator=navigator,
                         light_checkpoint=None if light is None else near(Path(light)),
                         camera_size=None if size is None else (size[0], size[1]),
                         lidar_points_per_second=None if pps is None else float(pps))


def navigator_config(checkpoint: dict[str, Any]) -> NavigatorConfig:
    """The command rule of the data the checkpoint was trained on (its manifest summary's
    ``navigator``; none: the default rule), so that the agent drives with its labels' rule.

    Raises:
        CheckpointError: a ``navigator`` entry with fields NavigatorConfig does not have.
    """
    fields = (checkpoint.get("manifest") or {}).get("navigator") or {}
    try:
        return NavigatorConfig(**fields)
    except TypeError:
        raise ckpt.CheckpointError(f"checkpoint data manifest: unknown navigator settings "
                                   f"{sorted(fields)}") from None
