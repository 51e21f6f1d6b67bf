"""``ib-train``: the paper's three training stages on an ``ib-collect`` directory.

    ib-train --stage all --data data/training --preset cpu [--ablation I|II|III]
             [--epochs N | P,J,X] [--out DIR] [--resume]

Stages (paper Sec. III-E): (1) ``perception``, L_per, the JPP module unused; (2) ``jpp``,
perception frozen (no gradients, BatchNorm statistics fixed), L_jpp; (3) ``joint``,
L = L_per + lambda L_jpp on everything. Each stage has its own Adam (lr 3e-4) and StepLR
(step 3 epochs, gamma 0.5), as the paper. ``all`` runs the three in order.

Output in ``--out`` (default ``runs/interactionnet/<name>``): ``last.pt`` (resumable: model,
optimiser, scheduler, RNG, after every epoch), ``<stage>.pt`` (the model after each stage,
without optimiser state), ``model.pt`` (the final one, what the agent loads), ``log.csv``
(one row per step and per validation), TensorBoard events in ``tb/`` when the
``tensorboard`` package is installed. Every file is loaded with ``weights_only=True``.

Exit codes: 0 done; 2 bad input (data, checkpoint, arguments), one line, no traceback;
130 interrupted (``last.pt`` holds the last finished epoch; ``--resume`` continues).
"""

from __future__ import annotations

import argparse
import enum
import os
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import NoReturn

import torch
from torch.utils.data import DataLoader
from tqdm import tqdm

from . import checkpoint as ckpt
from .config import PRESETS, Ablation, InteractionNetConfig, ablation, with_sweeps
from .dataset import InteractionNetDataset, collate_fn, route_split
from .losses import LossTerms
from .model import InteractionNet
from .train_log import Logger

PROG = "ib-train"


class Stage(enum.Enum):
    """A training stage (paper Sec. III-E)."""

    PERCEPTION = "perception"
    JPP = "jpp"
    JOINT = "joint"


ORDER = (Stage.PERCEPTION, Stage.JPP, Stage.JOINT)


class InputError(Exception):
    """Bad command-line input: one line, exit code 2."""


@dataclass(frozen=True)
class TrainSettings:
    """Training settings (paper values where it gives them).

    Attributes:
        stages: the stages to run, in order. epochs: per stage.
        batch_size: samples per step (paper: 30 over 6 GPUs). lr: Adam (paper 3e-4).
        step_size / gamma: StepLR (paper 3 / 0.5), stepped per epoch.
        val_fraction: share of routes held out for validation (whole routes).
        max_batches: cap on steps per epoch (None: the whole training set).
        seed: torch seed. threads: torch threads. loader_workers: DataLoader workers.
        drop_light_stops: leave out the frames where the expert slows or stands for a red
            or yellow light (training and validation; :func:`.dataset.light_stop_frames`).
    """

    stages: tuple[Stage, ...]
    epochs: tuple[int, ...]
    batch_size: int = 8
    lr: float = 3e-4
    step_size: int = 3
    gamma: float = 0.5
    val_fraction: float = 0.1
    max_batches: int | None = None
    seed: int = 0
    threads: int = 1
    loader_workers: int = 0
    drop_light_stops: bool = False


def stage_parameters(model: InteractionNet, stage: Stage) -> list[torch.nn.Parameter]:
    """Set ``requires_grad`` for ``stage`` and return the parameters it optimises."""
    frozen = stage is Stage.JPP
    for p in model.perception_parameters():
        p.requires_grad_(not frozen)
    for p in model.jpp_parameters():
        p.requires_grad_(stage is not Stage.PERCEPTION)
    if stage is Stage.PERCEPTION:
        return model.perception_parameters()
    return model.jpp_parameters() if frozen else list(model.parameters())


def set_mode(model: InteractionNet, stage: Stage, train: bool) -> None:
    """Train / eval mode; in the JPP stage perception stays in eval mode (frozen BN)."""
    model.train(train)
    if train and stage is Stage.JPP:
        for name, module in model.named_children():
            if name != "jpp":
                module.eval()


STAGE_TERM = {Stage.PERCEPTION: "perception", Stage.JPP: "jpp", Stage.JOINT: "total"}
"""The LossTerms field each stage minimises: L_per, L_jpp or L."""


def stage_loss(losses: LossTerms, stage: Stage) -> torch.Tensor:
    """The loss a stage minimises."""
    return getattr(losses, STAGE_TERM[stage])


_TERMS = ("perception", "jpp", "total", "heatmap", "box", "bev_seg", "image_seg", "stop",
          "planning", "prediction", "branch")


