"""InteractionNet checkpoints: tensors and plain containers only, read with
``torch.load(weights_only=True)``.

A checkpoint is a dict::

    format: "interactionnet", version: 1,
    config: the InteractionNetConfig fields (plain values),
    model: the state_dict,
    stage: last trained stage, epoch: epochs done in it, stages_done: [...],
    step: optimiser steps so far, manifest: the data's manifest summary,
    train: the training settings, history: per-epoch losses (plain floats),
    optimizer / scheduler / rng: only in resumable checkpoints (``last.pt``),
    init: the ``--init`` checkpoint a run started from, whose stages_done, step and history
    (each row marked ``init``) it carries on.

The exported model file (``export``) keeps config, model, manifest, train and history:
what the agent needs and what says where it came from.
"""

from __future__ import annotations

import dataclasses
import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import torch

from .config import InteractionNetConfig

FORMAT = "interactionnet"
VERSION = 1
_RESUME_ONLY = ("optimizer", "scheduler", "rng")


class CheckpointError(ValueError):
    """A missing, corrupt or incompatible checkpoint (one-line message)."""


def config_to_dict(config: InteractionNetConfig) -> dict[str, Any]:
    """The config as plain values (tuples kept)."""
    return dataclasses.asdict(config)


def config_from_dict(data: dict[str, Any]) -> InteractionNetConfig:
    """Rebuild a config; unknown fields are an error, lists become tuples."""
    names = {f.name for f in dataclasses.fields(InteractionNetConfig)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise CheckpointError(f"checkpoint config has unknown fields {unknown} (written by "
                              "another version of the model)")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    try:
        return InteractionNetConfig(**values)
    except (TypeError, ValueError) as e:
        raise CheckpointError(f"checkpoint config is invalid: {e}") from None


def save(path: str | Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` (with ``format`` / ``version`` added) atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    torch.save({"format": FORMAT, "version": VERSION, **payload}, tmp)
    os.replace(tmp, path)


def export(payload: dict[str, Any]) -> dict[str, Any]:
    """``payload`` without the resume-only state (optimiser, scheduler, RNG)."""
    return {k: v for k, v in payload.items() if k not in _RESUME_ONLY}


def load(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint with ``weights_only=True``.

    Raises:
        CheckpointError: missing file, not a torch file, truncated, or not ours.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path} does not exist; train one with ib-train or "
                              "pass the path of an existing .pt file")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except (RuntimeError, OSError, EOFError, ValueError, pickle.UnpicklingError,
            zipfile.BadZipFile, AttributeError, KeyError) as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise CheckpointError(f"checkpoint {path} is corrupt or not a torch checkpoint "
                              f"({first[:160]}); re-train or re-download it") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path} is not an InteractionNet checkpoint")
    if data.get("version") != VERSION:
        raise CheckpointError(f"checkpoint {path} has version {data.get('version')!r}, "
                              f"this code reads {VERSION}")
    for key in ("config", "model"):
        if key not in data:
            raise CheckpointError(f"checkpoint {path} lacks '{key}'")
    return data


def _fit(model: Any, data: dict[str, Any], path: str | Path, assign: bool = False) -> None:
    """Load ``data['model']`` into ``model``; a mismatch is a :class:`CheckpointError`."""
    try:
        model.load_state_dict(data["model"], assign=assign)
    except RuntimeError as e:
        first = str(e).strip().splitlines()[0]
        raise CheckpointError(f"checkpoint {path}: weights do not fit its config "
                              f"({first[:160]})") from None


def check_model(path: str | Path, model_cls: Any = None) -> dict[str, Any]:
    """:func:`load_model`'s checks without computing anything: the model is built on the
    ``meta`` device, so no tensor is allocated and no torch thread pool is started. A
    command line calls this in the parent process before it forks workers: a parent that
    has run a parallel torch op (``load_state_dict`` on real tensors does) leaves OpenMP
    locks that deadlock forked children on their first torch op.

    Raises:
        CheckpointError: as :func:`load_model`.
    """
    if model_cls is None:
        from .model import InteractionNet as model_cls
    data = load(path)
    with torch.device("meta"):
        model = model_cls(config_from_dict(data["config"]))
    _fit(model, data, path, assign=True)  # assign: no copy, the same shape checks
    return data


def load_model(path: str | Path, model_cls: Any = None) -> tuple[Any, dict[str, Any]]:
    """An :class:`InteractionNet` in eval mode with the checkpoint's weights, and the
    checkpoint dict.

    Raises:
        CheckpointError: see :func:`load`; also weights that do not fit the config.
    """
    if model_cls is None:
        from .model import InteractionNet as model_cls
    data = load(path)
    model = model_cls(config_from_dict(data["config"]))
    _fit(model, data, path)
    model.eval()
    return model, data


_VARIANT_FIELDS = ("name", "use_local_transformer", "use_global_transformer")
_LOSS_ONLY_FIELDS = ("plan_branch_weights", "branch_plan_weight")
"""Config fields that shape only the training loss, not the weights: ``--init`` may change
them."""
_TRANSFORMERS = ("jpp.local.", "jpp.global_.")


def load_variant(path: str | Path, config: InteractionNetConfig, model_cls: Any = None) -> Any:
    """A model of ``config`` (train mode) with the weights of checkpoint ``path``.

    ``path`` may hold another variant (full / I / II / III) of the same preset: the weights
    of transformers that ``config`` lacks are dropped, and transformers that the checkpoint
    lacks keep their fresh initialisation. That is how the ablations share the perception
    stage of the full model (``ib-train --init``; docs/interactionnet.md).

    Raises:
        CheckpointError: unreadable, another preset, or other weights that do not fit.
    """
    if model_cls is None:
        from .model import InteractionNet as model_cls
    data = load(path)
    other = config_from_dict(data["config"])
    same = {f: getattr(config, f) for f in _VARIANT_FIELDS + _LOSS_ONLY_FIELDS}
    if dataclasses.replace(other, **same) != config:
        raise CheckpointError(f"--init {path} has another config than the preset")
    model = model_cls(config)
    own = model.state_dict()
    odd = [k for k in set(data["model"]) ^ set(own) if not k.startswith(_TRANSFORMERS)]
    if odd:
        raise CheckpointError(f"--init {path}: weights do not fit the config ({sorted(odd)[0]})")
    kept = {k: v for k, v in data["model"].items() if k in own}
    _fit(model, {"model": {**own, **kept}}, path)
    return model
