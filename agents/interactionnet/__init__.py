"""InteractionNet (Fu et al., arXiv 2309.03475): model, losses and collision-aware controller.

Importing this package has no side effects. Main entry points::

    from agents.interactionnet import CPU, InteractionNet, InteractionNetInput
    model = InteractionNet(CPU)
    output, losses = model(batch, targets)
"""

from .config import (
    CPU,
    PAPER,
    PRESETS,
    Ablation,
    Behavior,
    BevClass,
    DetClass,
    InteractionNetConfig,
    SegClass,
    ablation,
)
from .losses import LossTerms
from .model import InteractionNet
from .records import InteractionNetInput, InteractionNetOutput, InteractionNetTargets

__all__ = [
    "CPU",
    "PAPER",
    "PRESETS",
    "Ablation",
    "Behavior",
    "BevClass",
    "DetClass",
    "InteractionNet",
    "InteractionNetConfig",
    "InteractionNetInput",
    "InteractionNetOutput",
    "InteractionNetTargets",
    "LossTerms",
    "SegClass",
    "ablation",
]