def _run_epoch(model, loader, stage, opt, logger, state, bar_desc, quiet, max_batches):
    """One pass; ``opt`` None: validation. Returns the mean of every loss term."""
    train = opt is not None
    set_mode(model, stage, train)
    sums: dict[str, float] = {}
    n = 0
    total = len(loader) if max_batches is None else min(len(loader), max_batches)
    bar = tqdm(total=total, desc=bar_desc, disable=quiet, leave=False, dynamic_ncols=True)
    with torch.set_grad_enabled(train):
        for k, (batch, targets) in enumerate(loader):
            if k >= total:
                break
            _, losses = model(batch, targets, run_jpp=stage is not Stage.PERCEPTION)
            loss = stage_loss(losses, stage)
            if train:
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                state["step"] += 1
            terms = losses.as_floats()
            for key in _TERMS:
                sums[key] = sums.get(key, 0.0) + terms[key]
            n += 1
            if train:
                logger.log({"stage": stage.value, "split": "train", "epoch": state["epoch"],
                            "step": state["step"], "lr": opt.param_groups[0]["lr"],
                            "loss": float(loss.detach()), **{t: terms[t] for t in _TERMS},
                            "time_s": round(time.perf_counter() - state["t0"], 3)})
            bar.update(1)
            bar.set_postfix_str(f"loss {float(loss.detach()):.3f}", refresh=False)
    bar.close()
    return {k: v / max(n, 1) for k, v in sums.items()}


