"""Traffic-light classifier on LAV's telephoto camera (paper Sec. III-D: "Following LAV, we
also deploy traffic light and signal detection modules").

The stop head of :mod:`.stop_head` reads the three 120-degree cameras at the model's 64 px
height, where a lit lamp at its stop line is a fifth of a pixel wide: it learnt where the
expert stood, not the lamp's colour (docs/interactionnet.md, "The stop head cannot see the
lamp"). LAV reads its brake classifier off a separate telephoto camera (agents spec A2.7:
480x288 px, FOV 40). This module is that classifier, scaled for a CPU: a small CNN on the
part of the telephoto image above the horizon, at full resolution, where a lamp 30 m ahead
is about 6 px wide. Its output is one logit: "the light that governs the ego is red or
yellow and its stop line is 0-15 m ahead" (:func:`light_label`).

The checkpoint is a plain ``torch.save`` dict (``config``, ``state_dict``, ``card``) loaded
with ``weights_only=True``; ``python -m agents.interactionnet.light_train`` trains one.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from harness.world.layout import LightState

from .checkpoint import CheckpointError

STOP_LINE_M = 15.0
"""A red or yellow light whose stop line is 0 to this far ahead is a positive, m (the
collector's ``HAZARD_STOP_M``, the stop label's range)."""
IGNORE_M = 30.0
"""Red or yellow with the stop line between :data:`STOP_LINE_M` and this far ahead is left
out of the loss: the image hardly differs from one a few metres closer."""
LIGHT = 1
"""``hazard_kind`` of a traffic light (the collector's code; 2 is a stop sign)."""
STOP_STATES = (int(LightState.RED), int(LightState.YELLOW))
"""``hazard_state`` codes that make a positive."""


@dataclass(frozen=True)
class LightConfig:
    """The classifier's shape.

    Attributes:
        image_hw: (H, W) px of the telephoto image it expects (the camera's own size).
        rows: (first, last) image rows it reads: above the horizon (row 144 of 288 for a
            level camera), where a lamp at 5.33 m height is from 14 m ahead on.
        channels: output channels of the stride-2 conv stages (each conv, GroupNorm with 8
            channels a group, ReLU: GroupNorm has no running statistics, so one image at a
            time in the agent is normalised as in training).
        pool_hw: (h, w) of the adaptive max-pool after the convs: coarse position is kept,
            so the head can tell the light ahead from a cross street's light to the side.
        hidden: width of the hidden layer of the MLP.
    """

    image_hw: tuple[int, int] = (288, 480)
    rows: tuple[int, int] = (0, 160)
    channels: tuple[int, ...] = (8, 16, 32, 64)
    pool_hw: tuple[int, int] = (2, 6)
    hidden: int = 64


class LightClassifier(nn.Module):
    """Telephoto crop (B, 3, rows, W) in [0, 1] RGB -> stop logit (B,)."""

    def __init__(self, config: LightConfig = LightConfig()) -> None:
        super().__init__()
        self.config = config
        layers: list[nn.Module] = []
        c_in = 3
        for c in config.channels:
            layers += [nn.Conv2d(c_in, c, 3, stride=2, padding=1, bias=False),
                       nn.BatchNorm2d(c), nn.ReLU(inplace=True)]
            c_in = c
        self.features = nn.Sequential(*layers)
        self.pool = nn.AdaptiveMaxPool2d(config.pool_hw)
        ph, pw = config.pool_hw
        self.head = nn.Sequential(nn.Linear(c_in * ph * pw, config.hidden), nn.ReLU(inplace=True),
                                  nn.Linear(config.hidden, 1))

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        """(B, 3, rows, W) -> (B,) logits."""
        x = self.features(image)  # (B, C, rows / 16, W / 16)
        x = self.pool(x).flatten(1)  # (B, C * ph * pw)
        return self.head(x).squeeze(-1)


def light_input(bgr: np.ndarray, config: LightConfig) -> torch.Tensor:
    """(H, W, 3) uint8 BGR telephoto image -> (3, rows, W) float RGB in [0, 1].

    Raises:
        ValueError: the image is not ``config.image_hw``.
    """
    if tuple(bgr.shape[:2]) != tuple(config.image_hw):
        raise ValueError(f"telephoto image is {bgr.shape[1]}x{bgr.shape[0]} px, the light "
                         f"classifier expects {config.image_hw[1]}x{config.image_hw[0]}")
    r0, r1 = config.rows
    crop = np.ascontiguousarray(bgr[r0:r1, :, ::-1].transpose(2, 0, 1))  # (3, rows, W)
    return torch.from_numpy(crop).float() / 255.0


def light_label(kind: int, state: int, distance: float) -> float:
    """The target of one frame: 1.0, 0.0, or NaN (left out of the loss).

    ``kind``, ``state``, ``distance``: the recorded hazard ahead (``hazard_kind``,
    ``hazard_state``, ``hazard_distance`` m to its stop line). Positive: a red or yellow
    light with its stop line 0 to :data:`STOP_LINE_M` ahead (the expert stops for yellow
    too when it can). Red or yellow up to :data:`IGNORE_M` ahead: NaN. Everything else,
    green lights, stop signs, a light behind the stop line, none: 0.
    """
    if kind != LIGHT or state not in STOP_STATES or not math.isfinite(distance):
        return 0.0
    if 0.0 <= distance <= STOP_LINE_M:
        return 1.0
    if STOP_LINE_M < distance <= IGNORE_M:
        return math.nan
    return 0.0


def save_light(path: Path, model: LightClassifier, card: dict[str, Any]) -> None:
    """Write the classifier (config, weights, ``card``: its data and scores)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({"config": dataclasses.asdict(model.config), "state_dict": model.state_dict(),
                "card": card}, tmp)
    tmp.replace(path)


def load_light(path: Path) -> tuple[LightClassifier, dict[str, Any]]:
    """The classifier in eval mode and its card.

    Raises:
        CheckpointError: missing, corrupt or not a light-classifier checkpoint.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"light classifier {path} does not exist; train one with "
                              "python -m agents.interactionnet.light_train")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
        cfg = blob["config"]
        config = LightConfig(**{k: tuple(v) if isinstance(v, list) else v
                                for k, v in cfg.items()})
        model = LightClassifier(config)
        model.load_state_dict(blob["state_dict"])
    except Exception as e:  # noqa: BLE001 - any failure is a bad checkpoint
        raise CheckpointError(f"light classifier {path} cannot be loaded ({type(e).__name__}: "
                              f"{e}); re-train it or point light_checkpoint elsewhere") from None
    return model.eval(), dict(blob.get("card", {}))