def train(config: InteractionNetConfig, data: Path, out: Path, settings: TrainSettings,
          resume: bool = False, init: Path | None = None, quiet: bool = False) -> Path:
    """Run ``settings.stages`` and return the path of the final model file.

    Raises:
        harness.collect.storage.StorageError, ValueError: unusable data.
        checkpoint.CheckpointError: a bad ``last.pt`` / ``init`` checkpoint.
    """
    torch.manual_seed(settings.seed)
    torch.set_num_threads(settings.threads)
    full = InteractionNetDataset(data, config)
    train_ids, val_ids = route_split(list(full.index["route"].astype(str)), settings.val_fraction)
    drop = settings.drop_light_stops
    train_set = InteractionNetDataset(data, config, routes=train_ids, drop_light_stops=drop)
    val_set = (InteractionNetDataset(data, config, routes=val_ids, drop_light_stops=drop)
               if val_ids else None)
    if drop and not quiet:
        print(f"{PROG}: --drop-light-stops left out {train_set.dropped} training and "
              f"{val_set.dropped if val_set else 0} validation frames", file=sys.stderr)
    if len(train_set) == 0:
        raise ValueError(f"{data}: no frame with a full {config.num_waypoints}-step future")
    g = torch.Generator().manual_seed(settings.seed)
    make = lambda ds, shuffle: DataLoader(  # noqa: E731
        ds, batch_size=settings.batch_size, shuffle=shuffle, generator=g,
        collate_fn=collate_fn(ds), num_workers=settings.loader_workers)
    loader = make(train_set, True)
    val_loader = make(val_set, False) if val_set is not None else None
    model = InteractionNet(config)
    manifest = {k: full.manifest.get(k) for k in ("suite", "agent", "frames_per_second",
                                                 "horizon", "code_version", "counts",
                                                 "perturb", "augment", "navigator")}
    manifest.update(data_dir=str(data), train_routes=train_ids, val_routes=val_ids)
    payload: dict = {"config": ckpt.config_to_dict(config), "manifest": manifest,
                     "train": {**{k: getattr(settings, k) for k in ("batch_size", "lr",
                               "step_size", "gamma", "val_fraction", "max_batches", "seed",
                               "drop_light_stops")},
                               "stages": [s.value for s in settings.stages],
                               "epochs": list(settings.epochs)},
                     "stages_done": [], "history": [], "step": 0}
    start_stage, start_epoch, resumed = 0, 0, None
    if resume:
        resumed = ckpt.load(out / "last.pt")
        if resumed["config"] != payload["config"]:
            raise ckpt.CheckpointError(f"{out / 'last.pt'} was trained with another config "
                                       "(preset / ablation); use another --out")
        if resumed["train"].get("drop_light_stops", False) != settings.drop_light_stops:
            raise ckpt.CheckpointError(f"{out / 'last.pt'} was trained with another "
                                       "--drop-light-stops; use another --out")
        model.load_state_dict(resumed["model"])
        payload.update(stages_done=list(resumed["stages_done"]),
                       history=list(resumed["history"]), step=int(resumed["step"]))
        names = [s.value for s in settings.stages]
        if resumed["stage"] in names:
            start_stage = names.index(resumed["stage"])
            start_epoch = int(resumed["epoch"])
        torch.set_rng_state(resumed["rng"])
    elif init is not None:  # the new run goes on from init's lineage: its stages and history
        model = ckpt.load_variant(init, config, InteractionNet)
        parent = ckpt.load(init)
        payload.update(init=str(init), stages_done=list(parent.get("stages_done", [])),
                       history=[{**h, "init": str(init)} for h in parent.get("history", [])],
                       step=int(parent.get("step", 0)))
    out.mkdir(parents=True, exist_ok=True)
    logger = Logger(out)
    state = {"step": payload["step"], "epoch": 0, "t0": time.perf_counter()}
    try:
        for si in range(start_stage, len(settings.stages)):
            stage, epochs = settings.stages[si], settings.epochs[si]
            params = stage_parameters(model, stage)
            opt = torch.optim.Adam(params, lr=settings.lr)
            sched = torch.optim.lr_scheduler.StepLR(opt, settings.step_size, settings.gamma)
            first = start_epoch if si == start_stage else 0
            if resumed is not None and si == start_stage and "optimizer" in resumed:
                opt.load_state_dict(resumed["optimizer"])
                sched.load_state_dict(resumed["scheduler"])
            t_stage = time.perf_counter()
            for epoch in range(first, epochs):
                state["epoch"] = epoch
                desc = f"{stage.value} {epoch + 1}/{epochs}"
                tr = _run_epoch(model, loader, stage, opt, logger, state, desc, quiet,
                                settings.max_batches)
                va = (_run_epoch(model, val_loader, stage, None, logger, state, desc + " val",
                                 quiet, settings.max_batches) if val_loader else {})
                sched.step()
                row = {"stage": stage.value, "epoch": epoch + 1, "step": state["step"],
                       "train": tr, "val": va,
                       "wall_s": round(time.perf_counter() - t_stage, 3)}
                payload["history"].append(row)
                if va:
                    logger.log({"stage": stage.value, "split": "val", "epoch": epoch,
                                "step": state["step"], **{t: va[t] for t in _TERMS}})
                if not quiet:
                    print(f"{PROG}: {desc}: train {STAGE_TERM[stage]} "
                          f"{tr[STAGE_TERM[stage]]:.4f}" + (
                              f", val {va[STAGE_TERM[stage]]:.4f}" if va else "")
                          + f" ({row['wall_s']:.1f} s)", file=sys.stderr)
                payload.update(model=model.state_dict(), stage=stage.value, epoch=epoch + 1,
                               step=state["step"], optimizer=opt.state_dict(),
                               scheduler=sched.state_dict(), rng=torch.get_rng_state())
                ckpt.save(out / "last.pt", payload)
            payload.update(model=model.state_dict(), stage=stage.value, epoch=epochs,
                           step=state["step"])
            if stage.value not in payload["stages_done"]:
                payload["stages_done"].append(stage.value)
            ckpt.save(out / f"{stage.value}.pt", ckpt.export(payload))
            ckpt.save(out / "last.pt", {**payload, "optimizer": opt.state_dict(),
                                        "scheduler": sched.state_dict(),
                                        "rng": torch.get_rng_state()})
    finally:
        logger.close()
    final = out / "model.pt"
    ckpt.save(final, ckpt.export(payload))
    return final


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise InputError(f"{message} (see {PROG} --help)")


def build_parser() -> argparse.ArgumentParser:
    """The ``ib-train`` argument parser."""
    p = _Parser(prog=PROG, description="Train InteractionNet in the paper's three stages.")
    p.add_argument("--stage", required=True, choices=["perception", "jpp", "joint", "all"])
    p.add_argument("--data", required=True, metavar="DIR", help="an ib-collect directory")
    p.add_argument("--preset", default="cpu", choices=sorted(PRESETS))
    p.add_argument("--ablation", choices=["I", "II", "III"],
                   help="I: no local transformer, II: no global, III: neither")
    p.add_argument("--epochs", default="6", metavar="N|P,J,X",
                   help="epochs per stage, or one number per stage for --stage all")
    p.add_argument("--lidar-sweeps", type=int, default=None, metavar="S",
                   help="LiDAR time slices 0.25 s apart (paper and presets: 1; LAV: 3)")
    p.add_argument("--plan-branch-weights", type=float, nargs=6, metavar="W",
                   help="planning L1 weight per command (left right straight follow "
                        "change-left change-right); default uniform, LAV: 5 5 5 1 1 1")
    p.add_argument("--branch-plan-weight", type=float, metavar="W",
                   help="also L1 on the commanded branch before refinement (default 0)")
    p.add_argument("--drop-light-stops", action="store_true",
                   help="leave out the frames with a red or yellow light 0-30 m ahead, so the "
                        "planner never learns to stand for one (pair with the agent's "
                        "light_checkpoint)")
    p.add_argument("--batch-size", type=int, default=8)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--val-fraction", type=float, default=0.1)
    p.add_argument("--max-batches", type=int, metavar="N", help="cap on steps per epoch")
    p.add_argument("--out", metavar="DIR", help="default runs/interactionnet/<preset>")
    p.add_argument("--resume", action="store_true", help="continue from --out DIR/last.pt")
    p.add_argument("--init", metavar="PT", help="start from these weights (e.g. perception.pt)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, help="torch threads (default: the usable cores)")
    p.add_argument("--loader-workers", type=int, default=0)
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    return p


def _settings(args: argparse.Namespace) -> tuple[InteractionNetConfig, TrainSettings, Path]:
    stages = ORDER if args.stage == "all" else (Stage(args.stage),)
    try:
        epochs = tuple(int(e) for e in str(args.epochs).split(","))
    except ValueError:
        raise InputError(f"--epochs {args.epochs!r}: give N or P,J,X (integers)") from None
    if len(epochs) == 1:
        epochs = epochs * len(stages)
    if len(epochs) != len(stages) or min(epochs) < 1:
        raise InputError(f"--epochs {args.epochs!r}: need {len(stages)} positive number(s)")
    if args.batch_size < 1 or args.lr <= 0 or not 0 <= args.val_fraction < 1:
        raise InputError("--batch-size must be >= 1, --lr > 0, --val-fraction in [0, 1)")
    config = PRESETS[args.preset]
    if args.lidar_sweeps is not None:
        if not 1 <= args.lidar_sweeps <= 8:
            raise InputError(f"--lidar-sweeps {args.lidar_sweeps}: give 1 to 8 slices")
        config = with_sweeps(config, args.lidar_sweeps)
    if args.ablation:
        config = ablation(config, Ablation(args.ablation))
    try:  # the config checks the loss weights
        if args.plan_branch_weights is not None:
            config = replace(config, plan_branch_weights=tuple(args.plan_branch_weights))
        if args.branch_plan_weight is not None:
            config = replace(config, branch_plan_weight=args.branch_plan_weight)
    except ValueError as e:
        raise InputError(f"--plan-branch-weights / --branch-plan-weight: {e}") from None
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    settings = TrainSettings(stages=stages, epochs=epochs, batch_size=args.batch_size,
                             lr=args.lr, val_fraction=args.val_fraction,
                             max_batches=args.max_batches, seed=args.seed,
                             threads=args.threads or cores or 1,
                             loader_workers=args.loader_workers,
                             drop_light_stops=args.drop_light_stops)
    out = Path(args.out) if args.out else Path("runs") / "interactionnet" / config.name
    return config, settings, out


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ib-train``; returns (and exits with) the exit code."""
    from harness.collect.storage import StorageError

    try:
        args = build_parser().parse_args(argv)
        config, settings, out = _settings(args)
        data = Path(args.data)
        if not data.is_dir():
            raise InputError(f"--data {data} is not a directory; collect one with ib-collect")
        if args.resume and not (out / "last.pt").is_file():
            raise InputError(f"--resume: {out / 'last.pt'} does not exist; train without "
                             "--resume first")
        init = Path(args.init) if args.init else None
        if init is None and not args.resume and settings.stages[0] is not Stage.PERCEPTION:
            prev = ORDER[ORDER.index(settings.stages[0]) - 1]
            init = out / f"{prev.value}.pt"
            if not init.is_file():
                raise InputError(f"--stage {settings.stages[0].value} starts from the "
                                 f"{prev.value} stage: {init} does not exist (run that stage "
                                 "first or pass --init)")
        out.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        final = train(config, data, out, settings, resume=args.resume, init=init,
                      quiet=args.quiet)
        print(f"{PROG}: {config.name}: {'+'.join(s.value for s in settings.stages)} done in "
              f"{time.perf_counter() - t0:.1f} s -> {final}")
        code = 0
    except (InputError, StorageError, ckpt.CheckpointError, ValueError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; continue with --resume", file=sys.stderr)
        code = 130
    sys.exit(code)
